"""Force amplifier back-ends: device units -> tendon tensions in N, behind one interface.

Two wirings of the HBK PMX amplifier are supported (rig-hardware notes):

* ``adc``: the PMX's analog outputs wired into the Arduino's 10-bit ADC; raw values are ADC
  counts arriving in the firmware's ADC frames (:class:`AdcAmplifier`).
* ``pmx``: the PMX's Ethernet command interface, ASCII over TCP port 55000; raw values are the
  PMX's measured values, polled with a query command (:class:`PmxAmplifier`).

Both convert raw values with a per-channel calibration, ``tension_n = gain_n_per_unit *
(raw - offset)``, and tare the same way: the offsets become the mean of the last N raw samples,
so the tensions read zero at that moment.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from .links import Link, LinkError

_log = logging.getLogger(__name__)

NUM_CHANNELS = 2
PMX_PORT = 55000  # the PMX's command interface (TCP)


@dataclass(frozen=True)
class ChannelCalibration:
    """``tension_n = gain_n_per_unit * (raw - offset)``; raw in device units (ADC counts or
    the PMX's measured-value unit)."""

    offset: float = 0.0
    gain_n_per_unit: float = 1.0

    def __post_init__(self):
        if not math.isfinite(self.offset):
            raise ValueError(f"offset must be finite, got {self.offset!r}")
        if not math.isfinite(self.gain_n_per_unit) or self.gain_n_per_unit == 0.0:
            raise ValueError(f"gain_n_per_unit must be finite and non-zero, got "
                             f"{self.gain_n_per_unit!r}")


@dataclass(frozen=True)
class TareResult:
    success: bool
    message: str
    offsets: tuple[float, ...] = ()


class Amplifier:
    """Calibration, conversion and tare shared by the back-ends."""

    kind = "base"

    def __init__(self, calibration: Sequence[ChannelCalibration], tare_samples: int = 50):
        if len(calibration) != NUM_CHANNELS:
            raise ValueError(f"calibration needs {NUM_CHANNELS} channels, got {len(calibration)}")
        if tare_samples < 1:
            raise ValueError(f"tare_samples must be >= 1, got {tare_samples}")
        self.calibration = tuple(calibration)
        self.tare_samples = int(tare_samples)
        self._recent: collections.deque = collections.deque(maxlen=self.tare_samples)

    def raw_to_tensions_n(self, raw: Sequence[float]) -> tuple[float, ...]:
        """Tensions (N) of one raw sample; the sample is kept for a later tare."""
        if len(raw) != NUM_CHANNELS:
            raise ValueError(f"raw needs {NUM_CHANNELS} values, got {len(raw)}")
        self._recent.append(tuple(float(v) for v in raw))
        return tuple(c.gain_n_per_unit * (float(v) - c.offset)
                     for c, v in zip(self.calibration, raw, strict=True))

    def tare(self) -> TareResult:
        """Offsets := mean of the last ``tare_samples`` raw samples of each channel."""
        n = len(self._recent)
        if n < self.tare_samples:
            return TareResult(False, f"tare needs {self.tare_samples} samples, have {n}")
        offsets = tuple(sum(s[k] for s in self._recent) / n for k in range(NUM_CHANNELS))
        self.calibration = tuple(ChannelCalibration(o, c.gain_n_per_unit)
                                 for o, c in zip(offsets, self.calibration, strict=True))
        return TareResult(True, f"tared over {n} samples: offsets "
                          + ", ".join(f"{o:.4g}" for o in offsets), offsets)

    def forget_samples(self) -> None:
        """Drop the kept samples (after a reconnect: they may be stale)."""
        self._recent.clear()


class AdcAmplifier(Amplifier):
    """PMX analog outputs read by the Arduino's ADC: raw values are counts (0..1023) from the
    firmware's ADC frames, so this back-end has no link of its own."""

    kind = "adc"


class PmxError(OSError):
    """The PMX did not answer, answered "?" or closed the connection."""


class PmxAmplifier(Amplifier):
    """The HBK PMX over its Ethernet command interface (ASCII, TCP port 55000).

    The link is opened with ``serial_for_url`` (``socket://host:55000``), like the serial
    port. Commands end with LF; answers end with CRLF, ``0`` meaning accepted and ``?`` an
    error. Values are polled: ``value_query`` is sent and the answer must hold one number per
    channel, separated by commas or spaces. The query string is a parameter: set it from the
    PMX's command list for the channels in use (operating manual, "PMX command set (API)").
    The PMX's binary streaming mode (4-byte floats per measurement-rate group) is not used yet.

    Every answer must arrive within ``timeout_s``; a timeout or a closed connection raises
    :class:`PmxError` and closes the link, so the caller reconnects (a silently dropped TCP
    link is detected this way).
    """

    kind = "pmx"

    def __init__(self, url: str, value_query: str = "MSV?", setup_commands: Sequence[str] = (),
                 timeout_s: float = 0.5,
                 calibration: Sequence[ChannelCalibration] = (ChannelCalibration(),) * 2,
                 tare_samples: int = 50):
        super().__init__(calibration, tare_samples)
        self.url = url
        self.value_query = value_query
        self.setup_commands = tuple(setup_commands)
        self.timeout_s = float(timeout_s)
        self._link = Link(url, read_timeout_s=min(0.05, self.timeout_s))
        self._rx = bytearray()

    @property
    def is_open(self) -> bool:
        return self._link.is_open

    def open(self) -> None:
        self.close()
        try:
            self._link.open()
        except LinkError as exc:
            raise PmxError(str(exc)) from exc
        for command in self.setup_commands:
            answer = self.command(command)
            if answer != "0":
                self.close()
                raise PmxError(f"PMX refused setup command {command!r}: {answer!r}")

    def close(self) -> None:
        self._link.close()
        self._rx.clear()

    def command(self, text: str) -> str:
        """Send one command line, return its answer line (without CRLF)."""
        try:
            self._link.write(text.encode("ascii") + b"\n")
            return self._read_line()
        except (LinkError, PmxError) as exc:
            self.close()
            raise PmxError(f"PMX {text!r}: {exc}") from exc

    def _read_line(self) -> str:
        deadline = time.monotonic() + self.timeout_s
        while b"\r\n" not in self._rx:
            if time.monotonic() > deadline:
                raise PmxError(f"no answer within {self.timeout_s} s")
            self._rx += self._link.read()
        line, _, rest = bytes(self._rx).partition(b"\r\n")
        self._rx = bytearray(rest)
        return line.decode("ascii", errors="replace").strip()

    def read_raw(self) -> tuple[float, float]:
        """One polled sample of both channels (PMX units)."""
        answer = self.command(self.value_query)
        if answer == "?":
            raise PmxError(f"PMX rejected {self.value_query!r}")
        try:
            values = [float(v) for v in answer.replace(",", " ").split()]
        except ValueError:
            raise PmxError(f"PMX answer is not numeric: {answer!r}") from None
        if len(values) != NUM_CHANNELS or not all(math.isfinite(v) for v in values):
            raise PmxError(f"PMX answer needs {NUM_CHANNELS} finite values: {answer!r}")
        return values[0], values[1]
