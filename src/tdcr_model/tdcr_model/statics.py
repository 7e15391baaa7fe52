"""Forward and inverse statics of a planar TDCR by shooting, eqs. (1)-(8).

Frames and signs: see :mod:`tdcr_model.design`. The shooting residual and its exact
Jacobian live in :mod:`tdcr_model.shooting`, the Newton solver and the load ramp in
:mod:`tdcr_model.newton`; this module adds the cold-start ramps of the statics, result objects,
and the public problem interface that continuation builds on (:func:`forward_residual`,
:func:`inverse_residual`).

Forward statics (eq. (6)): given the tendon tensions T1, T2 >= 0 (N, applied at the base) and the
tip force, find ``x = [u(s_i^+), n_x(s_i^+), n_y(s_i^+)]_{i=0..n-1}`` with ``g_F(x) = 0``.

Inverse statics (eqs. (7)-(8)): given theta_d and T_d, find ``y = [x, T1, T2]`` with
``g_F = 0``, ``theta(L) = theta_d`` and ``T1 + T2 = T_d``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .design import RobotDesign
from .newton import NewtonOutcome, load_ramp, newton
from .rod import flow, flow_samples, steps_for
from .shooting import N_PARAMS, PARAMS, ensure_compiled, residual_jacobian

__all__ = [
    "PARAMS",
    "Backbone",
    "InverseResult",
    "StaticsResult",
    "TipForce",
    "TipPose",
    "check_tension",
    "check_tip_force",
    "disk_states",
    "forward_residual",
    "forward_row_scale",
    "forward_statics",
    "friction_signs",
    "inverse_residual",
    "inverse_row_scale",
    "inverse_statics",
    "minimum_total_tension",
    "sample_backbone",
    "shooting_residual",
    "straight_state",
]

_log = logging.getLogger(__name__)

#: Residual tolerance (N, after scaling the curvature rows by EI/ell) relative to the load
#: scale max(1 N, T1 + T2 + |F_e|).
RESIDUAL_TOL = 1e-10
#: Newton iterations per solve (each ramp step counts separately).
MAX_ITERATIONS = 30
#: Wall-clock bound of one solve, ramp included (s).
TIME_LIMIT_S = 1.0
#: Tensions down to -TENSION_TOL * max(1 N, T_d) count as zero (rounding of the solve).
TENSION_TOL = 1e-9
#: A chord shorter than this fraction of the subsegment length counts as colliding holes.
HOLE_COLLISION_FRACTION = 1e-2
#: First step of the cold forward load ramp: this fraction of the subsegment's Euler load T_BP
#: (eq. (13), :attr:`RobotDesign.critical_tension_n`) per step. T_BP is the load scale on which
#: the branch from the straight rod changes character (the straight rod buckles there); a
#: quarter of it keeps the tangent predictor well inside that scale, and the ramp's step
#: control (:mod:`tdcr_model.newton`) grows the step after easy corrections.
RAMP_FIRST_STEP_PER_T_BP = 0.25
#: Smallest first step of a cold ramp (fraction of the full load), so that a load far above
#: T_BP or a large theta_d does not start with a needlessly small step.
RAMP_FIRST_STEP_MIN = 0.05
#: First step of the cold inverse ramp: about this change of theta_d per step (rad), a bend the
#: tangent predictor follows from the straight rod (the same role as RAMP_FIRST_STEP_PER_T_BP).
RAMP_FIRST_ANGLE_STEP_RAD = 0.25
#: :func:`minimum_total_tension` starts from the inverse solution at this fraction of T_BP: a
#: moderate T_d below the buckling load, reached by the cold inverse ramp.
MINIMUM_TENSION_START_PER_T_BP = 0.5


# --------------------------------------------------------------------------- value objects
@dataclass(frozen=True)
class TipForce:
    """Force applied to the tip, ``f_e = F_e [cos phi, sin phi]`` in the base frame.

    ``angle_rad = -pi/2`` pushes the tip towards the base (compressive).
    """

    magnitude_n: float = 0.0
    angle_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("magnitude_n", "angle_rad"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"tip force {name} must be a finite number, got {v!r}")

    @classmethod
    def from_vector(cls, fx: float, fy: float) -> TipForce:
        return cls(math.hypot(fx, fy), math.atan2(fy, fx))

    @classmethod
    def axial(cls, compressive_n: float) -> TipForce:
        """Force along the backbone at rest; positive = compressive (towards the base)."""
        return cls(abs(compressive_n), -math.pi / 2 if compressive_n >= 0 else math.pi / 2)

    @property
    def vector(self) -> tuple[float, float]:
        return (self.magnitude_n * math.cos(self.angle_rad),
                self.magnitude_n * math.sin(self.angle_rad))


NO_FORCE = TipForce()


@dataclass(frozen=True)
class TipPose:
    """Tip position (m) and angle theta(L) (rad) in the base frame."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class Backbone:
    """Samples along the backbone: arc length s, theta(s), position p(s), curvature u(s)."""

    s: np.ndarray
    theta: np.ndarray
    position: np.ndarray  # (N, 2)
    curvature: np.ndarray


