"""The driver node in its own process against the fake Arduino on a pty (and the fake PMX on
127.0.0.1): handshake, the tension stream, commands reaching the motors, the safety rules,
the fault matrix, the lifecycle and tare. Timing bounds from the issue carry slack for a
loaded 2-core machine; the measured figures are printed."""

from __future__ import annotations

import itertools
import math
import random
import statistics
import sys
import time

import pytest
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from support.driver import TIMEOUT_S, RosClient, diag_value, start_driver, wait_until
from support.processes import stop
from support.tolerances import (
    ADC_QUANTISED_MEAN_N,
    ADC_SINGLE_READING_N,
    COMMAND_TIMEOUT_EARLIEST_S,
    DRIVER_STREAM_FRACTION_MIN,
    NOISY_MEAN_N,
    PERIOD_REL,
    SLACK_S,
    STAMP_LAG_MAX_S,
    UNPLUG_ERROR_S,
    WATCHDOG_JITTER_S,
)

from tdcr_driver import protocol as p
from tdcr_driver.fakes.arduino import FakeArduino
from tdcr_driver.fakes.pmx import FakePmxServer
from tdcr_driver.fakes.shared_plant import SharedRigPlant
from tdcr_driver.plant import MotorParams, RigParams, RigPlant


def holding_plant(t1: float = 0.0, t2: float = 0.0) -> SharedRigPlant:
    """The rig plant with self-locking gears, forced to (t1, t2) N: a tension forced on it
    stays while the motors are released (on the rig's back-drivable gears it would fall)."""
    plant = SharedRigPlant(RigPlant(RigParams(motor=MotorParams(self_locking=True))))
    plant.set_tensions_n(t1, t2)
    return plant


class Rig:
    def __init__(self, ctx, name, params=(), plant=None, pmx=False, start_fake=True):
        self.plant = plant or SharedRigPlant()
        self.fake = FakeArduino(self.plant)
        if start_fake:
            self.fake.start()
        self.pmx = FakePmxServer(self.plant).start() if pmx else None
        extra = list(params)
        if pmx:
            extra += ["amplifier:=pmx", f"pmx.url:={self.pmx.url}"]
        self.proc = start_driver(self.fake.port, *extra)
        self.client = RosClient(ctx, name)

    def wait_streaming(self, count=5):
        ok = wait_until(lambda: len(self.client.rec.tensions) >= count, TIMEOUT_S)
        assert ok, "no tendon_tensions from the driver:\n" + self.output()
        assert self.proc.poll() is None

    def motors_apply(self, counts, timeout_s=5.0) -> bool:
        """Whether the fake's motors apply the duty ``counts`` within ``timeout_s``."""
        return wait_until(lambda: self.fake.applied_duties == counts, timeout_s)

    def drive(self, d1, d2, counts) -> None:
        """Stream the duties [d1, d2] and wait until the fake's motors apply ``counts``."""
        self.client.stream(d1, d2)
        assert self.motors_apply(counts), self.fake.applied_duties

    def diag(self, predicate, timeout_s=TIMEOUT_S, since=None):
        """First /diagnostics status (received after ``since``) that satisfies predicate."""
        since = time.monotonic() if since is None else since

        def find():
            for r in self.client.rec.diagnostics_since(since):
                if predicate(r.msg.status[0]):
                    return r
            return None
        return wait_until(find, timeout_s)

    def output(self):
        if self.proc.poll() is None:
            return "(driver still running)"
        return self.proc.stdout.read() if self.proc.stdout else ""

    def close(self):
        self.client.close()
        out = stop(self.proc)
        self.fake.stop()
        if self.pmx:
            self.pmx.stop()
        return out


@pytest.fixture
def make_rig(ros_context, request):
    rigs = []

    def make(*params, plant=None, pmx=False, start_fake=True):
        rig = Rig(ros_context, f"driver_test_{len(rigs)}_{random.randrange(10**6)}", params,
                  plant, pmx, start_fake)
        rigs.append(rig)
        return rig
    yield make
    for rig in rigs:
        out = rig.close()
        report = getattr(request.node, "rep_call", None)
        if report is None or report.failed:
            print(f"--- driver output\n{out}", file=sys.stderr)
        assert rig.proc.returncode in (0, -15, 143), out


