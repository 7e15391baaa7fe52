"""Sanity checks of the paper-style baseline solver (bench/baseline.py) on its own.

Analytic twins: the straight solution for equal tensions, mirror symmetry, and the closed-form
cantilever elastica (tests/support/elastica.py) for a pure tip force. The
finite-difference stability criterion and the probe-force tip stiffness of the baseline are
checked against the fast model (exact variational equations / linearisation), which they must
reproduce to the finite-difference accuracy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import references
from support.tolerances import (
    ABSOLUTE_ONLY,
    BASELINE_RESIDUAL_ABS,
    CANTILEVER_AGREEMENT,
    DETERMINANT_RTOL,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
    STIFFNESS_RTOL,
    TWO_SOLVES_ABS,
)

from tdcr_model.design import preset
from tdcr_model.stability import stability
from tdcr_model.statics import forward_statics
from tdcr_model.stiffness import tip_stiffness

baseline = references.baseline
elastica_reference = references.elastica

E_PA = 169.52e9  # Table I
I_M4 = 5.27e-13  # Table I (5.27e-1 mm^4)
ONE_DISK = {"length": 0.2, "n_disks": 1, "r_d": 0.0136, "E": E_PA, "I": I_M4, "mu": 0.0}
TWO_DISKS = {"length": 0.4, "n_disks": 2, "r_d": 0.013, "E": E_PA, "I": I_M4, "mu": 0.19}



@pytest.mark.parametrize("design", [ONE_DISK, TWO_DISKS, {**TWO_DISKS, "n_disks": 4}])
@pytest.mark.parametrize("tension", [1.0, 10.0])
def test_equal_tensions_keep_the_backbone_straight(design: dict, tension: float) -> None:
    result = baseline.baseline_forward(**design, t1=tension, t2=tension)
    assert result.converged, result.message
    expected = np.tile([0.0, 0.0, -2.0 * tension], design["n_disks"])
    np.testing.assert_allclose(result.x, expected, rtol=ABSOLUTE_ONLY, atol=BASELINE_RESIDUAL_ABS)
    assert result.tip_x == pytest.approx(0.0, abs=ROUND_OFF_ABS)
    assert result.tip_y == pytest.approx(design["length"], abs=ROUND_OFF_ABS)
    assert result.tip_theta == pytest.approx(0.0, abs=ROUND_OFF_ABS)


def test_straight_solution_has_zero_residual() -> None:
    """The residual itself (no solver) vanishes at the straight state for T1 = T2."""
    design = baseline.validate_design(0.4, 3, 0.013, E_PA, I_M4, 0.19)
    x = np.tile([0.0, 0.0, -14.0], 3)
    residual, theta_tip = baseline.forward_residual(x, design, (7.0, 7.0), np.zeros(2),
                                                    np.ones(2))
    np.testing.assert_allclose(residual, 0.0, atol=ROUND_OFF_ABS)
    assert theta_tip == 0.0


def test_single_tendon_tip_curvature_of_straight_state() -> None:
    """Only T1 = T (1 disk) at the straight state: u(L^-) = -r_d T / EI, so the tip row of the
    residual is u(0) + r_d T / EI for the straight guess u = 0 (here evaluated at u = 0)."""
    design = baseline.validate_design(0.2, 1, 0.0136, E_PA, I_M4, 0.0)
    residual, _ = baseline.forward_residual(np.array([0.0, 0.0, -10.0]), design, (10.0, 0.0),
                                            np.zeros(2), np.ones(2))
    ei = E_PA * I_M4
    assert residual[0] == pytest.approx(0.0136 * 10.0 / ei, rel=ROUND_OFF_REL)
    np.testing.assert_allclose(residual[1:], 0.0, atol=ROUND_OFF_ABS)


@pytest.mark.parametrize(("design", "mirrored_friction_sign"), [
    (ONE_DISK, 1.0),
    ({**TWO_DISKS, "mu": 0.0}, 1.0),
    # Eq. (4) uses the signed normal force (> 0 for bending towards +x0), so with friction the
    # mirror image of (t1, t2, mu') is (t2, t1, -mu').
    (TWO_DISKS, -1.0),
])
def test_mirror_symmetry(design: dict, mirrored_friction_sign: float) -> None:
    left = baseline.baseline_forward(**design, t1=8.0, t2=2.0)
    right = baseline.baseline_forward(**design, t1=2.0, t2=8.0,
                                      friction_sign=mirrored_friction_sign)
    assert left.converged and right.converged
    assert left.tip_theta < 0.0 < right.tip_theta
    assert right.tip_x == pytest.approx(-left.tip_x, abs=BASELINE_RESIDUAL_ABS)
    assert right.tip_y == pytest.approx(left.tip_y, abs=BASELINE_RESIDUAL_ABS)
    assert right.tip_theta == pytest.approx(-left.tip_theta, abs=BASELINE_RESIDUAL_ABS)


def test_pure_tip_force_matches_closed_form_elastica() -> None:
    """1 disk, no tension, dead tip force P along +x0 with P L^2 / EI = 1."""
    length = 0.2
    ei = E_PA * I_M4
    force = 1.0 * ei / length**2
    result = baseline.baseline_forward(**ONE_DISK, t1=0.0, t2=0.0, tip_force=force,
                                       tip_angle=0.0)
    assert result.converged, result.message
    x_ref, y_ref, theta_ref = elastica_reference.cantilever_tip(force, length, ei)
    assert result.tip_x == pytest.approx(x_ref, abs=CANTILEVER_AGREEMENT)
    assert result.tip_y == pytest.approx(y_ref, abs=CANTILEVER_AGREEMENT)
    assert result.tip_theta == pytest.approx(theta_ref, abs=CANTILEVER_AGREEMENT)


def test_one_disk_prototype_single_tendon() -> None:
    """Paper's 1-disk prototype, T1 = 10 N, T2 = 0: bends towards +x0 (tip printed)."""
    result = baseline.baseline_forward(**ONE_DISK, t1=10.0, t2=0.0)
    print(f"1-disk T1=10 N: tip_x={result.tip_x!r} m, tip_y={result.tip_y!r} m, "
          f"tip_theta={result.tip_theta!r} rad, x={result.x.tolist()!r}")
    assert result.converged, result.message
    assert result.tip_theta < 0.0
    assert result.tip_x > 0.0
    assert 0.0 < result.tip_y < ONE_DISK["length"]


