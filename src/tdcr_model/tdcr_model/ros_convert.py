"""Converters between the ROS 2 messages (``tdcr_msgs_py``, ``geometry_msgs``, ``nav_msgs``,
``std_msgs``, ``builtin_interfaces``) and the dataclasses of the numerical core.

Frame: every pose, point and vector is in ``tdcr_base`` (the paper's R0, see README.md
"Frames and sign conventions"): origin at the backbone base, y0 along the backbone at rest,
x0 towards tendon 1's holes, z out of the plane. A backbone angle theta (from y0,
counterclockwise positive) is the orientation "rotation by theta about +z", i.e. the quaternion
``(0, 0, sin(theta/2), cos(theta/2))``; positions have z = 0. SI units throughout (m, N, Pa,
m^4, rad, s).

This module imports message packages only, never ``rclpy``: it is usable (and testable)
without a ROS context. No converter ever writes NaN or inf into a message; invalid input
raises ``ValueError`` naming the offending field.
"""

from __future__ import annotations

import array
import importlib
import math
import sys

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from tdcr_msgs_py.msg import Configuration, StabilityMargin
from tdcr_msgs_py.msg import RobotDesign as RobotDesignMsg

from .design import RobotDesign
from .statics import (
    Backbone,
    StaticsResult,
    TipForce,
    TipPose,
    forward_residual,
    friction_signs,
)

__all__ = [
    "BASE_FRAME",
    "RESIDUAL_UNKNOWN",
    "TENDON_NAMES",
    "angle_from_quaternion",
    "configuration_from_msg",
    "configuration_to_msg",
    "design_from_msg",
    "design_to_msg",
    "joint_state_from_tensions",
    "message_class",
    "path_from_result",
    "quaternion_from_angle",
    "seconds_from_stamp",
    "stability_margin_msg",
    "stamp_from_seconds",
    "tensions_from_joint_state",
    "tip_force_from_vector",
    "tip_pose_stamped",
    "vector_from_tip_force",
]

#: frame_id of every message of the model (the paper's R0).
BASE_FRAME = "tdcr_base"
#: Stand-in for a non-finite residual (a failed solve): messages never carry inf.
RESIDUAL_UNKNOWN = sys.float_info.max
_UINT32_MAX = 2**32 - 1
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_DEFAULT_SAMPLES_PER_SEGMENT = 20


# --------------------------------------------------------------------------- helpers
def _finite(name: str, value) -> float:
    """``value`` as a finite float, else ValueError naming ``name``."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _all_finite(a) -> bool:
    return bool(np.all(np.isfinite(np.asarray(a, dtype=float))))


def _doubles(values) -> array.array:
    """A float64[] field value (array.array 'd' passes the generated checks, fast)."""
    return array.array("d", np.asarray(values, dtype=float).ravel().tolist())


def _copy_header(header: Header) -> Header:
    return Header(stamp=Time(sec=header.stamp.sec, nanosec=header.stamp.nanosec),
                  frame_id=header.frame_id)


def _as_time(stamp) -> Time:
    """A builtin_interfaces Time from a Time message or an ``rclpy.time.Time`` (``to_msg``)."""
    if isinstance(stamp, Time):
        return Time(sec=stamp.sec, nanosec=stamp.nanosec)
    to_msg = getattr(stamp, "to_msg", None)
    if callable(to_msg):
        return _as_time(to_msg())
    raise ValueError(f"stamp must be a builtin_interfaces.msg.Time, got {stamp!r}")


def _pose(x: float, y: float, theta: float) -> Pose:
    return Pose(position=Point(x=float(x), y=float(y), z=0.0),
                orientation=quaternion_from_angle(theta))


def _tip_is_finite(tip: TipPose) -> bool:
    return all(math.isfinite(v) for v in (tip.x, tip.y, tip.theta))


def _backbone_or_none(result: StaticsResult) -> Backbone | None:
    """The result's backbone samples, or None when they cannot be computed or are not finite."""
    if result.x.size != 3 * result.design.num_disks or not _all_finite(result.x):
        return None
    try:
        bb = result.backbone
    except (ValueError, ArithmeticError, FloatingPointError):
        return None
    if not all(_all_finite(a) for a in (bb.s, bb.theta, bb.position, bb.curvature)):
        return None
    return bb


