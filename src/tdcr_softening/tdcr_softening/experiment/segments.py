"""Load segments and trials of a stiffness experiment (Sec. V.C, Fig. 18); pure, no ROS.

Segmentation. A load segment starts at a ``tip_force`` message and ends at the next one, at
the end of the bag, or at a change of the setpoints (any tendon by more than
:data:`SETPOINT_CHANGE_TOL_N`), whichever comes first. The rest of a segment whose setpoints
changed (up to the next ``tip_force`` message) is dropped. A segment is kept when it lasts at
least ``settle_s + window_s`` and has ``measured_tip`` samples in its last ``window_s``
seconds (the settled part); its measurement is their mean, its total tension the sum of the
setpoints in force. Publish the unloaded (zero) ``tip_force`` message after the setpoints of
a configuration have settled.

Trials. An unloaded segment starts a trial; the loaded segments that follow it with the same
setpoints (no setpoint change, no unloaded message in between) belong to it. The displacement
along the force is ``d = (p - p0) . f_hat`` with p0 the trial's unloaded position and f_hat the
unit force of the segment.
Grouping and fitting: :mod:`.stiffness`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .data import ExperimentData, ExperimentError

__all__ = [
    "FORCE_ZERO_N",
    "SETPOINT_CHANGE_TOL_N",
    "SETTLE_S",
    "WINDOW_S",
    "LoadSegment",
    "Trial",
    "check_positive",
    "find_trials",
    "segment_experiment",
]

#: Settled part of a load segment averaged for its measurement (s).
WINDOW_S = 1.0
#: Time a segment needs before its settled window starts (s): shorter segments are dropped.
SETTLE_S = 0.5
#: A tip force below this magnitude counts as unloaded (N).
FORCE_ZERO_N = 1e-6
#: A setpoint moving by more than this is a configuration change (N); republished equal
#: setpoints are not.
SETPOINT_CHANGE_TOL_N = 1e-6


@dataclass(frozen=True)
class LoadSegment:
    """One load segment: times (s), the force (N, base frame) and its magnitude, the setpoints
    (N) and their total in force, the mean tip position (m) over the settled window and the
    samples averaged; ``kept`` False with a ``reason`` when the segment was dropped."""

    start_s: float
    end_s: float
    force_n: tuple[float, float]
    magnitude_n: float
    setpoints_n: tuple[float, float] | None
    total_tension_n: float | None
    tip_m: tuple[float, float] | None
    samples: int
    kept: bool
    reason: str = ""
    #: True when the segment is the rest after a setpoint change (it ends any trial).
    after_setpoint_change: bool = False
    #: True when the segment ended at a setpoint change (it ends any trial).
    ends_at_setpoint_change: bool = False

    @property
    def unloaded(self) -> bool:
        return self.magnitude_n < FORCE_ZERO_N

    def as_dict(self) -> dict:
        return {"start_s": self.start_s, "end_s": self.end_s, "force_n": list(self.force_n),
                "magnitude_n": self.magnitude_n,
                "setpoints_n": list(self.setpoints_n) if self.setpoints_n else None,
                "total_tension_n": self.total_tension_n,
                "tip_m": list(self.tip_m) if self.tip_m else None, "samples": self.samples,
                "kept": self.kept, "reason": self.reason}


def check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    """``value`` as a float > 0 (>= 0 with ``allow_zero``), else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


