"""The robot design as ROS 2 parameters, declared the same way in every node: ``design.<field>``
for each field of :class:`~tdcr_model.design.RobotDesign` (SI units, default the paper's 2-disk
prototype), with a description naming its symbol and unit and the range the design accepts.

    declare_design_parameters(node)            # in the node's constructor
    node.design = design_from_node(node)       # validated RobotDesign (ValueError naming a field)
"""

from __future__ import annotations

from collections.abc import Mapping

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor

from .design import DESIGN_FIELDS, FIELD_UNITS, PRESETS, RobotDesign

__all__ = ["DEFAULT_DESIGN", "DESIGN_PREFIX", "declare_design_parameters", "design_from_node",
           "design_parameter_names"]

#: Prefix of the design parameters.
DESIGN_PREFIX = "design."
#: The design a node has without parameters: the paper's 2-disk prototype (Table I).
DEFAULT_DESIGN = PRESETS["paper-2disk"]
#: What each field is, for the parameter's description.
_MEANING = {"length_m": "backbone length L", "num_disks": "number of spacer disks n",
            "hole_distance_m": "distance r_d of the tendon holes from the backbone",
            "youngs_modulus_pa": "Young's modulus E of the backbone",
            "second_moment_m4": "second moment of area I of the backbone",
            "friction_coefficient": "friction coefficient mu of tendons and disks, eq. (4)"}
#: Largest number of disks a parameter accepts.
MAX_DISKS = 1000


def design_parameter_names() -> tuple[str, ...]:
    """``design.<field>`` for every field, in declaration order."""
    return tuple(DESIGN_PREFIX + f for f in DESIGN_FIELDS)


def declare_design_parameters(node, default: RobotDesign = DEFAULT_DESIGN,
                              read_only: bool = True) -> None:
    """Declare ``design.<field>`` on ``node`` with ``default``'s values; ``read_only`` unless
    the node applies a design change live (the model node)."""
    for name in DESIGN_FIELDS:
        value = getattr(default, name)
        desc = ParameterDescriptor(
            description=f"robot design: {_MEANING[name]} ({FIELD_UNITS[name]})",
            read_only=read_only)
        if name == "num_disks":
            desc.integer_range = [IntegerRange(from_value=1, to_value=MAX_DISKS, step=1)]
            node.declare_parameter(DESIGN_PREFIX + name, int(value), desc)
        else:
            node.declare_parameter(DESIGN_PREFIX + name, float(value), desc)


def design_from_node(node, overrides: Mapping[str, object] | None = None) -> RobotDesign:
    """The node's design from its ``design.*`` parameters; ``overrides`` (field -> value, e.g.
    the values of a parameter change being validated) win. ValueError names a bad field."""
    values = {f: node.get_parameter(DESIGN_PREFIX + f).value for f in DESIGN_FIELDS}
    values.update(overrides or {})
    return RobotDesign.from_mapping(values)