# --------------------------------------------------------------------------- orientation
def quaternion_from_angle(theta: float) -> Quaternion:
    """Quaternion of the rotation by ``theta`` (rad) about +z: ``(0, 0, sin(θ/2), cos(θ/2))``.

    Raises ValueError for a non-finite angle.
    """
    half = 0.5 * _finite("theta", theta)
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def angle_from_quaternion(q: Quaternion) -> float:
    """Planar yaw (rad, in (-pi, pi]) of ``q``: the rotation about z of the quaternion's x axis.

    Scale invariant, so the quaternion need not be normalised. Raises ValueError for a zero or
    non-finite quaternion.
    """
    x, y, z, w = (_finite(f"quaternion.{c}", getattr(q, c)) for c in "xyzw")
    if x == 0.0 and y == 0.0 and z == 0.0 and w == 0.0:
        raise ValueError("quaternion must be non-zero")
    # atan2 of the rotated x axis' components; both are quadratic forms in q, so |q| cancels.
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


# --------------------------------------------------------------------------- design
def design_to_msg(design: RobotDesign) -> RobotDesignMsg:
    """``tdcr_msgs_py/RobotDesign`` of a core design (SI units: m, -, m, Pa, m^4, -)."""
    return RobotDesignMsg(
        length_m=float(design.length_m),
        num_disks=int(design.num_disks),
        hole_distance_m=float(design.hole_distance_m),
        youngs_modulus_pa=float(design.youngs_modulus_pa),
        second_moment_m4=float(design.second_moment_m4),
        friction_coefficient=float(design.friction_coefficient),
    )


def design_from_msg(msg: RobotDesignMsg) -> RobotDesign:
    """Core :class:`~tdcr_model.design.RobotDesign` of a ``RobotDesign`` message.

    Validated by the core: ValueError naming the field (``num_disks`` >= 1; ``length_m``,
    ``hole_distance_m``, ``youngs_modulus_pa``, ``second_moment_m4`` > 0 and finite;
    ``friction_coefficient`` >= 0 and finite).
    """
    return RobotDesign(
        length_m=msg.length_m,
        num_disks=msg.num_disks,
        hole_distance_m=msg.hole_distance_m,
        youngs_modulus_pa=msg.youngs_modulus_pa,
        second_moment_m4=msg.second_moment_m4,
        friction_coefficient=msg.friction_coefficient,
    )


# --------------------------------------------------------------------------- tip force
def tip_force_from_vector(v: Vector3) -> TipForce:
    """:class:`~tdcr_model.statics.TipForce` of a force vector (N, tdcr_base); z is ignored.

    Raises ValueError naming ``tip_force`` if x or y is not finite.
    """
    fx = _finite("tip_force.x", v.x)
    fy = _finite("tip_force.y", v.y)
    return TipForce.from_vector(fx, fy)


def vector_from_tip_force(tf: TipForce) -> Vector3:
    """Force vector (N, tdcr_base, z = 0) of a :class:`~tdcr_model.statics.TipForce`."""
    fx, fy = tf.vector
    return Vector3(x=_finite("tip_force.x", fx), y=_finite("tip_force.y", fy), z=0.0)


