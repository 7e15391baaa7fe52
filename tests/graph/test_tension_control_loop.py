"""The tension controller and the simulator in separate processes, observed over DDS: start-up,
step responses, setpoint rejections, emergency stop; and the controller alone against this
process's measurements for the stale-measurement release."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
from support.loop_probe import RUNNING, TIMEOUT_S, Rig, assess, hold, running, step_response
from support.processes import config, start_node, stop
from support.tolerances import (
    CONTROLLER_JITTER_S,
    ESTOP_PUBLISH_S,
    SETTLE_S,
    STEADY_STD_N,
    STEP_OVERSHOOT_PCT,
    TRIGGER_DELAY_SPLIT_S,
)

from tdcr_model.design import preset

SIM = "simulator_node"
CTRL = "tension_controller"
T_BP = preset("paper-2disk").critical_tension_n


@pytest.fixture(scope="module")
def rig(ros_context):
    sim = start_node(SIM, "--params-file", str(config("tdcr_driver", "simulator.yaml")), "-p",
                     "seed:=3")
    ctrl = start_node(CTRL, "--params-file", str(config("tdcr_driver", "tension_controller.yaml")))
    with running(ros_context, "control_loop_probe", (ctrl, sim)) as probe:
        yield probe


def test_step_both_1_to_10(rig):
    t, y = step_response(rig, (1.0, 1.0), (10.0, 10.0))
    for j in range(2):
        settle, over, std = assess(t, y[:, j], 1.0, 10.0)
        assert settle <= SETTLE_S, f"tendon {j + 1} settles in {settle:.2f} s"
        assert over <= STEP_OVERSHOOT_PCT, f"tendon {j + 1} overshoot {over:.1f} %"
        assert std <= STEADY_STD_N


def test_step_tendon_1_2_to_15_with_tendon_2_at_2(rig):
    t, y = step_response(rig, (2.0, 2.0), (15.0, 2.0))
    for j, (b, a) in enumerate(((2.0, 15.0), (2.0, 2.0))):
        settle, over, std = assess(t, y[:, j], b, a)
        assert settle <= SETTLE_S and over <= STEP_OVERSHOOT_PCT and std <= STEADY_STD_N, (
            j, settle, over, std)


@pytest.mark.parametrize(("bad", "needle"), [
    ((math.nan, 1.0), "not finite"), ((-1.0, 1.0), "negative"), ((60.0, 1.0), "hard limit"),
    ((11.0, 10.5), "T_BP")])
def test_rejected_setpoints_keep_the_previous_one(rig, bad, needle):
    def seen(text):
        for arr in rig.diag:
            for st in arr.status:
                if st.name.endswith("tension control"):
                    reason = {kv.key: kv.value for kv in st.values}.get("last rejection", "")
                    if text in reason:
                        return True
        return False

    # On a loaded machine the controller may briefly see a stale measurement and leave
    # "running"; a setpoint is then rejected as "not running" instead. That is correct
    # behaviour but not the rejection under test: hold again and repeat (at most 3 times).
    for _ in range(3):
        assert hold(rig, (3.0, 4.0))
        before = rig.states[-1].data[2]
        rig.diag.clear()
        rig.setpoint(*bad)
        assert rig.spin(5.0, until=lambda b=before: rig.states[-1].data[2] >= b + 1), \
            "not rejected"
        rig.spin(5.0, until=lambda: seen(needle) or seen("not running"))
        if seen(needle):
            break
    rig.spin(0.3)
    assert rig.held_setpoint() == (3.0, 4.0)
    assert seen(needle)


def test_allow_beyond_critical_accepts_the_total(rig):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    client = rig.node.create_client(SetParameters, "/tdcr/tension_controller/set_parameters")
    value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
    res = rig.call(client, SetParameters.Request(parameters=[
        Parameter(name="allow_beyond_critical", value=value)]))
    assert res.results[0].successful
    try:
        total = (11.0, 10.5)
        assert sum(total) > 0.95 * T_BP
        assert hold(rig, total)
    finally:
        rig.setpoint(2.0, 2.0)
        value.bool_value = False
        rig.call(client, SetParameters.Request(parameters=[
            Parameter(name="allow_beyond_critical", value=value)]))


def test_emergency_stop_releases_at_once_until_enabled(rig):
    assert hold(rig, (6.0, 6.0))
    rig.spin(1.0)
    assert rig.commands[-1][1][0] > 0.05
    t0 = time.monotonic()
    assert rig.call(rig.estop, Trigger.Request()).success
    rig.spin(0.05)
    zero = [t for t, d in rig.commands if t >= t0 and d == [0.0, 0.0]]
    assert zero and zero[0] - t0 < ESTOP_PUBLISH_S  # published by the service itself
    rig.spin(1.0)
    assert all(d == [0.0, 0.0] for t, d in rig.commands if t > zero[0])
    rig.setpoint(5.0, 5.0)  # ignored while stopped
    rig.spin(0.5)
    assert rig.commands[-1][1] == [0.0, 0.0]
    assert max(rig.tensions[-1].effort) < 1.0  # no motion: the tendons slackened
    assert rig.call(rig.enable, SetBool.Request(data=True)).success
    assert rig.spin(TIMEOUT_S, until=lambda: rig.mode() == RUNNING)


def test_stale_measurement_releases_within_three_periods(ros_context):
    ctrl = start_node(CTRL, "--params-file", str(config("tdcr_driver", "tension_controller.yaml")),
                        "-r", "__ns:=/stale")
    probe = Rig(ros_context, "stale_probe", "/stale")
    pub = probe.node.create_publisher(JointState, "/stale/tendon_tensions",
                                      qos_profile_sensor_data)
    try:
        assert probe.spin(TIMEOUT_S, until=lambda: probe.commands), "no motor_commands"
        # feed measurements at 100 Hz until the start-up ramp commands a positive duty
        end = time.monotonic() + TIMEOUT_S
        while time.monotonic() < end and not (probe.commands and probe.commands[-1][1][0] > 0):
            pub.publish(JointState(name=["tendon_1", "tendon_2"], effort=[0.0, 0.0]))
            probe.spin(0.01)
        assert probe.commands[-1][1][0] > 0
        last = time.monotonic()  # measurements stop here
        probe.spin(1.0)
        zero = [t for t, d in probe.commands if t > last and d == [0.0, 0.0]]
        assert zero, "no release"
        # stale after max(3 x 50 ms, 100 ms) = 150 ms; released at the next period (+ jitter)
        assert zero[0] - last < 0.15 + 3 * 0.05 + CONTROLLER_JITTER_S
        assert all(d == [0.0, 0.0] for t, d in probe.commands if t >= zero[0])
        assert probe.mode() == 5.0  # stale
    finally:
        probe.close()
        stop(ctrl)


@pytest.mark.parametrize("trigger", ["measurement", "timer"])
def test_measurement_trigger_sends_the_command_in_the_readings_callback(ros_context, trigger):
    """Readings at the control rate (20 Hz): with ``loop_trigger: measurement`` each reading
    is answered by a command within its callback (median delay of a few ms over DDS); on the
    timer the delay is spread over the period (median ~25 ms). Loose bounds: behaviour, not
    performance (bench/control_bench.py measures that)."""
    ns = f"/trigger_{trigger}"
    ctrl = start_node(CTRL, "--params-file", str(config("tdcr_driver", "tension_controller.yaml")),
                        "-r", f"__ns:={ns}", "-p", f"loop_trigger:={trigger}",
                        "-p", "start_enabled:=false")
    probe = Rig(ros_context, f"trigger_probe_{trigger}", ns)
    pub = probe.node.create_publisher(JointState, f"{ns}/tendon_tensions",
                                      qos_profile_sensor_data)
    try:
        assert probe.spin(TIMEOUT_S, until=lambda: probe.commands), "no motor_commands"
        assert probe.spin(TIMEOUT_S, until=lambda: pub.get_subscription_count() > 0)
        delays = []
        for _ in range(60):
            probe.commands.clear()
            sent = time.monotonic()
            pub.publish(JointState(name=["tendon_1", "tendon_2"], effort=[0.5, 0.5]))
            probe.spin(0.05, until=lambda: bool(probe.commands))
            if probe.commands:
                delays.append(probe.commands[0][0] - sent)
            probe.spin(max(0.0, sent + 0.05 - time.monotonic()))
        median = float(np.median(delays))
        print(f"{trigger}: median delay reading -> command {1e3 * median:.1f} ms "
              f"({len(delays)} of 60)")
        assert len(delays) >= 50
        if trigger == "measurement":
            assert median < TRIGGER_DELAY_SPLIT_S
        else:
            assert median > TRIGGER_DELAY_SPLIT_S
    finally:
        probe.close()
        stop(ctrl)
