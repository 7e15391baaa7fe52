"""Damped Newton on the forward-statics residual for a batch of initial guesses.

The multi-start search of the paper's Sec. II.B solves eq. (6) from ``3^n 8^n`` initial guesses
(:mod:`tdcr_model.discovery`). Calling :func:`tdcr_model.statics.forward_statics` once per guess
costs a Python round trip per Newton iteration; here the whole batch runs in one compiled kernel
(numba, parallel over the guesses), calling the same shooting residual and exact Jacobian
(:func:`tdcr_model.shooting.residual_jacobian` with ``first = 0``, ``s0 = 0`` and the base pose,
exactly like ``statics.shooting_residual``).

The iteration is the one of :func:`tdcr_model.newton.newton`: full Newton steps on the residual
whose curvature rows are scaled by EI/ell (``statics.forward_row_scale``), backtracking (step
halved up to ``LINE_SEARCH_STEPS - 1`` times) until the scaled infinity norm decreases,
convergence when that norm is at most ``RESIDUAL_TOL * max(1, T1 + T2 + |F_e|)``. It is bounded
in iterations and never raises for a bad guess: a non-finite residual, a singular Jacobian, a
failed line search or an exception in the kernel just mark that guess as not converged.

Iterates are also kept inside a box that contains every solution with a margin of 2 (see
:func:`state_bounds`): a diverging iterate would otherwise reach internal forces and
curvatures so large that the fixed-step integrator (whose step count grows with them) becomes
arbitrarily slow. A trial step leaving the box is shortened like one that does not decrease
the residual; an initial guess outside it fails at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import RobotDesign
from .jit import JIT_AVAILABLE, njit
from .shooting import ensure_compiled, residual_jacobian
from .statics import (
    NO_FORCE,
    RESIDUAL_TOL,
    TipForce,
    check_tension,
    check_tip_force,
    forward_row_scale,
    friction_signs,
)

__all__ = ["LINE_SEARCH_STEPS", "MAX_ITERATIONS", "BatchResult", "newton_batch", "newton_one",
           "solve_batch", "state_bounds"]

try:  # pragma: no cover - depends on the environment
    from numba import njit as _numba_njit
    from numba import prange
except ImportError:  # pragma: no cover
    _numba_njit = None
    prange = range
try:  # pragma: no cover - numba >= 0.57
    from numba import parallel_chunksize as _parallel_chunksize
except ImportError:  # pragma: no cover
    _parallel_chunksize = None

#: Newton iterations per guess.
MAX_ITERATIONS = 40
#: Step lengths tried per Newton iteration (1, 1/2, ..., 1/128) before the line search gives up.
#: newton.newton tries newton.LINE_SEARCH_STEPS = 12 (down to 1/2048); 8 found the same
#: configurations in every case tried (n = 2, 3; several tensions), with fewer converged
#: duplicates, 25-30 % faster.
LINE_SEARCH_STEPS = 8
#: Guesses handed to a thread at a time (dynamic scheduling: guesses differ a lot in cost).
CHUNK_SIZE = 8


def _njit_parallel(func):
    """``numba.njit(cache=True, parallel=True)`` when numba is available, else the function."""
    if _numba_njit is None or not JIT_AVAILABLE:
        return func
    return _numba_njit(cache=True, parallel=True)(func)


# --------------------------------------------------------------------------- kernels
@njit
def _solve_scaled(jac, res, scale, m, step):
    """Solve ``J step = -res`` (the first m columns of ``jac``) by Gaussian elimination with
    partial pivoting on the row-scaled system; returns False if singular or not finite."""
    a = np.empty((m, m + 1))
    for r in range(m):
        for c in range(m):
            a[r, c] = jac[r, c] * scale[r]
        a[r, m] = -res[r] * scale[r]
    for c in range(m):
        piv = c
        best = abs(a[c, c])
        for r in range(c + 1, m):
            v = abs(a[r, c])
            if v > best:
                best = v
                piv = r
        if not (best > 0.0) or not math.isfinite(best):
            return False
        if piv != c:
            for q in range(c, m + 1):
                tmp = a[c, q]
                a[c, q] = a[piv, q]
                a[piv, q] = tmp
        inv = 1.0 / a[c, c]
        for r in range(c + 1, m):
            f = a[r, c] * inv
            if f != 0.0:
                for q in range(c, m + 1):
                    a[r, q] -= f * a[c, q]
    for r in range(m - 1, -1, -1):
        acc = a[r, m]
        for q in range(r + 1, m):
            acc -= a[r, q] * step[q]
        step[r] = acc / a[r, r]
        if not math.isfinite(step[r]):
            return False
    return True


@njit
def _inside(x, n, n_lim, u_lim):
    """x is finite and inside the box |u_i| <= u_lim, |n_i| <= n_lim."""
    for i in range(n):
        u = x[3 * i]
        fx = x[3 * i + 1]
        fy = x[3 * i + 2]
        if not (math.isfinite(u) and math.isfinite(fx) and math.isfinite(fy)):
            return False
        if abs(u) > u_lim or fx * fx + fy * fy > n_lim * n_lim:
            return False
    return True


@njit
def _scaled_eval(x, n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, scale, want_jac, fix):
    """Scaled residual norm (inf if not finite or on an exception) and the raw residual and
    Jacobian of eq. (6) at x."""
    try:
        res, jac, _, _, _, _ = residual_jacobian(x, 0, 0.0, 0.0, 0.0, 0.0, fix, fix, fix, fix,
                                                 n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1,
                                                 sg2, want_jac)
    except Exception:
        return math.inf, np.zeros(3 * n), np.zeros((3 * n, 3 * n + 6))
    norm = 0.0
    for r in range(3 * n):
        v = abs(res[r] * scale[r])
        if not math.isfinite(v):
            return math.inf, res, jac
        if v > norm:
            norm = v
    return norm, res, jac


@njit
def newton_one(x0, n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, scale, tol, max_iter,
               line_search_steps, n_lim, u_lim, x_out):
    """Damped Newton from one guess; writes the last iterate into ``x_out``.

    Returns ``(converged, iterations, scaled residual norm)`` (norm inf if the guess itself
    is not acceptable).
    """
    m = 3 * n
    fix = np.zeros(n)
    x = x0.copy()
    for q in range(m):
        x_out[q] = x[q]
    if not _inside(x, n, n_lim, u_lim):
        return False, 0, math.inf
    norm, res, jac = _scaled_eval(x, n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, scale,
                                  True, fix)
    if not math.isfinite(norm):
        return False, 0, math.inf
    step = np.zeros(m)
    x_try = np.zeros(m)
    it = 0
    while True:
        if norm <= tol:
            return True, it, norm
        if it >= max_iter:
            return False, it, norm
        it += 1
        if not _solve_scaled(jac, res, scale, m, step):
            return False, it, norm
        alpha = 1.0
        accepted = False
        n_try, r_try, j_try = math.inf, res, jac
        for b in range(line_search_steps):
            for q in range(m):
                x_try[q] = x[q] + alpha * step[q]
            if _inside(x_try, n, n_lim, u_lim):
                # the full step is evaluated with derivatives (it is usually accepted); the
                # shortened ones without, their Jacobian is computed once accepted
                n_try, r_try, j_try = _scaled_eval(x_try, n, seg_len, ei, t1, t2, fx, fy, rd,
                                                   mu, sg1, sg2, scale, b == 0, fix)
                if n_try < norm or n_try <= tol:
                    accepted = True
                    if b > 0 and n_try > tol:
                        n_try, r_try, j_try = _scaled_eval(x_try, n, seg_len, ei, t1, t2, fx,
                                                           fy, rd, mu, sg1, sg2, scale, True,
                                                           fix)
                    break
            alpha *= 0.5
        if not accepted or not math.isfinite(n_try):
            return False, it, norm
        for q in range(m):
            x[q] = x_try[q]
            x_out[q] = x_try[q]
        norm = n_try
        res = r_try
        jac = j_try


@_njit_parallel
def newton_batch(X0, n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, scale, tol, max_iter,
                 line_search_steps, n_lim, u_lim):
    """:func:`newton_one` for every row of ``X0`` (N, 3n), in parallel over the rows.

    Returns ``X`` (N, 3n), ``converged`` (N,), ``iterations`` (N,), ``residual`` (N,).
    """
    count = X0.shape[0]
    X = np.empty((count, 3 * n))
    conv = np.zeros(count, dtype=np.bool_)
    iters = np.zeros(count, dtype=np.int64)
    resn = np.full(count, np.inf)
    for k in prange(count):
        row = np.empty(3 * n)
        ok, it, rn = newton_one(X0[k], n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, scale,
                                tol, max_iter, line_search_steps, n_lim, u_lim, row)
        X[k, :] = row
        conv[k] = ok
        iters[k] = it
        resn[k] = rn
    return X, conv, iters, resn


# --------------------------------------------------------------------------- Python interface
@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`solve_batch`: one row per guess.

    ``x`` (N, 3n) the last iterate (the solution where ``converged``), ``iterations`` (N,),
    ``residual`` (N,) the scaled infinity norm of g_F (N; inf for an unusable guess),
    ``tolerance`` the convergence threshold on it, ``friction_sign`` the resolved signs of mu'.
    """

    x: np.ndarray
    converged: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    tolerance: float
    friction_sign: tuple[float, float]
    wall_time_s: float = 0.0

    @property
    def n_converged(self) -> int:
        return int(np.count_nonzero(self.converged))