@pytest.mark.parametrize("mu", [0.0, 0.19])
def test_first_subsegment_depends_only_on_the_first_chord(mu: float) -> None:
    """Global equilibrium of the tendon: the loads of all disks telescope to the base pull
    -T1 a_{1,1}, so n(0^+) and m(0^+) depend only on the first chord, which depends only on the
    first subsegment. The first subsegment of a 2-disk robot (any mu) is thus that of a 1-disk
    robot of half the length."""
    two = baseline.baseline_forward(**{**TWO_DISKS, "mu": mu}, t1=10.0, t2=0.0)
    one = baseline.baseline_forward(**{**TWO_DISKS, "length": 0.2, "n_disks": 1}, t1=10.0,
                                    t2=0.0)
    assert two.converged and one.converged
    np.testing.assert_allclose(two.x[:3], one.x, rtol=ABSOLUTE_ONLY, atol=TWO_SOLVES_ABS)


def test_warm_start_reproduces_cold_start() -> None:
    cold = baseline.baseline_forward(**TWO_DISKS, t1=10.0, t2=0.0)
    neighbour = baseline.baseline_forward(**TWO_DISKS, t1=9.5, t2=0.0)
    warm = baseline.baseline_forward(**TWO_DISKS, t1=10.0, t2=0.0, x0=neighbour.x)
    assert cold.converged and warm.converged
    np.testing.assert_allclose(warm.x, cold.x, rtol=ABSOLUTE_ONLY, atol=TWO_SOLVES_ABS)


