"""tests/driver: a fixed hypothesis profile (ROS isolation and the shared fixtures are in
tests/conftest.py).

Helpers shared by these tests live in ``driver_helpers.py`` (a unique module name)."""

import os
import tempfile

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
