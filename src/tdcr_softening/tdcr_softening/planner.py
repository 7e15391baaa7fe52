"""Buckling-based active softening (Sec. V): from a commanded tip angle and stiffness to tendon
tension setpoints, and rate-limited ramps between them. Pure core: no ROS.

Principle (Sec. V.A-B): at a fixed tip angle theta_d, the tip stiffness falls quasi-linearly
with the total tendon tension T_d as the robot approaches its stability limit T_BP (Fig. 16).
So a desired stiffness K at theta_d is reached by choosing T_d on the curve K(T_d) and solving
inverse statics (eqs. (7)-(8)) for (T1, T2):

* :func:`stiffness_curve` computes K(T_d) at theta_d from the smallest T_d with both tensions
  >= 0 up to the stability limit ``margin * T_BP`` (inverse statics warm-started along T_d; the
  stiffness by default with the tensions held, what a tension-controlled rig shows, or with
  theta(L) held; the stability criterion at every point, the curve ends at the first unstable
  one);
* :func:`plan` picks T_d for a command and answers infeasible commands with the achievable
  range;
* :class:`SetpointRamp` moves the setpoints from the current ones to a plan with a per-tendon
  rate limit (N/s), through inverse-statics equilibria at intermediate (theta, T_d), so the
  path stays on the stable branch and never crosses the stability limit. Time is injected;
* :func:`shared_limit` is the one stability limit the softening node and the controller's
  guard share, and :func:`plan_within_limit` re-checks an active plan when that limit changes
  (re-planned to the largest T_d the new limit allows when it is beyond it).

Directions: the stiffness along the unit vector d = [cos a, sin a] of the base frame is
K_d = 1 / (d^T C d) with C the tip compliance; a = 0 gives the paper's K_xx, a = pi/2 its K_yy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from tdcr_model.design import RobotDesign
from tdcr_model.stability import stability
from tdcr_model.statics import InverseResult, inverse_statics, minimum_total_tension
from tdcr_model.stiffness import MODES, tip_stiffness

__all__ = ["SetpointRamp", "SofteningCommand", "SofteningPlan", "StabilityLimit",
           "StiffnessCurve", "plan", "plan_within_limit", "shared_limit", "stiffness_curve"]

#: default spacing of the K(T_d) curve (N)
CURVE_STEP_N = 0.25
#: default stability margin: T_d <= MARGIN * T_BP (shared with the controller's guard)
MARGIN = 0.95
#: the limit (fraction of T_BP) with allow_beyond_critical: the curve still ends at the first
#: configuration the stability criterion rejects
BEYOND_CRITICAL_MARGIN = 1.5


@dataclass(frozen=True)
class StabilityLimit:
    """The upper limit on T_d: ``margin`` x T_BP, or :data:`BEYOND_CRITICAL_MARGIN` x T_BP
    when ``allow_beyond_critical``; ``source`` says where the values come from."""

    margin: float
    allow_beyond_critical: bool
    source: str

    @property
    def factor(self) -> float:
        """The limit as a fraction of T_BP (-)."""
        return BEYOND_CRITICAL_MARGIN if self.allow_beyond_critical else self.margin


def shared_limit(own_margin: float, own_allow: bool,
                 controller: tuple[float, bool] | None = None,
                 controller_name: str = "the controller") -> StabilityLimit:
    """The one limit of the stack: the controller's live ``(critical_margin,
    allow_beyond_critical)`` when known, else the node's own parameters (standalone).

    Beyond the critical tension only when ``allow_beyond_critical`` is set for both: the
    controller's guard would reject such setpoints otherwise, and a controller allowing it does
    not make the softening node go there on its own.
    """
    if not (math.isfinite(own_margin) and 0.0 < own_margin <= 1.0):
        raise ValueError(f"critical_margin must be in (0, 1], got {own_margin!r}")
    if controller is None:
        return StabilityLimit(float(own_margin), bool(own_allow),
                              "own parameters (standalone: no controller values)")
    margin, allow = controller
    if not (math.isfinite(margin) and 0.0 < margin <= 1.0):
        raise ValueError(f"the controller's critical_margin must be in (0, 1], got {margin!r}")
    return StabilityLimit(float(margin), bool(own_allow) and bool(allow),
                          f"controller {controller_name}")


@dataclass(frozen=True)
class SofteningCommand:
    """A command: hold ``theta_d`` (rad) and reach ``stiffness`` (N/m) along the base-frame
    direction ``direction_rad`` (0: x0, pi/2: y0), or use ``total_tension`` (N) directly."""

    theta_d: float
    stiffness: float | None = None
    direction_rad: float = math.pi / 2
    total_tension: float | None = None

    def __post_init__(self):
        if not math.isfinite(self.theta_d):
            raise ValueError(f"tip_angle must be finite, got {self.theta_d!r}")
        if (self.stiffness is None) == (self.total_tension is None):
            raise ValueError("give either a stiffness or a total_tension")
        if self.stiffness is not None and not (math.isfinite(self.stiffness)
                                               and self.stiffness > 0):
            raise ValueError(f"stiffness must be a finite number > 0 N/m, got "
                             f"{self.stiffness!r}")
        if self.total_tension is not None and not (math.isfinite(self.total_tension)
                                                   and self.total_tension >= 0):
            raise ValueError(f"total_tension must be finite and >= 0 N, got "
                             f"{self.total_tension!r}")
        if not math.isfinite(self.direction_rad):
            raise ValueError(f"stiffness_direction must be finite, got {self.direction_rad!r}")


def directional_stiffness(compliance: np.ndarray, direction_rad: float) -> float:
    """K_d = 1 / (d^T C d) (N/m) for a force along d = [cos a, sin a]."""
    d = np.array([math.cos(direction_rad), math.sin(direction_rad)])
    c = float(d @ compliance @ d)
    return math.inf if c == 0.0 else 1.0 / c


@dataclass(frozen=True)
class StiffnessCurve:
    """K(T_d) at theta_d: ``total_tension`` (N, increasing), the compliance per point (m/N),
    the inverse-statics solutions (warm starts) and the limits of the curve."""

    design: RobotDesign
    theta_d: float
    mode: str
    total_tension: np.ndarray
    compliance: np.ndarray  # (N, 2, 2)
    solutions: tuple[InverseResult, ...] = field(repr=False)
    t_min: float = 0.0
    t_max: float = 0.0
    end_reason: str = ""

    def stiffness(self, direction_rad: float) -> np.ndarray:
        return np.array([directional_stiffness(c, direction_rad) for c in self.compliance])

    def achievable(self, direction_rad: float) -> tuple[float, float]:
        """(K_min, K_max) (N/m) along the direction over the curve."""
        k = self.stiffness(direction_rad)
        k = k[np.isfinite(k)]
        return (float(k.min()), float(k.max())) if k.size else (math.nan, math.nan)

    def nearest(self, total: float) -> InverseResult:
        k = int(np.argmin(np.abs(self.total_tension - total)))
        return self.solutions[k]


def stiffness_curve(design: RobotDesign, theta_d: float, *, margin: float = MARGIN,
                    mode: str = "fixed-tensions", friction_sign="pulling",
                    step_n: float = CURVE_STEP_N, t_max: float | None = None) -> StiffnessCurve:
    """The curve K(T_d) at ``theta_d`` from the minimum feasible T_d to ``margin * T_BP`` (or
    ``t_max``), ending earlier at the first configuration the stability criterion rejects."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if not math.isfinite(theta_d):
        raise ValueError(f"tip_angle must be finite, got {theta_d!r}")
    limit = margin * design.critical_tension_n if t_max is None else t_max
    if theta_d == 0.0:
        t_min = 0.0
        first = inverse_statics(design, 0.0, 0.0, friction_sign=friction_sign)
    else:
        first = minimum_total_tension(design, theta_d, friction_sign=friction_sign)
        t_min = first.total_tension
    empty = StiffnessCurve(design, theta_d, mode, np.zeros(0), np.zeros((0, 2, 2)), (), t_min,
                           limit)
    if not first.converged:
        return _replace(empty, end_reason=f"theta_d unreachable: {first.message}")
    if t_min > limit:
        return _replace(empty, end_reason=f"theta_d needs T_d >= {t_min:.3f} N, beyond the "
                                          f"stability limit {limit:.3f} N")
    n = max(2, math.ceil((limit - t_min) / step_n) + 1)
    totals, comps, sols = [], [], []
    prev, reason = first, "stability limit (margin)"
    for total in np.linspace(t_min, limit, n):
        r = prev if total == t_min else inverse_statics(design, theta_d, float(total),
                                                         y0=prev, friction_sign=friction_sign)
        if not r.converged:
            reason = f"inverse statics failed at {total:.3f} N: {r.message}"
            break
        if not stability(design, r.configuration).stable:
            reason = f"unstable beyond {totals[-1] if totals else t_min:.3f} N"
            break
        k = tip_stiffness(design, r.configuration, mode, theta_d)
        if not k.ok:
            reason = f"stiffness singular at {total:.3f} N"
            break
        totals.append(float(total))
        comps.append(k.compliance)
        sols.append(r)
        prev = r
    return StiffnessCurve(design, theta_d, mode, np.array(totals), np.array(comps), tuple(sols),
                          t_min, totals[-1] if totals else t_min, reason)


