"""The tension controller node: PI tension control of both tendons between setpoints and the
driver.

Node ``tension_controller`` in namespace ``/tdcr`` (all names remappable):

* subscribes ``tension_setpoints`` (sensor_msgs/JointState, ``effort`` in N for ``tendon_1``,
  ``tendon_2`` by name, or by order without names; reliable) and ``tendon_tensions`` (the
  driver's or the simulator's, sensor-data QoS);
* publishes ``motor_commands`` (std_msgs/Float64MultiArray ``[duty_1, duty_2]``, positive pulls)
  at ``control_rate_hz`` (default 20 Hz; 100-200 Hz work), on the node's clock (ROS time, so
  ``use_sim_time`` with the simulator's /clock runs it faster than real time);
* ``loop_trigger``: ``measurement`` (default) runs each control period's update in the
  callback of the measurement that completes the period (a period is due once
  ``1/control_rate_hz`` minus half the measurement interval has passed), so a new reading
  reaches the motors within one callback instead of up to a period later; a watchdog timer
  (4x the control rate, at most 200 Hz, at least the control rate) runs the update from the
  latest reading when the reading due to complete a period is late by more than half a
  measurement interval (a period is not missed because one reading is; missing readings
  trigger the stale release). It needs
  measurements at least at the control rate (the driver and simulator publish 100 Hz; set
  their rate to 200 Hz for a 200 Hz loop). ``timer``: the update runs on the timer only.
* publishes ``~/state`` (std_msgs/Float64MultiArray, layout below) every period and
  ``/diagnostics`` (mode, rejections with the last reason, loop period);
* services ``~/enable`` (std_srvs/SetBool) and ``~/emergency_stop`` (std_srvs/Trigger).

Control law: :class:`~tdcr_driver.pi_controller.TensionPairPI`, the PI law on the common and
differential tension errors with gains ``gains.kp``/``gains.ki`` (common mode) and
``gains.kp_differential``/``gains.ki_differential`` (the robot-bending mode, ~30x more compliant
on the paper's robot); equal gains make it two independent per-tendon PIs.

Safety: a setpoint that is not finite, negative, above ``limits.hard_limit_n`` or whose total
exceeds ``limits.critical_margin`` x T_BP (eq. (13), of the ``design.*`` parameters) is rejected
with a logged reason (unless ``allow_beyond_critical``) and the last good one holds
(:class:`~tdcr_driver.pi_controller.SetpointValidator`); setpoints are only accepted while
RUNNING. A measurement older than max(3 periods, ``stale_timeout_min_s``) releases the motors
(duty 0) with an error until measurements return. The emergency stop releases at once and holds
until re-enabled. At start-up (and on every enable) each tendon in turn gets a slowly rising
duty until its own measured tension rises by ``wiring_check.rise_n`` and by
``wiring_check.margin_n`` more than the other tendon's (the wiring check; the tendons are
coupled through the robot, so pulling one also loads the other, a little less, until the other
motor's gear slips). Judged on the mean of the last ``WIRING_SAMPLES`` new measurements: the
other tendon rising more, a fall, or no pass up to ``wiring_check.max_duty`` is a FAULT. Then
both are brought to ``startup.pretension_n`` under PI before setpoints are accepted.

``~/state`` layout: ``layout.data_offset = 3``; ``data[0:3] = [loop_period_s, mode,
rejections]`` (mode: see :data:`MODES`); then a 2 x 6 row-major block (``layout.dim`` =
``tendon`` (2) and ``field`` (6)), per tendon ``[setpoint_n, measured_n, error_n, integrator,
feed_forward, command]`` (integrator, feed-forward and command in duty units).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import SetBool, Trigger

from tdcr_model.nodes.diagnostics import DIAGNOSTICS_TOPIC, diagnostics
from tdcr_model.nodes.runner import spin_node
from tdcr_model.ros_convert import TENDON_NAMES, tensions_from_joint_state
from tdcr_model.ros_params import declare_design_parameters, design_from_node

from ..pi_controller import PIGains, SetpointValidator, TensionPairPI, TensionPI

#: ``~/state`` mode codes.
MODES = {"disabled": 0.0, "startup": 1.0, "running": 2.0, "fault": 3.0, "emergency_stop": 4.0,
         "stale": 5.0}
STATE_FIELDS = ("setpoint_n", "measured_n", "error_n", "integrator", "feed_forward", "command")
STATE_OFFSET = 3
GAIN_PARAMS = {"gains.kp": "kp", "gains.ki": "ki", "gains.feed_forward": "feed_forward",
               "limits.duty_min": "duty_min", "limits.duty_max": "duty_max",
               "limits.duty_rate_per_s": "duty_rate_per_s",
               "gains.kp_differential": "kp_differential",
               "gains.ki_differential": "ki_differential",
               "gains.setpoint_weight": "setpoint_weight",
               "gains.setpoint_weight_differential": "setpoint_weight_differential"}
#: Feed-forward (duty/N): 0.9 / the stall tension at full duty (54 N on the rig's motors and
#: the simulator's plant); 10 % short of the full compensation, so the PI closes the rest and
#: a rig whose motors stall lower is not over-driven on a setpoint step.
FEED_FORWARD = 0.9 / 54.0
#: Pretension is reached when both errors are below this (N) ...
PRETENSION_TOLERANCE_N = 0.25
#: Highest rate (Hz) of the watchdog timer of the measurement trigger.
WATCHDOG_MAX_HZ = 200.0
#: The wiring check judges the mean of this many new measurements (noise 0.05 N -> ~0.02 N).
WIRING_SAMPLES = 5
#: ... from a baseline taken once the tensions are steady: the means over two consecutive
#: ``WIRING_STEADY_S`` halves of the last measurements differ by less than ``WIRING_STEADY_N``
#: (a drift below 0.2 N/s; after an emergency stop at 10 N a released tendon relaxes for
#: seconds, and that fall must not read as a reversed motor).
WIRING_STEADY_S = 0.5
WIRING_STEADY_N = 0.1


def _range(low, high):
    return [FloatingPointRange(from_value=float(low), to_value=float(high))]


class TensionControllerNode(Node):
    """PI tension control of both tendons with start-up check and safety (module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("tension_controller", namespace=kwargs.pop("namespace", "tdcr"),
                         **kwargs)
        self._declare_parameters()
        gp = self.get_parameter
        self.design = design_from_node(self)
        self.critical_tension_n = self.design.critical_tension_n
        self.gains = self._gains_from({})
        # per-tendon PIs for the start-up (one tendon at a time), the pair once running
        self.pis = [TensionPI(self.gains), TensionPI(self.gains)]
        self.pair = TensionPairPI(self.gains)
        self.validator = SetpointValidator(
            self.critical_tension_n, gp("limits.hard_limit_n").value,
            gp("limits.critical_margin").value, gp("allow_beyond_critical").value)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.mode = "disabled"
        self.message = "disabled"
        self.setpoint = (0.0, 0.0)
        self.command = (0.0, 0.0)
        self._measured: tuple[float, float] | None = None
        self._measured_at = None
        self._samples = 0
        self._sample_interval_s = None  # running estimate of the measurement interval
        self._trigger_on_measurement = gp("loop_trigger").value == "measurement"
        self._last_tick = None
        self.loop_period_s = math.nan
        self._startup: dict = {}

        reliable = QoSProfile(depth=10)
        self._pub_cmd = self.create_publisher(Float64MultiArray, "motor_commands", reliable)
        self._pub_state = self.create_publisher(Float64MultiArray, "~/state", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, reliable)
        self.create_subscription(JointState, "tension_setpoints", self._on_setpoint, reliable)
        self.create_subscription(JointState, "tendon_tensions", self._on_tensions,
                                 qos_profile_sensor_data)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.create_service(Trigger, "~/emergency_stop", self._on_emergency_stop)
        self._timer = self.create_timer(self._timer_period_s(gp("control_rate_hz").value),
                                        self._on_timer)
        self.create_timer(gp("diagnostics_period_s").value, self._diagnose)
        if gp("start_enabled").value:
            self._start()
        self.get_logger().info(
            f"tension controller at {gp('control_rate_hz').value:g} Hz; T_BP = "
            f"{self.critical_tension_n:.3f} N, total limit {self.validator.total_limit_n:.3f} N")

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        def declare(name, value, description, read_only=False, low=None, high=None):
            desc = ParameterDescriptor(description=description, read_only=read_only)
            if low is not None:
                desc.floating_point_range = _range(low, high)
            self.declare_parameter(name, value, desc)

        declare_design_parameters(self)  # for T_BP, eq. (13)
        declare("control_rate_hz", 20.0, "control loop rate (Hz)", low=1.0, high=1000.0)
        self.declare_parameter("loop_trigger", "measurement", ParameterDescriptor(
            description="measurement: update in the callback of the reading that completes a "
                        "period (timer as fallback); timer: update on the timer only",
            read_only=True))
        g = PIGains()
        declare("gains.kp", g.kp, "proportional gain (duty/N)", low=0.0, high=1.0)
        declare("gains.ki", g.ki, "integral gain (duty/(N s))", low=0.0, high=10.0)
        declare("gains.feed_forward", FEED_FORWARD, "feed-forward (duty/N): 0.9 / the stall "
                "tension at full duty", low=0.0, high=1.0)
        declare("gains.kp_differential", 0.2, "proportional gain of the differential mode "
                "(T1 - T2) (duty/N)", low=0.0, high=1.0)
        declare("gains.ki_differential", 0.8, "integral gain of the differential mode "
                "(duty/(N s))", low=0.0, high=10.0)
        declare("gains.setpoint_weight", 1.0, "weight of the setpoint in the common mode's "
                "proportional term (-, 1 = plain PI)", low=0.01, high=1.0)
        declare("gains.setpoint_weight_differential", 0.7, "weight of the setpoint in the "
                "differential mode's proportional term (-)", low=0.01, high=1.0)
        declare("limits.duty_min", g.duty_min, "lowest duty (-)", low=-1.0, high=0.0)
        declare("limits.duty_max", g.duty_max, "highest duty (-)", low=0.0, high=1.0)
        declare("limits.duty_rate_per_s", g.duty_rate_per_s, "duty rate limit (1/s)",
                low=0.01, high=1000.0)
        declare("limits.hard_limit_n", 45.0, "largest setpoint per tendon (N)", low=0.0,
                high=50.0)
        declare("limits.critical_margin", 0.95, "total setpoint limit as a fraction of T_BP (-)",
                low=0.05, high=1.0)
        declare("allow_beyond_critical", False, "accept totals beyond margin x T_BP")
        declare("stale_timeout_min_s", 0.1, "a measurement older than max(3 periods, this) is "
                "stale (s)", low=0.001, high=10.0)
        declare("start_enabled", True, "run the start-up (wiring check, pretension) at launch",
                read_only=True)
        declare("startup.pretension_n", 1.0, "pretension after start-up (N)", low=0.0, high=10.0)
        declare("startup.timeout_s", 10.0, "time allowed to reach the pretension (s)", low=0.1,
                high=120.0)
        declare("wiring_check.duty_rate_per_s", 0.1, "duty ramp of the wiring check (1/s)",
                low=0.001, high=10.0)
        declare("wiring_check.max_duty", 0.3, "largest duty of the wiring check (-)", low=0.0,
                high=1.0)
        declare("wiring_check.rise_n", 0.5, "tension rise that passes the wiring check (N)",
                low=0.01, high=10.0)
        declare("wiring_check.margin_n", 0.25, "the checked tendon must rise this much more "
                "than the other (N)", low=0.0, high=10.0)
        declare("diagnostics_period_s", 1.0, "period of /diagnostics (s)", read_only=True,
                low=0.05, high=60.0)

    def _gains_from(self, overrides: dict) -> PIGains:
        values = {field: self.get_parameter(name).value for name, field in GAIN_PARAMS.items()}
        values.update(overrides)
        return PIGains(**values)

    def _on_set_parameters(self, params) -> SetParametersResult:
        gain_changes = {GAIN_PARAMS[p.name]: p.value for p in params if p.name in GAIN_PARAMS}
        try:
            gains = self._gains_from(gain_changes) if gain_changes else None
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if gains is not None:
            self.gains = gains
            for pi in self.pis:
                pi.set_gains(gains)
            self.pair.set_gains(gains)
        for p in params:
            if p.name == "limits.hard_limit_n":
                self.validator.hard_limit_n = float(p.value)
            elif p.name == "limits.critical_margin":
                self.validator.margin = float(p.value)
            elif p.name == "allow_beyond_critical":
                self.validator.allow_beyond_critical = bool(p.value)
            elif p.name == "control_rate_hz":
                self._timer.cancel()
                self.destroy_timer(self._timer)
                self._timer = self.create_timer(self._timer_period_s(float(p.value)),
                                                self._on_timer)
                self._last_tick = None
        return SetParametersResult(successful=True)

    @property
    def period_s(self) -> float:
        return 1.0 / self.get_parameter("control_rate_hz").value

    # ------------------------------------------------------------------ inputs
    def _on_tensions(self, msg: JointState) -> None:
        try:
            t = tensions_from_joint_state(msg)
        except ValueError as exc:
            self.get_logger().warn(f"tendon_tensions rejected: {exc}", throttle_duration_sec=2.0)
            return
        if not all(math.isfinite(v) for v in t):
            return
        now = self.get_clock().now()
        if self._measured_at is not None:
            gap = (now - self._measured_at).nanoseconds * 1e-9
            if 0.0 < gap < 1.0:
                est = self._sample_interval_s
                self._sample_interval_s = gap if est is None else est + 0.1 * (gap - est)
        self._measured = t
        self._measured_at = now
        self._samples += 1
        if self._trigger_on_measurement and self._period_due(now):
            self._tick(now)

    def _since_tick_s(self, now) -> float:
        return math.inf if self._last_tick is None else \
            (now - self._last_tick).nanoseconds * 1e-9

    def _period_due(self, now) -> bool:
        """A control period is complete at this reading (measurement trigger)."""
        half_sample = 0.5 * min(self._sample_interval_s or 0.0, self.period_s)
        return self._since_tick_s(now) >= self.period_s - half_sample

    def _timer_period_s(self, rate_hz: float) -> float:
        """The timer: the loop itself (timer trigger) or its watchdog (measurement trigger)."""
        if not self._trigger_on_measurement:
            return 1.0 / rate_hz
        return 1.0 / max(rate_hz, min(4.0 * rate_hz, WATCHDOG_MAX_HZ))

    def _on_timer(self) -> None:
        now = self.get_clock().now()
        if not self._trigger_on_measurement:
            self._tick(now)
            return
        half_sample = 0.5 * min(self._sample_interval_s or self.period_s, self.period_s)
        if self._since_tick_s(now) >= self.period_s + half_sample:
            self._tick(now)  # the reading due is late: this period runs on the latest one

    def _on_setpoint(self, msg: JointState) -> None:
        try:
            t1, t2 = tensions_from_joint_state(msg)
        except ValueError as exc:
            self._reject(f"malformed setpoint: {exc}")
            return
        if self.mode != "running":
            self._reject(f"not running (mode {self.mode}): setpoint ({t1:g}, {t2:g}) N ignored")
            return
        res = self.validator.validate(t1, t2)
        if not res.accepted:
            self.get_logger().warn(f"setpoint rejected: {res.reason}; holding "
                                   f"{self.setpoint[0]:g}, {self.setpoint[1]:g} N")
            return
        self.setpoint = res.setpoint

    def _reject(self, reason: str) -> None:
        self.validator.rejections += 1
        self.validator.last_reason = reason
        self.get_logger().warn(f"setpoint rejected: {reason}")

    def _on_enable(self, request, response):
        if request.data:
            if self.mode in ("running", "startup"):
                response.message = f"already {self.mode}"
            else:
                self._start()
                response.message = "start-up: wiring check, then pretension"
        else:
            self._release("disabled", "disabled by ~/enable")
            response.message = "disabled: motors released"
        response.success = True
        return response

    def _on_emergency_stop(self, request, response):
        self._release("emergency_stop", "emergency stop: motors released until re-enabled")
        self.get_logger().error("emergency stop")
        response.success = True
        response.message = "motors released; call ~/enable to restart"
        return response

    # ------------------------------------------------------------------ modes
    def _release(self, mode: str, message: str) -> None:
        self.mode, self.message = mode, message
        self.setpoint = (0.0, 0.0)
        self._send((0.0, 0.0))
        for pi in self.pis:
            pi.reset(0.0)
        self.pair.reset((0.0, 0.0))

    def _start(self) -> None:
        self.mode, self.message = "startup", "wiring check of tendon_1"
        self.setpoint = (0.0, 0.0)
        self._startup = {"tendon": 0, "duty": 0.0, "baseline": None, "t": 0.0, "passed": [],
                         "window": [], "seen": self._samples}
        for pi in self.pis:
            pi.reset(0.0)
        self.pair.reset((0.0, 0.0))

    def _fault(self, message: str) -> None:
        self._release("fault", message)
        self.get_logger().error(message)

    def _send(self, duty) -> None:
        self.command = (float(duty[0]), float(duty[1]))
        self._pub_cmd.publish(Float64MultiArray(data=list(self.command)))

    # ------------------------------------------------------------------ loop
    def _tick(self, now) -> None:
        dt = self.period_s
        if self._last_tick is not None:
            measured_dt = (now - self._last_tick).nanoseconds * 1e-9
            if measured_dt > 0:
                self.loop_period_s = measured_dt
                dt = min(measured_dt, 3.0 * self.period_s)
        self._last_tick = now
        stale_after = max(3.0 * self.period_s, self.get_parameter("stale_timeout_min_s").value)
        fresh = (self._measured_at is not None
                 and (now - self._measured_at).nanoseconds * 1e-9 <= stale_after)
        if self.mode in ("startup", "running") and not fresh:
            self._release("stale", f"measurement stale (older than {stale_after * 1e3:.0f} ms):"
                                   " motors released")
            self.get_logger().error(self.message, throttle_duration_sec=1.0)
        elif self.mode == "stale" and fresh:
            self.get_logger().info("measurements back: restarting")
            self._start()
        if self.mode == "startup":
            self._startup_step(dt)
        elif self.mode == "running":
            m = self._measured
            limit = self.validator.hard_limit_n
            if max(m) > limit:
                self._fault(f"measured tension {max(m):.2f} N above the hard limit {limit:g} N")
            else:
                self._send(self.pair.update(self.setpoint, m, dt))
        else:
            self._send((0.0, 0.0))
        self._publish_state()

    def _startup_step(self, dt: float) -> None:
        st, gp = self._startup, self.get_parameter
        m = self._measured
        pretension = gp("startup.pretension_n").value
        k = st["tendon"]
        if k < 2:
            other = 1 - k
            now_s = self.get_clock().now().nanoseconds * 1e-9
            if self._samples != st["seen"]:  # judge new measurements only
                st["seen"] = self._samples
                st["window"] = [w for w in st["window"] if w[0] >= now_s - 2 * WIRING_STEADY_S]
                st["window"].append((now_s, m))
            win = st["window"]
            last = [w[1] for w in win[-WIRING_SAMPLES:]]
            mean = [sum(v[j] for v in last) / max(1, len(last)) for j in range(2)]
            if st["baseline"] is None:
                st["t"] += dt
                early = [w[1] for w in win if w[0] < now_s - WIRING_STEADY_S]
                late = [w[1] for w in win if w[0] >= now_s - WIRING_STEADY_S]
                steady = (len(win) >= 2 * WIRING_SAMPLES and len(early) >= WIRING_SAMPLES
                          and len(late) >= WIRING_SAMPLES
                          and win[0][0] <= now_s - 1.8 * WIRING_STEADY_S and all(
                              abs(sum(v[j] for v in late) / len(late)
                                  - sum(v[j] for v in early) / len(early)) < WIRING_STEADY_N
                              for j in range(2)))
                if not steady:
                    if st["t"] > gp("startup.timeout_s").value:
                        return self._fault(f"wiring check: the tensions did not settle within "
                                           f"{gp('startup.timeout_s').value:g} s (released)")
                    return self._send((0.0, 0.0) if not st["passed"] else
                                      [self.pis[0].update(pretension, m[0], dt), 0.0])
                st["baseline"], st["t"] = tuple(mean), 0.0
            rise = [mean[j] - st["baseline"][j] for j in range(2)]
            need = gp("wiring_check.rise_n").value
            margin = gp("wiring_check.margin_n").value
            max_duty = gp("wiring_check.max_duty").value
            if rise[k] >= need and rise[k] >= rise[other] + margin:
                self.get_logger().info(f"wiring check of {TENDON_NAMES[k]} passed at duty "
                                       f"{st['duty']:.3f}")
                st["passed"].append(k)
                self.pis[k].reset(st["duty"])
                st.update(tendon=k + 1, duty=0.0, baseline=None, t=0.0, window=[])
                self.message = "wiring check of tendon_2" if k == 0 else "pretension"
            elif rise[k] <= -need:
                return self._fault(f"wiring check: positive duty lowered {TENDON_NAMES[k]}'s "
                                   f"tension by {-rise[k]:.2f} N (motor polarity reversed?)")
            elif k == 0 and rise[other] >= need and rise[other] >= rise[k] + margin:
                return self._fault(f"wiring check: duty on motor 1 raised {TENDON_NAMES[other]}"
                                   f" instead of {TENDON_NAMES[k]} (motors crossed?)")
            elif st["duty"] >= max_duty:
                st["t"] += dt
                if st["t"] > 1.0:
                    return self._fault(f"wiring check: {TENDON_NAMES[k]} did not rise by "
                                       f"{need:g} N up to duty {max_duty:g} (not connected?)")
            else:
                st["duty"] = min(st["duty"] + gp("wiring_check.duty_rate_per_s").value * dt,
                                 max_duty)
            duty = [0.0, 0.0]
            if st["tendon"] == k:
                duty[k] = st["duty"]
            for j in st["passed"]:
                duty[j] = self.pis[j].update(pretension, m[j], dt)
            self._send(duty)
            return
        st["t"] += dt
        self._send([pi.update(pretension, mv, dt) for pi, mv in zip(self.pis, m, strict=True)])
        if all(abs(mv - pretension) < PRETENSION_TOLERANCE_N for mv in m):
            self.mode, self.message = "running", "running"
            self.pair.reset(self.command)  # bumpless hand-over to the pair controller
            self.setpoint = (pretension, pretension)
            self.validator.force(self.setpoint)
            self.get_logger().info(f"start-up done: pretension {pretension:g} N, running")
        elif st["t"] > gp("startup.timeout_s").value:
            self._fault(f"start-up: pretension {pretension:g} N not reached in "
                        f"{gp('startup.timeout_s').value:g} s")

    def _publish_state(self) -> None:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label="tendon", size=2, stride=12),
                          MultiArrayDimension(label="field", size=6, stride=6)]
        msg.layout.data_offset = STATE_OFFSET
        data = [self.loop_period_s if math.isfinite(self.loop_period_s) else 0.0,
                MODES[self.mode], float(self.validator.rejections)]
        m = self._measured or (0.0, 0.0)
        states = (self.pair.states if self.mode == "running"
                  else tuple(pi.state for pi in self.pis))
        for j, st in enumerate(states):
            sp = self.setpoint[j]
            data += [sp, m[j], sp - m[j], st.integrator, st.feed_forward, self.command[j]]
        msg.data = data
        self._pub_state.publish(msg)

    def _diagnose(self) -> None:
        level = {"running": DiagnosticStatus.OK, "startup": DiagnosticStatus.OK,
                 "disabled": DiagnosticStatus.WARN}.get(self.mode, DiagnosticStatus.ERROR)
        values = {"mode": self.mode, "rejected setpoints": self.validator.rejections,
                  "last rejection": self.validator.last_reason,
                  "setpoint (N)": ", ".join(f"{v:.3f}" for v in self.setpoint),
                  "command (duty)": ", ".join(f"{v:.3f}" for v in self.command),
                  "loop period (s)": f"{self.loop_period_s:.4f}",
                  "critical tension T_BP (N)": f"{self.critical_tension_n:.4f}"}
        self._pub_diag.publish(diagnostics(self, "tension control", "tdcr_tension_controller",
                                           level, self.message, values))


def main(args=None) -> None:
    spin_node(TensionControllerNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()
