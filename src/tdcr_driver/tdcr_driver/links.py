"""Byte links to the rig's devices, opened with ``serial.serial_for_url``.

One URL names the device, so the same code serves ``/dev/ttyACM0``, a pseudo-terminal path,
``loop://`` and ``socket://host:port`` (the PMX amplifier's TCP port). Reads always time out,
so a silent device never blocks the caller; every failure of the underlying port is raised as
:class:`LinkError`, which a caller answers by closing and reopening with backoff.
"""

from __future__ import annotations

import logging
import time

import serial

_log = logging.getLogger(__name__)


class LinkError(OSError):
    """The link failed (device gone, port closed, I/O error); close it and reopen later."""


class Link:
    """A byte stream opened from a URL, with read and write timeouts.

    Parameters
    ----------
    url : str
        ``/dev/ttyACM0``, a pty path, ``loop://``, ``socket://127.0.0.1:55000``, ...
    baudrate : int
        Serial speed (ignored by sockets and pseudo-terminals).
    read_timeout_s : float
        Longest a :meth:`read` waits for the first byte.
    write_timeout_s : float
        Longest a :meth:`write` may block (a full device buffer).
    """

    def __init__(self, url: str, baudrate: int = 115200, read_timeout_s: float = 0.02,
                 write_timeout_s: float = 0.2):
        if not url:
            raise ValueError("url must not be empty")
        if read_timeout_s <= 0 or write_timeout_s <= 0:
            raise ValueError("read_timeout_s and write_timeout_s must be > 0")
        self.url = url
        self.baudrate = int(baudrate)
        self.read_timeout_s = float(read_timeout_s)
        self.write_timeout_s = float(write_timeout_s)
        self._port = None
        self.bytes_read = 0
        self.bytes_written = 0
        self.opened_at: float | None = None

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def open(self) -> None:
        """Open the URL; raises LinkError when the device is not there."""
        self.close()
        try:
            port = serial.serial_for_url(self.url, baudrate=self.baudrate,
                                         timeout=self.read_timeout_s,
                                         write_timeout=self.write_timeout_s)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"cannot open {self.url}: {exc}") from exc
        self._port = port
        self.opened_at = time.monotonic()
        _log.debug("opened %s", self.url)

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError) as exc:  # already gone: nothing to do
                _log.debug("close %s: %s", self.url, exc)

    def read(self, max_bytes: int = 4096) -> bytes:
        """What is available (at least one byte) or b'' after ``read_timeout_s``."""
        port = self._require_open()
        try:
            waiting = port.in_waiting
            data = port.read(min(max_bytes, waiting) if waiting else 1)
            if data and port.in_waiting:
                data += port.read(min(max_bytes - len(data), port.in_waiting))
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            # TypeError/AttributeError: pyserial's socket:// after the peer closed
            raise LinkError(f"read from {self.url} failed: {exc}") from exc
        self.bytes_read += len(data)
        return bytes(data)

    def write(self, data: bytes) -> None:
        port = self._require_open()
        try:
            port.write(data)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise LinkError(f"write to {self.url} failed: {exc}") from exc
        self.bytes_written += len(data)

    def _require_open(self):
        if self._port is None:
            raise LinkError(f"{self.url} is not open")
        return self._port

    def __enter__(self) -> Link:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Backoff:
    """Reconnect delays: ``initial_s``, doubled after each failure, at most ``max_s``."""

    def __init__(self, initial_s: float = 0.1, max_s: float = 2.0):
        if not 0 < initial_s <= max_s:
            raise ValueError("need 0 < initial_s <= max_s")
        self.initial_s = initial_s
        self.max_s = max_s
        self.delay_s = initial_s
        self.attempts = 0

    def failed(self) -> float:
        """Record a failure; return the delay before the next attempt (s)."""
        delay = self.delay_s
        self.attempts += 1
        self.delay_s = min(self.max_s, self.delay_s * 2.0)
        return delay

    def succeeded(self) -> None:
        self.delay_s = self.initial_s
        self.attempts = 0
