"""Shared by every test directory: ROS 2 isolation when pytest is run directly (./test.sh sets
these already), a per-module rclpy context, and each phase's report kept on the item.

Each run gets its own ROS domain (random ROS_DOMAIN_ID in 100-199), discovery limited to this
host, and ROS logs in a temporary folder; this happens before anything imports rclpy. The
hypothesis profile ``tdcr`` holds for every directory. Helpers shared by tests live in
``tests/support/`` (``from support.processes import start, stop``); conftest.py files are never
imported by name.
"""

import gc
import os
import tempfile

# hypothesis caches to .hypothesis/ in the working directory: keep the work tree clean.
os.environ.setdefault('HYPOTHESIS_STORAGE_DIRECTORY',
                      os.path.join(tempfile.gettempdir(), 'tdcr-hypothesis'))

import pytest
from hypothesis import HealthCheck, settings

from tdcr_model.graph import isolate

# before any test module imports rclpy (tdcr_model.graph does not)
isolate(prefix='tdcr-ros-')

# Derandomized (the same examples every run: never flaky), no example database in the work
# tree, no per-example deadline (a loaded 2-core machine).
settings.register_profile(
    'tdcr', derandomize=True, database=None, deadline=None, max_examples=200,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile('tdcr')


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


def pytest_collection_finish(session):
    """Move everything collection created (the modules of the stack, rclpy, numpy, the tests)
    into the garbage collector's permanent generation. A full collection of the ~160,000
    objects alive after collection stops every thread of this process for ~80 ms; the tests
    run real-time threads here (a fake Arduino integrating the rig plant, a 50 Hz command
    stream to the driver, whose command timeout is 150 ms), and those pauses made them miss
    their deadlines. After the freeze a full collection only walks what the tests created."""
    gc.collect()
    gc.freeze()

