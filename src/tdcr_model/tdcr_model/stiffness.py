"""Tip stiffness of a TDCR configuration (Sec. V.A), by linearising the shooting equations.

The paper applies a tiny force along one axis (|F_e| = 1e-6 N, phi = 0 or -pi/2) and reports
``K_xx = F_e . x0 / dx`` and ``K_yy = F_e . y0 / dy``. For such a force the ratio is the inverse
of a diagonal entry of the tip compliance ``C = d p(L) / d f_e`` (2x2, m/N), which is computed
here exactly from the implicit function theorem on the shooting residual:

    dx/df_e = -(dg/dx)^-1 dg/df_e,      C = (d p(L)/dx) dx/df_e.

Two modes:

* ``fixed-tensions``: T1, T2 are held while the force acts (what a tension-controlled rig
  shows); g = g_F of eq. (6). For a commanded (theta_d, T_d) it is evaluated at the tensions
  inverse statics gives.
* ``held-angle``: theta(L) = theta_d and T1 + T2 = T_d are held while the force acts (the
  tensions are re-solved); g = g_I of eq. (8).

The paper's Fig. 16c model values (K_yy = 13.10, 9.41, 5.74 N/m at T_d = 8.6, 13.0, 17.0 N,
theta_d = -pi/4) are reproduced by the fixed-tensions mode (see README, "Tip stiffness"): the
paper applies the inverse-statics tensions and then the tip force, which is the rig's
tension-controlled behaviour; holding theta(L) by re-solving the tensions gives a much stiffer
tip.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .design import RobotDesign
from .statics import (
    NO_FORCE,
    InverseResult,
    StaticsResult,
    TipForce,
    forward_residual,
    forward_statics,
    inverse_residual,
    inverse_statics,
)

__all__ = ["MODES", "StiffnessResult", "tip_stiffness", "tip_stiffness_at"]

MODES = ("fixed-tensions", "held-angle")


@dataclass(frozen=True)
class StiffnessResult:
    """Tip stiffness of one configuration.

    ``compliance`` (2x2, m/N): d p(L) / d f_e in the base frame; ``kxx = 1/C_xx`` and
    ``kyy = 1/C_yy`` (N/m) are the paper's K_xx, K_yy (force along one axis only);
    ``stiffness`` = C^-1 (N/m) when C is invertible; ``angle_compliance`` d theta(L)/d f_e
    (rad/N). ``t1, t2`` are the tensions of the configuration.
    """

    ok: bool
    message: str
    mode: str
    t1: float
    t2: float
    compliance: np.ndarray
    kxx: float
    kyy: float
    stiffness: np.ndarray
    angle_compliance: np.ndarray
    configuration: StaticsResult | None
    wall_time_s: float = 0.0


def _inv_or_inf(c: float) -> float:
    return math.inf if c == 0.0 else 1.0 / c


def _result(mode, t1, t2, dp, config, t_start) -> StiffnessResult:
    comp = dp[1:3, :]
    if not np.all(np.isfinite(dp)):
        return StiffnessResult(False, "linearisation is singular (a bifurcation or limit point)",
                               mode, t1, t2, comp, math.nan, math.nan,
                               np.full((2, 2), math.nan), dp[0, :], config,
                               time.perf_counter() - t_start)
    try:
        k = np.linalg.inv(comp)
    except np.linalg.LinAlgError:
        k = np.full((2, 2), math.inf)
    return StiffnessResult(True, "ok", mode, t1, t2, comp, _inv_or_inf(comp[0, 0]),
                           _inv_or_inf(comp[1, 1]), k, dp[0, :].copy(), config,
                           time.perf_counter() - t_start)


def tip_stiffness(design: RobotDesign, configuration: StaticsResult,
                  mode: str = "fixed-tensions", theta_d: float | None = None) -> StiffnessResult:
    """Tip stiffness of a solved configuration.

    ``held-angle`` holds theta(L) at the configuration's own tip angle (or ``theta_d``) and
    T1 + T2 at the configuration's total tension.
    """
    t_start = time.perf_counter()
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if not configuration.converged:
        raise ValueError("tip stiffness needs a converged configuration")
    t1, t2 = configuration.tensions
    sgn = configuration.friction_sign
    n3 = 3 * design.num_disks
    if mode == "fixed-tensions":
        lin = forward_residual(design, configuration.x, t1, t2, configuration.tip_force, sgn)
        try:
            dx = -np.linalg.solve(lin.jacobian, lin.parameters[:, 2:4])
        except np.linalg.LinAlgError:
            dx = np.full((n3, 2), math.nan)
        dp = lin.tip_jacobian @ dx
    else:
        th = configuration.tip.theta if theta_d is None else theta_d
        y = np.concatenate([configuration.x, [t1, t2]])
        lin = inverse_residual(design, y, th, t1 + t2, configuration.tip_force, sgn)
        try:
            dy = -np.linalg.solve(lin.jacobian, lin.parameters[:, 2:4])
        except np.linalg.LinAlgError:
            dy = np.full((n3 + 2, 2), math.nan)
        dp = lin.tip_jacobian @ dy
    return _result(mode, t1, t2, dp, configuration, t_start)


def tip_stiffness_at(design: RobotDesign, *, t1: float | None = None, t2: float | None = None,
                     theta_d: float | None = None, total_tension: float | None = None,
                     mode: str = "fixed-tensions", tip_force: TipForce = NO_FORCE,
                     friction_sign=1.0, warm_start=None) -> StiffnessResult:
    """Tip stiffness for given tensions (t1, t2) or for a command (theta_d, T_d).

    For a command, inverse statics gives the tensions and the configuration first; in
    ``fixed-tensions`` mode the stiffness is then evaluated at those tensions.
    """
    t_start = time.perf_counter()
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    by_tension = t1 is not None or t2 is not None
    by_command = theta_d is not None or total_tension is not None
    if by_tension == by_command:
        raise ValueError("give either t1 and t2, or theta_d and total_tension")
    if by_tension:
        if t1 is None or t2 is None:
            raise ValueError("give both t1 and t2")
        cfg = forward_statics(design, t1, t2, tip_force, warm_start, friction_sign)
        if not cfg.converged:
            return _failed(mode, t1, t2, f"forward statics failed: {cfg.message}", cfg, t_start)
        return tip_stiffness(design, cfg, mode)
    if theta_d is None or total_tension is None:
        raise ValueError("give both theta_d and total_tension")
    inv: InverseResult = inverse_statics(design, theta_d, total_tension, tip_force, warm_start,
                                         friction_sign)
    if not inv.success:
        return _failed(mode, inv.t1, inv.t2, f"inverse statics failed: {inv.message}",
                       inv.configuration, t_start)
    return tip_stiffness(design, inv.configuration, mode, theta_d)


def _failed(mode, t1, t2, msg, cfg, t_start) -> StiffnessResult:
    nan2 = np.full((2, 2), math.nan)
    return StiffnessResult(False, msg, mode, float(t1), float(t2), nan2, math.nan, math.nan,
                           nan2, np.full(2, math.nan), cfg, time.perf_counter() - t_start)
