"""The softening planner: K(T_d) curve, command -> setpoints, feasibility, ramps (Sec. V)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.tolerances import (
    CONSTRAINT_REL,
    LIMIT_REL,
    NEWTON_ABS,
    PAPER_FIGURE_REL,
    PLANNED_STIFFNESS_REL,
    PLANNED_TOTAL_ABS_N,
    RAMP_ANGLE_ABS,
    RATE_ROUND_OFF_REL,
    ROUND_OFF_ABS,
    TENSION_ROUND_OFF_N,
    TWO_SOLVES_ABS,
)

from tdcr_model.design import preset
from tdcr_model.statics import forward_statics, minimum_total_tension
from tdcr_model.stiffness import tip_stiffness_at
from tdcr_softening.planner import (
    BEYOND_CRITICAL_MARGIN,
    SetpointRamp,
    SofteningCommand,
    directional_stiffness,
    plan,
    plan_within_limit,
    shared_limit,
    stiffness_curve,
)

THETA = -math.pi / 4


@pytest.fixture(scope="module")
def design():
    return preset("paper-2disk").with_overrides(friction_coefficient=0.0)


@pytest.fixture(scope="module")
def curve(design):
    return stiffness_curve(design, THETA)


def test_curve_spans_min_feasible_to_the_margin_and_falls(curve, design):
    assert curve.t_min == pytest.approx(minimum_total_tension(design, THETA).total_tension)
    assert curve.t_max == pytest.approx(0.95 * design.critical_tension_n, rel=LIMIT_REL)
    kyy = curve.stiffness(math.pi / 2)
    assert np.all(np.diff(kyy) < 0)  # Fig. 16c: K falls with T_d
    # the paper's model values on the curve (Fig. 16c)
    assert np.interp(13.0, curve.total_tension, kyy) == pytest.approx(9.41, rel=PAPER_FIGURE_REL)
    assert np.interp(17.0, curve.total_tension, kyy) == pytest.approx(5.74, rel=PAPER_FIGURE_REL)


def test_plan_hits_the_commanded_stiffness(curve, design):
    p = plan(curve, SofteningCommand(THETA, stiffness=10.0, direction_rad=math.pi / 2))
    assert p.ok, p.message
    assert p.t1 + p.t2 == pytest.approx(p.total_tension, abs=NEWTON_ABS)
    # independent check: the core's stiffness at those tensions
    k = tip_stiffness_at(design, t1=p.t1, t2=p.t2)
    assert k.kyy == pytest.approx(10.0, rel=PLANNED_STIFFNESS_REL)
    assert forward_statics(design, p.t1, p.t2).tip.theta == pytest.approx(THETA, abs=TWO_SOLVES_ABS)
    assert p.stability_margin == pytest.approx(design.critical_tension_n - p.total_tension)


def test_directional_stiffness_matches_the_axes(design):
    k = tip_stiffness_at(design, t1=9.0, t2=3.0)
    assert directional_stiffness(k.compliance, 0.0) == pytest.approx(k.kxx)
    assert directional_stiffness(k.compliance, math.pi / 2) == pytest.approx(k.kyy)


def test_infeasible_commands_give_the_achievable_range(curve):
    p = plan(curve, SofteningCommand(THETA, stiffness=50.0))
    assert not p.ok
    lo, hi = curve.achievable(math.pi / 2)
    assert f"[{lo:.4g}, {hi:.4g}]" in p.message and "achievable" in p.message
    assert not plan(curve, SofteningCommand(THETA, total_tension=30.0)).ok
    assert not plan(curve, SofteningCommand(THETA, total_tension=5.0)).ok
    assert plan(curve, SofteningCommand(THETA, total_tension=15.0)).ok


def test_unreachable_angle_is_rejected(design):
    # theta_d = -pi/4 needs T_d >= 8.88 N: beyond a limit of 0.3 T_BP = 6.6 N
    c = stiffness_curve(design, THETA, margin=0.3)
    assert c.total_tension.size == 0
    p = plan(c, SofteningCommand(THETA, stiffness=5.0))
    assert not p.ok and "infeasible" in p.message and "stability limit" in p.message


@pytest.mark.parametrize("bad", [dict(stiffness=-1.0), dict(stiffness=math.nan),
                                 dict(total_tension=-2.0), dict()])
def test_bad_commands(bad):
    with pytest.raises(ValueError):
        SofteningCommand(THETA, **bad)


def test_ramp_respects_the_rate_and_never_crosses_the_limit(curve, design):
    a = plan(curve, SofteningCommand(THETA, total_tension=10.0))
    b = plan(curve, SofteningCommand(THETA, total_tension=20.0))
    rate, dt = 4.0, 0.05
    ramp = SetpointRamp(design, (THETA, a.total_tension, a.t1, a.t2), b, rate)
    sp = [ramp.setpoint]
    while not ramp.done:
        sp.append(ramp.advance(dt))
        assert len(sp) < 10000
    sp = np.array(sp)
    assert np.max(np.abs(np.diff(sp, axis=0))) <= rate * dt * (1 + RATE_ROUND_OFF_REL)
    assert np.max(sp.sum(axis=1)) <= 20.0 + TENSION_ROUND_OFF_N < 0.95 * design.critical_tension_n
    assert sp[-1] == pytest.approx([b.t1, b.t2], abs=ROUND_OFF_ABS)
    # every setpoint pair is an equilibrium near theta_d (inverse statics along the path)
    for t1, t2 in sp[:: max(1, len(sp) // 8)]:
        assert forward_statics(design, t1, t2).tip.theta == pytest.approx(THETA, abs=RAMP_ANGLE_ABS)


def test_ramp_from_rest_stays_feasible(curve, design):
    target = plan(curve, SofteningCommand(THETA, stiffness=10.0))
    ramp = SetpointRamp(design, (0.0, 0.0, 0.0, 0.0), target, 5.0)
    while not ramp.done:
        t1, t2 = ramp.advance(0.05)
        assert t1 >= -TENSION_ROUND_OFF_N and t2 >= -TENSION_ROUND_OFF_N


def test_shared_limit_follows_the_controller_and_needs_both_to_go_beyond():
    own = shared_limit(0.95, False)
    assert own.factor == 0.95 and "standalone" in own.source
    ctrl = shared_limit(0.95, False, (0.6, False), "/tdcr/tension_controller")
    assert ctrl.factor == 0.6 and ctrl.source == "controller /tdcr/tension_controller"
    assert shared_limit(0.95, True, (0.6, False)).factor == 0.6  # the controller's guard
    assert shared_limit(0.95, False, (0.6, True)).factor == 0.6  # not on its own
    assert shared_limit(0.95, True, (0.6, True)).factor == BEYOND_CRITICAL_MARGIN
    assert shared_limit(0.95, True).factor == BEYOND_CRITICAL_MARGIN
    with pytest.raises(ValueError, match="critical_margin"):
        shared_limit(0.95, False, (math.nan, False))


def test_plan_within_a_lowered_limit_is_re_planned_to_the_limit(curve, design):
    active = plan(curve, SofteningCommand(THETA, total_tension=18.0))
    assert plan_within_limit(curve, active) is active
    t_bp = design.critical_tension_n
    lower = stiffness_curve(design, THETA, margin=0.6)
    p = plan_within_limit(lower, active)
    assert p.ok and "re-planned" in p.message
    assert p.total_tension == pytest.approx(0.6 * t_bp, rel=LIMIT_REL)
    assert p.t1 + p.t2 == pytest.approx(p.total_tension, rel=CONSTRAINT_REL)
    # theta_d needs more than the new limit: not ok, and says why
    tiny = stiffness_curve(design, THETA, margin=0.1)
    assert not plan_within_limit(tiny, active).ok


def test_ramp_position_is_the_equilibrium_of_the_setpoints(curve, design):
    a = plan(curve, SofteningCommand(THETA, total_tension=10.0))
    b = plan(curve, SofteningCommand(-0.5, total_tension=16.0))
    ramp = SetpointRamp(design, (THETA, a.total_tension, a.t1, a.t2), b, 4.0)
    assert ramp.position == pytest.approx((THETA, a.total_tension))
    for _ in range(10):
        t1, t2 = ramp.advance(0.1)
    th, total = ramp.position
    assert total == pytest.approx(t1 + t2, abs=PLANNED_TOTAL_ABS_N)
    assert THETA < th < -0.5
    while not ramp.done:
        ramp.advance(1.0)
    assert ramp.position == pytest.approx((-0.5, b.total_tension))
