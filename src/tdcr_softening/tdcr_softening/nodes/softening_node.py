"""The softening node: a commanded tip angle and stiffness (or total tension) -> tension setpoints.

Default graph names (node ``softening`` in ``/tdcr``; all remappable):

* input ``softening_command`` (tdcr_msgs_py/SofteningCommand) and service
  ``softening/set_command`` (tdcr_msgs_py/SetSofteningCommand, answers whether the command is
  feasible and with which setpoints);
* output ``tension_setpoints`` (sensor_msgs/JointState, names ``tendon_1``, ``tendon_2``,
  ``effort`` in N; reliable) at ``publish_rate_hz`` while a command is active, ramped at
  ``ramp_rate_n_per_s`` per tendon through inverse-statics equilibria;
* ``softening/state`` (tdcr_msgs_py/SofteningState) and ``/diagnostics``.

The statics core runs in process (the K(T_d) curve at each theta_d is computed once per
stability limit and cached); a rejected command leaves the last good one in force. Frames and
signs: README.

One stability limit (issue 7): T_d <= ``limits.critical_margin`` x T_BP, the value the tension
controller's guard uses. The node follows the controller named by ``controller_node`` (default
``tension_controller`` in this node's namespace): its live ``limits.critical_margin`` and
``allow_beyond_critical`` from ``/parameter_events``, and once at start from a non-blocking
``get_parameters`` (AsyncParameterClient, retried until answered). Until the controller has
answered (or with ``controller_node`` empty) the node's own parameters apply; the state's
``limit_source`` and the diagnostics say which. Beyond T_BP only when ``allow_beyond_critical``
is set for both. When a new limit puts the active command beyond it, the node re-plans it to
the largest T_d the limit allows (same theta_d; the ramp starts from the current setpoints and
never rises above the larger of the current T_d and the new limit) and says so in the state
message and the log; when theta_d is not reachable within the new limit at all, it holds the
current setpoints.
"""

from __future__ import annotations

import traceback

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterEvent
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, qos_profile_parameter_events
from sensor_msgs.msg import JointState

from tdcr_model.nodes.diagnostics import DIAGNOSTICS_TOPIC, diagnostics
from tdcr_model.nodes.runner import spin_node
from tdcr_model.ros_convert import joint_state_from_tensions
from tdcr_model.ros_params import declare_design_parameters, design_from_node
from tdcr_model.stiffness import MODES
from tdcr_msgs_py.msg import SofteningCommand as SofteningCommandMsg
from tdcr_msgs_py.msg import SofteningState
from tdcr_msgs_py.srv import SetSofteningCommand

from ..planner import (
    SetpointRamp,
    SofteningCommand,
    SofteningPlan,
    StabilityLimit,
    plan,
    plan_within_limit,
    shared_limit,
    stiffness_curve,
)

