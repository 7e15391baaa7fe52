"""The rig's serial protocol (version 1): frames, CRC, messages and a streaming decoder.

Pure module: no rclpy, no pyserial. The firmware (``firmware/tdcr_rig``) implements the same
format in C; ``doc/protocol.md`` is the reference both follow.

Frame layout (all multi-byte fields little-endian, as on the ATmega328P)::

    offset  size  field
    0       2     sync     0xA5 0x5A
    2       1     version  PROTOCOL_VERSION (1)
    3       1     type     MessageType
    4       1     seq      sender's sequence number, +1 per frame, wraps 255 -> 0
    5       1     length   payload length in bytes, 0..MAX_PAYLOAD
    6       n     payload
    6+n     2     crc      CRC-16/CCITT-FALSE over bytes 2 .. 5+n (version .. payload)

The decoder resynchronises after garbage: on a bad header or a CRC mismatch it drops one byte
and searches the next sync pair, so a valid frame that follows garbage is never lost (unless
the garbage itself happens to contain a frame with a valid CRC, a 2^-16 event per candidate).
"""

from __future__ import annotations

import enum
import logging
import struct
from dataclasses import dataclass

_log = logging.getLogger(__name__)

SYNC = b"\xa5\x5a"
PROTOCOL_VERSION = 1
HEADER_SIZE = 6          # sync (2) + version + type + seq + length
CRC_SIZE = 2
MAX_PAYLOAD = 32         # fits the Uno's 64-byte receive buffer with room for a second frame
MAX_FRAME_SIZE = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE
DUTY_MAX = 4095          # full scale of a motor command (the PCA9685's 12-bit PWM)
ADC_MAX = 1023           # 10-bit ADC of the ATmega328P
BAUD_RATE = 115200


class MessageType(enum.IntEnum):
    """Message types; host -> device below 0x80, device -> host from 0x80."""

    HELLO_REQUEST = 0x01   # host asks for HELLO (empty payload)
    MOTOR_COMMAND = 0x02   # two signed duties; feeds the watchdog
    RELEASE = 0x03         # release (coast) both motors; feeds the watchdog
    CONFIGURE = 0x04       # sample period and watchdog time
    HELLO = 0x81           # protocol and firmware versions, settings
    STATUS = 0x82          # status word and error counters
    ADC = 0x83             # two ADC readings with the device's time stamp


class StatusFlag(enum.IntFlag):
    """Bits of the status word in STATUS."""

    WATCHDOG_TRIPPED = 0x01  # no valid command within the watchdog time: motors released
    DRIVER_FAULT = 0x02      # the motor driver (PCA9685 over I2C) did not acknowledge
    MOTORS_RELEASED = 0x04   # both motors are coasting (RELEASE, duty 0 or watchdog)
    RX_OVERFLOW = 0x08       # the receive buffer overflowed since the last STATUS
    NOT_CONFIGURED = 0x10    # running on defaults since reset (no CONFIGURE yet)


class ProtocolError(ValueError):
    """A message that cannot be encoded or a payload that does not match its type."""