@dataclass(frozen=True)
class Linearization:
    """Residual and derivatives at one point, returned by the problem interface.

    ``residual`` (m,), ``jacobian`` d residual / d unknowns (m, m), ``parameters`` d residual /
    d PARAMS (m, 6) for forward or (m, 6) with the tension columns replaced for inverse (see
    :func:`inverse_residual`), ``tip`` = [theta, x, y](L) and ``tip_jacobian`` (3, m) its
    derivative with respect to the unknowns, ``tip_parameters`` (3, 6).
    """

    residual: np.ndarray
    jacobian: np.ndarray
    parameters: np.ndarray
    tip: np.ndarray
    tip_jacobian: np.ndarray
    tip_parameters: np.ndarray
    segment_tensions: np.ndarray
    chord: np.ndarray
    has_jacobian: bool = True


@dataclass(frozen=True)
class StaticsResult:
    """Equilibrium from forward statics (also the configuration of an inverse solve).

    ``x`` is the shooting vector (warm start for the next solve); ``internal_forces`` (n, 2)
    the internal force n (N, base frame) per subsegment; ``segment_tensions`` (2, n) the
    tendon tensions along each subsegment after friction, eq. (4); ``residual`` the scaled
    infinity norm of g_F (N).
    """

    converged: bool
    message: str
    design: RobotDesign
    tensions: tuple[float, float]
    tip_force: TipForce
    friction_sign: tuple[float, float]
    x: np.ndarray
    tip: TipPose
    residual: float
    iterations: int
    segment_tensions: np.ndarray
    min_chord_m: float
    wall_time_s: float = 0.0
    samples_per_segment: int = field(default=20, repr=False)
    #: last linearization with derivatives (at or next to the solution): lets a warm start
    #: from this result predict the next solution to first order.
    linearization: Linearization | None = field(default=None, repr=False, compare=False)

    @property
    def internal_forces(self) -> np.ndarray:
        return self.x.reshape(-1, 3)[:, 1:].copy()

    @property
    def base_curvatures(self) -> np.ndarray:
        """u(s_i^+) at the start of each subsegment (1/m)."""
        return self.x.reshape(-1, 3)[:, 0].copy()

    @property
    def hole_collision(self) -> bool:
        """Tendon holes of consecutive disks collide or coincide (chord ~ 0)."""
        return self.min_chord_m < HOLE_COLLISION_FRACTION * self.design.segment_length_m

    @property
    def negative_tension(self) -> bool:
        tol = TENSION_TOL * max(1.0, sum(self.tensions))
        return bool(np.any(self.segment_tensions < -tol))

    @property
    def valid(self) -> bool:
        return self.converged and not self.hole_collision and not self.negative_tension

    @cached_property
    def backbone(self) -> Backbone:
        return sample_backbone(self.design, self.x, self.samples_per_segment)


