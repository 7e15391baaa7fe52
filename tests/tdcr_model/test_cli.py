"""The ``tdcr-model`` console script, run as a user would (a real process)."""

from __future__ import annotations

import itertools
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from support.tolerances import (
    CONVERGED_RESIDUAL_MAX,
    NEWTON_ABS,
    PAPER_DIGITS_REL,
    PAPER_FIGURE_REL,
    PAPER_TIP_FORCE_T_BP_REL,
)

_SCRIPT = Path(sys.executable).with_name("tdcr-model")
CMD = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "tdcr_model.cli"]


def run(*args: str, check_rc: int = 0) -> subprocess.CompletedProcess:
    p = subprocess.run([*CMD, *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == check_rc, p.stderr
    return p


def run_json(*args: str) -> dict:
    return json.loads(run(*args, "--json").stdout)


def test_console_script_is_installed():
    assert shutil.which("tdcr-model", path=str(_SCRIPT.parent)) is not None


def test_forward_json():
    d = run_json("forward", "--design", "paper-2disk", "--t1", "10", "--t2", "0")
    assert d["converged"] is True and d["stable"] is True
    assert set(d["tip"]) == {"x", "y", "theta"}
    assert d["tip"]["theta"] < 0 < d["tip"]["x"]
    assert d["residual"] < CONVERGED_RESIDUAL_MAX and d["iterations"] >= 1


def test_forward_with_tip_force_and_overrides():
    d = run_json("forward", "--design", "paper-1disk", "--t1", "0", "--t2", "0",
                 "--tip-force", "1", "--tip-angle", "0", "--length", "0.3")
    assert d["converged"] and d["tip"]["x"] > 0


def test_inverse_json():
    d = run_json("inverse", "--design", "paper-2disk", "--friction", "0",
                 "--theta", str(-math.pi / 4), "--total-tension", "13")
    assert d["converged"] and d["feasible"]
    assert d["t1"] + d["t2"] == pytest.approx(13.0, abs=NEWTON_ABS)
    assert d["tip"]["theta"] == pytest.approx(-math.pi / 4, abs=NEWTON_ABS)


def test_critical_force_json():
    d = run_json("critical-force", "--design", "paper-1disk")
    assert d["analytic"] == pytest.approx(22.04, rel=PAPER_DIGITS_REL)
    assert d["numeric"] == pytest.approx(22.04, rel=PAPER_DIGITS_REL)
    d = run_json("critical-force", "--design", "paper-1disk", "--tip-force", "2")
    assert d["numeric"] == pytest.approx(15.43, rel=PAPER_TIP_FORCE_T_BP_REL)


def test_stiffness_json_both_ways():
    d = run_json("stiffness", "--design", "paper-2disk", "--friction", "0",
                 "--theta", str(-math.pi / 4), "--total-tension", "13")
    assert d["ok"] and d["mode"] == "fixed-tensions"
    assert d["kyy"] == pytest.approx(9.41, rel=PAPER_FIGURE_REL)
    assert len(d["compliance"]) == 2 and len(d["compliance"][0]) == 2
    h = run_json("stiffness", "--design", "paper-2disk", "--t1", "5", "--t2", "5",
                 "--mode", "held-angle")
    assert h["ok"] and h["t1"] == 5.0


def test_sweep_csv_and_json():
    p = run("sweep", "--design", "paper-2disk", "--vary", "tension-1", "--range", "0", "2",
            "--step", "0.5", "--csv")
    lines = p.stdout.strip().splitlines()
    assert lines[0] == "parameter,converged,x,y,theta,stable"
    assert len(lines) == 6
    thetas = [float(row.split(",")[4]) for row in lines[1:]]
    assert thetas[0] == 0.0 and all(b < a for a, b in itertools.pairwise(thetas))
    d = run_json("sweep", "--vary", "tension-both", "--range", "0", "30", "--step", "10")
    stable = [r["stable"] for r in d["rows"]]
    assert stable == [True, True, True, False]  # straight rod beyond T_BP = 22.04 N


@pytest.mark.parametrize(("args", "needle"), [
    (["forward", "--t1", "nan", "--t2", "0"], "--t1"),
    (["forward", "--t1", "1", "--t2", "-3"], "--t2"),
    (["forward", "--t1", "1", "--t2", "0", "--disks", "0"], "--disks"),
    (["forward", "--t1", "1", "--t2", "0", "--length", "-1"], "--length"),
    (["forward", "--t1", "1", "--t2", "0", "--friction", "-0.1"], "--friction"),
    (["stiffness", "--t1", "1"], "--t2"),
    (["sweep", "--vary", "tension-1", "--range", "5", "0", "--step", "1"], "--range"),
    (["forward", "--t1", "1", "--t2", "0", "--design", "nope"], "--design"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle):
    p = run(*args, check_rc=2)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert needle in lines[0]


def test_demo_prints_a_table():
    out = run("demo").stdout
    assert "critical tension" in out and "22.043" in out
