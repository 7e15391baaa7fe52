"""Stiffness experiments (Sec. V.C, Fig. 18) and tension tracking from any rosbag2 folder.

Pure: no rclpy. Bags are read with ``rosbags`` (MCAP or sqlite3 storage, recorded by the
project's recorder or by ``ros2 bag record`` elsewhere) from the definitions stored in the bag.

Bag contract (the stiffness experiment script follows it); topic names are relative to a
namespace (default ``/tdcr``) and each can be overridden (:class:`ExperimentTopics`):

* ``tip_force`` (geometry_msgs/WrenchStamped, base frame, N): the applied tip load, one message
  at each load change; a zero force means unloaded. On the simulator this topic also applies
  the force; on the rig the script publishes it as the record of the weight hung by the
  operator. Only ``force.x`` and ``force.y`` are used (planar robot).
* ``measured_tip`` (geometry_msgs/PoseStamped, base frame, m): the tip position.
* ``tension_setpoints`` (sensor_msgs/JointState, effort in N, names ``tendon_1``/``tendon_2``,
  else the first two efforts): the configuration; the total tension T_t = T1 + T2.
* optional: ``tendon_tensions`` (JointState, measured tensions, for the tracking analysis) and
  ``parameters`` (std_msgs/String, the recorder's JSON parameter snapshot whose ``design`` key
  holds the RobotDesign fields; the same JSON may sit in metadata.yaml's custom data
  ``tdcr_parameters``).

Times are the bag's receive times (s since the first message of the bag), so bags recorded
elsewhere need no synchronised header stamps.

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
unit force of the segment. Trials are grouped by total tension (within ``tension_tol_n``); per
group a line is fitted to all loaded (|F|, d) samples of all trials, its offset removed as in
the paper, and ``K = 1 / slope`` (:func:`tdcr_softening.analysis.fit_stiffness`, with a
confidence interval); per weight the mean, min and max of d over the trials (Fig. 18's bands).

Model comparison (optional, needs a design). For each group at its mean setpoints (T1, T2) held
fixed (the tension-controlled rig): the nonlinear prediction solves forward statics, eq. (6),
for each of the group's tip forces (warm-started from the previous solution, loads in
increasing magnitude), takes the displacement along the force from the unloaded solution and
fits the same line (same samples per force) -> ``K_pred``; the linearised (small-force)
stiffness along the force is ``1 / (f_hat^T C f_hat)`` with C the tip compliance of
:func:`tdcr_model.stiffness.tip_stiffness` in ``fixed-tensions`` mode (Sec. V.A).
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from tdcr_model.design import PRESETS, RobotDesign, preset
from tdcr_model.shape import points_from_pointcloud2
from tdcr_model.statics import TipForce, forward_statics
from tdcr_model.stiffness import tip_stiffness

from .analysis import StiffnessFit, TrackingStats, fit_stiffness, tracking_stats
from .recording import bag_topics, read_bag

__all__ = [
    "DEFAULT_NAMESPACE", "ExperimentData", "ExperimentError", "ExperimentTopics",
    "LoadSegment", "ModelPrediction", "StiffnessExperiment", "TendonTracking", "TensionGroup",
    "TrackingAnalysis", "Trial", "WeightStats", "analyse_stiffness", "analyse_tracking",
    "design_from_parameters", "find_trials", "predict_group", "read_experiment",
    "read_point_clouds", "segment_experiment",
]

LOG = logging.getLogger(__name__)

DEFAULT_NAMESPACE = "/tdcr"
#: Settled part of a load segment averaged for its measurement (s).
WINDOW_S = 1.0
#: Time a segment needs before its settled window starts (s): shorter segments are dropped.
SETTLE_S = 0.5
#: Total tensions of trials within this of a group's first one form one group (N).
TENSION_TOL_N = 0.05
#: A tip force below this magnitude counts as unloaded (N).
FORCE_ZERO_N = 1e-6
#: Forces within this magnitude are the same weight (N); calibrated weights differ by > 0.01 N.
FORCE_LEVEL_TOL_N = 1e-3
#: A setpoint moving by more than this is a configuration change (N); republished equal
#: setpoints are not.
SETPOINT_CHANGE_TOL_N = 1e-6
#: metadata.yaml custom data key of the recorder's parameter snapshot.
PARAMETERS_CUSTOM_DATA = "tdcr_parameters"
TENDON_NAMES = ("tendon_1", "tendon_2")
WRENCH_TYPE = "geometry_msgs/msg/WrenchStamped"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
JOINTS_TYPE = "sensor_msgs/msg/JointState"
STRING_TYPE = "std_msgs/msg/String"


class ExperimentError(ValueError):
    """A bag does not hold what the analysis needs (missing topic, no load segments, ...)."""


@dataclass(frozen=True)
class ExperimentTopics:
    """Topic names; relative names are resolved in ``namespace``, absolute ones kept."""

    namespace: str = DEFAULT_NAMESPACE
    tip_force: str = "tip_force"
    measured_tip: str = "measured_tip"
    tension_setpoints: str = "tension_setpoints"
    tendon_tensions: str = "tendon_tensions"
    parameters: str = "parameters"

    def resolve(self, role: str) -> str:
        name = getattr(self, role)
        if not isinstance(name, str) or not name:
            raise ValueError(f"topic {role} must be a non-empty string, got {name!r}")
        if name.startswith("/"):
            return name
        ns = "/" + self.namespace.strip("/") if self.namespace.strip("/") else ""
        return f"{ns}/{name}"


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


@dataclass(frozen=True)
class ExperimentData:
    """The arrays of one bag: times (s since the bag's first message), forces (n, 2) N, tip
    positions (n, 2) m, setpoints and measured tensions (n, 2) N, the parameter snapshot."""

    path: str
    topics: dict[str, str]
    duration_s: float
    force_t_s: np.ndarray = field(default_factory=lambda: _empty(1)[:, 0])
    force_n: np.ndarray = field(default_factory=lambda: _empty(2))
    tip_t_s: np.ndarray = field(default_factory=lambda: _empty(1)[:, 0])
    tip_m: np.ndarray = field(default_factory=lambda: _empty(2))
    setpoint_t_s: np.ndarray = field(default_factory=lambda: _empty(1)[:, 0])
    setpoint_n: np.ndarray = field(default_factory=lambda: _empty(2))
    tension_t_s: np.ndarray = field(default_factory=lambda: _empty(1)[:, 0])
    tension_n: np.ndarray = field(default_factory=lambda: _empty(2))
    parameters: dict | None = None
    #: frame_ids seen per role (``tip_force``, ``measured_tip``): both should be the base frame.
    frames: dict[str, list[str]] = field(default_factory=dict)


def _missing_topic(path, role: str, topic: str, types: Mapping[str, str]) -> ExperimentError:
    listed = ", ".join(f"{t} ({types[t]})" for t in sorted(types)) or "none"
    return ExperimentError(f"bag {path} has no topic {topic} ({role}); its topics: {listed}")


def _joint_efforts(msg, topic: str) -> tuple[float, float]:
    names = list(msg.name)
    effort = np.asarray(msg.effort, dtype=float)
    if all(n in names for n in TENDON_NAMES):
        idx = [names.index(n) for n in TENDON_NAMES]
    else:
        idx = [0, 1]
    if effort.size <= max(idx):
        raise ExperimentError(f"{topic}: a JointState holds {effort.size} efforts, need 2 "
                              "(tendon_1, tendon_2)")
    return float(effort[idx[0]]), float(effort[idx[1]])


def _custom_parameters(path: Path) -> dict | None:
    meta = path / "metadata.yaml"
    if not meta.is_file():
        return None
    try:
        info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        text = (info.get("custom_data") or {}).get(PARAMETERS_CUSTOM_DATA)
        return json.loads(text) if text else None
    except (KeyError, TypeError, ValueError, yaml.YAMLError):
        return None


def read_experiment(path: str | os.PathLike, topics: ExperimentTopics | None = None,
                    require: Sequence[str] = ("tip_force", "measured_tip",
                                              "tension_setpoints")) -> ExperimentData:
    """Read the experiment's topics of a bag into arrays.

    ``require`` lists the roles (fields of :class:`ExperimentTopics`) that must be present;
    raises ExperimentError naming the missing topic and listing the bag's topics, and
    :class:`tdcr_softening.recording.RecordingError` if ``path`` is not a readable bag.
    """
    topics = topics or ExperimentTopics()
    path = Path(path)
    roles = ("tip_force", "measured_tip", "tension_setpoints", "tendon_tensions", "parameters")
    names = {role: topics.resolve(role) for role in roles}
    types = {t.name: t.msgtype for t in bag_topics(path)}  # metadata only
    for role in require:
        if names[role] not in types:
            raise _missing_topic(path, role, names[role], types)
    expected = {"tip_force": WRENCH_TYPE, "measured_tip": POSE_TYPE,
                "tension_setpoints": JOINTS_TYPE, "tendon_tensions": JOINTS_TYPE,
                "parameters": STRING_TYPE}
    for role, topic in names.items():
        if topic in types and types[topic] != expected[role]:
            raise ExperimentError(f"topic {topic} ({role}) of bag {path} is {types[topic]}, "
                                  f"expected {expected[role]}")
    wanted = [n for n in names.values() if n in types]
    contents = read_bag(path, topics=wanted)
    start = contents.start_ns
    msgs = contents.messages

    def times(topic):
        return np.array([(t - start) * 1e-9 for t, _ in msgs.get(topic, [])], dtype=float)

    def rows(topic, fun, cols=2):
        data = [fun(m) for _, m in msgs.get(topic, [])]
        return np.array(data, dtype=float).reshape(-1, cols)

    parameters = None
    for _, m in reversed(msgs.get(names["parameters"], [])):
        try:
            parameters = json.loads(m.data)
            break
        except (ValueError, AttributeError):
            continue
    if parameters is None:
        parameters = _custom_parameters(path)
    frames = {role: sorted({m.header.frame_id for _, m in msgs.get(names[role], [])})
              for role in ("tip_force", "measured_tip")}
    return ExperimentData(
        path=str(path), topics=types,
        duration_s=(contents.end_ns - start) * 1e-9 if contents.end_ns >= start else 0.0,
        force_t_s=times(names["tip_force"]),
        force_n=rows(names["tip_force"], lambda m: (m.wrench.force.x, m.wrench.force.y)),
        tip_t_s=times(names["measured_tip"]),
        tip_m=rows(names["measured_tip"], lambda m: (m.pose.position.x, m.pose.position.y)),
        setpoint_t_s=times(names["tension_setpoints"]),
        setpoint_n=rows(names["tension_setpoints"],
                        lambda m: _joint_efforts(m, names["tension_setpoints"])),
        tension_t_s=times(names["tendon_tensions"]),
        tension_n=rows(names["tendon_tensions"],
                       lambda m: _joint_efforts(m, names["tendon_tensions"])),
        parameters=parameters, frames=frames)


def design_from_parameters(parameters: Mapping | None) -> RobotDesign | None:
    """The RobotDesign of a recorder parameter snapshot (its ``design`` key), or None.

    Raises ValueError (naming the field) when the snapshot's design is invalid.
    """
    if not parameters or not isinstance(parameters.get("design"), Mapping):
        return None
    values = parameters["design"]
    fields_ = ("length_m", "num_disks", "hole_distance_m", "youngs_modulus_pa",
               "second_moment_m4", "friction_coefficient")
    missing = [f for f in fields_[:5] if f not in values]
    if missing:
        raise ValueError(f"the bag's design lacks {', '.join(missing)}")
    return RobotDesign(**{f: values[f] for f in fields_ if f in values})


# ---------------------------------------------------------------------------- segments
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


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'>=' if allow_zero else '>'} 0, got {value!r}")
    return float(value)


def segment_experiment(data: ExperimentData, window_s: float = WINDOW_S,
                       settle_s: float = SETTLE_S) -> list[LoadSegment]:
    """All load segments of the bag in time order, kept and dropped (see the module doc)."""
    window_s = _check_positive("window_s", window_s)
    settle_s = _check_positive("settle_s", settle_s, allow_zero=True)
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


# ---------------------------------------------------------------------------- groups
@dataclass(frozen=True)
class WeightStats:
    """Displacements (m) at one force magnitude (N) over the trials: mean, min, max, count."""

    force_n: float
    mean_m: float
    min_m: float
    max_m: float
    n: int

    def as_dict(self) -> dict:
        return {"force_n": self.force_n, "mean_m": self.mean_m, "min_m": self.min_m,
                "max_m": self.max_m, "n": self.n}


@dataclass(frozen=True)
class ModelPrediction:
    """Model stiffness of a group at its mean setpoints ``tensions_n`` held fixed.

    ``forces_n``/``displacements_m``: the nonlinear forward statics displacement along the
    force per force level; ``fit`` the line through them (same samples per force as the
    measurement) -> ``stiffness_n_per_m``; ``linearised_n_per_m`` = 1 / (f_hat^T C f_hat).
    """

    ok: bool
    message: str
    tensions_n: tuple[float, float]
    direction: tuple[float, float]
    forces_n: tuple[float, ...]
    displacements_m: tuple[float, ...]
    fit: StiffnessFit | None
    linearised_n_per_m: float

    @property
    def stiffness_n_per_m(self) -> float:
        return self.fit.stiffness if self.fit is not None else math.nan

    def as_dict(self) -> dict:
        return {"ok": self.ok, "message": self.message, "tensions_n": list(self.tensions_n),
                "direction": list(self.direction), "forces_n": list(self.forces_n),
                "displacements_m": list(self.displacements_m),
                "stiffness_n_per_m": self.stiffness_n_per_m,
                "fit": self.fit.as_dict() if self.fit else None,
                "linearised_n_per_m": self.linearised_n_per_m}


@dataclass(frozen=True)
class TensionGroup:
    """The trials at one total tension: all loaded samples, the fit (None with a ``message``
    when there are too few), per-weight statistics, mean setpoints and force direction, and
    the model prediction (None without a design)."""

    total_tension_n: float
    setpoints_n: tuple[float, float]
    direction: tuple[float, float]
    trials: int
    forces_n: np.ndarray
    displacements_m: np.ndarray
    fit: StiffnessFit | None
    message: str
    weights: tuple[WeightStats, ...]
    prediction: ModelPrediction | None = None

    @property
    def stiffness_n_per_m(self) -> float:
        return self.fit.stiffness if self.fit is not None else math.nan

    @property
    def error_pct(self) -> float:
        """Measured vs nonlinear prediction, 100 (K - K_pred) / K_pred (nan if unknown)."""
        if self.prediction is None or not self.prediction.ok:
            return math.nan
        kp = self.prediction.stiffness_n_per_m
        return 100.0 * (self.stiffness_n_per_m - kp) / kp

    def as_dict(self) -> dict:
        return {"total_tension_n": self.total_tension_n, "setpoints_n": list(self.setpoints_n),
                "direction": list(self.direction), "trials": self.trials,
                "forces_n": self.forces_n.tolist(),
                "displacements_m": self.displacements_m.tolist(),
                "stiffness_n_per_m": self.stiffness_n_per_m,
                "fit": self.fit.as_dict() if self.fit else None, "message": self.message,
                "weights": [w.as_dict() for w in self.weights],
                "prediction": self.prediction.as_dict() if self.prediction else None,
                "error_pct": self.error_pct}


def _force_levels(forces: np.ndarray, tol: float = FORCE_LEVEL_TOL_N) -> np.ndarray:
    """Level index per force: sorted magnitudes within ``tol`` of a level's first are one."""
    order = np.argsort(forces, kind="stable")
    labels = np.empty(forces.size, dtype=int)
    level, first = -1, -math.inf
    for i in order:
        if forces[i] - first > tol:
            level, first = level + 1, forces[i]
        labels[i] = level
    return labels


def predict_group(design: RobotDesign, tensions_n: tuple[float, float],
                  force_vectors_n, multiplicity=None) -> ModelPrediction:
    """Nonlinear and linearised model stiffness at fixed tensions (see the module doc).

    ``force_vectors_n`` (m, 2): the tip forces (N, base frame), one per force level;
    ``multiplicity`` how many measured samples each level has (default 1 each).
    """
    f = np.asarray(force_vectors_n, dtype=float).reshape(-1, 2)
    mult = np.ones(f.shape[0], dtype=int) if multiplicity is None else np.asarray(multiplicity)
    if mult.shape != (f.shape[0],):
        raise ValueError("multiplicity must hold one count per force")
    t1, t2 = (float(t) for t in tensions_n)
    mags = np.linalg.norm(f, axis=1)
    if np.any(mags < FORCE_ZERO_N):
        raise ValueError("force_vectors_n must not contain zero forces")
    units = f / mags[:, None]
    mean_dir = units.mean(axis=0)
    mean_dir = mean_dir / np.linalg.norm(mean_dir)
    direction = (float(mean_dir[0]), float(mean_dir[1]))

    def failed(msg):
        return ModelPrediction(False, msg, (t1, t2), direction, tuple(mags.tolist()), (), None,
                               math.nan)

    base = forward_statics(design, t1, t2)  # eq. (6), unloaded
    if not base.converged:
        return failed(f"forward statics of the unloaded configuration failed: {base.message}")
    lin = tip_stiffness(design, base, "fixed-tensions")  # Sec. V.A, tensions held
    k_lin = math.nan
    if lin.ok:
        c_dir = float(mean_dir @ lin.compliance @ mean_dir)
        k_lin = math.inf if c_dir == 0 else 1.0 / c_dir
    p0 = np.array([base.tip.x, base.tip.y])
    disp = np.empty(f.shape[0])
    prev = base
    for i in np.argsort(mags, kind="stable"):
        res = forward_statics(design, t1, t2, TipForce.from_vector(*f[i]), x0=prev)
        if not res.converged:
            return failed(f"forward statics with the tip force {mags[i]:.4g} N failed: "
                          f"{res.message}")
        disp[i] = (np.array([res.tip.x, res.tip.y]) - p0) @ units[i]
        prev = res
    fit, msg = None, "ok"
    if f.shape[0] >= 2 and int(mult.sum()) >= 3:
        fit = fit_stiffness(np.repeat(mags, mult), np.repeat(disp, mult))
    else:
        msg = "fewer than 2 force levels: no fit"
    ok = fit is not None
    return ModelPrediction(ok, msg, (t1, t2), direction,
                           tuple(mags.tolist()), tuple(disp.tolist()), fit, k_lin)


def _group(trials: list[Trial], tol: float) -> list[list[Trial]]:
    groups: list[list[Trial]] = []
    for tr in sorted(trials, key=lambda t: t.total_tension_n):
        if groups and tr.total_tension_n - groups[-1][0].total_tension_n <= tol:
            groups[-1].append(tr)
        else:
            groups.append([tr])
    return groups


def _analyse_group(trials: list[Trial], design: RobotDesign | None) -> TensionGroup:
    segs = [s for tr in trials for s in tr.loaded]
    forces = np.concatenate([tr.forces_n for tr in trials])
    disp = np.concatenate([tr.displacements_m for tr in trials])
    vectors = np.array([s.force_n for s in segs])
    total = float(np.mean([tr.total_tension_n for tr in trials]))
    setpoints = tuple(float(v) for v in np.mean([tr.setpoints_n for tr in trials], axis=0))
    units = vectors / forces[:, None]
    mean_dir = units.mean(axis=0)
    mean_dir /= np.linalg.norm(mean_dir)
    labels = _force_levels(forces)
    weights, level_vectors, mult = [], [], []
    for lv in range(labels.max() + 1):
        sel = labels == lv
        d = disp[sel]
        weights.append(WeightStats(float(forces[sel].mean()), float(d.mean()), float(d.min()),
                                   float(d.max()), int(sel.sum())))
        level_vectors.append(vectors[sel].mean(axis=0))
        mult.append(int(sel.sum()))
    fit, message = None, "ok"
    if forces.size < 3 or len(weights) < 2:
        message = (f"{forces.size} loaded samples at {len(weights)} force(s): need at least 3 "
                   "samples at 2 forces for a fit")
    else:
        fit = fit_stiffness(forces, disp)
    prediction = None
    if design is not None:
        prediction = predict_group(design, setpoints, np.array(level_vectors), mult)
    return TensionGroup(total, setpoints, (float(mean_dir[0]), float(mean_dir[1])), len(trials),
                        forces, disp, fit, message, tuple(weights), prediction)


@dataclass(frozen=True)
class StiffnessExperiment:
    """Result of :func:`analyse_stiffness`: groups by increasing total tension, all segments
    (kept and dropped), trials, notes, and the design used (None: no model comparison)."""

    path: str
    groups: tuple[TensionGroup, ...]
    segments: tuple[LoadSegment, ...]
    trials: tuple[Trial, ...]
    notes: tuple[str, ...]
    design: RobotDesign | None
    design_source: str
    window_s: float
    settle_s: float

    def as_dict(self) -> dict:
        return {"path": self.path, "groups": [g.as_dict() for g in self.groups],
                "segments": [s.as_dict() for s in self.segments],
                "trials": [t.as_dict() for t in self.trials], "notes": list(self.notes),
                "design": self.design.to_dict() if self.design else None,
                "design_source": self.design_source, "window_s": self.window_s,
                "settle_s": self.settle_s}


def resolve_design(design: RobotDesign | str | None, data: ExperimentData,
                   ) -> tuple[RobotDesign | None, str]:
    """(design, where it came from): a RobotDesign as given, a preset name, or (None) the
    bag's parameter snapshot; (None, reason) when the bag holds none."""
    if isinstance(design, RobotDesign):
        return design, "given"
    if isinstance(design, str):
        return preset(design), f"preset {design}"
    if design is not None:
        raise ValueError(f"design must be a RobotDesign, a preset name ({', '.join(PRESETS)}) "
                         f"or None, got {design!r}")
    found = design_from_parameters(data.parameters)
    if found is None:
        return None, "none (the bag has no design parameters; give a preset)"
    source = (data.parameters.get("design") or {}).get("source", "parameter snapshot")
    return found, f"bag ({source})"


def analyse_stiffness(data: ExperimentData, design: RobotDesign | str | None = None,
                      window_s: float = WINDOW_S, settle_s: float = SETTLE_S,
                      tension_tol_n: float = TENSION_TOL_N,
                      compare_model: bool = True) -> StiffnessExperiment:
    """Segment, form trials, group by total tension, fit, compare with the model.

    ``design``: a RobotDesign, a preset name, or None for the bag's snapshot (no model
    comparison when it has none, or when ``compare_model`` is False). Raises ExperimentError
    when the bag yields no trial.
    """
    tension_tol_n = _check_positive("tension_tol_n", tension_tol_n, allow_zero=True)
    segments = segment_experiment(data, window_s, settle_s)
    trials, notes = find_trials(segments)
    for seg in segments:
        if not seg.kept:
            LOG.debug("load segment at %.3f s dropped: %s", seg.start_s, seg.reason)
    if not trials:
        kept = sum(s.kept for s in segments)
        reasons = sorted({s.reason for s in segments if not s.kept})
        raise ExperimentError(
            f"bag {data.path}: no trial (an unloaded segment followed by loaded ones) among "
            f"{len(segments)} load segments ({kept} kept)"
            + (f"; dropped: {'; '.join(reasons)}" if reasons else ""))
    # an empty frame_id counts as the base frame (as the simulator takes it)
    f_frames = [f for f in data.frames.get("tip_force", []) if f]
    p_frames = [f for f in data.frames.get("measured_tip", []) if f]
    if f_frames and p_frames and set(f_frames) != set(p_frames):
        notes = [*notes, f"tip_force frames {f_frames} differ from measured_tip frames "
                         f"{p_frames}: both must be the base frame (no transform is applied)"]
    used, source = (resolve_design(design, data) if compare_model
                    else (None, "none (model comparison off)"))
    groups = tuple(_analyse_group(g, used) for g in _group(trials, tension_tol_n))
    return StiffnessExperiment(data.path, groups, tuple(segments), tuple(trials), tuple(notes),
                               used, source, float(window_s), float(settle_s))


# ---------------------------------------------------------------------------- tracking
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


# ---------------------------------------------------------------------------- point clouds
def read_point_clouds(path: str | os.PathLike, topic: str) -> list[tuple[float, np.ndarray]]:
    """``(time s since the bag start, points (M, 3) m)`` of each sensor_msgs/PointCloud2 on
    ``topic``. Raises ExperimentError if the topic is missing or of another type."""
    types = {t.name: t.msgtype for t in bag_topics(path)}
    if topic not in types:
        raise _missing_topic(path, "point cloud", topic, types)
    if types[topic] != "sensor_msgs/msg/PointCloud2":
        raise ExperimentError(f"topic {topic} of bag {path} is {types[topic]}, not "
                              "sensor_msgs/msg/PointCloud2")
    contents = read_bag(path, topics=[topic])
    out = []
    for t, m in contents.messages[topic]:
        pts = points_from_pointcloud2(m.data, m.fields, int(m.point_step), int(m.width),
                                      int(m.height), bool(m.is_bigendian), int(m.row_step))
        out.append(((t - contents.start_ns) * 1e-9, pts))
    return out
