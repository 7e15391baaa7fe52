"""Firmware in the loop: the real sketch (built with Debian's AVR toolchain) runs on an emulated
ATmega328P in simavr through the project's harness (firmware/simavr/harness.c), whose UART is
a pty, whose TWI bus carries a PCA9685 model that logs what reaches the motors, and which resets
the MCU whenever the port is opened (the Uno's DTR). The driver node runs in its own process
against it, as against the real board.

Skipped, with the reason, where the AVR toolchain, the Arduino core or simavr are missing
(scripts/system_deps.sh installs them as root: gcc-avr avr-libc arduino-core-avr simavr
libsimavr-dev). Timing bounds carry slack for a loaded 2-core machine where the issue allows.
"""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import serial
from support.driver import (
    TIMEOUT_S,
    RosClient,
    diag_value,
    start_driver,
    wait_until,
)
from support.processes import ROOT, stop
from support.tolerances import (
    ADC_COUNT_EXACT_N,
    ADC_ZERO_N,
    DRIVER_RECOVERY_S,
    HARNESS_ADC_FRAMES_MIN,
    HARNESS_TIME_RATIO_MAX,
    HARNESS_TIME_RATIO_MIN,
    RESET_TIMING_SLACK_S,
    WATCHDOG_EARLIEST_MS,
    WATCHDOG_LATEST_MS,
)

from tdcr_driver import protocol as p

FIRMWARE = ROOT / "src" / "tdcr_driver" / "firmware"
ARDUINO_CORE = Path("/usr/share/arduino/hardware/arduino/avr/cores")
RESET_DELAY_MS = 300           # the harness holds the MCU in reset this long after an open
ADC_MV = (500, 1000)           # A0, A1 (AVCC 5000 mV): 102 and 204 counts
MOTOR_PWM, MOTOR_IN1, MOTOR_IN2 = (8, 13), (10, 11), (9, 12)   # the shield's channels


def _missing() -> str:
    if shutil.which("avr-gcc") is None or not ARDUINO_CORE.is_dir():
        return "AVR toolchain / Arduino core not installed (gcc-avr avr-libc arduino-core-avr)"
    if not Path("/usr/include/simavr/sim_avr.h").is_file() or shutil.which("cc") is None:
        return "simavr not installed (apt-get install simavr libsimavr-dev)"
    return ""


pytestmark = pytest.mark.skipif(bool(_missing()), reason=_missing() or "-")


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    out = tmp_path_factory.mktemp("fw")
    for script in (FIRMWARE / "build.sh", FIRMWARE / "simavr" / "build.sh"):
        run = subprocess.run([str(script), str(out)], capture_output=True, text=True,
                             timeout=300)
        assert run.returncode == 0, f"{script}:\n{run.stdout}{run.stderr}"
    return out


@dataclass(frozen=True)
class Event:
    time_s: float      # CLOCK_MONOTONIC, as time.monotonic()
    kind: str
    fields: dict


