"""Continuation, LP/BP detection and branch switching against the paper's diagrams and
independent computations (the extended system of a fold solved with scipy, the model's own
critical-force search, inverse statics point by point)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import root
from support.tolerances import (
    BRANCH_POINT_ABS_N,
    CONTINUATION_END_LAM_ABS,
    CONTINUATION_END_T2_ABS,
    CONTINUATION_POINT_ABS,
    FD_REL,
    FD_TIP_FORCE_ABS,
    FOLD_ROOT_XTOL,
    INVERSE_ANGLE_ABS,
    LIMIT_POINT_ABS,
    MIRROR_REL,
    NEWTON_ABS,
    ONE_SUBSEGMENT_THETA_ABS,
    PAPER_DIGITS_REL,
    PAPER_LIMIT_POINT_REL,
    PAPER_TIP_FORCE_T_BP_REL,
    ROUND_OFF_ABS,
    SHAPE_ZERO_ABS,
    T_BP_DECIMALS_ABS_N,
    TWO_SOLVES_ABS,
)

from tdcr_model.continuation import continue_branch
from tdcr_model.critical import critical_tension
from tdcr_model.diagram import BifurcationDiagram, build_diagram
from tdcr_model.problems import ForwardProblem, InverseProblem
from tdcr_model.statics import (
    TipForce,
    forward_residual,
    forward_statics,
    inverse_statics,
    minimum_total_tension,
)


def _branch_two_start(design, t1):
    """A configuration of Branch 2 (bent towards -x0 although tendon 1 pulls, Fig. 3)."""
    total = t1
    umax = design.hole_distance_m * total / design.bending_stiffness
    for u in (umax, 0.0, -umax):
        for k in range(8):
            g = k * math.pi / 4
            r = forward_statics(design, t1, 0.0, x0=[u, total * math.cos(g),
                                                    total * math.sin(g)], time_limit_s=0.2)
            if r.converged and r.tip.theta > 0.5:
                return r
    raise AssertionError("no Branch 2 configuration found")


# ------------------------------------------------------------------ Fig. 6: pitchfork
@pytest.fixture(scope="module")
def fig6(one_disk):
    return build_diagram(one_disk, "tension-both", (0.0, 40.0))


def test_fig6_supercritical_pitchfork_at_t_bp(fig6):
    bps = [sp for sp in fig6.special_points if sp.kind == "BP"]
    assert len(bps) == 1
    assert bps[0].parameter == pytest.approx(22.04, rel=PAPER_DIGITS_REL)
    # independent: the singular-value search of tdcr_model.critical on the straight state
    assert bps[0].parameter == pytest.approx(critical_tension(fig6.design).numeric,
                                             abs=BRANCH_POINT_ABS_N)
    straight = fig6.branches[0]
    below = [st for lam, st in zip(straight.parameter, straight.stable, strict=True)
             if lam < 21.5]
    above = [st for lam, st in zip(straight.parameter, straight.stable, strict=True)
             if lam > 22.6]
    assert all(below) and not any(above)
    assert np.max(np.abs(straight.theta_tip)) < NEWTON_ABS


def test_fig6_two_stable_buckled_and_one_unstable_straight_above_t_bp(fig6):
    cfgs = fig6.configurations_at(25.0)
    assert len(cfgs) == 3
    th = [c.theta_tip for c in cfgs]
    assert th[0] == pytest.approx(-th[2], rel=MIRROR_REL) and abs(th[1]) < NEWTON_ABS
    assert [c.stable for c in cfgs] == [True, False, True]
    assert len(fig6.configurations_at(15.0)) == 1


def test_two_disk_branch_point_has_multiplicity_two(two_disk_frictionless):
    dg = build_diagram(two_disk_frictionless, "tension-both", (0.0, 30.0))
    bps = [sp for sp in dg.special_points if sp.kind == "BP"]
    assert bps and bps[0].parameter == pytest.approx(22.04, rel=PAPER_DIGITS_REL)
    assert bps[0].multiplicity == 2  # every subsegment buckles at once
    # branch switching follows the emanating branches: S-shapes and one-subsegment shapes
    cfgs = dg.configurations_at(25.0)
    s_shapes = [c for c in cfgs if abs(c.theta_tip) < SHAPE_ZERO_ABS and c.stable]
    assert len(s_shapes) == 2
    assert sum(1 for c in cfgs if abs(abs(c.theta_tip) - 1.98) < ONE_SUBSEGMENT_THETA_ABS) == 4


# ------------------------------------------------------------------ Fig. 3: limit point
@pytest.fixture(scope="module")
def branch_two(one_disk):
    start = _branch_two_start(one_disk, 35.0)
    problem = ForwardProblem(one_disk, "tension-1")
    return problem, continue_branch(problem, start.x, 35.0, -1.0, (0.0, 50.0))


def test_fig3_branch_two_has_a_limit_point_at_29_3_n(branch_two):
    _, run = branch_two
    lps = [sp for sp in run.special if sp.kind == "LP"]
    assert len(lps) == 1
    assert lps[0].lam == pytest.approx(29.3, rel=PAPER_LIMIT_POINT_REL)
    # stable on one side, unstable on the other
    k = lps[0].index
    assert {run.points[k].stable, run.points[k + 1].stable} == {True, False}
    # above the LP three configurations exist for the same T1, one of them unstable
    lam = np.array([p.lam for p in run.points])
    assert np.sum(np.diff(np.sign(lam - 35.0)) != 0) + 1 >= 2  # Branch 2 crosses 35 N twice


def test_limit_point_is_located_to_1e8(branch_two, one_disk):
    _, run = branch_two
    lp = next(sp for sp in run.special if sp.kind == "LP")

    # independent: the fold's extended system g(x, T) = 0, J(x, T) v = 0, |v| = 1
    def extended(z):
        x, t, v = z[:3], z[3], z[4:7]
        lin = forward_residual(one_disk, x, t, 0.0)
        return np.concatenate([lin.residual, lin.jacobian @ v, [v @ v - 1.0]])

    lin = forward_residual(one_disk, lp.y, lp.lam, 0.0)
    _, _, vt = np.linalg.svd(lin.jacobian)
    sol = root(extended, np.concatenate([lp.y, [lp.lam], vt[-1]]), method="hybr",
               options={"xtol": FOLD_ROOT_XTOL})
    assert sol.success
    assert lp.lam == pytest.approx(sol.x[3], abs=LIMIT_POINT_ABS)


# ------------------------------------------------------------------ Fig. 7b: tip force
def test_fig7b_branch_point_moves_with_the_axial_tip_force(one_disk):
    values = []
    for force in (0.0, 2.0, 4.0):
        dg = build_diagram(one_disk, "tension-both", (0.0, 30.0), tip_force=force,
                           tip_angle=-math.pi / 2)
        bp = next(sp for sp in dg.special_points if sp.kind == "BP")
        values.append(bp.parameter)
    assert values[1] == pytest.approx(15.43, rel=PAPER_TIP_FORCE_T_BP_REL)
    assert values[0] > values[1] > values[2]
    # and the tip force alone buckles it at 5.51 N: BP of the tip-force continuation
    dg = build_diagram(one_disk, "tip-force", (0.0, 8.0), tip_angle=-math.pi / 2)
    bp = next(sp for sp in dg.special_points if sp.kind == "BP")
    assert bp.parameter == pytest.approx(5.51, rel=PAPER_DIGITS_REL)


def test_friction_does_not_move_the_branch_point(two_disk):
    for mu in (0.0, 0.1, 0.19):
        d = two_disk.with_overrides(friction_coefficient=mu)
        dg = build_diagram(d, "tension-both", (0.0, 26.0))
        bp = next(sp for sp in dg.special_points if sp.kind == "BP")
        assert bp.parameter == pytest.approx(22.043, abs=T_BP_DECIMALS_ABS_N)


# ------------------------------------------------------------------ inverse continuation
def test_inverse_continuation_matches_inverse_statics(two_disk_frictionless):
    d = two_disk_frictionless
    start = inverse_statics(d, -math.pi / 4, 13.0)
    problem = InverseProblem(d, "total-tension", theta_d=-math.pi / 4)
    run = continue_branch(problem, start.y, 13.0, +1.0, (9.0, 20.0))
    assert run.end_reason == "parameter bound"
    for pt in run.points[::3]:
        ref = inverse_statics(d, -math.pi / 4, pt.lam)
        assert pt.y[-2] == pytest.approx(ref.t1, abs=TWO_SOLVES_ABS)
        assert pt.monitor["theta_tip"] == pytest.approx(-math.pi / 4, abs=INVERSE_ANGLE_ABS)
    down = continue_branch(problem, start.y, 13.0, -1.0, (0.0, 20.0))
    assert down.end_reason == "negative tension"  # T2 -> 0 near the paper's 8.6 N
    # it ends exactly where T2 = 0: the minimum feasible T_d (paper: 8.6 N)
    assert down.points[-1].y[-1] == pytest.approx(0.0, abs=CONTINUATION_END_T2_ABS)
    t_min = minimum_total_tension(d, -math.pi / 4).total_tension
    assert down.points[-1].lam == pytest.approx(t_min, abs=CONTINUATION_END_LAM_ABS)


# ------------------------------------------------------------------ result object
def test_diagram_json_round_trip(fig6, tmp_path):
    path = fig6.save(tmp_path / "diagram.json")
    back = BifurcationDiagram.load(path)
    assert back.vary == fig6.vary and back.design == fig6.design
    assert len(back.branches) == len(fig6.branches)
    for a, b in zip(back.branches, fig6.branches, strict=True):
        np.testing.assert_array_equal(a.parameter, b.parameter)
        np.testing.assert_array_equal(a.states, b.states)
        assert a.stable == b.stable
    assert [sp.parameter for sp in back.special_points] == \
        [sp.parameter for sp in fig6.special_points]
    assert len(back.configurations_at(25.0)) == 3


def test_bad_diagram_arguments(one_disk):
    with pytest.raises(ValueError, match="vary"):
        build_diagram(one_disk, "tension-3", (0.0, 1.0))
    with pytest.raises(ValueError, match="bounds"):
        build_diagram(one_disk, "tension-1", (5.0, 1.0))
    with pytest.raises(ValueError, match="not a tdcr"):
        BifurcationDiagram.from_dict({"format": "other"})


def test_tip_force_parameter_derivative_is_consistent(one_disk):
    # r_lam of the tip-force problem equals d/dF_e of the residual along phi
    problem = ForwardProblem(one_disk, "tip-force", t1=5.0, tip_force=TipForce(0.0, 0.7))
    x = forward_statics(one_disk, 5.0, 0.0, TipForce(1.0, 0.7)).x
    _, _, r_lam = problem.linearize(x, 1.0)
    h = 1e-6
    fd = (problem.residual(x, 1.0 + h) - problem.residual(x, 1.0 - h)) / (2 * h)
    np.testing.assert_allclose(r_lam, fd, rtol=FD_REL, atol=FD_TIP_FORCE_ABS)


@pytest.mark.parametrize(("vary", "lo", "hi"), [("disk-radius", 0.008, 0.02),
                                              ("friction", 0.0, 0.3)])
def test_design_parameter_continuation_matches_forward_statics(two_disk, vary, lo, hi):
    problem = ForwardProblem(two_disk, vary, t1=8.0, t2=1.0, friction_sign=1.0)
    start_design = two_disk.with_overrides(**({"hole_distance_m": lo} if vary == "disk-radius"
                                              else {"friction_coefficient": lo}))
    start = forward_statics(start_design, 8.0, 1.0, friction_sign=1.0)
    run = continue_branch(problem, start.x, lo, +1.0, (lo, hi))
    assert run.end_reason == "parameter bound"
    assert run.points[-1].lam == pytest.approx(hi, abs=ROUND_OFF_ABS)
    for pt in run.points[:: max(1, len(run.points) // 4)]:
        d = problem.design_at(pt.lam)
        ref = forward_statics(d, 8.0, 1.0, friction_sign=1.0)
        np.testing.assert_allclose(pt.y, ref.x, atol=CONTINUATION_POINT_ABS)
