"""The one-command simulated rig (the README's main job) and the Docker files (the launch files:
tests/tdcr_model/test_graph.py)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from support.tolerances import PRINTED_4F_ABS, RIG_PREDICTED_K_REL, RIG_TIP_ANGLE_DEG

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _run_rig(tmp_path, *extra):
    p = subprocess.run([str(BIN / "tdcr_rig"), "--steps", "1", "--out", str(tmp_path / "bag"),
                        "--logs", str(tmp_path / "logs"), *extra], capture_output=True,
                       text=True, timeout=240, cwd=tmp_path)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def test_simulated_rig_runs_the_demo_and_stops_by_itself(tmp_path):
    _check_demo(_run_rig(tmp_path), tmp_path)


def test_simulated_rig_in_one_process_runs_the_demo_and_stops_cleanly(tmp_path):
    p = _run_rig(tmp_path, "--one-process")
    assert "graph started in this process" in p.stdout
    assert "motors released (emergency stop)" in p.stderr, p.stderr
    assert "the graph's executor stopped" not in p.stderr, p.stderr
    assert "never retrieved" not in p.stderr, p.stderr  # nothing destroyed under a callback
    _check_demo(p, tmp_path)
    from tdcr_softening.bag import read_bag

    # the controller's last command, recorded in the same process: motors released
    last = read_bag(tmp_path / "bag").messages["/tdcr/motor_commands"][-1][1]
    assert list(last.data) == [0.0, 0.0]


def _check_demo(p, tmp_path):
    out = p.stdout
    assert "summary" in out
    row = out.strip().splitlines()[-1].split()
    theta_d, k_cmd, k_pred = float(row[0]), float(row[1]), float(row[2])
    theta_meas, err_deg = float(row[7]), float(row[8])
    assert theta_d == pytest.approx(-math.pi / 4, abs=PRINTED_4F_ABS)
    # the model's stiffness at the chosen T_d
    assert k_pred == pytest.approx(k_cmd, rel=RIG_PREDICTED_K_REL)
    assert k_cmd == 10.0
    # simulated tip angle averaged over 2 s, friction off
    assert abs(err_deg) < RIG_TIP_ANGLE_DEG, out
    assert math.isfinite(theta_meas)
    # the run was recorded and the bag is readable
    from tdcr_softening.bag import read_bag

    counts = read_bag(tmp_path / "bag").counts
    assert counts["/tdcr/tendon_tensions"] > 100
    assert counts["/tdcr/tension_setpoints"] > 10


def test_docker_files_name_what_exists():
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    assert "FROM ros:jazzy-ros-base" in dockerfile
    cmd = re.search(r'CMD \["ros2", "run", "(\w+)", "(\w+)"', dockerfile)
    package, executable = cmd.groups()
    scripts = {ep.name for ep in metadata.distribution(package).entry_points
               if ep.group == "console_scripts"}
    assert executable in scripts
    compose = (ROOT / "docker" / "compose.rig.yaml").read_text()
    launch = re.search(r'"(\w+)", "([\w.]+\.launch\.py)"', compose).groups()
    assert (ROOT / "src" / launch[0] / "launch" / launch[1]).is_file()
    # every package colcon builds has its package.xml
    for pkg in ("tdcr_msgs_py", "tdcr_model", "tdcr_driver", "tdcr_softening"):
        assert f"src/{pkg}/package.xml" in dockerfile