def _replace(curve: StiffnessCurve, **kw) -> StiffnessCurve:
    from dataclasses import replace

    return replace(curve, **kw)


@dataclass(frozen=True)
class SofteningPlan:
    """Setpoints that realise a command, or why not (``ok`` False; ``achievable`` gives the
    stiffness range (N/m) at theta_d along the command's direction)."""

    ok: bool
    message: str
    command: SofteningCommand
    total_tension: float = math.nan
    t1: float = math.nan
    t2: float = math.nan
    kxx: float = math.nan
    kyy: float = math.nan
    stiffness: float = math.nan
    stability_margin: float = math.nan
    achievable: tuple[float, float] = (math.nan, math.nan)
    solution: InverseResult | None = field(default=None, repr=False)


def plan(curve: StiffnessCurve, command: SofteningCommand, *, tolerance: float = 1e-4,
         ) -> SofteningPlan:
    """Pick T_d on the curve for the command and solve inverse statics there."""
    design = curve.design
    t_bp = design.critical_tension_n
    if curve.total_tension.size == 0:
        return SofteningPlan(False, f"command infeasible: {curve.end_reason}", command)
    direction = command.direction_rad
    kmin, kmax = curve.achievable(direction)
    if command.total_tension is not None:
        total = command.total_tension
        if total < curve.t_min - 1e-9 or total > curve.t_max + 1e-9:
            return SofteningPlan(False, f"total_tension {total:.3f} N outside the feasible "
                                        f"range [{curve.t_min:.3f}, {curve.t_max:.3f}] N at "
                                        f"theta_d = {command.theta_d:.4f} rad "
                                        f"({curve.end_reason})", command,
                                 achievable=(kmin, kmax))
        total = min(max(total, curve.t_min), curve.t_max)
    else:
        k_target = command.stiffness
        if not (kmin * (1 - 1e-9) <= k_target <= kmax * (1 + 1e-9)):
            return SofteningPlan(False, f"stiffness {k_target:.4g} N/m not achievable at "
                                        f"theta_d = {command.theta_d:.4f} rad along "
                                        f"{direction:.4f} rad: achievable range "
                                        f"[{kmin:.4g}, {kmax:.4g}] N/m for T_d in "
                                        f"[{curve.t_min:.3f}, {curve.t_max:.3f}] N",
                                 command, achievable=(kmin, kmax))
        total = _total_for_stiffness(curve, k_target, direction, tolerance)
    sol = inverse_statics(design, command.theta_d, total, y0=curve.nearest(total),
                          friction_sign=curve.solutions[0].configuration.friction_sign)
    if not sol.success:
        return SofteningPlan(False, f"inverse statics failed at T_d = {total:.4f} N: "
                                    f"{sol.message}", command, achievable=(kmin, kmax))
    k = tip_stiffness(design, sol.configuration, curve.mode, command.theta_d)
    return SofteningPlan(True, "ok", command, total, sol.t1, sol.t2, k.kxx, k.kyy,
                         directional_stiffness(k.compliance, direction), t_bp - total,
                         (kmin, kmax), sol)


