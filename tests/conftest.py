"""Shared by every test directory: ROS 2 isolation when pytest is run directly (./test.sh sets
these already), a per-module rclpy context, and each phase's report kept on the item.

Each run gets its own ROS domain (random ROS_DOMAIN_ID in 100-199), discovery limited to this
host, and ROS logs in a temporary folder; this happens before anything imports rclpy. Helpers
shared by the tests of one directory live in uniquely named modules there (e.g.
``driver_helpers.py``, ``loop_probe.py``); conftest.py files are never imported by name.
"""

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


@pytest.fixture(scope="module")
def ros_context():
    """An rclpy context of its own for the test module (initialised, shut down after)."""
    import rclpy

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the item (``item.rep_call``), so fixtures can tell a
    failed test and print what they collected only then."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)
