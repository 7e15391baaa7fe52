"""Continuation problems of the TDCR model: forward statics (eq. (6)) and inverse statics
(eq. (8)) with one varied parameter, behind the :class:`~tdcr_model.continuation.
ContinuationProblem` protocol.

Varied parameters (the names of ``tdcr-model sweep`` / ``bifurcation --vary``):

* ``tension-1``: lam = T1 (T2 fixed); ``tension-2``: lam = T2 (T1 fixed);
* ``tension-both``: lam = T_t with T1 = T2 = T_t / 2;
* ``tip-force``: lam = F_e at the fixed angle phi (base frame);
* ``disk-radius``: lam = r_d (m); ``friction``: lam = mu (>= 0; the sign of mu' is the
  problem's friction sign, eq. (4));
* inverse statics: ``total-tension`` (lam = T_d at fixed theta_d) and ``theta`` (lam = theta_d).
"""

from __future__ import annotations

import math

import numpy as np

from .design import RobotDesign
from .shooting import N_PARAMS
from .stability import stability
from .statics import (
    HOLE_COLLISION_FRACTION,
    RESIDUAL_TOL,
    TENSION_TOL,
    TipForce,
    disk_states,
    forward_row_scale,
    friction_signs,
    inverse_row_scale,
    shooting_residual,
)

__all__ = ["FORWARD_PARAMETERS", "INVERSE_PARAMETERS", "ForwardProblem", "InverseProblem"]

FORWARD_PARAMETERS = ("tension-1", "tension-2", "tension-both", "tip-force", "disk-radius",
                      "friction")
INVERSE_PARAMETERS = ("total-tension", "theta")


def _chord_vectors(design: RobotDesign, x: np.ndarray, rd: float) -> np.ndarray:
    """Vectors A_{j,i} - A_{j,i-1} (2, n, 2) between consecutive tendon holes."""
    disks = disk_states(design, x)
    n = design.num_disks
    out = np.zeros((2, n, 2))
    for j, sig in enumerate((1.0, -1.0)):
        prev = np.array([sig * rd, 0.0])
        for i in range(n):
            th, px, py = disks[i, 0], disks[i, 1], disks[i, 2]
            hole = np.array([px + sig * rd * math.cos(th), py + sig * rd * math.sin(th)])
            out[j, i] = hole - prev
            prev = hole
    return out


class _Base:
    """What both problems share: the varied parameter's check, the tip force, the scales."""

    design: RobotDesign
    stability_nodes: int = 20
    boundary_name = "negative tension"

    def __init__(self, design: RobotDesign, vary: str, allowed: tuple[str, ...],
                 tip_force: TipForce | None, size: int):
        if vary not in allowed:
            raise ValueError(f"vary must be one of {', '.join(allowed)}, got {vary!r}")
        self.design = design
        self.vary = vary
        self.tip_force = tip_force or TipForce()
        self.size = size
        # typical magnitudes: 1/ell for the curvatures, T_BP for the forces and tensions
        t_bp = design.critical_tension_n
        ys = np.full(size, t_bp)
        ys[0:3 * design.num_disks:3] = 1.0 / design.segment_length_m
        self.y_scale = ys
        self.tol = RESIDUAL_TOL * max(1.0, 2.0 * t_bp)

    def stop_reason(self, previous: dict | None, current: dict) -> str | None:
        return self._collision(previous, current)

    def boundary(self, monitor) -> float:
        """>= 0 while both tensions are >= 0 (the continuation ends where it crosses 0)."""
        t1, t2 = monitor["tensions"]
        return min(t1, t2) + TENSION_TOL * max(1.0, t1 + t2)

    def _collision(self, previous: dict | None, current: dict) -> str | None:
        ell = self.design.segment_length_m
        c = current["chords"]
        if np.min(np.linalg.norm(c, axis=-1)) < 1e-3 * HOLE_COLLISION_FRACTION * ell:
            return "tendon holes coincide"
        if previous is not None:
            dots = np.sum(previous["chords"] * c, axis=-1)
            if np.any(dots < 0):
                return "tendon holes collide"
        return None


