"""The simulator node: the driver and the whole rig at the topic level, for tests and demos.

Node ``simulator`` in namespace ``/tdcr`` (all names remappable):

* subscribes ``motor_commands`` (std_msgs/Float64MultiArray, ``data = [duty_1, duty_2]`` in
  [-1, 1], positive pulls; reliable), as the driver does; a command older than
  ``command_timeout_s`` (simulated time) or non-finite releases the motors (duty 0);
* publishes ``tendon_tensions`` exactly like the driver (sensor_msgs/JointState, names
  ``tendon_1``, ``tendon_2``, ``effort`` in N, stamp at measurement time, sensor-data QoS, at
  ``rates.tensions_hz``), plus ``measured_shape`` (nav_msgs/Path, frame ``tdcr_base``) and
  ``measured_tip`` (geometry_msgs/PoseStamped) from the forward statics at the simulated
  tensions and tip force, at ``rates.shape_hz``, as a shape-measurement system would;
* subscribes ``tip_force`` (geometry_msgs/WrenchStamped, force in ``tdcr_base``; z ignored);
* service ``~/hang_weight`` (std_srvs/SetBool): ``true`` hangs the weight ``weight.mass_g``
  (the paper's set: 2, 5, 7, 10, 12, 15 g) pulling along ``weight.direction_rad`` (default
  -pi/2, i.e. -y0), ``false`` takes it off; it adds to ``tip_force``;
* ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock``: the simulated time, advancing
  ``time_scale`` times as fast as the wall clock; run the other nodes with ``use_sim_time``;
* ``/diagnostics``: simulated time, real-time factor, statics failures, releases.

The plant (:mod:`tdcr_driver.plant`) is integrated in fixed steps of ``1 / rates.tensions_hz``
of simulated time; with a seed it is deterministic for a given command sequence.
"""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import SetBool

from tdcr_model import ros_convert as conv
from tdcr_model.nodes.diagnostics import DIAGNOSTICS_TOPIC, diagnostics
from tdcr_model.nodes.runner import spin_node
from tdcr_model.ros_params import declare_design_parameters, design_from_node
from tdcr_model.statics import NO_FORCE, TipForce

from ..plant import RigParams, RigPlant, weight_force


def _range(low, high):
    return [FloatingPointRange(from_value=float(low), to_value=float(high))]


