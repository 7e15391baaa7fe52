"""Bifurcation diagrams of a TDCR (the paper's Figs. 3-7 and 10-12) and their JSON form.

:func:`build_diagram` puts the pieces together the way the paper does (Sec. II.B):

1. the branch through the configuration continuous with the straight rod at the start of the
   range, followed in both directions (pseudo-arclength continuation, LP/BP detection and the
   stability criterion at every point);
2. branch switching at every branch point: each emanating direction (for a BP of multiplicity
   k, the k kernel directions and their pairwise combinations) is followed;
3. optionally, discovery of disconnected branches: multi-start forward statics from the paper's
   3^n 8^n initial guesses at chosen parameter values; every distinct configuration that lies on
   no branch yet is continued in both directions (and its branch points handled likewise).

A configuration found twice is recognised by correcting the branch's interpolated state at that
parameter value and comparing backbones (mean node distance below 1e-6 L).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .continuation import (
    ContinuationOptions,
    CorrectorError,
    PointData,
    ScaledProblem,
    branch_tangent,
    continue_branch,
    correct,
    start_on_direction,
    switch_directions,
)
from .design import RobotDesign
from .problems import FORWARD_PARAMETERS, INVERSE_PARAMETERS, ForwardProblem, InverseProblem
from .statics import TipForce, forward_statics, inverse_statics, sample_backbone

__all__ = ["BifurcationDiagram", "Branch", "Configuration", "SpecialPoint", "build_diagram"]

#: Two configurations are the same when their backbones differ by less than this fraction of L
#: (mean node distance). Converged solutions agree to ~1e-10 m; distinct ones differ by mm.
SAME_CONFIGURATION_FRACTION = 1e-6
FORMAT_VERSION = 1


@dataclass(frozen=True)
class SpecialPoint:
    """An LP or BP located on a branch: ``parameter`` (SI unit of the varied parameter),
    ``state`` (the problem's unknowns), ``theta_tip`` (rad), ``multiplicity`` (kernel
    dimension of a BP), ``branch`` (index in the diagram)."""

    kind: str
    parameter: float
    state: np.ndarray
    theta_tip: float
    multiplicity: int
    branch: int
    #: unit tangent of the branch there, in the continuation's scaled variables
    tangent: np.ndarray | None = None


@dataclass(frozen=True)
class Branch:
    """A branch as computed: points in arclength order with their parameter value, state,
    tip angle theta(L), tip position and stability (None where not evaluated)."""

    parameter: np.ndarray
    states: np.ndarray
    theta_tip: np.ndarray
    tip: np.ndarray
    stable: tuple
    end_reasons: tuple[str, str]
    origin: str
    special_points: tuple[SpecialPoint, ...] = ()

    @property
    def stability_changes(self) -> list[float]:
        """Parameter values (midpoints) where the stable flag flips between points."""
        out = []
        for k in range(len(self.stable) - 1):
            a, b = self.stable[k], self.stable[k + 1]
            if a is not None and b is not None and a != b:
                out.append(0.5 * (self.parameter[k] + self.parameter[k + 1]))
        return out


@dataclass(frozen=True)
class Configuration:
    """A configuration of the diagram at one parameter value."""

    branch: int
    parameter: float
    state: np.ndarray
    theta_tip: float
    stable: bool | None


@dataclass
class BifurcationDiagram:
    """Branches and special points of one diagram (save/load as JSON)."""

    design: RobotDesign
    problem: str  # "forward" or "inverse"
    vary: str
    fixed: dict
    bounds: tuple[float, float]
    branches: list[Branch]
    wall_time_s: float = 0.0
    notes: list[str] = field(default_factory=list)

    @property
    def special_points(self) -> list[SpecialPoint]:
        return [sp for b in self.branches for sp in b.special_points]

    def make_problem(self):
        return _make_problem(self.design, self.problem, self.vary, self.fixed)

    # ---------------------------------------------------------------- queries
    def configurations_at(self, value: float, stability: bool = True) -> list[Configuration]:
        """Every distinct configuration of the diagram at parameter ``value``: each crossing of
        a branch is corrected at that value and duplicates are removed."""
        problem = self.make_problem()
        S = ScaledProblem(problem)
        found: list[tuple[Configuration, np.ndarray]] = []
        for bi, br in enumerate(self.branches):
            for y in _crossings(S, br, value):
                bb = _backbone(self.design, self.problem, y)
                if any(_same(bb, other, self.design) for _, other in found):
                    continue
                mon = problem.monitor(y, value)
                st = problem.stable(y, value) if stability else None
                found.append((Configuration(bi, value, y, mon["theta_tip"], st), bb))
        return sorted((c for c, _ in found), key=lambda c: c.theta_tip)

    # ---------------------------------------------------------------- JSON
    def to_dict(self) -> dict:
        def arr(a):
            return np.asarray(a, dtype=float).tolist()

        return {
            "format": "tdcr-bifurcation-diagram", "version": FORMAT_VERSION,
            "design": self.design.to_dict(), "problem": self.problem, "vary": self.vary,
            "fixed": self.fixed, "bounds": list(self.bounds), "wall_time_s": self.wall_time_s,
            "notes": list(self.notes),
            "branches": [{
                "parameter": arr(b.parameter), "states": arr(b.states),
                "theta_tip": arr(b.theta_tip), "tip": arr(b.tip),
                "stable": list(b.stable), "end_reasons": list(b.end_reasons),
                "origin": b.origin,
                "special_points": [{
                    "kind": s.kind, "parameter": s.parameter, "state": arr(s.state),
                    "theta_tip": s.theta_tip, "multiplicity": s.multiplicity,
                    "branch": s.branch,
                    "tangent": None if s.tangent is None else arr(s.tangent)}
                    for s in b.special_points],
            } for b in self.branches],
        }

    @classmethod
    def from_dict(cls, data: dict) -> BifurcationDiagram:
        if data.get("format") != "tdcr-bifurcation-diagram":
            raise ValueError("not a tdcr bifurcation diagram (missing 'format')")
        if data.get("version") != FORMAT_VERSION:
            raise ValueError(f"unsupported diagram version {data.get('version')!r}")
        branches = []
        for b in data["branches"]:
            sps = tuple(SpecialPoint(s["kind"], float(s["parameter"]), np.asarray(s["state"]),
                                     float(s["theta_tip"]), int(s["multiplicity"]),
                                     int(s["branch"]),
                                     None if s.get("tangent") is None
                                     else np.asarray(s["tangent"]))
                        for s in b["special_points"])
            branches.append(Branch(np.asarray(b["parameter"]), np.asarray(b["states"]),
                                   np.asarray(b["theta_tip"]), np.asarray(b["tip"]),
                                   tuple(b["stable"]), tuple(b["end_reasons"]), b["origin"],
                                   sps))
        return cls(RobotDesign(**data["design"]), data["problem"], data["vary"], data["fixed"],
                   tuple(data["bounds"]), branches, float(data.get("wall_time_s", 0.0)),
                   list(data.get("notes", [])))

    def save(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict()))
        return path

    @classmethod
    def load(cls, path) -> BifurcationDiagram:
        return cls.from_dict(json.loads(Path(path).read_text()))


# --------------------------------------------------------------------------- helpers
def _make_problem(design, kind, vary, fixed):
    tip = TipForce(fixed.get("tip_force", 0.0), fixed.get("tip_angle", 0.0))
    sign = fixed.get("friction_sign", "pulling")
    if isinstance(sign, list):
        sign = tuple(sign)
    if kind == "forward":
        return ForwardProblem(design, vary, fixed.get("t1", 0.0), fixed.get("t2", 0.0), tip, sign)
    return InverseProblem(design, vary, fixed.get("theta_d", 0.0),
                          fixed.get("total_tension", 0.0), tip, sign)


def _backbone(design, kind, y):
    x = y if kind == "forward" else y[:3 * design.num_disks]
    return sample_backbone(design, x, 10).position


def _same(a: np.ndarray, b: np.ndarray, design: RobotDesign) -> bool:
    return float(np.mean(np.linalg.norm(a - b, axis=1))) < SAME_CONFIGURATION_FRACTION * \
        design.length_m


def _crossings(S: ScaledProblem, br: Branch, value: float) -> list[np.ndarray]:
    """States of the branch at parameter ``value``, corrected at that value."""
    out = []
    lam = br.parameter
    e = np.zeros(S.m + 1)
    e[-1] = 1.0
    for k in range(len(lam)):
        if lam[k] == value:
            hits = [(k, k, 0.0)]
        elif k + 1 < len(lam) and (lam[k] - value) * (lam[k + 1] - value) < 0:
            hits = [(k, k + 1, (value - lam[k]) / (lam[k + 1] - lam[k]))]
        else:
            continue
        for a, b, f in hits:
            y_guess = br.states[a] + f * (br.states[b] - br.states[a])
            try:
                z, _, _, _ = correct(S, S.z(y_guess, value), e, value / S.ls, 12)
            except CorrectorError:
                continue
            out.append(S.unz(z)[0])
    return out


def _to_branch(points: list[PointData], specials, ends, origin, index) -> Branch:
    lam = np.array([p.lam for p in points])
    states = np.array([p.y for p in points])
    th = np.array([p.monitor["theta_tip"] for p in points])
    tip = np.array([[p.monitor["tip_x"], p.monitor["tip_y"]] for p in points])
    sps = tuple(SpecialPoint(s.kind, float(s.lam), s.y.copy(), float(s.monitor["theta_tip"]),
                             int(s.multiplicity), index, s.tangent.copy()) for s in specials)
    return Branch(lam, states, th, tip, tuple(p.stable for p in points), ends, origin, sps)


# --------------------------------------------------------------------------- building
def build_diagram(design: RobotDesign, vary: str, bounds: tuple[float, float], *,
                  t1: float = 0.0, t2: float = 0.0, tip_force: float = 0.0,
                  tip_angle: float = 0.0, friction_sign="pulling", theta_d: float = 0.0,
                  total_tension: float = 0.0, discover: bool = False,
                  discover_at: list[float] | None = None,
                  options: ContinuationOptions | None = None, max_branches: int = 40,
                  switch_distance: float = 0.02,
                  progress: Callable[[str], None] | None = None) -> BifurcationDiagram:
    """Compute the bifurcation diagram of ``vary`` over ``bounds`` (see the module docstring).

    Forward parameters: ``tension-1``, ``tension-2``, ``tension-both``, ``tip-force``,
    ``disk-radius``, ``friction`` (fixed loads ``t1``, ``t2``, ``tip_force``/``tip_angle``);
    inverse parameters: ``total-tension``, ``theta`` (fixed ``theta_d`` / ``total_tension``).
    ``discover_at`` are the parameter values for multi-start discovery (default: 7/8 of the
    way through the range) when ``discover`` is set.
    """
    t_start = time.perf_counter()
    lo, hi = float(bounds[0]), float(bounds[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise ValueError(f"bounds must be finite with start < stop, got {bounds!r}")
    if vary in FORWARD_PARAMETERS:
        kind = "forward"
    elif vary in INVERSE_PARAMETERS:
        kind = "inverse"
    else:
        raise ValueError(f"vary must be one of "
                         f"{', '.join(FORWARD_PARAMETERS + INVERSE_PARAMETERS)}, got {vary!r}")
    if kind == "inverse" and discover:
        raise ValueError("discovery is available for forward statics parameters only")
    fixed = {"t1": t1, "t2": t2, "tip_force": tip_force, "tip_angle": tip_angle,
             "friction_sign": list(friction_sign) if isinstance(friction_sign, tuple)
             else friction_sign, "theta_d": theta_d, "total_tension": total_tension}
    problem = _make_problem(design, kind, vary, fixed)
    opts = options or ContinuationOptions()
    S = ScaledProblem(problem)
    diagram = BifurcationDiagram(design, kind, vary, fixed, (lo, hi), [])
    say = progress or (lambda _msg: None)

    def on_existing(y, lam) -> bool:
        bb = _backbone(design, kind, y)
        for br in diagram.branches:
            for yb in _crossings(S, br, lam):
                if _same(bb, _backbone(design, kind, yb), design):
                    return True
        return False

    def add_two_sided(y, lam, origin):
        runs = [continue_branch(problem, y, lam, d, (lo, hi), opts) for d in (+1.0, -1.0)]
        fwd, bwd = runs
        if not fwd.points or not bwd.points:
            failed = fwd if not fwd.points else bwd
            diagram.notes.append(f"{origin}: {failed.end_reason}")
            return
        nb = len(bwd.points) - 1
        points = list(reversed(bwd.points[1:])) + fwd.points
        specials = [_shift(s, nb - 1 - s.index, reverse=True) for s in bwd.special] + \
                   [_shift(s, s.index + nb) for s in fwd.special]
        diagram.branches.append(_to_branch(points, specials, (bwd.end_reason, fwd.end_reason),
                                           origin, len(diagram.branches)))
        say(f"branch {len(diagram.branches) - 1} ({origin}): {len(points)} points")

    def add_one_sided(y, lam, direction, origin):
        run = continue_branch(problem, y, lam, direction, (lo, hi), opts)
        if len(run.points) < 2:
            return
        diagram.branches.append(_to_branch(run.points, run.special, ("branch point",
                                                                     run.end_reason),
                                           origin, len(diagram.branches)))
        say(f"branch {len(diagram.branches) - 1} ({origin}): {len(run.points)} points")

    # 1. the branch of the straight rod's continuation
    y0 = _start_state(design, kind, problem, lo)
    if y0 is None:
        diagram.notes.append(f"no start configuration at {vary} = {lo:g}")
    else:
        add_two_sided(y0, lo, "start")

    handled_bp: set[tuple[int, int]] = set()
    discovered = False
    while True:
        # 2. branch switching at every new branch point
        progressed = False
        for bi in range(len(diagram.branches)):
            for si, sp in enumerate(diagram.branches[bi].special_points):
                if sp.kind != "BP" or (bi, si) in handled_bp:
                    continue
                handled_bp.add((bi, si))
                progressed = True
                tangent = sp.tangent if sp.tangent is not None else _tangent_at(S, sp)
                for d in switch_directions(problem, sp.state, sp.parameter, tangent):
                    if len(diagram.branches) >= max_branches:
                        break
                    try:
                        y1, l1 = start_on_direction(problem, sp.state, sp.parameter, d,
                                                    switch_distance, opts)
                    except CorrectorError:
                        continue
                    if not (lo <= l1 <= hi) or on_existing(y1, l1):
                        continue
                    add_one_sided(y1, l1, d, f"branch point at {sp.parameter:.6g}")
        if progressed:
            continue
        # 3. discovery of disconnected branches, once
        if discover and not discovered and kind == "forward":
            discovered = True
            from .discovery import discover as multi_start

            values = discover_at if discover_at else [lo + 0.875 * (hi - lo)]
            for value in values:
                (a, b, fx, fy, _, _), _ = problem.loads(value)
                tf = TipForce.from_vector(fx, fy)
                found = multi_start(problem.design_at(value), a, b, tf,
                                    friction_sign=problem.signs, stability=False)
                say(f"discovery at {value:g}: {found.count} distinct configurations")
                for cfg in found.configurations:
                    if len(diagram.branches) >= max_branches:
                        break
                    if not on_existing(cfg.x, value):
                        add_two_sided(cfg.x, value, f"discovery at {value:g}")
            continue
        break
    diagram.wall_time_s = time.perf_counter() - t_start
    return diagram


def _shift(s, index, reverse=False):
    s2 = type(s)(s.kind, s.lam, s.y, -s.tangent if reverse else s.tangent, index,
                 s.multiplicity, s.monitor)
    return s2


def _tangent_at(S: ScaledProblem, sp: SpecialPoint) -> np.ndarray:
    _, A = S.lin(S.z(sp.state, sp.parameter))
    return branch_tangent(A, None)


def _start_state(design, kind, problem, lam):
    if kind == "forward":
        (t1, t2, fx, fy, _, _), _ = problem.loads(lam)
        r = forward_statics(problem.design_at(lam), max(t1, 0.0), max(t2, 0.0),
                            TipForce.from_vector(fx, fy), friction_sign=problem.signs)
        return r.x if r.converged else None
    theta_d, total = problem.targets(lam)
    r = inverse_statics(design, theta_d, max(total, 0.0), problem.tip_force,
                        friction_sign=problem.signs)
    return r.y if r.converged else None
