"""The tendon rig as a plant model for the simulator (pure: no rclpy).

Per tendon j (1, 2), from the motor command to the measured tension:

* **DC gear motor** driven by the duty ``d_j`` in [-1, 1] (positive pulls): armature voltage
  ``V = d V_s``, current ``i = (V - k_e N w) / R`` (the armature inductance is neglected: its
  time constant L/R ~ 1 ms is far below the loop's), output torque ``eta N k_t i`` at the gear's
  output shaft (speed ``w``, angle ``phi``; ``eta`` applied in both directions of power flow).
* **Gear friction** at the output: Coulomb friction smoothed by ``tanh(w / w_s)`` plus viscous
  friction. The smoothing removes stick-slip (a documented simplification): at rest the
  friction is zero, so the stall tension is exactly ``eta N k_t V_s d / (R r_p)``. The rig's
  gears are back-drivable; ``MotorParams.self_locking`` models one that is not (a worm gear
  or a brake): the output then never turns backwards unless the duty is negative.
* **Pulley** of radius ``r_p``: the tendon is wound up by ``q = r_p phi``.
* **Tendon compliance** ``k_s`` (N/m) in series with **the robot**: the take-up goes into the
  tendon's elongation and into the change of its path through the robot,
  ``q_j = T_j / k_s + s_j(T1, T2, f_e)`` with ``s_j = l_j(0, 0) - l_j(T1, T2, f_e)`` the
  shortening of tendon j's path. ``l_j`` is the sum of the straight chords between the tendon's
  holes ``A_{j,i} = p(s_i) -/+ r_d x_b(s_i)`` (eq. (3); base holes at ``(+/- r_d, 0)``) of the
  forward statics of :mod:`tdcr_model` at the simulated tensions and tip force.
  **Approximation** (:class:`TendonPaths`): ``s`` is linear in T1 - T2 with the robot's
  small-deflection compliance from the frictionless statics, plus a tip-force offset from the
  full statics (solved every ``statics_period_s``, default 20 ms, at the current tensions),
  low-pass filtered, and linearised in the tensions about them (its gradient by forward
  differences of the full statics), so the tensions are solved implicitly with the loaded
  robot's compliance. A slack tendon (``q_j < s_j``) carries no tension. The robot is
  quasi-static (its
  dynamics are much faster than the motors').
* **Force sensor and amplifier**: the sensor sees the tension at the base; the PMX-like
  amplifier filters it with a first-order low-pass (cut-off ``sensor_cutoff_hz``) and the reading
  has white noise of standard deviation ``sensor_noise_n`` (default 0.05 N), drawn from a seeded
  generator, so the simulation is deterministic given the seed and the command sequence.

Integration: semi-implicit Euler on (w, phi) with the fixed step ``substep_s`` (1 ms); the
tensions are solved implicitly from the take-ups at every substep (Newton, 2 unknowns).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from tdcr_model.design import PRESETS, RobotDesign
from tdcr_model.statics import NO_FORCE, StaticsResult, TipForce, forward_statics, sample_backbone

__all__ = ["MotorParams", "RigParams", "RigPlant", "TendonPaths", "tendon_path_lengths"]

#: Standard gravity (m/s^2), for hung weights.
STANDARD_GRAVITY = 9.80665
#: Newton iterations of the tension solve per substep at the most (a few suffice: the tensions
#: change little per substep, and the solve starts from the previous ones).
NEWTON_ITERATIONS = 4
#: Wall-clock bound (s) of one statics solve inside the plant (a failed refresh keeps the last
#: linearisation, so the simulation never stalls on the solver).
STATICS_TIME_LIMIT_S = 0.05
#: Differential tension (N) at which the small-deflection path compliance is evaluated.
PATH_PROBE_N = 0.5
#: Tension step (N) of the forward differences of the tip-force offset's gradient.
OFFSET_GRADIENT_STEP_N = 0.05
#: ``field`` metadata of a parameter that may be 0; every other number of :class:`MotorParams`
#: and :class:`RigParams` must be > 0 (:func:`_check_numbers`).
_MAY_BE_ZERO = {"may_be_zero": True}


def _may_be_zero(default: float):
    """A number parameter that may be 0 (the others must be > 0)."""
    return field(default=default, metadata=_MAY_BE_ZERO)


def _check_numbers(params, prefix: str = "") -> None:
    """Every number of the dataclass ``params`` (the fields with a float default) finite and
    > 0, or >= 0 where declared with :func:`_may_be_zero`; else a ValueError naming the field."""
    for f in fields(params):
        if not isinstance(f.default, float):
            continue
        value = getattr(params, f.name)
        zero_ok = f.metadata.get("may_be_zero", False)
        if (not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0
                or (value == 0 and not zero_ok)):
            raise ValueError(f"{prefix}{f.name} must be finite and {'>=' if zero_ok else '>'} 0, "
                             f"got {value!r}")


@dataclass(frozen=True)
class MotorParams:
    """A small brushed DC gear motor (of the kind of the rig's Sparkfun ROB-12285); SI units.

    The defaults give a stall tension of 54 N at full duty on a 10 mm pulley (the rig's motors
    reach about 50 N) and a no-load tendon speed of 0.2 m/s.
    """

    supply_voltage_v: float = 12.0
    resistance_ohm: float = 10.0
    #: k_t (N m / A) = k_e (V s / rad), at the motor shaft.
    torque_constant: float = 0.008
    gear_ratio: float = 75.0
    gear_efficiency: float = 0.75
    rotor_inertia_kg_m2: float = 1.0e-7
    #: Coulomb friction torque of the gear at the output shaft (N m).
    coulomb_friction_nm: float = _may_be_zero(0.01)
    #: Speed (rad/s, output) over which the Coulomb friction is smoothed (tanh).
    friction_smoothing_rad_s: float = 0.5
    #: Viscous friction (gear losses) at the output (N m s / rad): with it the motor does not
    #: ring on a stiff tendon (damping ratio ~1 on the straight robot).
    viscous_friction_nm_s: float = _may_be_zero(0.05)
    #: The tendon cannot back-drive the gear (a worm gear, or a brake on the output): its
    #: tension never turns the output backwards, only a negative duty does. The rig's spur gear
    #: motors are back-drivable; the driver tests hold a forced tension with a self-locking one.
    self_locking: bool = False

    def __post_init__(self) -> None:
        _check_numbers(self, "motor ")
        if not isinstance(self.self_locking, bool):
            raise ValueError(f"motor self_locking must be a bool, got {self.self_locking!r}")

    @property
    def output_inertia_kg_m2(self) -> float:
        """Rotor inertia reflected to the output shaft, J N^2."""
        return self.rotor_inertia_kg_m2 * self.gear_ratio**2

    @property
    def stall_torque_nm(self) -> float:
        """Output torque at full duty and rest (N m)."""
        return (self.gear_efficiency * self.gear_ratio * self.torque_constant
                * self.supply_voltage_v / self.resistance_ohm)

    @property
    def no_load_speed_rad_s(self) -> float:
        """Output speed at full duty without load and friction (rad/s)."""
        return self.supply_voltage_v / (self.torque_constant * self.gear_ratio)


@dataclass(frozen=True)
class RigParams:
    """The rig: motors, pulleys, tendons, sensors and the integration step (SI units)."""

    design: RobotDesign = PRESETS["paper-2disk"]
    motor: MotorParams = field(default_factory=MotorParams)
    pulley_radius_m: float = 0.01
    tendon_stiffness_n_per_m: float = 2.0e4
    #: take-up (m) still needed before a tendon is taut at start (0: just taut).
    initial_slack_m: float = _may_be_zero(0.0)
    sensor_noise_n: float = _may_be_zero(0.05)
    sensor_cutoff_hz: float = 20.0
    substep_s: float = 1.0e-3
    statics_period_s: float = 0.02
    friction_sign: str = "pulling"

    def __post_init__(self) -> None:
        if not isinstance(self.design, RobotDesign):
            raise ValueError(f"design must be a RobotDesign, got {self.design!r}")
        _check_numbers(self)

    @property
    def stall_tension_n(self) -> float:
        """Tension at full duty and rest (N): the feed-forward gain is its inverse."""
        return self.motor.stall_torque_nm / self.pulley_radius_m

    def with_overrides(self, **changes) -> RigParams:
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


def tendon_path_lengths(design: RobotDesign, x) -> tuple[float, float]:
    """Lengths (m) of the tendons' paths through the robot with shooting vector ``x``.

    Sum of the chords between consecutive holes, eq. (3): tendon 1's holes at
    ``p(s_i) + r_d x_b(s_i)`` (towards +x0 at rest), tendon 2's at ``p(s_i) - r_d x_b(s_i)``.
    """
    bb = sample_backbone(design, x, 1)
    th = bb.theta
    xb = np.stack([np.cos(th), np.sin(th)], axis=1)
    r = design.hole_distance_m
    out = []
    for side in (1.0, -1.0):
        holes = bb.position + side * r * xb
        out.append(float(np.sum(np.linalg.norm(np.diff(holes, axis=0), axis=1))))
    return out[0], out[1]


def _shortening(r: StaticsResult) -> np.ndarray:
    """Shortening (m) of both tendon paths against the straight, unloaded robot (length L)."""
    l1, l2 = tendon_path_lengths(r.design, r.x)
    return np.array([r.design.length_m - l1, r.design.length_m - l2])


@functools.lru_cache(maxsize=8)
def path_compliance(design: RobotDesign) -> float:
    """Small-deflection compliance c (m/N) of the tendon paths: tendon 1's path shortens by
    ``c (T1 - T2)`` (tendon 2's lengthens by as much), by forward differences of the
    frictionless statics at T1 = 0.5 N, T2 = 0 against the straight rod."""
    r = forward_statics(design.with_overrides(friction_coefficient=0.0), PATH_PROBE_N, 0.0)
    if not r.converged:  # pragma: no cover - a valid design always converges here
        raise RuntimeError(f"path compliance: statics failed: {r.message}")
    return float(_shortening(r)[0] / PATH_PROBE_N)


class TendonPaths:
    """The robot's tendon-path shortening ``s(T1, T2, f_e)`` (m), see the module docstring.

    **Approximation**: ``s = c (T1 - T2) [1, -1] + o``, the robot's small-deflection tendon
    compliance ``c`` from the statics core (:func:`path_compliance`; the backbone is
    inextensible, so equal tensions do not change the paths), plus an offset ``o`` for the tip
    force: ``o = s(T*, f_e) - s(T*, 0)`` from two forward-statics solves at the current tensions
    T*, refreshed by :meth:`refresh` (every ``statics_period_s``) and low-pass filtered (time
    constant ``offset_time_constant_s``) so the tensions never jump, plus its first-order change
    ``J (T - T*)`` with ``J = do/dT`` at T* (forward differences, four more solves). Without
    ``J`` the offset would follow the tensions only through the refreshes, an explicit loop of
    gain ``-(I/k_s + C)^-1 J`` (eigenvalues -2 to -65 for 5-15 g on the paper's robot at
    theta_d = -pi/4, T_t = 9-17 N): the tensions oscillated and diverged under a hung weight.
    With ``J`` in the gradient the tensions are solved implicitly with the loaded compliance
    ``C + J`` and the remaining loop (the filter's lag) has its eigenvalues in (-1, 1) (-0.99
    to 0.75 for 15 g at 9 and 17 N): stable. The large-deflection softening of the paths (and
    everything beyond T_BP) is not in the tension dynamics; the published configuration is
    always the full statics (friction, tip force) at T*.
    """

    def __init__(self, design: RobotDesign, friction_sign: str = "pulling",
                 offset_time_constant_s: float = 0.05) -> None:
        self.design = design
        self.friction_sign = friction_sign
        self.offset_time_constant_s = offset_time_constant_s
        self.compliance_m_per_n = path_compliance(design)
        c = self.compliance_m_per_n
        self.gradient = np.array([[c, -c], [-c, c]])
        self.result: StaticsResult | None = None
        self._unloaded: StaticsResult | None = None
        self.failures = 0
        self.solves = 0
        self.last_failure = None
        self.offset = np.zeros(2)
        #: the tip-force offset (m) of the last refresh, which the filtered ``offset`` follows
        self.offset_target = np.zeros(2)
        #: ``J = do/dT`` (2x2, m/N) at the tensions ``_offset_at`` (N) of the last refresh.
        self.offset_gradient = np.zeros((2, 2))
        self._offset_at = np.zeros(2)
        self._probes: list[tuple[StaticsResult | None, StaticsResult | None]] = [(None, None)] * 2

    def shortening(self, tensions) -> tuple[np.ndarray, np.ndarray]:
        """``s`` (m) at the tensions (N) and its gradient (2x2, m/N)."""
        t = np.asarray(tensions, dtype=float)
        s = (self.gradient @ t + self.offset
             + self.offset_gradient @ (t - self._offset_at))
        return s, self.gradient + self.offset_gradient

    def _solve(self, t1, t2, tip, warm):
        r = forward_statics(self.design, t1, t2, tip, x0=warm, friction_sign=self.friction_sign,
                            time_limit_s=STATICS_TIME_LIMIT_S)
        self.solves += 1
        if not r.converged and warm is not None:
            r = forward_statics(self.design, t1, t2, tip, friction_sign=self.friction_sign,
                                time_limit_s=STATICS_TIME_LIMIT_S)
            self.solves += 1
        if not r.converged:
            self.failures += 1
            self.last_failure = (t1, t2, tip, r.message)
            return None
        return r

    def refresh(self, t1: float, t2: float, tip: TipForce = NO_FORCE) -> bool:
        """Solve the statics at (t1, t2) under ``tip`` (warm-started): the configuration and the
        offset target. False (previous ones kept) when it does not converge."""
        t1, t2 = max(0.0, float(t1)), max(0.0, float(t2))
        r = self._solve(t1, t2, tip, self.result)
        if r is None:
            return False
        self.result = r
        if tip.magnitude_n == 0.0:
            self.offset_target = np.zeros(2)
            self.offset_gradient = np.zeros((2, 2))
            self._offset_at = np.array([t1, t2])
            return True
        free = self._solve(t1, t2, NO_FORCE, self._unloaded)
        if free is None:
            return False
        self._unloaded = free
        target = _shortening(r) - _shortening(free)
        grad = np.zeros((2, 2))
        h = OFFSET_GRADIENT_STEP_N
        for j in range(2):
            probe = [t1, t2]
            probe[j] += h
            warm_f, warm_0 = self._probes[j]
            rf = self._solve(*probe, tip, warm_f or r)
            r0 = self._solve(*probe, NO_FORCE, warm_0 or free)
            if rf is None or r0 is None:
                return False
            self._probes[j] = (rf, r0)
            grad[:, j] = (_shortening(rf) - _shortening(r0) - target) / h
        self.offset_target = target
        self.offset_gradient = grad
        self._offset_at = np.array([t1, t2])
        return True

    def relax_offset(self, dt_s: float) -> None:
        """Move the offset towards its target (first order, ``offset_time_constant_s``)."""
        a = 1.0 - math.exp(-dt_s / self.offset_time_constant_s)
        self.offset = self.offset + a * (self.offset_target - self.offset)


class RigPlant:
    """Two motor-pulley-tendon channels on the robot, with force sensors (see module doc).

    Parameters
    ----------
    params : RigParams
    seed : int
        Seed of the sensor noise.
    """

    def __init__(self, params: RigParams | None = None, seed: int = 0) -> None:
        self.params = params or RigParams()
        self._rng = np.random.default_rng(seed)
        p = self.params
        self.paths = TendonPaths(p.design, p.friction_sign)
        self.time_s = 0.0
        self.angle_rad = np.full(2, -p.initial_slack_m / p.pulley_radius_m)
        self.speed_rad_s = np.zeros(2)
        self.tensions_n = np.zeros(2)
        self.filtered_n = np.zeros(2)
        self.duty = np.zeros(2)
        self.tip_force = NO_FORCE
        self._next_statics_s = 0.0
        self._filter_alpha = 1.0 - math.exp(-2.0 * math.pi * p.sensor_cutoff_hz * p.substep_s)
        self.paths.refresh(0.0, 0.0, self.tip_force)

    # ------------------------------------------------------------------ inputs
    def set_duty(self, duty_1: float, duty_2: float) -> None:
        """Motor commands in [-1, 1] (clipped; non-finite -> 0)."""
        d = np.array([duty_1, duty_2], dtype=float)
        d[~np.isfinite(d)] = 0.0
        self.duty = np.clip(d, -1.0, 1.0)

    def set_tensions_n(self, tension_1_n: float, tension_2_n: float) -> None:
        """Force a state (tests: a tension the motors did not make, e.g. one above a limit): the
        motors at rest with the take-ups that carry these tensions, ``q = T / k_s + s(T)``, and
        the amplifier's filter settled on them; the statics are re-solved at the next step."""
        t = np.array([tension_1_n, tension_2_n], dtype=float)
        if not np.all(np.isfinite(t)) or np.any(t < 0.0):
            raise ValueError(f"tensions must be finite and >= 0, got ({tension_1_n!r}, "
                             f"{tension_2_n!r})")
        p = self.params
        shortening, _ = self.paths.shortening(t)
        self.angle_rad = (t / p.tendon_stiffness_n_per_m + shortening) / p.pulley_radius_m
        self.speed_rad_s = np.zeros(2)
        self.tensions_n = t
        self.filtered_n = t.copy()
        self._next_statics_s = self.time_s

    def set_tip_force(self, tip_force: TipForce) -> None:
        """Force on the tip (base frame); takes effect at the next statics refresh."""
        if not isinstance(tip_force, TipForce):
            raise ValueError(f"tip_force must be a TipForce, got {tip_force!r}")
        if tip_force != self.tip_force:
            self.tip_force = tip_force
            self._next_statics_s = self.time_s  # re-solve at once

    # ------------------------------------------------------------------ integration
    def _solve_tensions(self, take_up: np.ndarray) -> np.ndarray:
        """Tensions (N) from the take-ups q (m): ``T / k_s + s(T) = q`` with T >= 0 (a slack
        tendon carries none); Newton from the previous tensions (a few iterations suffice,
        the tensions change little per substep)."""
        k = self.params.tendon_stiffness_n_per_m
        t = self.tensions_n.copy()
        for _ in range(NEWTON_ITERATIONS):
            s, grad = self.paths.shortening(t)
            res = t / k + s - take_up
            active = [j for j in range(2) if t[j] > 0.0 or res[j] < 0.0]
            new = np.zeros(2)
            if active:
                a = np.ix_(active, active)
                m = np.eye(len(active)) / k + grad[a]
                new[active] = t[active] - np.linalg.solve(m, res[active])
            new = np.maximum(new, 0.0)
            if np.max(np.abs(new - t)) < 1e-9:
                return new
            t = new
        return t

    def _substep(self, dt: float) -> None:
        p, m = self.params, self.params.motor
        w = self.speed_rad_s
        volts = self.duty * m.supply_voltage_v
        current = (volts - m.torque_constant * m.gear_ratio * w) / m.resistance_ohm
        drive = m.gear_efficiency * m.gear_ratio * m.torque_constant * current
        friction = (m.coulomb_friction_nm * np.tanh(w / m.friction_smoothing_rad_s)
                    + m.viscous_friction_nm_s * w)
        load = p.pulley_radius_m * self.tensions_n
        speed = w + dt * (drive - load - friction) / m.output_inertia_kg_m2
        if m.self_locking:  # the load cannot turn the gear backwards, a negative duty can
            speed = np.where(self.duty < 0.0, speed, np.maximum(speed, 0.0))
        self.speed_rad_s = speed
        self.angle_rad = self.angle_rad + dt * self.speed_rad_s
        self.paths.relax_offset(dt)
        self.tensions_n = self._solve_tensions(p.pulley_radius_m * self.angle_rad)
        self.filtered_n = self.filtered_n + self._filter_alpha * (self.tensions_n
                                                                  - self.filtered_n)
        self.time_s += dt

    def step(self, duration_s: float) -> None:
        """Advance the simulation by ``duration_s`` (whole substeps, the last one shortened)."""
        if not math.isfinite(duration_s) or duration_s < 0:
            raise ValueError(f"duration_s must be finite and >= 0, got {duration_s!r}")
        h = self.params.substep_s
        end = self.time_s + duration_s
        while self.time_s < end - 1e-12:
            if self.time_s >= self._next_statics_s - 1e-12:
                self.paths.refresh(self.tensions_n[0], self.tensions_n[1], self.tip_force)
                self._next_statics_s = self.time_s + self.params.statics_period_s
            self._substep(min(h, end - self.time_s))

    # ------------------------------------------------------------------ outputs
    def measure(self) -> tuple[float, float]:
        """The amplifier's reading (N): filtered tension plus seeded sensor noise."""
        noise = self._rng.normal(0.0, self.params.sensor_noise_n, 2) \
            if self.params.sensor_noise_n > 0 else np.zeros(2)
        r = self.filtered_n + noise
        return float(r[0]), float(r[1])

    @property
    def configuration(self) -> StaticsResult | None:
        """The last forward-statics result of the robot (at most ``statics_period_s`` old)."""
        return self.paths.result


def weight_force(mass_kg: float, direction_rad: float = -math.pi / 2) -> TipForce:
    """Tip force of a hung mass (kg) pulling along ``direction_rad`` (default -y0)."""
    if not math.isfinite(mass_kg) or mass_kg < 0:
        raise ValueError(f"mass_kg must be finite and >= 0, got {mass_kg!r}")
    return TipForce(mass_kg * STANDARD_GRAVITY, float(direction_rad))