class SimulatorNode(Node):
    """Integrates :class:`~tdcr_driver.plant.RigPlant` and speaks the driver's topics."""

    def __init__(self, **kwargs):
        super().__init__("simulator", namespace=kwargs.pop("namespace", "tdcr"), **kwargs)
        self._declare_parameters()
        gp = self.get_parameter
        design = design_from_node(self)
        self.params = RigParams(
            design=design, pulley_radius_m=gp("pulley_radius_m").value,
            tendon_stiffness_n_per_m=gp("tendon_stiffness_n_per_m").value,
            sensor_noise_n=gp("sensor.noise_n").value,
            sensor_cutoff_hz=gp("sensor.cutoff_hz").value,
            friction_sign=gp("friction").value)
        self.plant = RigPlant(self.params, seed=int(gp("seed").value))
        self.frame_id = gp("frame_id").value
        self.time_scale = float(gp("time_scale").value)
        self.publish_clock = bool(gp("publish_clock").value)
        self.tick_s = 1.0 / float(gp("rates.tensions_hz").value)
        self.shape_every = max(1, round(gp("rates.tensions_hz").value / gp("rates.shape_hz").value))
        self.sim_time_s = time.time()  # simulated time starts at the wall time (epoch stamps)
        self._wall_start = time.monotonic()
        self._sim_start = self.sim_time_s
        self._ticks = 0
        self._command = (0.0, 0.0)
        self._command_time_s = -math.inf
        self._topic_force = NO_FORCE
        self._weight_on = False
        self._stats = {"releases_timeout": 0, "releases_limit": 0, "rejected_commands": 0}
        self._released_reason = "no command yet"

        reliable = QoSProfile(depth=10)
        self._pub_tensions = self.create_publisher(JointState, "tendon_tensions",
                                                   qos_profile_sensor_data)
        self._pub_path = self.create_publisher(Path, "measured_shape", reliable)
        self._pub_tip = self.create_publisher(PoseStamped, "measured_tip", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, reliable)
        self._pub_clock = self.create_publisher(Clock, "/clock", reliable) \
            if self.publish_clock else None
        self.create_subscription(Float64MultiArray, "motor_commands", self._on_command, reliable)
        self.create_subscription(WrenchStamped, "tip_force", self._on_tip_force, reliable)
        self.create_service(SetBool, "~/hang_weight", self._on_hang_weight)
        self.create_timer(self.tick_s / self.time_scale, self._tick)
        self.create_timer(gp("diagnostics_period_s").value, self._diagnose)
        self.get_logger().info(
            f"simulator ready: stall tension {self.params.stall_tension_n:.1f} N, time scale "
            f"{self.time_scale:g}, /clock {'on' if self.publish_clock else 'off'}")

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        def declare(name, value, description, read_only=True, **ranges):
            self.declare_parameter(name, value, ParameterDescriptor(
                description=description, read_only=read_only, **ranges))

        declare_design_parameters(self)
        declare("friction", "pulling", "friction sign of the tendons: pulling or releasing")
        declare("time_scale", 1.0, "simulated seconds per wall second (-)",
                floating_point_range=_range(0.1, 100.0))
        declare("publish_clock", False, "publish the simulated time on /clock")
        declare("rates.tensions_hz", 100.0, "rate of tendon_tensions and the integration step "
                "(Hz, simulated time)", floating_point_range=_range(1.0, 1000.0))
        declare("rates.shape_hz", 20.0, "rate of measured_shape / measured_tip (Hz, simulated)",
                floating_point_range=_range(0.1, 1000.0))
        declare("seed", 0, "seed of the sensor noise (-)",
                integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1, step=1)])
        declare("sensor.noise_n", 0.05, "standard deviation of the force readings (N)",
                floating_point_range=_range(0.0, 5.0))
        declare("sensor.cutoff_hz", 20.0, "amplifier low-pass cut-off (Hz)",
                floating_point_range=_range(0.1, 10000.0))
        declare("pulley_radius_m", 0.01, "motor pulley radius (m)",
                floating_point_range=_range(1e-3, 0.1))
        declare("tendon_stiffness_n_per_m", 2.0e4, "tendon stiffness (N/m)",
                floating_point_range=_range(10.0, 1e7))
        declare("command_timeout_s", 0.15, "release when no command for this long (s, sim.)",
                read_only=False, floating_point_range=_range(0.01, 10.0))
        declare("hard_limit_n", 45.0, "release a motor above this tension (N)", read_only=False,
                floating_point_range=_range(0.0, 60.0))
        declare("weight.mass_g", 5.0, "mass hung by ~/hang_weight (g; the paper's set: 2, 5, "
                "7, 10, 12, 15 g)", read_only=False, floating_point_range=_range(0.0, 200.0))
        declare("weight.direction_rad", -math.pi / 2, "direction of the weight's pull in "
                "tdcr_base (rad; -pi/2 = -y0)", read_only=False,
                floating_point_range=_range(-math.pi, math.pi))
        declare("frame_id", "tdcr_base", "frame of the shape and the tip")
        declare("diagnostics_period_s", 1.0, "period of /diagnostics (s, wall)",
                floating_point_range=_range(0.05, 60.0))

    # ------------------------------------------------------------------ inputs
    def _on_command(self, msg: Float64MultiArray) -> None:
        data = list(msg.data)
        if len(data) != 2 or not all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in data):
            self._stats["rejected_commands"] += 1
            self.get_logger().warn(f"motor_commands rejected (need 2 finite duties in [-1, 1]):"
                                   f" {data}", throttle_duration_sec=2.0)
            return
        self._command = (float(data[0]), float(data[1]))
        self._command_time_s = self.sim_time_s

    def _on_tip_force(self, msg: WrenchStamped) -> None:
        frame = msg.header.frame_id
        f = msg.wrench.force
        if frame not in ("", self.frame_id) or not (math.isfinite(f.x) and math.isfinite(f.y)):
            self.get_logger().warn(f"tip_force rejected: frame {frame!r} (need "
                                   f"{self.frame_id!r}) or not finite", throttle_duration_sec=2.0)
            return
        self._topic_force = TipForce.from_vector(f.x, f.y)
        self._apply_tip_force()

    def _on_hang_weight(self, request, response):
        self._weight_on = bool(request.data)
        self._apply_tip_force()
        mass = self.get_parameter("weight.mass_g").value
        response.success = True
        response.message = (f"{mass:g} g hung" if self._weight_on else "weight removed")
        return response

    def _apply_tip_force(self) -> None:
        fx, fy = self._topic_force.vector
        if self._weight_on:
            w = weight_force(self.get_parameter("weight.mass_g").value * 1e-3,
                             self.get_parameter("weight.direction_rad").value)
            wx, wy = w.vector
            fx, fy = fx + wx, fy + wy
        self.plant.set_tip_force(TipForce.from_vector(fx, fy) if (fx or fy) else NO_FORCE)

    # ------------------------------------------------------------------ loop
    def _stamp(self) -> Time:
        if self.publish_clock:
            return conv.stamp_from_seconds(self.sim_time_s)
        return self.get_clock().now().to_msg()

    def _tick(self) -> None:
        duty = self._command
        if self.sim_time_s - self._command_time_s > self.get_parameter("command_timeout_s").value:
            if duty != (0.0, 0.0) and self._released_reason != "command timeout":
                self._stats["releases_timeout"] += 1
            duty, self._released_reason = (0.0, 0.0), "command timeout"
        limit = self.get_parameter("hard_limit_n").value
        over = [float(t) > limit for t in self.plant.filtered_n]
        if any(over):
            self._stats["releases_limit"] += 1
            duty = tuple(0.0 if o else d for o, d in zip(over, duty, strict=True))
            self.get_logger().error(f"tension above the hard limit {limit:g} N: release",
                                    throttle_duration_sec=1.0)
        self.plant.set_duty(*duty)
        self.plant.step(self.tick_s)
        self.sim_time_s += self.tick_s
        self._ticks += 1
        if self._pub_clock is not None:
            self._pub_clock.publish(Clock(clock=conv.stamp_from_seconds(self.sim_time_s)))
        stamp = self._stamp()
        try:
            self._pub_tensions.publish(conv.joint_state_from_tensions(*self.plant.measure(),
                                                                      stamp))
        except ValueError as exc:  # never a NaN reading on the topic
            self.get_logger().error(f"reading not published: {exc}", throttle_duration_sec=1.0)
        if self._ticks % self.shape_every == 0:
            cfg = self.plant.configuration
            if cfg is not None and cfg.converged:
                header = Header(stamp=stamp, frame_id=self.frame_id)
                self._pub_path.publish(conv.path_from_result(cfg, header))
                self._pub_tip.publish(conv.tip_pose_stamped(cfg, header))

    def _diagnose(self) -> None:
        wall = time.monotonic() - self._wall_start
        factor = (self.sim_time_s - self._sim_start) / wall if wall > 0 else 0.0
        values = {"simulated time (s)": f"{self.sim_time_s - self._sim_start:.3f}",
                  "real-time factor": f"{factor:.3f}", "time scale": f"{self.time_scale:g}",
                  "statics failures": self.plant.paths.failures,
                  "tensions (N)": ", ".join(f"{t:.3f}" for t in self.plant.tensions_n),
                  "weight hung": self._weight_on, **self._stats}
        self._pub_diag.publish(diagnostics(self, "simulator", "tdcr_simulator",
                                           DiagnosticStatus.OK, "simulating", values,
                                           self._stamp()))


def main(args=None) -> None:
    spin_node(SimulatorNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()
