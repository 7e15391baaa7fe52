"""The stack's ROS 2 graph, described once: every node's package, executable, name, parameter
files, parameters and remappings, and the rig's whole graph (simulator or driver, tension
controller, model, softening node, recorder).

Pure data and string handling: this module imports neither rclpy nor ``launch``, so every
package can use it (``tdcr_model`` is the one every other package depends on). Three users
turn the same description into a running graph:

* ``tdcr_rig`` and ``tdcr_experiment`` (:mod:`tdcr_softening.cli.graph`): one process per
  node from :func:`command_line`, or all nodes composed in one process from
  :attr:`NodeSpec.node_class` and :func:`ros_arguments`;
* the launch files (``ros2 launch``): :func:`single_node_launch` and :func:`rig_launch` make
  their ``LaunchDescription`` from the same specs (:func:`launch_node`; ``launch`` and
  ``launch_ros`` are imported only there, on a ROS 2 installation).

Every node lives in :data:`NAMESPACE` (``/tdcr``); its parameter files are its package's
``config/<node>.yaml`` plus, for the tension controller and the softening node, the one
stability limit ``tdcr_softening/config/stability_limit.yaml`` (:func:`rig_graph`).
Parameters given in a spec (``parameters``) come after the files and win over them.
"""

from __future__ import annotations

import math
import os
import random
import sys
import tempfile
from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

__all__ = [
    "LIMIT_FILE",
    "NAMESPACE",
    "NODES",
    "NodeSpec",
    "command_line",
    "config_path",
    "isolate",
    "launch_node",
    "rig_graph",
    "rig_launch",
    "ros_arguments",
    "single_node_launch",
]

#: The namespace of every node of the graph (pushed by the specs, not by the constructors).
NAMESPACE = "tdcr"
#: The one stability limit shared by the tension controller and the softening node.
LIMIT_FILE = ("tdcr_softening", "stability_limit.yaml")


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph.

    Attributes
    ----------
    role : str
        What the node does in the rig's graph: ``hardware`` (simulator or driver),
        ``controller``, ``model``, ``softening``, ``recorder``.
    package, executable : str
        Where ``ros2 run`` finds it (``lib/<package>/<executable>``; in the venv the console
        script of the same name).
    name : str
        The node's name in :data:`NAMESPACE`.
    node_class : str
        ``"module:Class"`` of the node, for composing it in one process.
    config_files : tuple of (package, file name)
        Parameter files in ``share/<package>/config/``, in the order they are applied.
    parameters : mapping
        Parameters set after the files (they win).
    remappings : tuple of (from, to)
        Topic and service remappings.
    lifecycle : bool
        A lifecycle node (the driver): launched as ``LifecycleNode``.
    """

    role: str
    package: str
    executable: str
    name: str
    node_class: str
    config_files: tuple[tuple[str, str], ...] = ()
    parameters: Mapping[str, object] = field(default_factory=dict)
    remappings: tuple[tuple[str, str], ...] = ()
    lifecycle: bool = False

    def with_parameter_map(self, parameters: Mapping[str, object]) -> NodeSpec:
        """A copy with ``parameters`` added to (and winning over) the spec's own."""
        return replace(self, parameters={**self.parameters, **parameters})

    def renamed(self, name: str) -> NodeSpec:
        return replace(self, name=name)


#: Every node of the stack, by name. The simulator and the driver share the role
#: ``hardware``: a rig graph has one of them.
NODES: dict[str, NodeSpec] = {spec.name: spec for spec in (
    NodeSpec("hardware", "tdcr_driver", "simulator_node", "simulator",
             "tdcr_driver.nodes.simulator_node:SimulatorNode",
             (("tdcr_driver", "simulator.yaml"),)),
    NodeSpec("hardware", "tdcr_driver", "driver_node", "driver",
             "tdcr_driver.nodes.driver_node:DriverNode", (("tdcr_driver", "driver.yaml"),),
             lifecycle=True),
    NodeSpec("controller", "tdcr_driver", "tension_controller", "tension_controller",
             "tdcr_driver.nodes.tension_controller_node:TensionControllerNode",
             (("tdcr_driver", "tension_controller.yaml"),)),
    NodeSpec("model", "tdcr_model", "model_node", "model",
             "tdcr_model.nodes.model_node:ModelNode", (("tdcr_model", "model.yaml"),)),
    NodeSpec("softening", "tdcr_softening", "softening_node", "softening",
             "tdcr_softening.nodes.softening_node:SofteningNode",
             (("tdcr_softening", "softening.yaml"),)),
    NodeSpec("recorder", "tdcr_softening", "tdcr_record", "recorder",
             "tdcr_softening.nodes.recorder_node:RecorderNode"),
)}


