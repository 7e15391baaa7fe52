"""Pseudo-arclength continuation with limit- and branch-point detection (Sec. II.B).

The paper computes its bifurcation diagrams with MatCont: a prediction-correction continuation,
detection of limit points (LP) and branch points (BP), and the elastic stability criterion. This
module is that framework in Python. It talks to the model only through a small problem protocol
(:class:`ContinuationProblem`: residual, Jacobian, derivative with respect to the parameter,
scales, stability and stop checks), never through the shooting internals.

Working variables are scaled, ``z = [y / y_scale, lam / lam_scale]``, so that arclength mixes
curvatures, forces and the parameter sensibly. Along a branch:

* predictor: ``z + h t`` with the unit tangent ``t`` (null vector of ``[J, r_lam]``, oriented
  along the previous one);
* corrector: Newton on ``[r(z) = 0, t . (z - z_pred) = 0]`` (the pseudo-arclength condition);
* step control: grow after easy corrections, halve after a failure, stop below ``h_min``;
* test functions per point: the parameter component of the tangent (LP where it changes
  sign), the sign of det of the bordered Jacobian ``[[J, r_lam], [t^T]]`` (BP where it
  changes sign) and its smallest singular value (BP of even multiplicity, where the determinant
  keeps its sign: e.g. the straight n-disk robot, whose kernel at T_BP has dimension n);
* special points are located along the arc by bisection / golden-section search to 1e-8 in the
  parameter (relative to ``lam_scale``).

Failures inside the loop are typed (:class:`CorrectorError`) and answered by halving the step.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

__all__ = [
    "BranchRun",
    "ContinuationOptions",
    "ContinuationProblem",
    "CorrectorError",
    "PointData",
    "ScaledProblem",
    "SpecialPointData",
    "branch_tangent",
    "continue_branch",
    "correct",
    "start_on_direction",
    "switch_directions",
]

_log = logging.getLogger(__name__)


class ContinuationProblem(Protocol):
    """What the continuation needs from a model (all in SI units).

    ``size`` unknowns y; parameter lam. ``linearize(y, lam)`` returns ``(r, J, r_lam)`` with
    ``J = dr/dy`` and ``r_lam = dr/dlam``; ``row_scale`` turns r into comparable units for the
    convergence test ``max|r * row_scale| <= tol``; ``y_scale``, ``lam_scale`` are typical
    magnitudes. ``monitor(y, lam)`` returns a dict with at least ``theta_tip`` (rad);
    ``stop_reason(previous_monitor, monitor)`` returns why a branch must end here (hole
    collision, negative tension) or None; ``stable(y, lam)`` evaluates the stability criterion.
    """

    size: int
    row_scale: np.ndarray
    y_scale: np.ndarray
    lam_scale: float
    tol: float

    def linearize(self, y: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ...

    def monitor(self, y: np.ndarray, lam: float) -> dict:
        ...

    def stop_reason(self, previous: dict | None, current: dict) -> str | None:
        ...

    def stable(self, y: np.ndarray, lam: float) -> bool | None:
        ...


class CorrectorError(RuntimeError):
    """The corrector did not converge (the caller halves its step)."""


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control and limits. Steps are arclengths in scaled variables."""

    h_initial: float = 0.05
    """First step."""
    h_min: float = 1e-6
    """Smallest step: a branch ends when a failed step would go below it."""
    h_max: float = 0.25
    """Largest step."""
    grow: float = 1.5
    """Step growth after an easy correction (a failed one halves the step)."""
    max_points: int = 2000
    """Points per branch at most."""
    max_corrector_iterations: int = 10
    """Newton iterations of one correction at most."""
    easy_iterations: int = 3
    """A correction that took at most this many iterations was easy."""
    locate_tol: float = 1e-9
    """Relative tolerance for locating special points, in units of lam_scale."""
    bp_tol: float = 1e-7
    """A BP candidate is accepted when sigma_min / sigma_max of the bordered Jacobian is below
    this."""
    detect_lp: bool = True
    detect_bp: bool = True
    evaluate_stability: bool = True
    time_limit_s: float = 120.0


@dataclass
class PointData:
    lam: float
    y: np.ndarray
    tangent: np.ndarray  # scaled, unit
    det_sign: float
    sigma_min: float
    sigma_max: float
    monitor: dict
    stable: bool | None = None