# --------------------------------------------------------------------------- configuration
def configuration_to_msg(result: StaticsResult, stamp=None, frame_id: str = BASE_FRAME,
                         stable: bool | None = None) -> Configuration:
    """``tdcr_msgs_py/Configuration`` of a forward (or inverse) statics result.

    Parameters
    ----------
    result : StaticsResult
        The equilibrium; its backbone (``result.samples_per_segment`` samples per subsegment)
        fills ``arc_length`` (m), ``backbone`` (m), ``theta`` (rad) and ``curvature`` (1/m).
    stamp : builtin_interfaces.msg.Time, optional
        ``header.stamp`` (an ``rclpy.time.Time`` is accepted too); zero time if None.
    frame_id : str
        ``header.frame_id`` (default ``tdcr_base``).
    stable : bool or None
        The stability criterion's verdict: None leaves ``stability_evaluated`` (and
        ``stable``) False.

    A non-converged result still gives a message without NaN/inf: quantities that are not
    finite are left out (empty arrays; a non-finite tip gives the identity pose at the origin
    and ``tip_angle`` 0; a non-finite residual is reported as the largest float64,
    :data:`RESIDUAL_UNKNOWN`). The message has no convergence flag: check ``result.converged``
    (the services report it as ``success``).
    """
    msg = Configuration()
    msg.header = Header(stamp=Time() if stamp is None else _as_time(stamp),
                        frame_id=str(frame_id))
    t1, t2 = (float(t) for t in result.tensions)
    msg.tension_1 = t1 if math.isfinite(t1) else 0.0
    msg.tension_2 = t2 if math.isfinite(t2) else 0.0
    msg.tip_force = vector_from_tip_force(result.tip_force)

    tip = result.tip
    if _tip_is_finite(tip):
        msg.tip = _pose(tip.x, tip.y, tip.theta)
        msg.tip_angle = float(tip.theta)

    bb = _backbone_or_none(result)
    if bb is not None:
        msg.arc_length = _doubles(bb.s)
        msg.backbone = [Point(x=float(px), y=float(py), z=0.0) for px, py in bb.position]
        msg.theta = _doubles(bb.theta)
        msg.curvature = _doubles(bb.curvature)

    n = result.design.num_disks
    if result.x.size == 3 * n and _all_finite(result.x):
        forces = result.internal_forces
        msg.internal_force_x = _doubles(forces[:, 0])
        msg.internal_force_y = _doubles(forces[:, 1])
        msg.shooting_state = _doubles(result.x)
    seg = np.asarray(result.segment_tensions, dtype=float)
    if seg.shape == (2, n) and _all_finite(seg):
        msg.segment_tension_1 = _doubles(seg[0])
        msg.segment_tension_2 = _doubles(seg[1])

    msg.stability_evaluated = stable is not None
    msg.stable = bool(stable) if stable is not None else False
    chord = float(result.min_chord_m)
    msg.hole_collision = bool(result.hole_collision) if math.isfinite(chord) else False
    residual = float(result.residual)
    msg.residual = residual if math.isfinite(residual) else RESIDUAL_UNKNOWN
    msg.iterations = min(max(int(result.iterations), 0), _UINT32_MAX)
    return msg


def _infer_samples_per_segment(num_samples: int, n: int) -> int:
    """samples_per_segment k from the backbone length N = n k + 1 (default 20)."""
    if num_samples > 1 and (num_samples - 1) % n == 0:
        return (num_samples - 1) // n
    return _DEFAULT_SAMPLES_PER_SEGMENT