# ---------------------------------------------------------------------------------- CRC
def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16_ccitt(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor).

    The check value of ``b"123456789"`` is 0x29B1. avr-libc's ``_crc_xmodem_update`` started
    from 0xFFFF computes the same CRC on the firmware side.
    """
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ byte) & 0xFF]
    return crc


# ---------------------------------------------------------------------------------- messages
class EmptyMessage:
    """A message without payload: its type is all it says (HelloRequest, Release)."""

    def payload(self) -> bytes:
        return b""

    @classmethod
    def from_payload(cls, payload: bytes):
        _expect_size(cls, payload, 0)
        return cls()


@dataclass(frozen=True)
class HelloRequest(EmptyMessage):
    """The host asks for HELLO."""

    TYPE = MessageType.HELLO_REQUEST


@dataclass(frozen=True)
class MotorCommand:
    """Signed duties of motor 1 and 2, -DUTY_MAX..DUTY_MAX; positive pulls the tendon.
    0 releases (coasts) that motor."""

    TYPE = MessageType.MOTOR_COMMAND
    duty_1: int
    duty_2: int

    def __post_init__(self):
        for name in ("duty_1", "duty_2"):
            value = getattr(self, name)
            if not isinstance(value, int) or not -DUTY_MAX <= value <= DUTY_MAX:
                raise ProtocolError(f"{name} must be an int in [-{DUTY_MAX}, {DUTY_MAX}], "
                                    f"got {value!r}")

    def payload(self) -> bytes:
        return struct.pack("<hh", self.duty_1, self.duty_2)

    @classmethod
    def from_payload(cls, payload: bytes) -> MotorCommand:
        _expect_size(cls, payload, 4)
        d1, d2 = struct.unpack("<hh", payload)
        return cls(d1, d2)


@dataclass(frozen=True)
class Release(EmptyMessage):
    """Release (coast) both motors; feeds the watchdog like a motor command."""

    TYPE = MessageType.RELEASE


@dataclass(frozen=True)
class Configure:
    """ADC sample period (ms, 1..1000) and watchdog time (ms, 10..10000)."""

    TYPE = MessageType.CONFIGURE
    sample_period_ms: int
    watchdog_ms: int

    def __post_init__(self):
        _check_range("sample_period_ms", self.sample_period_ms, 1, 1000)
        _check_range("watchdog_ms", self.watchdog_ms, 10, 10000)

    def payload(self) -> bytes:
        return struct.pack("<HH", self.sample_period_ms, self.watchdog_ms)

    @classmethod
    def from_payload(cls, payload: bytes) -> Configure:
        _expect_size(cls, payload, 4)
        return cls(*struct.unpack("<HH", payload))


@dataclass(frozen=True)
class Hello:
    """Sent by the firmware after reset and in answer to HELLO_REQUEST."""

    TYPE = MessageType.HELLO
    protocol_version: int
    firmware_version: tuple[int, int, int]
    watchdog_ms: int
    sample_period_ms: int

    def payload(self) -> bytes:
        return struct.pack("<BBBBHH", self.protocol_version, *self.firmware_version,
                           self.watchdog_ms, self.sample_period_ms)

    @classmethod
    def from_payload(cls, payload: bytes) -> Hello:
        _expect_size(cls, payload, 8)
        pv, a, b, c, wd, sp = struct.unpack("<BBBBHH", payload)
        return cls(pv, (a, b, c), wd, sp)


@dataclass(frozen=True)
class Status:
    """Status word (StatusFlag bits), error counters since reset (saturating at 65535), the
    duties the firmware applies now, and the sequence number of the last valid command."""

    TYPE = MessageType.STATUS
    flags: StatusFlag
    crc_errors: int
    watchdog_trips: int
    applied_duty_1: int
    applied_duty_2: int
    last_command_seq: int

    def payload(self) -> bytes:
        return struct.pack("<HHHhhB", int(self.flags), self.crc_errors, self.watchdog_trips,
                           self.applied_duty_1, self.applied_duty_2, self.last_command_seq)

    @classmethod
    def from_payload(cls, payload: bytes) -> Status:
        _expect_size(cls, payload, 11)
        flags, crc, wd, d1, d2, seq = struct.unpack("<HHHhhB", payload)
        return cls(StatusFlag(flags), crc, wd, d1, d2, seq)


@dataclass(frozen=True)
class AdcReading:
    """Device time (µs since reset, wraps at 2^32) and the two ADC channels (0..ADC_MAX)."""

    TYPE = MessageType.ADC
    device_time_us: int
    counts_1: int
    counts_2: int

    def payload(self) -> bytes:
        return struct.pack("<IHH", self.device_time_us, self.counts_1, self.counts_2)

    @classmethod
    def from_payload(cls, payload: bytes) -> AdcReading:
        _expect_size(cls, payload, 8)
        return cls(*struct.unpack("<IHH", payload))


Message = HelloRequest | MotorCommand | Release | Configure | Hello | Status | AdcReading
MESSAGE_CLASSES: dict[int, type] = {cls.TYPE: cls for cls in (
    HelloRequest, MotorCommand, Release, Configure, Hello, Status, AdcReading)}


def _expect_size(cls, payload: bytes, size: int) -> None:
    if len(payload) != size:
        raise ProtocolError(f"{cls.__name__} payload must be {size} bytes, got {len(payload)}")


def _check_range(name: str, value, lo: int, hi: int) -> None:
    if not isinstance(value, int) or not lo <= value <= hi:
        raise ProtocolError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")


def duty_to_counts(duty: float) -> int:
    """A duty in [-1, 1] (clamped) to the protocol's signed counts, -DUTY_MAX..DUTY_MAX."""
    duty = max(-1.0, min(1.0, float(duty)))
    return round(duty * DUTY_MAX)


# ---------------------------------------------------------------------------------- frames
def encode_frame(msg_type: int, seq: int, payload: bytes = b"",
                 version: int = PROTOCOL_VERSION) -> bytes:
    """One frame of raw type, sequence number and payload."""
    if not 0 <= msg_type <= 255 or not 0 <= version <= 255:
        raise ProtocolError(f"type and version must be bytes, got {msg_type}, {version}")
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"payload must be at most {MAX_PAYLOAD} bytes, got {len(payload)}")
    body = bytes((version, msg_type, seq & 0xFF, len(payload))) + bytes(payload)
    return SYNC + body + struct.pack("<H", crc16_ccitt(body))


