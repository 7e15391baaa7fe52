"""The driver's console script, launch file, parameter file and docs as installed."""

from __future__ import annotations

import ast
import sys
from importlib import metadata
from pathlib import Path

import rclpy
import yaml
from driver_helpers import BIN, CONFIG, ROOT


def test_console_script_and_share_files_are_installed():
    eps = {(ep.name, ep.value) for ep in metadata.distribution("tdcr_driver").entry_points
           if ep.group == "console_scripts"}
    assert ("driver_node", "tdcr_driver.nodes.driver_node:main") in eps
    assert (BIN / "driver_node").exists()
    share = Path(sys.prefix) / "share" / "tdcr_driver"
    for rel in ("launch/driver.launch.py", "config/driver.yaml", "doc/protocol.md"):
        assert (share / rel).read_text() == (ROOT / "src" / "tdcr_driver" / rel).read_text()


def test_launch_file_starts_the_lifecycle_node_with_the_config():
    launch = ROOT / "src" / "tdcr_driver" / "launch" / "driver.launch.py"
    text = launch.read_text()
    calls = [n for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Call)
             and getattr(n.func, "id", "") == "LifecycleNode"]
    assert len(calls) == 1
    kw = {k.arg: k.value for k in calls[0].keywords}
    assert (kw["package"].value, kw["executable"].value) == ("tdcr_driver", "driver_node")
    assert (kw["name"].value, kw["namespace"].value) == ("driver", "tdcr")
    assert "driver.yaml" in text


def test_every_parameter_in_the_yaml_is_declared(ros_context):
    from tdcr_driver.nodes.driver_node import DriverNode

    def flatten(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flatten(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}"

    params = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    node = DriverNode(context=ros_context,
                      parameter_overrides=[rclpy.parameter.Parameter("autostart", value=False)])
    try:
        declared = set(node.list_parameters([], 0).names)   # every name, at any depth
        assert node.get_parameter("port").value == "/dev/ttyACM0"
        assert node.get_parameter("command_timeout_s").value == 0.15
        assert node.get_parameter("tension_limit_n").value == 45.0
        assert node.get_parameter("watchdog_ms").value == 200
        assert node.get_parameter("sensor_rate_hz").value == 100.0
    finally:
        node.destroy_node()
    names = set(flatten(params))
    assert names <= declared, names - declared
    assert declared - names <= {"use_sim_time", "start_type_description_service"}


def test_live_calibration_changes_are_validated(ros_context):
    from tdcr_driver.nodes.driver_node import DriverNode

    Parameter = rclpy.parameter.Parameter
    node = DriverNode(context=ros_context,
                      parameter_overrides=[Parameter("autostart", value=False)])
    try:
        bad_gain = node.set_parameters([Parameter("adc.gain_n_per_count", value=[0.0, 1.0])])
        assert not bad_gain[0].successful and "gain_n_per_unit" in bad_gain[0].reason
        short = node.set_parameters([Parameter("pmx.offset", value=[1.0])])
        assert not short[0].successful and "2 values" in short[0].reason
        ok = node.set_parameters([Parameter("adc.offset_counts", value=[100.0, 101.0])])
        assert ok[0].successful
        assert list(node.get_parameter("adc.offset_counts").value) == [100.0, 101.0]
        ro = node.set_parameters([Parameter("port", value="/dev/ttyUSB0")])
        assert not ro[0].successful  # read-only
    finally:
        node.destroy_node()