class Uno:
    """The harness in its own process; its log parsed on demand."""

    def __init__(self, build: Path, tmp: Path, *extra: str):
        self.port = str(tmp / "ttyUNO")
        self.log = tmp / "uno.log"
        self.proc = subprocess.Popen(
            [str(build / "tdcr_uno_sim"), str(build / "tdcr_rig.elf"), "--port", self.port,
             "--log", str(self.log), "--reset-delay-ms", str(RESET_DELAY_MS),
             "--adc", f"{ADC_MV[0]},{ADC_MV[1]}",
             # the emulated board stands for hardware with its own CPU: keep its timing on a
             # loaded machine (ignored by the harness where the priority cannot be raised)
             "--nice", "-10", "--log-rx", *extra],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        assert wait_until(lambda: self.events("READY"), 10.0), "harness did not start"

    def events(self, kind: str | None = None, since: float = 0.0) -> list[Event]:
        if not self.log.exists():
            return []
        out = []
        for line in self.log.read_text().splitlines():
            parts = line.split(" ", 2)
            if len(parts) < 2:
                continue
            t, k = float(parts[0]), parts[1]
            if (kind is None or k == kind) and t >= since:
                rest = parts[2] if len(parts) > 2 else ""
                fields = dict(re.findall(r"(\w+)=(\S+)", rest))
                if k == "I2C":
                    fields["data"] = rest.split("data=", 1)[1].split()
                out.append(Event(t, k, fields))
        return out

    def motor(self, m: int, since: float = 0.0) -> tuple[str, int] | None:
        """Last (direction, signed duty) of motor m (1, 2) logged after ``since``."""
        ev = [e for e in self.events("MOTOR", since) if e.fields["m"] == str(m)]
        return (ev[-1].fields["dir"], int(ev[-1].fields["duty"])) if ev else None

    def channel(self, ch: int, since: float = 0.0) -> tuple[int, int] | None:
        ev = [e for e in self.events("PWM", since) if e.fields["ch"] == str(ch)]
        return (int(ev[-1].fields["on"]), int(ev[-1].fields["off"])) if ev else None

    def unplug(self) -> None:
        self.proc.send_signal(signal.SIGUSR1)

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()

    def __enter__(self) -> Uno:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@pytest.fixture
def uno(build, tmp_path):
    with Uno(build, tmp_path) as board:
        yield board


class DirectPort:
    """The test itself as the host: raw frames through pyserial."""

    def __init__(self, port: str):
        self.serial = serial.serial_for_url(port, p.BAUD_RATE, timeout=0.02)
        self.decoder = p.Decoder()
        self.seq = p.SequenceCounter()
        self.frames: list[tuple[float, p.Frame]] = []

    def pump(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            data = self.serial.read(256)
            now = time.monotonic()
            self.frames += [(now, f) for f in self.decoder.feed(data)]

    def wait_for(self, kind, timeout_s: float = 5.0, since: float = 0.0, pred=None):
        """First message of this type received after ``since`` (host time) that satisfies
        ``pred``, or None after the timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for t, f in self.frames:
                if t >= since and isinstance(f.message, kind) and (pred is None
                                                                   or pred(f.message)):
                    return f.message
            self.pump(0.02)
        return None

    def send(self, message) -> float:
        self.serial.write(p.encode(message, self.seq.next()))
        self.serial.flush()
        return time.monotonic()

    def close(self) -> None:
        self.serial.close()

    def __enter__(self) -> DirectPort:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------ the emulated board alone
def test_reset_on_open_hello_and_watchdog_release(build, tmp_path):
    """Held in reset until the port is opened; HELLO after the reset; a command reaches the
    PCA9685; without further commands the firmware releases both motors in 200 +- 50 ms
    (measured from the last command's bytes entering the MCU's UART, as the harness logs)."""
    with Uno(build, tmp_path) as uno:
        time.sleep(0.1)
        assert not uno.events("RESET"), "the MCU must stay in reset until the port is opened"
        with DirectPort(uno.port) as host:
            t_open = time.monotonic()
            hello = host.wait_for(p.Hello, timeout_s=5.0)
            assert hello is not None and hello.protocol_version == p.PROTOCOL_VERSION
            assert hello.watchdog_ms == 200
            (reset,) = uno.events("RESET")
            assert reset.time_s - t_open >= RESET_DELAY_MS * 1e-3 - RESET_TIMING_SLACK_S
            assert uno.motor(1) is None or uno.motor(1)[0] == "RELEASE"
            adc = host.wait_for(p.AdcReading)
            assert (adc.counts_1, adc.counts_2) == (102, 204)

            # commands at 50 Hz for 0.4 s, then silence
            last = 0.0
            for _ in range(20):
                last = host.send(p.MotorCommand(1000, -3000))
                host.pump(0.02)
            assert wait_until(lambda: uno.motor(1) == ("FORWARD", 1000)
                              and uno.motor(2) == ("BACKWARD", -3000), 2.0), uno.events("MOTOR")
            released = wait_until(lambda: uno.motor(1, since=last) == ("RELEASE", 0)
                                  and uno.motor(2, since=last) == ("RELEASE", 0), 2.0)
            assert released, uno.events("MOTOR", since=last)
            t_release = max(e.time_s for e in uno.events("MOTOR", since=last))
            t_rx = max(e.time_s for e in uno.events("RX") if e.time_s < t_release)
            dt_ms = (t_release - t_rx) * 1e3
            print(f"firmware watchdog: both motors released {dt_ms:.1f} ms after the last command "
                  f"reached the MCU ({(t_release - last) * 1e3:.1f} ms after the host sent it)")
            assert WATCHDOG_EARLIEST_MS <= dt_ms <= WATCHDOG_LATEST_MS
            status = host.wait_for(p.Status, pred=lambda s: s.watchdog_trips >= 1)
            assert status is not None and status.flags & p.StatusFlag.WATCHDOG_TRIPPED
            assert status.flags & p.StatusFlag.MOTORS_RELEASED and status.watchdog_trips >= 1


def test_corrupted_frames_are_rejected_and_counted(uno):
    with DirectPort(uno.port) as host:
        assert host.wait_for(p.Hello, timeout_s=5.0) is not None
        t0 = time.monotonic()
        base = host.wait_for(p.Status, since=t0)
        assert base.crc_errors == 0
        n_bad = 0
        for k in range(4):               # one flipped bit in the payload or CRC of each
            frame = bytearray(p.encode(p.MotorCommand(2000, 2000), host.seq.next()))
            frame[6 + k] ^= 0x04
            host.serial.write(bytes(frame))
            n_bad += 1
            host.pump(0.03)
        bad_header = bytearray(p.encode(p.Release(), host.seq.next()))
        bad_header[5] = 200              # length above 32: a bad header
        host.serial.write(bytes(bad_header))
        n_bad += 1
        host.pump(0.05)
        t1 = time.monotonic()
        status = host.wait_for(p.Status, 3.0, since=t1, pred=lambda s: s.crc_errors >= n_bad)
        assert status is not None, "no STATUS counting the corrupted frames"
        print(f"firmware status after {n_bad} corrupted frames: crc_errors "
              f"{status.crc_errors}")
        assert status.crc_errors == n_bad
        assert uno.motor(1, since=t0) is None, "a corrupted command reached the motors"
        # a valid frame right after is still decoded (resynchronisation)
        host.send(p.MotorCommand(2000, 2000))
        assert wait_until(lambda: uno.motor(1, since=t0) == ("FORWARD", 2000), 2.0)


# ------------------------------------------------------------------ with the driver node
class Rig:
    def __init__(self, uno: Uno, ctx, name: str, *params: str):
        self.uno = uno
        self.proc = start_driver(uno.port, *params)
        self.client = RosClient(ctx, name)

    def wait_streaming(self, since: float = 0.0, count: int = 5) -> None:
        ok = wait_until(lambda: len(self.client.rec.tensions_since(since)) >= count,
                        TIMEOUT_S)
        assert ok, "no tendon_tensions from the driver:\n" + self.output()

    def output(self) -> str:
        if self.proc.poll() is None:
            return "(driver still running)"
        return self.proc.stdout.read() if self.proc.stdout else ""

    def close(self) -> str:
        self.client.close()
        return stop(self.proc)


@pytest.fixture
def rig(uno, ros_context, request):
    r = Rig(uno, ros_context, f"fw_sim_{request.node.name[:40]}")
    yield r
    r.close()


def test_driver_handshake_tensions_and_pca9685_writes(rig):
    uno = rig.uno
    rig.wait_streaming()
    assert len(uno.events("OPEN")) == 1 and len(uno.events("RESET")) == 1
    assert rig.proc.poll() is None
    # the ADC's 102/204 counts through the default calibration (102 counts offset, 1/18 N)
    msg = rig.client.rec.tensions[-1].msg
    assert list(msg.name) == ["tendon_1", "tendon_2"]
    assert abs(msg.effort[0]) < ADC_ZERO_N and abs(msg.effort[1] - 102 / 18.0) < ADC_COUNT_EXACT_N

    # the shield's start-up: prescaler for 1600 Hz, then auto-increment
    writes = [(e.fields["reg"], e.fields["data"]) for e in uno.events("I2C")]
    assert ("0xFE", ["03"]) in writes and ("0x00", ["A0"]) in writes

    t0 = time.monotonic()
    rig.client.stream(0.5, -0.25, rate_hz=50.0)
    d1, d2 = p.duty_to_counts(0.5), p.duty_to_counts(-0.25)
    ok = wait_until(lambda: uno.motor(1, t0) == ("FORWARD", d1)
                    and uno.motor(2, t0) == ("BACKWARD", d2), 5.0)
    assert ok, uno.events("MOTOR", t0)
    assert uno.channel(MOTOR_PWM[0], t0) == (0, d1)
    assert uno.channel(MOTOR_IN1[0], t0) == (4096, 0)       # IN1 high: FORWARD
    assert uno.channel(MOTOR_PWM[1], t0) == (0, -d2)
    assert uno.channel(MOTOR_IN2[1], t0) == (4096, 0)       # IN2 high: BACKWARD

    # commands stop: the driver's command timeout (150 ms) sends RELEASE
    rig.client.stop_stream()
    t1 = time.monotonic()
    assert wait_until(lambda: uno.motor(1, t1) == ("RELEASE", 0)
                      and uno.motor(2, t1) == ("RELEASE", 0), 2.0), uno.events("MOTOR", t1)


def test_firmware_releases_when_the_host_goes_silent(rig):
    """The driver dies (SIGKILL: no release sent): the firmware's own watchdog releases."""
    uno = rig.uno
    rig.wait_streaming()
    rig.client.stream(0.8, 0.8, rate_hz=50.0)
    d = p.duty_to_counts(0.8)
    assert wait_until(lambda: uno.motor(1) == ("FORWARD", d) and uno.motor(2) == ("FORWARD", d),
                      5.0)
    rig.proc.kill()
    t_kill = time.monotonic()
    rig.proc.wait(timeout=5)
    ok = wait_until(lambda: uno.motor(1, t_kill) == ("RELEASE", 0)
                    and uno.motor(2, t_kill) == ("RELEASE", 0), 2.0)
    assert ok, uno.events("MOTOR", t_kill)
    t_release = max(e.time_s for e in uno.events("MOTOR", t_kill))
    t_rx = max(e.time_s for e in uno.events("RX") if e.time_s < t_release)
    dt_ms = (t_release - t_rx) * 1e3
    print(f"driver killed: firmware released both motors {dt_ms:.1f} ms after the last "
          f"command reached it ({(t_release - t_kill) * 1e3:.1f} ms after the kill)")
    assert WATCHDOG_EARLIEST_MS <= dt_ms <= WATCHDOG_LATEST_MS
    assert not uno.events("RESET", t_kill), "closing the port must not reset the board"


def test_port_reopen_resets_the_board_and_the_driver_recovers(rig):
    uno = rig.uno
    rig.wait_streaming()
    assert len(uno.events("RESET")) == 1
    t0 = time.monotonic()
    uno.unplug()                         # the pty hangs up; a new one behind the same path
    rig.wait_streaming(since=t0 + 0.2, count=20)
    dt = rig.client.rec.tensions_since(t0 + 0.2)[0].time_s - t0
    print(f"driver recovered {dt:.2f} s after the unplug")
    assert dt < DRIVER_RECOVERY_S + RESET_DELAY_MS * 1e-3
    opens, resets = uno.events("OPEN", t0), uno.events("RESET", t0)
    assert len(opens) >= 1 and len(resets) >= 1
    assert resets[0].time_s >= opens[0].time_s + RESET_DELAY_MS * 1e-3 - RESET_TIMING_SLACK_S

    # and commands reach the motors again
    t1 = time.monotonic()
    rig.client.stream(0.3, 0.3, rate_hz=50.0)
    d = p.duty_to_counts(0.3)
    assert wait_until(lambda: uno.motor(1, t1) == ("FORWARD", d), 5.0)
    rig.client.stop_stream()

    def recovered(s):
        return diag_value(s, "link state") == "connected" and int(
            diag_value(s, "reconnects")) >= 1
    assert wait_until(lambda: any(recovered(r.msg.status[0])
                                  for r in rig.client.rec.diagnostics_since(t0)), 5.0), \
        rig.client.rec.last_diagnostic()


def test_driver_restart_resets_the_board_again(build, tmp_path, ros_context):
    """Closing the port (driver stopped) and opening it again (new driver) resets the board:
    the new driver completes its handshake with a freshly booted firmware."""
    with Uno(build, tmp_path) as uno:
        first = Rig(uno, ros_context, "fw_sim_restart_a")
        first.wait_streaming()
        first.close()
        assert wait_until(lambda: uno.events("CLOSE"), 5.0)
        t0 = time.monotonic()
        second = Rig(uno, ros_context, "fw_sim_restart_b")
        try:
            second.wait_streaming()
            assert len(uno.events("RESET", t0)) == 1 and len(uno.events("RESET")) == 2
        finally:
            second.close()


def test_harness_without_pca_reports_a_driver_fault(build, tmp_path):
    with Uno(build, tmp_path, "--no-pca") as uno, DirectPort(uno.port) as host:
        assert host.wait_for(p.Hello, timeout_s=5.0) is not None
        status = host.wait_for(p.Status, since=time.monotonic())
        assert status.flags & p.StatusFlag.DRIVER_FAULT
        assert not uno.events("I2C")


def test_harness_paces_to_wall_clock(uno):
    """millis() tracks wall time: the firmware's ADC time stamps advance like time.monotonic()."""
    with DirectPort(uno.port) as host:
        assert host.wait_for(p.Hello, timeout_s=5.0) is not None
        host.pump(0.1)
        host.frames.clear()
        host.pump(2.0)
        adc = [(t, f.message.device_time_us) for t, f in host.frames
               if isinstance(f.message, p.AdcReading)]
        (t_a, us_a), (t_b, us_b) = adc[0], adc[-1]
        ratio = ((us_b - us_a) * 1e-6) / (t_b - t_a)
        print(f"emulated/wall time: {ratio:.4f} over {t_b - t_a:.2f} s, {len(adc)} ADC frames")
        assert HARNESS_TIME_RATIO_MIN <= ratio <= HARNESS_TIME_RATIO_MAX
        assert len(adc) >= HARNESS_ADC_FRAMES_MIN            # 100 Hz default sample period

