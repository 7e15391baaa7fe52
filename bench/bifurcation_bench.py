"""Benchmark of multi-start discovery and bifurcation diagrams (src/tdcr_model) against the
naive paper-style approach.

    python bench/bifurcation_bench.py            # table
    python bench/bifurcation_bench.py --json     # the same figures as one JSON object
    python bench/bifurcation_bench.py --quick    # skip the 3-disk discovery (~30 s instead)

Rows (frictionless robots, mu = 0):

* Fig. 11 diagram: the paper-2disk prototype, ``build_diagram(d, "tension-both", (0, 40),
  discover=True, discover_at=[25.0])``; the diagram must hold 9 configurations, 4 of them
  stable, at T_t = 25 N (T1 = T2 = 12.5 N).
* discovery n=2: ``discover(d, 12.5, 12.5)`` on the same robot from the paper's
  3^2 8^2 = 576 guesses; 9 configurations, 4 stable.
* discovery n=3: a 3-disk robot (paper-1disk with num_disks = 3, L = 0.6 m), T1 = T2 = 12.5 N,
  3^3 8^3 = 13,824 guesses; 27 configurations. Timed once (it takes tens of seconds).

Baseline, "the naive approach": the same paper guesses (``paper_guesses``) solved one by one
with the paper-style solver of bench/baseline.py (``baseline_forward(x0=guess)``: RK45 per
subsegment, MINPACK hybr, no load ramp). Solving all of them would take minutes (n = 2) or
hours (n = 3), so a random subset (fixed seed) is solved and timed, and the total is
extrapolated as (mean time per guess) x (number of guesses). The baseline's converged
solutions are compared with the fast configurations by tip position. The baseline does no
duplicate removal and no stability test, so the extrapolation is a lower bound on a naive
discovery. For the diagram row the baseline is that same naive discovery estimate at
T_t = 25 N (the one measurement of the n = 2 row, reused) and nothing else: no continuation,
branch switching or stability of the branches, i.e. a lower bound on a paper-style diagram.

Fast timings are wall-clock around the public calls after a numba warm-up (a discovery and a
diagram on a 1-disk robot); the diagram and n = 2 rows report the median over ``--repeats``
runs, the n = 3 row a single run. A row passes when the fast time meets its target and the
configuration count (and, where given, the number of stable ones) is as expected.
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
from tdcr_model.diagram import build_diagram
from tdcr_model.discovery import discover, paper_guesses

TENSION = 12.5  # N, T1 = T2 for the discovery rows
DIAGRAM_BOUNDS = (0.0, 40.0)  # N, T_t = T1 + T2
DIAGRAM_AT = 25.0  # N, T_t of the diagram's discovery and check (T1 = T2 = 12.5 N)
TARGET_S = {"Fig. 11 diagram": 10.0, "discovery n=2": 3.0, "discovery n=3": 60.0}
EXPECTED = {"Fig. 11 diagram": (9, 4), "discovery n=2": (9, 4), "discovery n=3": (27, None)}
BASELINE_GUESSES = {2: 24, 3: 12}  # random subset of the paper guesses solved by the baseline
MATCH_TOL_M = 1e-6  # a baseline solution is one of the fast configurations within this tip distance


def _timed(fun, *args, **kwargs):
    start = time.perf_counter()
    out = fun(*args, **kwargs)
    return out, time.perf_counter() - start


def _designs() -> tuple[RobotDesign, RobotDesign]:
    two = preset("paper-2disk").with_overrides(friction_coefficient=0.0)
    three = preset("paper-1disk").with_overrides(num_disks=3, length_m=0.6,
                                                 friction_coefficient=0.0)
    if two.friction_coefficient != 0.0 or three.friction_coefficient != 0.0:
        raise RuntimeError("the benchmark designs must be frictionless")
    return two, three


def _warm_up() -> None:
    """First calls compile (or load) the numba kernels; keep them out of the timings."""
    one = preset("paper-1disk")
    discover(one, 10.0, 10.0)
    build_diagram(one, "tension-both", (0.0, 20.0), discover=True, discover_at=[17.5])
    baseline.baseline_forward(**baseline_kwargs(one), t1=1.0, t2=0.0, x0=np.zeros(3),
                              friction_sign=1.0)


# --------------------------------------------------------------------------- baseline
def naive_discovery(design: RobotDesign, k: int, seed: int, fast_configs) -> dict:
    """Solve ``k`` random paper guesses one by one with the baseline; extrapolate to all."""
    guesses = paper_guesses(design, TENSION, TENSION)
    rng = np.random.default_rng(seed)
    picked = np.sort(rng.choice(guesses.shape[0], size=min(k, guesses.shape[0]), replace=False))
    kw = baseline_kwargs(design)
    times, converged, distances = [], 0, []
    for idx in picked:
        b, dt = _timed(baseline.baseline_forward, **kw, t1=TENSION, t2=TENSION, x0=guesses[idx],
                       friction_sign=1.0)
        times.append(dt)
        if b.converged:
            converged += 1
            distances.append(min(math.hypot(c.tip.x - b.tip_x, c.tip.y - b.tip_y)
                                 for c in fast_configs))
    mean = statistics.fmean(times)
    matched = sum(1 for d in distances if d <= MATCH_TOL_M)
    return {"guesses_total": int(guesses.shape[0]), "guesses_solved": len(picked),
            "guess_indices": [int(i) for i in picked], "seed": seed,
            "mean_s_per_guess": mean, "min_s_per_guess": min(times),
            "max_s_per_guess": max(times), "extrapolated_s": mean * guesses.shape[0],
            "converged": converged, "matched_fast": matched,
            "max_tip_distance_m": max(distances) if distances else None}


# --------------------------------------------------------------------------- rows
def _row(name, fast_s, fast_runs, count, n_stable, base: dict, baseline_text: str,
         extra: dict) -> dict:
    want_count, want_stable = EXPECTED[name]
    checks_ok = count == want_count and (want_stable is None or n_stable == want_stable)
    expect = f"{want_count}" + (f"/{want_stable}" if want_stable is not None else "")
    return {"figure": name, "fast_s": fast_s, "fast_runs_s": fast_runs,
            "baseline_s": base["extrapolated_s"], "baseline": baseline_text,
            "baseline_detail": base,
            "ratio": base["extrapolated_s"] / fast_s if fast_s > 0 else math.inf,
            "target": f"<= {TARGET_S[name]:g} s, {expect} configs"
                      + (" (total/stable)" if want_stable is not None else ""),
            "target_s": TARGET_S[name], "configurations": count, "stable": n_stable,
            "expected_configurations": want_count, "expected_stable": want_stable,
            "checks_ok": bool(checks_ok), "pass": bool(checks_ok and fast_s <= TARGET_S[name]),
            **extra}


def bench_discovery(design: RobotDesign, name: str, repeats: int, seed: int) -> dict:
    runs, found = [], None
    for _ in range(repeats):
        found, dt = _timed(discover, design, TENSION, TENSION)
        runs.append(dt)
    base = naive_discovery(design, BASELINE_GUESSES[design.num_disks], seed,
                           found.configurations)
    text = f"{base['guesses_solved']} of {base['guesses_total']:,} guesses, extrapolated"
    return _row(name, statistics.median(runs), runs, found.count, found.n_stable, base, text,
                {"guesses": found.n_guesses, "fast_converged": found.n_converged})


def bench_diagram(design: RobotDesign, repeats: int, naive: dict) -> dict:
    runs, diagram = [], None
    for _ in range(repeats):
        diagram, dt = _timed(build_diagram, design, "tension-both", DIAGRAM_BOUNDS,
                             discover=True, discover_at=[DIAGRAM_AT])
        runs.append(dt)
    configs = diagram.configurations_at(DIAGRAM_AT)
    n_stable = sum(1 for c in configs if c.stable is True)
    text = f"n=2 naive discovery only (T_t = {DIAGRAM_AT:g} N); lower bound"
    return _row("Fig. 11 diagram", statistics.median(runs), runs, len(configs), n_stable, naive,
                text, {"branches": len(diagram.branches),
                       "special_points": len(diagram.special_points),
                       "notes": list(diagram.notes)})


# --------------------------------------------------------------------------- output
def run(repeats: int, quick: bool, seed: int) -> dict:
    t_start = time.perf_counter()
    two, three = _designs()
    _warm_up()
    disc2 = bench_discovery(two, "discovery n=2", repeats, seed)
    rows = [bench_diagram(two, repeats, disc2["baseline_detail"]), disc2]
    if not quick:
        rows.append(bench_discovery(three, "discovery n=3", 1, seed))
    return {"machine": machine_info(), "mu": 0.0, "tension_n": [TENSION, TENSION],
            "repeats": repeats, "quick": quick, "rows": rows,
            "all_pass": all(r["pass"] for r in rows),
            "total_time_s": time.perf_counter() - t_start}


def format_table(report: dict) -> str:
    lines = report_head(f"TDCR bifurcation benchmark (mu = 0, T1 = T2 = {TENSION:g} N; fast: "
                        f"median of {report['repeats']} runs, n=3 once; baseline: naive "
                        "paper-style multi-start)", report["machine"])
    header = ("figure", "fast (s)", "baseline (s)", "ratio (x)", "baseline is", "target",
              "pass/fail", "check")
    body = []
    for r in report["rows"]:
        b = r["baseline_detail"]
        stable = f", {r['stable']} stable" if r["stable"] is not None else ""
        check = f"{r['configurations']} configs{stable}"
        if r["figure"] == "Fig. 11 diagram":
            check += f" at {DIAGRAM_AT:g} N; {r['branches']} branches"
        else:
            check += (f"; fast {r['fast_converged']}/{r['guesses']} conv.; baseline "
                      f"{b['converged']}/{b['guesses_solved']} conv., {b['matched_fast']} on "
                      f"fast configs, {b['mean_s_per_guess']:.2f} s/guess")
        label = r["figure"]
        if r["figure"] != "Fig. 11 diagram":
            label += f" ({r['guesses']:,} guesses)"
        body.append((label, f"{r['fast_s']:.2f}", f"{r['baseline_s']:.0f}",
                     f"{r['ratio']:.0f}", r["baseline"], r["target"],
                     "pass" if r["pass"] else "FAIL", check))
    widths = [max(len(row[i]) for row in (header, *body)) for i in range(len(header))]
    fmt = " | ".join(f"{{:>{w}}}" if i in (1, 2, 3) else f"{{:<{w}}}"
                     for i, w in enumerate(widths))
    lines.append(fmt.format(*header).rstrip())
    lines.append("-+-".join("-" * w for w in widths))
    lines.extend(fmt.format(*row).rstrip() for row in body)
    lines.append("")
    if report["quick"]:
        lines.append("--quick: discovery n=3 skipped")
    lines.append(f"all pass: {report['all_pass']}; total run time {report['total_time_s']:.1f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = bench_parser(__doc__, 3, "runs of the diagram and the n=2 discovery")
    parser.add_argument("--quick", action="store_true", help="skip the 3-disk discovery")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the baseline's random guess subset (default 0)")
    return report_main(parser, argv, lambda args: run(args.repeats, args.quick, args.seed),
                       format_table)


if __name__ == "__main__":
    sys.exit(main())
