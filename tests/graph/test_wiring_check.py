"""The controller's start-up wiring check against a scripted tendon plant in this process (the
controller in its own process): correct wiring passes, also with the robot's coupling (pulling
tendon 1 loads tendon 2 by 0.94x until motor 2's gear slips); crossed motors, a reversed motor
and a disconnected tendon are FAULTs with a reason, and the motors are released. Readings
carry 0.05 N of noise, as the rig's."""

from __future__ import annotations

import math
import random
import time

import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from support.loop_probe import RUNNING, TIMEOUT_S, Rig
from support.processes import config, start_node, stop

CTRL = "tension_controller"
FAULT = 3.0
STALL_N, TAU_S = 54.0, 0.1
#: tension of the other tendon per N of the pulled one while its motor's gear holds
#: (the paper's 2-disk robot: c / (1/k_s + c) with c = 0.78 mm/N, k_s = 20 kN/m), and the
#: tension at which the gear slips (Coulomb friction 0.01 N m on a 10 mm pulley)
COUPLING, SLIP_N = 0.94, 1.0
#: sensor noise of the readings (N), as the rig's amplifier
NOISE_N = 0.05


def plant_step(kind: str, duty, tension, dt):
    """One step of the scripted plant: first-order tension towards the stall tension of the
    duty that drives each tendon (``kind`` says which motor drives which tendon, and how)."""
    d1, d2 = duty
    a = 1.0 - math.exp(-dt / TAU_S)
    if kind == "crossed":
        drive = (d2, d1)
    elif kind == "reversed":  # motor 1 winds the wrong way: its tendon goes slack
        drive = (-d1, d2)
    elif kind == "disconnected":
        drive = (0.0, d2)
    else:
        drive = (d1, d2)
    target = [max(0.0, STALL_N * d) for d in drive]
    if kind == "coupled":  # tendon 2 follows tendon 1 through the robot until motor 2 slips
        target[1] = max(target[1], min(COUPLING * tension[0], SLIP_N))
    if kind == "reversed":  # pretensioned by hand: positive duty lowers tendon 1's tension
        target[0] = max(0.0, 2.0 + STALL_N * drive[0])
    return [t + a * (g - t) for t, g in zip(tension, target, strict=True)]


def run_startup(ctx, kind: str, seconds: float):
    ns = f"/wiring_{kind}"
    ctrl = start_node(CTRL, "--params-file", str(config("tdcr_driver", "tension_controller.yaml")),
                        "-r", f"__ns:={ns}")
    probe = Rig(ctx, f"wiring_probe_{kind}", ns)
    pub = probe.node.create_publisher(JointState, f"{ns}/tendon_tensions",
                                      qos_profile_sensor_data)
    tension = [2.0, 0.0] if kind == "reversed" else [0.0, 0.0]
    rng = random.Random(7)
    try:
        assert probe.spin(TIMEOUT_S, until=lambda: pub.get_subscription_count() > 0)
        end, last = time.monotonic() + seconds, time.monotonic()
        while time.monotonic() < end and probe.mode() not in (RUNNING, FAULT):
            now = time.monotonic()
            duty = probe.commands[-1][1] if probe.commands else [0.0, 0.0]
            tension = plant_step(kind, duty, tension, now - last)
            last = now
            pub.publish(JointState(name=["tendon_1", "tendon_2"],
                                   effort=[t + rng.gauss(0.0, NOISE_N) for t in tension]))
            probe.spin(0.01)
        mode = probe.mode()
        probe.diag.clear()
        probe.spin(2.5, until=lambda: any(st.name.endswith("tension control")
                                          for arr in probe.diag for st in arr.status))
        messages = [st.message for arr in probe.diag for st in arr.status
                    if st.name.endswith("tension control")]
        return mode, messages, probe.commands[-1][1]
    finally:
        probe.close()
        stop(ctrl)


@pytest.mark.parametrize("kind", ["straight", "coupled"])
def test_correct_wiring_passes(ros_context, kind):
    mode, _, _ = run_startup(ros_context, kind, 2 * TIMEOUT_S)
    assert mode == RUNNING


@pytest.mark.parametrize(("kind", "reason"), [
    ("crossed", "motors crossed"), ("reversed", "polarity reversed"),
    ("disconnected", "did not rise")])
def test_wrong_wiring_is_a_fault_with_its_reason(ros_context, kind, reason):
    mode, messages, last_command = run_startup(ros_context, kind, 2 * TIMEOUT_S)
    assert mode == FAULT
    assert messages and reason in messages[-1], messages
    assert last_command == [0.0, 0.0]  # released