class ForwardProblem(_Base):
    """Forward statics g_F(x; lam) = 0 with one varied parameter (see module docstring).

    ``t1, t2`` and ``tip_force`` are the fixed values (the varied one is ignored);
    ``friction_sign`` as in :func:`tdcr_model.statics.forward_statics` (a string resolves with
    the bend direction of the fixed tensions; pass numbers for a definite sign).
    """

    def __init__(self, design: RobotDesign, vary: str, t1: float = 0.0, t2: float = 0.0,
                 tip_force: TipForce | None = None, friction_sign="pulling"):
        super().__init__(design, vary, FORWARD_PARAMETERS, tip_force, 3 * design.num_disks)
        self.t1, self.t2 = float(t1), float(t2)
        bend = 1.0 if (vary != "tension-2" and (vary == "tension-1" or t1 >= t2)) else -1.0
        self.signs = friction_signs(friction_sign, bend)
        self.row_scale = forward_row_scale(design)
        self.lam_scale = {"disk-radius": design.hole_distance_m,
                          "friction": 0.1}.get(vary, design.critical_tension_n)

    # parameter map -------------------------------------------------------------
    def loads(self, lam: float):
        """(t1, t2, fx, fy, rd, mu) at lam and d/dlam of the same (as PARAMS order)."""
        t1, t2 = self.t1, self.t2
        mag, ang = self.tip_force.magnitude_n, self.tip_force.angle_rad
        rd, mu = self.design.hole_distance_m, self.design.friction_coefficient
        d = np.zeros(N_PARAMS)
        if self.vary == "tension-1":
            t1, d[0] = lam, 1.0
        elif self.vary == "tension-2":
            t2, d[1] = lam, 1.0
        elif self.vary == "tension-both":
            t1 = t2 = lam / 2.0
            d[0] = d[1] = 0.5
        elif self.vary == "tip-force":
            mag = lam
            d[2], d[3] = math.cos(ang), math.sin(ang)
        elif self.vary == "disk-radius":
            rd, d[4] = lam, 1.0
        else:
            mu, d[5] = lam, 1.0
        return (t1, t2, mag * math.cos(ang), mag * math.sin(ang), rd, mu), d

    def design_at(self, lam: float) -> RobotDesign:
        if self.vary == "disk-radius":
            return self.design.with_overrides(hole_distance_m=lam)
        if self.vary == "friction":
            return self.design.with_overrides(friction_coefficient=max(lam, 0.0))
        return self.design

    def parameter_of(self, t1: float, t2: float, tip_force: TipForce) -> float:
        """The value of the varied parameter for given loads (for the design parameters, the
        design's own value)."""
        return {"tension-1": t1, "tension-2": t2, "tension-both": t1 + t2,
                "tip-force": tip_force.magnitude_n, "disk-radius": self.design.hole_distance_m,
                "friction": self.design.friction_coefficient}[self.vary]

    # protocol ------------------------------------------------------------------
    def linearize(self, y, lam):
        (t1, t2, fx, fy, rd, mu), d = self.loads(lam)
        res, jac, _, _, _, _ = shooting_residual(self.design, y, t1, t2, fx, fy, self.signs,
                                                 True, rd, mu)
        m = self.size
        return res, jac[:, :m], jac[:, m:] @ d

    def residual(self, y, lam):
        (t1, t2, fx, fy, rd, mu), _ = self.loads(lam)
        return shooting_residual(self.design, y, t1, t2, fx, fy, self.signs, False, rd, mu)[0]

    def monitor(self, y, lam) -> dict:
        (t1, t2, fx, fy, rd, mu), _ = self.loads(lam)
        _, _, tip, _, tens, _ = shooting_residual(self.design, y, t1, t2, fx, fy, self.signs,
                                                  False, rd, mu)
        return {"theta_tip": float(tip[0]), "tip_x": float(tip[1]), "tip_y": float(tip[2]),
                "tensions": (t1, t2), "segment_tensions": tens,
                "chords": _chord_vectors(self.design, y, rd)}

    def stable(self, y, lam):
        (t1, t2, fx, fy, _, _), _ = self.loads(lam)
        return stability(self.design_at(lam), x=y, t1=t1, t2=t2,
                         tip_force=TipForce.from_vector(fx, fy), friction_sign=self.signs,
                         nodes_per_segment=self.stability_nodes).stable


class InverseProblem(_Base):
    """Inverse statics g_I(y; lam) = 0, y = [x, T1, T2], varying T_d (``total-tension``) at
    fixed theta_d, or theta_d (``theta``) at fixed T_d. Ends where a tension would turn
    negative."""

    def __init__(self, design: RobotDesign, vary: str, theta_d: float = 0.0,
                 total_tension: float = 0.0, tip_force: TipForce | None = None,
                 friction_sign="pulling"):
        super().__init__(design, vary, INVERSE_PARAMETERS, tip_force, 3 * design.num_disks + 2)
        self.theta_d, self.total_tension = float(theta_d), float(total_tension)
        self.signs = friction_signs(friction_sign, 1.0 if theta_d <= 0 else -1.0)
        self.row_scale = inverse_row_scale(design)
        self.lam_scale = design.critical_tension_n if vary == "total-tension" else 1.0

    def targets(self, lam: float) -> tuple[float, float]:
        """(theta_d (rad), T_d (N)) at the parameter value ``lam``: the varied one is lam, the
        other the problem's fixed value."""
        if self.vary == "total-tension":
            return self.theta_d, lam
        return lam, self.total_tension

    def linearize(self, y, lam):
        theta_d, total = self.targets(lam)
        n3 = self.size - 2
        fx, fy = self.tip_force.vector
        res, jac, tip, dtip, _, _ = shooting_residual(self.design, y[:n3], y[n3], y[n3 + 1],
                                                      fx, fy, self.signs, True)
        r = np.concatenate([res, [tip[0] - theta_d, y[n3] + y[n3 + 1] - total]])
        J = np.zeros((self.size, self.size))
        J[:n3, :n3] = jac[:, :n3]
        J[:n3, n3:] = jac[:, n3:n3 + 2]
        J[n3, :n3] = dtip[0, :n3]
        J[n3 + 1, n3:] = 1.0
        r_lam = np.zeros(self.size)
        r_lam[n3 if self.vary == "theta" else n3 + 1] = -1.0
        return r, J, r_lam

    def monitor(self, y, lam) -> dict:
        n3 = self.size - 2
        fx, fy = self.tip_force.vector
        _, _, tip, _, tens, _ = shooting_residual(self.design, y[:n3], y[n3], y[n3 + 1], fx,
                                                  fy, self.signs, False)
        return {"theta_tip": float(tip[0]), "tip_x": float(tip[1]), "tip_y": float(tip[2]),
                "tensions": (float(y[n3]), float(y[n3 + 1])), "segment_tensions": tens,
                "chords": _chord_vectors(self.design, y[:n3], self.design.hole_distance_m)}

    def stable(self, y, lam):
        n3 = self.size - 2
        return stability(self.design, x=y[:n3], t1=float(y[n3]), t2=float(y[n3 + 1]),
                         tip_force=self.tip_force, friction_sign=self.signs,
                         nodes_per_segment=self.stability_nodes).stable
