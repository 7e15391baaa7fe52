"""ROS 2 isolation for the benchmarks (run as ``python bench/<name>.py``, so this module is
importable by name): a random domain in 100-199, discovery on this host only, logs in a
temporary folder; values already set (e.g. by ./test.sh) are kept."""

from __future__ import annotations

import os
import random
import tempfile


def isolate_ros() -> None:
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 199)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "ROS_LOG_DIR" not in os.environ:
        tmp = tempfile.mkdtemp(prefix="tdcr-bench-")
        os.environ["ROS_LOG_DIR"] = os.path.join(tmp, "log")
        os.environ.setdefault("ROS_HOME", os.path.join(tmp, "home"))
