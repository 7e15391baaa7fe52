"""Stiffness fits and tracking statistics against values computed by hand / by numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.tolerances import (
    COVERAGE_MAX,
    COVERAGE_MIN,
    EXACT_FIT_CONFIDENCE_REL,
    EXACT_FIT_REL,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
)

from tdcr_softening.experiment.stiffness import PAPER_WEIGHTS_G, fit_stiffness, weight_force_n
from tdcr_softening.experiment.tracking import tracking_stats


def test_weights_are_converted_with_standard_gravity():
    assert weight_force_n(10.0) == pytest.approx(0.0980665)
    assert weight_force_n(PAPER_WEIGHTS_G[0]) == pytest.approx(0.002 * 9.80665)
    with pytest.raises(ValueError, match="mass_g"):
        weight_force_n(-1.0)


def test_exact_line_gives_exact_stiffness():
    f = np.array([weight_force_n(m) for m in PAPER_WEIGHTS_G] * 5)
    d = 0.003 + f / 9.41  # offset removed by the fit
    fit = fit_stiffness(f, d)
    assert fit.stiffness == pytest.approx(9.41, rel=EXACT_FIT_REL)
    assert fit.offset_m == pytest.approx(0.003, abs=ROUND_OFF_ABS)
    assert fit.r_squared == pytest.approx(1.0)
    assert fit.confidence[0] == pytest.approx(9.41, rel=EXACT_FIT_CONFIDENCE_REL)


def test_noisy_line_confidence_covers_the_truth():
    rng = np.random.default_rng(0)
    f = np.array([weight_force_n(m) for m in PAPER_WEIGHTS_G] * 5)
    covered = 0
    for _ in range(200):
        d = f / 5.74 + rng.normal(0.0, 5e-4, f.size)
        lo, hi = fit_stiffness(f, d).confidence
        covered += lo <= 5.74 <= hi
    assert COVERAGE_MIN <= covered / 200 <= COVERAGE_MAX  # a 95 % interval
    # the slope agrees with numpy's own least squares
    d = f / 5.74 + rng.normal(0.0, 5e-4, f.size)
    slope = np.polyfit(f, d, 1)[0]
    assert fit_stiffness(f, d).stiffness == pytest.approx(1.0 / slope, rel=ROUND_OFF_REL)


def test_bad_fits():
    with pytest.raises(ValueError, match="at least 3"):
        fit_stiffness([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="all be equal"):
        fit_stiffness([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="finite"):
        fit_stiffness([1.0, 2.0, math.nan], [1.0, 2.0, 3.0])


def test_tracking_uses_the_setpoint_in_force():
    ts = [0.0, 1.0]
    sp = [1.0, 10.0]
    tm = np.linspace(0.0, 2.0, 201)
    me = np.where(tm < 1.0, 1.05, 9.95)
    st = tracking_stats(ts, sp, tm, me, window=(1.0, 2.0))
    assert st.mean_error_n == pytest.approx(-0.05)
    assert st.max_abs_error_n == pytest.approx(0.05)
    assert st.n == 101