# ------------------------------------------------------------------ stream and commands
@pytest.mark.parametrize("rate_hz", [100.0, 50.0])
def test_tensions_arrive_with_names_units_stamps_at_the_rate(make_rig, rate_hz):
    rig = make_rig(f"sensor_rate_hz:={rate_hz}", plant=holding_plant(12.0, 3.0))
    rig.wait_streaming()
    t0 = time.monotonic()
    time.sleep(2.0)
    msgs = rig.client.rec.tensions_since(t0)
    assert len(msgs) >= DRIVER_STREAM_FRACTION_MIN * 2.0 * rate_hz
    for r in msgs:
        assert list(r.msg.name) == ["tendon_1", "tendon_2"]
        assert len(r.msg.effort) == 2 and not r.msg.position and not r.msg.velocity
    # effort in N: the fake ADC's 18 counts/N and 102 counts at 0 N, 10-bit steps, 0.05 N noise
    t1 = statistics.fmean(r.msg.effort[0] for r in msgs)
    t2 = statistics.fmean(r.msg.effort[1] for r in msgs)
    assert (t1 == pytest.approx(12.0, abs=ADC_QUANTISED_MEAN_N)
            and t2 == pytest.approx(3.0, abs=ADC_QUANTISED_MEAN_N))
    # stamps: increasing, at the sensor rate, at measurement time (just before reception)
    stamps = [r.msg.header.stamp.sec + 1e-9 * r.msg.header.stamp.nanosec for r in msgs]
    assert all(b > a for a, b in itertools.pairwise(stamps))
    period = statistics.median(b - a for a, b in itertools.pairwise(stamps))
    print(f"rate {rate_hz} Hz: median stamp period {period * 1e3:.2f} ms, {len(msgs)} msgs")
    assert period == pytest.approx(1.0 / rate_hz, rel=PERIOD_REL)
    lag = statistics.median(time.time() - s for s in stamps[-5:])
    assert lag < STAMP_LAG_MAX_S  # wall-clock stamps of this moment, not device time


def test_commands_reach_the_fake_motors(make_rig):
    rig = make_rig()
    rig.wait_streaming()
    rig.drive(0.5, -0.25, (2048, -1024))
    # positive duty pulls: tendon 1's tension rises on the topic
    assert wait_until(lambda: rig.client.rec.tensions[-1].msg.effort[0] > 5.0, 5.0)
    rig.client.stop_stream()
    cmds = [m for m in rig.fake.received if isinstance(m, p.MotorCommand)]
    assert cmds and all(m == p.MotorCommand(2048, -1024) for m in cmds)


def test_command_timeout_commands_release(make_rig):
    rig = make_rig()
    rig.wait_streaming()
    rig.drive(0.4, 0.4, (1638, 1638))
    rig.client.stop_stream()
    last_sent = rig.client.last_command_sent_s
    assert rig.motors_apply((0, 0), 2.0)
    change = next(c for c in rig.fake.history_since(last_sent) if c.duty_1 == 0)
    dt = change.time_s - last_sent
    print(f"command timeout: released {dt * 1e3:.0f} ms after the last command")
    assert change.reason == "release"           # the driver's RELEASE, not the watchdog
    assert COMMAND_TIMEOUT_EARLIEST_S < dt < 0.15 + SLACK_S
    st = rig.diag(lambda s: int(diag_value(s, "command timeouts")) >= 1)
    assert st is not None


def test_nan_and_out_of_range_commands_are_rejected(make_rig):
    rig = make_rig()
    rig.wait_streaming()
    rig.drive(0.4, 0.2, (1638, 819))
    t0 = time.monotonic()
    for bad in ([math.nan, 0.1], [0.1, math.inf], [1.5, 0.0]):
        rig.client.pub.publish(Float64MultiArray(data=bad))
    st = rig.diag(lambda s: int(diag_value(s, "rejected commands")) >= 3, since=t0)
    assert st is not None
    # the previous (safe) command was kept throughout
    assert all((c.duty_1, c.duty_2) == (1638, 819) for c in rig.fake.history_since(t0))
    rig.client.stop_stream()


def test_over_limit_tension_releases_that_motor(make_rig):
    rig = make_rig(plant=holding_plant())
    rig.wait_streaming()
    rig.drive(0.3, 0.3, (1228, 1228))
    t0 = time.monotonic()
    rig.plant.set_tensions_n(48.0, 5.0)
    assert wait_until(lambda: any(c.duty_1 == 0 and c.duty_2 == 1228
                                  for c in rig.fake.history_since(t0)), 2.0), \
        rig.fake.history_since(t0)
    st = rig.diag(lambda s: s.level == s.ERROR and "limit" in s.message, since=t0)
    assert st is not None and int(diag_value(st.msg.status[0], "over limit events")) >= 1
    rig.client.stop_stream()