@dataclass(frozen=True)
class InverseResult:
    """Inverse statics result: tensions for (theta_d, T_d) and the configuration.

    ``success`` requires convergence *and* both tensions >= 0 (``feasible``).
    """

    converged: bool
    feasible: bool
    message: str
    theta_d: float
    total_tension: float
    t1: float
    t2: float
    y: np.ndarray
    configuration: StaticsResult
    residual: float
    iterations: int
    wall_time_s: float = 0.0
    linearization: Linearization | None = field(default=None, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return self.converged and self.feasible

    @property
    def tip(self) -> TipPose:
        return self.configuration.tip


# --------------------------------------------------------------------------- input checks
def check_tension(name: str, value: float, allow_negative: bool = False) -> float:
    """``value`` as a float tension (N); ValueError naming ``name`` unless it is a finite
    number, >= 0 unless ``allow_negative``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number (N), got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite (N), got {value!r}")
    if value < 0.0 and not allow_negative:
        raise ValueError(f"{name} must be >= 0 N (a tendon can only pull), got {value!r}")
    return value


def _check_angle(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number (rad), got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite (rad), got {value!r}")
    return value


def check_tip_force(tip_force) -> TipForce:
    """``tip_force`` itself; ValueError unless it is a :class:`TipForce`."""
    if not isinstance(tip_force, TipForce):
        raise ValueError(f"tip_force must be a TipForce, got {tip_force!r}")
    return tip_force


def _check_loads(tip_force, friction_sign, bend_sign: float) -> tuple[float, float]:
    """The solvers' checks of the loads: the tip force (:func:`check_tip_force`) and the
    friction signs, resolved with the bend direction (:func:`friction_signs`), returned."""
    check_tip_force(tip_force)
    return friction_signs(friction_sign, bend_sign)


def friction_signs(friction_sign, bend_sign: float = 1.0) -> tuple[float, float]:
    """Signs of mu' in eq. (4) for tendons 1 and 2.

    Numbers are taken literally (the paper's convention, Fig. 12: mu' = +mu makes the tension
    decrease from base to tip on a robot bent towards +x0, i.e. theta < 0, where the disks'
    normal forces point towards +x_b). The strings ``'pulling'`` / ``'releasing'`` mean
    "friction opposes the tendons being pulled / released" and are resolved with the bend
    direction ``bend_sign`` (+1 for a bend towards +x0, -1 towards -x0), so that
    (T1, T2, 'pulling') and (T2, T1, 'pulling') are exact mirror images. The literal mirror of
    (T1, T2, s1, s2) is (T2, T1, -s2, -s1).
    """
    if isinstance(friction_sign, str):
        table = {"pulling": 1.0, "releasing": -1.0}
        if friction_sign not in table:
            raise ValueError(f"friction_sign must be 'pulling', 'releasing', +1 or -1, got "
                             f"{friction_sign!r}")
        v = table[friction_sign] * (1.0 if bend_sign >= 0 else -1.0)
        return v, v
    if isinstance(friction_sign, (int, float, np.floating, np.integer)):
        friction_sign = (friction_sign, friction_sign)
    try:
        s1, s2 = (float(v) for v in friction_sign)
    except (TypeError, ValueError):
        raise ValueError(f"friction_sign must be 'pulling', 'releasing', +1, -1 or a pair, "
                         f"got {friction_sign!r}") from None
    for v in (s1, s2):
        if v not in (1.0, -1.0):
            raise ValueError(f"friction_sign entries must be +1 or -1, got {friction_sign!r}")
    return s1, s2


def _check_x(design: RobotDesign, x0, size: int, name: str = "x0") -> np.ndarray:
    arr = np.asarray(x0, dtype=float).ravel()
    if arr.shape != (size,):
        raise ValueError(f"{name} must have {size} entries for n = {design.num_disks}, "
                         f"got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr.copy()


# --------------------------------------------------------------------------- problem interface
_EMPTY = np.zeros(1)


def shooting_residual(design: RobotDesign, x: np.ndarray, t1: float, t2: float, fx: float,
                      fy: float, signs: tuple[float, float], want_jac: bool,
                      rd: float | None = None, mu: float | None = None):
    """g_F of eq. (6) at ``x`` from the base pose, without input checks (the hot path).

    Returns the tuple of :func:`tdcr_model.shooting.residual_jacobian`: ``(residual (3n,),
    jacobian (3n, 3n + 6) with the parameter columns of PARAMS after the unknowns, tip
    [theta, x, y](L), its derivative (3, 3n + 6), segment_tensions (2, n), chord (2, n))``;
    the derivatives only when ``want_jac``. ``rd`` and ``mu`` replace the design's hole
    distance and friction coefficient (continuation in those parameters); ``signs`` are the
    resolved signs of mu' (:func:`friction_signs`).
    """
    n = design.num_disks
    fix = np.zeros(n)
    return residual_jacobian(
        x, 0, 0.0, 0.0, 0.0, 0.0, fix, fix, fix, fix, n, design.segment_length_m,
        design.bending_stiffness, t1, t2, fx, fy,
        design.hole_distance_m if rd is None else rd,
        design.friction_coefficient if mu is None else mu, signs[0], signs[1], want_jac)


def forward_row_scale(design: RobotDesign) -> np.ndarray:
    """Scale the curvature rows (1/m) by EI/ell so every row is a force (N)."""
    w = np.ones(3 * design.num_disks)
    w[0::3] = design.bending_stiffness / design.segment_length_m
    return w


def inverse_row_scale(design: RobotDesign) -> np.ndarray:
    """Row scale of g_I, eq. (8): that of g_F, then EI/ell for the tip-angle row (rad) and 1
    for the total-tension row (N), so every row is a force (N)."""
    return np.concatenate([forward_row_scale(design),
                           [design.bending_stiffness / design.segment_length_m, 1.0]])


def _forward_lin(design: RobotDesign, x: np.ndarray, t1: float, t2: float, fx: float,
                 fy: float, signs: tuple[float, float], jacobian: bool) -> Linearization:
    """g_F without input checks (the solvers' hot path)."""
    res, jac, tip, dtip, tens, chord = shooting_residual(design, x, t1, t2, fx, fy, signs,
                                                         jacobian)
    m = 3 * design.num_disks
    return Linearization(res, jac[:, :m], jac[:, m:], tip, dtip[:, :m], dtip[:, m:], tens, chord,
                         jacobian)


def _inverse_lin(design: RobotDesign, y: np.ndarray, theta_d: float, total_tension: float,
                 fx: float, fy: float, signs: tuple[float, float],
                 jacobian: bool) -> Linearization:
    """g_I without input checks (the solvers' hot path)."""
    n3 = 3 * design.num_disks
    x, t1, t2 = y[:n3], y[n3], y[n3 + 1]
    res, jac, tip, dtip, tens, chord = shooting_residual(design, x, t1, t2, fx, fy, signs,
                                                         jacobian)
    r = np.empty(n3 + 2)
    r[:n3] = res
    r[n3] = tip[0] - theta_d
    r[n3 + 1] = t1 + t2 - total_tension
    J = np.zeros((n3 + 2, n3 + 2))
    P = np.zeros((n3 + 2, N_PARAMS))
    if jacobian:
        J[:n3, :n3] = jac[:, :n3]
        J[:n3, n3:] = jac[:, n3:n3 + 2]
        J[n3, :n3] = dtip[0, :n3]
        J[n3 + 1, n3:] = 1.0
        P[:n3, 2:] = jac[:, n3 + 2:]
        P[n3, 0] = -1.0
        P[n3 + 1, 1] = -1.0
    dt = np.zeros((3, n3 + 2))
    dt[:, :n3] = dtip[:, :n3]
    return Linearization(r, J, P, tip, dt, np.zeros((3, N_PARAMS)), tens, chord, jacobian)


def forward_residual(design: RobotDesign, x, t1: float, t2: float,
                     tip_force: TipForce = NO_FORCE, friction_sign=1.0,
                     jacobian: bool = True) -> Linearization:
    """g_F(x; T1, T2, f_e) of eq. (6) with its exact Jacobian and parameter derivatives.

    Rows: for disk i (1-based) ``3(i-1) + [0, 1, 2]`` = [curvature (1/m), force x (N),
    force y (N)]. Parameter columns in the order of ``PARAMS``: tension_1, tension_2,
    tip_force_x, tip_force_y, hole_distance, friction (derivative w.r.t. mu itself).
    ``friction_sign`` is taken literally (strings resolve as for a bend towards +x0).
    Tensions may be negative here (continuation may cross zero); the solvers reject them.
    """
    x = _check_x(design, x, 3 * design.num_disks, "x")
    t1 = check_tension("t1", t1, allow_negative=True)
    t2 = check_tension("t2", t2, allow_negative=True)
    fx, fy = tip_force.vector
    return _forward_lin(design, x, t1, t2, fx, fy, friction_signs(friction_sign), jacobian)


def inverse_residual(design: RobotDesign, y, theta_d: float, total_tension: float,
                     tip_force: TipForce = NO_FORCE, friction_sign=1.0,
                     jacobian: bool = True) -> Linearization:
    """g_I(y; theta_d, T_d, f_e) of eq. (8), ``y = [x, T1, T2]``.

    Rows: the 3n rows of g_F, then ``theta(L) - theta_d`` (rad) and ``T1 + T2 - T_d`` (N).
    Parameter columns: [theta_d, total_tension, tip_force_x, tip_force_y, hole_distance,
    friction].
    """
    y = _check_x(design, y, 3 * design.num_disks + 2, "y")
    theta_d = _check_angle("theta_d", theta_d)
    total_tension = check_tension("total_tension", total_tension, allow_negative=True)
    fx, fy = tip_force.vector
    return _inverse_lin(design, y, theta_d, total_tension, fx, fy,
                        friction_signs(friction_sign), jacobian)


def straight_state(design: RobotDesign, total_tension: float, axial_compression: float = 0.0):
    """Exact shooting vector of the straight configuration with T1 = T2 = T_t / 2.

    Every subsegment carries the compression T_t + P (P: axial tip force, positive =
    compressive); the straight configuration has a_{j,i} . x_b = 0, so friction plays no role.
    """
    x = np.zeros(3 * design.num_disks)
    x[2::3] = -(total_tension + axial_compression)
    return x


def _predict(prev, design: RobotDesign, signs, dparams: np.ndarray, size: int) -> np.ndarray:
    """Warm start from a previous result, predicted to first order when its linearization
    applies: ``y_prev - J^-1 (dg/dp) dp`` (the tangent of the solution path)."""
    y = prev.x if isinstance(prev, StaticsResult) else prev.y
    if y.shape != (size,):
        raise ValueError(f"warm start has {y.shape[0]} entries, expected {size} for "
                         f"n = {design.num_disks}")
    cfg = prev if isinstance(prev, StaticsResult) else prev.configuration
    lin = prev.linearization
    if (cfg.design != design or cfg.friction_sign != signs or lin is None
            or not lin.has_jacobian or lin.jacobian.shape != (size, size)):
        return y.copy()
    try:
        guess = y - np.linalg.solve(lin.jacobian, lin.parameters @ dparams)
    except np.linalg.LinAlgError:
        return y.copy()
    return guess if np.all(np.isfinite(guess)) else y.copy()


def _ramp_tangent(direction: np.ndarray):
    """``tangent_at(lam, lin)`` for :func:`~tdcr_model.newton.load_ramp` along the load path
    ``p(lam) = p0 + lam direction`` (``direction`` in the order of PARAMS for g_F, with the
    tension columns read as (theta_d, T_d) for g_I): ``dy/dlam = -J^-1 (dg/dp) direction``."""
    def tangent_at(lam, lin):
        return np.linalg.solve(lin.jacobian, -lin.parameters @ direction)
    return tangent_at


# --------------------------------------------------------------------------- forward statics
def _first_ramp_step(design: RobotDesign, load: float) -> float:
    """Initial ramp fraction: about a quarter of the subsegment's Euler load per step."""
    return min(1.0, max(RAMP_FIRST_STEP_MIN,
                        RAMP_FIRST_STEP_PER_T_BP * design.critical_tension_n / max(load, 1e-12)))


def forward_statics(design: RobotDesign, t1: float, t2: float,
                    tip_force: TipForce = NO_FORCE, x0=None, friction_sign="pulling",
                    samples_per_segment: int = 20, time_limit_s: float = TIME_LIMIT_S,
                    ) -> StaticsResult:
    """Solve the forward statics, eq. (6).

    Parameters
    ----------
    design : RobotDesign
    t1, t2 : float
        Tendon tensions at the base (N), >= 0.
    tip_force : TipForce
        Force applied to the tip (base frame).
    x0 : StaticsResult or array_like, optional
        Warm start: a neighbouring result (best: its linearization predicts the new solution
        to first order) or its shooting vector ``x``. Without it the solver ramps the loads
        from the unloaded straight rod, so the result is the configuration continuous with
        the straight one.
    friction_sign : str, float or (float, float)
        ``'pulling'`` (default: friction opposes the tendons being pulled, resolved with the
        bend direction T1 >= T2 -> towards +x0), ``'releasing'``, or the literal sign of mu'
        in eq. (4) per tendon or for both (see :func:`friction_signs`); irrelevant when
        mu = 0.
    samples_per_segment : int
        Backbone samples per subsegment for :attr:`StaticsResult.backbone`.
    time_limit_s : float
        Wall-clock bound; on expiry ``converged`` is False with a message.

    Returns
    -------
    StaticsResult
        Never raises for a non-convergent case; raises ValueError for bad inputs.
    """
    ensure_compiled()
    t_start = time.perf_counter()
    t1 = check_tension("t1", t1)
    t2 = check_tension("t2", t2)
    signs = _check_loads(tip_force, friction_sign, 1.0 if t1 >= t2 else -1.0)
    if not isinstance(samples_per_segment, int) or samples_per_segment < 1:
        raise ValueError(f"samples_per_segment must be an integer >= 1, got "
                         f"{samples_per_segment!r}")
    fx, fy = tip_force.vector
    load = t1 + t2 + tip_force.magnitude_n
    scale = forward_row_scale(design)
    tol = RESIDUAL_TOL * max(1.0, load)
    deadline = t_start + time_limit_s
    n3 = 3 * design.num_disks

    def fun_at(lam: float):
        def fun(x, jac=True):
            return _forward_lin(design, x, lam * t1, lam * t2, lam * fx, lam * fy, signs, jac)
        return fun

    if isinstance(x0, StaticsResult):
        guess = _predict(x0, design, signs, np.array([t1 - x0.tensions[0], t2 - x0.tensions[1],
                                                      fx - x0.tip_force.vector[0],
                                                      fy - x0.tip_force.vector[1], 0.0, 0.0]),
                         n3)
        out = newton(fun_at(1.0), guess, scale, tol, MAX_ITERATIONS, deadline)
    elif x0 is not None:
        out = newton(fun_at(1.0), _check_x(design, x0, n3), scale, tol, MAX_ITERATIONS, deadline)
    else:
        tangent_at = _ramp_tangent(np.array([t1, t2, fx, fy, 0.0, 0.0]))
        out = load_ramp(fun_at, tangent_at, np.zeros(n3), scale, tol, deadline,
                        _first_ramp_step(design, load))
    return _forward_result(design, (t1, t2), tip_force, signs, out, samples_per_segment,
                           time.perf_counter() - t_start)


def _forward_result(design, tensions, tip_force, signs, out: NewtonOutcome,
                    samples_per_segment: int, wall: float) -> StaticsResult:
    lin = out.lin
    x = out.y[:3 * design.num_disks].copy()
    if lin is None or not np.all(np.isfinite(lin.tip)):
        tip = TipPose(math.nan, math.nan, math.nan)
        seg_t = np.full((2, design.num_disks), math.nan)
        chord = math.nan
    else:
        tip = TipPose(float(lin.tip[1]), float(lin.tip[2]), float(lin.tip[0]))
        seg_t = lin.segment_tensions.copy()
        chord = float(np.min(lin.chord))
    msg = out.message
    if out.converged and chord < HOLE_COLLISION_FRACTION * design.segment_length_m:
        msg = "converged, but tendon holes collide (chord length ~ 0)"
    return StaticsResult(
        converged=out.converged, message=msg, design=design, tensions=tensions,
        tip_force=tip_force, friction_sign=signs, x=x, tip=tip, residual=out.residual,
        iterations=out.iterations, segment_tensions=seg_t, min_chord_m=chord,
        wall_time_s=wall, samples_per_segment=samples_per_segment,
        linearization=out.jac_lin if out.converged and out.y.shape[0] == x.shape[0] else None)


def sample_backbone(design: RobotDesign, x, samples_per_segment: int = 20) -> Backbone:
    """Backbone samples of the configuration with shooting vector ``x``."""
    x = np.asarray(x, dtype=float)
    n, ell, ei = design.num_disks, design.segment_length_m, design.bending_stiffness
    th, px, py = 0.0, 0.0, 0.0
    parts = []
    for i in range(n):
        u0, nx, ny = x[3 * i:3 * i + 3]
        ns = max(steps_for(u0, nx, ny, ell, ei), samples_per_segment)
        ns = samples_per_segment * math.ceil(ns / samples_per_segment)
        z = flow_samples(th, px, py, u0, nx, ny, ell, ei, ns)
        stride = ns // samples_per_segment
        seg = z[::stride]
        parts.append(seg if i == 0 else seg[1:])
        th, px, py = z[-1, 0], z[-1, 1], z[-1, 2]
    z = np.concatenate(parts)
    s = np.linspace(0.0, design.length_m, z.shape[0])
    return Backbone(s=s, theta=z[:, 0].copy(), position=z[:, 1:3].copy(),
                    curvature=z[:, 3].copy())


def disk_states(design: RobotDesign, x: np.ndarray):
    """States at the disks of the configuration ``x``: (n, 4), row i - 1 = [theta, p_x, p_y,
    u(s_i^-)] at disk i = 1..n (base frame; u just below the disk)."""
    n, ell, ei = design.num_disks, design.segment_length_m, design.bending_stiffness
    out = np.zeros((n, 4))
    th = px = py = 0.0
    for i in range(n):
        u0, nx, ny = x[3 * i:3 * i + 3]
        z = flow(th, px, py, u0, nx, ny, ell, ei, steps_for(u0, nx, ny, ell, ei))
        out[i] = z
        th, px, py = z[0], z[1], z[2]
    return out


# --------------------------------------------------------------------------- inverse statics
def inverse_statics(design: RobotDesign, theta_d: float, total_tension: float,
                    tip_force: TipForce = NO_FORCE, y0=None, friction_sign="pulling",
                    samples_per_segment: int = 20, time_limit_s: float = TIME_LIMIT_S,
                    ) -> InverseResult:
    """Solve the inverse statics, eqs. (7)-(8): tensions reaching theta(L) = theta_d with
    T1 + T2 = T_d.

    Without ``y0`` the solver starts from the straight rod with T1 = T2 = T_d/2 and ramps
    theta_d and the tip force from 0. A converged solution that needs a negative tension is
    returned with ``feasible = False`` and a message naming the tension (``success`` False).
    """
    ensure_compiled()
    t_start = time.perf_counter()
    theta_d = _check_angle("theta_d", theta_d)
    total_tension = check_tension("total_tension", total_tension)
    signs = _check_loads(tip_force, friction_sign, 1.0 if theta_d <= 0 else -1.0)
    n3 = 3 * design.num_disks
    fx, fy = tip_force.vector
    scale = inverse_row_scale(design)
    tol = RESIDUAL_TOL * max(1.0, total_tension + tip_force.magnitude_n)
    deadline = t_start + time_limit_s

    def fun_at(lam: float):
        def fun(y, jac=True):
            return _inverse_lin(design, y, lam * theta_d, total_tension, lam * fx, lam * fy,
                                signs, jac)
        return fun

    if isinstance(y0, InverseResult):
        pf = y0.configuration.tip_force.vector
        guess = _predict(y0, design, signs,
                         np.array([theta_d - y0.theta_d, total_tension - y0.total_tension,
                                   fx - pf[0], fy - pf[1], 0.0, 0.0]), n3 + 2)
        out = newton(fun_at(1.0), guess, scale, tol, MAX_ITERATIONS, deadline)
    elif y0 is not None:
        out = newton(fun_at(1.0), _check_x(design, y0, n3 + 2, "y0"), scale, tol,
                     MAX_ITERATIONS, deadline)
    else:
        tangent_at = _ramp_tangent(np.array([theta_d, 0.0, fx, fy, 0.0, 0.0]))
        start = np.concatenate([straight_state(design, total_tension),
                                [total_tension / 2, total_tension / 2]])
        first = min(1.0, max(RAMP_FIRST_STEP_MIN,
                             RAMP_FIRST_ANGLE_STEP_RAD / max(abs(theta_d), 1e-9)))
        out = load_ramp(fun_at, tangent_at, start, scale, tol, deadline, first)
    y = out.y
    t1, t2 = float(y[n3]), float(y[n3 + 1])
    config = _forward_result(design, (t1, t2), tip_force, signs, out, samples_per_segment,
                             time.perf_counter() - t_start)
    neg_tol = TENSION_TOL * max(1.0, total_tension)
    feasible = bool(out.converged and min(t1, t2) >= -neg_tol
                    and np.min(config.segment_tensions) >= -neg_tol)
    msg = out.message
    if out.converged and not feasible:
        bad = "t1" if t1 < t2 else "t2"
        msg = (f"no feasible solution: reaching theta_d = {theta_d:.6g} rad with T_d = "
               f"{total_tension:.6g} N needs {bad} = {min(t1, t2):.6g} N < 0 "
               "(increase the total tension)")
    elif out.converged and config.hole_collision:
        msg = "converged, but tendon holes collide (chord length ~ 0)"
    return InverseResult(converged=out.converged, feasible=feasible, message=msg,
                         theta_d=theta_d, total_tension=total_tension, t1=t1, t2=t2,
                         y=y.copy(), configuration=config, residual=out.residual,
                         iterations=out.iterations, wall_time_s=time.perf_counter() - t_start,
                         linearization=out.jac_lin if out.converged else None)


def minimum_total_tension(design: RobotDesign, theta_d: float,
                          tip_force: TipForce = NO_FORCE, friction_sign="pulling",
                          time_limit_s: float = TIME_LIMIT_S) -> InverseResult:
    """Smallest T_d that reaches theta_d with both tensions >= 0.

    On the branch continuous with the straight rod the slack tendon is the one on the
    outside of the bend (tendon 2 for theta_d < 0), so the minimum is the inverse solution
    with that tension equal to 0: solved as inverse statics with the extra condition
    T_slack = 0 in place of T1 + T2 = T_d (both are linear), starting from the inverse
    solution at a moderate T_d.
    """
    t_start = time.perf_counter()
    theta_d = _check_angle("theta_d", theta_d)
    if theta_d == 0.0:
        raise ValueError("theta_d must be non-zero: the straight rod needs no tension")
    n3 = 3 * design.num_disks
    slack = n3 + 1 if theta_d < 0 else n3  # index of the slack tension in y
    t_bp = design.critical_tension_n
    start = inverse_statics(design, theta_d, MINIMUM_TENSION_START_PER_T_BP * t_bp, tip_force,
                            None, friction_sign, time_limit_s=time_limit_s)
    if not start.converged:
        return start
    signs = friction_signs(friction_sign, 1.0 if theta_d <= 0 else -1.0)
    fx, fy = tip_force.vector
    scale = inverse_row_scale(design)

    def fun(y, jac=True):
        lin = _inverse_lin(design, y, theta_d, 0.0, fx, fy, signs, jac)
        r = lin.residual.copy()
        r[-1] = y[slack]
        J = lin.jacobian.copy()
        J[-1, :] = 0.0
        J[-1, slack] = 1.0
        return Linearization(r, J, lin.parameters, lin.tip, lin.tip_jacobian,
                             lin.tip_parameters, lin.segment_tensions, lin.chord,
                             lin.has_jacobian)

    out = newton(fun, start.y, scale, RESIDUAL_TOL * max(1.0, t_bp), MAX_ITERATIONS,
                  t_start + time_limit_s)
    y = out.y
    t1, t2 = float(y[n3]), float(y[n3 + 1])
    config = _forward_result(design, (t1, t2), tip_force, signs, out, 20,
                             time.perf_counter() - t_start)
    feasible = bool(out.converged and min(t1, t2) >= -TENSION_TOL * max(1.0, t1 + t2))
    return InverseResult(converged=out.converged, feasible=feasible, message=out.message,
                         theta_d=theta_d, total_tension=t1 + t2, t1=t1, t2=t2, y=y.copy(),
                         configuration=config, residual=out.residual,
                         iterations=out.iterations, wall_time_s=time.perf_counter() - t_start)
