"""The tip stiffness of a stiffness experiment (Sec. V.C, Fig. 18) and the model's prediction;
pure, no ROS.

A stiffness experiment hangs calibrated weights at the tip of a configuration and measures the
tip displacement along the force. As in the paper, a line is fitted to all (force,
displacement) pairs of one total tension, its offset is removed, and the compliance is its
slope: ``K = 1 / slope`` (N/m), here with a confidence interval from the slope's standard error
(Student t). Weights are converted with standard gravity.

The trials of :mod:`.segments` are grouped by total tension (within ``tension_tol_n``); per
group a line is fitted to all loaded (|F|, d) samples of all trials, its offset removed as in
the paper, and ``K = 1 / slope`` (:func:`fit_stiffness`, with a confidence interval); per
weight the mean, min and max of d over the trials (Fig. 18's bands).

Model comparison (optional, needs a design). For each group at its mean setpoints (T1, T2) held
fixed (the tension-controlled rig): the nonlinear prediction solves forward statics, eq. (6),
for each of the group's tip forces (warm-started from the previous solution, loads in
increasing magnitude), takes the displacement along the force from the unloaded solution and
fits the same line (same samples per force) -> ``K_pred``; the linearised (small-force)
stiffness along the force is ``1 / (f_hat^T C f_hat)`` with C the tip compliance of
:func:`tdcr_model.stiffness.tip_stiffness` in ``fixed-tensions`` mode (Sec. V.A).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tdcr_driver.plant import STANDARD_GRAVITY
from tdcr_model.design import RobotDesign
from tdcr_model.statics import TipForce, forward_statics
from tdcr_model.stiffness import tip_stiffness

from .data import ExperimentData, ExperimentError, resolve_design
from .segments import (
    FORCE_ZERO_N,
    SETTLE_S,
    WINDOW_S,
    LoadSegment,
    Trial,
    check_positive,
    find_trials,
    segment_experiment,
)

__all__ = ["PAPER_WEIGHTS_G", "ModelPrediction", "StiffnessExperiment", "StiffnessFit",
           "TensionGroup", "WeightStats", "analyse_stiffness", "fit_stiffness",
           "predict_group", "weight_force_n"]

LOG = logging.getLogger(__name__)

#: The paper's calibrated weights (g).
PAPER_WEIGHTS_G = (2.0, 5.0, 7.0, 10.0, 12.0, 15.0)
#: Total tensions of trials within this of a group's first one form one group (N).
TENSION_TOL_N = 0.05
#: Forces within this magnitude are the same weight (N); calibrated weights differ by > 0.01 N.
FORCE_LEVEL_TOL_N = 1e-3


def weight_force_n(mass_g: float) -> float:
    """Force (N) of a calibrated weight of ``mass_g`` grams."""
    if not (math.isfinite(mass_g) and mass_g >= 0):
        raise ValueError(f"mass_g must be finite and >= 0, got {mass_g!r}")
    return mass_g * 1e-3 * STANDARD_GRAVITY


@dataclass(frozen=True)
class StiffnessFit:
    """Line displacement = offset + compliance * force fitted to the samples.

    ``stiffness`` = 1 / compliance (N/m) with its ``confidence`` interval (N/m) at ``level``;
    ``r_squared`` of the fit; ``residual_std_m``; ``n`` samples.
    """

    stiffness: float
    confidence: tuple[float, float]
    compliance: float
    compliance_std: float
    offset_m: float
    r_squared: float
    residual_std_m: float
    n: int
    level: float

    def as_dict(self) -> dict:
        return {"stiffness_n_per_m": self.stiffness, "confidence_n_per_m": list(self.confidence),
                "compliance_m_per_n": self.compliance, "offset_m": self.offset_m,
                "r_squared": self.r_squared, "residual_std_m": self.residual_std_m, "n": self.n,
                "level": self.level}


def fit_stiffness(forces_n, displacements_m, level: float = 0.95) -> StiffnessFit:
    """Least-squares line through (force, displacement along the force)."""
    f = np.asarray(forces_n, dtype=float).ravel()
    d = np.asarray(displacements_m, dtype=float).ravel()
    if f.shape != d.shape:
        raise ValueError(f"forces and displacements differ in length: {f.size} vs {d.size}")
    if f.size < 3:
        raise ValueError(f"need at least 3 samples, got {f.size}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(d))):
        raise ValueError("forces and displacements must be finite")
    if np.ptp(f) == 0.0:
        raise ValueError("the forces must not all be equal")
    res = stats.linregress(f, d)
    slope, offset, se = float(res.slope), float(res.intercept), float(res.stderr)
    resid = d - (offset + slope * f)
    dof = f.size - 2
    t = float(stats.t.ppf(0.5 + level / 2.0, dof))
    lo_c, hi_c = slope - t * se, slope + t * se
    k = math.inf if slope == 0 else 1.0 / slope
    if lo_c > 0:
        conf = (1.0 / hi_c, 1.0 / lo_c)
    else:  # the interval of the compliance reaches 0: the stiffness is unbounded above
        conf = (1.0 / hi_c if hi_c > 0 else -math.inf, math.inf)
    return StiffnessFit(k, conf, slope, se, offset, float(res.rvalue ** 2),
                        float(np.sqrt(resid @ resid / max(dof, 1))), int(f.size), level)


@dataclass(frozen=True)
class WeightStats:
    """Displacements (m) at one force magnitude (N) over the trials: mean, min, max, count."""

    force_n: float
    mean_m: float
    min_m: float
    max_m: float
    n: int

    def as_dict(self) -> dict:
        return {"force_n": self.force_n, "mean_m": self.mean_m, "min_m": self.min_m,
                "max_m": self.max_m, "n": self.n}


@dataclass(frozen=True)
class ModelPrediction:
    """Model stiffness of a group at its mean setpoints ``tensions_n`` held fixed.

    ``forces_n``/``displacements_m``: the nonlinear forward statics displacement along the
    force per force level; ``fit`` the line through them (same samples per force as the
    measurement) -> ``stiffness_n_per_m``; ``linearised_n_per_m`` = 1 / (f_hat^T C f_hat).
    """

    ok: bool
    message: str
    tensions_n: tuple[float, float]
    direction: tuple[float, float]
    forces_n: tuple[float, ...]
    displacements_m: tuple[float, ...]
    fit: StiffnessFit | None
    linearised_n_per_m: float

    @property
    def stiffness_n_per_m(self) -> float:
        return self.fit.stiffness if self.fit is not None else math.nan

    def as_dict(self) -> dict:
        return {"ok": self.ok, "message": self.message, "tensions_n": list(self.tensions_n),
                "direction": list(self.direction), "forces_n": list(self.forces_n),
                "displacements_m": list(self.displacements_m),
                "stiffness_n_per_m": self.stiffness_n_per_m,
                "fit": self.fit.as_dict() if self.fit else None,
                "linearised_n_per_m": self.linearised_n_per_m}


@dataclass(frozen=True)
class TensionGroup:
    """The trials at one total tension: all loaded samples, the fit (None with a ``message``
    when there are too few), per-weight statistics, mean setpoints and force direction, and
    the model prediction (None without a design)."""

    total_tension_n: float
    setpoints_n: tuple[float, float]
    direction: tuple[float, float]
    trials: int
    forces_n: np.ndarray
    displacements_m: np.ndarray
    fit: StiffnessFit | None
    message: str
    weights: tuple[WeightStats, ...]
    prediction: ModelPrediction | None = None

    @property
    def stiffness_n_per_m(self) -> float:
        return self.fit.stiffness if self.fit is not None else math.nan

    @property
    def error_pct(self) -> float:
        """Measured vs nonlinear prediction, 100 (K - K_pred) / K_pred (nan if unknown)."""
        if self.prediction is None or not self.prediction.ok:
            return math.nan
        kp = self.prediction.stiffness_n_per_m
        return 100.0 * (self.stiffness_n_per_m - kp) / kp

    def as_dict(self) -> dict:
        return {"total_tension_n": self.total_tension_n, "setpoints_n": list(self.setpoints_n),
                "direction": list(self.direction), "trials": self.trials,
                "forces_n": self.forces_n.tolist(),
                "displacements_m": self.displacements_m.tolist(),
                "stiffness_n_per_m": self.stiffness_n_per_m,
                "fit": self.fit.as_dict() if self.fit else None, "message": self.message,
                "weights": [w.as_dict() for w in self.weights],
                "prediction": self.prediction.as_dict() if self.prediction else None,
                "error_pct": self.error_pct}


def _force_levels(forces: np.ndarray, tol: float = FORCE_LEVEL_TOL_N) -> np.ndarray:
    """Level index per force: sorted magnitudes within ``tol`` of a level's first are one."""
    order = np.argsort(forces, kind="stable")
    labels = np.empty(forces.size, dtype=int)
    level, first = -1, -math.inf
    for i in order:
        if forces[i] - first > tol:
            level, first = level + 1, forces[i]
        labels[i] = level
    return labels


