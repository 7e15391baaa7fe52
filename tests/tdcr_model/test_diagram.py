"""Bifurcation diagrams with discovery of disconnected branches: the paper's Figs. 3, 5b, 10,
11 and 12, asserted on the computed diagram (counts, special points, stability)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from support.tolerances import (
    NEWTON_ABS,
    PAPER_DIGITS_REL,
    PAPER_LIMIT_POINT_REL,
    SHAPE_ZERO_ABS,
    T_BP_DECIMALS_ABS_N,
)

from tdcr_model.cli import main as cli_main
from tdcr_model.diagram import build_diagram
from tdcr_model.statics import sample_backbone


def _segment_curvatures(design, x):
    """Mean curvature of each subsegment (1/m) from the backbone samples."""
    bb = sample_backbone(design, x, 20)
    k = 20
    return [float(np.mean(bb.curvature[i * k:(i + 1) * k + 1])) for i in range(design.num_disks)]


@pytest.fixture(scope="module")
def fig3(one_disk):
    return build_diagram(one_disk, "tension-1", (0.0, 50.0), discover=True, discover_at=[35.0])


@pytest.fixture(scope="module")
def fig11(two_disk_frictionless):
    return build_diagram(two_disk_frictionless, "tension-both", (0.0, 40.0), discover=True,
                         discover_at=[25.0])


@pytest.fixture(scope="module")
def fig10(two_disk_frictionless):
    return build_diagram(two_disk_frictionless, "tension-1", (0.0, 40.0), discover=True,
                         discover_at=[35.0])


def test_fig3_one_disk_single_tendon(fig3):
    lps = [sp for sp in fig3.special_points if sp.kind == "LP"]
    assert len(lps) == 1 and lps[0].parameter == pytest.approx(29.3, rel=PAPER_LIMIT_POINT_REL)
    # Branch 1 (from the straight rod) has no special point: disconnected from Branch 2
    assert not fig3.branches[0].special_points
    assert fig3.branches[lps[0].branch].origin.startswith("discovery")
    above = fig3.configurations_at(35.0)
    assert len(above) == 3 and sum(1 for c in above if not c.stable) == 1
    below = fig3.configurations_at(25.0)
    assert len(below) == 1 and below[0].stable


def test_fig11_two_disks_both_tendons(fig11, two_disk_frictionless):
    d = two_disk_frictionless
    bp = next(sp for sp in fig11.special_points if sp.kind == "BP")
    assert bp.parameter == pytest.approx(22.04, rel=PAPER_DIGITS_REL) and bp.multiplicity == 2
    cfgs = fig11.configurations_at(25.0)
    assert len(cfgs) == 9
    assert sum(1 for c in cfgs if c.stable) == 4
    kinds = {"straight": 0, "S": 0, "C": 0, "one straight": 0}
    for c in cfgs:
        u = _segment_curvatures(d, c.state)
        if max(abs(v) for v in u) < NEWTON_ABS:
            kinds["straight"] += 1
            assert not c.stable
        elif min(abs(v) for v in u) < NEWTON_ABS:
            kinds["one straight"] += 1
            assert not c.stable  # one subsegment left unbuckled
        elif u[0] * u[1] < 0:
            kinds["S"] += 1
            assert c.stable and abs(c.theta_tip) < SHAPE_ZERO_ABS
        else:
            kinds["C"] += 1
            assert c.stable
    assert kinds == {"straight": 1, "S": 2, "C": 2, "one straight": 4}


def test_fig10_two_disks_single_tendon(fig10, two_disk_frictionless):
    cfgs = fig10.configurations_at(35.0)
    assert len(cfgs) == 9
    stable = [c for c in cfgs if c.stable]
    assert len(stable) == 4
    shapes = []
    for c in stable:
        u = _segment_curvatures(two_disk_frictionless, c.state)
        shapes.append("C" if u[0] * u[1] > 0 else "S")
    assert sorted(shapes) == ["C", "C", "S", "S"]
    assert any(sp.kind == "LP" for sp in fig10.special_points)


def test_fig5b_limit_point_grows_with_the_disk_radius(one_disk):
    values = []
    for rd in (2e-3, 8e-3, 14e-3, 20e-3):
        dg = build_diagram(one_disk.with_overrides(hole_distance_m=rd), "tension-1",
                           (0.0, 80.0), discover=True, discover_at=[60.0])
        lps = [sp.parameter for sp in dg.special_points if sp.kind == "LP"]
        assert len(lps) == 1
        values.append(lps[0])
    assert all(b > a for a, b in itertools.pairwise(values))
    assert min(values) > 22.04  # T_BP < T_LP for every r_d


def test_fig12_friction_raises_the_limit_point_not_the_branch_point(two_disk):
    top = []
    for mu in (0.0, 0.1, 0.2):
        d = two_disk.with_overrides(friction_coefficient=mu)
        dg = build_diagram(d, "tension-1", (0.0, 40.0), friction_sign=1.0, discover=True,
                           discover_at=[35.0])
        top.append(max(sp.parameter for sp in dg.special_points if sp.kind == "LP"))
        both = build_diagram(d, "tension-both", (0.0, 26.0))
        bp = next(sp for sp in both.special_points if sp.kind == "BP")
        assert bp.parameter == pytest.approx(22.043, abs=T_BP_DECIMALS_ABS_N)
    assert top[0] < top[1] < top[2]


def test_cli_bifurcation_writes_json_and_plot(tmp_path, capsys):
    rc = cli_main(["bifurcation", "--design", "paper-1disk", "--vary", "tension-both",
                   "--range", "0", "30", "--count-at", "25", "--out", str(tmp_path), "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["configurations"]["count"] == 3 and data["configurations"]["stable"] == 2
    assert data["special_points"][0]["kind"] == "BP"
    assert (tmp_path / "diagram.json").stat().st_size > 0
    png = (tmp_path / "diagram.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "diagram.json").read_text())["vary"] == "tension-both"
