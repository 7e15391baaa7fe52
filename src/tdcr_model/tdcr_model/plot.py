"""Plots of bifurcation diagrams as in the paper's Figs. 3, 6, 10 and 11 (matplotlib).

Left: theta(L) against the varied parameter, stable portions blue, unstable red, special
points as red stars (LP / BP labels). Right: the robot shapes of chosen configurations in the
base frame (backbone, disks and tendons), the frame and signs of README "Frames and sign
conventions". matplotlib is imported here only (Agg backend, no screen needed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .diagram import BifurcationDiagram, Configuration
from .statics import disk_states, sample_backbone

__all__ = ["plot_diagram"]

STABLE_COLOR = "tab:blue"
UNSTABLE_COLOR = "tab:red"
UNKNOWN_COLOR = "0.5"
PARAMETER_LABELS = {
    "tension-1": "$T_1$ (N)", "tension-2": "$T_2$ (N)", "tension-both": "$T_t$ (N)",
    "tip-force": "$F_e$ (N)", "disk-radius": "$r_d$ (m)", "friction": r"$\mu$ (-)",
    "total-tension": "$T_d$ (N)", "theta": r"$\theta_d$ (rad)",
}


def _color(stable):
    if stable is None:
        return UNKNOWN_COLOR
    return STABLE_COLOR if stable else UNSTABLE_COLOR


def plot_diagram(diagram: BifurcationDiagram, path, shapes_at: float | None = None,
                 title: str | None = None) -> Path:
    """Write the diagram (PNG or SVG by the suffix of ``path``); with ``shapes_at`` also the
    robot shapes of every configuration at that parameter value. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    configs: list[Configuration] = diagram.configurations_at(shapes_at) if shapes_at is not None \
        else []
    ncols = 2 if configs else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6.0 * ncols, 4.5), squeeze=False)
    ax = axes[0, 0]
    for br in diagram.branches:
        lam, th = br.parameter, br.theta_tip
        for k in range(len(lam) - 1):
            st = br.stable[k] if br.stable[k] == br.stable[k + 1] else None
            ax.plot(lam[k:k + 2], th[k:k + 2], color=_color(st), lw=1.5)
    labelled: list[tuple[float, float]] = []
    for sp in diagram.special_points:
        ax.plot(sp.parameter, sp.theta_tip, marker="*", color="red", ms=12, mec="k", mew=0.5)
        key = (round(sp.parameter, 3), round(sp.theta_tip, 3))
        if key in labelled:  # the same point reached from several branches: label it once
            continue
        label = sp.kind if sp.multiplicity == 1 else f"{sp.kind} (x{sp.multiplicity})"
        ax.annotate(f"{label} {sp.parameter:.4g}", (sp.parameter, sp.theta_tip),
                    textcoords="offset points", xytext=(5, 5 + 11 * len(labelled)),
                    fontsize=8)
        labelled.append(key)
    if shapes_at is not None:
        ax.axvline(shapes_at, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel(PARAMETER_LABELS.get(diagram.vary, diagram.vary))
    ax.set_ylabel(r"$\theta(L)$ (rad)")
    ax.plot([], [], color=STABLE_COLOR, label="stable")
    ax.plot([], [], color=UNSTABLE_COLOR, label="unstable")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title or f"{diagram.problem} statics, varying {diagram.vary}", fontsize=10)
    if configs:
        _plot_shapes(axes[0, 1], diagram, configs)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _plot_shapes(ax, diagram: BifurcationDiagram, configs: list[Configuration]) -> None:
    design = diagram.design
    n3 = 3 * design.num_disks
    rd = design.hole_distance_m
    for k, cfg in enumerate(configs):
        x = cfg.state[:n3]
        bb = sample_backbone(design, x, 40).position
        color = _color(cfg.stable)
        ax.plot(bb[:, 0], bb[:, 1], color=color, lw=2, label=f"{k + 1}: θ(L) = "
                f"{cfg.theta_tip:+.2f}")
        disks = disk_states(design, x)
        prev = {1: np.array([rd, 0.0]), -1: np.array([-rd, 0.0])}
        for th, px, py, _ in disks:
            xb = np.array([np.cos(th), np.sin(th)])
            p = np.array([px, py])
            ax.plot(*np.array([p - rd * xb, p + rd * xb]).T, color="k", lw=1)
            for sig in (1, -1):
                hole = p + sig * rd * xb
                ax.plot(*np.array([prev[sig], hole]).T, color="0.6", lw=0.8)
                prev[sig] = hole
        ax.annotate(str(k + 1), bb[-1], fontsize=8)
    ax.plot([-rd, rd], [0, 0], color="k", lw=2)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_0$ (m)")
    ax.set_ylabel("$y_0$ (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"configurations at {PARAMETER_LABELS.get(diagram.vary, diagram.vary)} = "
                 f"{configs[0].parameter:g}", fontsize=10)
