"""Isolate ROS 2 tests when pytest is run directly (./test.sh sets these already)."""

import os
import random
import tempfile

os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 199)))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if 'ROS_LOG_DIR' not in os.environ:
    _ros_tmp = tempfile.mkdtemp(prefix='tdcr-ros-')
    os.environ['ROS_LOG_DIR'] = os.path.join(_ros_tmp, 'log')
    os.environ.setdefault('ROS_HOME', os.path.join(_ros_tmp, 'home'))

import pytest
import rclpy


@pytest.fixture(scope="module")
def ros_context():
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)
