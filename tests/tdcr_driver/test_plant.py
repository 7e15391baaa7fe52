"""The rig plant: motor stall model, tendon paths from the statics core, sensor noise, seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.tolerances import (
    AT_REST_SPEED_RAD_S,
    FD_FORWARD_ABS,
    FD_FORWARD_REL,
    NEWTON_ABS,
    NOISE_STD_REL,
    PATH_REFRESH_LAG_N,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
    SMALL_BEND_REL,
    STALL_BENT_REL,
    STALL_SETTLED_REL,
    ULP_ABS,
    WEIGHT_EFFECT_N,
)

from tdcr_driver.plant import (
    MotorParams,
    RigParams,
    RigPlant,
    path_compliance,
    tendon_path_lengths,
    weight_force,
)
from tdcr_model.design import preset
from tdcr_model.statics import forward_statics

DESIGN = preset("paper-2disk")


def stall_tension(params: RigParams, duty: float) -> float:
    """Independent reference: at rest the motor torque eta N k_t V_s d / R balances r_p T."""
    m = params.motor
    return (m.gear_efficiency * m.gear_ratio * m.torque_constant * m.supply_voltage_v * duty
            / (m.resistance_ohm * params.pulley_radius_m))


@pytest.mark.parametrize("duty", [0.05, 0.1, 0.2, 0.4])
def test_steady_tension_is_the_stall_tension_of_the_duty(duty):
    params = RigParams(sensor_noise_n=0.0)
    plant = RigPlant(params)
    plant.set_duty(duty, duty)  # equal tensions: the robot stays straight
    plant.step(4.0)
    ref = stall_tension(params, duty)
    assert params.stall_tension_n == pytest.approx(stall_tension(params, 1.0))
    np.testing.assert_allclose(plant.tensions_n, [ref, ref], rtol=STALL_SETTLED_REL)
    np.testing.assert_allclose(plant.measure(), [ref, ref],
                               rtol=STALL_SETTLED_REL)  # filter settled
    assert np.all(np.abs(plant.speed_rad_s) < AT_REST_SPEED_RAD_S)


def test_positive_duty_raises_the_tension_and_negative_duty_slackens():
    plant = RigPlant(RigParams(sensor_noise_n=0.0))
    plant.set_duty(0.1, 0.0)
    plant.step(0.02)
    early = plant.tensions_n[0]
    plant.step(0.08)
    assert 0.0 < early < plant.tensions_n[0]
    plant.step(8.0)  # the robot bends slowly (soft differential mode), then holds the stall
    assert plant.tensions_n[0] == pytest.approx(stall_tension(plant.params, 0.1),
                                                rel=STALL_BENT_REL)
    plant.set_duty(-0.3, 0.0)
    plant.step(1.0)
    assert plant.tensions_n[0] == 0.0  # unwound: slack, never negative


def test_pulling_tendon_1_bends_towards_x0_and_shortens_its_path():
    plant = RigPlant(RigParams(sensor_noise_n=0.0))
    plant.set_duty(0.15, 0.0)
    plant.step(3.0)
    cfg = plant.configuration
    assert cfg is not None and cfg.converged
    assert cfg.tip.x > 0.0 and cfg.tip.theta < 0.0  # README: tendon 1 bends towards +x0
    t1 = plant.tensions_n[0]
    assert cfg.tensions[0] == pytest.approx(t1, abs=PATH_REFRESH_LAG_N)
    l1, l2 = tendon_path_lengths(DESIGN, cfg.x)
    assert l1 < DESIGN.length_m < l2


def test_path_lengths_against_the_straight_rod_and_the_compliance_sign():
    straight = forward_statics(DESIGN, 0.0, 0.0)
    assert tendon_path_lengths(DESIGN, straight.x) == pytest.approx(
        (DESIGN.length_m, DESIGN.length_m), abs=ROUND_OFF_ABS)
    c = path_compliance(DESIGN)
    # small bend: the tendon-1 path shortens by about r_d |theta(L)| per unit tension
    r = forward_statics(DESIGN.with_overrides(friction_coefficient=0.0), 0.5, 0.0)
    assert c == pytest.approx(DESIGN.hole_distance_m * abs(r.tip.theta) / 0.5, rel=SMALL_BEND_REL)
    assert c > 0


def test_hung_weight_moves_the_tip_down_and_changes_the_tensions():
    params = RigParams(sensor_noise_n=0.0)
    a, b = RigPlant(params), RigPlant(params)
    for p in (a, b):
        p.set_duty(0.12, 0.02)
    b.set_tip_force(weight_force(0.015))
    for p in (a, b):
        p.step(3.0)
    assert weight_force(0.015).vector[1] == pytest.approx(-0.015 * 9.80665)
    assert b.configuration.tip.y < a.configuration.tip.y
    assert not np.allclose(a.tensions_n, b.tensions_n, atol=WEIGHT_EFFECT_N)


def test_sensor_noise_is_seeded_and_of_the_configured_size():
    def readings(seed):
        p = RigPlant(RigParams(sensor_noise_n=0.05), seed=seed)
        p.set_duty(0.1, 0.1)
        p.step(2.0)
        out = []
        for _ in range(400):
            p.step(0.01)
            out.append(p.measure())
        return np.array(out)
    a, b, c = readings(3), readings(3), readings(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.std(a[:, 0]) == pytest.approx(0.05, rel=NOISE_STD_REL)


def test_first_order_sensor_filter():
    params = RigParams(sensor_noise_n=0.0, sensor_cutoff_hz=5.0, tendon_stiffness_n_per_m=2e4)
    p = RigPlant(params)
    p.set_duty(0.2, 0.2)
    p.step(0.3)
    # the reading lags the true tension by about the filter's time constant
    assert p.filtered_n[0] < p.tensions_n[0]


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"pulley_radius_m": 0.0}, "pulley_radius_m"), ({"sensor_noise_n": -1.0}, "sensor_noise_n"),
    ({"motor": MotorParams}, "gear_ratio")])
def test_bad_parameters_name_the_field(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        if "motor" in kwargs:
            RigParams(motor=MotorParams(gear_ratio=math.nan))
        else:
            RigParams(**kwargs)


def _path_shortening(design, t1, t2, tip):
    """Independent reference: the tendon paths' shortening (m) from one forward solve."""
    r = forward_statics(design, t1, t2, tip)
    assert r.converged
    return design.length_m - np.array(tendon_path_lengths(design, r.x))


