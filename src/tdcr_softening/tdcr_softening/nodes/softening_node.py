"""The softening node: a commanded tip angle and stiffness (or total tension) -> tension setpoints.

Default graph names (node ``softening`` in ``/tdcr``; all remappable):

* input ``softening_command`` (tdcr_msgs_py/SofteningCommand) and service
  ``softening/set_command`` (tdcr_msgs_py/SetSofteningCommand, answers whether the command is
  feasible and with which setpoints);
* output ``tension_setpoints`` (sensor_msgs/JointState, names ``tendon_1``, ``tendon_2``,
  ``effort`` in N; reliable) at ``publish_rate_hz`` while a command is active, ramped at
  ``ramp_rate_n_per_s`` per tendon through inverse-statics equilibria;
* ``softening/state`` (tdcr_msgs_py/SofteningState) and ``/diagnostics``.

The statics core runs in process (the K(T_d) curve at each theta_d is computed once and cached);
a rejected command leaves the last good one in force. Frames and signs: README.
"""

from __future__ import annotations

import traceback

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from tdcr_model.design import PRESETS, RobotDesign
from tdcr_model.nodes.runner import spin_node
from tdcr_model.stability import euler_critical_tension
from tdcr_model.stiffness import MODES
from tdcr_msgs_py.msg import SofteningCommand as SofteningCommandMsg
from tdcr_msgs_py.msg import SofteningState
from tdcr_msgs_py.srv import SetSofteningCommand

from ..planner import SetpointRamp, SofteningCommand, SofteningPlan, plan, stiffness_curve

DESIGN_FIELDS = ("length_m", "num_disks", "hole_distance_m", "youngs_modulus_pa",
                 "second_moment_m4", "friction_coefficient")
DESIGN_UNITS = {"length_m": "m", "num_disks": "-", "hole_distance_m": "m",
                "youngs_modulus_pa": "Pa", "second_moment_m4": "m^4",
                "friction_coefficient": "-"}


def command_from_msg(msg: SofteningCommandMsg) -> SofteningCommand:
    """The core's command from the message (ValueError naming the bad field)."""
    if msg.mode == SofteningCommandMsg.MODE_STIFFNESS:
        return SofteningCommand(theta_d=msg.tip_angle, stiffness=msg.stiffness,
                                direction_rad=msg.stiffness_direction)
    if msg.mode == SofteningCommandMsg.MODE_TOTAL_TENSION:
        return SofteningCommand(theta_d=msg.tip_angle, total_tension=msg.total_tension,
                                direction_rad=msg.stiffness_direction)
    raise ValueError(f"mode must be MODE_STIFFNESS (0) or MODE_TOTAL_TENSION (1), got "
                     f"{msg.mode}")


