"""Tension tracking: the measured tension of each tendon against the setpoint in force;
pure, no ROS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdcr_model.ros_convert import TENDON_NAMES

from .data import ExperimentData, ExperimentError

__all__ = ["TendonTracking", "TrackingAnalysis", "TrackingStats", "analyse_tracking",
           "tracking_stats"]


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


@dataclass(frozen=True)
class TendonTracking:
    """Setpoint and measured tension (N) of one tendon over time (s) and their statistics
    (None with a ``message`` when they cannot be compared)."""

    name: str
    setpoint_t_s: np.ndarray
    setpoint_n: np.ndarray
    measured_t_s: np.ndarray
    measured_n: np.ndarray
    stats: TrackingStats | None
    message: str = "ok"

    def as_dict(self) -> dict:
        s = self.stats
        return {"name": self.name, "setpoints": int(self.setpoint_n.size),
                "measurements": int(self.measured_n.size), "message": self.message,
                "mean_error_n": s.mean_error_n if s else None,
                "max_abs_error_n": s.max_abs_error_n if s else None,
                "std_n": s.std_n if s else None, "n": s.n if s else 0}


@dataclass(frozen=True)
class TrackingAnalysis:
    path: str
    tendons: tuple[TendonTracking, ...]

    def as_dict(self) -> dict:
        return {"path": self.path, "tendons": [t.as_dict() for t in self.tendons]}


def analyse_tracking(data: ExperimentData) -> TrackingAnalysis:
    """Setpoint vs measured tension per tendon (:func:`tracking_stats` over the whole bag)."""
    if data.setpoint_t_s.size == 0:
        raise ExperimentError(f"bag {data.path}: no tension_setpoints messages")
    if data.tension_t_s.size == 0:
        raise ExperimentError(f"bag {data.path}: no tendon_tensions messages")
    tendons = []
    for k, name in enumerate(TENDON_NAMES):
        sp, me = data.setpoint_n[:, k], data.tension_n[:, k]
        try:
            st, msg = tracking_stats(data.setpoint_t_s, sp, data.tension_t_s, me), "ok"
        except ValueError as exc:
            st, msg = None, str(exc)
        tendons.append(TendonTracking(name, data.setpoint_t_s.copy(), sp.copy(),
                                      data.tension_t_s.copy(), me.copy(), st, msg))
    return TrackingAnalysis(data.path, tuple(tendons))