@pytest.mark.parametrize("tensions", [(8.925, 0.159), (10.364, 6.636)])
def test_tip_force_offset_is_linearised_and_its_loop_is_stable(tensions):
    """Under a 15 g weight the offset's tension gradient J is the full statics' (finite
    differences here), and the loop through the offset refreshes, -(I/k + C + J)^-1 J, has its
    eigenvalues in (-1, 1) (stable with the first-order filter): without J (explicit offset)
    they reach about -65, and the tensions diverged under tension control (issue 8)."""
    from tdcr_driver.plant import TendonPaths

    design = DESIGN.with_overrides(friction_coefficient=0.0)
    tip = weight_force(0.015)
    paths = TendonPaths(design)
    t = np.array(tensions)
    assert paths.refresh(*t, tip)
    h = 1e-3
    o0 = _path_shortening(design, *t, tip) - _path_shortening(design, *t, weight_force(0.0))
    assert paths.offset_target == pytest.approx(o0, abs=NEWTON_ABS)
    ref = np.zeros((2, 2))
    for j in range(2):
        tj = t.copy()
        tj[j] += h
        ref[:, j] = (_path_shortening(design, *tj, tip)
                     - _path_shortening(design, *tj, weight_force(0.0)) - o0) / h
    np.testing.assert_allclose(paths.offset_gradient, ref, rtol=FD_FORWARD_REL, atol=FD_FORWARD_ABS)
    paths.offset = paths.offset_target.copy()  # the filter settled
    s0, grad = paths.shortening(t)
    step = np.array([0.1, -0.1])
    s1, _ = paths.shortening(t + step)
    np.testing.assert_allclose(grad, paths.gradient + paths.offset_gradient)
    np.testing.assert_allclose(s1 - s0, grad @ step, rtol=ROUND_OFF_REL, atol=ULP_ABS)
    k = RigParams().tendon_stiffness_n_per_m
    loop = -np.linalg.solve(np.eye(2) / k + grad, paths.offset_gradient)
    eig = np.linalg.eigvals(loop).real
    assert np.all(np.abs(eig) < 1.0), eig
    explicit = -np.linalg.solve(np.eye(2) / k + paths.gradient, paths.offset_gradient)
    assert np.linalg.eigvals(explicit).real.min() < -5.0  # what the old plant iterated
