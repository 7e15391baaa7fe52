"""The pure protocol module: CRC, every message's encoding, the streaming decoder's
resynchronisation, error counting, and property/fuzz tests of random and corrupted streams."""

from __future__ import annotations

import random
import struct

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from tdcr_driver import protocol as p

# ------------------------------------------------------------------ strategies
u16 = st.integers(0, 0xFFFF)
duty = st.integers(-p.DUTY_MAX, p.DUTY_MAX)
counts = st.integers(0, p.ADC_MAX)
messages = st.one_of(
    st.just(p.HelloRequest()),
    st.builds(p.MotorCommand, duty, duty),
    st.just(p.Release()),
    st.builds(p.Configure, st.integers(1, 1000), st.integers(10, 10000)),
    st.builds(p.Hello, st.integers(0, 255),
              st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255)),
              u16, u16),
    st.builds(p.Status, st.integers(0, 0x1F).map(p.StatusFlag), u16, u16, duty, duty,
              st.integers(0, 255)),
    st.builds(p.AdcReading, st.integers(0, 2**32 - 1), counts, counts),
)
message_lists = st.lists(messages, min_size=1, max_size=20)


def stream_of(msgs, start_seq=0):
    return b"".join(p.encode(m, start_seq + k) for k, m in enumerate(msgs))


def decode_all(data: bytes, chunks=None):
    d = p.Decoder()
    frames = []
    if chunks is None:
        frames = d.feed(data)
    else:
        pos = 0
        for size in chunks:
            frames += d.feed(data[pos:pos + size])
            pos += size
        frames += d.feed(data[pos:])
    return d, frames


# ------------------------------------------------------------------ CRC and layout
def test_crc_check_value():
    assert p.crc16_ccitt(b"123456789") == 0x29B1  # CRC-16/CCITT-FALSE catalogue check value
    assert p.crc16_ccitt(b"") == 0xFFFF


def test_crc_matches_a_bitwise_reference():
    def bitwise(data):
        crc = 0xFFFF
        for byte in data:
            crc ^= byte << 8
            for _ in range(8):
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        return crc
    rng = random.Random(5)
    for n in range(0, 64):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert p.crc16_ccitt(data) == bitwise(data)


def test_frame_layout_byte_by_byte():
    frame = p.encode(p.MotorCommand(4095, -1), seq=300)
    body = bytes([1, 0x02, 300 % 256, 4]) + struct.pack("<hh", 4095, -1)
    assert frame == b"\xa5\x5a" + body + struct.pack("<H", p.crc16_ccitt(body))
    assert len(frame) == p.HEADER_SIZE + 4 + p.CRC_SIZE


@pytest.mark.parametrize(("msg", "size"), [
    (p.HelloRequest(), 0), (p.MotorCommand(0, 0), 4), (p.Release(), 0),
    (p.Configure(10, 200), 4), (p.Hello(1, (0, 1, 0), 200, 10), 8),
    (p.Status(p.StatusFlag.WATCHDOG_TRIPPED, 1, 2, 3, 4, 5), 11),
    (p.AdcReading(123456, 0, 1023), 8)])
def test_every_message_round_trips(msg, size):
    assert len(msg.payload()) == size <= p.MAX_PAYLOAD
    (frame,) = p.Decoder().feed(p.encode(msg, 9))
    assert frame.message == msg and frame.seq == 9 and frame.msg_type == msg.TYPE


@pytest.mark.parametrize("bad", [4096, -4096, 1.0, None])
def test_motor_command_range_is_validated(bad):
    with pytest.raises(p.ProtocolError, match="duty_1"):
        p.MotorCommand(bad, 0)


def test_configure_range_is_validated():
    with pytest.raises(p.ProtocolError, match="watchdog_ms"):
        p.Configure(10, 5)
    with pytest.raises(p.ProtocolError, match="sample_period_ms"):
        p.Configure(0, 200)


