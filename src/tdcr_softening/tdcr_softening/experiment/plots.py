"""Figures of a stiffness experiment (Fig. 18 of the paper) and of tension tracking.

matplotlib is imported lazily, with the Agg backend (no screen needed). Each function writes
the figure (PNG or SVG by the suffix of ``path``) and returns the arrays drawn, so callers and
tests can check the data rather than the picture.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .stiffness import StiffnessExperiment
from .tracking import TendonTracking, TrackingAnalysis

__all__ = ["StiffnessFigureCurve", "plot_stiffness", "plot_tracking"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass(frozen=True)
class StiffnessFigureCurve:
    """The data of one total tension in the Fig. 18-like plot (displacements in m, offset of
    the fit removed): per weight ``forces_n``, ``mean_m``, ``min_m``, ``max_m``; the fitted
    line at ``line_forces_n`` -> ``fit_m`` and the model's line -> ``model_m`` (nan without
    a prediction)."""

    total_tension_n: float
    forces_n: np.ndarray
    mean_m: np.ndarray
    min_m: np.ndarray
    max_m: np.ndarray
    line_forces_n: np.ndarray
    fit_m: np.ndarray
    model_m: np.ndarray


def plot_stiffness(result: StiffnessExperiment, path, title: str | None = None,
                   ) -> list[StiffnessFigureCurve]:
    """Displacement along the force vs force per total tension: mean points, min/max band
    over the trials, fitted line and model (nonlinear prediction) line, all with the
    measured fit's offset removed as in the paper. Groups without a fit are left out."""
    plt = _pyplot()
    curves = []
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, g in enumerate(result.groups):
        if g.fit is None:
            continue
        off = g.fit.offset_m
        f = np.array([w.force_n for w in g.weights])
        mean = np.array([w.mean_m for w in g.weights]) - off
        lo = np.array([w.min_m for w in g.weights]) - off
        hi = np.array([w.max_m for w in g.weights]) - off
        line_f = np.array([0.0, float(f.max())])
        fit_line = g.fit.compliance * line_f
        pred = g.prediction
        if pred is not None and pred.fit is not None:
            model_line = pred.fit.compliance * line_f
        else:
            model_line = np.full(2, np.nan)
        c = colors[k % len(colors)]
        ax.fill_between(f, lo * 1e3, hi * 1e3, color=c, alpha=0.25, linewidth=0)
        ax.plot(f, mean * 1e3, "o", color=c, label=f"$T_t$ = {g.total_tension_n:.3g} N: "
                f"K = {g.fit.stiffness:.3g} N/m")
        ax.plot(line_f, fit_line * 1e3, "-", color=c, linewidth=2)
        if np.all(np.isfinite(model_line)):
            ax.plot(line_f, model_line * 1e3, "--", color=c,
                    label=f"model: K = {pred.stiffness_n_per_m:.3g} N/m")
        curves.append(StiffnessFigureCurve(g.total_tension_n, f, mean, lo, hi, line_f, fit_line,
                                     model_line))
    ax.set_xlabel("tip force $F_e$ (N)")
    ax.set_ylabel("displacement along the force (mm)")
    ax.set_title(title or "Tip displacement vs force (offset removed)")
    ax.grid(True, alpha=0.3)
    if curves:
        ax.legend(fontsize="small")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return curves


def plot_tracking(result: TrackingAnalysis, path, title: str | None = None,
                  ) -> list[TendonTracking]:
    """Setpoint (steps) and measured tension per tendon against time, one panel each; the
    data drawn is the analysis' own (one :class:`TendonTracking` per panel)."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(result.tendons), 1, figsize=(7.0, 2.6 * len(result.tendons)),
                             sharex=True, squeeze=False)
    curves = []
    for ax, td in zip(axes[:, 0], result.tendons, strict=True):
        ax.plot(td.measured_t_s, td.measured_n, ".", markersize=2, color="tab:blue",
                label="measured")
        ax.step(td.setpoint_t_s, td.setpoint_n, where="post", color="tab:red",
                label="setpoint")
        label = td.name
        if td.stats is not None:
            label += (f" (mean error {td.stats.mean_error_n:+.3g} N, max "
                      f"{td.stats.max_abs_error_n:.3g} N)")
        ax.set_title(label, fontsize="small")
        ax.set_ylabel("tension (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
        curves.append(td)
    axes[-1, 0].set_xlabel("time since the bag start (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(Path(path), dpi=100)
    plt.close(fig)
    return curves
