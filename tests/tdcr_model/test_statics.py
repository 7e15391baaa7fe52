"""Forward and inverse statics against independent references.

References: the closed-form elastica (elastica_reference.py), the paper-style solver
(bench/baseline.py: solve_ivp RK45 + scipy.optimize.root, written separately), exact
symmetries of the model, and the published values of the paper.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from support.tolerances import (
    BASELINE_STATE_ABS,
    BASELINE_TENSION_ABS,
    BASELINE_TIP_ABS,
    CANTILEVER_AGREEMENT,
    COLLISION_CHORD_M,
    FD_JACOBIAN_ABS,
    FD_PARAMETER_ABS,
    FD_REL,
    INVERSE_JACOBIAN_MAX_COND,
    MIRROR_ABS,
    NEWTON_ABS,
    PAPER_FIGURE_REL,
    PAPER_HOLE_COLLISION_ABS_N,
    ROUND_OFF_ABS,
    SOLVE_TIME_LIMIT_S,
    TWO_SOLVES_ABS,
    ULP_ABS,
)

from tdcr_model.statics import (
    TipForce,
    forward_residual,
    forward_statics,
    inverse_residual,
    inverse_statics,
    minimum_total_tension,
    straight_state,
)


# ------------------------------------------------------------------ closed-form elastica
@pytest.mark.parametrize("load", [1.0, 2.0, 5.0])
def test_cantilever_tip_force_matches_closed_form_elastica(one_disk, elastica, load):
    ei, length = one_disk.bending_stiffness, one_disk.length_m
    force = load * ei / length**2
    r = forward_statics(one_disk, 0.0, 0.0, TipForce(force, 0.0))
    assert r.converged, r.message
    x_ref, y_ref, th_ref = elastica.cantilever_tip(force, length, ei)
    assert abs(r.tip.x - x_ref) < CANTILEVER_AGREEMENT
    assert abs(r.tip.y - y_ref) < CANTILEVER_AGREEMENT
    assert abs(r.tip.theta - th_ref) < CANTILEVER_AGREEMENT


# ------------------------------------------------------------------ symmetries
@pytest.mark.parametrize("tension", [1.0, 10.0, 15.0, 21.0])
@pytest.mark.parametrize("name", ["one_disk", "two_disk"])
def test_equal_tensions_below_t_bp_stay_straight(request, name, tension):
    design = request.getfixturevalue(name)
    r = forward_statics(design, tension / 2, tension / 2)
    assert r.converged, r.message
    bb = r.backbone
    assert np.max(np.abs(bb.theta)) < NEWTON_ABS
    assert np.max(np.abs(bb.position[:, 0])) < NEWTON_ABS
    assert r.tip.y == pytest.approx(design.length_m, abs=NEWTON_ABS)
    np.testing.assert_allclose(r.x, straight_state(design, tension), atol=NEWTON_ABS)


@pytest.mark.parametrize("name", ["one_disk", "two_disk", "two_disk_frictionless"])
@pytest.mark.parametrize(("t1", "t2"), [(8.0, 2.0), (15.0, 0.0), (3.0, 4.0)])
def test_swapping_tensions_mirrors_the_shape(request, name, t1, t2):
    design = request.getfixturevalue(name)
    a = forward_statics(design, t1, t2)
    b = forward_statics(design, t2, t1)
    assert a.converged and b.converged
    pa, pb = a.backbone.position, b.backbone.position
    np.testing.assert_allclose(pa[:, 0], -pb[:, 0], atol=MIRROR_ABS)
    np.testing.assert_allclose(pa[:, 1], pb[:, 1], atol=MIRROR_ABS)
    np.testing.assert_allclose(a.backbone.theta, -b.backbone.theta, atol=MIRROR_ABS)
    np.testing.assert_allclose(a.segment_tensions, b.segment_tensions[::-1], atol=MIRROR_ABS)


def test_tendon_one_bends_towards_plus_x(two_disk):
    r = forward_statics(two_disk, 5.0, 0.0)
    assert r.tip.x > 0 and r.tip.theta < 0


def test_pulling_friction_lowers_the_tension_towards_the_tip(two_disk):
    pulled = forward_statics(two_disk, 10.0, 0.0, friction_sign="pulling")
    released = forward_statics(two_disk, 10.0, 0.0, friction_sign="releasing")
    t_pull, t_rel = pulled.segment_tensions[0], released.segment_tensions[0]
    assert t_pull[1] < t_pull[0] < t_rel[1]
    # more friction when pulling -> less bending than frictionless -> more when releasing
    free = forward_statics(two_disk.with_overrides(friction_coefficient=0.0), 10.0, 0.0)
    assert abs(pulled.tip.theta) < abs(free.tip.theta) < abs(released.tip.theta)


def test_compressive_tip_force_convention(one_disk):
    # phi = -pi/2 pushes towards the base: the straight rod carries that compression
    r = forward_statics(one_disk, 0.0, 0.0, TipForce(2.0, -math.pi / 2))
    assert r.converged
    np.testing.assert_allclose(r.internal_forces, [[0.0, -2.0]], atol=ROUND_OFF_ABS)
    assert TipForce.axial(2.0).vector == pytest.approx((0.0, -2.0), abs=ULP_ABS)


# ------------------------------------------------------------------ against the baseline
@pytest.mark.parametrize(("name", "t1", "t2", "force", "angle"), [
    ("one_disk", 10.0, 0.0, 0.0, 0.0),
    ("two_disk", 10.0, 0.0, 0.0, 0.0),
    ("two_disk_frictionless", 10.0, 0.0, 0.0, 0.0),
    ("two_disk", 6.0, 3.0, 0.5, -math.pi / 8),
    ("two_disk_frictionless", 2.0, 9.0, 1.0, 2.0),
])
def test_forward_matches_the_paper_style_baseline(request, baseline, baseline_kwargs, name, t1,
                                                  t2, force, angle):
    design = request.getfixturevalue(name)
    r = forward_statics(design, t1, t2, TipForce(force, angle))
    sign = 1.0 if t1 >= t2 else -1.0  # what 'pulling' resolves to
    b = baseline.baseline_forward(**baseline_kwargs(design), t1=t1, t2=t2, tip_force=force,
                                  tip_angle=angle, friction_sign=sign)
    assert r.converged and b.converged
    assert abs(r.tip.x - b.tip_x) < BASELINE_TIP_ABS
    assert abs(r.tip.y - b.tip_y) < BASELINE_TIP_ABS
    assert abs(r.tip.theta - b.tip_theta) < BASELINE_TIP_ABS
    np.testing.assert_allclose(r.x, b.x, atol=BASELINE_STATE_ABS)


def test_inverse_matches_the_baseline(baseline, baseline_kwargs, two_disk_frictionless):
    d = two_disk_frictionless
    r = inverse_statics(d, -math.pi / 4, 13.0)
    b = baseline.baseline_inverse(**baseline_kwargs(d), theta_d=-math.pi / 4, total_tension=13.0)
    assert r.success and b.converged
    assert r.t1 == pytest.approx(b.t1, abs=BASELINE_TENSION_ABS)
    assert r.t2 == pytest.approx(b.t2, abs=BASELINE_TENSION_ABS)


# ------------------------------------------------------------------ inverse statics
@pytest.mark.parametrize("name", ["one_disk", "two_disk", "two_disk_frictionless"])
@pytest.mark.parametrize(("theta_d", "margin"), [(-math.pi / 4, 4.0), (-math.pi / 8, 8.0),
                                                 (0.5, 2.0), (-1.2, 0.5)])
def test_forward_of_inverse_reproduces_theta_d(request, name, theta_d, margin):
    design = request.getfixturevalue(name)
    total = minimum_total_tension(design, theta_d).total_tension + margin
    inv = inverse_statics(design, theta_d, total)
    assert inv.success, inv.message
    assert inv.t1 + inv.t2 == pytest.approx(total, abs=NEWTON_ABS)
    sign = inv.configuration.friction_sign
    fwd = forward_statics(design, inv.t1, inv.t2, friction_sign=sign)
    assert fwd.converged
    assert abs(fwd.tip.theta - theta_d) < TWO_SOLVES_ABS


def test_inverse_reports_infeasible_tensions(two_disk_frictionless):
    inv = inverse_statics(two_disk_frictionless, -math.pi / 4, 5.0)
    assert inv.converged and not inv.feasible and not inv.success
    assert "t2" in inv.message and "< 0" in inv.message
    assert inv.t2 < 0


def test_minimum_total_tension_for_minus_pi_over_4_is_the_papers(two_disk_frictionless):
    m = minimum_total_tension(two_disk_frictionless, -math.pi / 4)
    assert m.success
    assert m.t2 == pytest.approx(0.0, abs=NEWTON_ABS)
    assert m.total_tension == pytest.approx(8.6, rel=PAPER_FIGURE_REL)  # paper Sec. V.C: 8.6 N
    # just below it, inverse statics is infeasible; just above, feasible
    assert not inverse_statics(two_disk_frictionless, -math.pi / 4, m.total_tension - 0.05).feasible
    assert inverse_statics(two_disk_frictionless, -math.pi / 4, m.total_tension + 0.05).feasible


# ------------------------------------------------------------------ cold starts
@pytest.mark.parametrize("name", ["one_disk", "two_disk"])
def test_cold_start_converges_on_the_branch_of_the_straight_rod(request, name):
    design = request.getfixturevalue(name)
    tensions = np.arange(0.0, 20.0 + 1e-9, 0.5)
    x, warm = None, []
    for t in np.arange(0.0, 20.0 + 1e-9, 0.1):  # fine warm-started sweep: the continuous branch
        r = forward_statics(design, t, 0.0, x0=x)
        assert r.converged
        x = r.x
        warm.append((round(t, 6), r.tip.theta))
    branch = dict(warm)
    for t in tensions:
        r = forward_statics(design, t, 0.0)
        assert r.converged, f"T1 = {t}: {r.message}"
        assert r.tip.theta == pytest.approx(branch[round(t, 6)], abs=TWO_SOLVES_ABS)


# ------------------------------------------------------------------ problem interface
def test_jacobian_and_parameter_derivatives_match_finite_differences(two_disk):
    x = np.array([-1.4, -2.3, -9.7, -1.3, -5.8, -7.2])
    args = (two_disk, 10.0, 2.0, TipForce(0.7, -1.0), (1.0, -1.0))
    lin = forward_residual(two_disk, x, *args[1:])
    for k in range(6):
        h = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        fd = (forward_residual(two_disk, xp, *args[1:], jacobian=False).residual
              - forward_residual(two_disk, xm, *args[1:], jacobian=False).residual) / (2 * h)
        np.testing.assert_allclose(lin.jacobian[:, k], fd, rtol=FD_REL, atol=FD_JACOBIAN_ABS)
    # d/dT1
    h = 1e-5
    rp = forward_residual(two_disk, x, 10.0 + h, 2.0, args[3], args[4], False).residual
    rm = forward_residual(two_disk, x, 10.0 - h, 2.0, args[3], args[4], False).residual
    fd = (rp - rm) / (2 * h)
    np.testing.assert_allclose(lin.parameters[:, 0], fd, rtol=FD_REL, atol=FD_PARAMETER_ABS)
    # d/dmu via a design change
    d2 = two_disk.with_overrides(friction_coefficient=0.19 + h)
    d1 = two_disk.with_overrides(friction_coefficient=0.19 - h)
    fd = (forward_residual(d2, x, *args[1:], jacobian=False).residual
          - forward_residual(d1, x, *args[1:], jacobian=False).residual) / (2 * h)
    np.testing.assert_allclose(lin.parameters[:, 5], fd, rtol=FD_REL, atol=FD_PARAMETER_ABS)


def test_inverse_residual_rows(two_disk_frictionless):
    d = two_disk_frictionless
    inv = inverse_statics(d, -0.6, 12.0)
    lin = inverse_residual(d, inv.y, -0.6, 12.0)
    assert np.max(np.abs(lin.residual)) < NEWTON_ABS
    assert lin.jacobian.shape == (8, 8)
    assert np.linalg.cond(lin.jacobian) < INVERSE_JACOBIAN_MAX_COND


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(("kwargs", "field"), [
    ({"t1": math.nan, "t2": 0.0}, "t1"), ({"t1": 1.0, "t2": -1.0}, "t2"),
    ({"t1": 1.0, "t2": math.inf}, "t2"),
])
def test_bad_tensions_name_the_field(two_disk, kwargs, field):
    with pytest.raises(ValueError, match=field):
        forward_statics(two_disk, **kwargs)


def test_bad_warm_start_and_angles(two_disk):
    with pytest.raises(ValueError, match="x0"):
        forward_statics(two_disk, 1.0, 0.0, x0=[0.0, 1.0])
    with pytest.raises(ValueError, match="theta_d"):
        inverse_statics(two_disk, math.nan, 10.0)
    with pytest.raises(ValueError, match="magnitude_n"):
        TipForce(math.nan, 0.0)
    with pytest.raises(ValueError, match="friction_sign"):
        forward_statics(two_disk, 1.0, 0.0, friction_sign="sideways")


def test_non_convergent_case_returns_within_a_second(two_disk):
    t = time.perf_counter()
    r = forward_statics(two_disk, 10.0, 0.0, x0=[1e4, 1e6, -1e6, 1e4, -1e6, 1e6])
    assert time.perf_counter() - t < SOLVE_TIME_LIMIT_S
    assert not r.converged
    assert r.message
    t = time.perf_counter()
    r = forward_statics(two_disk, 10.0, 0.0, time_limit_s=1e-4)
    assert time.perf_counter() - t < SOLVE_TIME_LIMIT_S
    assert not r.converged and "time limit" in r.message


def test_single_tendon_branch_ends_where_the_tendon_holes_collide(one_disk):
    # Sec. III.A: the stable part of Branch 1 ends at T1 = 46 N, where the end disk's hole
    # meets the base hole (configuration 5 of Fig. 3): the chord length goes through zero
    r, rows = None, []
    for t in np.arange(44.0, 47.0, 0.02):
        r = forward_statics(one_disk, t, 0.0, x0=r)
        assert r.converged
        rows.append((r.min_chord_m, t, r.hole_collision))
    chord, t_min, flagged = min(rows)
    assert t_min == pytest.approx(46.0, abs=PAPER_HOLE_COLLISION_ABS_N)
    assert chord < COLLISION_CHORD_M and flagged
    assert not forward_statics(one_disk, 30.0, 0.0).hole_collision