def rig_graph(hardware: str = "simulator", record: bool = True,
              parameters: Mapping[str, Mapping[str, object]] | None = None,
              limit_file: tuple[str, str] | Path = LIMIT_FILE) -> list[NodeSpec]:
    """The rig's graph: ``hardware`` (``simulator`` or ``driver``), the tension controller,
    the model node, the softening node and (``record``) the recorder, in start order.

    ``parameters`` maps a role (``hardware``, ``controller``, ``model``, ``softening``,
    ``recorder``) to parameters set on that node after its files; ``limit_file`` (a
    ``(package, name)`` in a config folder, or a path) is the stability limit given to the
    controller and the softening node, after their own file.
    """
    if hardware not in ("simulator", "driver"):
        raise ValueError(f"hardware must be 'simulator' or 'driver', got {hardware!r}")
    names = [hardware, "tension_controller", "model", "softening"] + (
        ["recorder"] if record else [])
    parameters = dict(parameters or {})
    unknown = set(parameters) - {NODES[n].role for n in names}
    if unknown:
        raise ValueError(f"no node with the role {', '.join(sorted(unknown))} in this graph")
    graph = []
    for name in names:
        spec = NODES[name]
        if spec.role in ("controller", "softening"):
            spec = replace(spec, config_files=(*spec.config_files, limit_file))
        graph.append(spec.with_parameter_map(parameters.get(spec.role, {})))
    return graph


# ---------------------------------------------------------------------------- isolation
#: The ROS 2 domains an isolated graph (a test run, a benchmark) picks from: away from the
#: default domain 0 a lab's graphs use.
ISOLATED_DOMAINS = range(100, 200)


def isolate(environ: MutableMapping[str, str] | None = None, prefix: str = "tdcr-",
            ) -> MutableMapping[str, str]:
    """Make ``environ`` (default: this process's ``os.environ``) a ROS 2 graph of its own,
    before rclpy is imported: a random domain of :data:`ISOLATED_DOMAINS`, discovery on this
    host only, ROS logs (and ``ROS_HOME``) in a new temporary folder. Values already set (by
    ``./test.sh``, or the user) are kept. Returns ``environ``."""
    environ = os.environ if environ is None else environ
    environ.setdefault("ROS_DOMAIN_ID", str(random.choice(ISOLATED_DOMAINS)))
    environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if "ROS_LOG_DIR" not in environ:
        folder = tempfile.mkdtemp(prefix=prefix)
        environ["ROS_LOG_DIR"] = os.path.join(folder, "log")
        environ.setdefault("ROS_HOME", os.path.join(folder, "home"))
    return environ


# ---------------------------------------------------------------------------- config files
def config_path(package: str, name: str) -> Path:
    """An installed config file, ``<prefix>/share/<package>/config/<name>``: through the
    ament index on a ROS 2 installation, else under this Python's prefix (the venv).

    Raises FileNotFoundError naming where it looked.
    """
    looked = []
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(package)) / "config" / name
        if path.is_file():
            return path
        looked.append(str(path))
    except (ImportError, LookupError, OSError):  # no ament index (a plain venv)
        pass
    path = Path(sys.prefix) / "share" / package / "config" / name
    if path.is_file():
        return path
    looked.append(str(path))
    raise FileNotFoundError(f"cannot find {name} of {package} (looked in "
                            f"{', '.join(looked)})")


def _config_file(entry: tuple[str, str] | Path | str) -> Path:
    return Path(entry) if isinstance(entry, (str, Path)) else config_path(*entry)


