"""tests/driver: isolate ROS 2 (when pytest is run directly) and fix the hypothesis profile.

Helpers shared by these tests live in ``driver_helpers.py`` (a unique module name: several
conftest.py files exist in tests/, so none is imported by name)."""

import os
import random
import tempfile

os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 199)))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
if 'ROS_LOG_DIR' not in os.environ:
    _ros_tmp = tempfile.mkdtemp(prefix='tdcr-ros-')
    os.environ['ROS_LOG_DIR'] = os.path.join(_ros_tmp, 'log')
    os.environ.setdefault('ROS_HOME', os.path.join(_ros_tmp, 'home'))

# hypothesis caches to .hypothesis/ in the working directory: keep the work tree clean.
os.environ.setdefault('HYPOTHESIS_STORAGE_DIRECTORY',
                      os.path.join(tempfile.gettempdir(), 'tdcr-hypothesis'))

from hypothesis import HealthCheck, settings

# Derandomized (the same examples every run: never flaky), no example database in the work
# tree, no per-example deadline (a loaded 2-core machine).
settings.register_profile(
    'tdcr', derandomize=True, database=None, deadline=None, max_examples=200,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile('tdcr')


import pytest  # noqa: E402


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the item, so fixtures can tell a failed test."""
    outcome = yield
    report = outcome.get_result()
    setattr(item, f"rep_{report.when}", report)