def predict_group(design: RobotDesign, tensions_n: tuple[float, float],
                  force_vectors_n, multiplicity=None) -> ModelPrediction:
    """Nonlinear and linearised model stiffness at fixed tensions (see the module doc).

    ``force_vectors_n`` (m, 2): the tip forces (N, base frame), one per force level;
    ``multiplicity`` how many measured samples each level has (default 1 each).
    """
    f = np.asarray(force_vectors_n, dtype=float).reshape(-1, 2)
    mult = np.ones(f.shape[0], dtype=int) if multiplicity is None else np.asarray(multiplicity)
    if mult.shape != (f.shape[0],):
        raise ValueError("multiplicity must hold one count per force")
    t1, t2 = (float(t) for t in tensions_n)
    mags = np.linalg.norm(f, axis=1)
    if np.any(mags < FORCE_ZERO_N):
        raise ValueError("force_vectors_n must not contain zero forces")
    units = f / mags[:, None]
    mean_dir = units.mean(axis=0)
    mean_dir = mean_dir / np.linalg.norm(mean_dir)
    direction = (float(mean_dir[0]), float(mean_dir[1]))

    def failed(msg):
        return ModelPrediction(False, msg, (t1, t2), direction, tuple(mags.tolist()), (), None,
                               math.nan)

    base = forward_statics(design, t1, t2)  # eq. (6), unloaded
    if not base.converged:
        return failed(f"forward statics of the unloaded configuration failed: {base.message}")
    lin = tip_stiffness(design, base, "fixed-tensions")  # Sec. V.A, tensions held
    k_lin = math.nan
    if lin.ok:
        c_dir = float(mean_dir @ lin.compliance @ mean_dir)
        k_lin = math.inf if c_dir == 0 else 1.0 / c_dir
    p0 = np.array([base.tip.x, base.tip.y])
    disp = np.empty(f.shape[0])
    prev = base
    for i in np.argsort(mags, kind="stable"):
        res = forward_statics(design, t1, t2, TipForce.from_vector(*f[i]), x0=prev)
        if not res.converged:
            return failed(f"forward statics with the tip force {mags[i]:.4g} N failed: "
                          f"{res.message}")
        disp[i] = (np.array([res.tip.x, res.tip.y]) - p0) @ units[i]
        prev = res
    fit, msg = None, "ok"
    if f.shape[0] >= 2 and int(mult.sum()) >= 3:
        fit = fit_stiffness(np.repeat(mags, mult), np.repeat(disp, mult))
    else:
        msg = "fewer than 2 force levels: no fit"
    ok = fit is not None
    return ModelPrediction(ok, msg, (t1, t2), direction,
                           tuple(mags.tolist()), tuple(disp.tolist()), fit, k_lin)


