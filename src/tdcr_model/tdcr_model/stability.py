"""Elastic stability criterion, eqs. (9)-(11), and the Euler critical tip force.

The critical tendon tension T_BP of eqs. (12)-(13) is a property of the design,
:attr:`tdcr_model.design.RobotDesign.critical_tension_n`.

Criterion (after the optimal-control stability criterion for rods the paper uses): a
configuration is stable if the derivative of the tip boundary conditions g_Fn with respect to
the state ``x_s = [u(s), n(s)]`` at arc length s is full rank for every s in [0, L].

* n = 1, eq. (9): ``D(s) = diag(1/EI, 1, 1) dg_Fn/dx_s``; the state at s is perturbed and the
  rod is integrated from s to the tip (here with the exact variational equations rather than
  finite differences).
* n >= 2, eqs. (10)-(11): for s on subsegment i the tip conditions also depend on the
  downstream unknowns ``x_{i+1..n-1}``, which must keep the intermediate disk conditions
  ``c = [g_F,i+1 .. g_F,n-1]`` satisfied. With ``x* = [x_s, x_{i+1}, ..., x_{n-1}]`` and ``N`` an
  orthonormal basis of ker(dc/dx*): ``D(s) = diag(1/EI,1,1) (dg_Fn/dx*) N N^T [I_3; 0]``.
  (The product N N^T is the orthogonal projector onto the kernel, independent of the basis.)

``D(s) -> diag(1/EI, 1, 1)`` as s -> L, so its determinant is positive at the tip; the
configuration is stable when the determinant keeps that sign at all nodes (20 per subsegment
by default, as in the paper). A sign change marks a conjugate point (rank loss).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .design import RobotDesign
from .rod import flow, steps_for
from .shooting import ensure_compiled, residual_jacobian
from .statics import NO_FORCE, StaticsResult, TipForce, disk_states, friction_signs

__all__ = ["StabilityResult", "stability"]

#: Nodes per subsegment at which the criterion is evaluated (the paper uses 20).
NODES_PER_SEGMENT = 20


@dataclass(frozen=True)
class StabilityResult:
    """Outcome of the stability criterion.

    ``s`` (m) are the evaluation nodes, ``determinant`` det D(s) at each node (units
    1/(N m^2) * N^2 for the diag(1/EI, 1, 1) scaling), ``stable`` True if every determinant
    is positive (the tip's sign), ``first_sign_change_s`` the largest s at which the
    determinant has changed sign going from the tip towards the base (None if stable).
    """

    stable: bool
    s: np.ndarray
    determinant: np.ndarray
    first_sign_change_s: float | None
    message: str
    wall_time_s: float


def stability_matrices(design: RobotDesign, x, t1: float, t2: float,
                       tip_force: TipForce = NO_FORCE, friction_sign=1.0,
                       nodes_per_segment: int = NODES_PER_SEGMENT):
    """The matrices D(s) of eqs. (9)-(11) at the nodes; returns (s, D) with D (N, 3, 3)."""
    ensure_compiled()
    x = np.asarray(x, dtype=float)
    n, ell, ei = design.num_disks, design.segment_length_m, design.bending_stiffness
    rd, mu = design.hole_distance_m, design.friction_coefficient
    sg1, sg2 = friction_signs(friction_sign)
    fx, fy = tip_force.vector
    disks = disk_states(design, x)
    fix_th = np.ascontiguousarray(disks[:, 0])
    fix_px = np.ascontiguousarray(disks[:, 1])
    fix_py = np.ascontiguousarray(disks[:, 2])
    fix_um = np.ascontiguousarray(disks[:, 3])
    scale = np.diag([1.0 / ei, 1.0, 1.0])
    s_nodes, mats = [], []
    for i in range(n):
        if i == 0:
            th0 = px0 = py0 = 0.0
        else:
            th0, px0, py0 = disks[i - 1, 0], disks[i - 1, 1], disks[i - 1, 2]
        u_i, nx, ny = x[3 * i:3 * i + 3]
        for k in range(nodes_per_segment):
            s0 = k * ell / nodes_per_segment
            if s0 > 0.0:
                z = flow(th0, px0, py0, u_i, nx, ny, s0, ei, steps_for(u_i, nx, ny, s0, ei))
            else:
                z = np.array([th0, px0, py0, u_i])
            xs = np.concatenate([[z[3], nx, ny], x[3 * (i + 1):]])
            _, jac, _, _, _, _ = residual_jacobian(
                xs, i, s0, z[0], z[1], z[2], fix_th, fix_px, fix_py, fix_um, n, ell, ei,
                t1, t2, fx, fy, rd, mu, sg1, sg2, True)
            m = 3 * (n - i)
            g = jac[3 * (n - 1):, :m]
            if i < n - 1:
                c = jac[3 * i:3 * (n - 1), :m]
                basis = null_space(c)
                if basis.shape[1] != 3:
                    # the constraints lost rank: keep a 3-dimensional kernel estimate
                    _, _, vt = np.linalg.svd(c)
                    basis = vt[-3:].T
                d = g @ basis @ basis[:3, :].T  # eq. (10)-(11): G N N^T [I; 0]
            else:
                d = g[:, :3]  # eq. (9)
            s_nodes.append(i * ell + s0)
            mats.append(scale @ d)
    return np.array(s_nodes), np.array(mats)


def stability(design: RobotDesign, configuration: StaticsResult | None = None, *,
              x=None, t1: float | None = None, t2: float | None = None,
              tip_force: TipForce | None = None, friction_sign=None,
              nodes_per_segment: int = NODES_PER_SEGMENT) -> StabilityResult:
    """Evaluate the stability criterion of a configuration.

    Pass a :class:`~tdcr_model.statics.StaticsResult` or the raw state (x, t1, t2, tip_force).
    """
    t_start = time.perf_counter()
    if configuration is not None:
        x = configuration.x
        t1, t2 = configuration.tensions
        tip_force = configuration.tip_force
        friction_sign = configuration.friction_sign
    if x is None or t1 is None or t2 is None:
        raise ValueError("stability needs a configuration or x, t1 and t2")
    tip_force = NO_FORCE if tip_force is None else tip_force
    friction_sign = 1.0 if friction_sign is None else friction_sign
    if not isinstance(nodes_per_segment, int) or nodes_per_segment < 1:
        raise ValueError(f"nodes_per_segment must be an integer >= 1, got {nodes_per_segment!r}")
    x = np.asarray(x, dtype=float)
    if x.shape != (3 * design.num_disks,) or not np.all(np.isfinite(x)):
        raise ValueError(f"x must be {3 * design.num_disks} finite numbers")
    s, mats = stability_matrices(design, x, t1, t2, tip_force, friction_sign, nodes_per_segment)
    dets = np.linalg.det(mats)
    if not np.all(np.isfinite(dets)):
        return StabilityResult(False, s, dets, None, "determinant not finite",
                               time.perf_counter() - t_start)
    negative = np.nonzero(dets <= 0.0)[0]
    if negative.size == 0:
        return StabilityResult(True, s, dets, None, "stable: det D(s) > 0 for all s",
                               time.perf_counter() - t_start)
    s_change = float(s[negative[-1]])
    return StabilityResult(False, s, dets, s_change,
                           f"unstable: det D(s) changes sign at s = {s_change:.4g} m",
                           time.perf_counter() - t_start)


def euler_critical_tip_force(design: RobotDesign) -> float:
    """Critical axial tip force without tendon tension, EI (pi / (2L))^2 (N)."""
    return design.bending_stiffness * (math.pi / (2.0 * design.length_m))**2
