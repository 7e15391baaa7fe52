"""The model node: forward/inverse statics, stability and tip stiffness as ROS 2 services, and a
continuous prediction of the robot from the measured tendon tensions.

Default graph names (node ``model`` in namespace ``/tdcr``; all remappable):

* services ``~/forward_statics``, ``~/inverse_statics``, ``~/stability``, ``~/tip_stiffness``
  (tdcr_msgs_py/srv/*), i.e. ``/tdcr/model/forward_statics`` etc.;
* subscription ``tendon_tensions`` (sensor_msgs/JointState, names ``tendon_1``, ``tendon_2``,
  ``effort`` in N; sensor-data QoS);
* publications ``predicted_shape`` (nav_msgs/Path, frame ``tdcr_base``), ``predicted_tip``
  (geometry_msgs/PoseStamped) and ``stability_margin`` (tdcr_msgs_py/StabilityMargin), at most
  at ``prediction.max_rate_hz``, each solve warm-started from the previous one;
* ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): solve rate, failures, last residual.

The node is a thin shell around :mod:`tdcr_model` (the core never imports rclpy): it converts
messages, reads parameters and calls the core. A request never raises: invalid input and
non-convergence answer ``success = false`` with a message naming the reason, and the node keeps
serving. Frames and signs: README, "Frames and sign conventions".
"""

from __future__ import annotations

import math
import time
import traceback

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from tdcr_msgs_py.msg import StabilityMargin
from tdcr_msgs_py.srv import ForwardStatics, InverseStatics, Stability, TipStiffness

from .. import ros_convert as conv
from ..critical import critical_tension
from ..design import PRESETS, RobotDesign
from ..stability import stability
from ..statics import TipForce, forward_statics, inverse_statics
from ..stiffness import MODES, tip_stiffness, tip_stiffness_at
from .runner import spin_node

TENDON_NAMES = ("tendon_1", "tendon_2")
DEFAULT_DESIGN = PRESETS["paper-2disk"]
DESIGN_FIELDS = ("length_m", "num_disks", "hole_distance_m", "youngs_modulus_pa",
                 "second_moment_m4", "friction_coefficient")
DESIGN_UNITS = {"length_m": "m", "num_disks": "-", "hole_distance_m": "m",
                "youngs_modulus_pa": "Pa", "second_moment_m4": "m^4",
                "friction_coefficient": "-"}


class RequestError(ValueError):
    """A request that cannot be served as asked (answered with success = false)."""


def _friction(text: str) -> str:
    text = text or "pulling"
    if text not in ("pulling", "releasing"):
        raise RequestError(f"friction must be 'pulling' or 'releasing', got {text!r}")
    return text


