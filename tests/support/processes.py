"""The stack's nodes and tools in their own processes, always through the installed entry
points: the console scripts next to this Python (what ``./test.sh`` installed from ``src/``)
and the config files installed under ``<prefix>/share``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The venv's console scripts (``model_node``, ``tdcr_rig``, ...).
BIN = Path(sys.executable).parent
#: Time a process has to stop after SIGTERM before it is killed (s).
STOP_TIMEOUT_S = 10.0
#: Return codes of a clean stop: exit 0, or the SIGTERM (-15 from Popen, 143 from a shell).
CLEAN_EXIT = (0, -15, 143)


def config(package: str, name: str) -> Path:
    """An installed parameter file, ``<prefix>/share/<package>/config/<name>``."""
    path = Path(sys.prefix) / "share" / package / "config" / name
    assert path.is_file(), f"{path} is not installed: run scripts/setup_venv.sh"
    return path


def start(executable: str, *args: str) -> subprocess.Popen:
    """``executable`` (a console script's name, or a path) with ``args`` in its own process;
    its output (stdout and stderr, text) is kept for :func:`stop`."""
    exe = executable if os.sep in executable else str(BIN / executable)
    return subprocess.Popen([exe, *[str(a) for a in args]], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def start_node(executable: str, *ros_args: str) -> subprocess.Popen:
    """A node: ``executable --ros-args <ros_args>``."""
    return start(executable, *(("--ros-args", *ros_args) if ros_args else ()))


def stop(proc: subprocess.Popen, timeout_s: float = STOP_TIMEOUT_S) -> str:
    """SIGTERM, wait, SIGKILL if it does not stop; the process's output."""
    if proc.poll() is None:
        proc.terminate()
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def stop_all(*procs: subprocess.Popen) -> None:
    """:func:`stop` each process; the output of one that did not stop cleanly goes to stderr
    (pytest shows it with the test's report)."""
    for proc in procs:
        out = stop(proc)
        if proc.returncode not in CLEAN_EXIT:
            print(f"{proc.args[0]} exited with {proc.returncode}:\n{out}", file=sys.stderr)

