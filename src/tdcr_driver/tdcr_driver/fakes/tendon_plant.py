"""The driver tests' first-order tendon plant: what the fake devices measure."""

from __future__ import annotations

import random
import threading
from dataclasses import dataclass

from .. import protocol as p


@dataclass
class PlantParameters:
    """A geared DC motor winding the tendon on a pulley against a linear spring (the tendon
    plus the robot), quasi-static in the motor: ``ω = ω0 (d - T r / τ_stall)``, so the stall
    tension at full duty is ``τ_stall / r``. Released (coasting) motors are back-driven by the
    spring through the gearbox at ``backdrive`` times that speed."""

    pulley_radius_m: float = 0.01
    stall_torque_nm: float = 0.5           # 50 N stall tension at full duty
    no_load_speed_rad_s: float = 10.0
    spring_n_per_m: float = 2000.0         # time constant 50/(k r ω0) = 0.25 s
    backdrive: float = 0.3
    noise_n: float = 0.05                  # standard deviation of the measured tension
    adc_offset_counts: float = 102.0       # what the ADC reads at 0 N
    adc_counts_per_n: float = 18.0         # 50 N -> 1002 counts


class FakeTendonPlant:
    """Two tendons (thread-safe): duties in, tensions (N) out."""

    def __init__(self, params: PlantParameters | None = None, seed: int = 0):
        self.params = params or PlantParameters()
        self._stretch_m = [0.0, 0.0]
        self._rng = random.Random(seed)
        self._lock = threading.Lock()

    def step(self, dt_s: float, duties: tuple[float, float]) -> None:
        """Advance ``dt_s``; duties in [-1, 1], 0 = released (coasting)."""
        q = self.params
        with self._lock:
            for k, d in enumerate(duties):
                t = q.spring_n_per_m * max(0.0, self._stretch_m[k])
                load = t * q.pulley_radius_m / q.stall_torque_nm
                if d == 0.0:
                    omega = -q.backdrive * q.no_load_speed_rad_s * load
                else:
                    omega = q.no_load_speed_rad_s * (d - load)
                # the tendon goes slack rather than pushing: stretch >= a little below 0
                self._stretch_m[k] = max(-0.002, self._stretch_m[k]
                                         + q.pulley_radius_m * omega * dt_s)

    def tensions_n(self) -> tuple[float, float]:
        """The true tensions (N)."""
        with self._lock:
            return tuple(self.params.spring_n_per_m * max(0.0, s) for s in self._stretch_m)

    def measured_n(self) -> tuple[float, float]:
        """Tensions with the sensor's noise (N)."""
        noise = self.params.noise_n
        with self._lock:
            rng = self._rng
            return tuple(self.params.spring_n_per_m * max(0.0, s) + rng.gauss(0.0, noise)
                         for s in self._stretch_m)

    def adc_counts(self) -> tuple[int, int]:
        """What the Arduino's ADC reads from the amplifier's analog outputs."""
        q = self.params
        return tuple(int(min(p.ADC_MAX, max(0, round(q.adc_offset_counts
                                                     + q.adc_counts_per_n * t))))
                     for t in self.measured_n())

    def set_tensions_n(self, t1: float, t2: float) -> None:
        """Force a state (tests: an over-limit tension)."""
        with self._lock:
            self._stretch_m = [t1 / self.params.spring_n_per_m, t2 / self.params.spring_n_per_m]


__all__ = ["FakeTendonPlant", "PlantParameters"]
