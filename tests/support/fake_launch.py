"""Running a launch file without ROS 2's ``launch``: stand-ins for the classes a launch file
uses (``launch.LaunchDescription``, ``launch.actions.DeclareLaunchArgument``,
``launch.conditions.IfCondition``, ``launch.substitutions.LaunchConfiguration``,
``launch_ros.actions.Node`` / ``LifecycleNode``) that record their arguments, so a test can
call the file's real ``generate_launch_description()`` and check what it would start.

The PyPI wheels of this machine have no ``launch`` package (see the project's notes); on a ROS
installation the same files run under ``ros2 launch``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import sys
import types
from pathlib import Path


class Recorded:
    """A launch entity: its class name, positional and keyword arguments."""

    def __init__(self, *args, **kwargs):
        self.args = args
        self.kwargs = kwargs

    @property
    def kind(self) -> str:
        return type(self).__name__

    def __repr__(self):
        return f"{self.kind}({self.args}, {self.kwargs})"


class LaunchDescription(Recorded):
    @property
    def entities(self) -> list:
        return list(self.args[0]) if self.args else []


class DeclareLaunchArgument(Recorded):
    @property
    def name(self) -> str:
        return self.args[0]


class LaunchConfiguration(Recorded):
    @property
    def name(self) -> str:
        return self.args[0]


class IfCondition(Recorded):
    pass


class Node(Recorded):
    pass


class LifecycleNode(Node):
    pass


_MODULES = {
    "launch": {"LaunchDescription": LaunchDescription},
    "launch.actions": {"DeclareLaunchArgument": DeclareLaunchArgument},
    "launch.conditions": {"IfCondition": IfCondition},
    "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
    "launch_ros": {},
    "launch_ros.actions": {"Node": Node, "LifecycleNode": LifecycleNode},
}


@contextlib.contextmanager
def installed():
    """The stand-in modules in ``sys.modules`` (the real ones, if any, restored after)."""
    saved = {name: sys.modules.get(name) for name in _MODULES}
    for name, members in _MODULES.items():
        module = types.ModuleType(name)
        module.__dict__.update(members)
        sys.modules[name] = module
    try:
        yield
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module


def generate(launch_file: Path) -> LaunchDescription:
    """``generate_launch_description()`` of a launch file, run against the stand-ins."""
    with installed():
        spec = importlib.util.spec_from_file_location(f"launch_file_{Path(launch_file).stem}",
                                                      launch_file)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.generate_launch_description()


def nodes(description: LaunchDescription) -> list[Node]:
    return [e for e in description.entities if isinstance(e, Node)]


def arguments(description: LaunchDescription) -> dict[str, DeclareLaunchArgument]:
    return {e.name: e for e in description.entities if isinstance(e, DeclareLaunchArgument)}