def plan_within_limit(curve: StiffnessCurve, active: SofteningPlan) -> SofteningPlan:
    """An active plan checked against a curve of a new stability limit (same theta_d).

    Returns ``active`` itself when its T_d is still on the curve; otherwise a plan at the
    largest T_d the new limit allows (``curve.t_max``: for a stiffness command the lowest
    stiffness left, the nearest to the command since K falls with T_d), with a ``message``
    that says so; ``ok`` False when theta_d is not reachable under the new limit at all.
    """
    if curve.total_tension.size and active.total_tension <= curve.t_max + 1e-9:
        return active
    cmd = active.command
    why = (f"the active command (T_d = {active.total_tension:.3f} N) is beyond the new limit "
           f"({curve.end_reason})")
    if curve.total_tension.size == 0:
        return SofteningPlan(False, f"{why}; theta_d = {cmd.theta_d:.4f} rad is not reachable "
                                    "within it", cmd)
    p = plan(curve, SofteningCommand(cmd.theta_d, total_tension=curve.t_max,
                                     direction_rad=cmd.direction_rad))
    if not p.ok:
        return SofteningPlan(False, f"{why}; no plan at the limit: {p.message}", cmd)
    from dataclasses import replace

    return replace(p, message=f"{why}; re-planned to T_d = {p.total_tension:.3f} N (K = "
                              f"{p.stiffness:.4g} N/m along {cmd.direction_rad:.4f} rad)")


