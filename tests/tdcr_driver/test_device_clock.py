"""DeviceClock: unwrapping, burst arrivals, drift, reset."""

import itertools

import pytest
from support.tolerances import DEVICE_DRIFT_NS

from tdcr_driver.device_clock import US_WRAP, DeviceClock


def test_burst_arrivals_keep_the_device_spacing():
    clock = DeviceClock()
    # samples every 10 ms; the host reads them 1 ms late, except a burst of three read together
    reads = [(k * 10_000, k * 10_000_000 + 1_000_000) for k in range(10)]
    burst_read = 9 * 10_000_000 + 1_000_000
    reads[7:10] = [(70_000, burst_read), (80_000, burst_read), (90_000, burst_read)]
    stamps = [clock.to_host_ns(d, h) for d, h in reads]
    # the device's spacing, up to the allowed drift (1e-4 * 30 ms = 3 µs at the burst)
    for a, b in itertools.pairwise(stamps):
        assert b - a == pytest.approx(10_000_000, abs=DEVICE_DRIFT_NS)
    assert stamps[0] == 1_000_000  # the least-delayed frame's offset
    assert stamps[7] == pytest.approx(71_000_000, abs=DEVICE_DRIFT_NS)  # not the burst's read time
    assert burst_read == 91_000_000


def test_offset_follows_an_earlier_frame_at_once_and_a_later_one_slowly():
    clock = DeviceClock(max_drift=1e-4)
    assert clock.to_host_ns(0, 5_000_000) == 5_000_000
    assert clock.to_host_ns(1_000_000, 1_002_000_000) == 1_002_000_000   # earlier: follow
    # the device clock runs slow by 50 ppm: the offset grows 50 µs per second
    t = clock.to_host_ns(2_000_000, 2_002_050_000)
    assert t == 2_002_050_000


def test_wrap_of_the_32_bit_counter():
    clock = DeviceClock()
    a = clock.device_ns(US_WRAP - 5)
    b = clock.device_ns(3)
    assert b - a == 8_000
    clock.reset()
    assert clock.device_ns(3) == 3_000


def test_bad_drift_is_refused():
    with pytest.raises(ValueError, match="max_drift"):
        DeviceClock(max_drift=0.5)
