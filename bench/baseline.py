"""Paper-style baseline of a planar TDCR: forward / inverse statics (Sec. II.A of the paper),
the stability criterion by finite differences (Sec. II.B, eqs. (9)-(11)) and the tip stiffness
by a tiny probe force (Sec. V.A).

This is the *reference* the fast solver in ``tdcr_model`` is measured against. It is written
independently (it imports nothing from ``tdcr_model``) and deliberately does what the paper
does: each subsegment is integrated with an adaptive Runge-Kutta 4(5) scheme
(``scipy.integrate.solve_ivp``, RK45, rtol 1e-10, atol 1e-12) and the 3n boundary-condition
residual is solved with MINPACK's hybrid Powell method (``scipy.optimize.root``, ``hybr``) and its
default forward-difference Jacobian. The stability matrices D(s) are built from central
differences of the tip (and intermediate-disk) conditions, re-integrating with the same RK45
settings from each of 20 nodes per subsegment to the tip; the stiffness is F / displacement
after re-solving with |F_e| = 1e-6 N along x0 and y0. Readability over speed.

Conventions (base frame R0, SI units)
-------------------------------------
* ``y0`` along the backbone at rest (base -> tip), ``x0`` towards the holes of tendon 1.
* ``theta(s)``: angle from ``y0`` to the tangent, counterclockwise positive;
  ``y_b = [-sin theta, cos theta]``, ``x_b = [cos theta, sin theta]``.
* Rod, eqs. (1)-(2): ``theta' = u``, ``p' = y_b``, ``EI u' = n_x cos theta + n_y sin theta``,
  ``n' = 0`` between disks; ``n`` is the internal force (R0) exerted by the distal part on the
  proximal part, ``EI u`` the internal moment (z).
* Disk i = 1..n at ``s_i = i L / n``; holes ``A_{j,i} = p(s_i) + sigma_j r_d x_b(theta(s_i))``
  with ``sigma = (+1, -1)``; base holes ``(+r_d, 0)``, ``(-r_d, 0)``.
* Tendon chords ``a_{j,i} = (A_{j,i} - A_{j,i-1}) / |...|``; tensions ``T_{j,1} = T_j`` and
  eq. (4) with ``mu' = friction_sign * mu`` (+mu: tendon being pulled, -mu: released).
  Note: eq. (4) with a fixed sign is T_i - T_{i+1} = mu' N with the *signed* normal force
  ``N = (T_{i+1} a_{i+1} - T_i a_i) . x_{b,i}``, which is > 0 when the robot bends towards
  ``+x0``. It is therefore not mirror-symmetric: the mirror image of (t1, t2, mu') is
  (t2, t1, -mu'), and +mu lowers the tension distally only for bending towards ``+x0``.
* Forces on disk i, eq. (3): ``F_{j,i} = -T_{j,i} a_{j,i} + T_{j,i+1} a_{j,i+1}`` (i < n),
  ``F_{j,n} = -T_{j,n} a_{j,n}``; moments ``M_i = sum_j sigma_j r_d (x_{b,i} x F_{j,i})``.
  Tip force ``f_e = F_e [cos phi, sin phi]`` applied at ``p(L)``.
* Jumps, eq. (5): ``n(s_i^+) = n(s_i^-) - sum_j F_{j,i}``, ``u(s_i^+) = u(s_i^-) - M_i / EI``;
  tip: ``n(L^-) = sum_j F_{j,n} + f_e``, ``u(L^-) = M_n / EI``.
* Unknowns, eq. (6): ``x = [x_0, ..., x_{n-1}]``, ``x_i = [u(s_i^+), n_x(s_i^+), n_y(s_i^+)]``.
  Residual rows are in 1/m (curvature) and N (force).

Pulling tendon 1 bends the robot towards ``+x0``, i.e. ``theta(L) < 0``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import null_space
from scipy.optimize import root

__all__ = ["BaselineDesign", "BaselineResult", "InverseBaselineResult", "StabilityBaselineResult",
           "StiffnessBaselineResult", "baseline_forward", "baseline_inverse", "baseline_stability",
           "baseline_tip_stiffness", "forward_residual", "integrate_backbone", "validate_design"]

# Integration and root-finding settings of the paper-style baseline (see module docstring).
IVP_METHOD = "RK45"
IVP_RTOL = 1e-10
IVP_ATOL = 1e-12
ROOT_XTOL = 1e-12
# Number of load steps (0 -> target, warm-starting each from the previous) for a cold start.
COLD_START_RAMP_STEPS = 10
# A solution is reported as converged when the residual 2-norm (mixed 1/m and N rows) is below
# this value. hybr's own xtol test may not trigger at the noise floor of the RK45 residual
# (status "not making good progress" with a residual of ~1e-16), so its status alone is not used.
CONVERGED_RESIDUAL = 1e-9
# Tip stiffness (Sec. V.A): magnitude of the probe tip force (N).
STIFFNESS_PROBE_FORCE = 1e-6
# Stability criterion (Sec. II.B): nodes per subsegment and the central-difference step, relative
# to 1 + |x*_q| (1/m for curvatures, N for forces).
STABILITY_NODES_PER_SEGMENT = 20
FD_STEP = 1e-5

SIGMA = (1.0, -1.0)  # side of tendon j = 1, 2 (tendon 1 on +x_b)


@dataclass(frozen=True)
class BaselineResult:
    """Result of a baseline forward solve.

    Attributes
    ----------
    converged : bool
        ``residual_norm < CONVERGED_RESIDUAL`` (see ``message`` for hybr's own status).
    x : numpy.ndarray, shape (3 n,)
        Shooting unknowns ``[u(s_i^+) (1/m), n_x(s_i^+) (N), n_y(s_i^+) (N)]`` for i = 0..n-1.
    tip_x, tip_y : float
        Tip position p(L) in R0 (m).
    tip_theta : float
        Tip angle theta(L) (rad).
    residual_norm : float
        2-norm of the 3n residual at ``x``.
    nfev : int
        Residual evaluations (summed over the cold-start ramp, if any).
    wall_time_s : float
        Wall-clock time of the whole solve, ramp included (s).
    message : str
        hybr's message of the last solve.
    """

    converged: bool
    x: np.ndarray
    tip_x: float
    tip_y: float
    tip_theta: float
    residual_norm: float
    nfev: int
    wall_time_s: float
    message: str = ""


@dataclass(frozen=True)
class InverseBaselineResult(BaselineResult):
    """Result of a baseline inverse solve: as :class:`BaselineResult` plus the tensions (N).

    ``x`` holds only the 3n shooting unknowns; the residual norm covers all 3n + 2 rows.
    """

    t1: float = math.nan
    t2: float = math.nan


@dataclass(frozen=True)
class BaselineDesign:
    """Validated design of the baseline (SI): L (m), n, r_d (m), EI (N m^2), mu."""

    length: float
    n_disks: int
    r_d: float
    ei: float
    mu: float


@dataclass(frozen=True)
class _Backbone:
    """Backbone states at the disks, index i = 0..n (0 is the base)."""

    theta: np.ndarray  # theta(s_i), shape (n+1,)
    position: np.ndarray  # p(s_i), shape (n+1, 2)
    u_minus: np.ndarray  # u(s_i^-), shape (n+1,), entry 0 unused
    n_minus: np.ndarray  # n(s_i^-), shape (n+1, 2), row 0 unused


def validate_design(length: float, n_disks: int, r_d: float, e: float, i: float,
                    mu: float) -> BaselineDesign:
    """The design of L (m), n, r_d (m), E (Pa), I (m^4), mu; ValueError naming a bad value."""
    for name, value in (("length", length), ("r_d", r_d), ("E", e), ("I", i)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    if not (math.isfinite(mu) and mu >= 0.0):
        raise ValueError(f"mu must be finite and >= 0, got {mu!r}")
    if isinstance(n_disks, bool) or int(n_disks) != n_disks or n_disks < 1:
        raise ValueError(f"n_disks must be an integer >= 1, got {n_disks!r}")
    return BaselineDesign(float(length), int(n_disks), float(r_d), float(e) * float(i), float(mu))


def _rod_rhs(_s: float, state: np.ndarray, n_x: float, n_y: float, ei: float) -> list[float]:
    """Eqs. (1)-(2): state = [theta, p_x, p_y, u]; n is constant on a subsegment."""
    theta, _p_x, _p_y, u = state
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    return [u, -sin_t, cos_t, (n_x * cos_t + n_y * sin_t) / ei]


def _integrate_piece(theta0: float, p0: np.ndarray, x_start: np.ndarray, s_start: float,
                     s_end: float, ei: float) -> np.ndarray:
    """Integrate eqs. (1)-(2) from s_start to s_end with u, n = x_start = [u, n_x, n_y];
    returns the end state [theta, p_x, p_y, u]."""
    u_start, n_x, n_y = x_start
    sol = solve_ivp(_rod_rhs, (s_start, s_end), [theta0, p0[0], p0[1], u_start],
                    method=IVP_METHOD, rtol=IVP_RTOL, atol=IVP_ATOL, args=(n_x, n_y, ei))
    return sol.y[:, -1]


def integrate_backbone(x: np.ndarray, length: float, n_disks: int, ei: float) -> _Backbone:
    """Integrate the n subsegments from the shooting unknowns ``x`` (shape (3 n,)).

    Segment i + 1 (from s_i to s_{i+1}) starts from theta, p continuous with the previous
    segment's end and from ``u, n = x_i``.
    """
    x = np.asarray(x, dtype=float).reshape(n_disks, 3)
    seg = length / n_disks
    theta = np.zeros(n_disks + 1)
    position = np.zeros((n_disks + 1, 2))
    u_minus = np.zeros(n_disks + 1)
    n_minus = np.zeros((n_disks + 1, 2))
    for i in range(n_disks):
        end = _integrate_piece(theta[i], position[i], x[i], i * seg, (i + 1) * seg, ei)
        theta[i + 1] = end[0]
        position[i + 1] = end[1:3]
        u_minus[i + 1] = end[3]
        n_minus[i + 1] = x[i, 1:]
    return _Backbone(theta, position, u_minus, n_minus)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _disk_loads(backbone: _Backbone, design: BaselineDesign, tensions: tuple[float, float],
                friction_sign: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total tendon force (R0, N) and moment (N m) on each disk, eqs. (3)-(4).

    Returns ``force`` of shape (n+1, 2) and ``moment`` of shape (n+1,); row 0 (base) unused.
    """
    n = design.n_disks
    x_b = np.column_stack((np.cos(backbone.theta), np.sin(backbone.theta)))  # (n+1, 2)
    force = np.zeros((n + 1, 2))
    moment = np.zeros(n + 1)
    for j, sigma in enumerate(SIGMA):
        holes = backbone.position + sigma * design.r_d * x_b  # A_{j,i}, i = 0..n
        chords = np.diff(holes, axis=0)
        chords /= np.linalg.norm(chords, axis=1)[:, None]
        a = np.vstack((np.full(2, np.nan), chords))  # a[i] = a_{j,i}, i = 1..n
        mu_eff = friction_sign[j] * design.mu
        tension = np.zeros(n + 2)  # tension[i] = T_{j,i}, i = 1..n; tension[n+1] = 0
        tension[1] = tensions[j]
        for i in range(1, n):  # eq. (4)
            tension[i + 1] = tension[i] * ((1.0 + mu_eff * (a[i] @ x_b[i]))
                                           / (1.0 + mu_eff * (a[i + 1] @ x_b[i])))
        for i in range(1, n + 1):  # eq. (3)
            f_ji = -tension[i] * a[i]
            if i < n:
                f_ji = f_ji + tension[i + 1] * a[i + 1]
            force[i] += f_ji
            moment[i] += sigma * design.r_d * _cross(x_b[i], f_ji)
    return force, moment


def forward_residual(x: np.ndarray, design: BaselineDesign, tensions: tuple[float, float],
                     tip_force: np.ndarray, friction_sign: np.ndarray) -> tuple[np.ndarray, float]:
    """The 3n boundary-condition residual g_F, eqs. (5)-(6), and the tip angle theta(L)."""
    n = design.n_disks
    x = np.asarray(x, dtype=float)
    backbone = integrate_backbone(x, design.length, n, design.ei)
    force, moment = _disk_loads(backbone, design, tensions, friction_sign)
    x_mat = x.reshape(n, 3)
    residual = np.empty((n, 3))
    for i in range(1, n):  # intermediate disks: x_i against the jump conditions
        residual[i - 1, 0] = x_mat[i, 0] - (backbone.u_minus[i] - moment[i] / design.ei)
        residual[i - 1, 1:] = x_mat[i, 1:] - (backbone.n_minus[i] - force[i])
    residual[n - 1, 0] = backbone.u_minus[n] - moment[n] / design.ei  # tip
    residual[n - 1, 1:] = backbone.n_minus[n] - force[n] - tip_force
    return residual.ravel(), float(backbone.theta[n])


def _tip_force_vector(tip_force: float, tip_angle: float) -> np.ndarray:
    return tip_force * np.array([math.cos(tip_angle), math.sin(tip_angle)])


def _straight_guess(n_disks: int, total_tension: float) -> np.ndarray:
    return np.tile([0.0, 0.0, -total_tension], n_disks)


def _friction_signs(friction_sign: float | tuple[float, float]) -> np.ndarray:
    signs = np.broadcast_to(np.asarray(friction_sign, dtype=float), (2,)).copy()
    if not np.all(np.isin(signs, (-1.0, 1.0))):
        raise ValueError(f"friction_sign must be +1 or -1 (per tendon), got {friction_sign!r}")
    return signs


def _hybr(fun, guess: np.ndarray):
    return root(fun, guess, method="hybr", options={"xtol": ROOT_XTOL})


def baseline_forward(length: float, n_disks: int, r_d: float, E: float, I: float,  # noqa: E741
                     mu: float, t1: float, t2: float, tip_force: float = 0.0,
                     tip_angle: float = 0.0, x0: np.ndarray | None = None,
                     friction_sign: float | tuple[float, float] = 1.0) -> BaselineResult:
    """Forward statics: shape from the tensions ``t1, t2`` (N) and the tip force, eq. (6).

    Parameters
    ----------
    length, n_disks, r_d, E, I, mu
        Backbone length (m), number of disks, hole distance (m), Young's modulus (Pa), second
        moment of area (m^4), friction coefficient (-).
    t1, t2 : float
        Tensions applied at the base (N).
    tip_force, tip_angle : float
        Magnitude F_e (N) and orientation phi (rad) of the tip force in R0.
    x0 : array of shape (3 n,), optional
        Initial guess (warm start, solved in one go). If None: straight guess
        ``x_i = [0, 0, -(t1 + t2)]`` and a load ramp of ``COLD_START_RAMP_STEPS`` steps
        (tensions and tip force scaled together from 0 to the target), warm-starting each.
    friction_sign : +1, -1, or a pair of them
        Sign of mu in eq. (4): +1 for a tendon being pulled, -1 for a released one.
    """
    design = validate_design(length, n_disks, r_d, E, I, mu)
    signs = _friction_signs(friction_sign)
    f_e = _tip_force_vector(tip_force, tip_angle)
    start = time.perf_counter()

    if x0 is None:
        scales = np.arange(1, COLD_START_RAMP_STEPS + 1) / COLD_START_RAMP_STEPS
        guess = _straight_guess(design.n_disks, scales[0] * (t1 + t2))
    else:
        guess = np.asarray(x0, dtype=float).copy()
        if guess.shape != (3 * design.n_disks,):
            raise ValueError(f"x0 must have shape ({3 * design.n_disks},), got {guess.shape}")
        scales = np.array([1.0])

    nfev = 0
    for scale in scales:
        tensions = (scale * t1, scale * t2)
        sol = _hybr(lambda x, tensions=tensions, scale=scale: forward_residual(
            x, design, tensions, scale * f_e, signs)[0], guess)
        nfev += int(sol.nfev)
        guess = sol.x

    residual, tip_theta = forward_residual(sol.x, design, (t1, t2), f_e, signs)
    backbone = integrate_backbone(sol.x, design.length, design.n_disks, design.ei)
    wall = time.perf_counter() - start
    residual_norm = float(np.linalg.norm(residual))
    return BaselineResult(
        converged=residual_norm < CONVERGED_RESIDUAL,
        x=np.array(sol.x),
        tip_x=float(backbone.position[-1, 0]),
        tip_y=float(backbone.position[-1, 1]),
        tip_theta=tip_theta,
        residual_norm=residual_norm,
        nfev=nfev,
        wall_time_s=wall,
        message=str(sol.message),
    )


def baseline_inverse(length: float, n_disks: int, r_d: float, E: float, I: float,  # noqa: E741
                     mu: float, theta_d: float, total_tension: float, tip_force: float = 0.0,
                     tip_angle: float = 0.0, y0: np.ndarray | None = None,
                     friction_sign: float | tuple[float, float] = 1.0) -> InverseBaselineResult:
    """Inverse statics, eqs. (7)-(8): tensions reaching ``theta(L) = theta_d`` (rad) with
    ``T1 + T2 = total_tension`` (N).

    Unknowns ``y = [x (3n), T1, T2]``; residual ``[g_F (3n), theta(L) - theta_d (rad),
    T1 + T2 - T_d (N)]``. If ``y0`` (shape (3n + 2,)) is None, cold start: from the straight
    solution at ``T1 = T2 = T_d / 2`` ramp the target angle from 0 to ``theta_d`` in
    ``COLD_START_RAMP_STEPS`` steps, warm-starting each. Other arguments as
    :func:`baseline_forward`.
    """
    design = validate_design(length, n_disks, r_d, E, I, mu)
    signs = _friction_signs(friction_sign)
    f_e = _tip_force_vector(tip_force, tip_angle)
    n3 = 3 * design.n_disks
    start = time.perf_counter()

    def inverse_residual(y: np.ndarray, target: float) -> np.ndarray:
        g_f, theta_tip = forward_residual(y[:n3], design, (y[n3], y[n3 + 1]), f_e, signs)
        return np.concatenate((g_f, [theta_tip - target, y[n3] + y[n3 + 1] - total_tension]))

    if y0 is None:
        guess = np.concatenate((_straight_guess(design.n_disks, total_tension),
                                [0.5 * total_tension, 0.5 * total_tension]))
        targets = theta_d * np.arange(1, COLD_START_RAMP_STEPS + 1) / COLD_START_RAMP_STEPS
    else:
        guess = np.asarray(y0, dtype=float).copy()
        if guess.shape != (n3 + 2,):
            raise ValueError(f"y0 must have shape ({n3 + 2},), got {guess.shape}")
        targets = np.array([theta_d])

    nfev = 0
    for target in targets:
        sol = _hybr(lambda y, target=target: inverse_residual(y, target), guess)
        nfev += int(sol.nfev)
        guess = sol.x

    residual = inverse_residual(sol.x, theta_d)
    backbone = integrate_backbone(sol.x[:n3], design.length, design.n_disks, design.ei)
    wall = time.perf_counter() - start
    residual_norm = float(np.linalg.norm(residual))
    return InverseBaselineResult(
        converged=residual_norm < CONVERGED_RESIDUAL,
        x=np.array(sol.x[:n3]),
        tip_x=float(backbone.position[-1, 0]),
        tip_y=float(backbone.position[-1, 1]),
        tip_theta=float(backbone.theta[-1]),
        residual_norm=residual_norm,
        nfev=nfev,
        wall_time_s=wall,
        message=str(sol.message),
        t1=float(sol.x[n3]),
        t2=float(sol.x[n3 + 1]),
    )


# --------------------------------------------------------------------------- tip stiffness
@dataclass(frozen=True)
class StiffnessBaselineResult:
    """Tip stiffness by a tiny tip force, the paper's Sec. V.A procedure.

    ``kxx = F / dx`` with ``dx`` the tip displacement along x0 under ``F`` along x0 (phi = 0);
    ``kyy = F / dy`` with ``dy`` the displacement along y0 under ``F`` along y0 (phi = pi/2)
    (N/m). ``unloaded`` is the configuration without the probe force; ``wall_time_s`` covers the
    two probe solves only (the unloaded solve is the caller's or is reported in ``unloaded``).
    """

    converged: bool
    kxx: float
    kyy: float
    dx: float
    dy: float
    probe_force: float
    unloaded: BaselineResult
    wall_time_s: float


def baseline_tip_stiffness(length: float, n_disks: int, r_d: float, E: float,
                           I: float, mu: float, t1: float, t2: float,  # noqa: E741
                           unloaded: BaselineResult | None = None,
                           friction_sign: float | tuple[float, float] = 1.0,
                           probe_force: float = STIFFNESS_PROBE_FORCE,
                           ) -> StiffnessBaselineResult:
    """K_xx, K_yy at fixed tensions (t1, t2) by re-solving with a tiny tip force (Sec. V.A).

    The unloaded configuration (``unloaded``, or a cold :func:`baseline_forward` solve) is the
    warm start of both probe solves (force ``probe_force`` along x0, then along y0).
    """
    design = {"length": length, "n_disks": n_disks, "r_d": r_d, "E": E, "I": I, "mu": mu,
              "t1": t1, "t2": t2, "friction_sign": friction_sign}
    if unloaded is None:
        unloaded = baseline_forward(**design)
    start = time.perf_counter()
    along_x = baseline_forward(**design, tip_force=probe_force, tip_angle=0.0, x0=unloaded.x)
    along_y = baseline_forward(**design, tip_force=probe_force, tip_angle=0.5 * math.pi,
                               x0=unloaded.x)
    wall = time.perf_counter() - start
    dx = along_x.tip_x - unloaded.tip_x
    dy = along_y.tip_y - unloaded.tip_y
    return StiffnessBaselineResult(
        converged=unloaded.converged and along_x.converged and along_y.converged,
        kxx=probe_force / dx if dx != 0.0 else math.inf,
        kyy=probe_force / dy if dy != 0.0 else math.inf,
        dx=dx, dy=dy, probe_force=probe_force, unloaded=unloaded, wall_time_s=wall)


# --------------------------------------------------------------------------- stability
@dataclass(frozen=True)
class StabilityBaselineResult:
    """Stability criterion of eqs. (9)-(11) by finite differences (Sec. II.B).

    ``s`` (m): the nodes (``nodes_per_segment`` per subsegment, from s_i on); ``matrices``
    (N, 3, 3): D(s) = diag(1/EI, 1, 1) dg_Fn/dx_s (projected for n >= 2); ``determinant``:
    det D(s); ``stable``: every determinant > 0 (the sign at the tip).
    """

    stable: bool
    s: np.ndarray
    determinant: np.ndarray
    matrices: np.ndarray
    wall_time_s: float


def _downstream_conditions(x_star: np.ndarray, first: int, s_node: float, pose: np.ndarray,
                           disk_theta: np.ndarray, disk_position: np.ndarray,
                           design: BaselineDesign, tensions: tuple[float, float], f_e: np.ndarray,
                           signs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Intermediate constraints c and tip conditions g_Fn as functions of x*.

    The node at ``s_node`` lies on subsegment ``first + 1`` (from disk ``first`` to
    ``first + 1``); ``x_star = [x_s, x_{first+1}, ..., x_{n-1}]``. The backbone is integrated
    from the node (pose ``[theta, p_x, p_y]`` at s, held) to the tip; disks 0..first keep the
    poses ``disk_theta``, ``disk_position`` of the configuration. Returns ``c`` (rows of disks
    first+1 .. n-1, eq. (5)) and ``g_Fn`` (tip rows), both in [1/m, N, N] per disk.
    """
    n, ei = design.n_disks, design.ei
    seg = design.length / n
    xm = np.asarray(x_star, dtype=float).reshape(n - first, 3)
    theta = disk_theta.copy()
    position = disk_position.copy()
    u_minus = np.zeros(n + 1)
    n_minus = np.zeros((n + 1, 2))
    th, p, s_start = pose[0], pose[1:3], s_node
    for k in range(n - first):
        disk = first + k + 1
        end = _integrate_piece(th, p, xm[k], s_start, disk * seg, ei)
        theta[disk], position[disk], u_minus[disk] = end[0], end[1:3], end[3]
        n_minus[disk] = xm[k, 1:]
        th, p, s_start = end[0], end[1:3], disk * seg
    force, moment = _disk_loads(_Backbone(theta, position, u_minus, n_minus), design, tensions,
                                signs)
    c = np.empty((n - first - 1, 3))
    for k in range(1, n - first):
        disk = first + k
        c[k - 1, 0] = xm[k, 0] - (u_minus[disk] - moment[disk] / ei)
        c[k - 1, 1:] = xm[k, 1:] - (n_minus[disk] - force[disk])
    g_tip = np.concatenate(([u_minus[n] - moment[n] / ei], n_minus[n] - force[n] - f_e))
    return c.ravel(), g_tip


def baseline_stability(length: float, n_disks: int, r_d: float, E: float,
                       I: float, mu: float, t1: float, t2: float,  # noqa: E741
                       x: np.ndarray, tip_force: float = 0.0, tip_angle: float = 0.0,
                       friction_sign: float | tuple[float, float] = 1.0,
                       nodes_per_segment: int = STABILITY_NODES_PER_SEGMENT,
                       ) -> StabilityBaselineResult:
    """Stability of the configuration ``x`` (shooting unknowns of a solved forward problem).

    At each node s of subsegment i + 1 (0-based i) the state ``x_s = [u(s), n(s)]`` (from
    integrating the configuration up to s) and the downstream unknowns x_{i+1..n-1} form
    ``x*``; every component is perturbed by +-h (central differences, h = FD_STEP (1 + |x*_q|))
    and the rod is re-integrated from s to the tip (RK45, rtol 1e-10) to get dg_Fn/dx* and
    dc/dx*. For n = 1 (and on the last subsegment) D = diag(1/EI, 1, 1) dg_Fn/dx_s, eq. (9);
    otherwise eqs. (10)-(11): D = diag(1/EI, 1, 1) (dg_Fn/dx*) N N^T [I_3; 0] with
    N = null_space(dc/dx*).
    """
    design = validate_design(length, n_disks, r_d, E, I, mu)
    signs = _friction_signs(friction_sign)
    f_e = _tip_force_vector(tip_force, tip_angle)
    n, ei = design.n_disks, design.ei
    seg = design.length / n
    x = np.asarray(x, dtype=float)
    if x.shape != (3 * n,):
        raise ValueError(f"x must have shape ({3 * n},), got {x.shape}")
    if isinstance(nodes_per_segment, bool) or int(nodes_per_segment) != nodes_per_segment \
            or nodes_per_segment < 1:
        raise ValueError(f"nodes_per_segment must be an integer >= 1, got {nodes_per_segment!r}")
    start = time.perf_counter()
    backbone = integrate_backbone(x, design.length, n, ei)
    x_mat = x.reshape(n, 3)
    scale = np.diag([1.0 / ei, 1.0, 1.0])
    s_nodes, mats = [], []
    for i in range(n):
        for k in range(int(nodes_per_segment)):
            s_node = i * seg + k * seg / nodes_per_segment
            if k == 0:
                state = np.array([backbone.theta[i], *backbone.position[i], x_mat[i, 0]])
            else:
                state = _integrate_piece(backbone.theta[i], backbone.position[i], x_mat[i],
                                         i * seg, s_node, ei)
            x_star = np.concatenate(([state[3]], x_mat[i, 1:], x.ravel()[3 * (i + 1):]))
            m = x_star.size
            dc = np.zeros((m - 3, m))
            dg = np.zeros((3, m))
            for q in range(m):
                h = FD_STEP * (1.0 + abs(x_star[q]))
                plus, minus = x_star.copy(), x_star.copy()
                plus[q] += h
                minus[q] -= h
                c_p, g_p = _downstream_conditions(plus, i, s_node, state[:3], backbone.theta,
                                                  backbone.position, design, (t1, t2), f_e,
                                                  signs)
                c_m, g_m = _downstream_conditions(minus, i, s_node, state[:3], backbone.theta,
                                                  backbone.position, design, (t1, t2), f_e,
                                                  signs)
                dc[:, q] = (c_p - c_m) / (2.0 * h)
                dg[:, q] = (g_p - g_m) / (2.0 * h)
            if i < n - 1:
                kernel = null_space(dc)  # eq. (10): project onto ker(dc/dx*)
                d_mat = dg @ kernel @ kernel[:3, :].T  # eq. (11): ... [I_3; 0]
            else:
                d_mat = dg[:, :3]  # eq. (9)
            s_nodes.append(s_node)
            mats.append(scale @ d_mat)
    mats_arr = np.array(mats)
    dets = np.linalg.det(mats_arr)
    wall = time.perf_counter() - start
    return StabilityBaselineResult(stable=bool(np.all(dets > 0.0)), s=np.array(s_nodes),
                                   determinant=dets, matrices=mats_arr, wall_time_s=wall)


def _reference_cases() -> None:
    """Print the reference tips of the prototypes (Table I) with cold and warm solve times."""
    e_pa, i_m4 = 169.52e9, 5.27e-13
    one_disk = {"length": 0.2, "n_disks": 1, "r_d": 0.0136, "E": e_pa, "I": i_m4}
    two_disks = {"length": 0.4, "n_disks": 2, "r_d": 0.013, "E": e_pa, "I": i_m4}
    cases = {
        "(a) 1 disk, T1=10, T2=0": ({**one_disk, "mu": 0.0}, 10.0, 0.0),
        "(b) 2 disks, mu=0.19 (pulled), T1=10, T2=0": ({**two_disks, "mu": 0.19}, 10.0, 0.0),
        "(c) 2 disks, mu=0, T1=10, T2=0": ({**two_disks, "mu": 0.0}, 10.0, 0.0),
    }
    for label, (design, t1, t2) in cases.items():
        cold = baseline_forward(**design, t1=t1, t2=t2)
        neighbour = baseline_forward(**design, t1=0.99 * t1, t2=t2)
        warm = min((baseline_forward(**design, t1=t1, t2=t2, x0=neighbour.x)
                    for _ in range(5)), key=lambda r: r.wall_time_s)
        print(f"{label}: converged={cold.converged} tip_x={cold.tip_x:.12f} m "
              f"tip_y={cold.tip_y:.12f} m tip_theta={cold.tip_theta:.12f} rad "
              f"|g|={cold.residual_norm:.1e}; cold {cold.wall_time_s * 1e3:.0f} ms "
              f"({cold.nfev} fev), warm from T1={0.99 * t1:g} N "
              f"{warm.wall_time_s * 1e3:.0f} ms ({warm.nfev} fev)")
        print(f"    x = {cold.x.tolist()}")
    design = {**two_disks, "mu": 0.0}
    theta_d, total = -math.pi / 4.0, 13.0
    cold = baseline_inverse(**design, theta_d=theta_d, total_tension=total)
    neighbour = baseline_inverse(**design, theta_d=0.99 * theta_d, total_tension=total)
    y0 = np.concatenate((neighbour.x, [neighbour.t1, neighbour.t2]))
    warm = min((baseline_inverse(**design, theta_d=theta_d, total_tension=total, y0=y0)
                for _ in range(5)), key=lambda r: r.wall_time_s)
    print(f"(d) 2 disks, mu=0, inverse theta_d=-pi/4, T_d=13: converged={cold.converged} "
          f"T1={cold.t1:.12f} N T2={cold.t2:.12f} N tip_x={cold.tip_x:.12f} "
          f"tip_y={cold.tip_y:.12f} tip_theta={cold.tip_theta:.12f}; "
          f"cold {cold.wall_time_s * 1e3:.0f} ms ({cold.nfev} fev), warm from 0.99 theta_d "
          f"{warm.wall_time_s * 1e3:.0f} ms ({warm.nfev} fev)")


if __name__ == "__main__":
    _reference_cases()