def _total_for_stiffness(curve: StiffnessCurve, k_target: float, direction: float,
                         tolerance: float) -> float:
    """T_d with K(T_d) = k_target: bracket on the curve, then solve with brentq."""
    k = curve.stiffness(direction)
    totals = curve.total_tension
    diff = k - k_target
    idx = np.nonzero(np.diff(np.sign(diff)) != 0)[0]
    if np.any(diff == 0.0):
        return float(totals[int(np.nonzero(diff == 0.0)[0][0])])
    if idx.size == 0:
        return float(totals[int(np.argmin(np.abs(diff)))])
    i = int(idx[0])
    lo, hi = float(totals[i]), float(totals[i + 1])
    design, theta_d = curve.design, curve.theta_d
    signs = curve.solutions[0].configuration.friction_sign
    warm = {"y": curve.solutions[i]}

    def f(total):
        r = inverse_statics(design, theta_d, total, y0=warm["y"], friction_sign=signs)
        if not r.converged:
            raise ValueError(f"inverse statics failed at {total} N")
        warm["y"] = r
        c = tip_stiffness(design, r.configuration, curve.mode, theta_d).compliance
        return directional_stiffness(c, direction) - k_target

    try:
        return float(brentq(f, lo, hi, xtol=1e-10, rtol=tolerance * 1e-3))
    except ValueError:
        # linear interpolation between the bracketing points
        return lo + (hi - lo) * diff[i] / (diff[i] - diff[i + 1])


