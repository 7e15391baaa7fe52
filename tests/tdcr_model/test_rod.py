"""The subsegment integrator against scipy's adaptive DOP853 at tight tolerance, and its
variational equations against central differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support.tolerances import (
    ARC_ANGLE_ABS,
    ARC_POSITION_ABS,
    FD_PARAMETER_ABS,
    FD_REL,
    ROD_FLOW_ABS,
    ROD_REFERENCE_IVP_ATOL,
    ROD_REFERENCE_IVP_RTOL,
)

from tdcr_model.rod import flow, flow_sensitivity, steps_for

EI = 169.52e9 * 5.27e-13
CASES = [  # theta0, u0 (1/m), n_x, n_y (N), length (m)
    (0.0, 0.0, 0.0, -10.0, 0.2), (0.3, -3.0, 5.0, -20.0, 0.2), (-1.2, 8.0, -30.0, 10.0, 0.2),
    (2.0, -1.0, 2.0, -45.0, 0.2), (0.1, 15.0, 0.0, 0.0, 0.2), (0.0, -2.0, 40.0, 40.0, 0.4),
]


def _reference(theta0, u0, nx, ny, length):
    def rhs(_s, z):
        return [z[3], -np.sin(z[0]), np.cos(z[0]), (nx * np.cos(z[0]) + ny * np.sin(z[0])) / EI]

    sol = solve_ivp(rhs, (0.0, length), [theta0, 0.0, 0.0, u0], method="DOP853",
                    rtol=ROD_REFERENCE_IVP_RTOL, atol=ROD_REFERENCE_IVP_ATOL)
    return sol.y[:, -1]


@pytest.mark.parametrize("case", CASES)
def test_flow_matches_tight_adaptive_integration(case):
    theta0, u0, nx, ny, length = case
    ns = steps_for(u0, nx, ny, length, EI)
    z = flow(theta0, 0.0, 0.0, u0, nx, ny, length, EI, ns)
    assert np.max(np.abs(z - _reference(*case))) < ROD_FLOW_ABS


def test_constant_curvature_arc_without_force():
    # n = 0: an arc of curvature u0; tip at (cos(u L) - 1)/u, sin(u L)/u
    u0, length = 4.0, 0.3
    z = flow(0.0, 0.0, 0.0, u0, 0.0, 0.0, length, EI, steps_for(u0, 0.0, 0.0, length, EI))
    assert z[0] == pytest.approx(u0 * length, abs=ARC_ANGLE_ABS)
    assert z[1] == pytest.approx((np.cos(u0 * length) - 1) / u0, abs=ARC_POSITION_ABS)
    assert z[2] == pytest.approx(np.sin(u0 * length) / u0, abs=ARC_POSITION_ABS)


@pytest.mark.parametrize("case", CASES[1:4])
def test_sensitivities_match_central_differences(case):
    theta0, u0, nx, ny, length = case
    ns = steps_for(u0, nx, ny, length, EI)
    _, sens = flow_sensitivity(theta0, 0.0, 0.0, u0, nx, ny, length, EI, ns)
    w = np.array([theta0, u0, nx, ny])
    h = np.array([1e-6, 1e-5, 1e-4, 1e-4])
    for r in range(4):
        wp, wm = w.copy(), w.copy()
        wp[r] += h[r]
        wm[r] -= h[r]
        zp = flow(wp[0], 0.0, 0.0, wp[1], wp[2], wp[3], length, EI, ns)
        zm = flow(wm[0], 0.0, 0.0, wm[1], wm[2], wm[3], length, EI, ns)
        fd = (zp - zm) / (2 * h[r])
        np.testing.assert_allclose(sens[:, r], fd, rtol=FD_REL, atol=FD_PARAMETER_ABS)
