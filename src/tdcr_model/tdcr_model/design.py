"""Robot design parameters of a planar tendon-driven continuum robot (TDCR).

Frames and signs (stated once for the whole package, see also README.md):

* Base frame R0: origin at the backbone base, ``y0`` along the backbone at rest from
  base to tip, ``x0`` towards the holes of tendon 1.
* ``theta(s)`` is the angle from ``y0`` to the backbone tangent ``y_b``, counterclockwise
  positive (z out of the plane): ``y_b = [-sin theta, cos theta]``,
  ``x_b = [cos theta, sin theta]``.
* Pulling tendon 1 bends the robot towards ``+x0``: ``theta(L) < 0`` (clockwise).
* The tip force is the force applied *to* the tip, ``f_e = F_e [cos phi, sin phi]`` in R0;
  ``phi = -pi/2`` pushes the tip towards the base (compressive).

All quantities are SI (m, N, Pa, m^4, rad).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace

__all__ = ["DESIGN_FIELDS", "FIELD_UNITS", "PRESETS", "RobotDesign", "preset"]


@dataclass(frozen=True)
class RobotDesign:
    """Design of a planar TDCR with ``num_disks`` equally spaced spacer disks (Table I).

    Attributes
    ----------
    length_m : float
        Backbone length L (m), > 0.
    num_disks : int
        Number of spacer disks n >= 1; disk i sits at s_i = i L / n, the tendons end at disk n.
    hole_distance_m : float
        Distance r_d of the tendon holes from the backbone (m), > 0.
    youngs_modulus_pa : float
        Young's modulus E of the backbone (Pa), > 0.
    second_moment_m4 : float
        Second moment of area I of the backbone cross-section (m^4), > 0.
    friction_coefficient : float
        Coulomb friction coefficient mu between tendons and intermediate disks, >= 0
        (0 is the frictionless case), eq. (4).
    """

    length_m: float
    num_disks: int
    hole_distance_m: float
    youngs_modulus_pa: float
    second_moment_m4: float
    friction_coefficient: float = 0.0

    def __post_init__(self) -> None:
        for name in ("length_m", "hole_distance_m", "youngs_modulus_pa", "second_moment_m4",
                     "friction_coefficient"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        for name in ("length_m", "hole_distance_m", "youngs_modulus_pa", "second_moment_m4"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.friction_coefficient < 0.0:
            raise ValueError(
                f"friction_coefficient must be >= 0, got {self.friction_coefficient!r}")
        n = self.num_disks
        if isinstance(n, bool) or not isinstance(n, int):
            if isinstance(n, float) and math.isfinite(n) and n.is_integer():
                object.__setattr__(self, "num_disks", int(n))
            else:
                raise ValueError(f"num_disks must be an integer >= 1, got {n!r}")
        if self.num_disks < 1:
            raise ValueError(f"num_disks must be >= 1, got {self.num_disks!r}")

    @property
    def bending_stiffness(self) -> float:
        """EI (N m^2)."""
        return self.youngs_modulus_pa * self.second_moment_m4

    @property
    def segment_length_m(self) -> float:
        """Subsegment length L / n (m)."""
        return self.length_m / self.num_disks

    @property
    def critical_tension_n(self) -> float:
        """T_BP = EI pi^2 / (L/n)^2 (N), eq. (13) (eq. (12) for n = 1).

        The hinged-hinged Euler load of one subsegment: the total tendon tension T1 + T2 at
        which the straight robot without tip force buckles (the branch point of the straight
        configuration). :func:`tdcr_model.critical.critical_tension` finds it numerically.
        """
        return self.bending_stiffness * math.pi**2 / self.segment_length_m**2

    def with_overrides(self, **changes) -> RobotDesign:
        """A copy with some fields replaced (``None`` values are ignored); validated again."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> RobotDesign:
        """The design of a mapping field name -> value (a parameter set, a bag's snapshot, a
        JSON object); keys that are not fields are ignored, ``friction_coefficient`` may be
        missing (0). Raises ValueError naming the missing or invalid field."""
        missing = [f for f in DESIGN_FIELDS if f not in values and f != "friction_coefficient"]
        if missing:
            raise ValueError(f"the design lacks {', '.join(missing)}")
        return cls(**{f: values[f] for f in DESIGN_FIELDS if f in values})


#: The fields of a design, in declaration order (the ROS parameters ``design.<field>``).
DESIGN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RobotDesign))
#: The unit of each field, for parameter descriptions and tables.
FIELD_UNITS = {"length_m": "m", "num_disks": "-", "hole_distance_m": "m",
               "youngs_modulus_pa": "Pa", "second_moment_m4": "m^4",
               "friction_coefficient": "-"}


#: The paper's calibrated prototypes (Table I). The 1-disk prototype has no intermediate
#: disk, so friction plays no role for it.
PRESETS: dict[str, RobotDesign] = {
    "paper-1disk": RobotDesign(length_m=0.2, num_disks=1, hole_distance_m=13.6e-3,
                               youngs_modulus_pa=169.52e9, second_moment_m4=5.27e-13,
                               friction_coefficient=0.0),
    "paper-2disk": RobotDesign(length_m=0.4, num_disks=2, hole_distance_m=13e-3,
                               youngs_modulus_pa=169.52e9, second_moment_m4=5.27e-13,
                               friction_coefficient=0.19),
}


def preset(name: str) -> RobotDesign:
    """Return a named design preset (``paper-1disk`` or ``paper-2disk``)."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown design preset {name!r}; choose one of {', '.join(sorted(PRESETS))}"
        ) from None
