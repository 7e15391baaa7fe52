"""``tdcr_analyze``: offline analysis of recorded bags (no ROS graph needed).

Subcommands::

    tdcr_analyze stiffness BAG [--design PRESET] [--window-s S] [--json] [--plot PNG]
    tdcr_analyze tracking BAG [--plot PNG] [--json]
    tdcr_analyze shape BAG|FILE [--topic T] --nodes N [--length-m L] [--tensions T1 T2]

``stiffness`` prints a table per total tension (measured K with its 95 % interval, R^2,
samples, the model's nonlinear prediction at fixed tensions, the error, the linearised
prediction); ``tracking`` setpoint vs measured tension per tendon; ``shape`` the backbone nodes
extracted from a PointCloud2 of a bag or a PLY/CSV/NPY file, and with ``--tensions`` the shape
errors against the model. Bad input exits with code 2 and a one-line message.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from tdcr_model.cli_support import (
    ArgumentParser,
    UsageError,
    nonnegative,
    positive,
    run_subcommand,
)
from tdcr_model.design import PRESETS, preset
from tdcr_model.shape import extract_backbone, load_point_cloud, shape_errors
from tdcr_model.statics import forward_statics

from ..bag import RecordingError
from ..experiment.data import (
    DEFAULT_NAMESPACE,
    ExperimentTopics,
    design_from_parameters,
    read_experiment,
    read_point_clouds,
)
from ..experiment.segments import SETTLE_S, WINDOW_S
from ..experiment.stiffness import TENSION_TOL_N, analyse_stiffness
from ..experiment.tracking import analyse_tracking

PROG = "tdcr_analyze"


def _add_topics(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("topics (relative names are resolved in --namespace)")
    g.add_argument("--namespace", default=DEFAULT_NAMESPACE,
                   help=f"namespace of the topics (default {DEFAULT_NAMESPACE})")
    for role in ("tip_force", "measured_tip", "tension_setpoints", "tendon_tensions",
                 "parameters"):
        g.add_argument(f"--{role.replace('_', '-')}-topic", dest=role, default=role,
                       help=f"default {role}")


def _topics(args) -> ExperimentTopics:
    return ExperimentTopics(args.namespace, args.tip_force, args.measured_tip,
                            args.tension_setpoints, args.tendon_tensions, args.parameters)


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    s = sub.add_parser("stiffness", help="stiffness experiment: K per total tension (Fig. 18)")
    s.add_argument("bag", help="rosbag2 folder (MCAP or sqlite3)")
    s.add_argument("--design", choices=sorted(PRESETS),
                   help="design preset for the model comparison (default: the bag's "
                        "parameter snapshot)")
    s.add_argument("--no-model", action="store_true", help="skip the model comparison")
    s.add_argument("--window-s", type=positive, default=WINDOW_S,
                   help=f"settled window averaged per load segment (s, default {WINDOW_S})")
    s.add_argument("--settle-s", type=nonnegative, default=SETTLE_S,
                   help=f"time before the window a segment needs (s, default {SETTLE_S})")
    s.add_argument("--tension-tol", type=nonnegative, default=TENSION_TOL_N,
                   help=f"total tensions grouped within this (N, default {TENSION_TOL_N})")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", metavar="PNG", help="write the displacement-force figure")
    _add_topics(s)
    t = sub.add_parser("tracking", help="tension setpoints vs measured tensions per tendon")
    t.add_argument("bag")
    t.add_argument("--json", action="store_true")
    t.add_argument("--plot", metavar="PNG", help="write the tracking figure")
    _add_topics(t)
    b = sub.add_parser("shape", help="backbone nodes from a point cloud (bag or file)")
    b.add_argument("source", help="rosbag2 folder with PointCloud2 messages, or a "
                                  ".ply/.csv/.txt/.npy file")
    b.add_argument("--topic", default=f"{DEFAULT_NAMESPACE}/point_cloud",
                   help="PointCloud2 topic in the bag")
    b.add_argument("--index", type=int, default=-1,
                   help="which cloud of the topic (default -1: the last)")
    b.add_argument("--nodes", type=int, required=True, help="number of backbone nodes N")
    b.add_argument("--length-m", type=positive,
                   help="backbone length (m); default: the design's")
    b.add_argument("--design", choices=sorted(PRESETS),
                   help="design preset (default: the bag's parameter snapshot)")
    b.add_argument("--tensions", type=nonnegative, nargs=2, metavar=("T1", "T2"),
                   help="known tensions (N): also the shape errors against the model")
    b.add_argument("--json", action="store_true")
    return parser


def _fmt(v: float, spec: str = ".4g") -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def _stiffness(args, out: list[str]) -> dict:
    data = read_experiment(args.bag, _topics(args))
    result = analyse_stiffness(data, args.design, args.window_s, args.settle_s,
                               args.tension_tol, compare_model=not args.no_model)
    if args.plot:
        from ..experiment.plots import plot_stiffness

        plot_stiffness(result, args.plot, title=Path(args.bag).name)
    out.extend(stiffness_table(result))
    if args.plot:
        out.append(f"wrote {args.plot}")
    return result.as_dict()


def stiffness_table(result) -> list[str]:
    """The lines of the stiffness table of a :class:`StiffnessExperiment` (also printed by
    ``tdcr_experiment stiffness`` at the end of a run)."""
    out = [f"bag {result.path}: {len(result.trials)} trials, "
           f"{sum(s.kept for s in result.segments)} of {len(result.segments)} load "
           f"segments kept; design: {result.design_source}"]
    out.append(f"{'T_t (N)':>8} {'trials':>6} {'n':>4} {'K (N/m)':>9} {'95% CI (N/m)':>19} "
               f"{'R^2':>7} {'K_pred':>9} {'err %':>7} {'K_lin':>9}")
    for g in result.groups:
        ci = (f"[{_fmt(g.fit.confidence[0])}, {_fmt(g.fit.confidence[1])}]"
              if g.fit else "-")
        pred = g.prediction
        out.append(f"{g.total_tension_n:8.3f} {g.trials:6d} {g.forces_n.size:4d} "
                   f"{_fmt(g.stiffness_n_per_m):>9} {ci:>19} "
                   f"{_fmt(g.fit.r_squared, '.5f') if g.fit else '-':>7} "
                   f"{_fmt(pred.stiffness_n_per_m) if pred else '-':>9} "
                   f"{_fmt(g.error_pct, '+.1f'):>7} "
                   f"{_fmt(pred.linearised_n_per_m) if pred else '-':>9}")
        if g.fit is None:
            out.append(f"         no fit: {g.message}")
        if pred is not None and not pred.ok:
            out.append(f"         model: {pred.message}")
    for note in result.notes:
        out.append(f"note: {note}")
    return out


def _tracking(args, out: list[str]) -> dict:
    data = read_experiment(args.bag, _topics(args),
                           require=("tension_setpoints", "tendon_tensions"))
    result = analyse_tracking(data)
    if args.plot:
        from ..experiment.plots import plot_tracking

        plot_tracking(result, args.plot, title=Path(args.bag).name)
    out.append(f"{'tendon':>9} {'setpoints':>9} {'samples':>8} {'mean err (N)':>12} "
               f"{'max |err| (N)':>13} {'std (N)':>8}")
    for td in result.tendons:
        s = td.stats
        out.append(f"{td.name:>9} {td.setpoint_n.size:9d} {td.measured_n.size:8d} "
                   f"{_fmt(s.mean_error_n, '+.4f') if s else '-':>12} "
                   f"{_fmt(s.max_abs_error_n, '.4f') if s else '-':>13} "
                   f"{_fmt(s.std_n, '.4f') if s else '-':>8}")
        if s is None:
            out.append(f"          {td.message}")
    if args.plot:
        out.append(f"wrote {args.plot}")
    return result.as_dict()


def _shape(args, out: list[str]) -> dict:
    source = Path(args.source)
    if not source.exists():
        raise UsageError(f"no such bag or file: {source}")
    design = preset(args.design) if args.design else None
    if source.is_dir():
        clouds = read_point_clouds(source, args.topic)
        if not clouds:
            raise UsageError(f"topic {args.topic} of {source} holds no PointCloud2 message")
        try:
            t_s, points = clouds[args.index]
        except IndexError:
            raise UsageError(f"--index {args.index}: the topic holds {len(clouds)} "
                             "clouds") from None
        if design is None:
            design = design_from_parameters(read_experiment(source, require=()).parameters)
        origin = f"{source} {args.topic} [{args.index}] at {t_s:.3f} s"
    else:
        points = load_point_cloud(source)
        origin = str(source)
    if args.nodes < 1:
        raise UsageError(f"--nodes must be >= 1, got {args.nodes}")
    length = args.length_m or (design.length_m if design else None)
    if length is None:
        raise UsageError("the backbone length is unknown: give --length-m or --design")
    nodes = extract_backbone(points, length, args.nodes)
    out.append(f"{origin}: {points.shape[0]} points, {args.nodes} nodes, L = {length:.6g} m")
    out.append(f"{'node':>4} {'x (m)':>11} {'y (m)':>11}")
    for k, (x, y) in enumerate(nodes):
        out.append(f"{k:4d} {x:11.6f} {y:11.6f}")
    data = {"source": origin, "points": int(points.shape[0]), "length_m": length,
            "nodes": nodes.tolist()}
    if args.tensions:
        if design is None:
            raise UsageError("--tensions needs a design: give --design (or a bag with one)")
        res = forward_statics(design, *args.tensions)
        if not res.converged:
            raise UsageError(f"forward statics at T = {args.tensions} failed: {res.message}")
        bb = res.backbone
        s_nodes = np.linspace(0.0, design.length_m, args.nodes + 1)
        model = np.column_stack([np.interp(s_nodes, bb.s, bb.position[:, 0]),
                                 np.interp(s_nodes, bb.s, bb.position[:, 1])])
        err = shape_errors(nodes, model)
        out.append(f"against the model at T1, T2 = {args.tensions[0]:g}, {args.tensions[1]:g} "
                   f"N: tip error {err.tip_m * 1e3:.3f} mm, shape error "
                   f"{err.shape_m * 1e3:.3f} mm, tip orientation error "
                   f"{math.degrees(err.orientation_rad):.3f} deg")
        data["errors"] = {"tip_m": err.tip_m, "shape_m": err.shape_m,
                          "orientation_rad": err.orientation_rad}
        data["model_nodes"] = model.tolist()
    return data


_COMMANDS = {"stiffness": _stiffness, "tracking": _tracking, "shape": _shape}


def main(argv: list[str] | None = None) -> int:
    # ExperimentError is a ValueError; a file that is not a bag is a RecordingError
    return run_subcommand(PROG, build_parser(), _COMMANDS, argv,
                          usage_errors=(RecordingError, ValueError))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
