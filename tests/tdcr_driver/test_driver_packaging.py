"""The driver's console script, launch file, parameter file and docs as installed."""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

import rclpy
from support.processes import BIN, ROOT


def test_console_script_and_share_files_are_installed():
    eps = {(ep.name, ep.value) for ep in metadata.distribution("tdcr_driver").entry_points
           if ep.group == "console_scripts"}
    assert ("driver_node", "tdcr_driver.nodes.driver_node:main") in eps
    assert (BIN / "driver_node").exists()
    share = Path(sys.prefix) / "share" / "tdcr_driver"
    for rel in ("launch/driver.launch.py", "config/driver.yaml", "doc/protocol.md"):
        assert (share / rel).read_text() == (ROOT / "src" / "tdcr_driver" / rel).read_text()


def test_driver_defaults(ros_context):
    """(Every parameter of driver.yaml is declared and equals the default:
    tests/tdcr_model/test_graph.py.)"""
    from tdcr_driver.nodes.driver_node import DriverNode

    node = DriverNode(context=ros_context,
                      parameter_overrides=[rclpy.parameter.Parameter("autostart", value=False)])
    try:
        assert node.get_parameter("port").value == "/dev/ttyACM0"
        assert node.get_parameter("command_timeout_s").value == 0.15
        assert node.get_parameter("tension_limit_n").value == 45.0
        assert node.get_parameter("watchdog_ms").value == 200
        assert node.get_parameter("sensor_rate_hz").value == 100.0
    finally:
        node.destroy_node()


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
