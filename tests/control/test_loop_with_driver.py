"""The full loop on the hardware path: the tension controller and the real driver node, each in
its own process, the driver talking the real protocol over a pseudo-terminal to the fake
Arduino (firmware + motor shield + the rig plant read by the ADC) in this process. The
controller's wiring check, the issue's 1 -> 10 N step and the emergency stop, observed over
DDS and at the fake motors."""

from __future__ import annotations

import sys
import time

import pytest
from control_processes import CONFIG, start_module, stop
from loop_probe import RUNNING, TIMEOUT_S, Rig, assess, step_response
from std_srvs.srv import SetBool, Trigger

from tdcr_driver.fakes.arduino import FakeArduino
from tdcr_driver.fakes.shared_plant import SharedRigPlant
from tdcr_driver.plant import RigPlant

DRIVER = "tdcr_driver.nodes.driver_node"
CTRL = "tdcr_driver.nodes.tension_controller_node"


@pytest.fixture(scope="module")
def loop(ros_context):
    fake = FakeArduino(SharedRigPlant(RigPlant(seed=5))).start()
    driver = start_module(DRIVER, "--params-file", str(CONFIG / "driver.yaml"),
                          "-p", f"port:={fake.port}")
    ctrl = start_module(CTRL, "--params-file", str(CONFIG / "tension_controller.yaml"))
    probe = Rig(ros_context, "driver_loop_probe", "/tdcr")
    try:
        assert probe.spin(2 * TIMEOUT_S, until=lambda: probe.mode() == RUNNING), \
            f"controller not running through the driver (mode {probe.mode()})"
        yield probe, fake
    finally:
        probe.close()
        for proc in (ctrl, driver):
            out = stop(proc)
            if proc.returncode not in (0, -15, 143):
                print(out, file=sys.stderr)
        fake.stop()


def test_wiring_check_passes_and_the_pretension_is_held_at_the_motors(loop):
    probe, fake = loop
    probe.spin(1.0)
    t1, t2 = fake.plant.tensions_n()
    assert abs(t1 - 1.0) < 0.3 and abs(t2 - 1.0) < 0.3, (t1, t2)
    d1, d2 = fake.applied_duties
    assert d1 > 0 and d2 > 0  # holding a tension needs a pulling duty on this plant


#: The fake's plant is the rig plant the gains are tuned on (the simulator's), but the loop
#: runs through the real driver, a pty and two more processes on a shared machine: its
#: latency varies from run to run, and so does the overshoot of the 0.1 s mean (1-7 % measured
#: here, settling in 0.8-1.2 s), so the overshoot bound here is 10 %.
FAKE_OVERSHOOT_PCT = 10.0


def test_step_both_1_to_10_through_the_driver(loop):
    probe, fake = loop
    t, y = step_response(probe, (1.0, 1.0), (10.0, 10.0))
    for j in range(2):
        settle, over, std = assess(t, y[:, j], 1.0, 10.0)
        print(f"tendon {j + 1}: settles in {settle:.2f} s, overshoot {over:.1f} %, "
              f"std {std:.3f} N")
        assert settle <= 2.0, f"tendon {j + 1} settles in {settle:.2f} s"
        assert over <= FAKE_OVERSHOOT_PCT, f"tendon {j + 1} overshoot {over:.1f} %"
        assert std <= 0.1
    true = fake.plant.tensions_n()
    assert true[0] == pytest.approx(10.0, abs=0.3) and true[1] == pytest.approx(10.0, abs=0.3)


def test_emergency_stop_releases_the_fake_motors_until_re_enabled(loop):
    probe, fake = loop
    assert fake.applied_duties != (0, 0)
    t0 = time.monotonic()
    assert probe.call(probe.estop, Trigger.Request()).success
    # the release reaches the motors at once (a command period plus the link)
    released = [c for c in fake.history_since(t0) if (c.duty_1, c.duty_2) == (0, 0)]
    deadline = time.monotonic() + 2.0
    while not released and time.monotonic() < deadline:
        probe.spin(0.01)
        released = [c for c in fake.history_since(t0) if (c.duty_1, c.duty_2) == (0, 0)]
    assert released, "the fake motors were not released"
    print(f"release at the motors {1e3 * (released[0].time_s - t0):.1f} ms after the call")
    assert released[0].time_s - t0 < 0.5
    probe.spin(1.0)
    assert fake.applied_duties == (0, 0)
    assert [c for c in fake.history_since(released[0].time_s)
            if (c.duty_1, c.duty_2) != (0, 0)] == []
    assert probe.call(probe.enable, SetBool.Request(data=True)).success
    assert probe.spin(TIMEOUT_S, until=lambda: probe.mode() == RUNNING)