def test_inverse_reaches_target_and_agrees_with_forward() -> None:
    design = {**TWO_DISKS, "mu": 0.0}
    theta_d, total = -math.pi / 4.0, 13.0
    inverse = baseline.baseline_inverse(**design, theta_d=theta_d, total_tension=total)
    assert inverse.converged, inverse.message
    assert inverse.tip_theta == pytest.approx(theta_d, abs=BASELINE_RESIDUAL_ABS)
    assert inverse.t1 + inverse.t2 == pytest.approx(total, abs=BASELINE_RESIDUAL_ABS)
    forward = baseline.baseline_forward(**design, t1=inverse.t1, t2=inverse.t2, x0=inverse.x)
    assert forward.converged
    assert forward.tip_theta == pytest.approx(theta_d, abs=BASELINE_RESIDUAL_ABS)


def test_invalid_arguments_are_rejected_by_name() -> None:
    with pytest.raises(ValueError, match="n_disks"):
        baseline.baseline_forward(**{**ONE_DISK, "n_disks": 0}, t1=1.0, t2=0.0)
    with pytest.raises(ValueError, match="x0"):
        baseline.baseline_forward(**ONE_DISK, t1=1.0, t2=0.0, x0=np.zeros(6))
    with pytest.raises(ValueError, match="friction_sign"):
        baseline.baseline_forward(**ONE_DISK, t1=1.0, t2=0.0, friction_sign=0.5)


# --------------------------------------------------------------------------- vs the fast model
def test_finite_difference_stability_matches_fast_criterion() -> None:
    """Sec. II.B, eqs. (9)-(11), by central differences and RK45 (baseline) against the exact
    variational criterion (fast): 2-disk prototype, mu = 0.19, T1 = 10 N, T2 = 0 (stable)."""
    design = preset("paper-2disk")
    assert design.friction_coefficient == TWO_DISKS["mu"]
    fast = stability(design, forward_statics(design, 10.0, 0.0))
    ref_config = baseline.baseline_forward(**TWO_DISKS, t1=10.0, t2=0.0, friction_sign=1.0)
    ref = baseline.baseline_stability(**TWO_DISKS, t1=10.0, t2=0.0, x=ref_config.x,
                                      friction_sign=1.0)
    assert ref.stable and fast.stable
    assert ref.determinant.shape == (2 * baseline.STABILITY_NODES_PER_SEGMENT,)
    np.testing.assert_allclose(ref.s, fast.s, rtol=ABSOLUTE_ONLY, atol=ROUND_OFF_ABS)
    np.testing.assert_allclose(fast.determinant, ref.determinant, rtol=DETERMINANT_RTOL)


def test_finite_difference_stability_flags_the_buckled_straight_rod() -> None:
    """Straight rod with T1 = T2 = 12 N (24 N > T_BP = EI pi^2 / (L/2)^2 = 22 N) is unstable."""
    design = preset("paper-2disk")
    x = np.array([0.0, 0.0, -24.0, 0.0, 0.0, -24.0])
    fast = stability(design, x=x, t1=12.0, t2=12.0)
    ref = baseline.baseline_stability(**TWO_DISKS, t1=12.0, t2=12.0, x=x)
    assert not ref.stable and not fast.stable
    np.testing.assert_allclose(fast.determinant, ref.determinant, rtol=DETERMINANT_RTOL,
                               atol=DETERMINANT_RTOL * np.max(np.abs(ref.determinant)))


def test_probe_force_stiffness_matches_linearisation() -> None:
    """Sec. V.A: K = F / displacement under a 1e-6 N probe equals the exact linearisation."""
    design = preset("paper-2disk")
    fast = tip_stiffness(design, forward_statics(design, 10.0, 0.0))
    ref = baseline.baseline_tip_stiffness(**TWO_DISKS, t1=10.0, t2=0.0, friction_sign=1.0)
    assert ref.converged and fast.ok
    assert ref.kxx == pytest.approx(fast.kxx, rel=STIFFNESS_RTOL)
    assert ref.kyy == pytest.approx(fast.kyy, rel=STIFFNESS_RTOL)
