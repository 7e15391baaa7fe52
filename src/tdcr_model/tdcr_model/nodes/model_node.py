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

import functools
import math
import time
import traceback

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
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
from ..design import RobotDesign
from ..ros_params import DESIGN_PREFIX, declare_design_parameters, design_from_node
from ..stability import stability
from ..statics import TipForce, forward_statics, inverse_statics
from ..stiffness import MODES, tip_stiffness, tip_stiffness_at
from .diagnostics import DIAGNOSTICS_TOPIC, diagnostics
from .runner import spin_node

#: Backbone samples per subsegment of an answer when the request says 0.
DEFAULT_SAMPLES = 20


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
        self.design = design_from_node(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.frame_id = self.get_parameter("frame_id").value

        self._service_group = MutuallyExclusiveCallbackGroup()
        self._prediction_group = MutuallyExclusiveCallbackGroup()
        for srv_type, name, handler in ((ForwardStatics, "forward_statics", self._forward),
                                        (InverseStatics, "inverse_statics", self._inverse),
                                        (Stability, "stability", self._stability),
                                        (TipStiffness, "tip_stiffness", self._stiffness)):
            self.create_service(srv_type, f"~/{name}", functools.partial(self._serve, handler),
                                callback_group=self._service_group)

        reliable = QoSProfile(depth=10)
        self._pub_path = self.create_publisher(Path, "predicted_shape", reliable)
        self._pub_tip = self.create_publisher(PoseStamped, "predicted_tip", reliable)
        self._pub_margin = self.create_publisher(StabilityMargin, "stability_margin", reliable)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, reliable)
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
        # the model node applies a design change live (the services' and predictions' design)
        declare_design_parameters(self, read_only=False)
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

    def _on_set_parameters(self, params) -> SetParametersResult:
        overrides = {p.name[len(DESIGN_PREFIX):]: p.value for p in params
                     if p.name.startswith(DESIGN_PREFIX)}
        for p in params:
            if p.name == "friction" and p.value not in ("pulling", "releasing"):
                return SetParametersResult(successful=False,
                                           reason="friction must be 'pulling' or 'releasing'")
        if overrides:
            try:
                new = design_from_node(self, overrides)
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
    def _serve(self, handler, req, response):
        """A service callback: ``handler(req, response)``; a request never raises (a bad one
        answers ``success = false`` naming the field) and the node keeps serving."""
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

    def _request_common(self, req):
        """The design, tip force and friction sign of a request (RequestError naming a bad
        field)."""
        return (self._request_design(req), conv.tip_force_from_vector(req.tip_force),
                _friction(req.friction))

    def _forward(self, req, response):
        design, tip, friction = self._request_common(req)
        t1 = _tension("tension_1", req.tension_1)
        t2 = _tension("tension_2", req.tension_2)
        samples = int(req.samples_per_segment) or DEFAULT_SAMPLES
        x0 = _shooting_vector("warm_start", req.warm_start, design)
        r = self._solve_forward(design, t1, t2, tip, friction, samples, x0)
        response.solve_time_s = r.wall_time_s
        if _not_converged(response, "forward statics", r):
            return
        self._answer_configuration(response, design, r, req.evaluate_stability)
        response.success = True
        response.message = r.message

    def _inverse(self, req, response):
        design, tip, friction = self._request_common(req)
        theta = _finite("tip_angle", req.tip_angle)
        total = _tension("total_tension", req.total_tension)
        samples = int(req.samples_per_segment) or DEFAULT_SAMPLES
        r = inverse_statics(design, theta, total, tip, y0=self._warm_inverse(design),
                            friction_sign=friction, samples_per_segment=samples)
        if not r.converged:
            r = inverse_statics(design, theta, total, tip, friction_sign=friction,
                                samples_per_segment=samples)
        response.solve_time_s = r.wall_time_s
        response.feasible = bool(r.feasible)
        if _not_converged(response, "inverse statics", r):
            return
        self._service_warm["inverse"] = r
        response.tension_1, response.tension_2 = float(r.t1), float(r.t2)
        self._answer_configuration(response, design, r.configuration, req.evaluate_stability)
        response.success = bool(r.success)
        response.message = r.message

    def _answer_configuration(self, response, design, result, evaluate_stability) -> None:
        """The response's ``configuration`` from a converged result (with the stability
        criterion when asked)."""
        stable = stability(design, result).stable if evaluate_stability else None
        response.configuration = conv.configuration_to_msg(
            result, self.get_clock().now().to_msg(), self.frame_id, stable)

    def _warm_inverse(self, design):
        prev = self._service_warm.get("inverse")
        return prev if prev is not None and prev.configuration.design == design else None

    def _stability(self, req, response):
        design, tip, friction = self._request_common(req)
        t1 = _tension("tension_1", req.tension_1)
        t2 = _tension("tension_2", req.tension_2)
        x = _shooting_vector("shooting_state", req.shooting_state, design)
        if x is not None:
            signs = (1.0, 1.0) if (friction == "pulling") == (t1 >= t2) else (-1.0, -1.0)
            st = stability(design, x=x, t1=t1, t2=t2, tip_force=tip, friction_sign=signs)
        else:
            r = self._solve_forward(design, t1, t2, tip, friction)
            if _not_converged(response, "forward statics", r):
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
            if _not_converged(response, "forward statics", r):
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
        failures = s["prediction_failures"] + s["request_failures"]
        level = DiagnosticStatus.OK if s["prediction_failures"] == 0 else DiagnosticStatus.WARN
        values = {"solve rate (Hz)": f"{rate:.2f}", "predictions": s["predictions"],
                  "prediction failures": s["prediction_failures"],
                  "requests": s["requests"], "request failures": s["request_failures"],
                  "rejected measurements": s["rejected_measurements"],
                  "last residual (N)": f"{s['last_residual']:.3e}",
                  "last solve (ms)": f"{s['last_solve_ms']:.3f}",
                  "critical tension T_BP (N)": f"{self.design.critical_tension_n:.4f}"}
        self._pub_diag.publish(diagnostics(
            self, "model", "tdcr_model", level,
            "ok" if failures == 0 else f"{failures} failed solves", values))


