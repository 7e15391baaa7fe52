"""RobotDesign: the paper's presets (Table I) and validation that names the bad field."""

from __future__ import annotations

import math

import pytest

from tdcr_model.design import PRESETS, RobotDesign, preset


def test_presets_are_table_one():
    one, two = preset("paper-1disk"), preset("paper-2disk")
    assert (one.length_m, one.num_disks, one.hole_distance_m) == (0.2, 1, 13.6e-3)
    assert (two.length_m, two.num_disks, two.hole_distance_m) == (0.4, 2, 13e-3)
    assert two.friction_coefficient == 0.19
    for d in PRESETS.values():
        assert d.youngs_modulus_pa == 169.52e9
        assert d.second_moment_m4 == 5.27e-13
        assert math.isclose(d.bending_stiffness, 169.52e9 * 5.27e-13)


def test_unknown_preset_lists_the_choices():
    with pytest.raises(ValueError, match="paper-1disk"):
        preset("paper-3disk")


@pytest.mark.parametrize(("field", "value"), [
    ("length_m", -0.2), ("length_m", 0.0), ("length_m", math.nan),
    ("hole_distance_m", 0.0), ("youngs_modulus_pa", -1.0), ("second_moment_m4", math.inf),
    ("friction_coefficient", -0.1), ("num_disks", 0), ("num_disks", 1.5),
])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        preset("paper-2disk").with_overrides(**{field: value})


def test_zero_friction_is_valid_and_integral_float_disks_accepted():
    d = preset("paper-2disk").with_overrides(friction_coefficient=0.0, num_disks=3.0)
    assert d.friction_coefficient == 0.0
    assert d.num_disks == 3 and isinstance(d.num_disks, int)
    assert math.isclose(d.segment_length_m, 0.4 / 3)


def test_direct_construction_validates():
    with pytest.raises(ValueError, match="num_disks"):
        RobotDesign(0.2, 0, 0.01, 1e9, 1e-12)