def state_bounds(design: RobotDesign, t1: float, t2: float,
                 tip_force: TipForce = NO_FORCE) -> tuple[float, float]:
    """Bounds (|n| in N, |u| in 1/m) that every solution of eq. (6) satisfies.

    * ``n(s_i^+) = f_e - sum_j T_{j,i+1} a_{j,i+1}`` (the disk forces of eq. (3) telescope), so
      ``|n| <= g (T1 + T2) + |F_e|`` with ``g = ((1 + mu)/(1 - mu))^(n-1)`` the largest growth of
      a tension across the intermediate disks, eq. (4).
    * ``|M_i| <= 2 r_d g (T1 + T2)`` at a disk (``r_d g (T1 + T2)`` at the tip), and along a
      subsegment the pendulum energy gives ``u_start^2 <= u_end^2 + 4 |n| / EI``; chaining both
      from the tip to the base bounds every ``u(s_i^+)``.

    :func:`solve_batch` keeps its trial points within twice these bounds.
    """
    n, ei, rd, mu = (design.num_disks, design.bending_stiffness, design.hole_distance_m,
                     design.friction_coefficient)
    if mu < 1.0:
        growth = ((1.0 + mu) / (1.0 - mu)) ** (n - 1)
    else:  # tensions are unbounded by eq. (4); keep a generous box
        growth = 1e3
    tension = growth * (t1 + t2)
    n_max = tension + tip_force.magnitude_n
    u_max = 0.0
    u = rd * tension / ei  # u(L^-)
    for _ in range(n):
        u = math.sqrt(u * u + 4.0 * n_max / ei)  # u at the start of the subsegment
        u_max = max(u_max, u)
        u += 2.0 * rd * tension / ei  # across the disk below
    return n_max, u_max


