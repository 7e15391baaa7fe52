"""``tdcr-model``: command-line access to the statics, stability, critical force and stiffness.

Every subcommand takes a design preset (``--design``) and SI overrides; ``--json`` prints one
JSON object. Bad arguments exit with code 2 and a one-line message naming the argument.
Signs: see README ("Frames and sign conventions"); ``--tip-force N --tip-angle RAD`` is the
force applied to the tip, f_e = N [cos RAD, sin RAD] in the base frame; ``critical-force
--tip-force N`` is an axial force, positive = compressive.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from .cli_support import (
    ArgumentParser,
    UsageError,
    finite,
    integer,
    nonnegative,
    positive,
    run_subcommand,
)
from .critical import critical_tension, critical_tip_force
from .design import PRESETS, RobotDesign, preset
from .stability import stability
from .statics import TipForce, forward_statics, inverse_statics
from .stiffness import MODES, tip_stiffness, tip_stiffness_at

_OVERRIDES = {
    # option dest -> (RobotDesign field, option string)
    "length": ("length_m", "--length"),
    "disks": ("num_disks", "--disks"),
    "disk_radius": ("hole_distance_m", "--disk-radius"),
    "youngs_modulus": ("youngs_modulus_pa", "--youngs-modulus"),
    "inertia": ("second_moment_m4", "--inertia"),
    "friction": ("friction_coefficient", "--friction"),
}
VARY = ("tension-1", "tension-2", "tension-both", "tip-force")
BIFURCATION_VARY = ("tension-1", "tension-2", "tension-both", "tip-force", "disk-radius",
                    "friction", "total-tension", "theta")


def _add_design(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("design")
    g.add_argument("--design", default="paper-2disk", choices=sorted(PRESETS),
                   help="design preset (default paper-2disk)")
    g.add_argument("--length", type=finite, help="backbone length L (m)")
    g.add_argument("--disks", type=integer, help="number of disks n")
    g.add_argument("--disk-radius", type=finite, help="tendon hole distance r_d (m)")
    g.add_argument("--youngs-modulus", type=finite, help="Young's modulus E (Pa)")
    g.add_argument("--inertia", type=finite, help="second moment of area I (m^4)")
    g.add_argument("--friction", type=finite, help="friction coefficient mu (-)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _add_tip(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tip-force", type=nonnegative, default=0.0,
                   help="tip force magnitude F_e (N), applied to the tip")
    p.add_argument("--tip-angle", type=finite, default=0.0,
                   help="tip force direction phi (rad) in the base frame; -pi/2 = compressive")


def _design(args) -> RobotDesign:
    base = preset(args.design)
    changes = {}
    for dest, (fld, _) in _OVERRIDES.items():
        v = getattr(args, dest, None)
        if v is not None:
            changes[fld] = v
    try:
        return base.with_overrides(**changes)
    except ValueError as exc:
        opt = next((o for f, o in _OVERRIDES.values() if f in str(exc)), "--design")
        raise UsageError(f"argument {opt}: {exc}") from None


def _tip_force(args) -> TipForce:
    return TipForce(args.tip_force, args.tip_angle)


def _tip(t) -> dict:
    return {"x": t.x, "y": t.y, "theta": t.theta}


def build_parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="tdcr-model", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)

    f = sub.add_parser("forward", help="forward statics: tensions -> configuration")
    _add_design(f)
    f.add_argument("--t1", type=nonnegative, required=True, help="tension of tendon 1 (N)")
    f.add_argument("--t2", type=nonnegative, required=True, help="tension of tendon 2 (N)")
    _add_tip(f)
    f.add_argument("--releasing", action="store_true",
                   help="friction for releasing tendons (default: pulling)")

    i = sub.add_parser("inverse", help="inverse statics: (theta_d, T_d) -> tensions")
    _add_design(i)
    i.add_argument("--theta", type=finite, required=True, help="tip angle theta_d (rad)")
    i.add_argument("--total-tension", type=nonnegative, required=True, help="T_d = T1 + T2 (N)")
    _add_tip(i)

    c = sub.add_parser("critical-force", help="critical tendon force T_BP (analytic, numeric)")
    _add_design(c)
    c.add_argument("--tip-force", type=finite, default=0.0,
                   help="axial tip force (N), positive = compressive")

    s = sub.add_parser("stiffness", help="tip stiffness K_xx, K_yy and the 2x2 compliance")
    _add_design(s)
    s.add_argument("--t1", type=nonnegative, help="tension of tendon 1 (N)")
    s.add_argument("--t2", type=nonnegative, help="tension of tendon 2 (N)")
    s.add_argument("--theta", type=finite, help="commanded tip angle theta_d (rad)")
    s.add_argument("--total-tension", type=nonnegative, help="commanded total tension T_d (N)")
    s.add_argument("--mode", choices=MODES, default="fixed-tensions",
                   help="fixed-tensions (default) or held-angle")

    w = sub.add_parser("sweep", help="forward statics warm-started along a parameter sweep")
    _add_design(w)
    w.add_argument("--vary", choices=VARY, required=True,
                   help="tension-1, tension-2, tension-both (T1 = T2 = value/2) or tip-force")
    w.add_argument("--range", type=finite, nargs=2, metavar=("START", "STOP"), required=True)
    w.add_argument("--step", type=positive, required=True)
    w.add_argument("--t1", type=nonnegative, default=0.0, help="fixed T1 (N) when not varied")
    w.add_argument("--t2", type=nonnegative, default=0.0, help="fixed T2 (N) when not varied")
    _add_tip(w)
    fmt = w.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="CSV rows (default: a table)")

    b = sub.add_parser("bifurcation", help="bifurcation diagram by continuation (+ discovery)")
    _add_design(b)
    b.add_argument("--vary", choices=BIFURCATION_VARY, required=True,
                   help="continuation parameter (tension-both: T1 = T2 = value/2; "
                        "total-tension/theta: inverse statics)")
    b.add_argument("--range", type=finite, nargs=2, metavar=("START", "STOP"), required=True)
    b.add_argument("--t1", type=nonnegative, default=0.0, help="fixed T1 (N) when not varied")
    b.add_argument("--t2", type=nonnegative, default=0.0, help="fixed T2 (N) when not varied")
    b.add_argument("--theta", type=finite, default=0.0, help="fixed theta_d (rad), inverse")
    b.add_argument("--total-tension", type=nonnegative, default=0.0, help="fixed T_d (N), inverse")
    _add_tip(b)
    b.add_argument("--releasing", action="store_true",
                   help="friction for releasing tendons (default: pulling)")
    b.add_argument("--discover", action="store_true",
                   help="find disconnected branches from the paper's 3^n 8^n initial guesses")
    b.add_argument("--discover-at", type=finite, nargs="+", metavar="VALUE",
                   help="parameter values for discovery (default: 7/8 of the range)")
    b.add_argument("--count-at", type=finite, metavar="VALUE",
                   help="report the configurations of the diagram at this parameter value")
    b.add_argument("--out", default=".", help="output folder for diagram.json and diagram.png")
    b.add_argument("--format", choices=("png", "svg"), default="png", help="plot format")
    b.add_argument("--no-plot", action="store_true", help="write diagram.json only")

    d = sub.add_parser("demo", help="a short tour of the model on the paper's 2-disk robot")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    return p


# --------------------------------------------------------------------------- commands
def _cmd_forward(args, out):
    design = _design(args)
    r = forward_statics(design, args.t1, args.t2, _tip_force(args),
                        friction_sign=-1.0 if args.releasing else 1.0)
    stable = stability(design, r).stable if r.converged else None
    data = {"converged": r.converged, "message": r.message, "t1": args.t1, "t2": args.t2,
            "tip": _tip(r.tip), "stable": stable, "residual": r.residual,
            "iterations": r.iterations, "hole_collision": r.hole_collision}
    if args.json:
        return data
    out.append(f"converged   {r.converged} ({r.message})")
    out.append(f"tip         x = {r.tip.x:.6f} m  y = {r.tip.y:.6f} m  "
               f"theta = {r.tip.theta:.6f} rad")
    out.append(f"stable      {stable}")
    out.append(f"residual    {r.residual:.3e} N in {r.iterations} iterations")
    return data


def _cmd_inverse(args, out):
    design = _design(args)
    r = inverse_statics(design, args.theta, args.total_tension, _tip_force(args))
    stable = stability(design, r.configuration).stable if r.converged else None
    data = {"converged": r.converged, "feasible": r.feasible, "message": r.message,
            "t1": r.t1, "t2": r.t2, "tip": _tip(r.tip), "stable": stable,
            "residual": r.residual, "iterations": r.iterations}
    if args.json:
        return data
    out.append(f"converged   {r.converged}, feasible {r.feasible} ({r.message})")
    out.append(f"tensions    t1 = {r.t1:.6f} N  t2 = {r.t2:.6f} N")
    out.append(f"tip         x = {r.tip.x:.6f} m  y = {r.tip.y:.6f} m  "
               f"theta = {r.tip.theta:.6f} rad")
    out.append(f"stable      {stable}")
    return data


def _cmd_critical(args, out):
    design = _design(args)
    r = critical_tension(design, args.tip_force)
    data = {"analytic": r.analytic, "numeric": r.numeric, "multiplicity": r.multiplicity,
            "axial_tip_force": args.tip_force, "message": r.message}
    if args.tip_force == 0.0:
        tf = critical_tip_force(design)
        data["critical_tip_force"] = {"analytic": tf.analytic, "numeric": tf.numeric}
    if args.json:
        return data
    out.append(f"T_BP analytic  {r.analytic:.4f} N   (eq. (13), EI pi^2/(L/n)^2)")
    num = "none" if r.numeric is None else f"{r.numeric:.4f} N"
    out.append(f"T_BP numeric   {num}   (axial tip force {args.tip_force:g} N; {r.message})")
    if "critical_tip_force" in data:
        tf = data["critical_tip_force"]
        out.append(f"tip force      analytic {tf['analytic']:.4f} N, numeric "
                   f"{tf['numeric']:.4f} N   (EI (pi/2L)^2)")
    return data


def _cmd_stiffness(args, out):
    design = _design(args)
    by_t = args.t1 is not None or args.t2 is not None
    by_c = args.theta is not None or args.total_tension is not None
    if by_t == by_c:
        raise UsageError("give either --t1 and --t2, or --theta and --total-tension")
    if by_t and (args.t1 is None or args.t2 is None):
        raise UsageError("argument --t1/--t2: give both tensions")
    if by_c and (args.theta is None or args.total_tension is None):
        raise UsageError("argument --theta/--total-tension: give both")
    if by_t:
        r = tip_stiffness_at(design, t1=args.t1, t2=args.t2, mode=args.mode)
    else:
        r = tip_stiffness_at(design, theta_d=args.theta, total_tension=args.total_tension,
                             mode=args.mode)
    data = {"ok": r.ok, "message": r.message, "mode": r.mode, "kxx": r.kxx, "kyy": r.kyy,
            "compliance": r.compliance.tolist(), "t1": r.t1, "t2": r.t2}
    if args.json:
        return data
    out.append(f"mode        {r.mode} ({r.message})")
    out.append(f"tensions    t1 = {r.t1:.6f} N  t2 = {r.t2:.6f} N")
    out.append(f"K_xx        {r.kxx:.6g} N/m")
    out.append(f"K_yy        {r.kyy:.6g} N/m")
    c = r.compliance
    out.append(f"compliance  [[{c[0, 0]:.6g}, {c[0, 1]:.6g}], [{c[1, 0]:.6g}, {c[1, 1]:.6g}]] m/N")
    return data


def _cmd_sweep(args, out):
    design = _design(args)
    a, b = args.range
    if b < a:
        raise UsageError("argument --range: STOP must be >= START")
    if args.vary != "tip-force" and a < 0:
        raise UsageError("argument --range: tensions must be >= 0")
    count = math.floor((b - a) / args.step + 1e-9) + 1
    if count > 100000:
        raise UsageError("argument --step: more than 100000 points")
    values = a + args.step * np.arange(count)
    rows, x = [], None
    for v in values:
        t1, t2, fmag = args.t1, args.t2, args.tip_force
        if args.vary == "tension-1":
            t1 = v
        elif args.vary == "tension-2":
            t2 = v
        elif args.vary == "tension-both":
            t1 = t2 = v / 2
        else:
            fmag = v
        force = TipForce(abs(fmag), args.tip_angle + (math.pi if fmag < 0 else 0.0))
        r = forward_statics(design, t1, t2, force, x0=x)
        if not r.converged and x is not None:
            r = forward_statics(design, t1, t2, force)  # fall back to a cold start
        if r.converged:
            x = r.x
        stable = stability(design, r).stable if r.converged else None
        rows.append({"parameter": float(v), "converged": r.converged, "x": r.tip.x,
                     "y": r.tip.y, "theta": r.tip.theta, "stable": stable})
    data = {"vary": args.vary, "rows": rows}
    if args.json:
        return data
    if args.csv:
        out.append("parameter,converged,x,y,theta,stable")
        for r in rows:
            stable = "" if r["stable"] is None else int(r["stable"])
            out.append(f"{r['parameter']:.10g},{int(r['converged'])},{r['x']:.10g},"
                       f"{r['y']:.10g},{r['theta']:.10g},{stable}")
    else:
        out.append(f"{args.vary:>14} {'conv':>5} {'x (m)':>10} {'y (m)':>10} "
                   f"{'theta (rad)':>12} {'stable':>7}")
        for r in rows:
            out.append(f"{r['parameter']:14.4f} {r['converged']!s:>5} {r['x']:10.5f} "
                       f"{r['y']:10.5f} {r['theta']:12.5f} {r['stable']!s:>7}")
    return data


def _cmd_demo(args, out):
    design = preset("paper-2disk")
    frictionless = design.with_overrides(friction_coefficient=0.0)
    crit = critical_tension(design)
    fwd = forward_statics(design, 10.0, 0.0)
    fwd_stable = stability(design, fwd).stable
    inv = inverse_statics(frictionless, -math.pi / 4, 13.0)
    k_fixed = tip_stiffness(frictionless, inv.configuration, "fixed-tensions")
    k_held = tip_stiffness(frictionless, inv.configuration, "held-angle", -math.pi / 4)
    data = {
        "design": "paper-2disk",
        "critical_tension": {"analytic": crit.analytic, "numeric": crit.numeric,
                             "multiplicity": crit.multiplicity},
        "forward": {"t1": 10.0, "t2": 0.0, "converged": fwd.converged, "tip": _tip(fwd.tip),
                    "stable": fwd_stable},
        "inverse": {"theta_d": -math.pi / 4, "total_tension": 13.0, "mu": 0.0,
                    "t1": inv.t1, "t2": inv.t2, "tip": _tip(inv.tip)},
        "stiffness": {"fixed_tensions": {"kxx": k_fixed.kxx, "kyy": k_fixed.kyy},
                      "held_angle": {"kxx": k_held.kxx, "kyy": k_held.kyy}},
    }
    if args.json:
        return data
    out.append("tdcr-model demo: the paper's 2-disk prototype (L = 0.4 m, r_d = 13 mm, "
               "E = 169.52 GPa, I = 5.27e-13 m^4)")
    out.append("")
    out.append(f"{'quantity':<44} {'value':>30}")
    out.append("-" * 75)
    rows = [
        ("critical tension T_BP, eq. (13)", f"{crit.analytic:.3f} N"),
        ("critical tension T_BP, from the model", f"{crit.numeric:.3f} N (rank loss "
                                                   f"{crit.multiplicity})"),
        ("forward T1 = 10 N, T2 = 0, mu = 0.19: tip x, y",
         f"{fwd.tip.x * 1e3:.2f}, {fwd.tip.y * 1e3:.2f} mm"),
        ("  tip angle theta(L), stable", f"{fwd.tip.theta:.4f} rad, {fwd_stable}"),
        ("inverse theta_d = -pi/4, T_d = 13 N, mu = 0", f"T1 = {inv.t1:.3f}, T2 = {inv.t2:.3f} N"),
        ("  stiffness, tensions held: K_xx, K_yy", f"{k_fixed.kxx:.2f}, {k_fixed.kyy:.2f} N/m"),
        ("  stiffness, theta(L) and T_d held: K_xx, K_yy",
         f"{k_held.kxx:.2f}, {k_held.kyy:.2f} N/m"),
    ]
    for name, val in rows:
        out.append(f"{name:<44} {val:>30}")
    return data


def _cmd_bifurcation(args, out):
    from pathlib import Path

    from .diagram import build_diagram

    design = _design(args)
    a, b = args.range
    if b <= a:
        raise UsageError("argument --range: STOP must be > START")
    if args.vary in ("tension-1", "tension-2", "tension-both", "tip-force",
                     "total-tension") and a < 0:
        raise UsageError("argument --range: tensions and force magnitudes must be >= 0")
    if args.vary in ("total-tension", "theta") and args.discover:
        raise UsageError("argument --discover: only for forward statics parameters")
    folder = Path(args.out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"argument --out: cannot create {folder}: {exc.strerror}") from None
    show = (not args.json) and sys.stderr.isatty()

    def progress(msg: str) -> None:
        if show:
            print(f"\r\033[K[tdcr-model bifurcation] {msg}", end="", file=sys.stderr,
                  flush=True)

    diagram = build_diagram(design, args.vary, (a, b), t1=args.t1, t2=args.t2,
                            tip_force=args.tip_force, tip_angle=args.tip_angle,
                            friction_sign="releasing" if args.releasing else "pulling",
                            theta_d=args.theta, total_tension=args.total_tension,
                            discover=args.discover, discover_at=args.discover_at,
                            progress=progress)
    if show:
        print("", file=sys.stderr)
    json_path = diagram.save(folder / "diagram.json")
    plot_path = None
    if not args.no_plot:
        from .plot import plot_diagram

        plot_path = plot_diagram(diagram, folder / f"diagram.{args.format}",
                                 shapes_at=args.count_at)
    specials = [{"kind": sp.kind, "parameter": sp.parameter, "theta_tip": sp.theta_tip,
                 "multiplicity": sp.multiplicity, "branch": sp.branch}
                for sp in diagram.special_points]
    data = {"vary": args.vary, "range": [a, b], "branches": len(diagram.branches),
            "special_points": specials, "json": str(json_path),
            "plot": None if plot_path is None else str(plot_path),
            "wall_time_s": diagram.wall_time_s,
            "branch_ends": [list(br.end_reasons) for br in diagram.branches]}
    if args.count_at is not None:
        cfgs = diagram.configurations_at(args.count_at)
        data["configurations"] = {"at": args.count_at, "count": len(cfgs),
                                  "stable": sum(1 for c in cfgs if c.stable),
                                  "theta_tip": [c.theta_tip for c in cfgs],
                                  "is_stable": [c.stable for c in cfgs]}
    if args.json:
        return data
    out.append(f"{len(diagram.branches)} branches in {diagram.wall_time_s:.2f} s; "
               f"wrote {json_path}" + (f" and {plot_path}" if plot_path else ""))
    for k, br in enumerate(diagram.branches):
        out.append(f"  branch {k:2d}: {len(br.parameter):4d} points, {br.origin}; ends: "
                   f"{br.end_reasons[0]} / {br.end_reasons[1]}")
    for sp in specials:
        mult = f" (multiplicity {sp['multiplicity']})" if sp["multiplicity"] > 1 else ""
        out.append(f"  {sp['kind']} at {sp['parameter']:.8g}{mult}, theta(L) = "
                   f"{sp['theta_tip']:+.4f} rad, branch {sp['branch']}")
    if "configurations" in data:
        c = data["configurations"]
        out.append(f"  at {c['at']:g}: {c['count']} configurations, {c['stable']} stable")
    return data


_COMMANDS = {"forward": _cmd_forward, "inverse": _cmd_inverse, "critical-force": _cmd_critical,
             "stiffness": _cmd_stiffness, "sweep": _cmd_sweep, "demo": _cmd_demo,
             "bifurcation": _cmd_bifurcation}


def main(argv: list[str] | None = None) -> int:
    # validation in the core raises ValueError naming the field: a bad argument too
    return run_subcommand("tdcr-model", build_parser(), _COMMANDS, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