@dataclass
class SpecialPointData:
    kind: str  # "LP" or "BP"
    lam: float
    y: np.ndarray
    tangent: np.ndarray
    index: int  # the special point lies between points index and index + 1 of the run
    multiplicity: int = 1
    monitor: dict = field(default_factory=dict)


@dataclass
class BranchRun:
    """One continuation run in one direction from a start point."""

    points: list[PointData]
    special: list[SpecialPointData]
    end_reason: str


# --------------------------------------------------------------------------- linear algebra
class ScaledProblem:
    """The problem in scaled variables z = [y / y_scale, lam / lam_scale].

    ``p`` the problem, ``m`` its size, ``ys``, ``ls`` the scales of y and lam, ``w`` the row
    scale and ``tol`` the tolerance of the convergence test ``norm(r) <= tol``.
    """

    def __init__(self, problem: ContinuationProblem):
        self.p = problem
        self.m = problem.size
        self.ys = np.asarray(problem.y_scale, dtype=float)
        self.ls = float(problem.lam_scale)
        self.w = np.asarray(problem.row_scale, dtype=float)
        self.tol = problem.tol

    def z(self, y, lam):
        """The scaled point of (y, lam)."""
        return np.concatenate([y / self.ys, [lam / self.ls]])

    def unz(self, z):
        """(y, lam) of the scaled point z."""
        return z[:-1] * self.ys, float(z[-1] * self.ls)

    def lin(self, z):
        """(r, A) with A = [J diag(ys), r_lam ls] (m x (m+1))."""
        y, lam = self.unz(z)
        r, J, r_lam = self.p.linearize(y, lam)
        A = np.empty((self.m, self.m + 1))
        A[:, :-1] = J * self.ys[None, :]
        A[:, -1] = r_lam * self.ls
        return r, A

    def norm(self, r):
        """Scaled infinity norm of the residual r, the quantity compared with ``tol``."""
        return float(np.max(np.abs(r * self.w)))


