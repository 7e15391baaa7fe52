"""Links, amplifier back-ends and the fakes, in this process (no ROS): real ptys, real
sockets on 127.0.0.1, real protocol bytes."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support.tolerances import (
    DELAYED_ANSWER_MIN_S,
    FAKE_ADC_FRAMES_MAX,
    FAKE_ADC_FRAMES_MIN,
    FAKE_THREAD_SLACK_S,
    PMX_TIMEOUT_RETURN_S,
    READ_TIMEOUT_MIN_S,
    RESET_DELAY_MIN_S,
    SELF_LOCK_HOLD_N,
    SELF_LOCK_STALL_REL,
    WATCHDOG_LATEST_S,
)
from support.waiting import wait_for

from tdcr_driver import protocol as p
from tdcr_driver.amplifier import AdcAmplifier, ChannelCalibration, PmxAmplifier, PmxError
from tdcr_driver.fakes.arduino import FakeArduino
from tdcr_driver.fakes.pmx import FakePmxServer
from tdcr_driver.fakes.shared_plant import SharedRigPlant
from tdcr_driver.links import Backoff, Link, LinkError
from tdcr_driver.plant import MotorParams, RigParams, RigPlant


@pytest.fixture
def fake():
    device = FakeArduino(reset_delay_s=0.1).start()
    yield device
    device.stop()


def read_frames(link, decoder, until, timeout_s=5.0):
    """Frames read until ``until(frames)`` holds."""
    frames = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not until(frames):
        frames += decoder.feed(link.read())
    return frames


def hello_seen(frames):
    return any(isinstance(f.message, p.Hello) for f in frames)


def handshake(link, decoder, timeout_s=5.0):
    """Frames read until a HELLO, asking for it every 250 ms as the driver does (the boot
    HELLO can be flushed by the port's open on a loaded machine, as with a real Uno)."""
    frames = []
    deadline = time.monotonic() + timeout_s
    next_request = time.monotonic() + 0.25
    while time.monotonic() < deadline and not hello_seen(frames):
        if time.monotonic() >= next_request:
            link.write(p.encode(p.HelloRequest(), 0))
            next_request += 0.25
        frames += decoder.feed(link.read())
    return frames


# ------------------------------------------------------------------ links
def test_link_to_a_missing_device_raises_link_error(tmp_path):
    link = Link(str(tmp_path / "ttyNOPE"))
    with pytest.raises(LinkError, match="cannot open"):
        link.open()
    assert not link.is_open
    with pytest.raises(LinkError, match="not open"):
        link.read()


def test_link_reads_time_out_on_a_silent_line():
    with Link("loop://", read_timeout_s=0.05) as link:
        t0 = time.monotonic()
        assert link.read() == b""
        assert time.monotonic() - t0 >= READ_TIMEOUT_MIN_S
        link.write(b"abc")
        assert link.read() == b"abc"


def test_link_error_when_the_pty_vanishes(fake):
    with Link(fake.port) as link:
        assert hello_seen(handshake(link, p.Decoder()))
        fake.disappear()
        with pytest.raises(LinkError):
            for _ in range(100):
                link.read()


def test_backoff_doubles_up_to_the_limit():
    b = Backoff(0.1, 0.5)
    assert [b.failed() for _ in range(5)] == [0.1, 0.2, 0.4, 0.5, 0.5]
    b.succeeded()
    assert b.failed() == 0.1
    with pytest.raises(ValueError):
        Backoff(1.0, 0.5)


# ------------------------------------------------------------------ the fake Arduino
def test_fake_boots_on_open_and_answers_hello_request(fake):
    with Link(fake.port) as link:
        t0 = time.monotonic()
        dec = p.Decoder()
        frames = handshake(link, dec)
        assert hello_seen(frames) and time.monotonic() - t0 >= RESET_DELAY_MIN_S  # the reset delay
        link.write(p.encode(p.HelloRequest(), 0))
        frames = handshake(link, dec)
        hello = next(f.message for f in frames if isinstance(f.message, p.Hello))
        assert hello.protocol_version == p.PROTOCOL_VERSION and hello.watchdog_ms == 200
    assert fake.resets == 1
    assert wait_for(lambda: not fake.port_open, 5.0)
    with Link(fake.port) as link:   # reopening resets the board again (DTR)
        assert hello_seen(handshake(link, p.Decoder()))
    assert fake.resets == 2


def test_fake_watchdog_releases_after_200_ms(fake):
    with Link(fake.port) as link:
        handshake(link, p.Decoder())
        link.write(p.encode(p.MotorCommand(1000, -1000), 1))
        assert wait_for(lambda: fake.applied_duties == (1000, -1000), 2.0)
        t_cmd = fake.last_command_time_s
        assert wait_for(lambda: fake.applied_duties == (0, 0), 2.0)
        trip = fake.duty_history[-1]
        assert trip.reason == "watchdog"
        assert 0.2 <= trip.time_s - t_cmd <= WATCHDOG_LATEST_S + FAKE_THREAD_SLACK_S
        frames = read_frames(link, p.Decoder(), lambda fs: any(
            isinstance(f.message, p.Status) and f.message.flags & p.StatusFlag.WATCHDOG_TRIPPED
            for f in fs))
        status = [f.message for f in frames if isinstance(f.message, p.Status)][-1]
        assert status.watchdog_trips == 1 and status.applied_duty_1 == 0


def test_fake_configure_changes_rate_and_watchdog(fake):
    with Link(fake.port) as link:
        dec = p.Decoder()
        handshake(link, dec)
        link.write(p.encode(p.Configure(5, 50), 1))
        time.sleep(0.1)
        t0 = time.monotonic()
        frames = read_frames(link, dec, lambda fs: time.monotonic() - t0 > 1.0, 3.0)
        adc = [f.message for f in frames if isinstance(f.message, p.AdcReading)]
        assert FAKE_ADC_FRAMES_MIN <= len(adc) <= FAKE_ADC_FRAMES_MAX     # 200 Hz
        link.write(p.encode(p.MotorCommand(500, 500), 2))
        assert wait_for(lambda: fake.applied_duties == (500, 500), 2.0)
        assert wait_for(lambda: fake.applied_duties == (0, 0), 2.0)
        assert fake.duty_history[-1].time_s - fake.last_command_time_s < 0.05 + FAKE_THREAD_SLACK_S


def test_fake_counts_corrupted_frames_and_ignores_them(fake):
    with Link(fake.port) as link:
        handshake(link, p.Decoder())
        for k in range(4):
            frame = bytearray(p.encode(p.MotorCommand(4000, 4000), k))
            frame[-1] ^= 0x01
            link.write(bytes(frame))
        link.write(p.encode(p.MotorCommand(100, 200), 9))
        assert wait_for(lambda: fake.applied_duties == (100, 200), 2.0)
        assert fake.crc_errors == 4
        frames = read_frames(link, p.Decoder(), lambda fs: any(
            isinstance(f.message, p.Status) and f.message.crc_errors == 4 for f in fs))
        assert frames


def test_fake_fault_injection_garbage_corruption_silence(fake):
    with Link(fake.port) as link:
        dec = p.Decoder()
        handshake(link, dec)
        fake.inject_garbage(bytes(range(256)) * 4)
        fake.corrupt_next_frames(3)
        n0 = dec.stats.frames
        read_frames(link, dec, lambda fs: dec.stats.frames > n0 + 20)
        assert dec.stats.crc_errors + dec.stats.bad_headers >= 3
        assert dec.stats.garbage_bytes >= 1000
        fake.silent = True
        time.sleep(0.05)
        link.read()
        assert read_frames(link, dec, lambda fs: False, 0.3) == []
        fake.silent = False
        fake.delay_s = 0.2
        t0 = time.monotonic()
        link.write(p.encode(p.HelloRequest(), 1))
        handshake(link, dec)
        assert time.monotonic() - t0 >= DELAYED_ANSWER_MIN_S


# ------------------------------------------------------------------ the rig plant in the fakes
def test_forced_tensions_are_measured_at_once():
    plant = RigPlant(RigParams(sensor_noise_n=0.0))
    plant.set_tensions_n(12.0, 3.0)
    assert tuple(plant.tensions_n) == (12.0, 3.0)
    assert plant.measure() == (12.0, 3.0)           # the amplifier's filter settled on them
    assert np.all(plant.speed_rad_s == 0.0)
    with pytest.raises(ValueError, match="tensions"):
        plant.set_tensions_n(-1.0, 0.0)


def test_released_motors_are_back_driven_unless_the_gear_is_self_locking():
    free = RigPlant(RigParams(sensor_noise_n=0.0))
    locked = RigPlant(RigParams(sensor_noise_n=0.0, motor=MotorParams(self_locking=True)))
    for plant in (free, locked):
        plant.set_tensions_n(12.0, 3.0)
        plant.step(1.0)                                 # duty 0: released
    assert free.tensions_n[0] < 0.5 * 12.0
    np.testing.assert_allclose(locked.tensions_n, [12.0, 3.0], atol=SELF_LOCK_HOLD_N)
    locked.set_duty(0.0, 0.3)                           # a self-locking gear still pulls ...
    locked.step(3.0)
    assert locked.tensions_n[1] == pytest.approx(0.3 * locked.params.stall_tension_n,
                                                 rel=SELF_LOCK_STALL_REL)
    assert locked.tensions_n[0] > 12.0                  # ... and the held tendon takes the bend
    locked.set_duty(-0.2, -0.2)                         # and unwinds under a negative duty
    locked.step(2.0)
    assert tuple(locked.tensions_n) == (0.0, 0.0)
    with pytest.raises(ValueError, match="self_locking"):
        MotorParams(self_locking=1)


# ------------------------------------------------------------------ amplifiers
def test_adc_amplifier_converts_and_tares():
    amp = AdcAmplifier([ChannelCalibration(102, 1 / 18), ChannelCalibration(100, 0.05)],
                       tare_samples=4)
    assert amp.raw_to_tensions_n((120, 300)) == pytest.approx((1.0, 10.0))
    assert not amp.tare().success   # 1 sample of 4
    for raw in [(110, 90), (112, 92), (108, 88)]:
        amp.raw_to_tensions_n(raw)
    result = amp.tare()
    assert result.success and result.offsets == pytest.approx((112.5, 142.5))
    assert amp.raw_to_tensions_n((112.5, 142.5)) == pytest.approx((0.0, 0.0))


def test_calibration_is_validated():
    with pytest.raises(ValueError, match="gain_n_per_unit"):
        ChannelCalibration(0.0, 0.0)
    with pytest.raises(ValueError, match="offset"):
        ChannelCalibration(float("nan"), 1.0)
    with pytest.raises(ValueError, match="2 channels"):
        AdcAmplifier([ChannelCalibration()])


def test_pmx_amplifier_against_the_fake_server():
    plant = SharedRigPlant(RigPlant(RigParams(sensor_noise_n=0.0)))
    plant.set_tensions_n(4.0, 9.0)
    server = FakePmxServer(plant).start()
    try:
        amp = PmxAmplifier(server.url, setup_commands=["pcs 1"], timeout_s=0.3,
                           calibration=[ChannelCalibration(1.0, 2.0), ChannelCalibration()])
        amp.open()
        assert amp.read_raw() == pytest.approx((4.0, 9.0))
        assert amp.raw_to_tensions_n(amp.read_raw()) == pytest.approx((6.0, 9.0))
        assert amp.command("nonsense") == "?"
        server.drop_connections()         # a dropped TCP link
        with pytest.raises(PmxError):
            amp.read_raw()
        assert not amp.is_open
        amp.open()
        server.silent = True              # a silent PMX: the read times out
        t0 = time.monotonic()
        with pytest.raises(PmxError, match="no answer"):
            amp.read_raw()
        assert time.monotonic() - t0 < PMX_TIMEOUT_RETURN_S
        with pytest.raises(PmxError, match="refused"):
            server.silent = False
            PmxAmplifier(server.url, setup_commands=["bogus"]).open()
    finally:
        server.stop()
