"""The full loop on the hardware path: the tension controller and the real driver node, each in
its own process, the driver talking the real protocol over a pseudo-terminal to the fake
Arduino (firmware + motor shield + the rig plant read by the ADC) in this process. The
controller's wiring check, the issue's 1 -> 10 N step and the emergency stop, observed over
DDS and at the fake motors."""

from __future__ import annotations

import time

import pytest
from std_srvs.srv import SetBool, Trigger
from support.loop_probe import RUNNING, TIMEOUT_S, assess, running, step_response
from support.processes import config, start_node
from support.tolerances import (
    ESTOP_AT_MOTORS_S,
    FAKE_OVERSHOOT_PCT,
    PRETENSION_ABS_N,
    SETTLE_S,
    STEADY_STD_N,
    TRUE_TENSION_ABS_N,
)

from tdcr_driver.fakes.arduino import FakeArduino
from tdcr_driver.fakes.shared_plant import SharedRigPlant
from tdcr_driver.plant import RigPlant

DRIVER = "driver_node"
CTRL = "tension_controller"


@pytest.fixture(scope="module")
def loop(ros_context):
    fake = FakeArduino(SharedRigPlant(RigPlant(seed=5))).start()
    driver = start_node(DRIVER, "--params-file", str(config("tdcr_driver", "driver.yaml")),
                          "-p", f"port:={fake.port}")
    ctrl = start_node(CTRL, "--params-file", str(config("tdcr_driver", "tension_controller.yaml")))
    try:
        with running(ros_context, "driver_loop_probe", (ctrl, driver), 2 * TIMEOUT_S) as probe:
            yield probe, fake
    finally:
        fake.stop()


def _mean_duties(fake, t0: float, t1: float) -> tuple[float, float]:
    """The time-weighted mean of the duties the fake motors applied in [t0, t1] (counts)."""
    changes = [c for c in fake.history_since(0.0) if c.time_s <= t1]
    before = [c for c in changes if c.time_s <= t0]
    steps = ([before[-1]] if before else []) + [c for c in changes if c.time_s > t0]
    sums = [0.0, 0.0]
    for k, c in enumerate(steps):
        start = max(c.time_s, t0)
        end = steps[k + 1].time_s if k + 1 < len(steps) else t1
        sums[0] += c.duty_1 * (end - start)
        sums[1] += c.duty_2 * (end - start)
    return sums[0] / (t1 - t0), sums[1] / (t1 - t0)


def test_wiring_check_passes_and_the_pretension_is_held_at_the_motors(loop):
    probe, fake = loop
    t0 = time.monotonic()
    probe.spin(1.0)
    t1, t2 = fake.plant.tensions_n()
    assert abs(t1 - 1.0) < PRETENSION_ABS_N and abs(t2 - 1.0) < PRETENSION_ABS_N, (t1, t2)
    # holding a tension needs a pulling duty on this plant: on average over the second (the
    # PI's duty moves with the 0.05 N sensor noise around the holding duty, so one instant
    # may dip below zero)
    d1, d2 = _mean_duties(fake, t0, time.monotonic())
    assert d1 > 0 and d2 > 0, (d1, d2)


def test_step_both_1_to_10_through_the_driver(loop):
    probe, fake = loop
    t, y = step_response(probe, (1.0, 1.0), (10.0, 10.0))
    for j in range(2):
        settle, over, std = assess(t, y[:, j], 1.0, 10.0)
        print(f"tendon {j + 1}: settles in {settle:.2f} s, overshoot {over:.1f} %, "
              f"std {std:.3f} N")
        assert settle <= SETTLE_S, f"tendon {j + 1} settles in {settle:.2f} s"
        assert over <= FAKE_OVERSHOOT_PCT, f"tendon {j + 1} overshoot {over:.1f} %"
        assert std <= STEADY_STD_N
    true = fake.plant.tensions_n()
    assert (true[0] == pytest.approx(10.0, abs=TRUE_TENSION_ABS_N)
            and true[1] == pytest.approx(10.0, abs=TRUE_TENSION_ABS_N))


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
    assert released[0].time_s - t0 < ESTOP_AT_MOTORS_S
    probe.spin(1.0)
    assert fake.applied_duties == (0, 0)
    assert [c for c in fake.history_since(released[0].time_s)
            if (c.duty_1, c.duty_2) != (0, 0)] == []
    assert probe.call(probe.enable, SetBool.Request(data=True)).success
    assert probe.spin(TIMEOUT_S, until=lambda: probe.mode() == RUNNING)
