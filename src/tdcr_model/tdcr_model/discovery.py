"""Multi-start discovery of the equilibria of the forward statics (the paper's Sec. II.B).

Beyond the critical tendon force the forward statics, eq. (6), has several solutions for the
same tensions (Figs. 3, 10, 11: up to 3 for one disk, 9 for two). The paper finds them by
solving eq. (6) from ``3^n 8^n`` initial guesses and removing the duplicates by hand;
:func:`discover` does the same automatically: all guesses are solved in one compiled batch
(:mod:`tdcr_model.batch`), the converged solutions are merged by backbone distance, polished
into full :class:`~tdcr_model.statics.StaticsResult` objects and tested with the stability
criterion, eqs. (9)-(11). As the paper notes, this finds many configurations but does not
guarantee that all of them were found.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .batch import MAX_ITERATIONS, solve_batch
from .design import RobotDesign
from .stability import stability as _stability
from .statics import (
    NO_FORCE,
    StaticsResult,
    TipForce,
    check_tension,
    check_tip_force,
    forward_statics,
    friction_signs,
    sample_backbone,
)

__all__ = ["DEDUPE_SAMPLES_PER_SEGMENT", "DiscoveryResult", "discover", "paper_guesses"]

#: Backbone samples per subsegment used to compare two solutions.
DEDUPE_SAMPLES_PER_SEGMENT = 10
#: Default duplicate tolerance as a fraction of the robot length L.
DEDUPE_TOL_FRACTION = 1e-6


@dataclass(frozen=True)
class DiscoveryResult:
    """Distinct equilibria found by :func:`discover`.

    ``configurations`` are sorted by tip angle theta(L) (then by tip x); ``stable[k]`` is the
    stability criterion's verdict on ``configurations[k]`` (None when not evaluated);
    ``n_guesses`` initial guesses were solved, ``n_converged`` of them converged (before
    duplicate removal); two solutions count as one configuration when their mean backbone
    distance is below ``dedupe_tol_m``.
    """

    configurations: tuple[StaticsResult, ...]
    stable: tuple[bool | None, ...]
    n_guesses: int
    n_converged: int
    dedupe_tol_m: float
    wall_time_s: float

    @property
    def count(self) -> int:
        """Number of distinct configurations."""
        return len(self.configurations)

    @property
    def n_stable(self) -> int:
        """Number of configurations evaluated as stable."""
        return sum(1 for s in self.stable if s is True)


def paper_guesses(design: RobotDesign, t1: float, t2: float,
                  tip_force: TipForce = NO_FORCE) -> np.ndarray:
    """The paper's ``3^n 8^n`` initial guesses of ``x`` (Sec. II.B), shape (3^n 8^n, 3n).

    For every subsegment independently ``u(s_i^+) in {-u_max, 0, u_max}`` with
    ``u_max = r_d (T1 + T2) / EI`` (the curvature of the tendon moment alone) and
    ``n(s_i^+) = T [cos gamma, sin gamma]``, ``gamma in {0, pi/4, ..., 7 pi/4}``, with
    ``T = T1 + T2``. Without tendon tension ``T = |F_e|`` and ``u_max = |F_e| (L/n) / EI`` (the
    curvature of the tip force's moment over one subsegment), so the guesses stay distinct.
    Rows enumerate the subsegments' 24 choices like nested loops, the base subsegment outermost.
    """
    t1 = check_tension("t1", t1)
    t2 = check_tension("t2", t2)
    check_tip_force(tip_force)
    n, ei = design.num_disks, design.bending_stiffness
    total = t1 + t2
    if total > 0.0:
        force = total
        u_max = design.hole_distance_m * total / ei
    else:
        force = tip_force.magnitude_n
        u_max = force * design.segment_length_m / ei
    gammas = np.arange(8) * (math.pi / 4.0)
    per = np.array([[u, force * math.cos(g), force * math.sin(g)]
                    for u in (-u_max, 0.0, u_max) for g in gammas])  # (24, 3)
    idx = np.indices((per.shape[0],) * n).reshape(n, -1).T  # (24^n, n), last index fastest
    return per[idx].reshape(idx.shape[0], 3 * n)


def _sort_key(r: StaticsResult):
    return (round(r.tip.theta, 9), round(r.tip.x, 9), tuple(np.round(r.x, 6)))


def discover(design: RobotDesign, t1: float, t2: float, tip_force: TipForce = NO_FORCE,
             friction_sign="pulling", guesses=None, dedupe_tol_m: float | None = None,
             stability: bool = True) -> DiscoveryResult:
    """Find the distinct equilibria of eq. (6) for the tensions (T1, T2) and the tip force.

    Parameters
    ----------
    design, t1, t2, tip_force, friction_sign
        The robot, the tendon tensions at the base (N, >= 0), the tip force and the sign of
        mu', as for :func:`tdcr_model.statics.forward_statics` (strings resolved with the bend
        direction of T1 >= T2; irrelevant when mu = 0).
    guesses : array_like (N, 3n), optional
        Initial guesses of x; default :func:`paper_guesses`.
    dedupe_tol_m : float, optional
        Two solutions are the same configuration when the mean distance between corresponding
        backbone samples (10 per subsegment) is below this (m). Default ``1e-6 L``. That is
        safe in both directions: converged solutions (scaled residual <= 1e-10 times the load)
        of the same configuration agree to ~1e-10 m (at most 2e-9 m measured for n = 1-3),
        far below it, while distinct configurations are different elastica shapes that
        differ by millimetres to centimetres (at least 1 cm measured for the paper's cases),
        far above it. The backbone determines the configuration: the shape fixes the tendon
        chords, with them the loads and so x.
    stability : bool
        Evaluate the stability criterion, eqs. (9)-(11), of every configuration.

    Returns
    -------
    DiscoveryResult
        Configurations (polished :class:`StaticsResult` with linearization, sorted by
        theta(L)); converged ones are kept whether or not they are ``valid`` (hole collision,
        negative tension), check ``StaticsResult.valid``.
    """
    t_start = time.perf_counter()
    t1 = check_tension("t1", t1)
    t2 = check_tension("t2", t2)
    check_tip_force(tip_force)
    friction_signs(friction_sign, 1.0 if t1 >= t2 else -1.0)  # validate early
    if dedupe_tol_m is None:
        dedupe_tol_m = DEDUPE_TOL_FRACTION * design.length_m
    if (isinstance(dedupe_tol_m, bool) or not isinstance(dedupe_tol_m, (int, float))
            or not math.isfinite(dedupe_tol_m) or dedupe_tol_m <= 0.0):
        raise ValueError(f"dedupe_tol_m must be a positive number (m), got {dedupe_tol_m!r}")
    dedupe_tol_m = float(dedupe_tol_m)
    if guesses is None:
        guesses = paper_guesses(design, t1, t2, tip_force)
    batch = solve_batch(design, t1, t2, guesses, tip_force, friction_sign, MAX_ITERATIONS)

    # duplicate removal on the backbones of the converged solutions, best residual first
    order = np.flatnonzero(batch.converged)
    order = order[np.argsort(batch.residual[order], kind="stable")]
    reps: list[np.ndarray] = []
    shapes: list[np.ndarray] = []
    for k in order:
        x = batch.x[k]
        pos = sample_backbone(design, x, DEDUPE_SAMPLES_PER_SEGMENT).position
        if shapes:
            dist = np.mean(np.linalg.norm(np.asarray(shapes) - pos, axis=2), axis=1)
            if np.min(dist) < dedupe_tol_m:
                continue
        reps.append(x)
        shapes.append(pos)

    configs = []
    for x in reps:
        res = forward_statics(design, t1, t2, tip_force, x0=x, friction_sign=friction_sign)
        if res.converged:
            configs.append(res)
    configs.sort(key=_sort_key)
    flags = tuple(bool(_stability(design, c).stable) if stability else None for c in configs)
    return DiscoveryResult(configurations=tuple(configs), stable=flags,
                           n_guesses=int(batch.x.shape[0]), n_converged=batch.n_converged,
                           dedupe_tol_m=dedupe_tol_m, wall_time_s=time.perf_counter() - t_start)
