"""Planar Kirchhoff rod between two spacer disks: integration and sensitivities.

Derived from the balance laws of an inextensible, unshearable planar rod with no
distributed load (the paper's eqs. (1)-(2), re-derived; the text copy of eq. (2) lost part
of its moment term). With ``n(s)`` the internal force exerted by the distal part on the
proximal part (base frame) and ``m = EI u`` the internal moment:

    n' = 0                       (force balance, no distributed load)
    m' + p' x n = 0              (moment balance)  =>  EI u' = n_x cos(theta) + n_y sin(theta)
    theta' = u,  p' = y_b = [-sin(theta), cos(theta)]             eq. (1)

Each subsegment is integrated with the 8th-order Dormand-Prince weights (DOP853's
12-stage tableau) on a fixed, uniform step whose size follows from a bound on the
solution's rates (energy of the equivalent pendulum), so the discrete flow map is smooth
in its inputs and its exact derivative (the variational equations, integrated with the
same tableau) is available for Newton, continuation and stability.

State layout everywhere: ``z = [theta, x, y, u]``; sensitivities are taken with respect to
``w = [theta0, u0, n_x, n_y]`` (the start position only shifts ``x, y``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop

from .jit import njit

__all__ = ["flow", "flow_samples", "flow_sensitivity", "steps_for"]

_NS = 12  # stages of the 8th-order DOP853 method
_A = np.ascontiguousarray(_dop.A[:_NS, :_NS], dtype=np.float64)
_B = np.ascontiguousarray(_dop.B, dtype=np.float64)

#: Step size times the rate bound; 0.25 gives ~1e-13 relative flow-map error (measured
#: against solve_ivp at rtol 1e-13 in tests/tdcr_model/test_rod.py).
STEP_RATE = 0.25
#: Fewest steps per (sub)segment.
MIN_STEPS = 4


@njit
def steps_for(u0, nx, ny, length, ei):
    """Number of uniform steps for a segment of ``length`` starting with curvature u0.

    The equivalent pendulum conserves u^2/2 - (n_x sin(theta) - n_y cos(theta))/EI, so
    |u| <= sqrt(u0^2 + 4 lam^2) with lam^2 = |n|/EI; the step is sized by that bound.
    """
    lam2 = math.sqrt(nx * nx + ny * ny) / ei
    rate = math.sqrt(u0 * u0 + 4.0 * lam2) + math.sqrt(lam2)
    k = math.ceil(rate * length / STEP_RATE)
    return max(MIN_STEPS, k)


# The two tableau helpers below are shared by the plain and the variational integration.
# inline="always" inlines them in numba's IR, so the compiled loops see the constant size
# as before (as plain calls they made flow() about 25 % slower).
@njit(inline="always")
def _stage_state(y, k, st, h, t, size):
    """``t = y + h sum_{j < st} A[st, j] k[j]`` (first ``size`` entries, in place on t): the
    state at which stage ``st`` of the DOP853 tableau evaluates the right-hand side."""
    for q in range(size):
        t[q] = y[q]
    for j in range(st):
        coef = h * _A[st, j]
        if coef != 0.0:
            for q in range(size):
                t[q] += coef * k[j, q]


@njit(inline="always")
def _advance(y, k, h, size):
    """``y += h sum_st B[st] k[st]`` (first ``size`` entries, in place): the DOP853 step from
    the stage slopes ``k``."""
    for st in range(_NS):
        coef = h * _B[st]
        if coef != 0.0:
            for q in range(size):
                y[q] += coef * k[st, q]


@njit
def _step(z, nx, ny, iei, h, k, t):
    """One DOP853 step of the rod equations, in place on z = [theta, x, y, u]."""
    for st in range(_NS):
        _stage_state(z, k, st, h, t, 4)
        c = math.cos(t[0])
        s = math.sin(t[0])
        k[st, 0] = t[3]                      # theta' = u
        k[st, 1] = -s                        # p' = y_b = [-sin, cos], eq. (1)
        k[st, 2] = c
        k[st, 3] = (nx * c + ny * s) * iei   # EI u' = n . x_b
    _advance(z, k, h, 4)


@njit
def flow(theta0, x0, y0, u0, nx, ny, length, ei, nsteps):
    """Integrate one segment; returns the end state (theta, x, y, u)."""
    h = length / nsteps
    z = np.array([theta0, x0, y0, u0])
    k = np.zeros((_NS, 4))
    t = np.zeros(4)
    for _ in range(nsteps):
        _step(z, nx, ny, 1.0 / ei, h, k, t)
    return z


@njit
def flow_samples(theta0, x0, y0, u0, nx, ny, length, ei, nsteps):
    """Like :func:`flow` but returns all ``nsteps + 1`` states, shape (nsteps + 1, 4)."""
    h = length / nsteps
    out = np.empty((nsteps + 1, 4))
    z = np.array([theta0, x0, y0, u0])
    out[0] = z
    k = np.zeros((_NS, 4))
    t = np.zeros(4)
    for step in range(nsteps):
        _step(z, nx, ny, 1.0 / ei, h, k, t)
        out[step + 1] = z
    return out


@njit
def flow_sensitivity(theta0, x0, y0, u0, nx, ny, length, ei, nsteps):
    """Integrate one segment with its variational equations.

    Returns ``(z_end, S)`` where ``S[q, r] = d z_end[q] / d w[r]`` with
    ``w = [theta0, u0, n_x, n_y]``: the exact derivative of the discrete flow map.
    """
    h = length / nsteps
    iei = 1.0 / ei
    # y = [z (4), S (4x4 row-major)]
    y = np.zeros(20)
    y[0] = theta0
    y[1] = x0
    y[2] = y0
    y[3] = u0
    y[4 + 0 * 4 + 0] = 1.0  # d theta / d theta0
    y[4 + 3 * 4 + 1] = 1.0  # d u / d u0
    k = np.zeros((_NS, 20))
    t = np.zeros(20)
    for _ in range(nsteps):
        for st in range(_NS):
            _stage_state(y, k, st, h, t, 20)
            c = math.cos(t[0])
            s = math.sin(t[0])
            du_dth = (-nx * s + ny * c) * iei
            k[st, 0] = t[3]
            k[st, 1] = -s
            k[st, 2] = c
            k[st, 3] = (nx * c + ny * s) * iei
            for r in range(4):
                s_th = t[4 + r]
                k[st, 4 + r] = t[4 + 12 + r]          # theta' = u
                k[st, 8 + r] = -c * s_th              # x' = -sin(theta)
                k[st, 12 + r] = -s * s_th             # y' = cos(theta)
                k[st, 16 + r] = du_dth * s_th         # EI u' = n . x_b
            k[st, 16 + 2] += c * iei                  # d/dn_x
            k[st, 16 + 3] += s * iei                  # d/dn_y
        _advance(y, k, h, 20)
    z = y[:4].copy()
    sens = y[4:].copy().reshape((4, 4))
    return z, sens
