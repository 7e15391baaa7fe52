"""The graph description (tdcr_model.graph) and what is built from it: the launch files (run
against stand-ins of ``launch``/``launch_ros``), the command lines of tdcr_rig, and the
parameter files every node reads."""

from __future__ import annotations

import importlib
import itertools
import math
import re
import sys
from importlib import metadata
from pathlib import Path

import pytest
import yaml
from support import fake_launch
from support.tolerances import YAML_ROUND_TRIP_REL

from tdcr_model.graph import (
    NODES,
    command_line,
    config_path,
    parameter_text,
    rig_graph,
    ros_arguments,
)

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
SHARE = Path(sys.prefix) / "share"
GRAPH_TOPICS = {"/tdcr/predicted_shape", "/tdcr/measured_shape", "/tdcr/predicted_tip",
                "/tdcr/measured_tip"}
LAUNCH_FILES = {"model": ("tdcr_model", "model.launch.py"),
                "simulator": ("tdcr_driver", "simulator.launch.py"),
                "tension_controller": ("tdcr_driver", "tension_controller.launch.py"),
                "driver": ("tdcr_driver", "driver.launch.py")}


def _console_scripts(package: str) -> set[str]:
    return {ep.name for ep in metadata.distribution(package).entry_points
            if ep.group == "console_scripts"}


def _installed_launch_file(package: str, name: str) -> Path:
    path = SHARE / package / "launch" / name
    assert path.read_text() == (ROOT / "src" / package / "launch" / name).read_text()
    return path


def _config_files(node) -> list[Path]:
    return [Path(p) for p in node.kwargs["parameters"] if isinstance(p, str)]


def _check_config_file(path: Path) -> None:
    """An installed config file, identical to its source."""
    package = path.parent.parent.name
    assert path.is_file() and path.parent == SHARE / package / "config", path
    assert path.read_text() == (ROOT / "src" / package / "config" / path.name).read_text()


# ---------------------------------------------------------------------------- launch files
@pytest.mark.parametrize("name", sorted(LAUNCH_FILES))
def test_each_node_launch_file_starts_its_node_with_its_config(name):
    package, launch = LAUNCH_FILES[name]
    description = fake_launch.generate(_installed_launch_file(package, launch))
    nodes = fake_launch.nodes(description)
    assert len(nodes) == 1
    node, spec = nodes[0], NODES[name]
    kw = node.kwargs
    assert (kw["package"], kw["executable"]) == (package, spec.executable)
    assert kw["executable"] in _console_scripts(package)
    assert (BIN / kw["executable"]).exists()
    assert (kw["name"], kw["namespace"]) == (name, "tdcr")
    assert node.kind == ("LifecycleNode" if name == "driver" else "Node")
    # params_file replaces the node's own file (its default)
    arguments = fake_launch.arguments(description)
    default = Path(arguments["params_file"].kwargs["default_value"])
    assert default.name == f"{'model' if name == 'model' else name}.yaml"
    _check_config_file(default)
    assert kw["parameters"][0].name == "params_file"
    if name == "driver":
        assert set(arguments) == {"params_file", "port", "amplifier", "autostart"}
        assert set(kw["parameters"][1]) == {"port", "amplifier", "autostart"}


@pytest.mark.parametrize("name,hardware", [("sim.launch.py", "simulator"),
                                           ("rig.launch.py", "driver")])
def test_rig_launch_files_start_the_graph_tdcr_rig_starts(name, hardware):
    description = fake_launch.generate(_installed_launch_file("tdcr_softening", name))
    nodes = fake_launch.nodes(description)
    by_executable = {n.kwargs["executable"]: n for n in nodes}
    assert {NODES[hardware].executable, "tension_controller", "model_node", "softening_node",
            "tdcr_record", "rviz2"} == set(by_executable)
    for spec in rig_graph(hardware):
        node = by_executable[spec.executable]
        kw = node.kwargs
        assert kw["executable"] in _console_scripts(kw["package"])
        assert (kw["name"], kw["namespace"]) == (spec.name, "tdcr")
        files = _config_files(node)
        for path in files:
            _check_config_file(path)
        # the same files, in the same order, as the command line of tdcr_rig
        args = ros_arguments(spec)
        assert [Path(a) for p, a in itertools.pairwise(args)
                if p == "--params-file"] == files
    limit = SHARE / "tdcr_softening" / "config" / "stability_limit.yaml"
    for executable in ("tension_controller", "softening_node"):
        assert _config_files(by_executable[executable])[-1] == limit
    assert "condition" in by_executable["tdcr_record"].kwargs
    arguments = fake_launch.arguments(description)
    assert {"rviz", "record"} <= set(arguments)
    assert ("port" in arguments) == (hardware == "driver")
    rviz = by_executable["rviz2"].kwargs["arguments"]
    assert rviz[0] == "-d" and Path(rviz[1]) == SHARE / "tdcr_softening" / "config" / "tdcr.rviz"
    text = Path(rviz[1]).read_text()
    assert set(re.findall(r"Value: (/tdcr/\w+)", text)) == GRAPH_TOPICS
    assert "Fixed Frame: tdcr_base" in text