# ------------------------------------------------------------------ fault matrix
def test_unplug_reports_error_and_replug_recovers(make_rig):
    rig = make_rig()
    rig.wait_streaming()
    rig.drive(0.3, 0.3, (1228, 1228))
    t0 = time.monotonic()
    rig.fake.disappear()
    assert rig.fake.applied_duties == (0, 0)    # no power, no motion
    err = rig.diag(lambda s: s.level == s.ERROR, since=t0, timeout_s=5.0)
    assert err is not None
    print(f"unplug: ERROR on /diagnostics after {(err.time_s - t0) * 1e3:.0f} ms")
    assert err.time_s - t0 < UNPLUG_ERROR_S + SLACK_S
    assert diag_value(err.msg.status[0], "link state") == "disconnected"
    time.sleep(1.0)
    t1 = time.monotonic()
    rig.fake.reappear()
    assert wait_until(lambda: rig.client.rec.tensions_since(t1), 5.0 + 2 * SLACK_S), \
        "no tensions after the device returned"
    back = rig.client.rec.tensions_since(t1)[0].time_s - t1
    print(f"replug: tensions again after {back:.2f} s (reset delay {rig.fake.reset_delay_s} s)")
    assert rig.motors_apply((1228, 1228))
    ok = rig.diag(lambda s: s.level == s.OK and int(diag_value(s, "reconnects")) >= 1,
                  since=t1)
    assert ok is not None
    rig.client.stop_stream()


def test_autostart_waits_for_a_device_that_is_not_there_yet(make_rig):
    rig = make_rig(start_fake=False)
    err = rig.diag(lambda s: s.level == s.ERROR and "cannot open" in s.message)
    assert err is not None, "a missing device must be reported"
    assert rig.proc.poll() is None
    t0 = time.monotonic()
    rig.fake.start()
    assert wait_until(lambda: rig.client.rec.tensions_since(t0), 5.0 + 2 * SLACK_S)
    print(f"autostart: streaming {time.monotonic() - t0:.2f} s after the device appeared")
    ok = rig.diag(lambda s: diag_value(s, "lifecycle state") == "active", since=t0)
    assert ok is not None


def test_firmware_watchdog_releases_when_commands_stop_arriving(make_rig):
    """The link breaks towards the board only (it hears nothing): its own watchdog releases
    within 200 +- 50 ms of the last valid command."""
    rig = make_rig()
    rig.wait_streaming()
    rig.drive(0.3, 0.3, (1228, 1228))
    trips = rig.fake.watchdog_trips   # a loaded machine may have tripped it already
    rig.fake.deaf = True
    t0 = time.monotonic()
    assert rig.motors_apply((0, 0), 2.0)
    (trip,) = [c for c in rig.fake.history_since(t0) if c.reason == "watchdog"]
    wd = trip.time_s - rig.fake.last_command_time_s
    print(f"watchdog: released {wd * 1e3:.0f} ms after the last valid command")
    assert 0.2 <= wd <= 0.2 + WATCHDOG_JITTER_S + SLACK_S
    assert rig.fake.watchdog_trips == trips + 1
    rig.fake.deaf = False
    assert rig.motors_apply((1228, 1228))
    st = rig.diag(lambda s: diag_value(s, "watchdog trips (device)") == str(trips + 1))
    assert st is not None
    rig.client.stop_stream()


def test_garbage_and_corrupted_frames_are_survived_and_counted(make_rig):
    rig = make_rig()
    rig.wait_streaming()
    rng = random.Random(7)
    t0 = time.monotonic()
    rig.fake.inject_garbage(bytes(rng.randrange(256) for _ in range(10_000)))
    rig.fake.corrupt_next_frames(5)
    assert wait_until(lambda: len(rig.client.rec.tensions_since(t0)) >= 50, 10.0)
    st = rig.diag(lambda s: int(diag_value(s, "crc errors (host)")) >= 5
                  and int(diag_value(s, "garbage bytes (host)")) >= 9_000, since=t0)
    assert st is not None
    status = st.msg.status[0]
    assert diag_value(status, "link state") == "connected"
    assert rig.proc.poll() is None


def test_silent_device_is_reopened_and_resumes(make_rig):
    rig = make_rig("hello_timeout_s:=1.0")
    rig.wait_streaming()
    resets = rig.fake.resets
    t0 = time.monotonic()
    rig.fake.silent = True
    err = rig.diag(lambda s: s.level == s.ERROR, since=t0, timeout_s=5.0)
    assert err is not None, "silence not reported"
    assert wait_until(lambda: rig.fake.resets > resets, 5.0)  # reopened (DTR reset)
    rig.fake.silent = False
    t1 = time.monotonic()
    assert wait_until(lambda: rig.client.rec.tensions_since(t1), 10.0)
    assert rig.proc.poll() is None