# ---------------------------------------------------------------------------- command lines
def parameter_text(value: object) -> str:
    """``value`` as the right-hand side of ``-p name:=value`` (YAML, as rcl parses it):
    booleans ``true``/``false``, numbers as Python writes them (a float keeps its point),
    strings single-quoted (so ``'2'`` or ``'true'`` stay strings), lists in brackets."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"a parameter value must be finite, got {value!r}")
        return repr(value)
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, Sequence):
        return "[" + ", ".join(parameter_text(v) for v in value) + "]"
    raise ValueError(f"unsupported parameter value {value!r} ({type(value).__name__})")


def ros_arguments(spec: NodeSpec, log_level: str | None = None) -> list[str]:
    """The ``--ros-args`` part of the node's command line: name, namespace, log level,
    parameter files, parameters, remappings."""
    args = ["--ros-args", "-r", f"__node:={spec.name}", "-r", f"__ns:=/{NAMESPACE}"]
    if log_level:
        args += ["--log-level", log_level]
    for entry in spec.config_files:
        args += ["--params-file", str(_config_file(entry))]
    for name, value in spec.parameters.items():
        args += ["-p", f"{name}:={parameter_text(value)}"]
    for source, target in spec.remappings:
        args += ["-r", f"{source}:={target}"]
    return args


def command_line(spec: NodeSpec, executable: str | Path | None = None,
                 log_level: str | None = None) -> list[str]:
    """The node's whole command line: ``executable`` (default: the spec's name, found on
    PATH) followed by :func:`ros_arguments`."""
    return [str(executable or spec.executable), *ros_arguments(spec, log_level)]


# ---------------------------------------------------------------------------- launch files
#: The RViz configuration of the rig's launch files.
RVIZ_CONFIG = ("tdcr_softening", "tdcr.rviz")


def launch_node(spec: NodeSpec, extra_parameters: Sequence = (), **node_options):
    """The ``launch_ros`` action of a spec (``Node``, or ``LifecycleNode`` for a lifecycle
    node), on a ROS 2 installation: the same package, executable, name, namespace, parameter
    files, parameters and remappings as :func:`command_line`. ``extra_parameters`` (files or
    dicts, launch substitutions allowed) come after the spec's; ``node_options`` go to the
    action (e.g. ``condition``, ``output``)."""
    from launch_ros.actions import LifecycleNode, Node

    parameters = [str(_config_file(entry)) for entry in spec.config_files]
    if spec.parameters:
        parameters.append(dict(spec.parameters))
    parameters.extend(extra_parameters)
    action = LifecycleNode if spec.lifecycle else Node
    return action(package=spec.package, executable=spec.executable, name=spec.name,
                  namespace=NAMESPACE, parameters=parameters,
                  remappings=list(spec.remappings), **node_options)


def single_node_launch(name: str, arguments: Mapping[str, tuple[str, str]] | None = None):
    """The ``LaunchDescription`` of one node of :data:`NODES`: a ``params_file`` argument
    (default: the node's own config file) replaces its parameter files; each of
    ``arguments`` (parameter -> (default, description)) becomes a launch argument that sets
    that parameter."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration

    spec = NODES[name]
    arguments = dict(arguments or {})
    declared = [DeclareLaunchArgument(
        "params_file", default_value=str(_config_file(spec.config_files[0])),
        description=f"parameters of the {name} node (YAML)")]
    declared += [DeclareLaunchArgument(arg, default_value=default, description=text)
                 for arg, (default, text) in arguments.items()]
    extra = [LaunchConfiguration("params_file")]
    if arguments:
        extra.append({arg: LaunchConfiguration(arg) for arg in arguments})
    return LaunchDescription([*declared, launch_node(replace(spec, config_files=()), extra,
                                                     output="screen")])


def rig_launch(hardware: str):
    """The ``LaunchDescription`` of the rig's graph (:func:`rig_graph`) with the launch
    arguments ``rviz`` and ``record`` (``true``/``false``) and, for the driver, ``port``."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    declared = []
    if hardware == "driver":
        declared.append(DeclareLaunchArgument(
            "port", default_value="/dev/ttyACM0",
            description="serial port of the Arduino (serial_for_url URL)"))
    declared += [DeclareLaunchArgument("rviz", default_value="true", description="start RViz"),
                 DeclareLaunchArgument("record", default_value="true",
                                       description="record a bag")]
    actions = []
    for spec in rig_graph(hardware, record=True):
        extra, options = [], {}
        if spec.role == "hardware" and hardware == "driver":
            extra.append({"port": LaunchConfiguration("port")})
        if spec.role == "recorder":
            options["condition"] = IfCondition(LaunchConfiguration("record"))
        actions.append(launch_node(spec, extra, **options))
    rviz = Node(package="rviz2", executable="rviz2", name="rviz",
                condition=IfCondition(LaunchConfiguration("rviz")),
                arguments=["-d", str(_config_file(RVIZ_CONFIG))])
    return LaunchDescription([*declared, *actions, rviz])
