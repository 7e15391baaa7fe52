"""The scripted stiffness experiment of Sec. V.C as a plan of steps (pure: no rclpy).

The experiment (Fig. 16-18): at a tip angle theta_d and a total tension T_t set through the
softening node (inverse statics, eqs. (7)-(8)), calibrated weights (2, 5, 7, 10, 12, 15 g) are
hung at the tip over a pulley, pulling along a base-frame direction (default -y0); the tip
displacement along the force against the force gives K (Fig. 18). Each configuration is
repeated ``trials`` times, with a return to the straight robot (theta_d = 0 at a low total
tension) after each repetition.

:func:`experiment_steps` lists what the runner (:mod:`tdcr_softening.cli.experiment`)
does, in order, so the sequence follows the bag contract of
:mod:`tdcr_softening.experiment.data`: a configuration is commanded and allowed to settle
*before* the unloaded (zero) ``tip_force`` message that starts a trial; each load is one
``tip_force`` message held for at least ``settle_s + window_s``; the weight is taken off (a
zero message) before the setpoints change again. :func:`resolve_totals` turns the command
line's tension list (numbers, ``min`` = the minimum feasible total tension at theta_d plus a
margin) into total tensions checked against the planner's feasible range.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from tdcr_model.design import RobotDesign

from ..planner import MARGIN, StiffnessCurve, stiffness_curve
from .stiffness import PAPER_WEIGHTS_G, weight_force_n

__all__ = ["DEFAULT_DIRECTION_RAD", "DEFAULT_THETA_D", "DEFAULT_TOTALS", "MIN_MARGIN_N",
           "Configure", "ExperimentPlan", "Load", "Straight", "Unload", "experiment_steps",
           "parse_total", "resolve_totals", "tip_drift_m", "tracking_settled"]

LOG = logging.getLogger(__name__)

#: The paper's tip angle of the stiffness experiment (rad).
DEFAULT_THETA_D = -math.pi / 4
#: The paper's tension levels: the minimum feasible one, 13 and 17 N (Fig. 16c).
DEFAULT_TOTALS = ("min", "13", "17")
#: Weights pull along -y0 (rad, base frame): hung over a pulley below the tip.
DEFAULT_DIRECTION_RAD = -math.pi / 2
#: ``min`` is the minimum feasible total tension plus this (N), so that the slack tendon
#: keeps a small positive tension the controller can hold under load and noise.
MIN_MARGIN_N = 0.2
#: Straight configuration between repetitions: theta_d = 0 at this total tension (N).
STRAIGHT_TOTAL_N = 2.0
#: A first statics solve may exceed its time limit while numba compiles: solved this often.
CURVE_ATTEMPTS = 2


def parse_total(text: str) -> tuple[str, float]:
    """``("min", margin_offset)`` for ``min`` / ``min+0.5``, ``("value", T)`` for a number (N).

    Raises ValueError naming the bad entry.
    """
    t = str(text).strip().lower()
    if t.startswith("min"):
        rest = t[3:]
        if not rest:
            return "min", 0.0
        try:
            extra = float(rest)
        except ValueError:
            raise ValueError(f"total tension {text!r}: expected min, min+X or a number "
                             "(N)") from None
        if not math.isfinite(extra):
            raise ValueError(f"total tension {text!r}: the offset must be finite")
        return "min", extra
    try:
        value = float(t)
    except ValueError:
        raise ValueError(f"total tension {text!r}: expected min, min+X or a number (N)") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"total tension {text!r} must be finite and > 0 N")
    return "value", value


def feasible_curve(design: RobotDesign, theta_d: float, margin: float = MARGIN,
                   friction_sign="pulling") -> StiffnessCurve:
    """The planner's K(T_d) curve at theta_d (its ``t_min``/``t_max`` are the feasible range
    the softening node accepts), solved again when a first solve ran out of time."""
    curve = stiffness_curve(design, theta_d, margin=margin, friction_sign=friction_sign)
    for _ in range(CURVE_ATTEMPTS - 1):
        if curve.total_tension.size:
            break
        LOG.debug("stiffness curve at %.4f rad empty (%s): solving again", theta_d,
                  curve.end_reason)
        curve = stiffness_curve(design, theta_d, margin=margin, friction_sign=friction_sign)
    return curve


def resolve_totals(entries: Sequence[str], curve: StiffnessCurve,
                   min_margin_n: float = MIN_MARGIN_N) -> list[float]:
    """Total tensions (N) of the entries (see :func:`parse_total`) on ``curve``.

    ``min`` is ``curve.t_min + min_margin_n`` (``min+X``: plus X more). Raises ValueError when
    the curve is empty (theta_d unreachable) or an entry lies outside ``[t_min, t_max]``, with
    the feasible range in the message.
    """
    if not entries:
        raise ValueError("tensions: give at least one total tension")
    if not (math.isfinite(min_margin_n) and min_margin_n >= 0):
        raise ValueError(f"min_margin_n must be finite and >= 0, got {min_margin_n!r}")
    if curve.total_tension.size == 0:
        raise ValueError(f"theta_d = {curve.theta_d:.4f} rad: no feasible total tension "
                         f"({curve.end_reason})")
    out = []
    for entry in entries:
        kind, value = parse_total(entry)
        total = curve.t_min + min_margin_n + value if kind == "min" else value
        if not (curve.t_min - 1e-9 <= total <= curve.t_max + 1e-9):
            raise ValueError(f"total tension {entry} = {total:.3f} N is outside the feasible "
                             f"range [{curve.t_min:.3f}, {curve.t_max:.3f}] N at theta_d = "
                             f"{curve.theta_d:.4f} rad ({curve.end_reason})")
        out.append(float(total))
    return out


@dataclass(frozen=True)
class ExperimentPlan:
    """What to run: tip angle (rad), total tensions (N), weights (g) pulling along
    ``direction_rad`` (base frame), repetitions, the hold per load (``settle_s`` + the
    measured ``window_s``, s), the straight configuration between repetitions."""

    theta_d: float = DEFAULT_THETA_D
    totals_n: tuple[float, ...] = ()
    weights_g: tuple[float, ...] = PAPER_WEIGHTS_G
    direction_rad: float = DEFAULT_DIRECTION_RAD
    trials: int = 3
    settle_s: float = 2.0
    window_s: float = 2.0
    straight_total_n: float = STRAIGHT_TOTAL_N
    straight_hold_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("theta_d", "direction_rad"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if not self.totals_n or not all(math.isfinite(t) and t > 0 for t in self.totals_n):
            raise ValueError(f"totals_n must be finite tensions > 0 N, got {self.totals_n!r}")
        if not self.weights_g or not all(math.isfinite(w) and w > 0 for w in self.weights_g):
            raise ValueError(f"weights_g must be finite masses > 0 g, got {self.weights_g!r}")
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 1:
            raise ValueError(f"trials must be an integer >= 1, got {self.trials!r}")
        for name in ("settle_s", "straight_total_n", "straight_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not (math.isfinite(self.window_s) and self.window_s > 0):
            raise ValueError(f"window_s must be finite and > 0, got {self.window_s!r}")

    @property
    def hold_s(self) -> float:
        """Shortest hold of a load: the analysis needs ``settle_s + window_s``."""
        return self.settle_s + self.window_s

    def force_n(self, mass_g: float) -> tuple[float, float]:
        """Tip force (N, base frame) of a weight of ``mass_g`` grams along the direction."""
        f = weight_force_n(mass_g)
        return (f * math.cos(self.direction_rad), f * math.sin(self.direction_rad))


@dataclass(frozen=True, kw_only=True)
class _Step:
    """What every step knows: the total tension of its configuration (N) and its repetition
    (from 1)."""

    total_tension_n: float
    trial: int


@dataclass(frozen=True, kw_only=True)
class Configure(_Step):
    """Command theta_d (rad) at the total tension (MODE_TOTAL_TENSION) and wait until it
    settled."""

    theta_d: float


@dataclass(frozen=True, kw_only=True)
class Unload(_Step):
    """Publish a zero tip force. ``reference``: the unloaded start of a trial (held like a
    load); otherwise the weight is taken off before the configuration changes."""

    reference: bool


@dataclass(frozen=True, kw_only=True)
class Load(_Step):
    """Hang ``mass_g`` (publish its tip force ``force_n``) and hold it."""

    mass_g: float
    force_n: tuple[float, float]


@dataclass(frozen=True, kw_only=True)
class Straight(_Step):
    """Return to the straight robot (theta_d = 0 at ``total_tension_n``) between repetitions,
    for ``hold_s``."""

    hold_s: float


Step = Configure | Unload | Load | Straight


def experiment_steps(plan: ExperimentPlan) -> Iterator[Step]:
    """The steps in order: per total tension (increasing as given) and repetition, configure,
    the unloaded reference, the weights in increasing mass, the weight off, straight."""
    weights = sorted(plan.weights_g)
    for total in plan.totals_n:
        for trial in range(1, plan.trials + 1):
            yield Configure(theta_d=plan.theta_d, total_tension_n=total, trial=trial)
            yield Unload(reference=True, total_tension_n=total, trial=trial)
            for w in weights:
                yield Load(mass_g=float(w), force_n=plan.force_n(w), total_tension_n=total,
                           trial=trial)
            yield Unload(reference=False, total_tension_n=total, trial=trial)
            yield Straight(total_tension_n=plan.straight_total_n, hold_s=plan.straight_hold_s,
                           trial=trial)


def tracking_settled(times_s, measured_n, target_n, now_s: float, window_s: float,
                     tol_n: float, min_samples: int = 10) -> bool:
    """Both tendons' mean measured tension over the last ``window_s`` within ``tol_n`` of
    ``target_n`` (at least ``min_samples`` readings in the window)."""
    t = np.asarray(times_s, dtype=float)
    m = np.asarray(measured_n, dtype=float).reshape(-1, 2)
    sel = t >= now_s - window_s
    if int(np.count_nonzero(sel)) < min_samples:
        return False
    err = m[sel].mean(axis=0) - np.asarray(target_n, dtype=float)
    return bool(np.all(np.abs(err) < tol_n))


def tip_drift_m(times_s, tips_m, now_s: float, window_s: float, min_samples: int = 6) -> float:
    """How far the tip moved within the last ``window_s``: the distance (m) between the mean
    positions of the window's second and first halves; nan with fewer than ``min_samples``."""
    t = np.asarray(times_s, dtype=float)
    p = np.asarray(tips_m, dtype=float).reshape(-1, 2)
    sel = t >= now_s - window_s
    if int(np.count_nonzero(sel)) < min_samples:
        return math.nan
    t, p = t[sel], p[sel]
    late = t >= now_s - 0.5 * window_s
    if not late.any() or late.all():
        return math.nan
    return float(np.linalg.norm(p[late].mean(axis=0) - p[~late].mean(axis=0)))
