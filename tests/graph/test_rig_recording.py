"""Recording the simulated rig: 60 s at 20 Hz control and 100 Hz tensions, the bag against an
independent subscriber with the same QoS, then SIGTERM mid-run leaves a readable bag."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.tolerances import BAG_FRACTION_MIN, BEST_EFFORT_LOSS_MAX, COMMON_WINDOW_FRACTION_MIN

from tdcr_softening.bag import compare_runs, compare_stamped, read_bag

BIN = Path(sys.executable).parent
RECORD_S = 60.0


@pytest.mark.slow
def test_sixty_seconds_of_the_simulated_rig_are_recorded_without_loss(ros_context, tmp_path):
    procs = [subprocess.Popen([str(BIN / name), "--ros-args", "--log-level", "warn"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
             for name in ("simulator_node", "tension_controller")]
    node = rclpy.create_node("rig_recording_check", context=ros_context)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    tensions, commands = [], []
    node.create_subscription(JointState, "/tdcr/tendon_tensions",
                             lambda m: tensions.append((m.header.stamp.sec,
                                                        m.header.stamp.nanosec)),
                             qos_profile_sensor_data)
    node.create_subscription(Float64MultiArray, "/tdcr/motor_commands",
                             lambda m: commands.append((time.time_ns(), tuple(m.data))),
                             QoSProfile(depth=1000))
    pub = node.create_publisher(JointState, "/tdcr/tension_setpoints", QoSProfile(depth=10))
    bag = tmp_path / "rig"
    rec = subprocess.Popen([str(BIN / "tdcr_record"), "-o", str(bag)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < RECORD_S + 10.0:  # discovery, then the recording
            ex.spin_once(timeout_sec=0.01)
            if int((time.monotonic() - t0) * 20) % 20 == 0:  # a setpoint change now and then
                k = int(time.monotonic() - t0) // 10 % 2
                pub.publish(JointState(name=["tendon_1", "tendon_2"],
                                       effort=[3.0 + 3.0 * k, 2.0]))
        rec.send_signal(signal.SIGTERM)  # mid-run: the rig keeps going
        assert rec.wait(timeout=20) == 0
        for _ in range(50):
            ex.spin_once(timeout_sec=0.01)
    finally:
        if rec.poll() is None:
            rec.kill()
        for p in procs:
            p.terminate()
            p.wait(timeout=10)
        ex.shutdown()
        node.destroy_node()
    data = read_bag(bag)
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