# ---------------------------------------------------------------------------- command lines
def test_command_lines_name_the_node_its_files_and_its_parameters():
    graph = rig_graph("simulator", parameters={"hardware": {"time_scale": 2.0, "seed": 3},
                                               "recorder": {"output": "runs/2026"}})
    assert [s.role for s in graph] == ["hardware", "controller", "model", "softening",
                                       "recorder"]
    line = command_line(graph[0], log_level="warn")
    assert line[:8] == ["simulator_node", "--ros-args", "-r", "__node:=simulator", "-r",
                        "__ns:=/tdcr", "--log-level", "warn"]
    assert line[line.index("--params-file") + 1] == str(config_path("tdcr_driver",
                                                                    "simulator.yaml"))
    assert line[-4:] == ["-p", "time_scale:=2.0", "-p", "seed:=3"]
    # a folder name that YAML would read as a number stays a string
    assert command_line(graph[-1])[-1] == "output:='runs/2026'"
    assert rig_graph("simulator", record=False)[-1].role == "softening"
    with pytest.raises(ValueError, match="hardware"):
        rig_graph("robot")
    with pytest.raises(ValueError, match="role recorder"):
        rig_graph(record=False, parameters={"recorder": {"output": "x"}})


def test_parameter_values_are_written_as_rcl_reads_them():
    assert parameter_text(True) == "true"
    assert parameter_text(0.0) == "0.0" and parameter_text(1e-13) == "1e-13"
    assert parameter_text(7) == "7"
    assert parameter_text("it's") == "'it''s'"
    assert parameter_text([1.0, 2.5]) == "[1.0, 2.5]"
    with pytest.raises(ValueError, match="finite"):
        parameter_text(math.nan)
    with pytest.raises(ValueError, match="unsupported"):
        parameter_text(object())


def test_config_path_names_where_it_looked():
    with pytest.raises(FileNotFoundError, match=r"no_such\.yaml"):
        config_path("tdcr_model", "no_such.yaml")


# ---------------------------------------------------------------------------- parameter files
def _flatten(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _same(yaml_value, node_value) -> bool:
    if isinstance(node_value, float) and isinstance(yaml_value, (int, float, str)):
        return math.isclose(float(yaml_value), node_value, rel_tol=YAML_ROUND_TRIP_REL)
    if isinstance(node_value, (list, tuple)) or hasattr(node_value, "tolist"):
        return len(yaml_value) == len(node_value) and all(
            _same(a, b) for a, b in zip(yaml_value, node_value, strict=True))
    return yaml_value == node_value


#: What a parameter file sets on purpose differently from the node's default: nothing. (The
#: tests start the nodes without a file, tdcr_rig and the launch files with it: they must
#: behave the same.)
STARTUP_OFF = {"tension_controller": ["start_enabled:=false"],
               "driver": ["autostart:=false"]}


@pytest.mark.parametrize("name", ["simulator", "driver", "tension_controller", "model",
                                  "softening"])
def test_every_parameter_file_value_is_declared_and_equals_the_node_default(name, ros_context):
    spec = NODES[name]
    module, cls = spec.node_class.split(":")
    node_class = getattr(importlib.import_module(module), cls)
    off = STARTUP_OFF.get(name, [])
    node = node_class(context=ros_context,
                      cli_args=["--ros-args", *[a for o in off for a in ("-p", o)]])
    try:
        files = [config_path(*f) for f in spec.config_files]
        if spec.role in ("controller", "softening"):
            files.append(config_path("tdcr_softening", "stability_limit.yaml"))
        checked = 0
        for path in files:
            values = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
            for key, value in _flatten(values):
                assert node.has_parameter(key), f"{path.name}: {key} is not declared"
                if f"{key}:=false" in off:
                    continue
                declared = node.get_parameter(key).value
                assert _same(value, declared), f"{path.name}: {key} = {value!r}, node {declared!r}"
                checked += 1
        assert checked > 5
        # ... and every parameter the node declares has its line in a file
        declared = set(node.list_parameters([], 0).names)
        in_files = {key for path in files for key, _ in _flatten(
            yaml.safe_load(path.read_text())["/**"]["ros__parameters"])}
        assert declared - in_files <= {"use_sim_time", "start_type_description_service"}
    finally:
        node.destroy_node()


def test_isolate_gives_a_graph_of_its_own_and_keeps_what_is_set(tmp_path):
    from tdcr_model.graph import ISOLATED_DOMAINS, isolate

    env = isolate({})
    assert int(env["ROS_DOMAIN_ID"]) in ISOLATED_DOMAINS
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert Path(env["ROS_LOG_DIR"]).parent.is_dir() and "ROS_HOME" in env
    given = {"ROS_DOMAIN_ID": "7", "ROS_LOG_DIR": str(tmp_path), "ROS_HOME": str(tmp_path)}
    assert isolate(dict(given)) == {**given, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