class SetpointRamp:
    """Rate-limited setpoints from the current ones to a plan, through equilibria.

    The ramp interpolates (theta, T_d) from the start to the target and solves inverse statics
    at each intermediate point (raised to the smallest feasible T_d of that theta where the
    straight line dips below it), so every setpoint pair holds the robot on the inverse-statics
    branch below the stability limit (T_d never exceeds the larger of the two end values);
    neither tension changes faster than ``rate_n_per_s``. :meth:`advance` takes the elapsed
    time (injected).
    """

    def __init__(self, design: RobotDesign, start: tuple[float, float, float, float],
                 target: SofteningPlan, rate_n_per_s: float, friction_sign="pulling",
                 substeps: int = 200):
        if not (math.isfinite(rate_n_per_s) and rate_n_per_s > 0):
            raise ValueError(f"rate_n_per_s must be > 0, got {rate_n_per_s!r}")
        self.design = design
        self.rate = float(rate_n_per_s)
        self.friction_sign = friction_sign
        th0, tot0, t1_0, t2_0 = start
        th1, tot1 = target.command.theta_d, target.total_tension
        # the path of equilibria (theta, T_d) -> (T1, T2), solved once, warm-started
        self._path = [(t1_0, t2_0)]
        self._states = [(float(th0), float(tot0))]  # (theta, T_d) of each path point
        prev = None
        for s in np.linspace(0.0, 1.0, substeps + 1)[1:]:
            th = th0 + s * (th1 - th0)
            tot = tot0 + s * (tot1 - tot0)
            r = inverse_statics(design, th, tot, y0=prev, friction_sign=friction_sign)
            if r.converged and not r.feasible and th != 0.0:
                # below the smallest T_d for this theta: ride along that minimum instead
                m = minimum_total_tension(design, th, friction_sign=friction_sign)
                if m.success:
                    r = inverse_statics(design, th, m.total_tension * (1 + 1e-9) + 1e-9,
                                        y0=m, friction_sign=friction_sign)
            if not r.success:
                raise ValueError(f"no equilibrium on the ramp at theta = {th:.4f} rad, "
                                 f"T_d = {tot:.3f} N: {r.message}")
            self._path.append((r.t1, r.t2))
            self._states.append((float(th), float(r.t1 + r.t2)))
            prev = r
        self._path[-1] = (target.t1, target.t2)
        self._states[-1] = (float(th1), float(tot1))
        self._pos = 0.0  # position along the path in path-segment units
        self.setpoint = (float(t1_0), float(t2_0))

    @property
    def position(self) -> tuple[float, float]:
        """(theta (rad), T_d (N)) of the equilibrium the setpoints are at (interpolated between
        path points): the start of a ramp that takes over from this one."""
        k = min(math.floor(self._pos), len(self._states) - 1)
        if k == len(self._states) - 1:
            return self._states[-1]
        f = self._pos - k
        (a_th, a_t), (b_th, b_t) = self._states[k], self._states[k + 1]
        return a_th + f * (b_th - a_th), a_t + f * (b_t - a_t)

    @property
    def done(self) -> bool:
        return self._pos >= len(self._path) - 1

    def advance(self, dt_s: float) -> tuple[float, float]:
        """Move along the path by at most ``rate * dt`` per tendon; returns (T1, T2) in N."""
        if dt_s < 0 or not math.isfinite(dt_s):
            raise ValueError(f"dt_s must be finite and >= 0, got {dt_s!r}")
        budget = self.rate * dt_s
        t1, t2 = self.setpoint
        while not self.done:
            k = math.floor(self._pos)
            a, b = self._path[k], self._path[k + 1]
            # point at the current position on segment k
            f = self._pos - k
            cur = (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))
            need = max(abs(b[0] - cur[0]), abs(b[1] - cur[1]))
            if need <= budget:
                budget -= need
                self._pos = float(k + 1)
                t1, t2 = b
                continue
            seg = max(abs(b[0] - a[0]), abs(b[1] - a[1]))
            self._pos += budget / seg if seg > 0 else 1.0
            f = self._pos - k
            t1, t2 = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
            break
        self.setpoint = (float(t1), float(t2))
        return self.setpoint