def _shooting_vector(name: str, values, design: RobotDesign) -> np.ndarray | None:
    """A request's shooting vector (warm start, state): None when empty, else 3 n finite
    values (RequestError naming the field otherwise)."""
    if not len(values):
        return None
    x = np.asarray(values, dtype=float)
    if x.shape != (3 * design.num_disks,) or not np.all(np.isfinite(x)):
        raise RequestError(f"{name} must hold {3 * design.num_disks} finite values, got "
                           f"{x.shape[0]}")
    return x


def _not_converged(response, what: str, result) -> bool:
    """Answer ``success = false`` when ``result`` did not converge (True then)."""
    if result.converged:
        return False
    response.success = False
    response.message = f"{what} did not converge: {result.message}"
    return True


def _bounded(v: float) -> float:
    """A finite float for a message (inf -> the largest float, keeping its sign)."""
    if math.isfinite(v):
        return float(v)
    return math.copysign(np.finfo(float).max, v) if not math.isnan(v) else 0.0


def _tensions_from_joint_state(msg: JointState) -> tuple[float, float]:
    """(T1, T2) in N of a measurement for the model: finite (ValueError naming the tendon
    otherwise), small negative readings (sensor noise around zero) clamped to 0."""
    values = conv.tensions_from_joint_state(msg)
    for n, v in zip(conv.TENDON_NAMES, values, strict=True):
        if not math.isfinite(v):
            raise ValueError(f"effort of {n} is not finite: {v!r}")
    return tuple(max(0.0, v) for v in values)


def main(args=None) -> None:
    spin_node(ModelNode, args)


if __name__ == "__main__":  # pragma: no cover
    main()