def configuration_from_msg(msg: Configuration, design: RobotDesign,
                           friction_sign=(1.0, 1.0)) -> StaticsResult:
    """Core :class:`~tdcr_model.statics.StaticsResult` rebuilt from a ``Configuration``.

    Parameters
    ----------
    msg : Configuration
        Needs ``shooting_state`` (3 n finite values: [u (1/m), n_x (N), n_y (N)] per
        subsegment); the backbone is recomputed from it lazily (with the message's number of
        samples per subsegment, inferred from ``len(arc_length)``; 20 if empty).
    design : RobotDesign
        The design the configuration belongs to (not part of the message).
    friction_sign : str, float or (float, float)
        Sign of mu' per tendon as in :func:`tdcr_model.statics.forward_statics`
        (``'pulling'``/``'releasing'`` are resolved with the bend direction T1 >= T2).

    The result has ``converged=True``, ``message="from message"``, tensions (N), tip force
    (N), tip pose (m, rad: ``tip.position`` and ``tip_angle``), residual (N) and iterations
    from the message; ``segment_tensions`` (N) from the message's arrays (recomputed when
    they are empty), ``min_chord_m`` (m) recomputed from ``x`` (one residual evaluation
    without derivatives, so ``hole_collision`` is exact); no linearization, wall time 0.
    Raises ValueError naming the field for a missing or invalid one.
    """
    n = design.num_disks
    x = np.array(msg.shooting_state, dtype=float)
    if x.shape != (3 * n,):
        raise ValueError(f"shooting_state must have {3 * n} entries for num_disks = {n}, "
                         f"got {x.size}")
    if not _all_finite(x):
        raise ValueError("shooting_state must be finite")
    t1 = _finite("tension_1", msg.tension_1)
    t2 = _finite("tension_2", msg.tension_2)
    tip_force = tip_force_from_vector(msg.tip_force)
    signs = friction_signs(friction_sign, 1.0 if t1 >= t2 else -1.0)
    tip = TipPose(_finite("tip.position.x", msg.tip.position.x),
                  _finite("tip.position.y", msg.tip.position.y),
                  _finite("tip_angle", msg.tip_angle))
    lin = forward_residual(design, x, t1, t2, tip_force, signs, jacobian=False)
    chord = float(np.min(lin.chord)) if _all_finite(lin.chord) else math.inf

    seg1 = np.array(msg.segment_tension_1, dtype=float)
    seg2 = np.array(msg.segment_tension_2, dtype=float)
    if seg1.size == 0 and seg2.size == 0:
        segment_tensions = np.asarray(lin.segment_tensions, dtype=float).copy()
    else:
        for name, arr in (("segment_tension_1", seg1), ("segment_tension_2", seg2)):
            if arr.shape != (n,):
                raise ValueError(f"{name} must have {n} entries for num_disks = {n}, "
                                 f"got {arr.size}")
            if not _all_finite(arr):
                raise ValueError(f"{name} must be finite")
        segment_tensions = np.vstack([seg1, seg2])

    return StaticsResult(
        converged=True,
        message="from message",
        design=design,
        tensions=(t1, t2),
        tip_force=tip_force,
        friction_sign=signs,
        x=x,
        tip=tip,
        residual=_finite("residual", msg.residual),
        iterations=int(msg.iterations),
        segment_tensions=segment_tensions,
        min_chord_m=chord,
        wall_time_s=0.0,
        samples_per_segment=_infer_samples_per_segment(len(msg.arc_length), n),
    )


# --------------------------------------------------------------------------- poses
def path_from_result(result: StaticsResult, header: Header) -> Path:
    """``nav_msgs/Path`` of the backbone: one PoseStamped per backbone sample.

    Pose k: position p(s_k) (m, z = 0), orientation rotation by theta(s_k) (rad) about z; the
    first pose is the base (origin, identity), the last the tip. ``header`` is copied into the
    path and every pose. A backbone that cannot be computed (failed solve) gives no poses.
    """
    path = Path(header=_copy_header(header))
    bb = _backbone_or_none(result)
    if bb is None:
        return path
    path.poses = [PoseStamped(header=_copy_header(header), pose=_pose(px, py, th))
                  for (px, py), th in zip(bb.position, bb.theta, strict=True)]
    return path


def tip_pose_stamped(result: StaticsResult, header: Header) -> PoseStamped:
    """Tip pose p(L) (m), rotation by theta(L) (rad) about z, with a copy of ``header``.

    Raises ValueError naming ``tip`` if the result's tip is not finite (a failed solve).
    """
    tip = result.tip
    if not _tip_is_finite(tip):
        raise ValueError(f"tip must be finite, got {tip!r} ({result.message})")
    return PoseStamped(header=_copy_header(header), pose=_pose(tip.x, tip.y, tip.theta))


