"""A fake Arduino for tests: the Uno, motor shield and firmware speaking the real protocol over
a pseudo-terminal; its motors drive the rig plant (:class:`~.shared_plant.SharedRigPlant`) and
its ADC reads the plant's measured tensions through the PMX's analog outputs.

The driver code runs unchanged against it: it opens :attr:`FakeArduino.port` (a stable
symlink to the current pty, like ``/dev/serial/by-id/...``) with ``serial_for_url``. The fake
firmware mirrors the sketch: it resets when the port is opened (the Uno's DTR reset, with a
boot delay), says HELLO, applies motor commands, releases both motors when no valid command
arrived for the watchdog time, sends ADC frames every sample period and STATUS every 100 ms
and on a change of its flags.

Faults to inject: :meth:`FakeArduino.disappear` / :meth:`FakeArduino.reappear` (USB unplug and
replug), :meth:`FakeArduino.inject_garbage`, :meth:`FakeArduino.corrupt_next_frames`,
``silent`` (stop answering) and ``delay_s`` (late frames).

The ADC wiring: the PMX's analog output of each channel goes, through a divider and an offset,
into one of the Uno's 10-bit inputs: ``counts = offset + gain * T``, clipped to 0..ADC_MAX
(:func:`tension_to_adc_counts`; defaults :data:`ADC_OFFSET_COUNTS` and
:data:`ADC_COUNTS_PER_N`, the driver's default calibration in config/driver.yaml).

The device thread polls the pty every ~1 ms and advances the plant by the wall time since its
last pass (whole 1 ms substeps, see :mod:`.shared_plant`), so the plant keeps real time at the
sample rate while the thread serves its I/O.
"""

from __future__ import annotations

import logging
import os
import random
import select
import tempfile
import threading
import time
import tty
from dataclasses import dataclass

from .. import protocol as p
from .shared_plant import SharedRigPlant

_log = logging.getLogger(__name__)

FIRMWARE_VERSION = (0, 1, 0)
STATUS_PERIOD_S = 0.1
#: What the ADC reads at 0 N (counts): the analog output is offset to 0.5 V of the ADC's 5 V,
#: so a tension read slightly below zero (noise, before a tare) stays off the lower rail.
ADC_OFFSET_COUNTS = 102.0
#: ADC counts per N: 50 N (the motors' most) reads 102 + 900 = 1002, just below ADC_MAX.
ADC_COUNTS_PER_N = 18.0


def tension_to_adc_counts(tension_n: float, offset_counts: float = ADC_OFFSET_COUNTS,
                          counts_per_n: float = ADC_COUNTS_PER_N) -> int:
    """The 10-bit ADC reading (counts, 0..ADC_MAX) of a tension (N) on the analog output."""
    return int(min(p.ADC_MAX, max(0, round(offset_counts + counts_per_n * tension_n))))


@dataclass(frozen=True)
class DutyChange:
    time_s: float          # time.monotonic()
    duty_1: int
    duty_2: int
    reason: str            # "command", "release", "watchdog", "reset", "unplugged"


