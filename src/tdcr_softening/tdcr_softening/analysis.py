"""Analysis of stiffness experiments (Sec. V.C, Fig. 18) and of tension tracking. Pure: no ROS.

A stiffness experiment hangs calibrated weights at the tip of a configuration and measures the
tip displacement along the force. As in the paper, a line is fitted to all (force,
displacement) pairs of one total tension, its offset is removed, and the compliance is its
slope: ``K = 1 / slope`` (N/m), here with a confidence interval from the slope's standard error
(Student t). Weights are converted with g = 9.80665 m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

__all__ = ["GRAVITY", "StiffnessFit", "TrackingStats", "fit_stiffness", "tracking_stats",
           "weight_force_n"]

GRAVITY = 9.80665  # m/s^2
PAPER_WEIGHTS_G = (2.0, 5.0, 7.0, 10.0, 12.0, 15.0)


def weight_force_n(mass_g: float) -> float:
    """Force (N) of a calibrated weight of ``mass_g`` grams."""
    if not (math.isfinite(mass_g) and mass_g >= 0):
        raise ValueError(f"mass_g must be finite and >= 0, got {mass_g!r}")
    return mass_g * 1e-3 * GRAVITY


@dataclass(frozen=True)
class StiffnessFit:
    """Line displacement = offset + compliance * force fitted to the samples.

    ``stiffness`` = 1 / compliance (N/m) with its ``confidence`` interval (N/m) at ``level``;
    ``r_squared`` of the fit; ``residual_std_m``; ``n`` samples.
    """

    stiffness: float
    confidence: tuple[float, float]
    compliance: float
    compliance_std: float
    offset_m: float
    r_squared: float
    residual_std_m: float
    n: int
    level: float

    def as_dict(self) -> dict:
        return {"stiffness_n_per_m": self.stiffness, "confidence_n_per_m": list(self.confidence),
                "compliance_m_per_n": self.compliance, "offset_m": self.offset_m,
                "r_squared": self.r_squared, "residual_std_m": self.residual_std_m, "n": self.n,
                "level": self.level}


def fit_stiffness(forces_n, displacements_m, level: float = 0.95) -> StiffnessFit:
    """Least-squares line through (force, displacement along the force)."""
    f = np.asarray(forces_n, dtype=float).ravel()
    d = np.asarray(displacements_m, dtype=float).ravel()
    if f.shape != d.shape:
        raise ValueError(f"forces and displacements differ in length: {f.size} vs {d.size}")
    if f.size < 3:
        raise ValueError(f"need at least 3 samples, got {f.size}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(d))):
        raise ValueError("forces and displacements must be finite")
    if np.ptp(f) == 0.0:
        raise ValueError("the forces must not all be equal")
    res = stats.linregress(f, d)
    slope, offset, se = float(res.slope), float(res.intercept), float(res.stderr)
    resid = d - (offset + slope * f)
    dof = f.size - 2
    t = float(stats.t.ppf(0.5 + level / 2.0, dof))
    lo_c, hi_c = slope - t * se, slope + t * se
    k = math.inf if slope == 0 else 1.0 / slope
    if lo_c > 0:
        conf = (1.0 / hi_c, 1.0 / lo_c)
    else:  # the interval of the compliance reaches 0: the stiffness is unbounded above
        conf = (1.0 / hi_c if hi_c > 0 else -math.inf, math.inf)
    return StiffnessFit(k, conf, slope, se, offset, float(res.rvalue ** 2),
                        float(np.sqrt(resid @ resid / max(dof, 1))), int(f.size), level)


@dataclass(frozen=True)
class TrackingStats:
    """Tension tracking of one tendon over a window: mean and max absolute error (N), standard
    deviation of the measurement (N) and the samples used."""

    mean_error_n: float
    max_abs_error_n: float
    std_n: float
    n: int


def tracking_stats(t_setpoint_s, setpoint_n, t_measured_s, measured_n,
                   window: tuple[float, float] | None = None) -> TrackingStats:
    """Compare measured tensions with the setpoint in force at each measurement time."""
    ts, sp = np.asarray(t_setpoint_s, float), np.asarray(setpoint_n, float)
    tm, me = np.asarray(t_measured_s, float), np.asarray(measured_n, float)
    if ts.size == 0 or tm.size == 0:
        raise ValueError("need setpoints and measurements")
    order = np.argsort(ts)
    ts, sp = ts[order], sp[order]
    mask = tm >= ts[0]
    if window is not None:
        mask &= (tm >= window[0]) & (tm <= window[1])
    tm, me = tm[mask], me[mask]
    if tm.size == 0:
        raise ValueError("no measurement inside the window after the first setpoint")
    idx = np.searchsorted(ts, tm, side="right") - 1
    err = me - sp[idx]
    return TrackingStats(float(err.mean()), float(np.abs(err).max()), float(me.std()),
                         int(tm.size))