# --------------------------------------------------------------------------- stability
def stability_margin_msg(header: Header, t1: float, t2: float, critical_tension: float,
                         stable: bool, converged: bool) -> StabilityMargin:
    """``tdcr_msgs_py/StabilityMargin``: margin = critical_tension - (t1 + t2) (N).

    ``t1``, ``t2`` the tendon tensions (N), ``critical_tension`` T_BP (N), ``stable`` the
    stability criterion of the predicted configuration, ``converged`` whether the prediction
    converged. Raises ValueError naming the argument for a non-finite number.
    """
    t1 = _finite("tension_1", t1)
    t2 = _finite("tension_2", t2)
    critical = _finite("critical_tension", critical_tension)
    margin = _finite("margin", critical - (t1 + t2))
    return StabilityMargin(header=_copy_header(header), tension_1=t1, tension_2=t2,
                           critical_tension=critical, margin=margin, stable=bool(stable),
                           converged=bool(converged))


# --------------------------------------------------------------------------- tensions
#: The joint names of the tendons in every JointState of the stack (``tendon_tensions``,
#: ``tension_setpoints``): ``effort`` holds their tensions in N.
TENDON_NAMES = ("tendon_1", "tendon_2")


def tensions_from_joint_state(msg) -> tuple[float, float]:
    """(T1, T2) of a JointState's ``effort``, by name (``tendon_1``, ``tendon_2``) or, when
    it has no names, by order. The one reader of tensions in the stack: every node, CLI and
    the bag analysis use it (any object with ``name`` and ``effort`` works, e.g. a message a
    bag reader deserialised).

    The values are returned as given (N, possibly negative or not finite): judging them is
    the caller's policy. Raises ValueError saying what is wrong with the message's layout.
    """
    effort = list(msg.effort)
    names = list(msg.name)
    if names:
        missing = [n for n in TENDON_NAMES if n not in names]
        if missing:
            raise ValueError(f"names must include {', '.join(TENDON_NAMES)}; missing "
                             f"{', '.join(missing)}")
        index = [names.index(n) for n in TENDON_NAMES]
        if max(index) >= len(effort):
            raise ValueError(f"effort has fewer entries ({len(effort)}) than name "
                             f"({len(names)})")
        return float(effort[index[0]]), float(effort[index[1]])
    if len(effort) < 2:
        raise ValueError(f"effort needs 2 entries (N), got {len(effort)}")
    return float(effort[0]), float(effort[1])


def joint_state_from_tensions(t1: float, t2: float, stamp=None) -> JointState:
    """A JointState with ``name = TENDON_NAMES`` and ``effort = [t1, t2]`` (N); ``stamp`` a
    Time (or ``rclpy.time.Time``) for the header. Raises ValueError naming a non-finite
    tension (no NaN reaches a message)."""
    msg = JointState(name=list(TENDON_NAMES),
                     effort=[_finite("tension_1", t1), _finite("tension_2", t2)])
    if stamp is not None:
        msg.header.stamp = _as_time(stamp)
    return msg


# --------------------------------------------------------------------------- types
def message_class(type_name: str):
    """The Python class of an interface type ``pkg/msg/Name`` (or ``pkg/srv/Name``); raises
    ValueError for a malformed name, ImportError/AttributeError when it is not installed."""
    parts = type_name.split("/")
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"an interface type is 'package/msg/Name', got {type_name!r}")
    package, kind, name = parts
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


# --------------------------------------------------------------------------- time
def stamp_from_seconds(t: float) -> Time:
    """builtin_interfaces Time of ``t`` seconds (sec = floor(t), nanosec in [0, 1e9)).

    Raises ValueError naming ``stamp`` if ``t`` is not finite or outside the int32 seconds.
    """
    t = _finite("stamp", t)
    sec = math.floor(t)
    nanosec = round((t - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ValueError(f"stamp must fit int32 seconds, got {t!r} s")
    return Time(sec=int(sec), nanosec=int(nanosec))


def seconds_from_stamp(stamp: Time) -> float:
    """Seconds (float) of a builtin_interfaces Time (or ``rclpy.time.Time``)."""
    stamp = _as_time(stamp)
    return stamp.sec + stamp.nanosec * 1e-9