def segment_experiment(data: ExperimentData, window_s: float = WINDOW_S,
                       settle_s: float = SETTLE_S) -> list[LoadSegment]:
    """All load segments of the bag in time order, kept and dropped (see the module doc)."""
    window_s = check_positive("window_s", window_s)
    settle_s = check_positive("settle_s", settle_s, allow_zero=True)
    if data.force_t_s.size == 0:
        raise ExperimentError(f"bag {data.path}: no tip_force messages, so no load segments")
    if data.tip_t_s.size == 0:
        raise ExperimentError(f"bag {data.path}: no measured_tip messages")
    order = np.argsort(data.force_t_s, kind="stable")
    ft, fv = data.force_t_s[order], data.force_n[order]
    sp_order = np.argsort(data.setpoint_t_s, kind="stable")
    st, sv = data.setpoint_t_s[sp_order], data.setpoint_n[sp_order]
    # times at which the setpoints change (the first setpoint is not a change)
    change_idx = [k for k in range(1, st.size)
                  if np.max(np.abs(sv[k] - sv[k - 1])) > SETPOINT_CHANGE_TOL_N]
    change_t = st[change_idx] if change_idx else np.zeros(0)
    segments = []
    for k in range(ft.size):
        start = float(ft[k])
        next_force = float(ft[k + 1]) if k + 1 < ft.size else None
        stop = next_force if next_force is not None else max(data.duration_s, start)
        inside = change_t[(change_t > start) & (change_t < stop)]
        cut = float(inside[0]) if inside.size else None
        end = cut if cut is not None else stop
        at_bag_end = next_force is None and cut is None
        force = (float(fv[k, 0]), float(fv[k, 1]))
        mag = math.hypot(*force)
        i_sp = int(np.searchsorted(st, start, side="right")) - 1
        setpoints = (float(sv[i_sp, 0]), float(sv[i_sp, 1])) if i_sp >= 0 else None
        total = setpoints[0] + setpoints[1] if setpoints else None
        lo = end - window_s
        sel = (data.tip_t_s >= lo) & ((data.tip_t_s <= end) if at_bag_end
                                      else (data.tip_t_s < end))
        n = int(np.count_nonzero(sel))
        tip = tuple(float(v) for v in data.tip_m[sel].mean(axis=0)) if n else None
        reason = ""
        if setpoints is None:
            reason = "no tension setpoint before the segment"
        elif end - start < settle_s + window_s:
            reason = (f"lasts {end - start:.3g} s < settle_s + window_s = "
                      f"{settle_s + window_s:.3g} s")
        elif n == 0:
            reason = f"no measured_tip samples in its last {window_s:.3g} s"
        segments.append(LoadSegment(start, end, force, mag, setpoints, total, tip, n,
                                    not reason, reason, ends_at_setpoint_change=cut is not None))
        if cut is not None:
            segments.append(LoadSegment(
                cut, stop, force, mag, None, None, None, 0, False,
                f"setpoints changed inside the load segment at {cut:.3f} s",
                after_setpoint_change=True))
    return segments


@dataclass(frozen=True)
class Trial:
    """An unloaded segment and the loaded segments that follow it at the same setpoints;
    ``forces_n`` |F| and ``displacements_m`` d = (p - p0) . f_hat of the loaded ones."""

    unloaded: LoadSegment
    loaded: tuple[LoadSegment, ...]
    forces_n: np.ndarray
    displacements_m: np.ndarray

    @property
    def total_tension_n(self) -> float:
        return self.unloaded.total_tension_n

    @property
    def setpoints_n(self) -> tuple[float, float]:
        return self.unloaded.setpoints_n

    def as_dict(self) -> dict:
        return {"start_s": self.unloaded.start_s, "setpoints_n": list(self.setpoints_n),
                "total_tension_n": self.total_tension_n, "unloaded_tip_m":
                list(self.unloaded.tip_m), "forces_n": self.forces_n.tolist(),
                "displacements_m": self.displacements_m.tolist()}


def _make_trial(unloaded: LoadSegment, loaded: list[LoadSegment]) -> Trial:
    p0 = np.array(unloaded.tip_m)
    forces = np.array([s.magnitude_n for s in loaded])
    disp = np.array([(np.array(s.tip_m) - p0) @ (np.array(s.force_n) / s.magnitude_n)
                     for s in loaded])
    return Trial(unloaded, tuple(loaded), forces, disp)


def find_trials(segments: Sequence[LoadSegment]) -> tuple[list[Trial], list[str]]:
    """Trials from time-ordered segments, and notes on kept loaded segments left unused."""
    trials, notes = [], []
    current: LoadSegment | None = None
    loads: list[LoadSegment] = []

    def finish():
        if current is not None and loads:
            trials.append(_make_trial(current, loads))

    for seg in segments:
        if seg.after_setpoint_change:
            finish()
            current, loads = None, []
            continue
        if seg.unloaded:
            finish()
            current, loads = (seg if seg.kept else None), []
        elif seg.kept:
            if current is not None and np.allclose(seg.setpoints_n, current.setpoints_n,
                                                   rtol=0.0, atol=SETPOINT_CHANGE_TOL_N):
                loads.append(seg)
            else:
                notes.append(f"load segment at {seg.start_s:.3f} s ({seg.magnitude_n:.4g} N) "
                             "has no unloaded reference at the same setpoints")
        if seg.ends_at_setpoint_change:
            finish()
            current, loads = None, []
    finish()
    return trials, notes