def solve_batch(design: RobotDesign, t1: float, t2: float, guesses,
                tip_force: TipForce = NO_FORCE, friction_sign="pulling",
                max_iterations: int = MAX_ITERATIONS,
                line_search_steps: int = LINE_SEARCH_STEPS) -> BatchResult:
    """Solve the forward statics, eq. (6), from every row of ``guesses`` (N, 3n).

    ``friction_sign`` is resolved like :func:`tdcr_model.statics.forward_statics` does (strings
    with the bend direction T1 >= T2 -> towards +x0). ``max_iterations = 30`` and
    ``line_search_steps = 12`` reproduce the iteration of ``forward_statics(..., x0=guess)``.
    Rows of ``guesses`` that are not finite simply fail. Raises ValueError only for bad
    arguments.
    """
    import time

    t_start = time.perf_counter()
    ensure_compiled()
    t1 = check_tension("t1", t1)
    t2 = check_tension("t2", t2)
    check_tip_force(tip_force)
    for name, value, low in (("max_iterations", max_iterations, 0),
                             ("line_search_steps", line_search_steps, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    n = design.num_disks
    X0 = np.asarray(guesses, dtype=float)
    if X0.ndim == 1 and X0.shape[0] == 3 * n:
        X0 = X0[None, :]
    if X0.ndim != 2 or X0.shape[1] != 3 * n:
        raise ValueError(f"guesses must have shape (N, {3 * n}) for n = {n}, got {X0.shape}")
    X0 = np.ascontiguousarray(X0)
    signs = friction_signs(friction_sign, 1.0 if t1 >= t2 else -1.0)
    fx, fy = tip_force.vector
    tol = RESIDUAL_TOL * max(1.0, t1 + t2 + tip_force.magnitude_n)
    n_max, u_max = state_bounds(design, t1, t2, tip_force)
    n_lim = 2.0 * n_max + 1.0
    u_lim = 2.0 * u_max + 1.0 / design.length_m
    args = (X0, n, design.segment_length_m, design.bending_stiffness, t1, t2, fx, fy,
            design.hole_distance_m, design.friction_coefficient, signs[0], signs[1],
            forward_row_scale(design), tol, max_iterations, line_search_steps, n_lim, u_lim)
    if X0.shape[0] == 0:
        X, conv = np.zeros((0, 3 * n)), np.zeros(0, dtype=bool)
        iters, resn = np.zeros(0, dtype=np.int64), np.zeros(0)
    elif _parallel_chunksize is not None and JIT_AVAILABLE:
        with _parallel_chunksize(CHUNK_SIZE):
            X, conv, iters, resn = newton_batch(*args)
    else:
        X, conv, iters, resn = newton_batch(*args)
    return BatchResult(x=X, converged=np.asarray(conv, dtype=bool),
                       iterations=np.asarray(iters), residual=np.asarray(resn), tolerance=tol,
                       friction_sign=signs, wall_time_s=time.perf_counter() - t_start)