def branch_tangent(A: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit null vector of A (m x (m+1)), oriented along ``previous`` if given."""
    if previous is not None:
        B = np.vstack([A, previous[None, :]])
        rhs = np.zeros(A.shape[0] + 1)
        rhs[-1] = 1.0
        try:
            t = np.linalg.solve(B, rhs)
            if np.all(np.isfinite(t)):
                return t / np.linalg.norm(t)
        except np.linalg.LinAlgError:
            pass
    _, _, vt = np.linalg.svd(A)
    t = vt[-1]
    if previous is not None and float(t @ previous) < 0:
        t = -t
    return t


def correct(S: ScaledProblem, z_pred: np.ndarray, normal: np.ndarray, offset: float,
            max_it: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Newton on [r(z) = 0, normal . z = offset] from ``z_pred`` (scaled variables): the
    corrector. Returns (z, r, A, iterations); raises :class:`CorrectorError`."""
    z = z_pred.copy()
    for it in range(max_it + 1):
        r, A = S.lin(z)
        if not np.all(np.isfinite(r)) or not np.all(np.isfinite(A)):
            raise CorrectorError("non-finite residual")
        g = float(normal @ z - offset)
        if S.norm(r) <= S.tol and abs(g) < 1e-12:
            return z, r, A, it
        if it == max_it:
            break
        M = np.vstack([A, normal[None, :]])
        try:
            dz = np.linalg.solve(M, -np.concatenate([r, [g]]))
        except np.linalg.LinAlgError:
            raise CorrectorError("singular bordered Jacobian") from None
        if not np.all(np.isfinite(dz)):
            raise CorrectorError("singular bordered Jacobian")
        z = z + dz
    raise CorrectorError(f"no convergence in {max_it} iterations")


def _point(S: ScaledProblem, z: np.ndarray, A: np.ndarray, t_prev: np.ndarray | None,
           stability: bool) -> PointData:
    t = branch_tangent(A, t_prev)
    M = np.vstack([A, t[None, :]])
    sv = np.linalg.svd(M, compute_uv=False)
    sign, _ = np.linalg.slogdet(M)
    y, lam = S.unz(z)
    mon = S.p.monitor(y, lam)
    st = S.p.stable(y, lam) if stability else None
    return PointData(lam, y, t, float(sign), float(sv[-1]), float(sv[0]), mon, st)


# --------------------------------------------------------------------------- locating
def _arc_point(S: ScaledProblem, base: PointData, s: float,
               opts: ContinuationOptions) -> PointData:
    """The point of the branch at arclength ~ s from ``base`` (hyperplane along its tangent)."""
    zb = S.z(base.y, base.lam)
    z, _, A, _ = correct(S, zb + s * base.tangent, base.tangent,
                         float(base.tangent @ zb) + s, opts.max_corrector_iterations)
    return _point(S, z, A, base.tangent, False)


def _arc_span(S: ScaledProblem, a: PointData, b: PointData) -> float:
    """Arclength from a to b measured along a's tangent (the search interval of the
    locators, which place points on hyperplanes along that tangent)."""
    za, zb = S.z(a.y, a.lam), S.z(b.y, b.lam)
    return float(a.tangent @ (zb - za))


def _bisect_arc(S: ScaledProblem, a: PointData, b: PointData, opts: ContinuationOptions,
                on_a_side: Callable[[PointData], bool],
                done: Callable[[PointData, float], bool],
                max_steps: int) -> tuple[PointData | None, PointData | None]:
    """Bisection on the arclength from a (s = 0) towards b for a sign change.

    Each step corrects the point at the middle of the interval; ``on_a_side(p)`` says whether
    it lies on a's side of the change (the interval keeps the upper half) or not (the lower
    half); ``done(p, width)`` ends the search after the update. Stops early where the
    corrector fails. Returns the last point evaluated and the last one on a's side (None
    where there was none).
    """
    lo, hi = 0.0, _arc_span(S, a, b)
    last = last_on_a_side = None
    for _ in range(max_steps):
        mid = 0.5 * (lo + hi)
        try:
            p = _arc_point(S, a, mid, opts)
        except CorrectorError:
            break
        last = p
        if on_a_side(p):
            lo, last_on_a_side = mid, p
        else:
            hi = mid
        if done(p, hi - lo):
            break
    return last, last_on_a_side


def _locate_lp(S, a: PointData, b: PointData, opts) -> PointData:
    """Bisection on the arclength for the zero of the tangent's parameter component."""
    f_lo = a.tangent[-1]
    last, _ = _bisect_arc(
        S, a, b, opts, lambda p: (p.tangent[-1] > 0) == (f_lo > 0),
        lambda p, width: width * abs(p.tangent[-1]) < opts.locate_tol or width < 1e-14, 80)
    return b if last is None else last


def _locate_boundary(S, a: PointData, b: PointData, fun, opts) -> PointData | None:
    """Bisection on the arclength between a (fun >= 0) and b (fun < 0) for fun = 0."""
    _, edge = _bisect_arc(S, a, b, opts, lambda p: fun(p.monitor) >= 0.0,
                          lambda p, width: width < 1e-12, 60)
    return edge


def _locate_bp(S, a: PointData, b: PointData, opts) -> tuple[PointData, float]:
    """Golden-section search on the arclength for the minimum of sigma_min of the bordered
    Jacobian between a and b; returns the point and sigma_min / sigma_max there."""
    lo, hi = 0.0, _arc_span(S, a, b)
    cache: dict[float, PointData] = {}

    def f(s):
        if s not in cache:
            cache[s] = _arc_point(S, a, s, opts)
        return cache[s].sigma_min / cache[s].sigma_max

    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    try:
        f1, f2 = f(x1), f(x2)
        for _ in range(120):
            if hi - lo < opts.locate_tol * 1e-2:
                break
            if f1 < f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - g * (hi - lo)
                f1 = f(x1)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + g * (hi - lo)
                f2 = f(x2)
    except CorrectorError:
        pass
    if not cache:
        return b, b.sigma_min / b.sigma_max
    s_best = min(cache, key=lambda s: cache[s].sigma_min / cache[s].sigma_max)
    p = cache[s_best]
    return p, p.sigma_min / p.sigma_max


def _bp_multiplicity(S: ScaledProblem, p: PointData) -> int:
    _, A = S.lin(S.z(p.y, p.lam))
    sv = np.linalg.svd(A, compute_uv=False)  # m singular values of the m x (m+1) matrix
    return max(1, int(np.sum(sv < 1e-6 * sv[0])))


def switch_directions(problem: ContinuationProblem, y: np.ndarray, lam: float,
                      tangent: np.ndarray) -> list[np.ndarray]:
    """Candidate directions (scaled) of the branches emanating from a branch point.

    The kernel of [J, r_lam] at the BP has dimension k + 1 (k = multiplicity); without the
    branch's own tangent it leaves k directions v_i. For k = 1 the candidates are +-v. For k >= 2
    the emanating branches (one subsegment buckled, all alike, alternating, ...) leave along
    directions at unknown angles in the kernel: for k = 2 the plane is sampled every 22.5
    degrees, for k >= 3 along all (+-1, 0) combinations of the basis; the corrector and the
    duplicate check sort out which branch each one reaches.
    """
    S = ScaledProblem(problem)
    _, A = S.lin(S.z(y, lam))
    _, sv, vt = np.linalg.svd(A)
    k = max(1, int(np.sum(sv < 1e-6 * sv[0])))
    kernel = vt[-(k + 1):].T  # (m+1) x (k+1)
    # remove the branch tangent, orthonormalise what is left
    proj = kernel - np.outer(tangent, tangent @ kernel)
    u, _, _ = np.linalg.svd(proj, full_matrices=False)
    basis = u[:, :k]
    if k == 1:
        dirs = [basis[:, 0]]
    elif k == 2:
        # the emanating directions (one subsegment buckled, all alike, alternating...) lie at
        # unknown angles in the kernel plane: sample it every 22.5 degrees
        dirs = [math.cos(a) * basis[:, 0] + math.sin(a) * basis[:, 1]
                for a in np.arange(8) * math.pi / 8]
    else:
        dirs = []
        for signs in itertools.product((-1.0, 0.0, 1.0), repeat=k):
            nz = [i for i, v in enumerate(signs) if v != 0.0]
            if not nz or signs[nz[0]] < 0:  # +-d are added below
                continue
            d = basis @ np.array(signs)
            dirs.append(d / np.linalg.norm(d))
    out = []
    for d in dirs:
        out.extend([d, -d])
    return out


def start_on_direction(problem: ContinuationProblem, y: np.ndarray, lam: float,
                       direction: np.ndarray, distance: float,
                       opts: ContinuationOptions | None = None) -> tuple[np.ndarray, float]:
    """Solve for a point at ``distance`` from (y, lam) along the scaled ``direction`` (the
    hyperplane direction . (z - z0) = distance); raises CorrectorError."""
    opts = opts or ContinuationOptions()
    S = ScaledProblem(problem)
    z0 = S.z(y, lam)
    z, _, _, _ = correct(S, z0 + distance * direction, direction,
                         float(direction @ z0) + distance, opts.max_corrector_iterations)
    return S.unz(z)


# --------------------------------------------------------------------------- the loop
def continue_branch(problem: ContinuationProblem, y0: np.ndarray, lam0: float, direction,
                    bounds: tuple[float, float], opts: ContinuationOptions | None = None,
                    on_point: Callable[[PointData], None] | None = None) -> BranchRun:
    """Follow the branch through the solution (y0, lam0) in one direction.

    ``direction`` is +1 / -1 (increasing / decreasing parameter at the start) or a scaled
    vector the initial tangent must point along. The run ends at a parameter bound (the end
    point is solved exactly on the bound), after ``max_points``, when the problem reports a stop
    reason, when the step falls below ``h_min``, when the time limit is reached, or when the
    branch closes on its start.
    """
    opts = opts or ContinuationOptions()
    S = ScaledProblem(problem)
    lo, hi = bounds
    t_start = time.perf_counter()
    z = S.z(np.asarray(y0, dtype=float), float(lam0))
    try:
        z, _, A, _ = correct(S, z, np.eye(S.m + 1)[-1], z[-1], opts.max_corrector_iterations)
    except CorrectorError as exc:
        return BranchRun([], [], f"start point does not converge: {exc}")
    if isinstance(direction, (int, float)):
        ref = np.zeros(S.m + 1)
        ref[-1] = float(direction)
    else:
        ref = np.asarray(direction, dtype=float)
    t0 = branch_tangent(A, None)
    if float(t0 @ ref) < 0:
        t0 = -t0
    first = _point(S, z, A, t0, opts.evaluate_stability)
    first.tangent = t0 if float(first.tangent @ t0) > 0 else -first.tangent
    points = [first]
    if on_point:
        on_point(first)
    special: list[SpecialPointData] = []
    h = opts.h_initial
    end = "max points"
    z_start = z.copy()
    travelled = 0.0
    while len(points) < opts.max_points:
        if time.perf_counter() - t_start > opts.time_limit_s:
            end = "time limit"
            break
        cur = points[-1]
        zc = S.z(cur.y, cur.lam)
        try:
            z_new, _, A, its = correct(S, zc + h * cur.tangent, cur.tangent,
                                       float(cur.tangent @ zc) + h,
                                       opts.max_corrector_iterations)
            new = _point(S, z_new, A, cur.tangent, False)
            # reject jumps to another branch: the tangent must turn smoothly
            if float(new.tangent @ cur.tangent) < 0.5 or np.linalg.norm(z_new - zc) > 2.5 * h:
                raise CorrectorError("branch jump")
        except CorrectorError:
            h *= 0.5
            if h < opts.h_min:
                end = "step size below minimum"
                break
            continue
        # parameter bound: finish exactly on it
        if new.lam < lo or new.lam > hi:
            bound = lo if new.lam < lo else hi
            frac = (bound - cur.lam) / (new.lam - cur.lam)
            zg = zc + frac * (z_new - zc)
            try:
                zb, _, Ab, _ = correct(S, zg, np.eye(S.m + 1)[-1], bound / S.ls,
                                       opts.max_corrector_iterations)
                new = _point(S, zb, Ab, cur.tangent, False)
            except CorrectorError:
                pass
            end = "parameter bound"
            stop_after = True
        else:
            stop_after = False
        reason = problem.stop_reason(cur.monitor, new.monitor)
        if reason is not None:
            end = reason
            break
        boundary = getattr(problem, "boundary", None)
        if boundary is not None and boundary(new.monitor) < 0.0 <= boundary(cur.monitor):
            # a validity limit (e.g. a tension reaching zero): end exactly on it
            edge = _locate_boundary(S, cur, new, boundary, opts)
            if edge is not None:
                if opts.evaluate_stability:
                    edge.stable = problem.stable(edge.y, edge.lam)
                points.append(edge)
                if on_point:
                    on_point(edge)
                _detect(S, points, len(points) - 2, special, opts)
            end = getattr(problem, "boundary_name", "validity limit")
            break
        if opts.evaluate_stability:
            new.stable = problem.stable(new.y, new.lam)
        idx = len(points) - 1
        points.append(new)
        if on_point:
            on_point(new)
        _detect(S, points, idx, special, opts)
        travelled += h
        if stop_after:
            break
        if travelled > 4 * h and np.linalg.norm(S.z(new.y, new.lam) - z_start) < 0.5 * h:
            end = "closed loop"
            break
        if its <= opts.easy_iterations:
            h = min(h * opts.grow, opts.h_max)
    return BranchRun(points, special, end)


def _detect(S: ScaledProblem, points: list[PointData], idx: int,
            special: list[SpecialPointData], opts: ContinuationOptions) -> None:
    """Test functions between points idx and idx + 1 (and the sigma dip at idx)."""
    a, b = points[idx], points[idx + 1]
    if opts.detect_lp and a.tangent[-1] * b.tangent[-1] < 0:
        try:
            p = _locate_lp(S, a, b, opts)
            special.append(SpecialPointData("LP", p.lam, p.y, p.tangent, idx, 1, p.monitor))
        except CorrectorError:  # pragma: no cover - rare
            pass
    if not opts.detect_bp:
        return
    candidates = []
    if a.det_sign * b.det_sign < 0:
        candidates.append((idx, idx + 1))
    if idx >= 1:
        p0, p1, p2 = points[idx - 1], a, b
        r0, r1, r2 = (p.sigma_min / p.sigma_max for p in (p0, p1, p2))
        if r1 < r0 and r1 <= r2 and r1 < 0.7 * max(r0, r2):
            candidates.append((idx - 1, idx + 1))
    for i0, i1 in candidates:
        lo_p, hi_p = points[i0], points[i1]
        try:
            p, ratio = _locate_bp(S, lo_p, hi_p, opts)
        except CorrectorError:  # pragma: no cover - rare
            continue
        if ratio > opts.bp_tol:
            continue
        if any(sp.kind == "BP" and abs(sp.lam - p.lam) < 1e-6 * S.ls
               and np.linalg.norm((sp.y - p.y) / S.ys) < 1e-4 for sp in special):
            continue
        # the bordered system is singular at the BP itself: keep the branch's tangent from the
        # regular points around it (it turns smoothly through the BP)
        t_branch = lo_p.tangent + hi_p.tangent
        t_branch /= np.linalg.norm(t_branch)
        special.append(SpecialPointData("BP", p.lam, p.y, t_branch, i0,
                                        _bp_multiplicity(S, p), p.monitor))
