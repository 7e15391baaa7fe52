"""The ``tdcr`` tool against real nodes in their own processes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from support.processes import start, stop
from support.tolerances import PLANNED_STIFFNESS_REL, SETPOINT_RATE_MIN_HZ

BIN = Path(sys.executable).parent


def tdcr(*args, rc=0, timeout=60):
    p = subprocess.run([str(BIN / "tdcr"), *args], capture_output=True, text=True,
                       timeout=timeout)
    assert p.returncode == rc, p.stdout + p.stderr
    return p


@pytest.fixture(scope="module")
def nodes():
    soft = start("softening_node", "--ros-args", "-p", "design.friction_coefficient:=0.0")
    model = subprocess.Popen([str(BIN / "model_node")], stdout=subprocess.DEVNULL,
                             stderr=subprocess.STDOUT)
    yield
    stop(soft)
    model.terminate()
    model.wait(timeout=10)


def test_call_prints_the_response(nodes):
    out = json.loads(tdcr("call", "model/forward_statics", '{"tension_1": 5.0}',
                          "--json").stdout)
    assert out["success"] is True
    assert out["configuration"]["tip_angle"] < 0
    bad = tdcr("call", "model/forward_statics", '{"tension_9": 1}', rc=2)
    assert "tension_9" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_command_and_echo_state(nodes):
    p = tdcr("command", "--theta", str(-math.pi / 4), "--stiffness", "10", "--direction", "y")
    assert p.stdout.startswith("accepted")
    state = json.loads(tdcr("echo", "softening/state", "--json").stdout.splitlines()[0])
    assert state["active"] is True and state["predicted_stiffness"] == pytest.approx(
        10, PLANNED_STIFFNESS_REL)
    p = tdcr("command", "--theta", str(-math.pi / 4), "--stiffness", "50", rc=1)
    assert "rejected" in p.stdout and "achievable range" in p.stdout
    tdcr("command", "--theta", "0.1", rc=2)


def test_status_lists_nodes_and_rates(nodes):
    tdcr("command", "--theta", "-0.3", "--total-tension", "10")
    out = tdcr("status", "--seconds", "1.5").stdout
    assert "/tdcr/model" in out and "/tdcr/softening" in out
    assert "/tdcr/tension_setpoints" in out
    rate = next(ln for ln in out.splitlines() if "/tdcr/tension_setpoints" in ln)
    assert float(rate.split()[1]) > SETPOINT_RATE_MIN_HZ  # published at 20 Hz while active
