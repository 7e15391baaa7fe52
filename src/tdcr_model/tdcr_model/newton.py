"""Damped Newton solver and natural-parameter load ramp behind the statics solvers.

:func:`newton` solves ``r(y) = 0`` for a residual function that also returns its Jacobian;
:func:`load_ramp` follows the solution of ``r(y; lam) = 0`` from lam = 0 (a known solution,
e.g. the unloaded straight rod) to lam = 1 (the full load) with a tangent predictor and
:func:`newton` as corrector. Both work on any residual, so they know nothing about shooting:
:mod:`tdcr_model.statics` supplies the forward (eq. (6)) and inverse (eq. (8)) residuals.

Convergence is measured on the scaled residual ``max|r * scale|`` (the caller chooses
``scale`` so every row is in the same unit, for the statics a force in N). Non-convergence is
a result (:class:`NewtonOutcome` with ``converged`` False and a message), never an exception.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

__all__ = [
    "BACKTRACK_FACTOR",
    "LINE_SEARCH_STEPS",
    "QUADRATIC_PREDICTION_MARGIN",
    "RAMP_EASY_ITERATIONS",
    "RAMP_GROWTH",
    "RAMP_INTERMEDIATE_TOL",
    "RAMP_MIN_STEP",
    "RAMP_SHRINK",
    "RAMP_STEP_ITERATIONS",
    "Linearized",
    "NewtonOutcome",
    "ResidualFunction",
    "load_ramp",
    "newton",
]

#: Step lengths the backtracking line search tries per Newton iteration (1, 1/2, ...,
#: 1/2048) before it gives up. A Newton direction that does not decrease the residual even at
#: 1/2048 of its length means the linearization is no longer a useful local model (a singular
#: Jacobian or a fold nearby); the load ramp then halves its step instead of iterating on.
#: (:mod:`tdcr_model.batch` tries fewer, see its own ``LINE_SEARCH_STEPS``.)
LINE_SEARCH_STEPS = 12
#: Factor by which the line search shortens a step that did not decrease the residual.
BACKTRACK_FACTOR = 0.5
#: The next iterate is evaluated without derivatives when the quadratic model of the last
#: contraction (``norm_next ~ c norm^2``) predicts a residual below this fraction of the
#: tolerance: the factor 100 covers the error of ``c``, estimated from a single contraction. A
#: wrong prediction costs one extra evaluation (the Jacobian is computed at the next
#: iteration); a right one saves the derivatives (variational equations) at the last iterate.
QUADRATIC_PREDICTION_MARGIN = 0.01
#: Residual tolerance of the intermediate ramp steps (scaled residual, N for the statics).
#: Those solutions only start the predictor of the next step, whose own error (second order in
#: the step) is far larger than 1e-7, so the final tolerance would buy nothing there but
#: iterations; the final step (lam = 1) is solved to the caller's tolerance.
RAMP_INTERMEDIATE_TOL = 1e-7
#: Newton iterations per ramp step (a single solve gets more, see the caller's limit). From
#: the tangent predictor a step that is short enough converges in a few iterations (see
#: RAMP_EASY_ITERATIONS); one that needs more than this is too long, and halving it is cheaper
#: than iterating on.
RAMP_STEP_ITERATIONS = 12
#: A ramp step that converged in at most this many iterations was easy: the next one is longer.
RAMP_EASY_ITERATIONS = 4
#: Factor on the ramp step after an easy step (capped at the whole remaining ramp).
RAMP_GROWTH = 2.0
#: Factor on the ramp step after a failed step.
RAMP_SHRINK = 0.5
#: Smallest ramp step (fraction of the full load). A step halved below it means that the path
#: turns faster than the tangent predictor can follow, typically at a fold or branch point of
#: the solution path, which a natural-parameter ramp cannot pass: the ramp reports that it
#: stalled instead of creeping on.
RAMP_MIN_STEP = 1e-4


class Linearized(Protocol):
    """What a residual function returns: ``residual`` (m,), ``jacobian`` (m, m) and whether
    the Jacobian was computed (``has_jacobian``; evaluations without it are cheaper)."""

    residual: np.ndarray
    jacobian: np.ndarray
    has_jacobian: bool


#: ``fun(y, jacobian)``: the residual at y, with its Jacobian when ``jacobian`` is True.
ResidualFunction = Callable[[np.ndarray, bool], Linearized]


@dataclass(frozen=True)
class NewtonOutcome:
    """Result of :func:`newton` or :func:`load_ramp`.

    ``y`` the last iterate (the solution when ``converged``), ``iterations`` the Newton
    iterations (summed over the ramp steps), ``residual`` the scaled infinity norm at ``y``
    (inf where it was not evaluated), ``message`` what happened, ``lin`` the last evaluation
    (at ``y``, possibly without Jacobian) and ``jac_lin`` the last evaluation with Jacobian
    (at ``y`` or one iterate earlier).
    """

    y: np.ndarray
    converged: bool
    iterations: int
    residual: float
    message: str
    lin: Linearized | None
    jac_lin: Linearized | None = None


def newton(fun: ResidualFunction, y0: np.ndarray, scale: np.ndarray, tol: float,
           max_iter: int, deadline: float, final_jacobian: bool = False) -> NewtonOutcome:
    """Newton's method on the scaled residual, damped by backtracking far from the solution.

    Converged when ``max|r * scale| <= tol``; gives up after ``max_iter`` iterations, at the
    wall-clock ``deadline`` (``time.perf_counter()`` value), on a singular Jacobian or when the
    line search finds no decrease in :data:`LINE_SEARCH_STEPS` step lengths.

    When the observed quadratic convergence predicts that the next iterate meets ``tol``, that
    iterate is evaluated without derivatives (the returned ``jac_lin`` then holds the last
    Jacobian, one iterate earlier). ``final_jacobian`` re-evaluates it at the solution.
    """
    y = y0.copy()
    lin = fun(y, True)
    if not np.all(np.isfinite(lin.residual)):
        return NewtonOutcome(y, False, 0, math.inf, "residual not finite at the initial guess",
                             lin, lin)
    norm = float(np.max(np.abs(lin.residual * scale)))
    jac_lin, prev_norm, it = lin, math.inf, 0
    while True:
        if norm <= tol:
            if final_jacobian and not lin.has_jacobian:
                lin = jac_lin = fun(y, True)
            return NewtonOutcome(y, True, it, norm, "converged", lin, jac_lin)
        if it >= max_iter:
            return NewtonOutcome(y, False, it, norm, "iteration limit reached", lin, jac_lin)
        if time.perf_counter() > deadline:
            return NewtonOutcome(y, False, it, norm, "time limit reached", lin, jac_lin)
        if not lin.has_jacobian:
            lin = jac_lin = fun(y, True)
        it += 1
        try:
            step = np.linalg.solve(lin.jacobian, -lin.residual)
        except np.linalg.LinAlgError:
            return NewtonOutcome(y, False, it - 1, norm, "singular Jacobian", lin, jac_lin)
        if not np.all(np.isfinite(step)):
            return NewtonOutcome(y, False, it - 1, norm, "singular Jacobian", lin, jac_lin)
        # quadratic model norm_next ~ c norm^2, c from the last contraction
        c = norm / prev_norm**2 if math.isfinite(prev_norm) and prev_norm > 0 else math.inf
        last = c * norm * norm < QUADRATIC_PREDICTION_MARGIN * tol
        alpha = 1.0
        for _ in range(LINE_SEARCH_STEPS):
            y_try = y + alpha * step
            lin_try = fun(y_try, not last)
            norm_try = float(np.max(np.abs(lin_try.residual * scale)))
            if math.isfinite(norm_try) and (norm_try < norm or norm_try <= tol):
                break
            alpha *= BACKTRACK_FACTOR
            last = False
        else:
            return NewtonOutcome(y, False, it, norm, "line search failed", lin, jac_lin)
        y, lin, prev_norm, norm = y_try, lin_try, norm, norm_try
        if lin.has_jacobian:
            jac_lin = lin


def load_ramp(fun_at: Callable[[float], ResidualFunction],
              tangent_at: Callable[[float, Linearized], np.ndarray], y_start: np.ndarray,
              scale: np.ndarray, tol: float, deadline: float,
              first_step: float) -> NewtonOutcome:
    """Natural-parameter continuation lam: 0 -> 1 with a tangent predictor and step control.

    ``fun_at(lam)`` returns the residual function at lam (``y_start`` solves it at lam = 0);
    ``tangent_at(lam, lin)`` returns dy/dlam from the linearization (a LinAlgError or a
    non-finite tangent falls back to the previous solution as the prediction). The first step
    is ``first_step``; steps grow by :data:`RAMP_GROWTH` after easy corrections and shrink by
    :data:`RAMP_SHRINK` after failed ones. Intermediate steps use the looser
    :data:`RAMP_INTERMEDIATE_TOL`, the final one (lam = 1) ``tol``.
    """
    lam, y, step = 0.0, y_start.copy(), first_step
    total_it = 0
    lin = fun_at(0.0)(y, True)
    while True:
        if time.perf_counter() > deadline:
            return NewtonOutcome(y, False, total_it, math.inf, "time limit reached in the load "
                                 "ramp", lin)
        target = min(1.0, lam + step)
        try:
            dy = tangent_at(lam, lin)
        except np.linalg.LinAlgError:
            dy = np.zeros_like(y)
        if not np.all(np.isfinite(dy)):
            dy = np.zeros_like(y)
        guess = y + (target - lam) * dy
        last = target >= 1.0
        out = newton(fun_at(target), guess, scale,
                     tol if last else max(tol, RAMP_INTERMEDIATE_TOL), RAMP_STEP_ITERATIONS,
                     deadline, final_jacobian=True)
        total_it += out.iterations
        if out.converged:
            lam, y, lin = target, out.y, out.lin
            if last:
                return replace(out, iterations=total_it)
            if out.iterations <= RAMP_EASY_ITERATIONS:
                step = min(RAMP_GROWTH * step, 1.0)
        else:
            step *= RAMP_SHRINK
            if step < RAMP_MIN_STEP:
                return NewtonOutcome(y, False, total_it, out.residual,
                                     f"load ramp stalled at {lam:.4f} of the load ({out.message})",
                                     lin)