#: the controller's parameters that make the shared stability limit (same names here)
LIMIT_PARAMETERS = ("limits.critical_margin", "allow_beyond_critical")
#: period of the start-up query of the controller's limit until it answers (s)
LIMIT_QUERY_PERIOD_S = 0.5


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
        declare_design_parameters(self)
        self.declare_parameter("limits.critical_margin", 0.95, ParameterDescriptor(
            description="T_d <= critical_margin * T_BP while the controller's own value is not "
                        "known (standalone); the shared config/stability_limit.yaml sets it for "
                        "both nodes (-)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=1.0)]))
        self.declare_parameter("allow_beyond_critical", False, ParameterDescriptor(
            description="allow T_d up to 1.5 T_BP (the stability criterion still applies); "
                        "with a controller only if it allows it too", read_only=True))
        self.declare_parameter("controller_node", "tension_controller", ParameterDescriptor(
            description="node whose limits.critical_margin and allow_beyond_critical are "
                        "followed live (relative: in this node's namespace); empty: standalone",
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
        self.design = design_from_node(self)
        self.mode = self.get_parameter("stiffness_mode").value
        if self.mode not in MODES:
            raise ValueError(f"stiffness_mode must be one of {', '.join(MODES)}")
        self.t_bp = self.design.critical_tension_n
        self._own_limit = (self.get_parameter("limits.critical_margin").value,
                           self.get_parameter("allow_beyond_critical").value)
        self.limit: StabilityLimit = shared_limit(*self._own_limit)
        self.friction = self.get_parameter("friction").value

        self._curves: dict[float, object] = {}
        self.active: SofteningPlan | None = None
        self.ramp: SetpointRamp | None = None
        self._ramp_held = False  # a new limit left the active command unreachable: hold
        self.setpoint: tuple[float, float] | None = None
        self.message = "no command yet"
        self.rejections = 0
        self._last_theta = None

        reliable = QoSProfile(depth=10)
        self._pub_sp = self.create_publisher(JointState, "tension_setpoints", reliable)
        self._pub_state = self.create_publisher(SofteningState, "~/state", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, reliable)
        self.create_subscription(SofteningCommandMsg, "softening_command", self._on_command,
                                 reliable)
        self.create_service(SetSofteningCommand, "~/set_command", self._on_set_command)
        self._period = 1.0 / self.get_parameter("publish_rate_hz").value
        self._last_tick = None
        self.create_timer(self._period, self._tick)
        self.create_timer(1.0, self._diagnose)
        self.controller_name = self._resolve(self.get_parameter("controller_node").value)
        self._controller: dict[str, object] = {}  # the controller's known limit parameters
        if self.controller_name:
            self.create_subscription(ParameterEvent, "/parameter_events",
                                     self._on_parameter_event, qos_profile_parameter_events)
            self._param_client = AsyncParameterClient(self, self.controller_name)
            self._query_pending = False
            self._query_timer = self.create_timer(LIMIT_QUERY_PERIOD_S, self._query_controller)
        follows = (f"own parameters until {self.controller_name} answers"
                   if self.controller_name else "own parameters (standalone)")
        self.get_logger().info(f"softening ready: T_BP = {self.t_bp:.3f} N, limit "
                               f"{self.limit.factor:.2f} T_BP ({follows}), mode {self.mode}")

    # ------------------------------------------------------------------ the shared limit
    def _resolve(self, name: str) -> str:
        if not name or name.startswith("/"):
            return name
        return f"{self.get_namespace().rstrip('/')}/{name}"

    @property
    def total_tension_limit_n(self) -> float:
        return self.limit.factor * self.t_bp

    def _query_controller(self) -> None:
        """Timer: ask the controller for its limit once its services are there (never waits)."""
        if "limits.critical_margin" in self._controller:
            self._query_timer.cancel()
            return
        if self._query_pending or not self._param_client.services_are_ready():
            return
        self._query_pending = True
        future = self._param_client.get_parameters(list(LIMIT_PARAMETERS))
        future.add_done_callback(self._on_controller_parameters)

    def _on_controller_parameters(self, future) -> None:
        self._query_pending = False
        try:
            values = future.result().values
        except Exception as exc:  # a failed call is retried by the timer
            self.get_logger().warn(f"get_parameters of {self.controller_name} failed: {exc}")
            return
        known = {name: parameter_value_to_python(v)
                 for name, v in zip(LIMIT_PARAMETERS, values, strict=False)}
        # an answer from the events since the query was sent is newer: keep it
        self._update_controller({k: v for k, v in known.items()
                                 if v is not None and k not in self._controller},
                                "start-up query")

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        if event.node != self.controller_name:
            return
        changes = {p.name: parameter_value_to_python(p.value)
                   for p in (*event.new_parameters, *event.changed_parameters)
                   if p.name in LIMIT_PARAMETERS}
        if changes:
            self._update_controller(changes, "parameter event")

    def _update_controller(self, changes: dict, how: str) -> None:
        self._controller.update(changes)
        margin = self._controller.get("limits.critical_margin")
        if margin is None:
            return
        allow = bool(self._controller.get("allow_beyond_critical", False))
        try:
            new = shared_limit(*self._own_limit, (float(margin), allow), self.controller_name)
        except ValueError as exc:
            self.get_logger().error(f"controller limit ignored ({how}): {exc}")
            return
        self._set_limit(new, how)

    def _set_limit(self, new: StabilityLimit, how: str) -> None:
        old, self.limit = self.limit, new
        if new.factor == old.factor:
            if new.source != old.source:
                self.get_logger().info(f"stability limit {self.total_tension_limit_n:.3f} N "
                                       f"({new.factor:.3f} T_BP) from {new.source} ({how})")
            return
        self._curves.clear()
        self.get_logger().info(f"stability limit now {self.total_tension_limit_n:.3f} N "
                               f"({new.factor:.3f} T_BP, was {old.factor:.3f}) from "
                               f"{new.source} ({how})")
        if self.active is None:
            return
        try:
            p = plan_within_limit(self._curve(self.active.command.theta_d), self.active)
        except Exception as exc:  # the node keeps serving
            p = SofteningPlan(False, f"re-check failed: {exc}", self.active.command)
        if p is self.active:
            return
        head = f"limit {self.total_tension_limit_n:.3f} N from {new.source}: "
        if p.ok:
            try:
                self._start_ramp(p)
            except ValueError as exc:
                p = SofteningPlan(False, f"{p.message}; no stable ramp to it: {exc}",
                                  p.command)
        if p.ok:
            self.active = p
            self.message = head + p.message
        else:
            self._ramp_held = True  # hold the current setpoints (the ramp keeps its position)
            self.message = head + p.message + "; holding the current setpoints"
        self.get_logger().warn(self.message)

    # ------------------------------------------------------------------ commands
    def _curve(self, theta_d: float):
        key = round(theta_d, 12)
        if key not in self._curves:
            self._curves[key] = stiffness_curve(self.design, theta_d, margin=self.limit.factor,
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
        try:
            self._start_ramp(p)
        except ValueError as exc:
            return self._reject(f"no stable ramp to the command: {exc}")
        self.active = p
        self.active_msg = msg
        self.message = "ok"
        self.get_logger().info(f"command: theta_d = {cmd.theta_d:.4f} rad -> T_d = "
                               f"{p.total_tension:.3f} N (T1 = {p.t1:.3f}, T2 = {p.t2:.3f} N), "
                               f"K_xx = {p.kxx:.3f}, K_yy = {p.kyy:.3f} N/m")
        return p

    def _start_ramp(self, p: SofteningPlan) -> None:
        """A ramp from where the setpoints are (mid-ramp: the equilibrium the last ramp has
        reached, not its target) to the plan; ValueError when there is none."""
        if self.setpoint is None or self.active is None:
            start_theta, start_total, start = 0.0, 0.0, (0.0, 0.0)
        else:
            start = self.setpoint
            if self.ramp is not None:
                start_theta, start_total = self.ramp.position
            else:
                start_theta, start_total = self.active.command.theta_d, self.active.total_tension
        self.ramp = SetpointRamp(self.design, (start_theta, start_total, *start), p,
                                 self.get_parameter("ramp_rate_n_per_s").value, self.friction)
        self._ramp_held = False
        if self.setpoint is None:
            self.setpoint = start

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
        if self.ramp is not None and not self._ramp_held:
            self.setpoint = self.ramp.advance(min(dt, 5 * self._period))
        if self.setpoint is not None and self.active is not None:
            self._pub_sp.publish(joint_state_from_tensions(*self.setpoint, now))
        self._publish_state(now)

    def _publish_state(self, now) -> None:
        st = SofteningState()
        st.header.stamp = now.to_msg()
        st.message = self.message
        st.total_tension_limit = float(self.total_tension_limit_n)
        st.limit_source = self.limit.source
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
        values = {"rejected commands": self.rejections,
                  "active": self.active is not None,
                  "ramping": (self.ramp is not None and not self.ramp.done
                              and not self._ramp_held),
                  "T_d limit (N)": f"{self.total_tension_limit_n:.4f}",
                  "limit (T_BP)": f"{self.limit.factor:.4f}",
                  "limit source": self.limit.source}
        if self.active is not None:
            values.update({"T_d (N)": f"{self.active.total_tension:.4f}",
                           "K_xx (N/m)": f"{self.active.kxx:.4f}",
                           "K_yy (N/m)": f"{self.active.kyy:.4f}",
                           "margin (N)": f"{self.active.stability_margin:.4f}"})
        self._pub_diag.publish(diagnostics(self, "softening", "tdcr_softening",
                                           DiagnosticStatus.OK, self.message, values))


def main(args=None) -> None:
    spin_node(SofteningNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()

