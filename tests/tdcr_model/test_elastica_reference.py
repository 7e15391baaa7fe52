"""Validate the closed-form cantilever elastica against an independent tight ODE shooting.

This tests the *reference* (tests/support/elastica.py) itself, so that the statics
tests can trust it as an analytic twin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from support import elastica as elastica_reference
from support.tolerances import (
    AGREEMENT,
    IVP_ATOL,
    IVP_RTOL,
    LINEAR_BEAM_ABS,
    LINEAR_BEAM_REL,
    PUBLISHED_TABLE_ABS,
    PUBLISHED_TABLE_DEG_ABS,
    SHOOT_RTOL,
    SHOOT_XTOL,
)

cantilever_tip = elastica_reference.cantilever_tip

LOAD_PARAMETERS = (0.1, 1.0, 2.0, 5.0, 10.0)  # P L^2 / EI


def _integrate(u_0: float, force_x: float, length: float, ei: float) -> np.ndarray:
    """Integrate theta' = u, x' = -sin theta, y' = cos theta, EI u' = P cos theta to s = L.

    Returns the end state [theta, x, y, u].
    """

    def rhs(_s: float, state: np.ndarray) -> list[float]:
        theta, _x, _y, u = state
        return [u, -math.sin(theta), math.cos(theta), force_x * math.cos(theta) / ei]

    sol = solve_ivp(
        rhs,
        (0.0, length),
        [0.0, 0.0, 0.0, u_0],
        method="DOP853",
        rtol=IVP_RTOL,
        atol=IVP_ATOL,
    )
    assert sol.success, sol.message
    return sol.y[:, -1]


def _shooting_tip(force_x: float, length: float, ei: float) -> tuple[float, float, float]:
    """Tip (x_L, y_L, theta_L) of the cantilever by shooting on u(0) so that u(L) = 0.

    For P > 0 the base curvature lies in [-sqrt(2 P / EI), 0]: u(L) > 0 at u(0) = 0 and
    u(L) < 0 at the lower end (that trajectory only reaches theta = -pi/2 as s -> infinity).
    """
    bound = math.sqrt(2.0 * force_x / ei)
    u_0 = brentq(
        lambda u: _integrate(u, force_x, length, ei)[3],
        -bound,
        0.0,
        xtol=SHOOT_XTOL,
        rtol=SHOOT_RTOL,
    )
    theta, x, y, _u = _integrate(u_0, force_x, length, ei)
    return x, y, theta


@pytest.mark.parametrize("load_parameter", LOAD_PARAMETERS)
def test_closed_form_matches_shooting(load_parameter: float) -> None:
    length, ei = 1.0, 1.0
    force_x = load_parameter * ei / length**2
    x_ref, y_ref, theta_ref = cantilever_tip(force_x, length, ei)
    x_ivp, y_ivp, theta_ivp = _shooting_tip(force_x, length, ei)
    assert theta_ref < 0.0 and x_ref > 0.0
    assert abs(x_ref - x_ivp) <= AGREEMENT * length
    assert abs(y_ref - y_ivp) <= AGREEMENT * length
    assert abs(theta_ref - theta_ivp) <= AGREEMENT


def test_dimensional_case_matches_shooting() -> None:
    """Scaling with L and EI: the 1-disk prototype backbone (L = 0.2 m, EI = E I)."""
    length, ei = 0.2, 169.52e9 * 5.27e-13
    force_x = 2.0 * ei / length**2
    x_ref, y_ref, theta_ref = cantilever_tip(force_x, length, ei)
    x_ivp, y_ivp, theta_ivp = _shooting_tip(force_x, length, ei)
    assert abs(x_ref - x_ivp) <= AGREEMENT * length
    assert abs(y_ref - y_ivp) <= AGREEMENT * length
    assert abs(theta_ref - theta_ivp) <= AGREEMENT


def test_small_load_matches_linear_beam_theory() -> None:
    """For P L^2 / EI -> 0: x_L = P L^3 / (3 EI), theta_L = -P L^2 / (2 EI)."""
    load_parameter = 1e-3
    x_ref, y_ref, theta_ref = cantilever_tip(load_parameter, 1.0, 1.0)
    assert x_ref == pytest.approx(load_parameter / 3.0, rel=LINEAR_BEAM_REL)
    assert theta_ref == pytest.approx(-load_parameter / 2.0, rel=LINEAR_BEAM_REL)
    assert y_ref == pytest.approx(1.0, abs=LINEAR_BEAM_ABS)


def test_published_value_and_mirror_symmetry() -> None:
    """Bisshopp & Drucker (1945) for P L^2 / EI = 1: x/L = 0.30172, y/L = 0.94356."""
    x_ref, y_ref, theta_ref = cantilever_tip(1.0, 1.0, 1.0)
    assert x_ref == pytest.approx(0.30172, abs=PUBLISHED_TABLE_ABS)
    assert y_ref == pytest.approx(0.94356, abs=PUBLISHED_TABLE_ABS)
    assert math.degrees(-theta_ref) == pytest.approx(26.43, abs=PUBLISHED_TABLE_DEG_ABS)
    assert cantilever_tip(-1.0, 1.0, 1.0) == pytest.approx((-x_ref, y_ref, -theta_ref))
    assert cantilever_tip(0.0, 0.3, 1.0) == (0.0, 0.3, 0.0)
