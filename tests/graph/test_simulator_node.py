"""The simulator node in its own process, driven over DDS from this one: the driver's topics,
shape and tip, the hung weight, command timeout and faster-than-real-time /clock."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool
from support.processes import config, start_node, stop, stop_all
from support.tolerances import (
    FAST_SIM_RATIO_MAX,
    FAST_SIM_RATIO_MIN,
    NOISE_STD_MAX_N,
    NOISE_STD_MIN_N,
    NOISY_MEAN_N,
    RESAMPLED_BACKBONE_ABS,
    SIM_RATE_MAX_HZ,
    SIM_RATE_MIN_HZ,
    SIM_STAMP_LAG_S,
)

from tdcr_driver.plant import RigParams

MODULE = "simulator_node"
TIMEOUT_S = 20.0


class Probe:
    """A test node collecting the simulator's outputs and sending commands."""

    def __init__(self, context, name):
        self.node = rclpy.create_node(name, context=context)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.node)
        self.tensions, self.paths, self.tips, self.clock = [], [], [], []
        n = self.node
        n.create_subscription(JointState, "/tdcr/tendon_tensions",
                              lambda m: self.tensions.append((time.monotonic(), m)),
                              qos_profile_sensor_data)
        n.create_subscription(PathMsg, "/tdcr/measured_shape", self.paths.append, 10)
        n.create_subscription(PoseStamped, "/tdcr/measured_tip", self.tips.append, 10)
        n.create_subscription(Clock, "/clock", self.clock.append, 10)
        self.pub = n.create_publisher(Float64MultiArray, "/tdcr/motor_commands",
                                      QoSProfile(depth=10))
        self.hang = n.create_client(SetBool, "/tdcr/simulator/hang_weight")

    def spin(self, seconds, duty=None, until=None):
        end = time.monotonic() + seconds
        next_cmd = 0.0
        while time.monotonic() < end:
            if duty is not None and time.monotonic() >= next_cmd:
                self.pub.publish(Float64MultiArray(data=list(duty)))
                next_cmd = time.monotonic() + 0.02
            self.ex.spin_once(timeout_sec=0.005)
            if until is not None and until():
                return True
        return until() if until is not None else True

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def simulator(ros_context):
    proc = start_node(MODULE, "--params-file", str(config("tdcr_driver", "simulator.yaml")),
                        "-p", "seed:=7")
    probe = Probe(ros_context, "simulator_probe")
    assert probe.spin(TIMEOUT_S, until=lambda: len(probe.tensions) > 5), "no tendon_tensions"
    assert proc.poll() is None
    yield proc, probe
    probe.close()
    stop_all(proc)


def test_tensions_like_the_driver_and_the_stall_tension(simulator):
    _, probe = simulator
    probe.tensions.clear()
    probe.spin(3.0, duty=(0.1, 0.1))
    times = [t for t, _ in probe.tensions]
    msgs = [m for _, m in probe.tensions]
    assert list(msgs[-1].name) == ["tendon_1", "tendon_2"]
    assert len(msgs[-1].effort) == 2
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert SIM_RATE_MIN_HZ < rate < SIM_RATE_MAX_HZ  # 100 Hz, wall clock, loaded machine
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs]
    assert abs(stamps[-1] - time.time()) < SIM_STAMP_LAG_S and np.all(np.diff(stamps) > 0)
    last = np.array([m.effort for m in msgs[-50:]])
    ref = 0.1 * RigParams().stall_tension_n  # equal duties: straight robot, stall tension
    np.testing.assert_allclose(last.mean(axis=0), [ref, ref], atol=NOISY_MEAN_N)
    assert NOISE_STD_MIN_N < last[:, 0].std() < NOISE_STD_MAX_N  # sensor noise ~0.05 N


def test_shape_and_tip_bend_towards_tendon_1_and_the_weight_pulls_down(simulator):
    _, probe = simulator
    probe.spin(6.0, duty=(0.15, 0.02))  # the bend settles (soft differential mode, ~1.5 s)
    assert probe.paths and probe.tips
    path = probe.paths[-1]
    assert path.header.frame_id == "tdcr_base"
    tip = probe.tips[-1].pose.position
    assert path.poses[-1].pose.position.x == pytest.approx(tip.x, abs=RESAMPLED_BACKBONE_ABS)
    assert tip.x > 0.01  # pulling tendon 1 bends towards +x0
    assert probe.hang.wait_for_service(timeout_sec=TIMEOUT_S)
    fut = probe.hang.call_async(SetBool.Request(data=True))
    probe.spin(TIMEOUT_S, duty=(0.15, 0.02), until=fut.done)
    assert fut.result().success and "5 g" in fut.result().message
    probe.spin(1.0, duty=(0.15, 0.02))
    tip_loaded = probe.tips[-1].pose.position
    assert tip_loaded.y < tip.y - 5e-4  # 5 g along -y0 on a bent robot: the tip goes down
    fut = probe.hang.call_async(SetBool.Request(data=False))
    probe.spin(TIMEOUT_S, duty=(0.15, 0.02), until=fut.done)
    assert fut.result().success and "removed" in fut.result().message


def test_commands_stopped_release_the_motors(simulator):
    _, probe = simulator
    probe.spin(2.0, duty=(0.2, 0.2))
    assert probe.tensions[-1][1].effort[0] > 8.0
    probe.spin(2.0)  # no commands: the 150 ms command timeout releases (duty 0)
    assert max(probe.tensions[-1][1].effort) < 1.0


def test_faster_than_real_time_with_clock(ros_context):
    proc = start_node(MODULE, "--params-file", str(config("tdcr_driver", "simulator.yaml")),
                        "-p", "time_scale:=3.0", "-p", "publish_clock:=true",
                        "-r", "__ns:=/fast")
    probe = Probe(ros_context, "simulator_clock_probe")
    try:
        assert probe.spin(TIMEOUT_S, until=lambda: len(probe.clock) > 10), "no /clock"
        first = probe.clock[-1].clock
        t0 = time.monotonic()
        probe.spin(2.0)
        wall = time.monotonic() - t0
        last = probe.clock[-1].clock
        sim = (last.sec - first.sec) + 1e-9 * (last.nanosec - first.nanosec)
        # ~3x; a starved machine lags behind (never ahead)
        assert FAST_SIM_RATIO_MIN * wall < sim <= FAST_SIM_RATIO_MAX * wall
    finally:
        probe.close()
        stop(proc)
    assert math.isfinite(sim)
