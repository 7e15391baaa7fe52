"""Discrete PI tension control per tendon and the setpoint validator (pure: no rclpy).

The rig controls each tendon's tension with a PI loop at 20 Hz (the paper, Sec. II.C). One
:class:`TensionPI` per tendon computes the motor duty (-1..1, positive pulls the tendon) from the
tension setpoint and the measured tension (N):

    e_k = T_set,k - T_meas,k
    u_k = ff * T_set,k + kp * (b T_set,k - T_meas,k) + I_k     (feed-forward + P + I)
    I_k+1 = I_k + ki * e_k * dt_k                        (only while it does not wind up)
    duty_k = rate_limit(saturate(u_k))

* **Setpoint weight** ``b`` (0..1] of the proportional term (a two-degree-of-freedom PI): a
  setpoint step enters the P term at ``b`` of its size, which reduces the step response's
  overshoot (the PI zero) without changing how disturbances are rejected; ``b = 1`` is the
  plain PI.

* **Anti-windup** by conditional integration (clamping): the integrator does not grow while the
  output is saturated (or rate limited) in the direction the error pushes it; it is also bounded
  to the duty range.
* **Output saturation** to ``[duty_min, duty_max]`` and a **rate limit** ``duty_rate_per_s``.
* **Bumpless start**: after :meth:`TensionPI.reset` with the duty currently applied (e.g. the
  start-up ramp's), the first update sets the integrator so the output continues from that duty.
* **Feed-forward** ``ff`` (duty per N, e.g. 1 / stall tension at full duty): optional (0 = off).

**Both tendons together** (:class:`TensionPairPI`, what the node runs): the two tendons are
coupled through the robot. Their paths share the backbone, so the common mode (both tensions
together, ``T1 + T2``) is as stiff as the tendons themselves while the differential mode
(``T1 - T2``, which bends the robot) is compliant: on the paper's 2-disk robot a tendon path
shortens by c = 0.78 mm per N of ``T1 - T2`` against 0.05 mm/N of tendon stretch, so with the
motors' back-EMF damping the differential mode is ~30x slower (time constant ~1.2 s against
~0.04 s). Independent per-tendon PIs must keep their gain low for the fast common mode and then
settle a differential step (tendon 1 2 -> 15 N, tendon 2 held at 2 N) in several seconds.
:class:`TensionPairPI` therefore applies the PI law to the common and differential errors,

    e_c = (e_1 + e_2) / 2,    e_d = (e_1 - e_2) / 2        (and the same for T_set, T_meas)
    u_1 = ff T_set,1 + kp (b T_set,c - T_meas,c) + I_c + kp_d (b_d T_set,d - T_meas,d) + I_d
    u_2 = ff T_set,2 + kp (b T_set,c - T_meas,c) + I_c - kp_d (b_d T_set,d - T_meas,d) - I_d

with their own gains (``kp``/``ki``/``setpoint_weight`` for the common mode,
``kp_differential``/``ki_differential``/``setpoint_weight_differential`` for the differential
one); with equal gains and weights this is exactly two independent per-tendon PIs
(``u_j = ff T_set,j + kp (b T_set,j - T_meas,j) + I_j``). Saturation and the rate limit act per
tendon on the duty; a mode's integrator is held while a limited duty would be pushed further
by it. The configured gains (config/tension_controller.yaml) split the modes (differential
0.2/0.8 with b_d = 0.7: the coupled step settles in ~1.4 s with ~1 % overshoot over 0-30 ms
of loop latency, where b_d = 1 overshoots by up to 13 %).

Time is injected: :meth:`TensionPI.update` takes ``dt_s``; nothing here reads a clock.

:class:`SetpointValidator` rejects setpoints that are not finite, negative, above the hard limit
(default 45 N, below the motors' 50 N), or whose total exceeds ``margin`` x T_BP (the critical
tension of the design, eq. (13)) unless ``allow_beyond_critical``; the last good setpoint stays in
force and every rejection has a reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

__all__ = ["PIGains", "PIState", "SetpointValidator", "TensionPI", "TensionPairPI", "Validation"]

#: Default per-tendon hard tension limit (N): below the motors' 50 N, as the driver's.
HARD_LIMIT_N = 45.0
#: Default fraction of T_BP the total setpoint may reach.
CRITICAL_MARGIN = 0.95


def _real(name: str, value, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or not (low <= v <= high):
        raise ValueError(f"{name} must be finite and in [{low}, {high}], got {value!r}")
    return v


def _time_step(dt_s) -> float:
    """``dt_s`` (s) as a float, finite and > 0 (ValueError naming it otherwise)."""
    dt = _real("dt_s", dt_s, 0.0)
    if dt <= 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    return dt


@dataclass(frozen=True)
class PIGains:
    """Gains and limits of one tendon's PI loop.

    Attributes
    ----------
    kp : float
        Proportional gain (duty per N), >= 0 (of the common mode in :class:`TensionPairPI`).
    ki : float
        Integral gain (duty per N s), >= 0 (of the common mode in :class:`TensionPairPI`).
    kp_differential, ki_differential : float or None
        Gains of the differential mode in :class:`TensionPairPI` (duty per N, per N s), >= 0;
        None = ``kp`` / ``ki`` (independent per-tendon PIs). :class:`TensionPI` ignores them.
    setpoint_weight : float
        Weight b in (0, 1] of the setpoint in the proportional term (1 = plain PI); of the
        common mode in :class:`TensionPairPI`.
    setpoint_weight_differential : float or None
        b of the differential mode in :class:`TensionPairPI`; None = ``setpoint_weight``.
    feed_forward : float
        Feed-forward gain (duty per N of setpoint), >= 0; 0 switches it off.
    duty_min, duty_max : float
        Output saturation, -1 <= duty_min <= 0 <= duty_max <= 1.
    duty_rate_per_s : float
        Largest change of the duty per second (1/s), > 0 (``inf`` = no rate limit).
    """

    kp: float = 0.02
    ki: float = 0.08
    feed_forward: float = 0.0
    duty_min: float = -0.5
    duty_max: float = 1.0
    duty_rate_per_s: float = 2.0
    kp_differential: float | None = None
    ki_differential: float | None = None
    setpoint_weight: float = 1.0
    setpoint_weight_differential: float | None = None

    def __post_init__(self) -> None:
        _real("kp", self.kp, 0.0)
        _real("ki", self.ki, 0.0)
        for name in ("kp_differential", "ki_differential"):
            if getattr(self, name) is not None:
                _real(name, getattr(self, name), 0.0)
        for name in ("setpoint_weight", "setpoint_weight_differential"):
            v = getattr(self, name)
            if v is not None and (_real(name, v, 0.0, 1.0) <= 0.0):
                raise ValueError(f"{name} must be in (0, 1], got {v!r}")
        _real("feed_forward", self.feed_forward, 0.0)
        _real("duty_min", self.duty_min, -1.0, 0.0)
        _real("duty_max", self.duty_max, 0.0, 1.0)
        rate = self.duty_rate_per_s
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or math.isnan(rate) \
                or rate <= 0.0:
            raise ValueError(f"duty_rate_per_s must be > 0 (inf allowed), got {rate!r}")

    def with_overrides(self, **changes) -> PIGains:
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    @property
    def differential(self) -> tuple[float, float]:
        """(kp, ki) of the differential mode (the common-mode gains when not set)."""
        kp = self.kp if self.kp_differential is None else self.kp_differential
        ki = self.ki if self.ki_differential is None else self.ki_differential
        return float(kp), float(ki)

    @property
    def differential_weight(self) -> float:
        """b of the differential mode (the common mode's when not set)."""
        b = self.setpoint_weight if self.setpoint_weight_differential is None \
            else self.setpoint_weight_differential
        return float(b)


@dataclass(frozen=True)
class PIState:
    """What one update did (for the ``~/state`` record)."""

    setpoint_n: float = 0.0
    measured_n: float = 0.0
    error_n: float = 0.0
    """setpoint - measured (N)."""
    integrator: float = 0.0
    """The integral term (duty)."""
    feed_forward: float = 0.0
    """The feed-forward term (duty)."""
    command: float = 0.0
    """The duty sent, after saturation and rate limit."""
    saturated: bool = False
    """The command was limited (the integrator did not grow: anti-windup)."""


class TensionPI:
    """Discrete PI controller of one tendon's tension (see the module docstring)."""

    def __init__(self, gains: PIGains | None = None) -> None:
        self.gains = gains or PIGains()
        self._integrator = 0.0
        self._command = 0.0
        self._bumpless = True
        self.state = PIState()

    @property
    def command(self) -> float:
        """The last duty output."""
        return self._command

    @property
    def integrator(self) -> float:
        return self._integrator

    def set_gains(self, gains: PIGains) -> None:
        """New gains, bumpless: the integrator is re-based so the output does not jump."""
        self.gains = gains
        self._bumpless = True

    def reset(self, command: float = 0.0) -> None:
        """Restart from ``command`` (the duty applied now): the next update is bumpless."""
        g = self.gains
        self._command = min(max(_real("command", command, -1.0, 1.0), g.duty_min), g.duty_max)
        self._integrator = 0.0
        self._bumpless = True
        self.state = PIState(command=self._command)

    def update(self, setpoint_n: float, measured_n: float, dt_s: float) -> float:
        """One control step of the tendon.

        Parameters
        ----------
        setpoint_n, measured_n : float
            Tension setpoint and measurement (N), finite.
        dt_s : float
            Time since the previous update (s), > 0.

        Returns
        -------
        float
            The duty in ``[duty_min, duty_max]`` (positive pulls).
        """
        sp = _real("setpoint_n", setpoint_n)
        meas = _real("measured_n", measured_n)
        dt = _time_step(dt_s)
        g = self.gains
        error = sp - meas
        ff = g.feed_forward * sp
        p_term = g.kp * (g.setpoint_weight * sp - meas)
        if self._bumpless:
            # choose the integrator so that u equals the duty applied now
            self._integrator = min(max(self._command - ff - p_term, g.duty_min), g.duty_max)
            self._bumpless = False
        u = ff + p_term + self._integrator
        duty = _limited_duty(u, self._command, g, dt)
        limited = duty != u
        # conditional integration: no growth while the output is held back in that direction
        if not (limited and (u - duty) * error > 0.0):
            self._integrator = min(max(self._integrator + g.ki * error * dt, g.duty_min),
                                   g.duty_max)
        self._command = duty
        self.state = PIState(setpoint_n=sp, measured_n=meas, error_n=error,
                             integrator=self._integrator, feed_forward=ff, command=duty,
                             saturated=limited)
        return duty


def _limited_duty(u: float, previous: float, g: PIGains, dt: float) -> float:
    """The output ``u`` saturated to ``[duty_min, duty_max]`` and rate limited: at most
    ``duty_rate_per_s * dt`` away from the ``previous`` duty."""
    sat = min(max(u, g.duty_min), g.duty_max)
    step = g.duty_rate_per_s * dt
    return min(max(sat, previous - step), previous + step)


def _check_pair(name: str, values) -> tuple[float, float]:
    try:
        a, b = values
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (tendon_1, tendon_2), got {values!r}") from None
    return _real(f"{name}[0]", a), _real(f"{name}[1]", b)


class TensionPairPI:
    """PI control of both tendons in common/differential coordinates (module docstring).

    ``update(setpoints_n, measured_n, dt_s) -> (duty_1, duty_2)``; :attr:`states` holds a
    :class:`PIState` per tendon, its ``integrator`` being the tendon's share ``I_c +/- I_d``.
    """

    #: Sign of the differential mode in each tendon's duty.
    _SIGN = (1.0, -1.0)

    def __init__(self, gains: PIGains | None = None) -> None:
        self.gains = gains or PIGains()
        self._integrators = [0.0, 0.0]  # common, differential
        self._commands = [0.0, 0.0]
        self._bumpless = True
        self.states = (PIState(), PIState())

    @property
    def commands(self) -> tuple[float, float]:
        """The last duty outputs."""
        return self._commands[0], self._commands[1]

    @property
    def integrators(self) -> tuple[float, float]:
        """Each tendon's integral term (duty): ``I_c + I_d``, ``I_c - I_d``."""
        ic, idf = self._integrators
        return ic + idf, ic - idf

    def set_gains(self, gains: PIGains) -> None:
        """New gains, bumpless: the integrators are re-based so the outputs do not jump."""
        self.gains = gains
        self._bumpless = True

    def reset(self, commands=(0.0, 0.0)) -> None:
        """Restart from the duties applied now: the next update is bumpless."""
        g = self.gains
        c = _check_pair("commands", commands)
        self._commands = [min(max(v, g.duty_min), g.duty_max) for v in c]
        self._integrators = [0.0, 0.0]
        self._bumpless = True
        self.states = tuple(PIState(command=v) for v in self._commands)

    def update(self, setpoints_n, measured_n, dt_s: float) -> tuple[float, float]:
        """One control step of both tendons.

        Parameters
        ----------
        setpoints_n, measured_n : (float, float)
            Tension setpoints and measurements (N) of tendon_1 and tendon_2, finite.
        dt_s : float
            Time since the previous update (s), > 0.

        Returns
        -------
        (float, float)
            The duties of tendon_1 and tendon_2, each in ``[duty_min, duty_max]``.
        """
        sp = _check_pair("setpoints_n", setpoints_n)
        meas = _check_pair("measured_n", measured_n)
        dt = _time_step(dt_s)
        g = self.gains
        kp_d, ki_d = g.differential
        err = (sp[0] - meas[0], sp[1] - meas[1])
        e_c, e_d = 0.5 * (err[0] + err[1]), 0.5 * (err[0] - err[1])
        ff = (g.feed_forward * sp[0], g.feed_forward * sp[1])
        # proportional terms on the weighted setpoints (b, b_d) of each mode
        p_c = g.kp * 0.5 * (g.setpoint_weight * (sp[0] + sp[1]) - (meas[0] + meas[1]))
        p_d = kp_d * 0.5 * (g.differential_weight * (sp[0] - sp[1]) - (meas[0] - meas[1]))
        if self._bumpless:
            # integrators such that both outputs equal the duties applied now
            rest = [self._commands[j] - ff[j] - p_c - self._SIGN[j] * p_d for j in range(2)]
            self._integrators = [0.5 * (rest[0] + rest[1]), 0.5 * (rest[0] - rest[1])]
            self._bumpless = False
        i_c, i_d = self._integrators
        u = [ff[j] + p_c + i_c + self._SIGN[j] * (p_d + i_d) for j in range(2)]
        duty = [_limited_duty(u[j], self._commands[j], g, dt) for j in range(2)]
        excess = [u[j] - duty[j] for j in range(2)]  # > 0: held back from above
        limited = [excess[j] != 0.0 for j in range(2)]

        # conditional integration per mode: hold it while a limited duty would be pushed
        # further in the direction it is held back
        def pushes(mode_sign, error):
            return any(limited[j] and excess[j] * mode_sign[j] * error > 0.0 for j in range(2))

        bound = max(abs(g.duty_min), abs(g.duty_max))
        if not pushes((1.0, 1.0), e_c):
            self._integrators[0] = min(max(i_c + g.ki * e_c * dt, g.duty_min), g.duty_max)
        if not pushes(self._SIGN, e_d):
            self._integrators[1] = min(max(i_d + ki_d * e_d * dt, -bound), bound)
        self._commands = duty
        shares = self.integrators
        self.states = tuple(
            PIState(setpoint_n=sp[j], measured_n=meas[j], error_n=err[j],
                    integrator=shares[j], feed_forward=ff[j], command=duty[j],
                    saturated=limited[j]) for j in range(2))
        return duty[0], duty[1]


@dataclass(frozen=True)
class Validation:
    """Outcome of :meth:`SetpointValidator.validate`: ``setpoint`` is the one in force."""

    accepted: bool
    reason: str
    setpoint: tuple[float, float]


class SetpointValidator:
    """Checks tension setpoints (T1, T2) in N and keeps the last good one.

    Parameters
    ----------
    critical_tension_n : float
        T_BP of the design (N), eq. (13), > 0.
    hard_limit_n : float
        Largest setpoint per tendon (N).
    margin : float
        The total T1 + T2 may reach ``margin * critical_tension_n``, in (0, 1].
    allow_beyond_critical : bool
        Permit totals above that (the softening experiments come close to T_BP on purpose).
    initial : (float, float)
        The setpoint in force before any was accepted.
    """

    def __init__(self, critical_tension_n: float, hard_limit_n: float = HARD_LIMIT_N,
                 margin: float = CRITICAL_MARGIN, allow_beyond_critical: bool = False,
                 initial: tuple[float, float] = (0.0, 0.0)) -> None:
        self.critical_tension_n = _real("critical_tension_n", critical_tension_n, 0.0)
        if self.critical_tension_n <= 0.0:
            raise ValueError(f"critical_tension_n must be > 0, got {critical_tension_n!r}")
        self.hard_limit_n = _real("hard_limit_n", hard_limit_n, 0.0)
        self.margin = _real("margin", margin, 0.0, 1.0)
        if self.margin <= 0.0:
            raise ValueError(f"margin must be in (0, 1], got {margin!r}")
        self.allow_beyond_critical = bool(allow_beyond_critical)
        self.setpoint = (float(initial[0]), float(initial[1]))
        self.rejections = 0
        self.last_reason = ""

    @property
    def total_limit_n(self) -> float:
        return self.margin * self.critical_tension_n

    def check(self, t1: float, t2: float) -> str:
        """The reason (T1, T2) would be rejected, or '' when it is acceptable."""
        values = []
        for name, v in (("tendon_1", t1), ("tendon_2", t2)):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                return f"{name} setpoint is not a number: {v!r}"
            v = float(v)
            if not math.isfinite(v):
                return f"{name} setpoint is not finite: {v!r}"
            if v < 0.0:
                return f"{name} setpoint {v:g} N is negative (tendons only pull)"
            if v > self.hard_limit_n:
                return f"{name} setpoint {v:g} N is above the hard limit {self.hard_limit_n:g} N"
            values.append(v)
        total = values[0] + values[1]
        if total > self.total_limit_n and not self.allow_beyond_critical:
            return (f"total setpoint {total:g} N is above {self.margin:g} x T_BP = "
                    f"{self.total_limit_n:.3f} N (T_BP = {self.critical_tension_n:.3f} N; "
                    f"set allow_beyond_critical to cross it)")
        return ""

    def validate(self, t1: float, t2: float) -> Validation:
        """Accept (T1, T2) or keep the previous setpoint; counts rejections."""
        reason = self.check(t1, t2)
        if reason:
            self.rejections += 1
            self.last_reason = reason
            return Validation(False, reason, self.setpoint)
        self.setpoint = (float(t1), float(t2))
        return Validation(True, "accepted", self.setpoint)

    def force(self, setpoint: tuple[float, float]) -> None:
        """Set the setpoint in force without checks (the controller's own pretension)."""
        self.setpoint = (float(setpoint[0]), float(setpoint[1]))
