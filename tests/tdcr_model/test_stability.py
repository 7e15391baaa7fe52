"""The elastic stability criterion, eqs. (9)-(11)."""

from __future__ import annotations

import numpy as np
import pytest
from support.tolerances import DETERMINANT_NEAR_TIP_REL

from tdcr_model.critical import critical_tension
from tdcr_model.stability import stability
from tdcr_model.statics import forward_statics, straight_state


@pytest.mark.parametrize("name", ["one_disk", "two_disk", "two_disk_frictionless"])
def test_straight_rod_loses_stability_at_t_bp(request, name):
    design = request.getfixturevalue(name)
    t_bp = 22.04  # the paper's value, eq. (13)
    for total, expect in ((5.0, True), (0.98 * t_bp, True), (1.02 * t_bp, False),
                          (1.5 * t_bp, False)):
        st = stability(design, x=straight_state(design, total), t1=total / 2, t2=total / 2)
        assert st.stable is expect, (total, st.message)
        assert st.determinant.shape == (20 * design.num_disks,)
        assert np.all(np.isfinite(st.determinant))


def test_criterion_flip_agrees_with_the_branch_point(two_disk):
    t_bp = critical_tension(two_disk).numeric
    below = stability(two_disk, x=straight_state(two_disk, t_bp - 0.05), t1=(t_bp - 0.05) / 2,
                      t2=(t_bp - 0.05) / 2)
    above = stability(two_disk, x=straight_state(two_disk, t_bp + 0.05), t1=(t_bp + 0.05) / 2,
                      t2=(t_bp + 0.05) / 2)
    assert below.stable and not above.stable
    assert above.first_sign_change_s is not None


def test_determinant_at_the_tip_is_one_over_ei(two_disk):
    st = stability(two_disk, forward_statics(two_disk, 8.0, 1.0))
    # the last node sits 1/20 of a subsegment before the tip; D -> diag(1/EI, 1, 1) there
    assert st.determinant[-1] == pytest.approx(1.0 / two_disk.bending_stiffness,
                                               rel=DETERMINANT_NEAR_TIP_REL)


@pytest.mark.parametrize("name", ["one_disk", "two_disk"])
@pytest.mark.parametrize("t1", [5.0, 15.0, 25.0])
def test_single_tendon_branch_from_the_straight_rod_is_stable(request, name, t1):
    # Branch 1 of Figs. 3 and 10 (configurations 1-5) is stable
    design = request.getfixturevalue(name)
    st = stability(design, forward_statics(design, t1, 0.0))
    assert st.stable, st.message


def test_bad_state_is_rejected(two_disk):
    with pytest.raises(ValueError, match="x must be"):
        stability(two_disk, x=[0.0, 0.0], t1=1.0, t2=1.0)
    with pytest.raises(ValueError, match="configuration"):
        stability(two_disk)
