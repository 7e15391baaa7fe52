"""Critical forces: eq. (13), the paper's published values, and the model's own branch point."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from support.tolerances import (
    CRITICAL_SEARCH_REL,
    PAPER_DIGITS_REL,
    PAPER_TIP_FORCE_T_BP_REL,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
    SINGULAR_RATIO,
)

from tdcr_model.critical import critical_tension, critical_tip_force
from tdcr_model.stability import euler_critical_tip_force
from tdcr_model.statics import TipForce, forward_residual, straight_state


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("mu", [0.0, 0.19])
def test_numeric_t_bp_is_22_04_n_with_rank_loss_n(one_disk, n, mu):
    design = one_disk.with_overrides(num_disks=n, length_m=0.2 * n, friction_coefficient=mu)
    r = critical_tension(design)
    assert r.found
    assert r.numeric == pytest.approx(22.04, rel=PAPER_DIGITS_REL)  # paper Sec. III.B / IV.B
    # independent of the numeric search: EI pi^2 / (L/n)^2 computed here
    assert r.analytic == pytest.approx(169.52e9 * 5.27e-13 * math.pi**2 / 0.2**2, rel=ROUND_OFF_REL)
    assert r.numeric == pytest.approx(r.analytic, rel=CRITICAL_SEARCH_REL)
    assert r.multiplicity == n  # every subsegment buckles at once


def test_jacobian_of_straight_state_is_singular_exactly_at_t_bp(two_disk):
    r = critical_tension(two_disk)
    for t, expect_singular in ((r.numeric, True), (0.9 * r.numeric, False)):
        x = straight_state(two_disk, t)
        lin = forward_residual(two_disk, x, t / 2, t / 2)
        sv = np.linalg.svd(lin.jacobian, compute_uv=False)
        assert (sv[-1] / sv[0] < SINGULAR_RATIO) == expect_singular


def test_critical_tip_force_is_5_51_n(one_disk):
    r = critical_tip_force(one_disk)
    assert r.numeric == pytest.approx(5.51, rel=PAPER_DIGITS_REL)
    assert r.numeric == pytest.approx(169.52e9 * 5.27e-13 * (math.pi / 0.4)**2,
                                      rel=CRITICAL_SEARCH_REL)
    assert euler_critical_tip_force(one_disk) == pytest.approx(r.analytic)


def test_compressive_tip_force_lowers_t_bp_as_in_fig_7(one_disk):
    r = critical_tension(one_disk, axial_tip_force=2.0)
    assert r.numeric == pytest.approx(15.43, rel=PAPER_TIP_FORCE_T_BP_REL)
    pulled = critical_tension(one_disk, axial_tip_force=-2.0)
    assert pulled.numeric > one_disk.critical_tension_n  # a pulling force stabilises
    assert not critical_tension(one_disk, axial_tip_force=6.0).found


def test_fig_7b_t_bp_falls_to_zero_at_the_critical_tip_force(one_disk):
    forces = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    values = [critical_tension(one_disk, f).numeric for f in forces]
    assert all(b < a for a, b in itertools.pairwise(values))
    assert values[-1] < 3.0


def test_straight_state_is_a_solution_with_axial_force(two_disk):
    x = straight_state(two_disk, 12.0, 1.5)
    lin = forward_residual(two_disk, x, 6.0, 6.0, TipForce.axial(1.5))
    assert np.max(np.abs(lin.residual)) < ROUND_OFF_ABS
