"""The softening node in its own process: commands by topic and service, setpoints, ramps,
rejections that keep the last good command."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from support.processes import start, stop
from support.tolerances import (
    DIRECTIONAL_STIFFNESS_REL,
    NODE_AXIS_STIFFNESS_REL,
    NODE_STIFFNESS_REL,
    PLANNED_STIFFNESS_REL,
    RATE_LIMIT_SLACK,
    STAMP_FLOOR_S,
    T_BP_DECIMALS_REL,
    TENSION_ROUND_OFF_N,
)

from tdcr_model.design import preset
from tdcr_model.stiffness import tip_stiffness_at
from tdcr_msgs_py.msg import SofteningCommand, SofteningState
from tdcr_msgs_py.srv import SetSofteningCommand

THETA = -math.pi / 4
RATE = 8.0  # N/s


@pytest.fixture(scope="module")
def graph(ros_context):
    proc = start("softening_node", "--ros-args", "-p", "design.friction_coefficient:=0.0",
                 "-p", f"ramp_rate_n_per_s:={RATE}")
    node = rclpy.create_node("softening_test", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    got = {"sp": [], "state": []}
    node.create_subscription(JointState, "/tdcr/tension_setpoints",
                             lambda m: got["sp"].append((time.monotonic(), m)), 100)
    node.create_subscription(SofteningState, "/tdcr/softening/state",
                             lambda m: got["state"].append(m), 100)
    cli = node.create_client(SetSofteningCommand, "/tdcr/softening/set_command")
    assert cli.wait_for_service(timeout_sec=20.0)
    yield node, ex, cli, got, proc
    ex.shutdown()
    node.destroy_node()
    stop(proc)


def _call(graph, cmd):
    _, ex, cli, _, _ = graph
    fut = cli.call_async(SetSofteningCommand.Request(command=cmd))
    ex.spin_until_future_complete(fut, timeout_sec=30.0)
    assert fut.done()
    return fut.result()


def _spin(graph, seconds):
    ex = graph[1]
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.02)


def _settle(graph, target, timeout=15.0):
    got = graph[3]
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        graph[1].spin_once(timeout_sec=0.02)
        if got["sp"] and np.allclose(got["sp"][-1][1].effort, target, atol=TENSION_ROUND_OFF_N):
            return
    raise AssertionError(f"setpoints did not reach {target}: {got['sp'][-1][1].effort}")


def test_stiffness_command_gives_setpoints_with_that_stiffness(graph):
    res = _call(graph, SofteningCommand(tip_angle=THETA, mode=SofteningCommand.MODE_STIFFNESS,
                                        stiffness=10.0, stiffness_direction=math.pi / 2))
    assert res.success, res.message
    assert res.predicted_stiffness == pytest.approx(10.0, rel=PLANNED_STIFFNESS_REL)
    d = preset("paper-2disk").with_overrides(friction_coefficient=0.0)
    assert tip_stiffness_at(d, t1=res.tension_1, t2=res.tension_2).kyy == \
        pytest.approx(10.0, rel=NODE_STIFFNESS_REL)
    _settle(graph, [res.tension_1, res.tension_2])
    sp = graph[3]["sp"][-1][1]
    assert list(sp.name) == ["tendon_1", "tendon_2"]
    state = graph[3]["state"][-1]
    assert state.active and state.message == "ok"
    assert state.total_tension == pytest.approx(res.tension_1 + res.tension_2)
    # no controller in this graph: the node's own margin (0.95), and the state says so
    assert "standalone" in state.limit_source
    assert state.total_tension_limit == pytest.approx(0.95 * 22.043, rel=T_BP_DECIMALS_REL)
    _assert_axis_stiffness_at_the_setpoints(graph)


def _assert_axis_stiffness_at_the_setpoints(graph):
    """K_xx, K_yy of the state equal the stiffness core's at the published setpoints (forward
    statics at those tensions, fixed-tensions mode: the node's default), within 1 %."""
    _spin(graph, 0.2)
    sp = list(graph[3]["sp"][-1][1].effort)
    state = graph[3]["state"][-1]
    assert [state.tension_1, state.tension_2] == pytest.approx(sp, abs=TENSION_ROUND_OFF_N)
    d = preset("paper-2disk").with_overrides(friction_coefficient=0.0)
    ref = tip_stiffness_at(d, t1=sp[0], t2=sp[1])
    assert ref.ok, ref.message
    assert state.predicted_stiffness_xx == pytest.approx(ref.kxx, rel=NODE_AXIS_STIFFNESS_REL)
    assert state.predicted_stiffness_yy == pytest.approx(ref.kyy, rel=NODE_AXIS_STIFFNESS_REL)
    if state.command.stiffness_direction == math.pi / 2:  # along y0: K_d is K_yy
        assert state.predicted_stiffness == pytest.approx(state.predicted_stiffness_yy,
                                                          rel=DIRECTIONAL_STIFFNESS_REL)


def test_infeasible_command_is_rejected_and_setpoints_hold(graph):
    before = list(graph[3]["sp"][-1][1].effort)
    res = _call(graph, SofteningCommand(tip_angle=THETA, mode=SofteningCommand.MODE_STIFFNESS,
                                        stiffness=50.0, stiffness_direction=math.pi / 2))
    assert not res.success
    assert "achievable range" in res.message
    _spin(graph, 0.5)
    assert list(graph[3]["sp"][-1][1].effort) == pytest.approx(before)
    assert graph[3]["state"][-1].message.startswith("stiffness 50")
    bad = _call(graph, SofteningCommand(tip_angle=math.nan, mode=1, total_tension=10.0))
    assert not bad.success and "tip_angle" in bad.message
    bad = _call(graph, SofteningCommand(tip_angle=THETA, mode=7))
    assert not bad.success and "mode" in bad.message


def test_total_tension_step_is_ramped_at_the_rate_limit(graph):
    got = graph[3]
    start = list(got["sp"][-1][1].effort)
    got["sp"].clear()
    res = _call(graph, SofteningCommand(tip_angle=THETA,
                                        mode=SofteningCommand.MODE_TOTAL_TENSION,
                                        total_tension=sum(start) + 8.0))
    assert res.success, res.message
    _settle(graph, [res.tension_1, res.tension_2], timeout=20.0)
    eff = np.array([start] + [list(m.effort) for _, m in got["sp"]])
    stamps = np.array([0.0] + [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                               for _, m in got["sp"]])
    steps = np.abs(np.diff(eff[1:], axis=0)).max(axis=1)
    dts = np.diff(stamps[1:])
    # per tendon never faster than the limit (the node's own clock stamps each setpoint)
    assert np.all(steps <= RATE * np.maximum(dts, STAMP_FLOOR_S) * RATE_LIMIT_SLACK
                  + TENSION_ROUND_OFF_N)
    assert eff.sum(axis=1).max() <= 0.95 * 22.043 + TENSION_ROUND_OFF_N
    assert len(got["sp"]) > 10  # a ramp, not a jump
    _assert_axis_stiffness_at_the_setpoints(graph)


def test_commands_by_topic(graph):
    node, _, _, got, _ = graph
    pub = node.create_publisher(SofteningCommand, "/tdcr/softening_command", 10)
    target = None
    t0 = time.monotonic()
    while time.monotonic() - t0 < 10.0:
        pub.publish(SofteningCommand(tip_angle=THETA, mode=1, total_tension=13.0))
        _spin(graph, 0.2)
        st = got["state"][-1]
        if abs(st.total_tension - 13.0) < TENSION_ROUND_OFF_N:
            target = st
            break
    assert target is not None
    assert target.command.total_tension == 13.0
