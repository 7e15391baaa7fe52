"""The pure PI tension controller and the setpoint validator, with injected time."""

from __future__ import annotations

import math

import pytest
from support.tolerances import FIRST_ORDER_SETTLED_N, STEP_OVERSHOOT_FACTOR, T_BP_DECIMALS_ABS_N

from tdcr_driver.pi_controller import PIGains, SetpointValidator, TensionPI
from tdcr_model.design import preset

DT = 0.05


def first_order_plant(gain_n: float = 50.0, tau_s: float = 0.1):
    """T' = (gain d - T) / tau, integrated exactly over one period (independent reference)."""
    state = {"t": 0.0}

    def step(duty: float, dt: float) -> float:
        a = math.exp(-dt / tau_s)
        state["t"] = a * state["t"] + (1 - a) * gain_n * duty
        return state["t"]
    return step


def test_proportional_and_integral_terms_by_hand():
    pi = TensionPI(PIGains(kp=0.1, ki=1.0, duty_rate_per_s=math.inf))
    pi.reset(0.0)
    # bumpless first step: the integrator absorbs the P term, the output stays at 0 + ki e dt
    d0 = pi.update(2.0, 1.0, DT)
    assert d0 == pytest.approx(0.0)
    assert pi.integrator == pytest.approx(-0.1 + 1.0 * 1.0 * DT)
    d1 = pi.update(2.0, 1.0, DT)
    assert d1 == pytest.approx(0.1 * 1.0 + (-0.1 + 0.05))
    assert pi.state.error_n == 1.0 and pi.state.command == d1


def test_closed_loop_reaches_setpoint_without_overshoot_on_first_order_plant():
    plant = first_order_plant()
    pi = TensionPI(PIGains(kp=0.005, ki=0.1, feed_forward=1 / 50.0))
    t = 0.0
    trace = []
    for _ in range(100):
        t = plant(pi.update(10.0, t, DT), DT)
        trace.append(t)
    assert trace[-1] == pytest.approx(10.0, abs=FIRST_ORDER_SETTLED_N)
    assert max(trace) <= 10.0 * STEP_OVERSHOOT_FACTOR


def test_output_saturation_and_anti_windup():
    g = PIGains(kp=0.01, ki=0.5, duty_min=-0.2, duty_max=0.3, duty_rate_per_s=math.inf)
    pi = TensionPI(g)
    for _ in range(200):  # unreachable setpoint: stays saturated
        d = pi.update(40.0, 0.0, DT)
        assert d <= 0.3
    assert d == 0.3
    assert pi.integrator <= 0.3  # clamped, not wound up
    # once the error reverses, the output leaves saturation within a few steps
    steps = 0
    while pi.update(5.0, 10.0, DT) >= 0.3 and steps < 100:
        steps += 1
    assert steps <= 2
    for _ in range(300):
        d = pi.update(0.0, 40.0, DT)
    assert d == -0.2


def test_rate_limit():
    pi = TensionPI(PIGains(kp=1.0, ki=0.0, duty_rate_per_s=2.0))
    pi.reset(0.0)
    pi.update(0.0, 0.0, DT)
    d = pi.update(100.0, 0.0, DT)
    assert d == pytest.approx(2.0 * DT)
    d = pi.update(100.0, 0.0, 0.01)
    assert d == pytest.approx(2.0 * DT + 2.0 * 0.01)


def test_bumpless_start_from_an_applied_duty():
    pi = TensionPI(PIGains(kp=0.05, ki=0.2, feed_forward=0.02))
    pi.reset(0.17)
    # the first output continues from the applied duty; the integral acts from there on
    assert pi.update(3.0, 1.0, DT) == pytest.approx(0.17)
    assert pi.update(3.0, 1.0, DT) == pytest.approx(0.17 + 0.2 * 2.0 * DT)
    # changing gains live does not make the output jump either
    before = pi.command
    pi.set_gains(PIGains(kp=0.2, ki=0.2, feed_forward=0.0))
    assert pi.update(3.0, 1.0, DT) == pytest.approx(before)


def test_feed_forward_alone_gives_the_proportional_duty():
    pi = TensionPI(PIGains(kp=0.0, ki=0.0, feed_forward=0.02, duty_rate_per_s=math.inf))
    pi.reset(0.0)
    pi.update(0.0, 0.0, DT)
    assert pi.update(10.0, 0.0, DT) == pytest.approx(0.2)


@pytest.mark.parametrize(("field", "value"), [("kp", -1.0), ("ki", math.nan),
                                              ("duty_max", 1.5), ("duty_min", 0.5),
                                              ("duty_rate_per_s", 0.0)])
def test_bad_gains_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PIGains(**{field: value})


@pytest.mark.parametrize(("arg", "kwargs"), [("dt_s", {"dt_s": 0.0}),
                                             ("measured_n", {"measured_n": math.nan}),
                                             ("setpoint_n", {"setpoint_n": math.inf})])
def test_bad_update_arguments(arg, kwargs):
    call = {"setpoint_n": 1.0, "measured_n": 1.0, "dt_s": DT, **kwargs}
    with pytest.raises(ValueError, match=arg):
        TensionPI().update(**call)


T_BP = preset("paper-2disk").critical_tension_n


@pytest.mark.parametrize(("t1", "t2", "needle"), [
    (math.nan, 1.0, "not finite"), (-1.0, 1.0, "negative"), (60.0, 1.0, "hard limit"),
    (11.0, 10.5, "T_BP"), (1.0, "x", "not a number")])
def test_validator_rejects_and_keeps_the_last_good_setpoint(t1, t2, needle):
    v = SetpointValidator(T_BP)
    assert v.validate(3.0, 4.0).accepted
    res = v.validate(t1, t2)
    assert not res.accepted and needle in res.reason
    assert res.setpoint == (3.0, 4.0) == v.setpoint
    assert v.rejections == 1


def test_validator_total_margin_and_allow_beyond_critical():
    assert T_BP == pytest.approx(22.043, abs=T_BP_DECIMALS_ABS_N)
    v = SetpointValidator(T_BP)
    assert v.validate(10.0, 0.95 * T_BP - 10.0 - 1e-9).accepted
    assert not v.validate(10.0, 0.95 * T_BP - 10.0 + 1e-3).accepted
    beyond = SetpointValidator(T_BP, allow_beyond_critical=True)
    assert beyond.validate(12.0, 12.0).accepted
    assert not beyond.validate(46.0, 0.0).accepted  # the hard limit still holds
