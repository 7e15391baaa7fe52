"""The tdcr_msgs_py interface package: pip build in the venv, and both build descriptions in sync.

The venv holds the pip build (setup.py + pyproject.toml); colcon builds CMakeLists.txt from the
same package.xml and msg/. These tests check the generated Python types, a publish/subscribe
round trip through rclpy in one process, and that CMakeLists.txt lists every interface file.
"""

import re
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from tdcr_msgs_py.msg import RobotDesign, SofteningState

PKG_DIR = Path(__file__).resolve().parents[2] / 'src' / 'tdcr_msgs_py'
INTERFACE_FILES = sorted(
    str(p.relative_to(PKG_DIR))
    for ext in ('msg', 'srv', 'action')
    for p in PKG_DIR.glob(f'{ext}/*.{ext}')
)
DISCOVERY_TIMEOUT_S = 10.0  # generous: cross-process discovery was seen to take up to ~2 s here

ROBOT_DESIGN_FIELDS = {
    'length_m': 'double',
    'num_disks': 'uint32',
    'hole_distance_m': 'double',
    'youngs_modulus_pa': 'double',
    'second_moment_m4': 'double',
    'friction_coefficient': 'double',
}

SOFTENING_STATE_FIELDS = {
    'header': 'std_msgs/Header',
    'command': 'tdcr_msgs_py/SofteningCommand',
    'active': 'boolean',
    'tension_1': 'double',
    'tension_2': 'double',
    'total_tension': 'double',
    'predicted_stiffness': 'double',
    'predicted_stiffness_xx': 'double',
    'predicted_stiffness_yy': 'double',
    'stability_margin': 'double',
    'total_tension_limit': 'double',
    'limit_source': 'string',
    'message': 'string',
}


def _example_design():
    return RobotDesign(
        length_m=0.2,
        num_disks=10,
        hole_distance_m=0.004,
        youngs_modulus_pa=54.0e9,
        second_moment_m4=4.9e-14,
        friction_coefficient=0.1,
    )


def test_robot_design_fields_and_types():
    assert RobotDesign.get_fields_and_field_types() == ROBOT_DESIGN_FIELDS
    empty = RobotDesign()
    assert all(getattr(empty, f) == 0 for f in ROBOT_DESIGN_FIELDS)


def test_softening_state_fields_and_types():
    # K along the command's direction and along both base axes (K_xx along x0, K_yy along y0)
    assert SofteningState.get_fields_and_field_types() == SOFTENING_STATE_FIELDS


def test_robot_design_checks_fields_when_asked():
    # Jazzy checks field types and ranges only with check_fields=True or
    # ROS_PYTHON_CHECK_FIELDS=1 (which ./test.sh exports).
    with pytest.raises(AssertionError):
        RobotDesign(check_fields=True, num_disks=-1)
    with pytest.raises(AssertionError):
        RobotDesign(check_fields=True, length_m='0.2')


def test_robot_design_serialization_round_trip():
    design = _example_design()
    data = serialize_message(design)
    # CDR: 4-byte encapsulation header, then 5 float64 + 1 uint32 (aligned to 8).
    assert len(data) == 4 + 8 + 8 + 8 + 8 + 8 + 8
    assert deserialize_message(data, RobotDesign) == design


def test_robot_design_publish_subscribe_in_process():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('test_msgs_build', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        qos = QoSProfile(
            depth=1,
            reliability=QoSReliabilityPolicy.RELIABLE,
            durability=QoSDurabilityPolicy.TRANSIENT_LOCAL,
        )
        received = []
        node.create_subscription(RobotDesign, 'robot_design', received.append, qos)
        publisher = node.create_publisher(RobotDesign, 'robot_design', qos)
        sent = _example_design()
        publisher.publish(sent)
        deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert received, f'no RobotDesign received within {DISCOVERY_TIMEOUT_S} s'
        assert received[0] == sent
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_cmakelists_lists_every_interface_file():
    cmake = (PKG_DIR / 'CMakeLists.txt').read_text()
    block = re.search(r'rosidl_generate_interfaces\(\s*\$\{PROJECT_NAME\}(.*?)\)', cmake, re.S)
    assert block, 'rosidl_generate_interfaces(${PROJECT_NAME} ...) not found'
    listed = sorted(re.findall(r'"([^"]+\.(?:msg|srv|action))"', block.group(1)))
    assert listed == INTERFACE_FILES


def test_installed_interface_files_match_source():
    """The venv's pip build is up to date with msg/ (run scripts/setup_venv.sh if not)."""
    share = Path(sys.prefix) / 'share' / 'tdcr_msgs_py'
    for rel in INTERFACE_FILES:
        assert (share / rel).read_text() == (PKG_DIR / rel).read_text(), rel
    index = Path(sys.prefix) / 'share' / 'ament_index' / 'resource_index'
    assert (index / 'rosidl_interfaces' / 'tdcr_msgs_py').is_file()
