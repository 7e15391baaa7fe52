"""Synthetic stiffness-experiment bags for tests/tdcr_softening/test_experiment_analysis.py.

Real rosbag2 folders written with the project's BagWriter (MCAP or sqlite3); messages built
and CDR-serialised with the rosbags Jazzy typestore, so the analysis reads them back the way
it reads a recorded bag.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from rosbags.typesys import Stores, get_typestore

from tdcr_softening.bag import LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS, BagWriter

STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types
START_NS = 1_700_000_000_000_000_000
POSE = "geometry_msgs/msg/PoseStamped"
WRENCH = "geometry_msgs/msg/WrenchStamped"
JOINTS = "sensor_msgs/msg/JointState"
STRING = "std_msgs/msg/String"
CLOUD = "sensor_msgs/msg/PointCloud2"


def header(t_s: float, frame: str = "tdcr_base"):
    ns = START_NS + round(t_s * 1e9)
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame)


def pose(t_s, x, y):
    m = T[POSE](header=header(t_s), pose=T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
    return STORE.serialize_cdr(m, POSE)


def wrench(t_s, fx, fy, frame="tdcr_base"):
    v3 = T["geometry_msgs/msg/Vector3"]
    m = T[WRENCH](header=header(t_s, frame), wrench=T["geometry_msgs/msg/Wrench"](
        force=v3(x=float(fx), y=float(fy), z=0.0), torque=v3(x=0.0, y=0.0, z=0.0)))
    return STORE.serialize_cdr(m, WRENCH)


def joints(t_s, t1, t2, names=("tendon_1", "tendon_2")):
    """JointState with tendon_1 = t1, tendon_2 = t2, listed in the order of ``names``."""
    value = {"tendon_1": float(t1), "tendon_2": float(t2)}
    m = T[JOINTS](header=header(t_s, ""), name=list(names),
                  position=np.zeros(0), velocity=np.zeros(0),
                  effort=np.array([value.get(n, 0.0) for n in names]))
    return STORE.serialize_cdr(m, JOINTS)


def string(text):
    return STORE.serialize_cdr(T[STRING](data=text), STRING)


def cloud(t_s, points, dtype="<f4", pad=4):
    """PointCloud2 of (M, 3) points: x, y, z of ``dtype`` then ``pad`` unused bytes."""
    pts = np.asarray(points, dtype=float)
    item = np.dtype(dtype).itemsize
    step = 3 * item + pad
    buf = np.zeros((pts.shape[0], step), dtype=np.uint8)
    for k in range(3):
        buf[:, k * item:(k + 1) * item] = (
            pts[:, k].astype(dtype).view(np.uint8).reshape(-1, item))
    kind = 7 if item == 4 else 8
    fields = [T["sensor_msgs/msg/PointField"](name=c, offset=k * item, datatype=kind, count=1)
              for k, c in enumerate("xyz")]
    m = T[CLOUD](header=header(t_s), height=1, width=pts.shape[0], fields=fields,
                 is_bigendian=np.dtype(dtype).byteorder == ">", point_step=step,
                 row_step=step * pts.shape[0], data=buf.reshape(-1), is_dense=True)
    return STORE.serialize_cdr(m, CLOUD)


@dataclass
class Experiment:
    """A timeline: per configuration (t1, t2) several trials of an unloaded step and one step
    per force. ``tip(t1, t2, fx, fy)`` gives the settled tip position; the tip approaches it
    exponentially (``tau_s``) after each change, sampled at ``rate_hz`` with Gaussian noise
    ``noise_m``. Setpoints are republished (equal values) at 10 Hz, measured tensions at
    ``rate_hz`` with noise ``tension_noise_n``."""

    configs: Sequence[tuple[float, float]]
    forces: Sequence[tuple[float, float]]
    tip: Callable[[float, float, float, float], tuple[float, float]]
    trials: int = 3
    dwell_s: float = 2.0
    rate_hz: float = 20.0
    tau_s: float = 0.04
    noise_m: float = 0.0
    tension_noise_n: float = 0.01
    seed: int = 0
    namespace: str = "/tdcr"
    #: JointState names of the setpoints/tensions (their efforts follow this order)
    tendon_names: tuple[str, str] = ("tendon_1", "tendon_2")
    force_frame: str = "tdcr_base"
    events: list = field(default_factory=list)  # (t_s, kind, value)

    def build(self):
        t = 0.0
        for t1, t2 in self.configs:
            for _ in range(self.trials):
                self.events.append((t, "setpoints", (t1, t2)))
                t += 1.0  # configuration settles before the unloaded message
                self.events.append((t, "force", (0.0, 0.0)))
                t += self.dwell_s
                for f in self.forces:
                    self.events.append((t, "force", tuple(f)))
                    t += self.dwell_s
        self.end_s = t
        return self

    def write(self, path, storage="mcap", parameters=None, extra=None, skip=()):
        """Write the bag; ``skip`` names topics left out; ``extra(bag)`` adds more."""
        if not self.events:
            self.build()
        rng = np.random.default_rng(self.seed)
        ns = self.namespace
        topics = {f"{ns}/tip_force": (WRENCH, RELIABLE_QOS),
                  f"{ns}/measured_tip": (POSE, SENSOR_QOS),
                  f"{ns}/tension_setpoints": (JOINTS, RELIABLE_QOS),
                  f"{ns}/tendon_tensions": (JOINTS, SENSOR_QOS)}
        if parameters is not None:
            topics[f"{ns}/parameters"] = (STRING, LATCHED_QOS)
        with BagWriter(path, storage=storage) as bag:
            for name, (msgtype, qos) in topics.items():
                if name not in skip:  # skip: names in the bag's namespace
                    bag.add_topic(name, msgtype, qos)

            def put(topic, t_s, raw):
                topic = topic.replace("/tdcr/", f"{ns}/", 1)
                if topic not in skip:
                    bag.write(topic, START_NS + round(t_s * 1e9), raw)

            if parameters is not None:
                text = json.dumps(parameters)
                put("/tdcr/parameters", 0.0, string(text))
                bag.set_custom_data("tdcr_parameters", text)
            # sample the timeline
            ev = sorted(self.events, key=lambda e: e[0])
            setp, force = None, (0.0, 0.0)
            target = prev_target = current = None
            t_change = 0.0
            k = 0
            dt = 1.0 / self.rate_hz
            n_steps = round(self.end_s / dt)
            for i in range(n_steps + 1):
                ts = i * dt + 1e-4  # samples just after the events
                while k < len(ev) and ev[k][0] <= ts:
                    te, kind, value = ev[k]
                    if kind == "setpoints":
                        setp = value
                        put("/tdcr/tension_setpoints", te, joints(te, *value, self.tendon_names))
                    else:
                        force = value
                        put("/tdcr/tip_force", te, wrench(te, *value, self.force_frame))
                    if setp is not None:
                        new = np.array(self.tip(setp[0], setp[1], force[0], force[1]))
                        prev_target = new if target is None else current
                        target, t_change = new, te
                    k += 1
                if setp is None:
                    continue
                current = target + (prev_target - target) * math.exp(
                    -(ts - t_change) / self.tau_s)
                noisy = current + rng.normal(0.0, self.noise_m, 2) if self.noise_m else current
                put("/tdcr/measured_tip", ts, pose(ts, *noisy))
                if i % max(1, round(self.rate_hz / 10)) == 0:
                    put("/tdcr/tension_setpoints", ts, joints(ts, *setp, self.tendon_names))
                meas = np.array(setp) + rng.normal(0.0, self.tension_noise_n, 2)
                put("/tdcr/tendon_tensions", ts, joints(ts, *meas, self.tendon_names))
            if extra is not None:
                extra(bag)
        return path
