"""Closed-form planar elastica of a cantilever with a dead tip force perpendicular to its base.

An analytic twin for the TDCR statics: with both tendon tensions zero, a 1-disk robot loaded at
its tip by ``f_e = [P, 0]`` (``phi = 0``) is exactly this cantilever. No ODE is integrated here;
the tip follows from Legendre elliptic integrals and one scalar equation solved with ``brentq``.

Conventions (those of ``tdcr_model.design``): base frame R0 with ``y0`` along the undeformed
backbone (base -> tip) and ``x0`` towards tendon 1; ``theta(s)`` is the angle from ``y0`` to the
tangent, counterclockwise positive, ``p' = [-sin theta, cos theta]``. The rod is clamped at the
base (``theta(0) = 0``, ``p(0) = 0``), free at the tip (``u(L) = 0``), inextensible, unshearable.
A force P > 0 along ``+x0`` bends it towards ``+x0``: ``x_L > 0``, ``theta_L < 0``.

Derivation
----------
The internal force is constant, ``n = [P, 0]``, so ``EI u' = n_x cos theta + n_y sin theta
= P cos theta``. Let ``lam = P / EI``. Multiplying by ``u = theta'`` and integrating with
``u(L) = 0`` gives the first integral

    u^2 = 2 lam (sin theta - sin theta_L).

Write ``alpha = -theta_L`` (0 < alpha < pi/2) and ``psi = -theta`` in [0, alpha]; then
``u = -sqrt(2 lam (sin alpha - sin psi))`` and ``ds = dpsi / sqrt(2 lam (sin alpha - sin psi))``.
Substitute (Bisshopp & Drucker 1945)

    1 + sin psi = 2 k^2 sin^2 phi,    k^2 = m = (1 + sin alpha) / 2,

so that ``sin alpha - sin psi = 2 m cos^2 phi``, ``dpsi = 2 k cos phi dphi / D`` with
``D = sqrt(1 - m sin^2 phi)``, hence ``dpsi / sqrt(sin alpha - sin psi) = sqrt(2) dphi / D``.
``psi = 0`` maps to ``phi_0`` with ``sin phi_0 = 1 / sqrt(1 + sin alpha)``
(``tan phi_0 = 1 / sqrt(sin alpha)``) and ``psi = alpha`` maps to ``phi = pi/2``.

* Length (the scalar equation for ``alpha``):
  ``sqrt(lam) L = K(m) - F(phi_0 | m)``.
* Height: moment balance of the whole rod, ``EI (u(L) - u(0)) = n x (p(L) - p(0)) = P y_L``,
  with ``u(0) = -sqrt(2 lam sin alpha)`` gives ``y_L = sqrt(2 sin alpha / lam)``.
* Lateral deflection: ``x' = -sin theta = sin psi = 2 m sin^2 phi - 1 = 1 - 2 D^2``, so the
  integrand ``sin psi dpsi / sqrt(sin alpha - sin psi)`` is ``sqrt(2) (1 / D - 2 D) dphi`` and
  ``sqrt(lam) x_L = [K(m) - F(phi_0 | m)] - 2 [E(m) - E(phi_0 | m)]``
  ``= sqrt(lam) L - 2 [E(m) - E(phi_0 | m)]``.

``F``, ``E`` are the incomplete elliptic integrals of the first and second kind in SciPy's
parameter convention (``m = k^2``). A negative P mirrors the solution about ``y0``.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

__all__ = ["cantilever_tip", "tip_angle_magnitude"]

# alpha = -theta_L lies in (0, pi/2); the length integral vanishes at 0 and diverges at pi/2.
# The bracket stays this far (rad) inside both ends.
_ALPHA_BRACKET_MARGIN = 1e-15
# brentq absolute / relative tolerances on alpha (rad).
_ALPHA_XTOL = 1e-16
_ALPHA_RTOL = 4.0 * 2.0**-52


def _parameter_and_start_amplitude(alpha: float) -> tuple[float, float]:
    """Elliptic parameter m = k^2 and amplitude phi_0 of the base for tip angle magnitude alpha."""
    sin_alpha = math.sin(alpha)
    m = 0.5 * (1.0 + sin_alpha)
    phi_0 = math.atan2(1.0, math.sqrt(sin_alpha))  # tan phi_0 = 1 / sqrt(sin alpha)
    return m, phi_0


def _dimensionless_length(alpha: float) -> float:
    """sqrt(P / EI) * L as a function of alpha: K(m) - F(phi_0 | m), increasing in alpha."""
    m, phi_0 = _parameter_and_start_amplitude(alpha)
    return float(ellipk(m) - ellipkinc(phi_0, m))


def tip_angle_magnitude(load_parameter: float) -> float:
    """Magnitude alpha = |theta_L| (rad) of the tip angle for ``load_parameter = |P| L^2 / EI``.

    Solves ``K(m) - F(phi_0 | m) = sqrt(load_parameter)`` for alpha in (0, pi/2) with brentq.
    """
    if not (math.isfinite(load_parameter) and load_parameter >= 0.0):
        raise ValueError(f"load_parameter must be finite and >= 0, got {load_parameter!r}")
    if load_parameter == 0.0:
        return 0.0
    target = math.sqrt(load_parameter)
    low = _ALPHA_BRACKET_MARGIN
    high = 0.5 * math.pi - _ALPHA_BRACKET_MARGIN
    return float(
        brentq(
            lambda alpha: _dimensionless_length(alpha) - target,
            low,
            high,
            xtol=_ALPHA_XTOL,
            rtol=_ALPHA_RTOL,
            maxiter=500,
        )
    )


def cantilever_tip(P: float, L: float, EI: float) -> tuple[float, float, float]:
    """Tip pose of a clamped-free elastica under a dead tip force ``[P, 0]`` (base frame).

    Parameters
    ----------
    P : float
        Tip force component along ``x0`` (N); the force stays parallel to ``x0`` (dead load).
    L : float
        Rod length (m), > 0.
    EI : float
        Bending stiffness (N m^2), > 0.

    Returns
    -------
    (x_L, y_L, theta_L) : tuple of float
        Tip position (m) and tip angle (rad) in the conventions of the module docstring;
        for P > 0: ``x_L > 0``, ``0 < y_L < L`` and ``-pi/2 < theta_L < 0``.
    """
    for name, value in (("P", P), ("L", L), ("EI", EI)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if L <= 0.0:
        raise ValueError(f"L must be > 0, got {L!r}")
    if EI <= 0.0:
        raise ValueError(f"EI must be > 0, got {EI!r}")
    if P == 0.0:
        return 0.0, float(L), 0.0

    sign = 1.0 if P > 0.0 else -1.0
    load_parameter = abs(P) * L * L / EI  # q = |P| L^2 / EI
    alpha = tip_angle_magnitude(load_parameter)
    m, phi_0 = _parameter_and_start_amplitude(alpha)
    sqrt_q = math.sqrt(load_parameter)

    # x_L / L = 1 - 2 [E(m) - E(phi_0 | m)] / sqrt(q)
    x_over_l = 1.0 - 2.0 * float(ellipe(m) - ellipeinc(phi_0, m)) / sqrt_q
    # y_L / L = sqrt(2 sin(alpha) / q)
    y_over_l = math.sqrt(2.0 * math.sin(alpha) / load_parameter)
    return sign * x_over_l * L, y_over_l * L, -sign * alpha