class SofteningNode(Node):
    def __init__(self, **kwargs):
        super().__init__("softening", namespace=kwargs.pop("namespace", "tdcr"), **kwargs)
        d = PRESETS["paper-2disk"]
        for name in DESIGN_FIELDS:
            if name == "num_disks":
                self.declare_parameter(f"design.{name}", int(d.num_disks), ParameterDescriptor(
                    description="number of spacer disks n (-)", read_only=True,
                    integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]))
            else:
                self.declare_parameter(f"design.{name}", float(getattr(d, name)),
                                       ParameterDescriptor(description=f"robot design: {name} "
                                                           f"({DESIGN_UNITS[name]})",
                                                           read_only=True))
        self.declare_parameter("critical_margin", 0.95, ParameterDescriptor(
            description="T_d <= critical_margin * T_BP (the controller's guard uses the same "
                        "value) (-)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=1.0)]))
        self.declare_parameter("allow_beyond_critical", False, ParameterDescriptor(
            description="allow T_d up to 1.5 T_BP (the stability criterion still applies)",
            read_only=True))
        self.declare_parameter("stiffness_mode", "fixed-tensions", ParameterDescriptor(
            description="fixed-tensions (what a tension-controlled rig shows) or held-angle",
            read_only=True))
        self.declare_parameter("ramp_rate_n_per_s", 5.0, ParameterDescriptor(
            description="per-tendon rate limit of the setpoints (N/s)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=1000.0)]))
        self.declare_parameter("publish_rate_hz", 20.0, ParameterDescriptor(
            description="rate of tension_setpoints (Hz)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=500.0)]))
        self.declare_parameter("friction", "pulling", ParameterDescriptor(
            description="friction sign: pulling or releasing", read_only=True))
        values = {n: self.get_parameter(f"design.{n}").value for n in DESIGN_FIELDS}
        self.design = RobotDesign(**values)
        self.mode = self.get_parameter("stiffness_mode").value
        if self.mode not in MODES:
            raise ValueError(f"stiffness_mode must be one of {', '.join(MODES)}")
        margin = self.get_parameter("critical_margin").value
        if self.get_parameter("allow_beyond_critical").value:
            margin = 1.5
        self.margin = margin
        self.friction = self.get_parameter("friction").value

        self._curves: dict[float, object] = {}
        self.active: SofteningPlan | None = None
        self.ramp: SetpointRamp | None = None
        self.setpoint: tuple[float, float] | None = None
        self.message = "no command yet"
        self.rejections = 0
        self._last_theta = None

        reliable = QoSProfile(depth=10)
        self._pub_sp = self.create_publisher(JointState, "tension_setpoints", reliable)
        self._pub_state = self.create_publisher(SofteningState, "~/state", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable)
        self.create_subscription(SofteningCommandMsg, "softening_command", self._on_command,
                                 reliable)
        self.create_service(SetSofteningCommand, "~/set_command", self._on_set_command)
        self._period = 1.0 / self.get_parameter("publish_rate_hz").value
        self._last_tick = None
        self.create_timer(self._period, self._tick)
        self.create_timer(1.0, self._diagnose)
        self.get_logger().info(f"softening ready: T_BP = {euler_critical_tension(self.design):.3f}"
                               f" N, limit {self.margin:.2f} T_BP, mode {self.mode}")

    # ------------------------------------------------------------------ commands
    def _curve(self, theta_d: float):
        key = round(theta_d, 12)
        if key not in self._curves:
            self._curves[key] = stiffness_curve(self.design, theta_d, margin=self.margin,
                                                mode=self.mode, friction_sign=self.friction)
        return self._curves[key]

    def apply(self, msg: SofteningCommandMsg) -> SofteningPlan | str:
        """Validate and plan a command; on success start the ramp. Returns the plan or the
        reason of the rejection (the last good command stays in force)."""
        try:
            cmd = command_from_msg(msg)
            p = plan(self._curve(cmd.theta_d), cmd)
        except ValueError as exc:
            return self._reject(str(exc))
        except Exception as exc:  # the node keeps serving
            self.get_logger().error(f"planning failed: {exc}\n{traceback.format_exc()}")
            return self._reject(f"internal error: {exc}")
        if not p.ok:
            return self._reject(p.message)
        if self.setpoint is None or self.active is None:
            start_theta, start_total = 0.0, 0.0
            start = (0.0, 0.0)
        else:
            start_theta, start_total = self.active.command.theta_d, self.active.total_tension
            start = self.setpoint
        try:
            self.ramp = SetpointRamp(self.design, (start_theta, start_total, *start), p,
                                     self.get_parameter("ramp_rate_n_per_s").value,
                                     self.friction)
        except ValueError as exc:
            return self._reject(f"no stable ramp to the command: {exc}")
        if self.setpoint is None:
            self.setpoint = start
        self.active = p
        self.active_msg = msg
        self.message = "ok"
        self.get_logger().info(f"command: theta_d = {cmd.theta_d:.4f} rad -> T_d = "
                               f"{p.total_tension:.3f} N (T1 = {p.t1:.3f}, T2 = {p.t2:.3f} N), "
                               f"K_xx = {p.kxx:.3f}, K_yy = {p.kyy:.3f} N/m")
        return p

    def _reject(self, reason: str) -> str:
        self.rejections += 1
        self.message = reason
        self.get_logger().warn(f"command rejected: {reason}")
        return reason

    def _on_command(self, msg: SofteningCommandMsg) -> None:
        self.apply(msg)

    def _on_set_command(self, req, res):
        out = self.apply(req.command)
        if isinstance(out, str):
            res.success, res.message = False, out
        else:
            res.success, res.message = True, "ok"
            res.tension_1, res.tension_2 = float(out.t1), float(out.t2)
            res.predicted_stiffness = float(out.stiffness)
        return res

    # ------------------------------------------------------------------ output
    def _tick(self) -> None:
        now = self.get_clock().now()
        dt = self._period if self._last_tick is None else \
            max(0.0, (now - self._last_tick).nanoseconds * 1e-9)
        self._last_tick = now
        if self.ramp is not None:
            self.setpoint = self.ramp.advance(min(dt, 5 * self._period))
        if self.setpoint is not None and self.active is not None:
            msg = JointState(name=["tendon_1", "tendon_2"], effort=list(self.setpoint))
            msg.header.stamp = now.to_msg()
            self._pub_sp.publish(msg)
        self._publish_state(now)

    def _publish_state(self, now) -> None:
        st = SofteningState()
        st.header.stamp = now.to_msg()
        st.message = self.message
        if self.active is not None:
            p = self.active
            st.command = self.active_msg
            st.active = True
            st.tension_1, st.tension_2 = self.setpoint
            st.total_tension = float(p.total_tension)
            st.predicted_stiffness = float(p.stiffness)
            # K_xx, K_yy of the commanded configuration (1/C_xx, 1/C_yy of the compliance the
            # planner computed in the node's stiffness mode)
            st.predicted_stiffness_xx = float(p.kxx)
            st.predicted_stiffness_yy = float(p.kyy)
            st.stability_margin = float(p.stability_margin)
        self._pub_state.publish(st)

    def _diagnose(self) -> None:
        status = DiagnosticStatus(name=f"{self.get_fully_qualified_name()}: softening",
                                  hardware_id="tdcr_softening")
        status.level = DiagnosticStatus.OK
        status.message = self.message
        values = {"rejected commands": self.rejections,
                  "active": self.active is not None,
                  "ramping": self.ramp is not None and not self.ramp.done}
        if self.active is not None:
            values.update({"T_d (N)": f"{self.active.total_tension:.4f}",
                           "K_xx (N/m)": f"{self.active.kxx:.4f}",
                           "K_yy (N/m)": f"{self.active.kyy:.4f}",
                           "margin (N)": f"{self.active.stability_margin:.4f}"})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)


def main(args=None) -> None:
    spin_node(SofteningNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()

