"""Recording the simulated rig: 60 s at 20 Hz control and 100 Hz tensions, the bag against an
independent subscriber with the same QoS, then SIGTERM mid-run leaves a readable bag."""

from __future__ import annotations

import pytest
from support.references import bench_module
from support.tolerances import BAG_FRACTION_MIN, BEST_EFFORT_LOSS_MAX, COMMON_WINDOW_FRACTION_MIN

from tdcr_softening.bag import compare_runs, compare_stamped

RECORD_S = 60.0


@pytest.mark.slow
def test_sixty_seconds_of_the_simulated_rig_are_recorded_without_loss(ros_context, tmp_path):
    # the recorder soak of bench/recorder_bench.py, 60 s instead of 10 minutes (10 s of
    # discovery and start-up first); SIGTERM reaches the recorder mid-run
    run = bench_module("recorder_bench").record_rig(RECORD_S, tmp_path / "rig",
                                                    context=ros_context, settle_s=10.0)
    assert run["recorder_exit"] == 0
    data, tensions, commands = run["bag"], run["tensions"], run["commands"]
    rec_t = [(m.header.stamp.sec, m.header.stamp.nanosec)
             for _, m in data.messages["/tdcr/tendon_tensions"]]
    rec_c = [(t, tuple(m.data)) for t, m in data.messages["/tdcr/motor_commands"]]
    assert len(rec_t) >= BAG_FRACTION_MIN * 100 * RECORD_S  # 100 Hz tensions
    assert len(rec_c) >= BAG_FRACTION_MIN * 20 * RECORD_S  # 20 Hz control
    # Compared where both listened (recording.compare_stamped / compare_runs): tensions by
    # their header stamps over the common span ...
    cmp = compare_stamped(rec_t, tensions)
    window, in_bag = cmp.in_subscriber, cmp.in_bag
    assert len(window) >= COMMON_WINDOW_FRACTION_MIN * 100 * RECORD_S, (len(window), len(in_bag))
    missing_in_bag, missing_in_sub = cmp.missing_in_bag, cmp.missing_in_subscriber
    # best effort (sensor QoS): either side may miss a sample on a loaded machine; the counts
    # agree to 0.1 %. Reliable topics below: exactly the same messages, in order.
    assert len(missing_in_bag) + len(missing_in_sub) <= BEST_EFFORT_LOSS_MAX * len(window), (
        len(window), len(in_bag), missing_in_bag[:5], missing_in_sub[:5])
    # ... and the reliable commands by receive time (both system clock, this host) over the
    # common span less 0.5 s at each end: the bag's run is exactly a run of the subscriber's
    runs = compare_runs(rec_c, commands, margin_ns=500_000_000)
    bag_run = runs.bag_run
    assert len(bag_run) >= COMMON_WINDOW_FRACTION_MIN * 20 * RECORD_S, (
        len(bag_run), len(rec_c), len(commands))
    assert runs.contiguous
