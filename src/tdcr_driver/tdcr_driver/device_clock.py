"""Measurement time stamps from the firmware's clock.

The Arduino stamps each ADC frame with ``micros()`` (32 bits, wrapping every 71.6 min). Bytes
reach the host late and in bursts (USB polling, a busy host), so the time a frame was read is
a poor stamp: two samples read together would share it. :class:`DeviceClock` maps device time
to host time with an offset estimated as the *smallest* ``host - device`` difference seen,
which is the least-delayed frame's; the estimate may rise slowly (``max_drift``, to follow a
device crystal that runs slow), and falls at once when a frame arrives earlier than
predicted. The stamps are then as evenly spaced as the device sampled them, strictly
increasing, and at most the transmission delay of the fastest frame late.
"""

from __future__ import annotations

US_WRAP = 1 << 32


class DeviceClock:
    """Unwraps the device's 32-bit µs counter and maps it to host nanoseconds.

    Parameters
    ----------
    max_drift : float
        Largest rate (s/s) at which the offset estimate may grow; 1e-4 = 100 µs per second,
        twice a ±50 ppm crystal's worst case.
    """

    def __init__(self, max_drift: float = 1e-4):
        if not 0.0 <= max_drift < 0.01:
            raise ValueError(f"max_drift must be in [0, 0.01), got {max_drift!r}")
        self.max_drift = max_drift
        self.reset()

    def reset(self) -> None:
        """Forget the history (after the device reset or a reconnect)."""
        self._last_raw: int | None = None
        self._wraps = 0
        self._offset_ns: float | None = None
        self._last_host_ns: int | None = None

    def device_ns(self, device_time_us: int) -> int:
        """The unwrapped device time (ns since an arbitrary origin)."""
        raw = int(device_time_us) % US_WRAP
        if self._last_raw is not None and raw < self._last_raw \
                and self._last_raw - raw > US_WRAP // 2:
            self._wraps += 1
        self._last_raw = raw
        return (self._wraps * US_WRAP + raw) * 1000

    def to_host_ns(self, device_time_us: int, host_receive_ns: int) -> int:
        """The host time (ns) at which the device took the sample, given the host time at
        which its frame was read."""
        dev_ns = self.device_ns(device_time_us)
        observed = host_receive_ns - dev_ns
        if self._offset_ns is None:
            self._offset_ns = observed
        else:
            leak = self.max_drift * max(0, host_receive_ns - self._last_host_ns)
            self._offset_ns = min(observed, self._offset_ns + leak)
        self._last_host_ns = host_receive_ns
        return int(dev_ns + self._offset_ns)