def test_corrupted_commands_are_counted_by_the_device(make_rig):
    """Frames damaged on the way to the board are rejected there and show in its status."""
    rig = make_rig()
    rig.wait_streaming()
    # write damaged frames into the same pty from this side (a second writer on the line)
    import serial

    port = serial.serial_for_url(rig.fake.port, timeout=0.1)
    try:
        for k in range(3):
            frame = bytearray(p.encode(p.MotorCommand(4000, 4000), 200 + k))
            frame[8] ^= 0xFF
            port.write(bytes(frame))
            time.sleep(0.05)
    finally:
        port.close()
    assert wait_until(lambda: rig.fake.crc_errors >= 3, 5.0)
    assert 4000 not in rig.fake.applied_duties
    st = rig.diag(lambda s: diag_value(s, "crc errors (device)") not in ("", "0"))
    assert st is not None


# ------------------------------------------------------------------ lifecycle, tare, PMX
def _transition(rig, tid):
    res = rig.client.call(rig.client.change_state,
                          ChangeState.Request(transition=Transition(id=tid)))
    return res.success


def _state(rig):
    return rig.client.call(rig.client.get_state, GetState.Request()).current_state.label


def test_lifecycle_transitions_repeatedly_and_deactivate_releases(make_rig):
    rig = make_rig("autostart:=false")
    assert wait_until(lambda: rig.client.get_state.wait_for_service(timeout_sec=0.5), TIMEOUT_S)
    assert _state(rig) == "unconfigured"
    for _ in range(2):
        assert _transition(rig, Transition.TRANSITION_CONFIGURE)
        assert _state(rig) == "inactive"
        assert _transition(rig, Transition.TRANSITION_ACTIVATE)
        assert _state(rig) == "active"
        rig.drive(0.3, 0.3, (1228, 1228))
        assert _transition(rig, Transition.TRANSITION_DEACTIVATE)
        assert _state(rig) == "inactive"
        # released at once, and kept released while commands still arrive
        assert rig.motors_apply((0, 0), 1.0)
        time.sleep(0.3)
        assert rig.fake.applied_duties == (0, 0)
        rig.client.stop_stream()
        assert _transition(rig, Transition.TRANSITION_CLEANUP)
        assert _state(rig) == "unconfigured"
    assert rig.fake.applied_duties == (0, 0)


def test_tare_zeroes_the_offsets(make_rig):
    rig = make_rig("adc.offset_counts:=[150.0, 60.0]", "tare_samples:=20")
    rig.wait_streaming(30)
    before = rig.client.rec.tensions[-1].msg.effort
    assert before[0] == pytest.approx(-48 / 18, abs=ADC_SINGLE_READING_N)
    assert before[1] == pytest.approx(42 / 18, abs=ADC_SINGLE_READING_N)
    res = rig.client.call(rig.client.tare, Trigger.Request())
    assert res.success, res.message
    t0 = time.monotonic()
    assert wait_until(lambda: len(rig.client.rec.tensions_since(t0)) >= 20, 5.0)
    after = rig.client.rec.tensions_since(t0)
    for k in range(2):
        assert statistics.fmean(r.msg.effort[k] for r in after) == pytest.approx(
            0.0, abs=NOISY_MEAN_N)


def test_pmx_backend_over_tcp(make_rig):
    rig = make_rig(plant=holding_plant(7.5, 2.5), pmx=True)
    rig.wait_streaming(20)
    msgs = rig.client.rec.tensions[-10:]
    assert statistics.fmean(r.msg.effort[0] for r in msgs) == pytest.approx(7.5, abs=NOISY_MEAN_N)
    assert statistics.fmean(r.msg.effort[1] for r in msgs) == pytest.approx(2.5, abs=NOISY_MEAN_N)
    assert rig.pmx.queries >= 20
    # a dropped TCP link: reconnects and resumes
    rig.pmx.drop_connections()
    t0 = time.monotonic()
    assert wait_until(lambda: len(rig.client.rec.tensions_since(t0)) >= 10, 10.0)


def test_stale_force_reading_commands_release(make_rig):
    """The PMX stops answering while the Arduino link is fine: the readings go stale and the
    driver commands RELEASE although fresh motor commands keep arriving."""
    rig = make_rig("pmx.timeout_s:=0.5", pmx=True)
    rig.wait_streaming(10)
    rig.drive(0.3, 0.3, (1228, 1228))
    t0 = time.monotonic()
    rig.pmx.silent = True
    assert rig.motors_apply((0, 0), 2.0)
    change = next(c for c in rig.fake.history_since(t0) if c.duty_1 == 0)
    print(f"stale reading: released {(change.time_s - t0) * 1e3:.0f} ms after the PMX fell "
          "silent")
    assert change.reason == "release"
    st = rig.diag(lambda s: int(diag_value(s, "stale readings")) >= 1, since=t0)
    assert st is not None
    rig.pmx.silent = False
    assert rig.motors_apply((1228, 1228))
    rig.client.stop_stream()
