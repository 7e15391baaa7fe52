"""Multi-start discovery of equilibria (Sec. II.B) and the batch Newton solver behind it.

The counts are the paper's: Fig. 11 (two disks, both tendons, T_t = 25 N: 9 configurations,
4 stable), Fig. 10 (two disks, T1 = 35 N: 9 configurations, 4 stable) and Fig. 3 (one disk:
3 configurations above the limit point at 29.3 N, one of them unstable; 1 below it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.tolerances import ABSOLUTE_ONLY, BATCH_VS_SINGLE_ABS, SHAPE_ZERO_ABS, TWO_SOLVES_ABS

from tdcr_model.batch import solve_batch
from tdcr_model.discovery import DiscoveryResult, discover, paper_guesses
from tdcr_model.statics import TipForce, forward_statics, sample_backbone

SAMPLES = 20  # backbone samples per subsegment of a StaticsResult (default)


@pytest.fixture(scope="module")
def both_tendons(two_disk_frictionless) -> DiscoveryResult:
    return discover(two_disk_frictionless, 12.5, 12.5)


@pytest.fixture(scope="module")
def tendon_one(two_disk_frictionless) -> DiscoveryResult:
    return discover(two_disk_frictionless, 35.0, 0.0)


def _straight_subsegments(config) -> list[bool]:
    """Per subsegment: theta stays at its value at the subsegment's base disk."""
    theta = config.backbone.theta
    out = []
    for i in range(config.design.num_disks):
        seg = theta[i * SAMPLES:(i + 1) * SAMPLES + 1]
        out.append(bool(np.max(np.abs(seg - seg[0])) < SHAPE_ZERO_ABS))
    return out


def _assert_distinct(result: DiscoveryResult) -> None:
    shapes = [sample_backbone(c.design, c.x, 10).position for c in result.configurations]
    for a in range(len(shapes)):
        for b in range(a + 1, len(shapes)):
            dist = np.mean(np.linalg.norm(shapes[a] - shapes[b], axis=1))
            assert dist > 1e-3, (a, b, dist)  # distinct configurations differ by mm or more


def _assert_well_formed(result: DiscoveryResult) -> None:
    assert all(c.converged for c in result.configurations)
    assert all(c.linearization is not None for c in result.configurations)  # polished
    thetas = [c.tip.theta for c in result.configurations]
    assert np.all(np.diff(thetas) > -SHAPE_ZERO_ABS)  # sorted (ties at rounding level)
    assert len(result.stable) == result.count
    assert result.n_stable == sum(result.stable)
    _assert_distinct(result)


def test_paper_guesses_are_the_3n_8n_grid(two_disk):
    g = paper_guesses(two_disk, 10.0, 2.5)
    assert g.shape == (576, 6)
    total = 12.5
    u_max = two_disk.hole_distance_m * total / two_disk.bending_stiffness
    for i in range(2):
        assert set(np.round(g[:, 3 * i] / u_max, 12)) == {-1.0, 0.0, 1.0}
        np.testing.assert_allclose(np.hypot(g[:, 3 * i + 1], g[:, 3 * i + 2]), total)
        angles = np.round(np.mod(np.arctan2(g[:, 3 * i + 2], g[:, 3 * i + 1]), 2 * math.pi)
                          / (math.pi / 4)) % 8
        assert set(angles) == set(range(8))
    assert np.unique(g, axis=0).shape[0] == 576
    # without tension the tip force sets the scale, so the guesses are not all zero
    g0 = paper_guesses(two_disk, 0.0, 0.0, TipForce(2.0, -math.pi / 2))
    np.testing.assert_allclose(np.hypot(g0[:, 1], g0[:, 2]), 2.0)


def test_both_tendons_fig11_nine_configurations_four_stable(both_tendons):
    r = both_tendons
    _assert_well_formed(r)
    assert r.n_guesses == 576
    assert r.count == 9
    assert r.n_stable == 4
    kinds = {"straight": [], "s_shape": [], "c_shape": [], "one_straight": []}
    for c, stable in zip(r.configurations, r.stable, strict=True):
        straight = _straight_subsegments(c)
        u = c.backbone.curvature
        if all(straight):
            kinds["straight"].append((c, stable))
        elif any(straight):
            kinds["one_straight"].append((c, stable))
        elif abs(c.tip.theta) < SHAPE_ZERO_ABS:
            kinds["s_shape"].append((c, stable))
            assert np.max(np.abs(u)) > 1.0  # bent, not straight
            # the curvature keeps its sign along a subsegment and flips between them
            first, second = u[1:SAMPLES], u[SAMPLES + 1:2 * SAMPLES]
            assert np.sign(first).min() == np.sign(first).max()
            assert np.sign(first[0]) == -np.sign(second[0])
        else:
            kinds["c_shape"].append((c, stable))
    assert len(kinds["straight"]) == 1 and kinds["straight"][0][1] is False
    assert [s for _, s in kinds["s_shape"]] == [True, True]
    assert [s for _, s in kinds["c_shape"]] == [True, True]
    (c1, _), (c2, _) = kinds["c_shape"]
    assert c1.tip.theta == pytest.approx(-c2.tip.theta, abs=TWO_SOLVES_ABS)
    assert abs(c1.tip.theta) > 1.0
    assert len(kinds["one_straight"]) == 4
    assert not any(s for _, s in kinds["one_straight"])
    # the configuration continuous with the straight rod (cold start) is among them
    cold = forward_statics(r.configurations[0].design, 12.5, 12.5)
    assert min(np.max(np.abs(c.x - cold.x)) for c in r.configurations) < TWO_SOLVES_ABS


