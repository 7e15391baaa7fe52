"""Benchmark of the fast TDCR model (src/tdcr_model) against the paper-style baseline.

    python bench/model_bench.py            # table
    python bench/model_bench.py --json     # the same figures as one JSON object

The baseline (bench/baseline.py) does what the paper does: solve_ivp RK45 (rtol 1e-10,
atol 1e-12) per subsegment and scipy.optimize.root (hybr, forward-difference Jacobian); the
stability criterion by central differences (Sec. II.B) and the tip stiffness by a 1e-6 N probe
force (Sec. V.A).

Rows (2-disk prototype of Table I, mu = 0.19 unless stated):

* forward warm: T1 = 0..20 N step 0.5, T2 = 0, each solve warm-started from the previous one
  (the first from the unloaded straight state x = 0).
* forward cold: the same tensions without a warm start (fast: load ramp from the straight rod;
  baseline: its 10-step load ramp, on every 4th tension).
* inverse warm: mu = 0, theta_d = -pi/4, T_d = 9..20 N step 0.5, each warm-started from the
  previous one (the first from an untimed cold solve at T_d = 8.5 N).
* stability: the criterion of eqs. (9)-(11) at 20 nodes per subsegment on 10 configurations of
  the forward sweep (T1 = 2, 4, .., 20 N); the finite-difference baseline on 3 of them.
* stiffness: fixed-tensions tip stiffness at the same 10 configurations; the baseline re-solves
  with the probe force along x0 and y0, warm-started from its unloaded solution.

Timings are wall-clock per call (ms), measured around the public functions. Each fast figure is
the median over ``--repeats`` passes of the median over the points of one pass (the machine may
be shared); the baseline is timed once per point (median over the points). A row passes when the
fast median meets its time target, every solve converged, and the error meets its target where
one is given (tip position 1e-8 m for the forward rows; same stable flags for stability).
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import baseline
import numpy as np

# bench_support puts this checkout's src/tdcr_model first on sys.path (before tdcr_model below)
from bench_support import baseline_kwargs, bench_parser, machine_info, report_head, report_main

from tdcr_model.design import RobotDesign, preset
from tdcr_model.stability import stability
from tdcr_model.statics import forward_statics, inverse_statics
from tdcr_model.stiffness import tip_stiffness

SWEEP_T1 = np.arange(0.0, 20.0 + 1e-9, 0.5)  # N
COLD_BASELINE_STRIDE = 4
INVERSE_THETA = -math.pi / 4.0
INVERSE_TD = np.arange(9.0, 20.0 + 1e-9, 0.5)  # N
INVERSE_SEED_TD = 8.5  # N, untimed cold solve that warm-starts the first point
PROBE_T1 = np.arange(2.0, 20.0 + 1e-9, 2.0)  # N, configurations for stability and stiffness
STABILITY_BASELINE_T1 = (4.0, 12.0, 20.0)  # N, a subset of PROBE_T1
TARGET_MS = {"forward warm": 0.5, "forward warm (predictor)": 0.5, "forward cold": 10.0,
             "inverse warm": 1.0,
             "stability": 10.0, "stiffness": 2.0}
TIP_ERROR_TARGET_M = 1e-8


def _timed(fun, *args, **kwargs):
    start = time.perf_counter()
    out = fun(*args, **kwargs)
    return out, (time.perf_counter() - start) * 1e3


def _median_of_medians(pass_fn, repeats: int):
    """Run ``pass_fn() -> (results, times_ms)`` ``repeats`` times; median of per-pass medians."""
    medians, results = [], None
    for _ in range(repeats):
        results, times = pass_fn()
        medians.append(statistics.median(times))
    return statistics.median(medians), medians, results


def _median_over_calls(fun, calls: list[tuple], repeats: int):
    """:func:`_median_of_medians` of passes that time ``fun(*args)`` for each ``args`` of
    ``calls`` (independent calls, no warm start carried between them)."""
    def one_pass():
        results, times = [], []
        for args in calls:
            out, ms = _timed(fun, *args)
            results.append(out)
            times.append(ms)
        return results, times

    return _median_of_medians(one_pass, repeats)


def _tip_distance(fast_tip, base) -> float:
    return math.hypot(fast_tip.x - base.tip_x, fast_tip.y - base.tip_y)


def _warm_up(design: RobotDesign, frictionless: RobotDesign) -> None:
    """First calls compile (or load) the numba kernels; keep them out of the timings."""
    r = forward_statics(design, 5.0, 0.0)
    forward_statics(design, 5.5, 0.0, x0=r.x)
    stability(design, r)
    tip_stiffness(design, r)
    inverse_statics(frictionless, INVERSE_THETA, 10.0)


# --------------------------------------------------------------------------- rows
def bench_forward(design: RobotDesign, repeats: int) -> tuple[dict, dict, dict, dict]:
    """Forward warm (from x, and from the previous result) and cold rows; also returns the
    warm fast/baseline results by T1."""
    kw = baseline_kwargs(design)

    def warm_pass():
        results, times, x = [], [], np.zeros(3 * design.num_disks)
        for t1 in SWEEP_T1:
            r, ms = _timed(forward_statics, design, float(t1), 0.0, x0=x)
            results.append(r)
            times.append(ms)
            x = r.x
        return results, times

    fast_ms, fast_passes, fast = _median_of_medians(warm_pass, repeats)
    base, base_times, x = [], [], np.zeros(3 * design.num_disks)
    for t1 in SWEEP_T1:
        b, ms = _timed(baseline.baseline_forward, **kw, t1=float(t1), t2=0.0, x0=x,
                       friction_sign=1.0)
        base.append(b)
        base_times.append(ms)
        x = b.x
    base_ms = statistics.median(base_times)
    err = max(_tip_distance(r.tip, b) for r, b in zip(fast, base, strict=True))
    converged = all(r.converged for r in fast) and all(b.converged for b in base)
    warm = _row("forward warm", fast_ms, base_ms, fast_passes, len(SWEEP_T1), len(SWEEP_T1),
                err, "m (tip)", TIP_ERROR_TARGET_M, converged,
                f"<= {TARGET_MS['forward warm']:g} ms, err <= {TIP_ERROR_TARGET_M:g} m")

    def predicted_pass():
        # warm start from the previous *result*: its linearization predicts to first order
        results, times, prev = [], [], None
        for t1 in SWEEP_T1:
            r, ms = _timed(forward_statics, design, float(t1), 0.0, x0=prev)
            results.append(r)
            times.append(ms)
            prev = r
        return results, times

    pred_ms, pred_passes, pred = _median_of_medians(predicted_pass, repeats)
    err = max(_tip_distance(r.tip, b) for r, b in zip(pred, base, strict=True))
    converged = all(r.converged for r in pred)
    predicted = _row("forward warm (predictor)", pred_ms, base_ms, pred_passes, len(SWEEP_T1),
                     len(SWEEP_T1), err, "m (tip)", TIP_ERROR_TARGET_M, converged,
                     f"<= {TARGET_MS['forward warm']:g} ms, err <= {TIP_ERROR_TARGET_M:g} m")

    fast_ms, fast_passes, fast_cold = _median_over_calls(
        forward_statics, [(design, float(t1), 0.0) for t1 in SWEEP_T1], repeats)
    subset = list(range(0, len(SWEEP_T1), COLD_BASELINE_STRIDE))
    cold_base, cold_times = [], []
    for k in subset:
        b, ms = _timed(baseline.baseline_forward, **kw, t1=float(SWEEP_T1[k]), t2=0.0,
                       friction_sign=1.0)
        cold_base.append(b)
        cold_times.append(ms)
    err = max(_tip_distance(fast_cold[k].tip, b) for k, b in zip(subset, cold_base, strict=True))
    converged = all(r.converged for r in fast_cold) and all(b.converged for b in cold_base)
    cold = _row("forward cold", fast_ms, statistics.median(cold_times), fast_passes,
                len(SWEEP_T1), len(subset), err, "m (tip)", TIP_ERROR_TARGET_M, converged,
                f"<= {TARGET_MS['forward cold']:g} ms, err <= {TIP_ERROR_TARGET_M:g} m")
    by_t1 = {float(t1): (r, b) for t1, r, b in zip(SWEEP_T1, fast, base, strict=True)}
    return warm, predicted, cold, by_t1


def bench_inverse(frictionless: RobotDesign, repeats: int) -> dict:
    kw = baseline_kwargs(frictionless)
    seed = inverse_statics(frictionless, INVERSE_THETA, INVERSE_SEED_TD)

    def warm_pass():
        results, times, y = [], [], seed.y
        for td in INVERSE_TD:
            inv, ms = _timed(inverse_statics, frictionless, INVERSE_THETA, float(td), y0=y)
            results.append(inv)
            times.append(ms)
            y = inv.y
        return results, times

    fast_ms, fast_passes, fast = _median_of_medians(warm_pass, repeats)
    base_seed = baseline.baseline_inverse(**kw, theta_d=INVERSE_THETA,
                                          total_tension=INVERSE_SEED_TD)
    y = np.concatenate((base_seed.x, [base_seed.t1, base_seed.t2]))
    base, base_times = [], []
    for td in INVERSE_TD:
        b, ms = _timed(baseline.baseline_inverse, **kw, theta_d=INVERSE_THETA,
                       total_tension=float(td), y0=y)
        base.append(b)
        base_times.append(ms)
        y = np.concatenate((b.x, [b.t1, b.t2]))
    err_t = max(max(abs(f.t1 - b.t1), abs(f.t2 - b.t2)) for f, b in zip(fast, base, strict=True))
    err_tip = max(_tip_distance(f.tip, b) for f, b in zip(fast, base, strict=True))
    converged = all(f.success for f in fast) and all(b.converged for b in base)
    row = _row("inverse warm", fast_ms, statistics.median(base_times), fast_passes,
               len(INVERSE_TD), len(INVERSE_TD), err_t, "N (tension)", None, converged,
               f"<= {TARGET_MS['inverse warm']:g} ms")
    row["tip_error_m"] = err_tip
    return row


def bench_stability(design: RobotDesign, by_t1: dict, repeats: int) -> dict:
    kw = baseline_kwargs(design)
    configs = [by_t1[float(t1)][0] for t1 in PROBE_T1]
    fast_ms, fast_passes, fast = _median_over_calls(stability, [(design, r) for r in configs],
                                                    repeats)
    fast_by_t1 = dict(zip((float(t) for t in PROBE_T1), fast, strict=True))
    base_times, rel, agree = [], 0.0, 0
    for t1 in STABILITY_BASELINE_T1:
        b = by_t1[t1][1]
        bs, ms = _timed(baseline.baseline_stability, **kw, t1=t1, t2=0.0, x=b.x,
                        friction_sign=1.0)
        base_times.append(ms)
        st = fast_by_t1[t1]
        agree += int(st.stable == bs.stable)
        rel = max(rel, float(np.max(np.abs(st.determinant - bs.determinant)
                                    / np.abs(bs.determinant))))
    n_base = len(STABILITY_BASELINE_T1)
    row = _row("stability", fast_ms, statistics.median(base_times), fast_passes, len(configs),
               n_base, rel, "rel (det D)", None, agree == n_base,
               f"<= {TARGET_MS['stability']:g} ms, same flags")
    row["stable_flags_agree"] = f"{agree}/{n_base}"
    row["fast_stable"] = [bool(st.stable) for st in fast]
    return row


def bench_stiffness(design: RobotDesign, by_t1: dict, repeats: int) -> dict:
    kw = baseline_kwargs(design)
    configs = [by_t1[float(t1)][0] for t1 in PROBE_T1]
    fast_ms, fast_passes, fast = _median_over_calls(tip_stiffness,
                                                    [(design, r) for r in configs], repeats)
    base_times, rel_yy, rel_xx, ok = [], 0.0, 0.0, all(k.ok for k in fast)
    for t1, k in zip(PROBE_T1, fast, strict=True):
        b = by_t1[float(t1)][1]
        bk = baseline.baseline_tip_stiffness(**kw, t1=float(t1), t2=0.0, unloaded=b,
                                             friction_sign=1.0)
        base_times.append(bk.wall_time_s * 1e3)
        ok = ok and bk.converged
        rel_yy = max(rel_yy, abs(k.kyy - bk.kyy) / abs(bk.kyy))
        rel_xx = max(rel_xx, abs(k.kxx - bk.kxx) / abs(bk.kxx))
    row = _row("stiffness", fast_ms, statistics.median(base_times), fast_passes, len(configs),
               len(configs), rel_yy, "rel (K_yy)", None, ok,
               f"<= {TARGET_MS['stiffness']:g} ms")
    row["kxx_relative_error"] = rel_xx
    row["kyy_range_n_per_m"] = [min(k.kyy for k in fast), max(k.kyy for k in fast)]
    return row


def _row(name, fast_ms, base_ms, fast_passes, n_fast, n_base, error, error_unit, error_target,
         ok, target_text) -> dict:
    passed = bool(ok and fast_ms <= TARGET_MS[name]
                  and (error_target is None or error <= error_target))
    return {"figure": name, "fast_ms": fast_ms, "baseline_ms": base_ms,
            "speed_up": base_ms / fast_ms if fast_ms > 0 else math.inf,
            "target": target_text, "target_ms": TARGET_MS[name], "pass": passed,
            "error": error, "error_unit": error_unit, "error_target": error_target,
            "checks_ok": bool(ok), "fast_pass_medians_ms": fast_passes,
            "fast_points": n_fast, "baseline_points": n_base}


# --------------------------------------------------------------------------- output
def run(repeats: int) -> dict:
    t_start = time.perf_counter()
    design = preset("paper-2disk")
    frictionless = design.with_overrides(friction_coefficient=0.0)
    _warm_up(design, frictionless)
    warm, predicted, cold, by_t1 = bench_forward(design, repeats)
    rows = [warm, predicted, cold, bench_inverse(frictionless, repeats),
            bench_stability(design, by_t1, repeats), bench_stiffness(design, by_t1, repeats)]
    return {"machine": machine_info(), "design": "paper-2disk", "mu": design.friction_coefficient,
            "repeats": repeats, "rows": rows, "all_pass": all(r["pass"] for r in rows),
            "total_time_s": time.perf_counter() - t_start}


def format_table(report: dict) -> str:
    lines = report_head(f"TDCR model benchmark ({report['design']}, mu = {report['mu']:g}; "
                        f"median of {report['repeats']} pass medians for the fast model)",
                        report["machine"])
    header = ("figure", "fast (ms)", "baseline (ms)", "speed-up (x)", "target", "pass/fail",
              "error vs baseline")
    body = []
    for r in report["rows"]:
        n = f"{r['fast_points']}/{r['baseline_points']} pts"
        err = f"{r['error']:.2e} {r['error_unit']}"
        if r["figure"] == "stability":
            err += f", flags agree {r['stable_flags_agree']}"
        body.append((f"{r['figure']} ({n})", f"{r['fast_ms']:.3f}", f"{r['baseline_ms']:.1f}",
                     f"{r['speed_up']:.0f}", r["target"], "pass" if r["pass"] else "FAIL", err))
    widths = [max(len(row[i]) for row in (header, *body)) for i in range(len(header))]
    fmt = " | ".join(f"{{:<{w}}}" if i in (0, 4, 6) else f"{{:>{w}}}"
                     for i, w in enumerate(widths))
    lines.append(fmt.format(*header))
    lines.append("-+-".join("-" * w for w in widths))
    lines.extend(fmt.format(*row) for row in body)
    lines.append("")
    lines.append(f"all pass: {report['all_pass']}; total run time {report['total_time_s']:.1f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = bench_parser(__doc__, 5, "passes per fast measurement")
    return report_main(parser, argv, lambda args: run(args.repeats), format_table)


if __name__ == "__main__":
    sys.exit(main())
