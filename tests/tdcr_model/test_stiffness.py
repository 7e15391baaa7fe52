"""Tip stiffness (Sec. V.A): the paper's Fig. 15 and 16c values, and finite differences of tiny
tip forces as the independent check of the linearisation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from support.tolerances import (
    LINEAR_CANTILEVER_REL,
    MIRROR_REL,
    PAPER_FIGURE_REL,
    PROBE_COMPLIANCE_ABS,
    STIFFNESS_RTOL,
    SYMMETRIC_COMPLIANCE_REL,
)

from tdcr_model.statics import TipForce, forward_statics, inverse_statics, minimum_total_tension
from tdcr_model.stiffness import tip_stiffness, tip_stiffness_at

THETA = -math.pi / 4  # the paper's sign; by symmetry +pi/4 gives the same numbers


@pytest.mark.parametrize(("total", "paper"), [(13.0, 9.41), (17.0, 5.74)])
def test_fig_16c_kyy_with_fixed_tensions(two_disk_frictionless, total, paper):
    r = tip_stiffness_at(two_disk_frictionless, theta_d=THETA, total_tension=total)
    assert r.ok
    assert r.kyy == pytest.approx(paper, rel=PAPER_FIGURE_REL)
    held = tip_stiffness_at(two_disk_frictionless, theta_d=THETA, total_tension=total,
                            mode="held-angle")
    assert held.ok and held.kyy > r.kyy  # holding theta(L) stiffens the tip


def test_fig_16c_kyy_at_the_minimum_feasible_total_tension(two_disk_frictionless):
    m = minimum_total_tension(two_disk_frictionless, THETA)
    r = tip_stiffness(two_disk_frictionless, m.configuration)
    assert r.kyy == pytest.approx(13.10, rel=PAPER_FIGURE_REL)


def test_mirror_angle_gives_the_same_stiffness(two_disk_frictionless):
    a = tip_stiffness_at(two_disk_frictionless, theta_d=THETA, total_tension=13.0)
    b = tip_stiffness_at(two_disk_frictionless, theta_d=-THETA, total_tension=13.0)
    assert a.kyy == pytest.approx(b.kyy, rel=MIRROR_REL)
    assert a.kxx == pytest.approx(b.kxx, rel=MIRROR_REL)


@pytest.mark.parametrize("mode", ["fixed-tensions", "held-angle"])
def test_linearisation_agrees_with_tiny_forces(two_disk_frictionless, mode):
    d = two_disk_frictionless
    inv = inverse_statics(d, THETA, 13.0)
    k = tip_stiffness(d, inv.configuration, mode, THETA)
    f = 1e-6  # N, as in the paper
    for col, angle in ((0, 0.0), (1, math.pi / 2)):
        if mode == "fixed-tensions":
            r = forward_statics(d, inv.t1, inv.t2, TipForce(f, angle), x0=inv.configuration.x)
            tip = r.tip
        else:
            r = inverse_statics(d, THETA, 13.0, TipForce(f, angle), y0=inv.y)
            tip = r.tip
        disp = np.array([tip.x - inv.tip.x, tip.y - inv.tip.y]) / f
        np.testing.assert_allclose(disp, k.compliance[:, col], rtol=STIFFNESS_RTOL,
                                   atol=PROBE_COMPLIANCE_ABS)


@pytest.mark.parametrize("name", ["one_disk", "two_disk_frictionless"])
def test_frictionless_fixed_tension_compliance_is_symmetric(request, name):
    # without friction and with the tensions held, every load derives from a potential
    # (EI u^2/2 + T x tendon length - f_e . p): the compliance is a symmetric Hessian inverse
    design = request.getfixturevalue(name)
    c = tip_stiffness_at(design, t1=9.0, t2=2.0).compliance
    assert c[0, 1] == pytest.approx(c[1, 0], rel=SYMMETRIC_COMPLIANCE_REL)
    # friction is not conservative
    c = tip_stiffness_at(design.with_overrides(friction_coefficient=0.19), t1=9.0, t2=2.0)
    if design.num_disks > 1:
        assert abs(c.compliance[0, 1] - c.compliance[1, 0]) > 1e-4


def test_straight_kxx_falls_monotonically_to_zero_at_t_bp(two_disk_frictionless):
    totals = np.linspace(0.0, 21.9, 12)
    kxx = [tip_stiffness_at(two_disk_frictionless, t1=t / 2, t2=t / 2).kxx for t in totals]
    assert all(b < a for a, b in itertools.pairwise(kxx))
    assert kxx[-1] < 0.02 * kxx[0]
    # without tension it is the cantilever's 3 EI / L^3
    ei, length = two_disk_frictionless.bending_stiffness, two_disk_frictionless.length_m
    assert kxx[0] == pytest.approx(3 * ei / length**3, rel=LINEAR_CANTILEVER_REL)


def test_bad_arguments(two_disk):
    with pytest.raises(ValueError, match="mode"):
        tip_stiffness_at(two_disk, t1=1.0, t2=1.0, mode="stiff")
    with pytest.raises(ValueError, match="either"):
        tip_stiffness_at(two_disk, t1=1.0, t2=1.0, theta_d=0.1, total_tension=3.0)
