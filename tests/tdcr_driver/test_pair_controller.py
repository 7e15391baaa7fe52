"""The common/differential PI of both tendons (TensionPairPI), with injected time: exact
equivalence with two per-tendon PIs at equal gains, the modal law by hand, anti-windup,
bumpless start, and the coupled step on the rig plant that per-tendon gains cannot settle."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.tolerances import (
    CLOCK_ROUND_OFF_S,
    ROUND_OFF_ABS,
    SENSOR_NOISE_N,
    SETTLE_BAND_N,
    SETTLE_S,
    STEP_OVERSHOOT_PCT,
)

from tdcr_driver.pi_controller import PIGains, TensionPairPI, TensionPI
from tdcr_driver.plant import RigParams, RigPlant

DT = 0.05
CONFIG = Path(__file__).resolve().parents[2] / "src/tdcr_driver/config/tension_controller.yaml"


def test_equal_mode_gains_are_two_independent_per_tendon_pis():
    g = PIGains(kp=0.03, ki=0.2, feed_forward=0.01, duty_rate_per_s=math.inf,
                duty_min=-1.0, duty_max=1.0)
    pair, singles = TensionPairPI(g), [TensionPI(g), TensionPI(g)]
    pair.reset((0.1, 0.05))
    for pi, c in zip(singles, (0.1, 0.05), strict=True):
        pi.reset(c)
    rng = np.random.default_rng(3)
    for _ in range(200):
        sp = rng.uniform(2, 10, 2)  # errors of +-1 N keep the integrators off their bounds
        me = sp + rng.uniform(-1, 1, 2)
        dt = rng.uniform(0.01, 0.1)
        d = pair.update(sp, me, dt)
        ref = [pi.update(s, m, dt) for pi, s, m in zip(singles, sp, me, strict=True)]
        assert d == pytest.approx(ref, abs=ROUND_OFF_ABS)
        assert pair.integrators == pytest.approx([pi.integrator for pi in singles],
                                                 abs=ROUND_OFF_ABS)


def test_modal_law_by_hand():
    g = PIGains(kp=0.02, ki=0.1, kp_differential=0.2, ki_differential=1.0,
                duty_rate_per_s=math.inf)
    pair = TensionPairPI(g)
    pair.reset((0.0, 0.0))
    pair.update((3.0, 1.0), (1.0, 1.0), DT)  # bumpless: the output stays at 0 (plus I)
    # e = (2, 0): e_c = 1, e_d = 1; after the first step I_c = -kp e_c + ki e_c dt, ...
    i_c = -0.02 * 1 + 0.1 * 1 * DT
    i_d = -0.2 * 1 + 1.0 * 1 * DT
    assert pair.integrators == pytest.approx((i_c + i_d, i_c - i_d))
    d = pair.update((3.0, 1.0), (2.0, 2.0), DT)  # e = (1, -1): e_c = 0, e_d = 1
    assert d == pytest.approx((i_c + 0.2 + i_d, i_c - 0.2 - i_d))
    s1, s2 = pair.states
    assert (s1.error_n, s2.error_n) == (1.0, -1.0)
    assert (s1.command, s2.command) == pytest.approx(d)


def test_differential_anti_windup_and_saturation():
    g = PIGains(kp=0.01, ki=0.1, kp_differential=0.1, ki_differential=2.0, duty_min=-0.2,
                duty_max=0.3, duty_rate_per_s=math.inf)
    pair = TensionPairPI(g)
    for _ in range(400):  # an unreachable differential setpoint: both duties saturate
        d = pair.update((40.0, 0.0), (0.0, 10.0), DT)
    assert d == (0.3, -0.2)
    i1, i2 = pair.integrators
    assert abs(i1) <= 0.5 and abs(i2) <= 0.5  # held, not wound up to ki e t = 2 * 25 * 20
    # when the error reverses, the outputs leave saturation within a few steps
    steps = 0
    while pair.update((0.0, 10.0), (10.0, 0.0), DT)[0] >= 0.3 and steps < 100:
        steps += 1
    assert steps <= 3


def test_bumpless_hand_over_and_gain_change():
    g = PIGains(kp=0.02, ki=0.1, feed_forward=0.02, kp_differential=0.2, ki_differential=0.8)
    pair = TensionPairPI(g)
    pair.reset((0.17, 0.04))
    assert pair.update((3.0, 2.0), (1.0, 1.5), DT) == pytest.approx((0.17, 0.04))
    before = pair.commands
    pair.set_gains(PIGains(kp=0.05, ki=0.1, kp_differential=0.3, ki_differential=0.8))
    assert pair.update((3.0, 2.0), (1.0, 1.5), DT) == pytest.approx(before)


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"setpoints_n": (1.0,)}, "setpoints_n"), ({"measured_n": (1.0, math.nan)}, "measured_n[1]"),
    ({"dt_s": 0.0}, "dt_s")])
def test_bad_update_arguments_name_the_argument(kwargs, needle):
    args = {"setpoints_n": (1.0, 1.0), "measured_n": (1.0, 1.0), "dt_s": DT, **kwargs}
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        TensionPairPI().update(**args)


def test_bad_differential_gain_names_the_field():
    with pytest.raises(ValueError, match="kp_differential"):
        PIGains(kp_differential=-0.1)


def configured_gains() -> PIGains:
    p = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    return PIGains(**p["gains"], **{k: v for k, v in p["limits"].items()
                                    if k in ("duty_min", "duty_max", "duty_rate_per_s")})


def coupled_step(gains: PIGains, before, after, hold_s=3.0, record_s=4.0, rate_hz=20.0):
    """Closed loop on the rig plant (sensor noise, 100 Hz readings, 20 Hz control): the
    readings after the step as (t, T1, T2)."""
    plant, pair = RigPlant(RigParams(), seed=1), TensionPairPI(gains)
    dt, reading, t, next_ctrl, out = 1.0 / rate_hz, plant.measure(), 0.0, 0.0, []
    while t < hold_s + record_s:
        if t >= next_ctrl - CLOCK_ROUND_OFF_S:
            plant.set_duty(*pair.update(before if t < hold_s else after, reading, dt))
            next_ctrl += dt
        plant.step(0.01)
        t += 0.01
        reading = plant.measure()
        out.append((t - hold_s, *reading))
    return np.array(out)


def settling_time(t, y, target, window_s=0.5, band_n=SETTLE_BAND_N):
    """When the moving mean over ``window_s`` enters +-band_n for good (s after the step)."""
    after = t >= 0
    t, y = t[after], y[after]
    w = round(window_s / 0.01)
    mean = np.convolve(y, np.ones(w) / w, mode="valid")
    outside = np.nonzero(np.abs(mean - target) > band_n)[0]
    if not outside.size:
        return t[w - 1]
    return math.inf if outside[-1] + 1 >= mean.size else t[w - 1:][outside[-1] + 1]


def test_coupled_step_settles_with_the_configured_gains_and_not_per_tendon():
    """Tendon 1 2 -> 15 N, tendon 2 held at 2 N (the issue's coupled step)."""
    g = configured_gains()
    assert g.differential[0] > 3 * g.kp  # the configuration does split the modes
    r = coupled_step(g, (2.0, 2.0), (15.0, 2.0))
    t = r[:, 0]
    assert settling_time(t, r[:, 1], 15.0) <= SETTLE_S
    assert settling_time(t, r[:, 2], 2.0) <= SETTLE_S
    assert np.max(r[t >= 0, 1]) <= (15.0 + STEP_OVERSHOOT_PCT / 100 * 13.0
                                    + 3 * SENSOR_NOISE_N)  # 5 % (+ 3 sigma noise)
    # the same loop with per-tendon gains (the differential mode as slow as the common one)
    per_tendon = PIGains(kp=g.kp, ki=g.ki, feed_forward=g.feed_forward,
                         duty_min=g.duty_min, duty_max=g.duty_max,
                         duty_rate_per_s=g.duty_rate_per_s)
    slow = coupled_step(per_tendon, (2.0, 2.0), (15.0, 2.0))
    assert settling_time(slow[:, 0], slow[:, 1], 15.0) > 2.5


def test_setpoint_weight_scales_the_setpoint_in_the_proportional_term_only():
    g = PIGains(kp=0.1, ki=1.0, setpoint_weight=0.5, duty_rate_per_s=math.inf)
    pi = TensionPI(g)
    pi.update(0.0, 0.0, DT)  # bumpless start at 0
    # P on (b sp - meas) = 0.5 * 4 - 1 = 1; I integrates the full error 3 from this step on
    assert pi.update(4.0, 1.0, DT) == pytest.approx(0.1 * 1.0)
    assert pi.update(4.0, 1.0, DT) == pytest.approx(0.1 * 1.0 + 1.0 * 3.0 * DT)
    pair = TensionPairPI(PIGains(kp=0.1, ki=0.0, kp_differential=0.2, ki_differential=0.0,
                                 setpoint_weight=1.0, setpoint_weight_differential=0.5,
                                 duty_rate_per_s=math.inf))
    pair.update((0.0, 0.0), (0.0, 0.0), DT)
    d1, d2 = pair.update((6.0, 2.0), (1.0, 1.0), DT)
    p_c = 0.1 * 0.5 * ((6 + 2) - (1 + 1))        # b = 1
    p_d = 0.2 * 0.5 * (0.5 * (6 - 2) - (1 - 1))  # b_d = 0.5
    assert (d1, d2) == pytest.approx((p_c + p_d, p_c - p_d))


def test_bad_setpoint_weight_names_the_field():
    with pytest.raises(ValueError, match="setpoint_weight_differential"):
        PIGains(setpoint_weight_differential=0.0)
    with pytest.raises(ValueError, match="setpoint_weight"):
        PIGains(setpoint_weight=1.5)