def test_tendon_one_fig10_nine_configurations_four_stable(tendon_one):
    r = tendon_one
    _assert_well_formed(r)
    assert r.count == 9
    assert r.n_stable == 4
    assert all(c.valid for c in r.configurations)
    # Branch 1 (cold start from the straight rod, stable) is among them
    cold = forward_statics(r.configurations[0].design, 35.0, 0.0)
    match = [k for k, c in enumerate(r.configurations)
             if np.max(np.abs(c.x - cold.x)) < TWO_SOLVES_ABS]
    assert len(match) == 1 and r.stable[match[0]] is True


def test_one_disk_fig3_three_configurations_above_the_limit_point(one_disk):
    above = discover(one_disk, 35.0, 0.0)
    _assert_well_formed(above)
    assert above.n_guesses == 24
    assert above.count == 3
    assert above.count - above.n_stable == 1
    below = discover(one_disk, 20.0, 0.0)  # T_LP = 29.3 N: only Branch 1
    assert below.count == 1 and below.stable == (True,)
    assert below.configurations[0].tip.theta < 0.0  # bent towards +x0


def test_mirror_symmetry_of_the_tip_angles(both_tendons):
    thetas = np.array([c.tip.theta for c in both_tendons.configurations])
    np.testing.assert_allclose(np.sort(thetas), np.sort(-thetas), atol=TWO_SOLVES_ABS)


def test_batch_agrees_with_forward_statics_on_random_guesses(two_disk, one_disk):
    rng = np.random.default_rng(7)
    agreed = 0
    for design, t1, t2, tip in ((two_disk, 30.0, 5.0, TipForce(1.0, -1.0)),
                                (one_disk, 35.0, 0.0, TipForce())):
        n, total = design.num_disks, t1 + t2
        u_max = design.hole_distance_m * total / design.bending_stiffness
        guesses = np.empty((8, 3 * n))
        for row in guesses:
            for k in range(n):
                gamma, mag = rng.uniform(0.0, 2 * math.pi), total * rng.uniform(0.5, 1.5)
                row[3 * k:3 * k + 3] = [rng.uniform(-u_max, u_max), mag * math.cos(gamma),
                                        mag * math.sin(gamma)]
        # the settings of forward_statics' Newton: 30 iterations, 12 step lengths
        batch = solve_batch(design, t1, t2, guesses, tip, max_iterations=30,
                            line_search_steps=12)
        for k, g in enumerate(guesses):
            ref = forward_statics(design, t1, t2, tip, x0=g)
            assert bool(batch.converged[k]) == ref.converged, (k, ref.message)
            if ref.converged:
                np.testing.assert_allclose(batch.x[k], ref.x, rtol=ABSOLUTE_ONLY,
                                           atol=BATCH_VS_SINGLE_ABS)
                assert batch.residual[k] <= batch.tolerance
                agreed += 1
    assert agreed >= 6


def test_bad_guesses_fail_without_raising(one_disk):
    guesses = np.array([[math.nan, 0.0, 0.0], [math.inf, 1.0, 1.0], [1e300, 1e300, -1e300],
                        [1e6, 0.0, 0.0], [0.0, 0.0, -35.0]])
    out = solve_batch(one_disk, 35.0, 0.0, guesses)
    assert out.converged.tolist() == [False, False, False, False, True]
    assert out.x.shape == (5, 3)
    assert solve_batch(one_disk, 35.0, 0.0, np.zeros((0, 3))).x.shape == (0, 3)


def test_custom_guesses_and_options(one_disk):
    r = discover(one_disk, 35.0, 0.0, guesses=[[0.0, 0.0, -35.0]], stability=False)
    assert r.n_guesses == 1 and r.count == 1 and r.stable == (None,)
    assert r.dedupe_tol_m == pytest.approx(1e-6 * one_disk.length_m)
    assert r.wall_time_s > 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"t1": -1.0}, "t1"),
    ({"dedupe_tol_m": 0.0}, "dedupe_tol_m"),
    ({"guesses": np.zeros((3, 4))}, "guesses"),
    ({"friction_sign": "sideways"}, "friction_sign"),
    ({"tip_force": (1.0, 0.0)}, "tip_force"),
])
def test_bad_arguments_are_rejected(one_disk, kwargs, match):
    args = {"t1": 35.0, "t2": 0.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        discover(one_disk, **args)
