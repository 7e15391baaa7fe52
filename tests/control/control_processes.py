"""Starting the control nodes in their own processes (uniquely named helper module)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "src" / "tdcr_driver" / "config"


def node_env() -> dict:
    """The test's environment with the source trees first on PYTHONPATH, so the nodes run from
    src/ whether or not the installed copy has them yet."""
    env = dict(os.environ)
    paths = [str(ROOT / "src" / "tdcr_driver"), str(ROOT / "src" / "tdcr_model")]
    if env.get("PYTHONPATH"):
        paths.append(env["PYTHONPATH"])
    env["PYTHONPATH"] = os.pathsep.join(paths)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def start_module(module: str, *ros_args: str) -> subprocess.Popen:
    """``python -m <module> --ros-args ...`` in its own process (output kept for failures)."""
    cmd = [sys.executable, "-m", module]
    if ros_args:
        cmd += ["--ros-args", *ros_args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=node_env())


def stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    try:
        out, _ = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""
