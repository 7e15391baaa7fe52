"""Calibration of design parameters from measured backbones (Sec. III.C, IV.C).

The paper calibrates E and r_d on the 1-disk prototype and mu on the 2-disk prototype so that
the model matches the measured shapes at known tensions. :func:`calibrate` fits any subset of
the RobotDesign fields by Levenberg-Marquardt (``scipy.optimize.least_squares``, method "lm") on
the node positions: residuals are model minus measured node positions (m) at s_k = k L / N for
every measurement, the model's nodes from forward statics at the measured tensions
(warm-started per measurement). Reported: the fitted values, their standard uncertainties from
the Gauss-Newton covariance ``s^2 (J^T J)^-1`` with ``s^2 = |r|^2 / (m - p)``, and the paper's
error metrics before and after.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .design import RobotDesign
from .shape import ShapeErrors, shape_errors
from .statics import NO_FORCE, TipForce, forward_statics, sample_backbone

__all__ = ["CalibrationResult", "Measurement", "calibrate", "model_nodes"]

FITTABLE = ("length_m", "hole_distance_m", "youngs_modulus_pa", "second_moment_m4",
            "friction_coefficient")
#: scale of a parameter whose initial value is 0 (friction)
ZERO_SCALE = {"friction_coefficient": 0.1}


@dataclass(frozen=True)
class Measurement:
    """Tensions (N) and the measured nodes (N + 1, 2) in m, base node first."""

    t1: float
    t2: float
    nodes: np.ndarray
    tip_force: TipForce = NO_FORCE


@dataclass(frozen=True)
class CalibrationResult:
    success: bool
    message: str
    design: RobotDesign
    values: dict
    std: dict
    rms_m: float
    before: tuple[ShapeErrors, ...] = field(repr=False)
    after: tuple[ShapeErrors, ...] = field(repr=False)
    evaluations: int = 0

    def summary(self) -> dict:
        def agg(errs):
            return {"tip_m": float(np.mean([e.tip_m for e in errs])),
                    "shape_m": float(np.mean([e.shape_m for e in errs])),
                    "orientation_rad": float(np.mean([abs(e.orientation_rad) for e in errs]))}

        return {"values": self.values, "std": self.std, "rms_m": self.rms_m,
                "before": agg(self.before), "after": agg(self.after)}


def model_nodes(design: RobotDesign, x, num_nodes: int) -> np.ndarray:
    """Model backbone positions (N + 1, 2) at s_k = k L / N of the configuration ``x``."""
    bb = sample_backbone(design, x, 200)
    s = np.linspace(0.0, design.length_m, num_nodes + 1)
    return np.column_stack([np.interp(s, bb.s, bb.position[:, 0]),
                            np.interp(s, bb.s, bb.position[:, 1])])


def calibrate(design: RobotDesign, measurements, fit=("youngs_modulus_pa", "hole_distance_m"),
              friction_sign="pulling", max_evaluations: int = 200) -> CalibrationResult:
    """Fit the fields ``fit`` of ``design`` (its values are the initial guess)."""
    fit = tuple(fit)
    for name in fit:
        if name not in FITTABLE:
            raise ValueError(f"cannot fit {name!r}; choose from {', '.join(FITTABLE)}")
    meas = list(measurements)
    if not meas:
        raise ValueError("measurements must not be empty")
    for k, m in enumerate(meas):
        nodes = np.asarray(m.nodes, dtype=float)
        if nodes.ndim != 2 or nodes.shape[1] < 2 or nodes.shape[0] < 3:
            raise ValueError(f"measurement {k}: nodes must be an (N + 1, 2) array, N >= 2")
        if not np.all(np.isfinite(nodes)):
            raise ValueError(f"measurement {k}: nodes must be finite")
    scale = np.array([getattr(design, n) or ZERO_SCALE.get(n, 1.0) for n in fit])
    warm: list = [None] * len(meas)

    def design_of(p) -> RobotDesign:
        return design.with_overrides(**{n: float(v) for n, v in zip(fit, p * scale,
                                                                   strict=True)})

    def predictions(d: RobotDesign):
        out = []
        for k, m in enumerate(meas):
            r = forward_statics(d, m.t1, m.t2, m.tip_force, x0=warm[k],
                                friction_sign=friction_sign)
            if not r.converged:
                r = forward_statics(d, m.t1, m.t2, m.tip_force, friction_sign=friction_sign)
            if not r.converged:
                return None
            warm[k] = r
            out.append(model_nodes(d, r.x, np.asarray(m.nodes).shape[0] - 1))
        return out

    def residual(p):
        try:
            d = design_of(p)
        except ValueError:
            return np.full(sum(2 * (np.asarray(m.nodes).shape[0] - 1) for m in meas), 1.0)
        pred = predictions(d)
        if pred is None:
            return np.full(sum(2 * (np.asarray(m.nodes).shape[0] - 1) for m in meas), 1.0)
        return np.concatenate([(q[1:] - np.asarray(m.nodes, dtype=float)[1:, :2]).ravel()
                               for q, m in zip(pred, meas, strict=True)])

    before_pred = predictions(design)
    if before_pred is None:
        raise ValueError("forward statics fails at the initial design")
    before = tuple(shape_errors(np.asarray(m.nodes)[:, :2], q)
                   for q, m in zip(before_pred, meas, strict=True))
    sol = least_squares(residual, np.ones(len(fit)), method="lm", x_scale=1.0,
                        diff_step=1e-7, max_nfev=max_evaluations)
    fitted = design_of(sol.x)
    after_pred = predictions(fitted)
    after = tuple(shape_errors(np.asarray(m.nodes)[:, :2], q)
                  for q, m in zip(after_pred, meas, strict=True)) if after_pred else ()
    r = sol.fun
    dof = max(1, r.size - len(fit))
    s2 = float(r @ r) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        std = np.sqrt(np.clip(np.diag(cov), 0.0, None)) * scale
    except np.linalg.LinAlgError:
        std = np.full(len(fit), math.inf)
    values = {n: float(getattr(fitted, n)) for n in fit}
    return CalibrationResult(bool(sol.success), str(sol.message), fitted, values,
                             {n: float(v) for n, v in zip(fit, std, strict=True)},
                             float(math.sqrt(float(r @ r) / r.size)), before, after,
                             int(sol.nfev))
