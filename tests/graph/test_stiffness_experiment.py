"""The scripted stiffness experiment (issue 8, Sec. V.C, Fig. 16-18).

Pure parts (the plan, ``min``, the tracking check) in milliseconds; then the acceptance test:
``tdcr_experiment stiffness`` on the simulated graph (real processes over DDS) at theta_d =
-pi/4 and T_t = min, 13, 17 N, two trials each. The measured K along the weights' pull agrees
within 5 % with the statics core's nonlinear prediction at the same loads with the tensions
held, recomputed here from ``forward_statics`` and numpy's line fit, and falls with T_t.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support.tolerances import (
    K_TOLERANCE_PCT,
    NEWTON_ABS,
    NONLINEAR_K_REL,
    PLANNED_TOTAL_ABS_N,
    ROUND_OFF_REL,
    SAME_LINEARISATION_REL,
    ULP_ABS,
)

from tdcr_model.design import preset
from tdcr_model.statics import TipForce, forward_statics, minimum_total_tension
from tdcr_model.stiffness import tip_stiffness
from tdcr_softening.experiment import protocol
from tdcr_softening.experiment.data import read_experiment
from tdcr_softening.experiment.stiffness import PAPER_WEIGHTS_G, analyse_stiffness
from tdcr_softening.planner import stiffness_curve

BIN = Path(sys.executable).parent
THETA_D = -math.pi / 4
G = 9.80665
DESIGN = preset("paper-2disk").with_overrides(friction_coefficient=0.0)  # as tdcr_rig runs it


# ---------------------------------------------------------------------------- pure parts
def test_parse_total_accepts_min_offsets_and_numbers_and_names_bad_entries():
    assert protocol.parse_total("min") == ("min", 0.0)
    assert protocol.parse_total("MIN+0.5") == ("min", 0.5)
    assert protocol.parse_total("13") == ("value", 13.0)
    for bad in ("x", "min+y", "-1", "nan", "0"):
        with pytest.raises(ValueError, match="total tension"):
            protocol.parse_total(bad)


def test_min_is_the_minimum_feasible_total_tension_plus_the_margin():
    # independent reference: the statics core's minimum (tendon 2 slack), Sec. V.C
    ref = minimum_total_tension(DESIGN, THETA_D)
    assert ref.converged and ref.t2 == pytest.approx(0.0, abs=NEWTON_ABS)
    curve = stiffness_curve(DESIGN, THETA_D)
    totals = protocol.resolve_totals(["min", "min+0.3", "13", "17"], curve, min_margin_n=0.2)
    assert totals == pytest.approx([ref.total_tension + 0.2, ref.total_tension + 0.5, 13.0,
                                    17.0], abs=NEWTON_ABS)
    with pytest.raises(ValueError, match=r"outside the feasible range \[8\.88"):
        protocol.resolve_totals(["30"], curve)
    with pytest.raises(ValueError, match="at least one"):
        protocol.resolve_totals([], curve)


def test_steps_follow_the_bag_contract():
    plan = protocol.ExperimentPlan(totals_n=(9.0, 13.0), weights_g=(5.0, 2.0), trials=2)
    steps = list(protocol.experiment_steps(plan))
    per_trial = [protocol.Configure, protocol.Unload, protocol.Load, protocol.Load,
                 protocol.Unload, protocol.Straight]
    assert [type(s) for s in steps] == per_trial * 4
    assert [s.total_tension_n for s in steps if isinstance(s, protocol.Configure)] == [9, 9, 13, 13]
    # the reference after the configuration, the weights in increasing mass, off before straight
    assert steps[1].reference and not steps[4].reference
    assert [s.mass_g for s in steps[2:4]] == [2.0, 5.0]
    fx, fy = steps[3].force_n  # 5 g along -y0
    assert fx == pytest.approx(0.0, abs=ULP_ABS) and fy == pytest.approx(-0.005 * G)
    assert plan.hold_s == plan.settle_s + plan.window_s
    assert protocol.ExperimentPlan(totals_n=(9.0,)).weights_g == PAPER_WEIGHTS_G


@pytest.mark.parametrize("kwargs, needle", [
    ({"totals_n": ()}, "totals_n"), ({"totals_n": (1.0,), "trials": 0}, "trials"),
    ({"totals_n": (1.0,), "window_s": 0.0}, "window_s"),
    ({"totals_n": (1.0,), "weights_g": (-2.0,)}, "weights_g"),
    ({"totals_n": (1.0,), "theta_d": math.nan}, "theta_d"),
])
def test_bad_plans_name_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        protocol.ExperimentPlan(**kwargs)


def test_tracking_settled_judges_the_window_mean():
    t = np.arange(0.0, 2.0, 0.01)
    m = np.column_stack([5.0 + 0.05 * np.sin(40 * t), np.full(t.size, 1.0)])
    assert protocol.tracking_settled(t, m, (5.0, 1.0), now_s=2.0, window_s=0.5, tol_n=0.03)
    assert not protocol.tracking_settled(t, m, (5.0, 1.1), now_s=2.0, window_s=0.5, tol_n=0.03)
    assert not protocol.tracking_settled(t[:5], m[:5], (5.0, 1.0), now_s=2.0, window_s=0.5,
                                         tol_n=0.03)


def test_help_and_bad_arguments():
    p = subprocess.run([str(BIN / "tdcr_experiment"), "stiffness", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "--tensions" in p.stdout and "--rig" in p.stdout
    p = subprocess.run([str(BIN / "tdcr_experiment"), "stiffness", "--trials", "0"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--trials" in p.stderr


# ---------------------------------------------------------------------------- acceptance
def _nonlinear_k(t1: float, t2: float, forces_n, counts) -> float:
    """K along -y0 from forward statics at (T1, T2) held, cold-started per load, and numpy's
    line through (|F|, displacement) with each load counted as often as it was measured."""
    base = forward_statics(DESIGN, t1, t2)
    assert base.converged
    d = []
    for f in forces_n:
        r = forward_statics(DESIGN, t1, t2, TipForce(f, -math.pi / 2))
        assert r.converged
        d.append(-(r.tip.y - base.tip.y))  # displacement along the force (-y0)
    slope, _ = np.polyfit(np.repeat(forces_n, counts), np.repeat(d, counts), 1)
    return 1.0 / slope


# ~4 min here (3 tensions x 2 trials x 7 holds of 2.2-8 s: the simulated tensions take 1-3 s,
# longer near the stability limit, to recover from a hung weight), above test.sh's 300 s
# default when the machine is loaded
@pytest.mark.timeout(600)
def test_simulated_experiment_matches_the_nonlinear_model(tmp_path):
    out_json = tmp_path / "result.json"
    bag = tmp_path / "bag"
    cmd = [str(BIN / "tdcr_experiment"), "stiffness", "--trials", "2", "--settle", "1.0",
           "--window", "1.0", "--straight-hold", "0", "--ramp-rate", "10", "--bag", str(bag),
           "--logs", str(tmp_path / "logs"), "--json", str(out_json),
           "--plot", str(tmp_path / "fig18.png")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=420, cwd=tmp_path)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out + "".join(
        f"\n== {f.name}\n{f.read_text()[-3000:]}" for f in (tmp_path / "logs").glob("*.log"))
    result = json.loads(out_json.read_text())
    groups = result["groups"]
    t_min = minimum_total_tension(DESIGN, THETA_D).total_tension
    assert [g["total_tension_n"] for g in groups] == pytest.approx([t_min + 0.2, 13.0, 17.0],
                                                                   abs=PLANNED_TOTAL_ABS_N)
    assert (tmp_path / "fig18.png").stat().st_size > 0
    ks = []
    for g in groups:
        assert g["trials"] == 2, g
        assert len(g["forces_n"]) == 12  # 6 weights x 2 trials, none dropped
        k, k_pred = g["stiffness_n_per_m"], g["prediction"]["stiffness_n_per_m"]
        assert abs(g["error_pct"]) < K_TOLERANCE_PCT, (
            f"T_t = {g['total_tension_n']:.3f} N: K = {k:.4g} N/m vs K_pred = {k_pred:.4g} "
            f"N/m ({g['error_pct']:+.2f} %)\n{out}")
        # the printed report holds the measured, the predicted and the linearised K
        k_lin = g["prediction"]["linearised_n_per_m"]
        line = next(ln for ln in p.stdout.splitlines()
                    if ln.split() and ln.split()[0] == f"{g['total_tension_n']:.3f}")
        assert f"{k:.4g}" in line and f"{k_pred:.4g}" in line and f"{k_lin:.4g}" in line
        ks.append(k)
    assert ks[0] > ks[1] > ks[2], ks  # softening with the total tension (Fig. 16c)

    # independently: the bag analysed again gives the same numbers
    again = analyse_stiffness(read_experiment(bag), window_s=1.0, settle_s=1.0)
    assert [g.stiffness_n_per_m for g in again.groups] == pytest.approx(ks, rel=ROUND_OFF_REL)
    # one group's predictions recomputed from the statics core directly (cold starts, numpy)
    g = again.groups[1]
    t1, t2 = g.setpoints_n
    forces = np.array([w.force_n for w in g.weights])
    assert forces == pytest.approx([w * 1e-3 * G for w in PAPER_WEIGHTS_G], rel=ROUND_OFF_REL)
    k_ref = _nonlinear_k(t1, t2, forces, [w.n for w in g.weights])
    assert g.prediction.stiffness_n_per_m == pytest.approx(k_ref, rel=NONLINEAR_K_REL)
    assert abs(g.stiffness_n_per_m - k_ref) / k_ref < K_TOLERANCE_PCT / 100
    lin = tip_stiffness(DESIGN, forward_statics(DESIGN, t1, t2), "fixed-tensions")
    assert g.prediction.linearised_n_per_m == pytest.approx(1.0 / lin.compliance[1, 1],
                                                            rel=SAME_LINEARISATION_REL)
    assert lin.kyy == pytest.approx(1.0 / lin.compliance[1, 1], rel=SAME_LINEARISATION_REL)


def test_ctrl_c_releases_the_tip_force_and_the_motors_and_closes_the_bag(tmp_path):
    import signal
    import time

    bag = tmp_path / "bag"
    p = subprocess.Popen([str(BIN / "tdcr_experiment"), "stiffness", "--trials", "1",
                          "--settle", "1", "--window", "1", "--bag", str(bag),
                          "--logs", str(tmp_path / "logs")], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, cwd=tmp_path)
    lines = []
    try:
        deadline = time.monotonic() + 180
        for line in p.stdout:  # until the first weight hangs
            lines.append(line)
            if " g (" in line or time.monotonic() > deadline:
                break
        assert any(" g (" in ln for ln in lines), "".join(lines)
        p.send_signal(signal.SIGINT)
        rest, _ = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    out = "".join(lines) + rest
    assert p.returncode == 130, out
    assert "motors released (emergency stop)" in out
    data = read_experiment(bag)  # closed: readable
    assert data.force_n.shape[0] >= 3  # the reference, a weight, the release
    assert np.allclose(data.force_n[-1], 0.0)  # the tip force was released last
    assert np.any(np.linalg.norm(data.force_n, axis=1) > 0.0)


def test_infeasible_tension_is_refused_with_the_feasible_range(tmp_path):
    p = subprocess.run([str(BIN / "tdcr_experiment"), "stiffness", "--tensions", "min", "25",
                        "--bag", str(tmp_path / "bag"), "--logs", str(tmp_path / "logs")],
                       capture_output=True, text=True, timeout=240, cwd=tmp_path)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "outside the feasible range" in p.stderr and "25" in p.stderr
    assert "motors released" in p.stderr
