"""Critical tendon force T_BP and critical tip force, analytic and from the model itself.

Analytic: eq. (13) ``T_BP = EI pi^2 / (L/n)^2`` (eq. (12) for n = 1; the design's
:attr:`~tdcr_model.design.RobotDesign.critical_tension_n`) and the fixed-free Euler load
``F_c = EI (pi / (2L))^2`` for an axial tip force without tension.

Numeric: the straight configuration with T1 = T2 = T_t/2 and an optional axial tip force P
(positive = compressive) is an exact solution for every T_t (:func:`straight_state`); it
stops being isolated where the shooting Jacobian dg_F/dx becomes singular: the branch point.
For n >= 2 every subsegment buckles at once, so the Jacobian loses rank n there and its
determinant need not change sign; the branch point is therefore located as the zero of the
smallest singular value of the (non-dimensionalised) Jacobian, and the rank loss
(multiplicity) is counted from the singular values at that point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .design import RobotDesign
from .stability import euler_critical_tip_force
from .statics import TipForce, forward_residual, straight_state

__all__ = ["CriticalForceResult", "critical_tension", "critical_tip_force"]

#: Singular values below this fraction of the largest count towards the rank loss.
RANK_TOL = 1e-6
#: Scan points per unit of the analytic estimate when bracketing the first rank loss.
SCAN_POINTS = 48


@dataclass(frozen=True)
class CriticalForceResult:
    """``analytic`` from the closed-form criterion, ``numeric`` from the model (N);
    ``multiplicity`` = dimension of the Jacobian's kernel at the numeric value; ``numeric``
    is None (``found`` False) when no rank loss exists in the scanned range."""

    found: bool
    analytic: float
    numeric: float | None
    multiplicity: int
    smallest_singular_value: float
    message: str


def _scaled_jacobian(design: RobotDesign, total_tension: float, compression: float,
                     friction_sign=1.0) -> np.ndarray:
    ell, ei = design.segment_length_m, design.bending_stiffness
    x = straight_state(design, total_tension, compression)
    lin = forward_residual(design, x, total_tension / 2, total_tension / 2,
                           TipForce.axial(compression), friction_sign)
    # non-dimensionalise: unknowns u*ell, n*ell^2/EI; rows likewise
    w = np.ones(3 * design.num_disks)
    w[0::3] = ell
    w[1::3] = ell**2 / ei
    w[2::3] = ell**2 / ei
    return (w[:, None] * lin.jacobian) / w[None, :]


def _sigma_min(design, t, p, sgn) -> float:
    return float(np.linalg.svd(_scaled_jacobian(design, t, p, sgn), compute_uv=False)[-1])


def _first_rank_loss(f, upper: float):
    """Bracket the first local minimum of f on (0, upper] and refine it."""
    grid = np.linspace(0.0, upper, SCAN_POINTS + 1)[1:]
    vals = np.array([f(v) for v in grid])
    for k in range(1, len(grid) - 1):
        if vals[k] <= vals[k - 1] and vals[k] <= vals[k + 1]:
            lo, hi = grid[k - 1], grid[k + 1]
            res = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-12 * upper, "maxiter": 200})
            return float(res.x), float(res.fun)
    return None, float(vals.min())


def critical_tension(design: RobotDesign, axial_tip_force: float = 0.0,
                     friction_sign=1.0) -> CriticalForceResult:
    """Critical total tendon tension T_BP of the straight configuration (N).

    ``axial_tip_force`` P (N) acts along the backbone at rest, positive = compressive
    (towards the base); the paper's Fig. 7 value T_BP = 15.43 N is for P = 2 N on the 1-disk
    prototype. Returns ``found = False`` if P alone already exceeds the critical tip force.
    """
    if not math.isfinite(axial_tip_force):
        raise ValueError(f"axial_tip_force must be finite, got {axial_tip_force!r}")
    analytic = design.critical_tension_n
    if axial_tip_force >= euler_critical_tip_force(design):
        # the tip force alone buckles the straight rod: no positive T_BP
        tc = critical_tip_force(design, friction_sign)
        if tc.numeric is not None and axial_tip_force >= tc.numeric:
            return CriticalForceResult(False, analytic, None, 0, math.nan,
                                       f"the axial tip force {axial_tip_force:g} N alone "
                                       f"exceeds the critical tip force {tc.numeric:.4g} N")

    def f(t):
        return _sigma_min(design, t, axial_tip_force, friction_sign)

    upper = 2.5 * analytic + 2.0 * max(0.0, -axial_tip_force)
    t_bp, smin = _first_rank_loss(f, upper)
    if t_bp is None:
        return CriticalForceResult(False, analytic, None, 0, smin,
                                   f"no rank loss of the straight configuration up to "
                                   f"{upper:.4g} N")
    sv = np.linalg.svd(_scaled_jacobian(design, t_bp, axial_tip_force, friction_sign),
                       compute_uv=False)
    mult = int(np.sum(sv < RANK_TOL * sv[0]))
    if mult == 0:
        return CriticalForceResult(False, analytic, None, 0, smin,
                                   f"smallest singular value has a minimum {smin:.3g} at "
                                   f"{t_bp:.4g} N but no rank loss")
    return CriticalForceResult(True, analytic, t_bp, mult, smin,
                               f"branch point of the straight configuration, rank loss {mult}")


def critical_tip_force(design: RobotDesign, friction_sign=1.0) -> CriticalForceResult:
    """Critical compressive axial tip force without tendon tension (N)."""
    analytic = euler_critical_tip_force(design)

    def f(p):
        return _sigma_min(design, 0.0, p, friction_sign)

    upper = 2.5 * analytic
    p_c, smin = _first_rank_loss(f, upper)
    if p_c is None:
        return CriticalForceResult(False, analytic, None, 0, smin,
                                   f"no rank loss up to {upper:.4g} N")
    sv = np.linalg.svd(_scaled_jacobian(design, 0.0, p_c, friction_sign), compute_uv=False)
    mult = int(np.sum(sv < RANK_TOL * sv[0]))
    return CriticalForceResult(mult > 0, analytic, p_c if mult > 0 else None, mult, smin,
                               f"buckling of the straight rod under the tip force, rank loss "
                               f"{mult}")
