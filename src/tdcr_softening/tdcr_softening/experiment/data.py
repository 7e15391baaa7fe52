"""Reading a stiffness experiment or a tension-tracking run from any rosbag2 folder (Sec. V.C).

Pure: no rclpy. Bags are read with ``rosbags`` (MCAP or sqlite3 storage, recorded by the
project's recorder or by ``ros2 bag record`` elsewhere) from the definitions stored in the bag.

Bag contract (the stiffness experiment script follows it); topic names are relative to a
namespace (default ``/tdcr``) and each can be overridden (:class:`ExperimentTopics`):

* ``tip_force`` (geometry_msgs/WrenchStamped, base frame, N): the applied tip load, one message
  at each load change; a zero force means unloaded. On the simulator this topic also applies
  the force; on the rig the script publishes it as the record of the weight hung by the
  operator. Only ``force.x`` and ``force.y`` are used (planar robot).
* ``measured_tip`` (geometry_msgs/PoseStamped, base frame, m): the tip position.
* ``tension_setpoints`` (sensor_msgs/JointState, effort in N of ``tendon_1``/``tendon_2`` by
  name, or the first two efforts of a message without names): the configuration; the total
  tension T_t = T1 + T2.
* optional: ``tendon_tensions`` (JointState, measured tensions, for the tracking analysis) and
  ``parameters`` (std_msgs/String, the recorder's JSON parameter snapshot whose ``design`` key
  holds the RobotDesign fields; the same JSON may sit in metadata.yaml's custom data
  ``tdcr_parameters``).

Times are the bag's receive times (s since the first message of the bag), so bags recorded
elsewhere need no synchronised header stamps.

The analyses built on it: :mod:`.segments` (load segments and trials), :mod:`.stiffness` (K per
total tension and the model's prediction), :mod:`.tracking` (setpoint vs measured tension).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from tdcr_model.design import PRESETS, RobotDesign, preset
from tdcr_model.ros_convert import tensions_from_joint_state
from tdcr_model.shape import points_from_pointcloud2

from ..bag import bag_topics, read_bag

__all__ = [
    "DEFAULT_NAMESPACE", "ExperimentData", "ExperimentError", "ExperimentTopics",
    "design_from_parameters", "read_experiment", "read_point_clouds", "resolve_design",
]

DEFAULT_NAMESPACE = "/tdcr"
#: metadata.yaml custom data key of the recorder's parameter snapshot.
PARAMETERS_CUSTOM_DATA = "tdcr_parameters"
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
    try:
        return tensions_from_joint_state(msg)
    except ValueError as exc:
        raise ExperimentError(f"{topic}: {exc}") from None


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
    try:
        return RobotDesign.from_mapping(parameters["design"])
    except ValueError as exc:
        raise ValueError(f"the bag's design: {exc}") from None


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