def encode(message: Message, seq: int) -> bytes:
    """The frame of a message with sequence number ``seq`` (taken modulo 256)."""
    return encode_frame(int(message.TYPE), seq, message.payload())


class SequenceCounter:
    """A sender's sequence numbers: 0, 1, ..., 255, 0, ..."""

    def __init__(self, start: int = 0):
        self._next = start & 0xFF

    def next(self) -> int:
        seq = self._next
        self._next = (seq + 1) & 0xFF
        return seq


@dataclass(frozen=True)
class Frame:
    """A frame that passed the CRC check; ``message`` is None for an unknown type."""

    version: int
    msg_type: int
    seq: int
    payload: bytes
    message: Message | None


@dataclass
class DecoderStats:
    """Counters of a Decoder since it was made (or since reset())."""

    bytes_in: int = 0
    frames: int = 0              # frames with a valid CRC and a known version
    garbage_bytes: int = 0       # bytes dropped while searching for a frame
    crc_errors: int = 0          # candidate frames whose CRC did not match
    bad_headers: int = 0         # sync found, but length out of range
    version_mismatches: int = 0  # valid CRC, other protocol version (dropped)
    unknown_types: int = 0       # valid CRC, unknown type (returned with message None)
    malformed: int = 0           # valid CRC, payload size wrong for its type (dropped)
    sequence_gaps: int = 0       # frames missing according to the sequence numbers

    @property
    def errors(self) -> int:
        return self.crc_errors + self.bad_headers + self.version_mismatches + self.malformed


class Decoder:
    """Streaming decoder: feed bytes in chunks of any size, get whole frames back.

    >>> d = Decoder()
    >>> [f.message for f in d.feed(encode(MotorCommand(100, -5), 7))]
    [MotorCommand(duty_1=100, duty_2=-5)]

    The buffer never holds more than one maximum frame beyond what is needed, so the memory
    use is bounded whatever is fed.
    """

    def __init__(self):
        self._buf = bytearray()
        self._last_seq: int | None = None
        self.stats = DecoderStats()

    def reset(self, keep_stats: bool = True) -> None:
        """Forget buffered bytes and the sequence history (after a reconnect)."""
        self._buf.clear()
        self._last_seq = None
        if not keep_stats:
            self.stats = DecoderStats()

    @property
    def pending(self) -> int:
        """Bytes buffered towards an incomplete frame."""
        return len(self._buf)

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        """Add bytes; return the frames completed by them, in stream order."""
        stats = self.stats
        stats.bytes_in += len(data)
        buf = self._buf
        buf += data
        frames: list[Frame] = []
        while True:
            start = buf.find(SYNC)
            if start < 0:
                # keep a trailing 0xA5: it may be the first half of a sync pair
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                stats.garbage_bytes += len(buf) - keep
                del buf[:len(buf) - keep]
                break
            if start:
                stats.garbage_bytes += start
                del buf[:start]
            if len(buf) < HEADER_SIZE:
                break
            length = buf[5]
            if length > MAX_PAYLOAD:
                stats.bad_headers += 1
                stats.garbage_bytes += 1
                del buf[:1]
                continue
            end = HEADER_SIZE + length + CRC_SIZE
            if len(buf) < end:
                break
            body = bytes(buf[2:HEADER_SIZE + length])
            (crc,) = struct.unpack_from("<H", buf, HEADER_SIZE + length)
            if crc16_ccitt(body) != crc:
                stats.crc_errors += 1
                stats.garbage_bytes += 1
                del buf[:1]
                continue
            del buf[:end]
            frame = self._accept(body)
            if frame is not None:
                frames.append(frame)
        return frames

    def _accept(self, body: bytes) -> Frame | None:
        stats = self.stats
        version, msg_type, seq, length = body[0], body[1], body[2], body[3]
        payload = body[4:4 + length]
        if version != PROTOCOL_VERSION:
            stats.version_mismatches += 1
            return None
        if self._last_seq is not None:
            stats.sequence_gaps += (seq - self._last_seq - 1) & 0xFF
        self._last_seq = seq
        cls = MESSAGE_CLASSES.get(msg_type)
        message = None
        if cls is None:
            stats.unknown_types += 1
        else:
            try:
                message = cls.from_payload(payload)
            except (ProtocolError, ValueError) as exc:
                stats.malformed += 1
                _log.debug("malformed frame dropped: %s", exc)
                return None
        stats.frames += 1
        return Frame(version, msg_type, seq, payload, message)
