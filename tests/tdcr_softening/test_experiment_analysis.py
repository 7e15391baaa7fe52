"""Stiffness experiments, tracking and point clouds analysed from real bags (MCAP + sqlite3).

Every bag is written here from data generated in the test (a known linear compliance with
noise, or direct forward statics solves), then read back by the analysis; references are
computed independently of the analysis code.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from support import experiment_bags as eb
from support.tolerances import (
    ABSOLUTE_ONLY,
    CLOCK_ROUND_OFF_S,
    CLOUD_TIP_M,
    EXACT,
    EXTRACTION_NODE_M,
    FLOAT32_REL,
    MEAN_DISPLACEMENT_ABS_M,
    NOISY_FIT_REL,
    NONLINEAR_K_ERROR_PCT,
    NONLINEAR_K_REL,
    POINT_DECODE_ABS,
    PRINTED_4G_REL,
    ROUND_OFF_ABS,
    ROUND_OFF_REL,
    SAME_FLOAT_ABS,
    SETTLED_TAIL_M,
    SMALL_FORCE_FD_REL,
    SMALL_FORCE_LINE_REL,
    TRACKING_MAX_ERROR_N,
    TRACKING_MEAN_ERROR_N,
)

from tdcr_model.design import PRESETS
from tdcr_model.shape import points_from_pointcloud2
from tdcr_model.statics import TipForce, forward_statics, inverse_statics
from tdcr_softening.bag import LATCHED_QOS, SENSOR_QOS, BagWriter
from tdcr_softening.experiment.data import (
    ExperimentError,
    ExperimentTopics,
    read_experiment,
    read_point_clouds,
)
from tdcr_softening.experiment.segments import segment_experiment
from tdcr_softening.experiment.stiffness import (
    PAPER_WEIGHTS_G,
    analyse_stiffness,
    predict_group,
    weight_force_n,
)
from tdcr_softening.experiment.tracking import analyse_tracking

DESIGN = PRESETS["paper-2disk"]
SNAPSHOT = {"design": {"source": "/tdcr/model", **DESIGN.to_dict()}}
WEIGHTS_N = [weight_force_n(m) for m in PAPER_WEIGHTS_G]


def forces_along(phi: float, magnitudes=WEIGHTS_N):
    return [(f * math.cos(phi), f * math.sin(phi)) for f in magnitudes]


# ------------------------------------------------------------------ (a) linear compliance
def compliance(t1, t2):
    """A known compliance (m/N) that softens with the total tension."""
    total = t1 + t2
    return (1.0 + 0.04 * total) * np.array([[0.05, 0.012], [0.012, 0.08]])


def linear_tip(t1, t2, fx, fy):
    base = np.array([0.01 * (t1 - t2), 0.4 - 1e-3 * (t1 + t2)])
    return base + compliance(t1, t2) @ np.array([fx, fy])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_known_linear_compliance_is_recovered(tmp_path, storage):
    phi = -math.pi / 2 + 0.3
    configs = [(9.0, 4.0), (11.5, 5.5)]
    exp = eb.Experiment(configs, forces_along(phi), linear_tip, trials=3, noise_m=1e-4, seed=3)
    path = exp.write(tmp_path / "bag", storage=storage)
    result = analyse_stiffness(read_experiment(path), compare_model=False)
    assert [g.total_tension_n for g in result.groups] == pytest.approx([13.0, 17.0],
                                                                       abs=ROUND_OFF_ABS)
    fhat = np.array([math.cos(phi), math.sin(phi)])
    for g, (t1, t2) in zip(result.groups, configs, strict=True):
        k_true = 1.0 / (fhat @ compliance(t1, t2) @ fhat)
        assert g.trials == 3 and g.forces_n.size == 3 * len(WEIGHTS_N)
        assert g.setpoints_n == pytest.approx((t1, t2))
        assert g.direction == pytest.approx(tuple(fhat), abs=ROUND_OFF_ABS)
        lo, hi = g.fit.confidence
        assert lo <= k_true <= hi
        assert g.stiffness_n_per_m == pytest.approx(k_true, rel=NOISY_FIT_REL)
        assert g.prediction is None
        # Fig. 18's bands: one sample per trial at each weight, around |F| / K
        assert [w.force_n for w in g.weights] == pytest.approx(WEIGHTS_N, abs=ROUND_OFF_ABS)
        for w in g.weights:
            assert w.n == 3 and w.min_m <= w.mean_m <= w.max_m
            assert w.mean_m == pytest.approx(w.force_n / k_true, abs=MEAN_DISPLACEMENT_ABS_M)
    # each configuration change cuts one segment (the last weight before it); nothing else
    dropped = [s for s in result.segments if not s.kept]
    assert len(dropped) == len(configs) - 1
    assert all("setpoints changed" in s.reason for s in dropped)
    assert result.notes == ()  # same frames, every loaded segment has its reference


def test_as_dict_is_json(tmp_path):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=2)
    result = analyse_stiffness(read_experiment(exp.write(tmp_path / "bag")), design=DESIGN)
    data = json.loads(json.dumps(result.as_dict()))
    g = result.groups[0]
    assert data["groups"][0]["stiffness_n_per_m"] == pytest.approx(g.stiffness_n_per_m)
    assert data["groups"][0]["prediction"]["linearised_n_per_m"] == pytest.approx(
        g.prediction.linearised_n_per_m)
    assert data["design"] == DESIGN.to_dict() and data["design_source"] == "given"
    assert len(data["trials"]) == 2 and data["trials"][1]["forces_n"] == pytest.approx(WEIGHTS_N)
    assert data["trials"][0]["displacements_m"] == pytest.approx(
        result.trials[0].displacements_m.tolist())


# ------------------------------------------------------------------ (b) statics core
@cache
def statics_tip(t1, t2, fx, fy):
    """Independent reference: a cold-started forward statics solve per load (no warm start)."""
    res = forward_statics(DESIGN, t1, t2, TipForce.from_vector(fx, fy))
    assert res.converged, res.message
    return (res.tip.x, res.tip.y)


@cache
def paper_tensions(total):
    inv = inverse_statics(DESIGN, -math.pi / 4, total)
    assert inv.success, inv.message
    return (inv.t1, inv.t2)


@pytest.fixture(scope="module")
def statics_bag(tmp_path_factory):
    configs = [paper_tensions(13.0), paper_tensions(17.0)]
    exp = eb.Experiment(configs, forces_along(-math.pi / 2), statics_tip, trials=2,
                        tension_noise_n=0.02, seed=5)
    return exp.write(tmp_path_factory.mktemp("statics") / "bag", parameters=SNAPSHOT), exp


def test_statics_bag_matches_the_nonlinear_prediction(statics_bag):
    path, _ = statics_bag
    result = analyse_stiffness(read_experiment(path))  # the design from the bag
    assert result.design == DESIGN and result.design_source == "bag (/tdcr/model)"
    assert len(result.groups) == 2
    fhat = np.array([0.0, -1.0])
    for g in result.groups:
        pred = g.prediction
        assert pred.ok, pred.message
        assert g.stiffness_n_per_m == pytest.approx(pred.stiffness_n_per_m, rel=NONLINEAR_K_REL)
        assert abs(g.error_pct) < NONLINEAR_K_ERROR_PCT
        # an independent reference: numpy's line through the cold-started solves
        t1, t2 = g.setpoints_n
        p0 = np.array(statics_tip(t1, t2, 0.0, 0.0))
        d_ref = [(np.array(statics_tip(t1, t2, *f)) - p0) @ fhat
                 for f in forces_along(-math.pi / 2)]
        k_ref = 1.0 / np.polyfit(WEIGHTS_N, d_ref, 1)[0]
        assert g.stiffness_n_per_m == pytest.approx(k_ref, rel=NONLINEAR_K_REL)
        assert pred.stiffness_n_per_m == pytest.approx(k_ref, rel=NONLINEAR_K_REL)
        # the linearised stiffness against a finite difference of the statics (tiny force)
        eps = 1e-5
        p1 = np.array(statics_tip(t1, t2, *(eps * fhat)))
        k_fd = eps / ((p1 - p0) @ fhat)
        assert pred.linearised_n_per_m == pytest.approx(k_fd, rel=SMALL_FORCE_FD_REL)
        # the paper's weights are not small forces: the line fit differs from the slope at 0
        # by what the two independent references say
        assert pred.stiffness_n_per_m / pred.linearised_n_per_m == pytest.approx(
            k_ref / k_fd, rel=SMALL_FORCE_FD_REL)
        assert abs(k_ref / k_fd - 1.0) > 0.05
        # ... and tends to it for small forces
        small = predict_group(DESIGN, (t1, t2), forces_along(-math.pi / 2, [1e-4, 2e-4, 3e-4]))
        assert small.stiffness_n_per_m == pytest.approx(pred.linearised_n_per_m,
                                                        rel=SMALL_FORCE_LINE_REL)
        # off the axes too: the linearised stiffness is the one along the force
        phi = -math.pi / 2 + 0.7
        ghat = np.array([math.cos(phi), math.sin(phi)])
        oblique = predict_group(DESIGN, (t1, t2), forces_along(phi, [1e-4, 2e-4, 3e-4]))
        p2 = np.array(statics_tip(t1, t2, *(eps * ghat)))
        k_fd2 = eps / ((p2 - p0) @ ghat)
        assert oblique.linearised_n_per_m == pytest.approx(k_fd2, rel=SMALL_FORCE_FD_REL)
        assert oblique.stiffness_n_per_m == pytest.approx(k_fd2, rel=SMALL_FORCE_LINE_REL)
        assert abs(k_fd2 / k_fd - 1.0) > 0.05  # a different direction, a different stiffness
    k13, k17 = (g.stiffness_n_per_m for g in result.groups)
    assert k13 > k17  # softening: K decreases with the total tension (Sec. V.C)
    assert [g.total_tension_n for g in result.groups] == pytest.approx([13.0, 17.0])


def test_preset_design_overrides_and_missing_design(tmp_path):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1,
                        force_frame="")  # an empty frame is the base frame
    data = read_experiment(exp.write(tmp_path / "bag"))  # no parameter snapshot
    result = analyse_stiffness(data)
    assert result.notes == ()
    assert result.design is None and "no design" in result.design_source
    assert result.groups[0].prediction is None
    assert analyse_stiffness(data, "paper-1disk").design == PRESETS["paper-1disk"]
    with pytest.raises(ValueError, match="unknown design preset"):
        analyse_stiffness(data, "nope")


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_design_from_custom_data_and_tendon_names_by_name(tmp_path, storage):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1,
                        tendon_names=("tendon_2", "tendon_1"), force_frame="world")
    path = exp.write(tmp_path / "bag", storage=storage, parameters=SNAPSHOT,
                     skip=("/tdcr/parameters",))  # the snapshot in metadata.yaml only
    data = read_experiment(path)
    assert "/tdcr/parameters" not in data.topics
    assert data.parameters == SNAPSHOT
    # efforts listed as [tendon_2, tendon_1]: read by name
    assert np.all(data.setpoint_n == [9.0, 4.0])
    result = analyse_stiffness(data)
    assert result.design == DESIGN and result.groups[0].total_tension_n == 13.0
    assert any("tip_force frames ['world']" in n for n in result.notes)


def test_a_topic_of_another_type_is_refused(tmp_path):
    path = tmp_path / "bag"
    with BagWriter(path) as bag:
        bag.add_topic("/tdcr/tip_force", eb.STRING, SENSOR_QOS)
        bag.write("/tdcr/tip_force", eb.START_NS, eb.string("5 g"))
    with pytest.raises(ExperimentError, match="expected geometry_msgs/msg/WrenchStamped"):
        read_experiment(path, require=())


# ------------------------------------------------------------------ (c) segmentation
def test_setpoint_change_inside_a_segment_is_dropped(tmp_path):
    f1, f2, f3 = forces_along(-math.pi / 2, [0.02, 0.05, 0.07])
    exp = eb.Experiment([], [], linear_tip)
    exp.events = [
        (0.0, "setpoints", (9.0, 4.0)), (1.0, "force", (0.0, 0.0)),
        (3.0, "force", f1), (5.0, "force", f2),
        (5.8, "setpoints", (9.5, 4.0)),   # cuts f2 after 0.8 s: too short, rest dropped
        (7.0, "force", f3),               # no unloaded reference at the new setpoints
        (9.0, "force", (0.0, 0.0)), (11.0, "force", f1), (13.0, "force", f2),
        (14.9, "setpoints", (9.5, 4.5)),  # cuts the last f2 after 1.9 s: kept
    ]
    exp.end_s = 16.0
    segs = segment_experiment(read_experiment(exp.write(tmp_path / "bag")))
    starts = [s.start_s for s in segs]
    assert starts == pytest.approx([1.0, 3.0, 5.0, 5.8, 7.0, 9.0, 11.0, 13.0, 14.9])
    by_start = {round(t, 6): seg for t, seg in zip(starts, segs, strict=True)}
    cut = by_start[5.0]
    assert not cut.kept and cut.end_s == pytest.approx(5.8) and "lasts" in cut.reason
    rest = by_start[5.8]
    assert not rest.kept and "setpoints changed" in rest.reason
    assert rest.end_s == pytest.approx(7.0)
    assert by_start[13.0].kept and by_start[13.0].end_s == pytest.approx(14.9)
    assert not by_start[14.9].kept
    assert by_start[7.0].kept and by_start[7.0].total_tension_n == pytest.approx(13.5)

    result = analyse_stiffness(read_experiment(tmp_path / "bag"), compare_model=False)
    assert [len(t.loaded) for t in result.trials] == [1, 2]
    assert any("no unloaded reference" in n for n in result.notes)
    # two groups: 13 N (one sample: no fit, a message) and 13.5 N (two samples)
    assert [g.total_tension_n for g in result.groups] == pytest.approx([13.0, 13.5])
    assert all(g.fit is None and "need at least 3" in g.message for g in result.groups)
    # the kept displacements equal the compliance model's
    fhat = np.array([0.0, -1.0])
    d_ref = (compliance(9.5, 4.0) @ np.array(f2)) @ fhat
    assert result.trials[1].displacements_m[1] == pytest.approx(d_ref, abs=SETTLED_TAIL_M)


def test_short_segments_and_window_validation(tmp_path):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1,
                        dwell_s=1.2)
    data = read_experiment(exp.write(tmp_path / "bag"))
    assert all(not s.kept and "lasts" in s.reason for s in segment_experiment(data))
    with pytest.raises(ExperimentError, match="no trial"):
        analyse_stiffness(data)
    assert all(s.kept for s in segment_experiment(data, window_s=0.5, settle_s=0.5))
    with pytest.raises(ValueError, match="window_s"):
        segment_experiment(data, window_s=0.0)


def test_missing_topics_are_named_and_namespace_is_configurable(tmp_path):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1)
    path = exp.write(tmp_path / "bag", skip=("/tdcr/measured_tip",))
    with pytest.raises(ExperimentError) as info:
        read_experiment(path)
    msg = str(info.value)
    assert "/tdcr/measured_tip" in msg and "/tdcr/tip_force" in msg  # names it, lists topics
    exp2 = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1,
                         namespace="/rig")
    path2 = exp2.write(tmp_path / "bag2")
    with pytest.raises(ExperimentError, match="/tdcr/tip_force"):
        read_experiment(path2)
    renamed = ExperimentTopics(namespace="/rig", measured_tip="/rig/measured_tip")
    assert read_experiment(path2, renamed).tip_m.shape[0] > 0


# ------------------------------------------------------------------ (d) plots
def _is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plots_write_pngs_and_return_their_data(tmp_path, statics_bag):
    from tdcr_softening.experiment.plots import plot_stiffness, plot_tracking

    path, exp = statics_bag
    data = read_experiment(path)
    result = analyse_stiffness(data)
    curves = plot_stiffness(result, tmp_path / "fig18.png")
    assert _is_png(tmp_path / "fig18.png") and len(curves) == 2
    for c, g in zip(curves, result.groups, strict=True):
        assert c.total_tension_n == g.total_tension_n
        # recomputed from the raw samples: per weight mean/min/max minus the fit offset
        for k, f in enumerate(c.forces_n):
            d = g.displacements_m[np.abs(g.forces_n - f) < SAME_FLOAT_ABS]
            assert c.mean_m[k] == pytest.approx(d.mean() - g.fit.offset_m, abs=ROUND_OFF_ABS)
            assert c.min_m[k] == pytest.approx(d.min() - g.fit.offset_m, abs=ROUND_OFF_ABS)
            assert c.max_m[k] == pytest.approx(d.max() - g.fit.offset_m, abs=ROUND_OFF_ABS)
        assert c.fit_m[-1] == pytest.approx(c.line_forces_n[-1] / g.stiffness_n_per_m)
        assert c.model_m[-1] == pytest.approx(
            c.line_forces_n[-1] / g.prediction.stiffness_n_per_m)

    tracking = analyse_tracking(data)
    tcurves = plot_tracking(tracking, tmp_path / "tracking.png")
    assert _is_png(tmp_path / "tracking.png")
    assert [c.name for c in tcurves] == ["tendon_1", "tendon_2"]
    # the setpoint in force at each measurement, from the experiment's own events
    events = sorted((t, v) for t, kind, v in exp.events if kind == "setpoints")
    ev_t = np.array([t for t, _ in events])
    for k, (c, td) in enumerate(zip(tcurves, tracking.tendons, strict=True)):
        np.testing.assert_array_equal(c.measured_n, data.tension_n[:, k])
        idx = np.searchsorted(ev_t, c.measured_t_s + CLOCK_ROUND_OFF_S, side="right") - 1
        err = c.measured_n - np.array([v[k] for _, v in events])[idx]
        assert td.stats.n == c.measured_n.size
        assert td.stats.mean_error_n == pytest.approx(err.mean(), abs=ROUND_OFF_ABS)
        assert td.stats.max_abs_error_n == pytest.approx(np.abs(err).max(), abs=ROUND_OFF_ABS)
        assert (abs(td.stats.mean_error_n) < TRACKING_MEAN_ERROR_N
                and td.stats.max_abs_error_n < TRACKING_MAX_ERROR_N)


# ------------------------------------------------------------------ (e) point clouds
def test_pointcloud2_decoding_of_offsets_padding_and_byte_order():
    rng = np.random.default_rng(1)
    pts = rng.normal(0.0, 0.1, (5, 3))
    for dtype, kind in (("<f4", 7), (">f8", 8)):
        item = np.dtype(dtype).itemsize
        step, width, height = 4 * item + 3, 3, 2  # an intensity field first, 3 pad bytes
        row_step = width * step + 5                # rows padded too
        buf = np.zeros((height, row_step), dtype=np.uint8)
        full = np.vstack([pts, [[np.nan, 0.0, 0.0]]])  # 6 points, one invalid
        for i, p in enumerate(full):
            r, c = divmod(i, width)
            for k in range(3):
                o = c * step + (k + 1) * item
                buf[r, o:o + item] = np.frombuffer(np.array(p[k], dtype=dtype).tobytes(),
                                                   dtype=np.uint8)
        fields = [{"name": n, "offset": (k + 1) * item, "datatype": kind}
                  for k, n in enumerate("xyz")]
        fields.append({"name": "intensity", "offset": 0, "datatype": kind})
        got = points_from_pointcloud2(buf.tobytes(), fields, step, width, height,
                                      is_bigendian=dtype.startswith(">"), row_step=row_step)
        np.testing.assert_allclose(got, pts, rtol=FLOAT32_REL if item == 4 else ABSOLUTE_ONLY,
                                   atol=POINT_DECODE_ABS)
    with pytest.raises(ValueError, match="lack z"):
        points_from_pointcloud2(b"", fields[:2], step, 0)


def model_cloud(rng, t1, t2, count=6000, noise_m=1e-4):
    res = forward_statics(DESIGN, t1, t2)
    bb = res.backbone
    s = rng.uniform(0.0, DESIGN.length_m, count)
    xy = np.column_stack([np.interp(s, bb.s, bb.position[:, 0]),
                          np.interp(s, bb.s, bb.position[:, 1])])
    pts = np.column_stack([xy, np.zeros(count)]) + rng.normal(0.0, noise_m, (count, 3))
    return pts, bb


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_backbone_from_a_pointcloud2_bag(tmp_path, storage):
    from tdcr_model.shape import extract_backbone

    rng = np.random.default_rng(2)
    t1, t2 = paper_tensions(13.0)
    pts, bb = model_cloud(rng, t1, t2)
    path = tmp_path / "clouds"
    with BagWriter(path, storage=storage) as bag:
        bag.add_topic("/camera/points", eb.CLOUD, SENSOR_QOS)
        bag.add_topic("/tdcr/parameters", eb.STRING, LATCHED_QOS)
        bag.write("/tdcr/parameters", eb.START_NS, eb.string(json.dumps(SNAPSHOT)))
        bag.write("/camera/points", eb.START_NS + 10**9, eb.cloud(1.0, pts))
    clouds = read_point_clouds(path, "/camera/points")
    assert len(clouds) == 1 and clouds[0][0] == pytest.approx(1.0)
    np.testing.assert_allclose(clouds[0][1], pts.astype(np.float32), rtol=EXACT, atol=EXACT)
    n = 20
    nodes = extract_backbone(clouds[0][1], DESIGN.length_m, n)
    s_nodes = np.linspace(0.0, DESIGN.length_m, n + 1)
    ref = np.column_stack([np.interp(s_nodes, bb.s, bb.position[:, 0]),
                           np.interp(s_nodes, bb.s, bb.position[:, 1])])
    assert np.max(np.linalg.norm(nodes - ref, axis=1)) < EXTRACTION_NODE_M
    with pytest.raises(ExperimentError, match="/camera/nope"):
        read_point_clouds(path, "/camera/nope")
    with pytest.raises(ExperimentError, match="not sensor_msgs/msg/PointCloud2"):
        read_point_clouds(path, "/tdcr/parameters")


# ------------------------------------------------------------------ (f) the CLI
def run_cli(*args):
    exe = Path(sys.executable).with_name("tdcr_analyze")
    assert exe.exists(), f"console script {exe} is not installed (scripts/setup_venv.sh)"
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def test_cli_stiffness_table_json_and_plot(tmp_path, statics_bag):
    path, _ = statics_bag
    expected = analyse_stiffness(read_experiment(path))
    run = run_cli("stiffness", path, "--plot", tmp_path / "f.png")
    assert run.returncode == 0, run.stderr
    rows = [line.split() for line in run.stdout.splitlines()
            if line.split() and line.split()[0] in ("13.000", "17.000")]
    assert len(rows) == 2
    for row, g in zip(rows, expected.groups, strict=True):
        assert float(row[3]) == pytest.approx(g.stiffness_n_per_m, rel=PRINTED_4G_REL)
        assert float(row[-1]) == pytest.approx(g.prediction.linearised_n_per_m, rel=PRINTED_4G_REL)
    assert _is_png(tmp_path / "f.png")
    run = run_cli("stiffness", path, "--json", "--design", "paper-2disk")
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert data["design_source"] == "preset paper-2disk"
    assert [g["stiffness_n_per_m"] for g in data["groups"]] == pytest.approx(
        [g.stiffness_n_per_m for g in expected.groups], rel=ROUND_OFF_REL)


def test_cli_tracking_and_shape(tmp_path, statics_bag):
    path, _ = statics_bag
    run = run_cli("tracking", path, "--json")
    assert run.returncode == 0, run.stderr
    assert [t["name"] for t in json.loads(run.stdout)["tendons"]] == ["tendon_1", "tendon_2"]
    rng = np.random.default_rng(4)
    t1, t2 = paper_tensions(17.0)
    pts, _ = model_cloud(rng, t1, t2)
    np.save(tmp_path / "cloud.npy", pts)
    run = run_cli("shape", tmp_path / "cloud.npy", "--nodes", 10, "--design", "paper-2disk",
                  "--tensions", t1, t2, "--json")
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert len(data["nodes"]) == 11 and data["errors"]["tip_m"] < CLOUD_TIP_M
    run = run_cli("shape", tmp_path / "cloud.npy", "--nodes", 10)
    assert run.returncode == 2 and "--length-m" in run.stderr


def test_cli_shape_from_a_pointcloud2_bag(tmp_path):
    rng = np.random.default_rng(6)
    t1, t2 = paper_tensions(13.0)
    pts, bb = model_cloud(rng, t1, t2)
    path = tmp_path / "clouds"
    with BagWriter(path, storage="sqlite3") as bag:
        bag.add_topic("/tdcr/parameters", eb.STRING, LATCHED_QOS)
        bag.write("/tdcr/parameters", eb.START_NS, eb.string(json.dumps(SNAPSHOT)))
        bag.add_topic("/camera/points", eb.CLOUD, SENSOR_QOS)
        for k in range(2):  # the last cloud is used by default
            bag.write("/camera/points", eb.START_NS + k * 10**8, eb.cloud(0.1 * k, pts))
    run = run_cli("shape", path, "--topic", "/camera/points", "--nodes", 20,
                  "--tensions", t1, t2)  # design and length from the bag's snapshot
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert "[-1] at 0.100 s" in lines[0] and "L = 0.4 m" in lines[0]
    nodes = np.array([[float(v) for v in line.split()[1:]] for line in lines[2:23]])
    s_nodes = np.linspace(0.0, DESIGN.length_m, 21)
    ref = np.column_stack([np.interp(s_nodes, bb.s, bb.position[:, 0]),
                           np.interp(s_nodes, bb.s, bb.position[:, 1])])
    assert np.max(np.linalg.norm(nodes - ref, axis=1)) < EXTRACTION_NODE_M  # printed to 1 um
    assert "tip error" in lines[-1]
    run = run_cli("shape", path, "--topic", "/camera/nope", "--nodes", 8)
    assert run.returncode == 2
    assert "/camera/nope" in run.stderr and "/camera/points" in run.stderr


def test_cli_bad_input_exits_2(tmp_path):
    exp = eb.Experiment([(9.0, 4.0)], forces_along(-math.pi / 2), linear_tip, trials=1)
    path = exp.write(tmp_path / "bag", skip=("/tdcr/tip_force",))
    run = run_cli("stiffness", path)
    assert run.returncode == 2
    assert "/tdcr/tip_force" in run.stderr and "/tdcr/measured_tip" in run.stderr
    assert run.stdout == ""
    run = run_cli("stiffness", tmp_path / "no_such_bag")
    assert run.returncode == 2 and "tdcr_analyze: error" in run.stderr
    run = run_cli("stiffness", path, "--window-s", "-1")
    assert run.returncode == 2 and "window-s" in run.stderr
