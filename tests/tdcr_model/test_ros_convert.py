"""Converters between the ROS messages and the core's dataclasses (tdcr_model.ros_convert).

Each converter is checked in both directions against expectations computed here: quaternions
of known angles and the README's frame (x_b = [cos θ, sin θ], y_b = [-sin θ, cos θ], p' = y_b),
the 2-disk preset's forward statics through Configuration and back, design and tip-force
round trips, invalid input naming the field, CDR serialization, and no NaN/inf in messages
built from failed solves.
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Vector3
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header
from support.tolerances import (
    CONVERGED_RESIDUAL_MAX,
    CURVATURE_ROUND_OFF_ABS,
    MIDPOINT_RULE_ABS,
    RESAMPLED_BACKBONE_ABS,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
    STAMP_RESOLUTION_S,
    ULP_ABS,
    ULP_REL,
    WRAPPED_ANGLE_ABS,
)

import tdcr_model
from tdcr_model import ros_convert as rc
from tdcr_model.design import RobotDesign, preset
from tdcr_model.statics import TipForce, forward_statics
from tdcr_msgs_py.msg import Configuration, StabilityMargin
from tdcr_msgs_py.msg import RobotDesign as RobotDesignMsg

T1, T2 = 8.0, 1.0
DESIGN_FLOATS = ('length_m', 'hole_distance_m', 'youngs_modulus_pa', 'second_moment_m4',
                 'friction_coefficient')


@pytest.fixture(scope='module')
def design():
    return preset('paper-2disk')


@pytest.fixture(scope='module')
def result(design):
    res = forward_statics(design, T1, T2)
    assert res.converged, res.message
    return res


@pytest.fixture(scope='module')
def header():
    return Header(stamp=Time(sec=17, nanosec=250_000_000), frame_id='tdcr_base')


def _rotation(q):
    """Rotation matrix of a (normalised here) quaternion, written out independently."""
    x, y, z, w = np.array([q.x, q.y, q.z, q.w]) / math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _numbers(msg):
    """Every float in a message, recursively (sequences and nested messages included)."""
    if isinstance(msg, float):
        yield msg
    elif isinstance(msg, (list, tuple)) or type(msg).__name__ == 'array':
        for v in msg:
            yield from _numbers(v)
    elif hasattr(msg, 'get_fields_and_field_types'):
        for name in msg.get_fields_and_field_types():
            yield from _numbers(getattr(msg, name))


def _assert_finite_message(msg):
    values = list(_numbers(msg))
    assert values, 'no numbers found'
    bad = [v for v in values if not math.isfinite(v)]
    assert not bad, f'non-finite values in {type(msg).__name__}: {bad[:5]}'


def _serializes(msg):
    assert deserialize_message(serialize_message(msg), type(msg)) == msg


# --------------------------------------------------------------------------- module
def test_module_does_not_import_rclpy():
    src = str(Path(tdcr_model.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get('PYTHONPATH', '')]))
    code = ('import sys, tdcr_model.ros_convert as m; '
            'assert m.__file__.startswith(sys.argv[1]), m.__file__; '
            "assert not [k for k in sys.modules if k.split('.')[0] == 'rclpy']")
    proc = subprocess.run([sys.executable, '-c', code, src], env=env, capture_output=True,
                          text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr


# --------------------------------------------------------------------------- orientation
@pytest.mark.parametrize(('theta', 'expected'), [
    (0.0, (0.0, 0.0, 0.0, 1.0)),
    (math.pi / 2, (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))),
    (-math.pi / 4, (0.0, 0.0, -math.sin(math.pi / 8), math.cos(math.pi / 8))),
    (math.pi, (0.0, 0.0, 1.0, 0.0)),
])
def test_quaternion_of_known_angles(theta, expected):
    q = rc.quaternion_from_angle(theta)
    assert (q.x, q.y, q.z, q.w) == pytest.approx(expected, abs=ULP_ABS)
    assert rc.angle_from_quaternion(q) == pytest.approx(theta, abs=ULP_ABS)


@pytest.mark.parametrize('theta', [-3.0, -0.6, 0.0, 0.3, 1.2, 2.9])
def test_quaternion_is_rotation_about_z_with_the_readme_axes(theta):
    R = _rotation(rc.quaternion_from_angle(theta))
    assert R[:, 0] == pytest.approx([math.cos(theta), math.sin(theta), 0.0], abs=ULP_ABS)  # x_b
    assert R[:, 1] == pytest.approx([-math.sin(theta), math.cos(theta), 0.0], abs=ULP_ABS)  # y_b
    assert R[:, 2] == pytest.approx([0.0, 0.0, 1.0], abs=ULP_ABS)


def test_angle_from_quaternion_non_normalised_and_wrapped():
    s, c = math.sin(0.35), math.cos(0.35)
    assert rc.angle_from_quaternion(Quaternion(x=0.0, y=0.0, z=3.0 * s, w=3.0 * c)) == \
        pytest.approx(0.7, abs=ULP_ABS)
    assert rc.angle_from_quaternion(Quaternion(x=0.0, y=0.0, z=-0.01 * s, w=-0.01 * c)) == \
        pytest.approx(0.7, abs=ULP_ABS)  # -q is the same rotation
    # 2 pi + 0.5 comes back wrapped to 0.5
    assert rc.angle_from_quaternion(rc.quaternion_from_angle(2 * math.pi + 0.5)) == \
        pytest.approx(0.5, abs=WRAPPED_ANGLE_ABS)


def test_orientation_invalid_input():
    with pytest.raises(ValueError, match='theta'):
        rc.quaternion_from_angle(math.nan)
    with pytest.raises(ValueError, match='quaternion'):
        rc.angle_from_quaternion(Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))
    with pytest.raises(ValueError, match='quaternion'):
        rc.angle_from_quaternion(Quaternion(x=0.0, y=0.0, z=math.inf, w=1.0))


# --------------------------------------------------------------------------- design
def test_design_round_trip(design):
    msg = rc.design_to_msg(design)
    assert isinstance(msg, RobotDesignMsg)
    assert (msg.length_m, msg.num_disks, msg.hole_distance_m, msg.youngs_modulus_pa,
            msg.second_moment_m4, msg.friction_coefficient) == (0.4, 2, 13e-3, 169.52e9,
                                                                5.27e-13, 0.19)
    assert isinstance(msg.num_disks, int)
    _serializes(msg)
    back = rc.design_from_msg(msg)
    assert isinstance(back, RobotDesign)
    assert back == design


def _design_msg(**changes):
    fields = dict(length_m=0.2, num_disks=3, hole_distance_m=0.01, youngs_modulus_pa=2e11,
                  second_moment_m4=1e-12, friction_coefficient=0.1)
    fields.update(changes)
    return RobotDesignMsg(**fields)


def test_design_from_msg_of_a_new_message():
    d = rc.design_from_msg(_design_msg())
    assert d == RobotDesign(0.2, 3, 0.01, 2e11, 1e-12, 0.1)
    assert rc.design_to_msg(d) == _design_msg()


@pytest.mark.parametrize(('field', 'value'), [
    ('num_disks', 0),
    ('length_m', -1.0),
    ('length_m', 0.0),
    ('friction_coefficient', -0.1),
    *[(name, math.nan) for name in DESIGN_FLOATS],
    ('youngs_modulus_pa', math.inf),
])
def test_invalid_design_message_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        rc.design_from_msg(_design_msg(**{field: value}))


# --------------------------------------------------------------------------- tip force
def test_tip_force_round_trip():
    tf = rc.tip_force_from_vector(Vector3(x=1.0, y=-2.0, z=5.0))  # z ignored
    assert tf.magnitude_n == pytest.approx(math.sqrt(5.0), rel=ULP_REL)
    assert tf.angle_rad == pytest.approx(math.atan2(-2.0, 1.0), rel=ULP_REL)
    v = rc.vector_from_tip_force(tf)
    assert (v.x, v.y, v.z) == pytest.approx((1.0, -2.0, 0.0), abs=ULP_ABS)
    axial = rc.vector_from_tip_force(TipForce.axial(2.0))  # compressive: towards the base
    assert (axial.x, axial.y, axial.z) == pytest.approx((0.0, -2.0, 0.0), abs=ULP_ABS)
    zero = rc.tip_force_from_vector(Vector3())
    assert zero.magnitude_n == 0.0
    _serializes(v)


@pytest.mark.parametrize('vector', [Vector3(x=math.nan), Vector3(y=math.inf),
                                    Vector3(x=-math.inf, y=1.0)])
def test_tip_force_must_be_finite(vector):
    with pytest.raises(ValueError, match='tip_force'):
        rc.tip_force_from_vector(vector)


# --------------------------------------------------------------------------- configuration
def test_configuration_fields(result, design, header):
    msg = rc.configuration_to_msg(result, stamp=header.stamp, stable=True)
    n, k = design.num_disks, result.samples_per_segment
    assert msg.header.frame_id == 'tdcr_base'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (17, 250_000_000)
    assert (msg.tension_1, msg.tension_2) == (T1, T2)
    assert (msg.tip_force.x, msg.tip_force.y, msg.tip_force.z) == (0.0, 0.0, 0.0)
    # tip pose: position and rotation by theta(L) about z
    tip = result.tip
    assert (msg.tip.position.x, msg.tip.position.y, msg.tip.position.z) == (tip.x, tip.y, 0.0)
    assert msg.tip_angle == tip.theta
    assert tip.theta < 0.0 and tip.x > 0.0  # pulling tendon 1 bends towards +x0
    o = msg.tip.orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx(
        (0.0, 0.0, math.sin(tip.theta / 2), math.cos(tip.theta / 2)), abs=ULP_ABS)
    # backbone samples: n k + 1 of them, s uniform on [0, L], from the base to the tip
    assert len(msg.arc_length) == len(msg.backbone) == len(msg.theta) == len(msg.curvature)
    assert len(msg.arc_length) == n * k + 1
    assert np.asarray(msg.arc_length) == pytest.approx(np.linspace(0.0, design.length_m,
                                                                   n * k + 1), abs=ULP_ABS)
    first, last = msg.backbone[0], msg.backbone[-1]
    assert (first.x, first.y, first.z, msg.theta[0]) == (0.0, 0.0, 0.0, 0.0)
    assert (last.x, last.y, last.z) == pytest.approx((tip.x, tip.y, 0.0),
                                                     abs=RESAMPLED_BACKBONE_ABS)
    assert msg.theta[-1] == pytest.approx(tip.theta, abs=RESAMPLED_BACKBONE_ABS)
    assert msg.curvature[0] == pytest.approx(result.x[0], abs=ROUND_OFF_ABS)  # u(0^+) = x[0]
    # p' = y_b(theta) = [-sin theta, cos theta] (README), to the midpoint rule's accuracy
    # (~1.3e-4 here with h = 1 cm; a wrong sign or axis would be off by ~1e-2 or more)
    p = np.array([[q.x, q.y] for q in msg.backbone])
    mid = 0.5 * (np.asarray(msg.theta[1:]) + np.asarray(msg.theta[:-1]))
    dp = np.diff(p, axis=0) / np.diff(np.asarray(msg.arc_length))[:, None]
    assert dp == pytest.approx(np.column_stack([-np.sin(mid), np.cos(mid)]), abs=MIDPOINT_RULE_ABS)
    # per-subsegment arrays: internal force n = x[1:3] per subsegment, tendon tensions
    assert list(msg.internal_force_x) == result.x[1::3].tolist()
    assert list(msg.internal_force_y) == result.x[2::3].tolist()
    assert list(msg.shooting_state) == result.x.tolist()
    assert list(msg.segment_tension_1) == result.segment_tensions[0].tolist()
    assert list(msg.segment_tension_2) == result.segment_tensions[1].tolist()
    assert msg.segment_tension_1[0] == pytest.approx(T1, abs=ROUND_OFF_ABS)  # base tension
    assert msg.segment_tension_2[0] == pytest.approx(T2, abs=ROUND_OFF_ABS)
    # friction (mu = 0.19, pulling): tendon 1's tension drops from base to tip
    assert msg.segment_tension_1[1] < msg.segment_tension_1[0]
    assert (msg.stability_evaluated, msg.stable) == (True, True)
    assert msg.hole_collision is False
    assert msg.residual == result.residual and 0.0 <= msg.residual < CONVERGED_RESIDUAL_MAX
    assert msg.iterations == result.iterations
    _assert_finite_message(msg)
    _serializes(msg)


def test_configuration_stability_flags_and_defaults(result):
    msg = rc.configuration_to_msg(result)
    assert (msg.stability_evaluated, msg.stable) == (False, False)
    assert msg.header.frame_id == 'tdcr_base'
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    msg = rc.configuration_to_msg(result, frame_id='other', stable=False)
    assert (msg.stability_evaluated, msg.stable) == (True, False)
    assert msg.header.frame_id == 'other'


def test_configuration_round_trip(result, design):
    msg = rc.configuration_to_msg(result, stamp=Time(sec=3), stable=True)
    msg = deserialize_message(serialize_message(msg), Configuration)  # through the wire
    back = rc.configuration_from_msg(msg, design, result.friction_sign)
    assert back.converged is True and back.message == 'from message'
    assert back.design == design
    assert np.array_equal(back.x, result.x)
    assert back.tensions == result.tensions
    assert back.tip == result.tip
    assert back.tip_force == result.tip_force
    assert back.friction_sign == result.friction_sign
    assert np.array_equal(back.segment_tensions, result.segment_tensions)
    assert back.residual == result.residual and back.iterations == result.iterations
    assert back.samples_per_segment == result.samples_per_segment
    assert back.min_chord_m == pytest.approx(result.min_chord_m, rel=ROUND_OFF_REL)
    assert back.hole_collision == result.hole_collision
    assert np.array_equal(back.internal_forces, result.internal_forces)
    bb, ref = back.backbone, result.backbone
    assert bb.position.shape == ref.position.shape
    assert np.max(np.abs(bb.position - ref.position)) <= ROUND_OFF_ABS
    assert np.max(np.abs(bb.theta - ref.theta)) <= ROUND_OFF_ABS
    assert np.max(np.abs(bb.curvature - ref.curvature)) <= CURVATURE_ROUND_OFF_ABS
    # and the rebuilt result converts to the same message
    again = rc.configuration_to_msg(back, stamp=Time(sec=3), stable=True)
    assert again == msg


def test_configuration_from_msg_friction_string_and_missing_tensions(result, design):
    msg = rc.configuration_to_msg(result)
    msg.segment_tension_1 = []
    msg.segment_tension_2 = []
    msg.arc_length = []
    back = rc.configuration_from_msg(msg, design, 'pulling')
    assert back.friction_sign == result.friction_sign  # T1 >= T2: (+1, +1)
    # recomputed from x: the same tensions the solver reported
    assert back.segment_tensions == pytest.approx(result.segment_tensions, abs=ROUND_OFF_ABS)
    assert back.samples_per_segment == 20


def test_configuration_from_invalid_msg_names_the_field(result, design):
    msg = rc.configuration_to_msg(result)
    short = rc.configuration_to_msg(result)
    short.shooting_state = list(result.x[:3])
    with pytest.raises(ValueError, match='shooting_state'):
        rc.configuration_from_msg(short, design)
    with pytest.raises(ValueError, match='shooting_state'):
        rc.configuration_from_msg(msg, preset('paper-1disk'))
    bad = rc.configuration_to_msg(result)
    bad.tension_1 = math.nan
    with pytest.raises(ValueError, match='tension_1'):
        rc.configuration_from_msg(bad, design)
    bad = rc.configuration_to_msg(result)
    bad.segment_tension_2 = [1.0]
    with pytest.raises(ValueError, match='segment_tension_2'):
        rc.configuration_from_msg(bad, design)


@pytest.mark.parametrize('case', ['time-limit', 'bad-x0'])
def test_no_nan_in_messages_of_failed_solves(design, header, case):
    if case == 'time-limit':
        res = forward_statics(design, T1, T2, time_limit_s=1e-6)
    else:  # the residual overflows at the initial guess: NaN tip and tensions
        res = forward_statics(design, T1, T2, x0=np.full(6, 1e308))
        assert math.isnan(res.tip.x)
        assert np.isnan(res.segment_tensions).all()
    assert not res.converged
    assert not math.isfinite(res.residual)
    msg = rc.configuration_to_msg(res, stamp=header.stamp, stable=False)
    _assert_finite_message(msg)
    _serializes(msg)
    assert msg.residual == sys.float_info.max  # "unknown", never inf
    assert (msg.tension_1, msg.tension_2) == (T1, T2)
    assert len(msg.shooting_state) == 6
    path = rc.path_from_result(res, header)
    if case == 'bad-x0':
        assert len(msg.arc_length) == len(msg.backbone) == len(msg.theta) == 0
        assert len(msg.curvature) == len(msg.segment_tension_1) == 0
        assert (msg.tip.position.x, msg.tip.position.y, msg.tip_angle) == (0.0, 0.0, 0.0)
        assert msg.tip.orientation.w == 1.0
        assert path.poses == []
        with pytest.raises(ValueError, match='tip'):
            rc.tip_pose_stamped(res, header)
    else:
        assert len(path.poses) == len(msg.backbone) > 0
        _assert_finite_message(path)
        _assert_finite_message(rc.tip_pose_stamped(res, header))
    _serializes(path)


# --------------------------------------------------------------------------- poses
def test_path_from_result(result, header):
    path = rc.path_from_result(result, header)
    assert isinstance(path, PathMsg)
    bb = result.backbone
    assert len(path.poses) == len(bb.s) == 2 * 20 + 1
    assert path.header == header and path.header is not header
    for pose in path.poses:
        assert pose.header == header and pose.header is not header
        assert pose.header is not path.header
    p0, o0 = path.poses[0].pose.position, path.poses[0].pose.orientation
    assert (p0.x, p0.y, p0.z) == (0.0, 0.0, 0.0)
    assert (o0.x, o0.y, o0.z, o0.w) == (0.0, 0.0, 0.0, 1.0)
    pl, ol = path.poses[-1].pose.position, path.poses[-1].pose.orientation
    tip = result.tip
    assert (pl.x, pl.y, pl.z) == pytest.approx((tip.x, tip.y, 0.0), abs=RESAMPLED_BACKBONE_ABS)
    assert (ol.x, ol.y, ol.z, ol.w) == pytest.approx(
        (0.0, 0.0, math.sin(tip.theta / 2), math.cos(tip.theta / 2)), abs=RESAMPLED_BACKBONE_ABS)
    for k in (5, 23, 37):
        pose = path.poses[k].pose
        assert (pose.position.x, pose.position.y) == (bb.position[k, 0], bb.position[k, 1])
        R = _rotation(pose.orientation)
        th = bb.theta[k]
        assert R[:2, 1] == pytest.approx([-math.sin(th), math.cos(th)], abs=ULP_ABS)
    _serializes(path)


def test_tip_pose_stamped(result, header):
    ps = rc.tip_pose_stamped(result, header)
    assert ps.header == header and ps.header is not header
    tip = result.tip
    p, o = ps.pose.position, ps.pose.orientation
    assert (p.x, p.y, p.z) == (tip.x, tip.y, 0.0)
    assert rc.angle_from_quaternion(o) == pytest.approx(tip.theta, abs=ULP_ABS)
    assert (o.z, o.w) == pytest.approx((math.sin(tip.theta / 2), math.cos(tip.theta / 2)),
                                       abs=ULP_ABS)
    _serializes(ps)


# --------------------------------------------------------------------------- stability
def test_stability_margin_msg(design, header):
    t_bp = design.youngs_modulus_pa * design.second_moment_m4 * math.pi**2 \
        / (design.length_m / design.num_disks) ** 2
    msg = rc.stability_margin_msg(header, T1, T2, t_bp, True, True)
    assert isinstance(msg, StabilityMargin)
    assert msg.header == header and msg.header is not header
    assert (msg.tension_1, msg.tension_2, msg.critical_tension) == (T1, T2, t_bp)
    assert msg.margin == pytest.approx(t_bp - 9.0, rel=ULP_REL)
    assert (msg.stable, msg.converged) == (True, True)
    beyond = rc.stability_margin_msg(header, t_bp, 1.0, t_bp, False, False)
    assert beyond.margin == pytest.approx(-1.0, rel=ROUND_OFF_REL)
    assert (beyond.stable, beyond.converged) == (False, False)
    _serializes(msg)
    with pytest.raises(ValueError, match='critical_tension'):
        rc.stability_margin_msg(header, T1, T2, math.nan, True, True)
    with pytest.raises(ValueError, match='tension_2'):
        rc.stability_margin_msg(header, T1, math.inf, t_bp, True, True)


# --------------------------------------------------------------------------- time
@pytest.mark.parametrize(('seconds', 'sec', 'nanosec'), [
    (0.0, 0, 0),
    (12.5, 12, 500_000_000),
    (1.25e-7, 0, 125),
    (1.9999999999, 2, 0),  # rounds up to the next second
    (-1.25, -2, 750_000_000),
    (1_700_000_000.0, 1_700_000_000, 0),
])
def test_stamp_round_trip(seconds, sec, nanosec):
    stamp = rc.stamp_from_seconds(seconds)
    assert isinstance(stamp, Time)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec)
    assert rc.seconds_from_stamp(stamp) == pytest.approx(seconds, abs=STAMP_RESOLUTION_S)
    _serializes(stamp)


def test_stamp_invalid_and_rclpy_time():
    with pytest.raises(ValueError, match='stamp'):
        rc.stamp_from_seconds(math.nan)
    with pytest.raises(ValueError, match='stamp'):
        rc.stamp_from_seconds(1e12)  # beyond int32 seconds
    from rclpy.time import Time as RclpyTime  # accepted where a stamp is expected

    t = RclpyTime(seconds=5, nanoseconds=7)
    assert rc.seconds_from_stamp(t) == pytest.approx(5.000000007, abs=ROUND_OFF_ABS)
