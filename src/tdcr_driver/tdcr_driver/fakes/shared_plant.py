"""The rig plant that the fake devices share: one :class:`~tdcr_driver.plant.RigPlant` (the
simulator's plant, the one the controller gains are tuned on) behind a lock.

The fake Arduino's device thread advances it in wall-clock time with its motors' duties and its
ADC reads the amplifier's measurement; the fake PMX answers the same measurement over TCP; tests
force and read tensions. Each does so from its own thread, so every access holds the lock.

Real time: the plant integrates in whole substeps of ``RigParams.substep_s`` (1 ms).
:meth:`SharedRigPlant.step` adds the elapsed wall time to a backlog and integrates the whole
substeps in it, at most ``max_catch_up_s`` of plant time per call: a device thread that keeps up
leaves the plant less than one substep behind the wall clock, and one that was starved catches
up over its next passes while it keeps serving its I/O (:attr:`SharedRigPlant.max_lag_s` says
how far behind the plant fell).
"""

from __future__ import annotations

import math
import threading

from ..plant import RigParams, RigPlant

#: Plant time (s) integrated per :meth:`SharedRigPlant.step` at the most: 10 substeps of 1 ms,
#: about 1 ms of computing, so a catch-up never holds the fake's frames back for longer.
MAX_CATCH_UP_S = 0.01
#: Slack (in substeps) when counting the whole substeps in the backlog, against rounding
#: (0.003 s / 0.001 s is 2.9999999999999996).
SUBSTEP_ROUNDING = 1e-9


class SharedRigPlant:
    """A :class:`~tdcr_driver.plant.RigPlant` shared by threads (see the module docstring).

    Parameters
    ----------
    plant : RigPlant, optional
        The plant (default: ``RigPlant()``, the rig's defaults, seed 0).
    max_catch_up_s : float
        Plant time integrated per :meth:`step` at the most (s), >= one substep.
    """

    def __init__(self, plant: RigPlant | None = None,
                 max_catch_up_s: float = MAX_CATCH_UP_S) -> None:
        self._plant = plant or RigPlant()
        substep = self._plant.params.substep_s
        if not math.isfinite(max_catch_up_s) or max_catch_up_s < substep:
            raise ValueError(f"max_catch_up_s must be finite and >= the substep {substep} s, "
                             f"got {max_catch_up_s!r}")
        self._max_substeps = math.floor(max_catch_up_s / substep + SUBSTEP_ROUNDING)
        self._lock = threading.Lock()
        self._backlog_s = 0.0
        self.max_lag_s = 0.0

    @property
    def params(self) -> RigParams:
        return self._plant.params

    @property
    def time_s(self) -> float:
        """Plant time integrated so far (s)."""
        with self._lock:
            return self._plant.time_s

    @property
    def lag_s(self) -> float:
        """Wall time not integrated yet (s)."""
        with self._lock:
            return self._backlog_s

    def step(self, dt_s: float, duties: tuple[float, float]) -> None:
        """``dt_s`` more wall time (s) with the motor duties in [-1, 1] (0: released)."""
        with self._lock:
            plant = self._plant
            plant.set_duty(*duties)
            self._backlog_s += max(0.0, dt_s)
            substep = plant.params.substep_s
            n = min(math.floor(self._backlog_s / substep + SUBSTEP_ROUNDING), self._max_substeps)
            if n > 0:
                plant.step(n * substep)
                self._backlog_s = max(0.0, self._backlog_s - n * substep)
            self.max_lag_s = max(self.max_lag_s, self._backlog_s)

    def tensions_n(self) -> tuple[float, float]:
        """The true tensions (N)."""
        with self._lock:
            t = self._plant.tensions_n
            return float(t[0]), float(t[1])

    def measured_n(self) -> tuple[float, float]:
        """The amplifier's reading (N): filtered, with the sensor's seeded noise."""
        with self._lock:
            return self._plant.measure()

    def set_tensions_n(self, t1: float, t2: float) -> None:
        """Force a state (tests: an over-limit tension), see :meth:`RigPlant.set_tensions_n`."""
        with self._lock:
            self._plant.set_tensions_n(t1, t2)


__all__ = ["MAX_CATCH_UP_S", "SharedRigPlant"]
