"""Backbone extraction from synthetic point clouds and calibration on synthetic measurements
(the paper's Sec. II.C, III.C, IV.C), against the model shapes they were generated from."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.tolerances import (
    CALIBRATED_SHAPE_M,
    CALIBRATION_REL,
    EXTRACTION_NODE_M,
    EXTRACTION_TIP_M,
    ROUND_OFF_ABS,
)

from tdcr_model.calibration import Measurement, calibrate, model_nodes
from tdcr_model.shape import extract_backbone, load_point_cloud, shape_errors, tip_orientation
from tdcr_model.statics import forward_statics, sample_backbone


def _cloud(design, t1, t2, rng, noise=1e-4, points=40000, width=0.0):
    """Points along the model backbone (a laser scan of ~100 points per mm) with 0.1 mm noise
    and uneven density."""
    bb = sample_backbone(design, forward_statics(design, t1, t2).x, 400)
    # uneven density: more points near the base than near the tip
    u = rng.random(points) ** 1.7
    s = u * design.length_m
    x = np.interp(s, bb.s, bb.position[:, 0])
    y = np.interp(s, bb.s, bb.position[:, 1])
    th = np.interp(s, bb.s, bb.theta)
    normal = np.column_stack([np.cos(th), np.sin(th)])  # x_b
    lateral = rng.normal(0.0, noise, points) + rng.uniform(-width, width, points)
    pts = np.column_stack([x, y]) + lateral[:, None] * normal
    return pts + rng.normal(0.0, noise / 3, pts.shape), bb


def _distance_to_curve(nodes, bb):
    """Distance of each node to the polyline through the (densely sampled) backbone."""
    a, b = bb.position[:-1], bb.position[1:]
    ab = b - a
    out = []
    for p in nodes:
        t = np.clip(np.sum((p - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
        out.append(np.min(np.linalg.norm(a + t[:, None] * ab - p, axis=1)))
    return np.array(out)


@pytest.mark.parametrize(("name", "t1", "t2"), [("one_disk", 10.0, 0.0), ("one_disk", 20.0, 0.0),
                                                ("two_disk", 12.0, 0.0), ("two_disk", 3.0, 9.0)])
def test_extraction_from_noisy_uneven_clouds(request, name, t1, t2):
    design = request.getfixturevalue(name)
    rng = np.random.default_rng(1)
    pts, bb = _cloud(design, t1, t2, rng)
    n_nodes = 40 * design.num_disks
    nodes = extract_backbone(pts, design.length_m, n_nodes)
    assert nodes.shape == (n_nodes + 1, 2)
    # every node lies on the generating backbone within 0.3 mm
    assert np.max(_distance_to_curve(nodes[1:], bb)) <= EXTRACTION_NODE_M
    # and the tip is found
    assert np.linalg.norm(nodes[-1] - bb.position[-1]) < EXTRACTION_TIP_M


def test_extraction_errors():
    with pytest.raises(ValueError, match="cloud ends"):
        extract_backbone(np.array([[0.0, 0.001], [0.0, 0.002]]), 0.2, 40)
    with pytest.raises(ValueError, match="num_nodes"):
        extract_backbone(np.zeros((3, 2)), 0.2, 0)


def test_point_cloud_files(tmp_path):
    pts = np.array([[0.0, 0.0, 0.0], [0.001, 0.05, 0.0], [0.002, 0.1, 0.01]])
    np.save(tmp_path / "c.npy", pts)
    (tmp_path / "c.csv").write_text("x,y,z\n" + "\n".join(",".join(map(str, p)) for p in pts))
    (tmp_path / "c.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n" + "\n".join(" ".join(map(str, p)) for p in pts))
    for suffix in ("npy", "csv", "ply"):
        np.testing.assert_allclose(load_point_cloud(tmp_path / f"c.{suffix}")[:, :3], pts)
    with pytest.raises(ValueError, match="format"):
        load_point_cloud(tmp_path / "c.xyz")


def test_metrics_against_hand_computed_values():
    a = np.array([[0.0, 0.0], [0.0, 0.1], [0.0, 0.2], [0.0, 0.3], [0.0, 0.4], [0.0, 0.5]])
    b = a + np.array([0.003, 0.0])
    e = shape_errors(a, b)
    assert e.tip_m == pytest.approx(0.003) and e.shape_m == pytest.approx(0.003)
    assert e.orientation_rad == pytest.approx(0.0, abs=ROUND_OFF_ABS)
    # a line tilted towards +x0: theta = -atan(dx/dy)
    tilted = np.column_stack([np.linspace(0, 0.1, 6), np.linspace(0, 0.1, 6)])
    assert tip_orientation(tilted) == pytest.approx(-math.pi / 4)


def _synthetic(design, tensions, rng, noise=3e-4, n_nodes=40):
    out = []
    for t1, t2 in tensions:
        x = forward_statics(design, t1, t2).x
        nodes = model_nodes(design, x, n_nodes)
        nodes[1:] += rng.normal(0.0, noise, nodes[1:].shape)
        out.append(Measurement(t1, t2, nodes))
    return out


def test_calibration_recovers_e_and_rd_on_one_disk(one_disk):
    rng = np.random.default_rng(7)
    truth = one_disk.with_overrides(youngs_modulus_pa=160e9, hole_distance_m=0.0142)
    meas = _synthetic(truth, [(t, 0.0) for t in np.linspace(2.7, 27.0, 10)], rng)
    res = calibrate(one_disk, meas, fit=("youngs_modulus_pa", "hole_distance_m"))
    assert res.success
    assert res.values["youngs_modulus_pa"] == pytest.approx(160e9, rel=CALIBRATION_REL)
    assert res.values["hole_distance_m"] == pytest.approx(0.0142, rel=CALIBRATION_REL)
    s = res.summary()
    assert s["after"]["tip_m"] < s["before"]["tip_m"]
    assert s["after"]["shape_m"] < CALIBRATED_SHAPE_M  # at the noise level (0.3 mm per coordinate)
    assert 0 < res.std["youngs_modulus_pa"] < CALIBRATION_REL * 160e9


def test_calibration_recovers_friction_on_two_disks(two_disk):
    rng = np.random.default_rng(3)
    truth = two_disk.with_overrides(friction_coefficient=0.25)
    start = two_disk.with_overrides(friction_coefficient=0.1)
    meas = _synthetic(truth, [(t, 0.0) for t in np.linspace(3.0, 18.0, 7)], rng, n_nodes=80)
    res = calibrate(start, meas, fit=("friction_coefficient",))
    assert res.values["friction_coefficient"] == pytest.approx(0.25, rel=CALIBRATION_REL)