def _group(trials: list[Trial], tol: float) -> list[list[Trial]]:
    groups: list[list[Trial]] = []
    for tr in sorted(trials, key=lambda t: t.total_tension_n):
        if groups and tr.total_tension_n - groups[-1][0].total_tension_n <= tol:
            groups[-1].append(tr)
        else:
            groups.append([tr])
    return groups


def _analyse_group(trials: list[Trial], design: RobotDesign | None) -> TensionGroup:
    segs = [s for tr in trials for s in tr.loaded]
    forces = np.concatenate([tr.forces_n for tr in trials])
    disp = np.concatenate([tr.displacements_m for tr in trials])
    vectors = np.array([s.force_n for s in segs])
    total = float(np.mean([tr.total_tension_n for tr in trials]))
    setpoints = tuple(float(v) for v in np.mean([tr.setpoints_n for tr in trials], axis=0))
    units = vectors / forces[:, None]
    mean_dir = units.mean(axis=0)
    mean_dir /= np.linalg.norm(mean_dir)
    labels = _force_levels(forces)
    weights, level_vectors, mult = [], [], []
    for lv in range(labels.max() + 1):
        sel = labels == lv
        d = disp[sel]
        weights.append(WeightStats(float(forces[sel].mean()), float(d.mean()), float(d.min()),
                                   float(d.max()), int(sel.sum())))
        level_vectors.append(vectors[sel].mean(axis=0))
        mult.append(int(sel.sum()))
    fit, message = None, "ok"
    if forces.size < 3 or len(weights) < 2:
        message = (f"{forces.size} loaded samples at {len(weights)} force(s): need at least 3 "
                   "samples at 2 forces for a fit")
    else:
        fit = fit_stiffness(forces, disp)
    prediction = None
    if design is not None:
        prediction = predict_group(design, setpoints, np.array(level_vectors), mult)
    return TensionGroup(total, setpoints, (float(mean_dir[0]), float(mean_dir[1])), len(trials),
                        forces, disp, fit, message, tuple(weights), prediction)