class FakeArduino:
    """The Uno + motor shield + firmware, on a pty, in a thread.

    Parameters
    ----------
    plant : SharedRigPlant, optional
        What the motors drive and the ADC reads (default: the rig plant with its defaults).
    reset_delay_s : float
        Time from the port being opened to the firmware's HELLO (the bootloader's wait).
    watchdog_ms, sample_period_ms : int
        The firmware's defaults until CONFIGURE.
    directory : str, optional
        Where the port symlink lives (default: a new temporary directory).
    seed : int
        Seed of the frame corruption (:meth:`corrupt_next_frames`).
    adc_offset_counts, adc_counts_per_n : float
        The ADC wiring (see the module docstring).
    """

    def __init__(self, plant: SharedRigPlant | None = None, reset_delay_s: float = 0.3,
                 watchdog_ms: int = 200, sample_period_ms: int = 10,
                 directory: str | None = None, seed: int = 1,
                 adc_offset_counts: float = ADC_OFFSET_COUNTS,
                 adc_counts_per_n: float = ADC_COUNTS_PER_N):
        self.plant = plant or SharedRigPlant()
        self.adc_offset_counts = adc_offset_counts
        self.adc_counts_per_n = adc_counts_per_n
        self.reset_delay_s = reset_delay_s
        self.default_watchdog_ms = watchdog_ms
        self.default_sample_period_ms = sample_period_ms
        self._dir = directory or tempfile.mkdtemp(prefix="tdcr-fake-")
        self.port = os.path.join(self._dir, "ttyFAKE0")
        self._rng = random.Random(seed)
        self._lock = threading.RLock()
        self._master: int | None = None
        self._port_open = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        # fault injection (set from any thread)
        self.silent = False           # stop transmitting (input still processed)
        self.deaf = False             # ignore everything received
        self.delay_s = 0.0            # extra latency of every outgoing frame
        self._corrupt = 0
        self._garbage = bytearray()
        # observable state
        self.duty_history: list[DutyChange] = []
        self.received: list[p.Message] = []
        self.resets = 0
        self.frames_sent = 0
        self.last_command_time_s = -1.0   # time.monotonic() of the last valid command
        self._reset_firmware(time.monotonic(), record=False)

    # ------------------------------------------------------------------ control
    def start(self) -> FakeArduino:
        self._plug()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="fake-arduino", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._unplug()

    def disappear(self) -> None:
        """USB unplug: the port vanishes, the board loses power (motors stop)."""
        self._unplug()
        with self._lock:
            self._set_duties(0, 0, "unplugged")

    def reappear(self) -> None:
        """USB replug: a new pty behind the same port path; the board boots on open."""
        with self._lock:
            self._reset_firmware(time.monotonic())
        self._plug()

    @property
    def present(self) -> bool:
        return self._master is not None

    @property
    def port_open(self) -> bool:
        """Whether the fake has seen the host open the port (a close and reopen within its
        ~1 ms poll goes unseen: no reset then, unlike the Uno's DTR)."""
        return self._port_open

    def inject_garbage(self, data: bytes) -> None:
        """Send these bytes before the next frame."""
        with self._lock:
            self._garbage += data

    def corrupt_next_frames(self, count: int) -> None:
        """Flip one byte in each of the next ``count`` outgoing frames."""
        with self._lock:
            self._corrupt += count

    @property
    def applied_duties(self) -> tuple[int, int]:
        return self._duty

    @property
    def status_flags(self) -> p.StatusFlag:
        return self._flags

    @property
    def crc_errors(self) -> int:
        """Rejected frames, counted as the sketch does: CRC mismatches and bad headers."""
        stats = self._decoder.stats
        return stats.crc_errors + stats.bad_headers

    @property
    def watchdog_trips(self) -> int:
        return self._watchdog_trips

    def history_since(self, t_s: float) -> list[DutyChange]:
        with self._lock:
            return [c for c in self.duty_history if c.time_s >= t_s]

    def adc_counts(self) -> tuple[int, int]:
        """What the ADC reads now: the plant's measured tensions through the wiring."""
        t1, t2 = self.plant.measured_n()
        return (tension_to_adc_counts(t1, self.adc_offset_counts, self.adc_counts_per_n),
                tension_to_adc_counts(t2, self.adc_offset_counts, self.adc_counts_per_n))

    # ------------------------------------------------------------------ pty
    def _plug(self) -> None:
        with self._lock:
            if self._master is not None:
                return
            master, slave = os.openpty()
            tty.setraw(slave)  # raw line discipline from the start: no echo, no CR/LF mapping
            name = os.ttyname(slave)
            os.close(slave)    # only the driver holds the slave: POLLHUP <=> port closed
            self._master = master
            self._port_open = False
            tmp = self.port + ".new"
            if os.path.lexists(tmp):
                os.unlink(tmp)
            os.symlink(name, tmp)
            os.replace(tmp, self.port)

    def _unplug(self) -> None:
        with self._lock:
            master, self._master = self._master, None
            if os.path.lexists(self.port):
                os.unlink(self.port)
            if master is not None:
                os.close(master)
            self._port_open = False

    # ------------------------------------------------------------------ firmware model
    def _reset_firmware(self, now: float, record: bool = True) -> None:
        self._decoder = p.Decoder()
        self._seq = p.SequenceCounter()
        self._watchdog_ms = self.default_watchdog_ms
        self._sample_period_ms = self.default_sample_period_ms
        self._boot_at = now + self.reset_delay_s
        self._booted = False
        self._last_command = now
        self._last_command_seq = 0
        self._watchdog_trips = 0
        self._flags = (p.StatusFlag.WATCHDOG_TRIPPED | p.StatusFlag.MOTORS_RELEASED
                       | p.StatusFlag.NOT_CONFIGURED)
        self._next_adc = now
        self._next_status = now
        self._outbox: list[tuple[float, bytes]] = []
        self._duty = (0, 0)
        if record:
            self.resets += 1
            self._set_duties(0, 0, "reset")

    def _set_duties(self, d1: int, d2: int, reason: str) -> None:
        if (d1, d2) != self._duty or reason in ("reset", "unplugged", "watchdog"):
            self.duty_history.append(DutyChange(time.monotonic(), d1, d2, reason))
        self._duty = (d1, d2)
        released = p.StatusFlag.MOTORS_RELEASED
        self._flags = (self._flags | released) if d1 == 0 and d2 == 0 else (self._flags
                                                                            & ~released)

    def _send(self, message: p.Message, now: float) -> None:
        frame = bytearray(p.encode(message, self._seq.next()))
        if self._corrupt > 0:
            self._corrupt -= 1
            k = self._rng.randrange(2, len(frame))
            frame[k] ^= 1 << self._rng.randrange(8)
        if self._garbage:
            frame[:0] = self._garbage
            self._garbage.clear()
        self._outbox.append((now + self.delay_s, bytes(frame)))

    def _hello(self) -> p.Hello:
        return p.Hello(p.PROTOCOL_VERSION, FIRMWARE_VERSION, self._watchdog_ms,
                       self._sample_period_ms)

    def _status(self) -> p.Status:
        return p.Status(self._flags, min(0xFFFF, self.crc_errors),
                        min(0xFFFF, self._watchdog_trips), self._duty[0], self._duty[1],
                        self._last_command_seq)

    def _handle(self, frame: p.Frame, now: float) -> None:
        msg = frame.message
        if msg is None:
            return
        self.received.append(msg)
        old_flags = self._flags
        if isinstance(msg, p.HelloRequest):
            self._send(self._hello(), now)
        elif isinstance(msg, (p.MotorCommand, p.Release)):
            self._last_command = now
            self.last_command_time_s = now
            self._last_command_seq = frame.seq
            self._flags &= ~p.StatusFlag.WATCHDOG_TRIPPED
            if isinstance(msg, p.MotorCommand):
                self._set_duties(msg.duty_1, msg.duty_2, "command")
            else:
                self._set_duties(0, 0, "release")
        elif isinstance(msg, p.Configure):
            self._watchdog_ms = msg.watchdog_ms
            self._sample_period_ms = msg.sample_period_ms
            self._flags &= ~p.StatusFlag.NOT_CONFIGURED
            self._send(self._status(), now)
        if self._flags != old_flags and not isinstance(msg, p.Configure):
            self._send(self._status(), now)

    def _firmware_tick(self, now: float) -> None:
        if not self._booted:
            if now < self._boot_at:
                return
            self._booted = True
            self._last_command = now
            self._next_adc = now
            self._next_status = now + STATUS_PERIOD_S
            self._send(self._hello(), now)
        if (now - self._last_command) * 1e3 > self._watchdog_ms \
                and not self._flags & p.StatusFlag.WATCHDOG_TRIPPED:
            self._flags |= p.StatusFlag.WATCHDOG_TRIPPED
            self._watchdog_trips += 1
            self._set_duties(0, 0, "watchdog")
            self._send(self._status(), now)
        if now >= self._next_adc:
            c1, c2 = self.adc_counts()
            self._send(p.AdcReading(int(now * 1e6) & 0xFFFFFFFF, c1, c2), now)
            period = self._sample_period_ms * 1e-3
            self._next_adc = max(self._next_adc + period, now - period)
        if now >= self._next_status:
            self._send(self._status(), now)
            self._next_status = max(self._next_status + STATUS_PERIOD_S, now)

    # ------------------------------------------------------------------ thread
    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                master = self._master
            now = time.monotonic()
            self.plant.step(now - last, tuple(d / p.DUTY_MAX for d in self._duty))
            last = now
            if master is None:       # unplugged: no power, nothing runs
                time.sleep(0.005)
                continue
            try:
                self._io(master, now)
            except OSError as exc:   # the pty went away under us (disappear())
                _log.debug("fake arduino I/O: %s", exc)
                time.sleep(0.002)

    def _io(self, master: int, now: float) -> None:
        poller = select.poll()
        poller.register(master, select.POLLIN)
        events = poller.poll(1.0)   # ms
        hangup = any(ev & select.POLLHUP for _, ev in events)
        with self._lock:
            if master != self._master:
                return
            if hangup:
                if self._port_open:   # the host closed the port; the board keeps running
                    self._port_open = False
                self._firmware_tick(now)
                self._outbox.clear()  # nobody listens: USB drops it
                time.sleep(0.002)
                return
            if not self._port_open:   # opened: DTR resets the Uno
                self._port_open = True
                self._reset_firmware(now)
            if any(ev & select.POLLIN for _, ev in events):
                data = os.read(master, 4096)
                if self._booted and not self.deaf:
                    for frame in self._decoder.feed(data):
                        self._handle(frame, now)
            self._firmware_tick(now)
            due = [f for t, f in self._outbox if t <= now]
            self._outbox = [(t, f) for t, f in self._outbox if t > now]
        if due and not self.silent:
            os.write(master, b"".join(due))
            self.frames_sent += len(due)

    def __enter__(self) -> FakeArduino:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


__all__ = ["ADC_COUNTS_PER_N", "ADC_OFFSET_COUNTS", "DutyChange", "FakeArduino",
           "tension_to_adc_counts"]
