"""One stability limit (issue 7): the softening node follows the tension controller's live
``limits.critical_margin`` (real processes of both nodes, the shared parameter file)."""

from __future__ import annotations

import itertools
import math
import time

import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from support.processes import config, start, stop
from support.tolerances import LIMIT_REL, PLANNED_TOTAL_ABS_N, TENSION_ROUND_OFF_N

from tdcr_model.design import preset
from tdcr_msgs_py.msg import SofteningCommand, SofteningState
from tdcr_msgs_py.srv import SetSofteningCommand

THETA = -math.pi / 4
LIMIT_FILE = config("tdcr_softening", "stability_limit.yaml")
T_BP = preset("paper-2disk").critical_tension_n


@pytest.fixture(scope="module")
def graph(ros_context):
    assert LIMIT_FILE.is_file()
    # the controller without measurements: start-up off, its parameters are what matters here
    ctrl = start("tension_controller", "--ros-args", "--params-file", str(LIMIT_FILE), "-p",
                 "start_enabled:=false")
    soft = start("softening_node", "--ros-args", "--params-file", str(LIMIT_FILE),
                 "-p", "design.friction_coefficient:=0.0", "-p", "ramp_rate_n_per_s:=8.0")
    node = rclpy.create_node("shared_limit_test", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    got = {"sp": [], "state": []}
    node.create_subscription(JointState, "/tdcr/tension_setpoints",
                             lambda m: got["sp"].append(list(m.effort)), 100)
    node.create_subscription(SofteningState, "/tdcr/softening/state",
                             lambda m: got["state"].append(m), 100)
    cmd = node.create_client(SetSofteningCommand, "/tdcr/softening/set_command")
    params = node.create_client(SetParameters, "/tdcr/tension_controller/set_parameters")
    assert cmd.wait_for_service(timeout_sec=20.0)
    assert params.wait_for_service(timeout_sec=20.0)
    yield ex, cmd, params, got
    ex.shutdown()
    node.destroy_node()
    print(stop(soft))
    stop(ctrl)


def _call(ex, client, request):
    fut = client.call_async(request)
    ex.spin_until_future_complete(fut, timeout_sec=30.0)
    assert fut.done()
    return fut.result()


def _wait(ex, condition, timeout=15.0, what="condition"):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        ex.spin_once(timeout_sec=0.02)
        if condition():
            return
    raise AssertionError(f"timed out waiting for {what}")


def _set_controller_margin(graph, margin):
    ex, _, params, _ = graph
    res = _call(ex, params, SetParameters.Request(parameters=[Parameter(
        name="limits.critical_margin",
        value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=margin))]))
    assert res.results[0].successful, res.results[0].reason


def _limit_is(graph, margin):
    got = graph[3]
    return bool(got["state"]) and "tension_controller" in got["state"][-1].limit_source and \
        got["state"][-1].total_tension_limit == pytest.approx(margin * T_BP, rel=LIMIT_REL)


def test_softening_follows_the_controllers_margin_and_rejects_above_it(graph):
    ex, cmd, _, got = graph
    # at start: the controller's value (from the shared file), read by the start-up query
    _wait(ex, lambda: _limit_is(graph, 0.95), what="the controller's limit 0.95 T_BP")
    assert got["state"][-1].limit_source == "controller /tdcr/tension_controller"
    res = _call(ex, cmd, SetSofteningCommand.Request(command=SofteningCommand(
        tip_angle=THETA, mode=SofteningCommand.MODE_TOTAL_TENSION, total_tension=18.0)))
    assert res.success, res.message
    _wait(ex, lambda: got["sp"] and sum(got["sp"][-1]) == pytest.approx(
        18.0, abs=PLANNED_TOTAL_ABS_N), what="setpoints at T_d = 18 N")

    # the controller's margin lowered live: the softening node's limit follows
    got["sp"].clear()
    _set_controller_margin(graph, 0.6)
    limit = 0.6 * T_BP  # 13.23 N
    _wait(ex, lambda: _limit_is(graph, 0.6), what="the new limit 0.6 T_BP")
    # the active command (18 N) is now beyond it: said so, and re-planned to the limit
    _wait(ex, lambda: "re-planned" in got["state"][-1].message, what="the re-plan message")
    assert "beyond the new limit" in got["state"][-1].message
    _wait(ex, lambda: got["sp"] and sum(got["sp"][-1]) == pytest.approx(
        limit, abs=PLANNED_TOTAL_ABS_N), timeout=20.0, what="setpoints at the new limit")
    totals = [sum(sp) for sp in got["sp"]]
    # down from where it was, never up across the limit
    assert max(totals) <= 18.0 + PLANNED_TOTAL_ABS_N
    assert all(b <= a + TENSION_ROUND_OFF_N for a, b in itertools.pairwise(totals))  # monotone down

    # a command above the new limit is rejected with the achievable range
    res = _call(ex, cmd, SetSofteningCommand.Request(command=SofteningCommand(
        tip_angle=THETA, mode=SofteningCommand.MODE_TOTAL_TENSION, total_tension=15.0)))
    assert not res.success
    assert "feasible range" in res.message and f"{limit:.3f}]" in res.message, res.message
    # a stiffness only reachable above the new limit (the paper's K_yy at T_d = 17 N, 5.74 N/m)
    res = _call(ex, cmd, SetSofteningCommand.Request(command=SofteningCommand(
        tip_angle=THETA, mode=SofteningCommand.MODE_STIFFNESS, stiffness=6.0,
        stiffness_direction=math.pi / 2)))
    assert not res.success
    assert "achievable range" in res.message and f"{limit:.3f}] N" in res.message, res.message

    # and raised again: a command up to the new value is accepted
    _set_controller_margin(graph, 0.9)
    _wait(ex, lambda: _limit_is(graph, 0.9), what="the limit 0.9 T_BP")
    res = _call(ex, cmd, SetSofteningCommand.Request(command=SofteningCommand(
        tip_angle=THETA, mode=SofteningCommand.MODE_TOTAL_TENSION, total_tension=15.0)))
    assert res.success, res.message

    # a limit below the smallest T_d of theta_d: nothing to re-plan to, the setpoints hold
    _set_controller_margin(graph, 0.1)
    _wait(ex, lambda: _limit_is(graph, 0.1), what="the limit 0.1 T_BP")
    _wait(ex, lambda: "holding the current setpoints" in got["state"][-1].message,
          what="the hold message")
    assert "not reachable" in got["state"][-1].message
    n = len(got["sp"])
    _wait(ex, lambda: len(got["sp"]) > n + 5, what="more setpoints")
    assert all(sp == got["sp"][n] for sp in got["sp"][n:]), "setpoints moved while held"