def _finite(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise RequestError(f"{name} must be finite, got {value!r}")
    return float(value)


def _tension(name: str, value: float) -> float:
    value = _finite(name, value)
    if value < 0.0:
        raise RequestError(f"{name} must be >= 0 N, got {value!r}")
    return value


class ModelNode(Node):
    """Serves the TDCR model and predicts the configuration from measured tensions."""

    def __init__(self, **kwargs):
        super().__init__("model", namespace=kwargs.pop("namespace", "tdcr"), **kwargs)
        self._declare_parameters()
        self.design = self._design_from_parameters()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.frame_id = self.get_parameter("frame_id").value

        self._service_group = MutuallyExclusiveCallbackGroup()
        self._prediction_group = MutuallyExclusiveCallbackGroup()
        self.create_service(ForwardStatics, "~/forward_statics", self._on_forward,
                            callback_group=self._service_group)
        self.create_service(InverseStatics, "~/inverse_statics", self._on_inverse,
                            callback_group=self._service_group)
        self.create_service(Stability, "~/stability", self._on_stability,
                            callback_group=self._service_group)
        self.create_service(TipStiffness, "~/tip_stiffness", self._on_stiffness,
                            callback_group=self._service_group)

        reliable = QoSProfile(depth=10)
        self._pub_path = self.create_publisher(Path, "predicted_shape", reliable)
        self._pub_tip = self.create_publisher(PoseStamped, "predicted_tip", reliable)
        self._pub_margin = self.create_publisher(StabilityMargin, "stability_margin", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", reliable)
        self.create_subscription(JointState, "tendon_tensions", self._on_tensions,
                                 qos_profile_sensor_data, callback_group=self._prediction_group)
        rate = self.get_parameter("prediction.max_rate_hz").value
        self._prediction_timer = self.create_timer(1.0 / rate, self._predict,
                                                   callback_group=self._prediction_group)
        self.create_timer(self.get_parameter("diagnostics_period_s").value, self._diagnose,
                          callback_group=self._prediction_group)

        self._pending: tuple[float, float, object] | None = None
        self._service_warm: dict = {}
        self._stats = {"predictions": 0, "prediction_failures": 0, "requests": 0,
                       "request_failures": 0, "rejected_measurements": 0,
                       "last_residual": math.nan, "last_solve_ms": math.nan}
        self._rate_window: list[float] = []
        self.get_logger().info(
            f"model ready: L = {self.design.length_m} m, n = {self.design.num_disks}, "
            f"r_d = {self.design.hole_distance_m} m, T_BP = "
            f"{self.design.critical_tension_n:.3f} N")

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self) -> None:
        d = DEFAULT_DESIGN
        for name in DESIGN_FIELDS:
            unit = DESIGN_UNITS[name]
            if name == "num_disks":
                desc = ParameterDescriptor(description="number of spacer disks n (-)",
                                           integer_range=[IntegerRange(from_value=1,
                                                                       to_value=1000,
                                                                       step=1)])
                self.declare_parameter(f"design.{name}", int(d.num_disks), desc)
            else:
                desc = ParameterDescriptor(description=f"robot design: {name} ({unit})")
                self.declare_parameter(f"design.{name}", float(getattr(d, name)), desc)
        self.declare_parameter("prediction.max_rate_hz", 20.0, ParameterDescriptor(
            description="highest rate of the prediction topics (Hz)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.1, to_value=1000.0)]))
        self.declare_parameter("prediction.samples_per_segment", 20, ParameterDescriptor(
            description="backbone samples per subsegment in predicted_shape (-)",
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]))
        self.declare_parameter("prediction.evaluate_stability", True, ParameterDescriptor(
            description="run the stability criterion for each prediction (~2 ms)"))
        self.declare_parameter("friction", "pulling", ParameterDescriptor(
            description="friction sign of the tendons: pulling or releasing"))
        self.declare_parameter("frame_id", "tdcr_base", ParameterDescriptor(
            description="frame of the predicted shape and tip", read_only=True))
        self.declare_parameter("diagnostics_period_s", 1.0, ParameterDescriptor(
            description="period of /diagnostics (s)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.05, to_value=60.0)]))

    def _design_from_parameters(self, overrides: dict | None = None) -> RobotDesign:
        values = {name: self.get_parameter(f"design.{name}").value for name in DESIGN_FIELDS}
        values.update(overrides or {})
        return RobotDesign(**values)

    def _on_set_parameters(self, params) -> SetParametersResult:
        overrides = {p.name[len("design."):]: p.value for p in params
                     if p.name.startswith("design.")}
        for p in params:
            if p.name == "friction" and p.value not in ("pulling", "releasing"):
                return SetParametersResult(successful=False,
                                           reason="friction must be 'pulling' or 'releasing'")
        if overrides:
            try:
                new = self._design_from_parameters(overrides)
            except (ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            self.design = new
            self._service_warm.clear()
        return SetParametersResult(successful=True)

    def _request_design(self, req) -> RobotDesign:
        if not req.use_design:
            return self.design
        try:
            return conv.design_from_msg(req.design)
        except ValueError as exc:
            raise RequestError(f"design: {exc}") from None

    # ------------------------------------------------------------------ services
    def _serve(self, response, handler, req):
        self._stats["requests"] += 1
        try:
            handler(req, response)
        except (RequestError, ValueError) as exc:
            response.success = False
            response.message = str(exc)
        except Exception as exc:  # a service always answers; keep the node serving
            self.get_logger().error(f"request failed: {exc}\n{traceback.format_exc()}")
            response.success = False
            response.message = f"internal error: {exc}"
        if not response.success:
            self._stats["request_failures"] += 1
        return response

    def _solve_forward(self, design, t1, t2, tip=None, friction="pulling", samples=20, x0=None,
                       cache="forward"):
        """Forward statics warm-started from ``x0`` or the last result in ``cache`` (same
        design), with a cold start as the fallback; a converged result refreshes the cache."""
        tip = tip or TipForce()
        if x0 is None:
            prev = self._service_warm.get(cache)
            x0 = prev if prev is not None and prev.design == design else None
        r = forward_statics(design, t1, t2, tip, x0=x0, friction_sign=friction,
                            samples_per_segment=samples)
        if not r.converged and x0 is not None:
            r = forward_statics(design, t1, t2, tip, friction_sign=friction,
                                samples_per_segment=samples)
        if r.converged:
            self._service_warm[cache] = r
        return r

    def _on_forward(self, req, response):
        return self._serve(response, self._forward, req)

    def _forward(self, req, response):
        design = self._request_design(req)
        t1 = _tension("tension_1", req.tension_1)
        t2 = _tension("tension_2", req.tension_2)
        tip = conv.tip_force_from_vector(req.tip_force)
        friction = _friction(req.friction)
        samples = int(req.samples_per_segment) or 20
        x0 = None
        if len(req.warm_start):
            x0 = np.asarray(req.warm_start, dtype=float)
            if x0.shape != (3 * design.num_disks,) or not np.all(np.isfinite(x0)):
                raise RequestError(f"warm_start must hold {3 * design.num_disks} finite "
                                   f"values, got {x0.shape[0]}")
        r = self._solve_forward(design, t1, t2, tip, friction, samples, x0)
        response.solve_time_s = r.wall_time_s
        if not r.converged:
            response.success = False
            response.message = f"forward statics did not converge: {r.message}"
            return
        stable = stability(design, r).stable if req.evaluate_stability else None
        response.configuration = conv.configuration_to_msg(
            r, self.get_clock().now().to_msg(), self.frame_id, stable)
        response.success = True
        response.message = r.message

    def _on_inverse(self, req, response):
        return self._serve(response, self._inverse, req)

    def _inverse(self, req, response):
        design = self._request_design(req)
        theta = _finite("tip_angle", req.tip_angle)
        total = _tension("total_tension", req.total_tension)
        tip = conv.tip_force_from_vector(req.tip_force)
        friction = _friction(req.friction)
        samples = int(req.samples_per_segment) or 20
        r = inverse_statics(design, theta, total, tip, y0=self._warm_inverse(design),
                            friction_sign=friction, samples_per_segment=samples)
        if not r.converged:
            r = inverse_statics(design, theta, total, tip, friction_sign=friction,
                                samples_per_segment=samples)
        response.solve_time_s = r.wall_time_s
        response.feasible = bool(r.feasible)
        if not r.converged:
            response.success = False
            response.message = f"inverse statics did not converge: {r.message}"
            return
        self._service_warm["inverse"] = r
        response.tension_1, response.tension_2 = float(r.t1), float(r.t2)
        stable = stability(design, r.configuration).stable if req.evaluate_stability else None
        response.configuration = conv.configuration_to_msg(
            r.configuration, self.get_clock().now().to_msg(), self.frame_id, stable)
        response.success = bool(r.success)
        response.message = r.message

    def _warm_inverse(self, design):
        prev = self._service_warm.get("inverse")
        return prev if prev is not None and prev.configuration.design == design else None

    def _on_stability(self, req, response):
        return self._serve(response, self._stability, req)

    def _stability(self, req, response):
        design = self._request_design(req)
        t1 = _tension("tension_1", req.tension_1)
        t2 = _tension("tension_2", req.tension_2)
        tip = conv.tip_force_from_vector(req.tip_force)
        friction = _friction(req.friction)
        if len(req.shooting_state):
            x = np.asarray(req.shooting_state, dtype=float)
            if x.shape != (3 * design.num_disks,) or not np.all(np.isfinite(x)):
                raise RequestError(f"shooting_state must hold {3 * design.num_disks} finite "
                                   f"values, got {x.shape[0]}")
            signs = (1.0, 1.0) if (friction == "pulling") == (t1 >= t2) else (-1.0, -1.0)
            st = stability(design, x=x, t1=t1, t2=t2, tip_force=tip, friction_sign=signs)
        else:
            r = self._solve_forward(design, t1, t2, tip, friction)
            if not r.converged:
                response.success = False
                response.message = f"forward statics did not converge: {r.message}"
                return
            st = stability(design, r)
        # the critical force under the axial part of the tip force (positive = compressive)
        crit = critical_tension(design, axial_tip_force=-tip.vector[1])
        response.stable = bool(st.stable)
        response.arc_length = [float(v) for v in st.s]
        response.determinant = [float(v) for v in st.determinant]
        response.critical_tension_analytic = float(crit.analytic)
        response.critical_tension_found = bool(crit.found)
        response.critical_tension_numeric = float(crit.numeric) if crit.found else 0.0
        response.stability_margin = (float(crit.numeric) - (t1 + t2)) if crit.found \
            else -(t1 + t2)
        response.success = True
        response.message = st.message if crit.found else f"{st.message}; {crit.message}"

    def _on_stiffness(self, req, response):
        return self._serve(response, self._stiffness, req)

    def _stiffness(self, req, response):
        design = self._request_design(req)
        mode = req.mode or "fixed-tensions"
        if mode not in MODES:
            raise RequestError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        friction = _friction(req.friction)
        if req.by_command:
            theta = _finite("tip_angle", req.tip_angle)
            total = _tension("total_tension", req.total_tension)
            k = tip_stiffness_at(design, theta_d=theta, total_tension=total, mode=mode,
                                 friction_sign=friction)
        else:
            t1 = _tension("tension_1", req.tension_1)
            t2 = _tension("tension_2", req.tension_2)
            r = self._solve_forward(design, t1, t2, friction=friction)
            if not r.converged:
                response.success = False
                response.message = f"forward statics did not converge: {r.message}"
                return
            k = tip_stiffness(design, r, mode)
        if not k.ok:
            response.success = False
            response.message = k.message
            return
        if not (np.all(np.isfinite(k.compliance))):
            response.success = False
            response.message = "stiffness is not finite here (singular linearisation)"
            return
        response.kxx = _bounded(k.kxx)
        response.kyy = _bounded(k.kyy)
        response.compliance = [float(v) for v in k.compliance.ravel()]
        response.stiffness = [_bounded(v) for v in k.stiffness.ravel()]
        response.tension_1, response.tension_2 = float(k.t1), float(k.t2)
        response.success = True
        response.message = "ok" if math.isfinite(k.kyy) and math.isfinite(k.kxx) else \
            "ok (an infinite stiffness is reported as the largest float: inextensible axis)"

    # ------------------------------------------------------------------ prediction
    def _on_tensions(self, msg: JointState) -> None:
        try:
            t1, t2 = _tensions_from_joint_state(msg)
        except ValueError as exc:
            self._stats["rejected_measurements"] += 1
            self.get_logger().warn(f"tendon_tensions rejected: {exc}",
                                   throttle_duration_sec=5.0)
            return
        self._pending = (t1, t2, msg.header.stamp)

    def _predict(self) -> None:
        if self._pending is None:
            return
        t1, t2, stamp = self._pending
        self._pending = None
        design = self.design
        friction = self.get_parameter("friction").value
        samples = self.get_parameter("prediction.samples_per_segment").value
        r = self._solve_forward(design, t1, t2, friction=friction, samples=samples,
                                cache="prediction")
        self._stats["predictions"] += 1
        self._stats["last_residual"] = r.residual
        self._stats["last_solve_ms"] = r.wall_time_s * 1e3
        self._rate_window.append(time.monotonic())
        header = Header(stamp=stamp, frame_id=self.frame_id)
        t_bp = design.critical_tension_n
        if not r.converged:
            self._stats["prediction_failures"] += 1
            self._pub_margin.publish(conv.stability_margin_msg(header, t1, t2, t_bp, False,
                                                               False))
            return
        stable = stability(design, r).stable \
            if self.get_parameter("prediction.evaluate_stability").value else False
        self._pub_path.publish(conv.path_from_result(r, header))
        self._pub_tip.publish(conv.tip_pose_stamped(r, header))
        self._pub_margin.publish(conv.stability_margin_msg(header, t1, t2, t_bp, bool(stable),
                                                           True))

    def _diagnose(self) -> None:
        now = time.monotonic()
        self._rate_window = [t for t in self._rate_window if now - t <= 5.0]
        rate = len(self._rate_window) / 5.0
        s = self._stats
        status = DiagnosticStatus(name=f"{self.get_fully_qualified_name()}: model",
                                  hardware_id="tdcr_model")
        failures = s["prediction_failures"] + s["request_failures"]
        status.level = DiagnosticStatus.OK if s["prediction_failures"] == 0 else \
            DiagnosticStatus.WARN
        status.message = "ok" if failures == 0 else f"{failures} failed solves"
        values = {"solve rate (Hz)": f"{rate:.2f}", "predictions": s["predictions"],
                  "prediction failures": s["prediction_failures"],
                  "requests": s["requests"], "request failures": s["request_failures"],
                  "rejected measurements": s["rejected_measurements"],
                  "last residual (N)": f"{s['last_residual']:.3e}",
                  "last solve (ms)": f"{s['last_solve_ms']:.3f}",
                  "critical tension T_BP (N)": f"{self.design.critical_tension_n:.4f}"}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(arr)


def _bounded(v: float) -> float:
    """A finite float for a message (inf -> the largest float, keeping its sign)."""
    if math.isfinite(v):
        return float(v)
    return math.copysign(np.finfo(float).max, v) if not math.isnan(v) else 0.0


def _tensions_from_joint_state(msg: JointState) -> tuple[float, float]:
    """(T1, T2) in N from a JointState: by name (tendon_1, tendon_2) or, without names, by order.
    Small negative readings (sensor noise around zero) are clamped to 0."""
    effort = list(msg.effort)
    if msg.name:
        index = {n: k for k, n in enumerate(msg.name)}
        missing = [n for n in TENDON_NAMES if n not in index]
        if missing:
            raise ValueError(f"names must include {', '.join(TENDON_NAMES)}; missing "
                             f"{', '.join(missing)}")
        try:
            values = [effort[index[n]] for n in TENDON_NAMES]
        except IndexError:
            raise ValueError("effort has fewer entries than name") from None
    else:
        if len(effort) < 2:
            raise ValueError(f"effort needs 2 entries (N), got {len(effort)}")
        values = effort[:2]
    for n, v in zip(TENDON_NAMES, values, strict=True):
        if not math.isfinite(v):
            raise ValueError(f"effort of {n} is not finite: {v!r}")
    return tuple(max(0.0, float(v)) for v in values)


def main(args=None) -> None:
    spin_node(ModelNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()