def test_oversized_payload_is_refused():
    with pytest.raises(p.ProtocolError, match="at most"):
        p.encode_frame(0x40, 0, bytes(p.MAX_PAYLOAD + 1))


@pytest.mark.parametrize(("duty", "counts"), [(0.0, 0), (1.0, 4095), (-1.0, -4095),
                                              (0.5, 2048), (2.0, 4095), (-7.0, -4095)])
def test_duty_to_counts(duty, counts):
    assert p.duty_to_counts(duty) == counts


def test_sequence_counter_wraps():
    c = p.SequenceCounter(254)
    assert [c.next() for _ in range(4)] == [254, 255, 0, 1]


# ------------------------------------------------------------------ decoder behaviour
def test_decoder_byte_by_byte_and_pending():
    data = p.encode(p.AdcReading(1, 2, 3), 0)
    d = p.Decoder()
    for b in data[:-1]:
        assert d.feed(bytes([b])) == []
    assert d.pending == len(data) - 1
    (frame,) = d.feed(data[-1:])
    assert frame.message == p.AdcReading(1, 2, 3) and d.pending == 0


def test_decoder_counts_crc_error_and_recovers():
    good = p.encode(p.MotorCommand(1, 2), 0)
    bad = bytearray(p.encode(p.MotorCommand(3, 4), 1))
    bad[7] ^= 0x40
    d, frames = decode_all(bytes(bad) + good)
    assert [f.message for f in frames] == [p.MotorCommand(1, 2)]
    assert d.stats.crc_errors == 1


def test_decoder_length_out_of_range_is_a_bad_header():
    d, frames = decode_all(b"\xa5\x5a\x01\x02\x00\xff" + p.encode(p.Release(), 3))
    assert [f.message for f in frames] == [p.Release()]
    assert d.stats.bad_headers == 1


def test_decoder_other_version_unknown_type_and_malformed():
    other_version = p.encode_frame(0x02, 0, b"\0\0\0\0", version=2)
    unknown = p.encode_frame(0x40, 1, b"xyz")
    malformed = p.encode_frame(int(p.MessageType.MOTOR_COMMAND), 2, b"\0\0\0")
    out_of_range = p.encode_frame(int(p.MessageType.MOTOR_COMMAND), 3,
                                  struct.pack("<hh", 5000, 0))
    d, frames = decode_all(other_version + unknown + malformed + out_of_range
                           + p.encode(p.Release(), 4))
    assert [(f.msg_type, f.message) for f in frames] == [(0x40, None),
                                                          (p.MessageType.RELEASE, p.Release())]
    assert d.stats.version_mismatches == 1
    assert d.stats.unknown_types == 1
    assert d.stats.malformed == 2


def test_sequence_gaps_are_counted_across_wrap():
    data = p.encode(p.Release(), 254) + p.encode(p.Release(), 255) + p.encode(p.Release(), 2)
    d, frames = decode_all(data)
    assert len(frames) == 3 and d.stats.sequence_gaps == 2  # 0 and 1 missing
    d.reset()
    d.feed(p.encode(p.Release(), 100))
    assert d.stats.sequence_gaps == 2  # no gap counted across a reset


def test_buffer_stays_bounded_under_garbage():
    d = p.Decoder()
    rng = random.Random(1)
    for _ in range(200):
        d.feed(bytes(rng.randrange(256) for _ in range(257)))
        assert d.pending < p.MAX_FRAME_SIZE