@dataclass(frozen=True)
class StiffnessExperiment:
    """Result of :func:`analyse_stiffness`: groups by increasing total tension, all segments
    (kept and dropped), trials, notes, and the design used (None: no model comparison)."""

    path: str
    groups: tuple[TensionGroup, ...]
    segments: tuple[LoadSegment, ...]
    trials: tuple[Trial, ...]
    notes: tuple[str, ...]
    design: RobotDesign | None
    design_source: str
    window_s: float
    settle_s: float

    def as_dict(self) -> dict:
        return {"path": self.path, "groups": [g.as_dict() for g in self.groups],
                "segments": [s.as_dict() for s in self.segments],
                "trials": [t.as_dict() for t in self.trials], "notes": list(self.notes),
                "design": self.design.to_dict() if self.design else None,
                "design_source": self.design_source, "window_s": self.window_s,
                "settle_s": self.settle_s}


def analyse_stiffness(data: ExperimentData, design: RobotDesign | str | None = None,
                      window_s: float = WINDOW_S, settle_s: float = SETTLE_S,
                      tension_tol_n: float = TENSION_TOL_N,
                      compare_model: bool = True) -> StiffnessExperiment:
    """Segment, form trials, group by total tension, fit, compare with the model.

    ``design``: a RobotDesign, a preset name, or None for the bag's snapshot (no model
    comparison when it has none, or when ``compare_model`` is False). Raises ExperimentError
    when the bag yields no trial.
    """
    tension_tol_n = check_positive("tension_tol_n", tension_tol_n, allow_zero=True)
    segments = segment_experiment(data, window_s, settle_s)
    trials, notes = find_trials(segments)
    for seg in segments:
        if not seg.kept:
            LOG.debug("load segment at %.3f s dropped: %s", seg.start_s, seg.reason)
    if not trials:
        kept = sum(s.kept for s in segments)
        reasons = sorted({s.reason for s in segments if not s.kept})
        raise ExperimentError(
            f"bag {data.path}: no trial (an unloaded segment followed by loaded ones) among "
            f"{len(segments)} load segments ({kept} kept)"
            + (f"; dropped: {'; '.join(reasons)}" if reasons else ""))
    # an empty frame_id counts as the base frame (as the simulator takes it)
    f_frames = [f for f in data.frames.get("tip_force", []) if f]
    p_frames = [f for f in data.frames.get("measured_tip", []) if f]
    if f_frames and p_frames and set(f_frames) != set(p_frames):
        notes = [*notes, f"tip_force frames {f_frames} differ from measured_tip frames "
                         f"{p_frames}: both must be the base frame (no transform is applied)"]
    used, source = (resolve_design(design, data) if compare_model
                    else (None, "none (model comparison off)"))
    groups = tuple(_analyse_group(g, used) for g in _group(trials, tension_tol_n))
    return StiffnessExperiment(data.path, groups, tuple(segments), tuple(trials), tuple(notes),
                               used, source, float(window_s), float(settle_s))