def test_ten_thousand_garbage_bytes_then_frames():
    """The issue's fault case: 10,000 random garbage bytes mixed into the stream (also sync
    bytes and plausible headers), then frames that must all decode."""
    rng = random.Random(42)
    msgs = [p.AdcReading(k * 10_000, k % 1024, (3 * k) % 1024) for k in range(50)]
    pieces = []
    garbage_total = 0
    for k, m in enumerate(msgs[:25]):
        g = bytes(rng.randrange(256) for _ in range(400))
        if k % 3 == 0:  # garbage that looks like the start of a frame
            g = g[:200] + b"\xa5\x5a\x01\x83\x07\x08" + g[206:]
        pieces += [g, p.encode(m, k)]
        garbage_total += len(g)
    assert garbage_total == 10_000
    pieces += [p.encode(m, 25 + k) for k, m in enumerate(msgs[25:])]
    d, frames = decode_all(b"".join(pieces), chunks=[rng.randrange(1, 64) for _ in range(400)])
    assert [f.message for f in frames] == msgs
    assert d.stats.garbage_bytes >= garbage_total - 64
    assert d.stats.crc_errors + d.stats.bad_headers >= 8  # the planted headers at least


# ------------------------------------------------------------------ properties
@given(message_lists, st.lists(st.integers(1, 40), max_size=60), st.integers(0, 255))
def test_any_chunking_decodes_the_same_frames(msgs, chunks, seq0):
    d, frames = decode_all(stream_of(msgs, seq0), chunks)
    assert [f.message for f in frames] == msgs
    assert [f.seq for f in frames] == [(seq0 + k) % 256 for k in range(len(msgs))]
    assert d.stats.errors == 0 and d.stats.garbage_bytes == 0 and d.stats.sequence_gaps == 0


@given(st.binary(max_size=2000))
def test_random_bytes_never_crash(data):
    d, frames = decode_all(data)
    for f in frames:  # a random frame with a valid CRC is possible, but must be consistent
        assert f.version == p.PROTOCOL_VERSION
    assert d.pending < p.MAX_FRAME_SIZE
    assert d.stats.bytes_in == len(data)


@given(st.lists(st.tuples(st.binary(max_size=300), messages), min_size=1, max_size=12),
       st.lists(st.integers(1, 50), max_size=40))
def test_frames_after_garbage_are_decoded(pairs, chunks):
    # garbage that on its own contains no valid frame (else it is not garbage)
    for garbage, _ in pairs:
        assume(p.Decoder().feed(garbage) == [])
    data = b"".join(g + p.encode(m, k) for k, (g, m) in enumerate(pairs))
    _d, frames = decode_all(data, chunks)
    assert [f.message for f in frames] == [m for _, m in pairs]


@given(message_lists, st.data())
def test_a_corrupted_byte_loses_only_its_frame(msgs, data):
    frames_bytes = [p.encode(m, k) for k, m in enumerate(msgs)]
    victim = data.draw(st.integers(0, len(msgs) - 1), label="victim")
    pos = data.draw(st.integers(0, len(frames_bytes[victim]) - 1), label="pos")
    flip = data.draw(st.integers(1, 255), label="xor")
    broken = bytearray(frames_bytes[victim])
    broken[pos] ^= flip
    frames_bytes[victim] = bytes(broken)
    d, frames = decode_all(b"".join(frames_bytes))
    expected = [m for k, m in enumerate(msgs) if k != victim]
    assert [f.message for f in frames] == expected
    # the damage is seen: an error, dropped bytes, or (a length byte made larger on the last
    # frame) bytes held back waiting for a frame that the next bytes will show to be broken
    assert d.stats.errors + d.stats.garbage_bytes + d.pending >= 1
    if pos >= p.HEADER_SIZE:  # payload or CRC: exactly a CRC error
        assert d.stats.crc_errors >= 1


@given(message_lists, st.data())
def test_dropped_bytes_lose_at_most_the_damaged_frames(msgs, data):
    stream = bytearray(stream_of(msgs))
    start = data.draw(st.integers(0, len(stream) - 1))
    length = data.draw(st.integers(1, 16))
    del stream[start:start + length]
    _, frames = decode_all(bytes(stream))
    got = [f.message for f in frames]
    # every decoded frame is one of the originals, in order (a subsequence)
    it = iter(msgs)
    assert all(any(g == m for m in it) for g in got)
    assert len(got) >= len(msgs) - 2 - length // p.HEADER_SIZE
