"""House rules of the source tree that a reader relies on (CONTRIBUTING.md):

* no module uses a private name (``_name``) of another module of the project: not by
  ``from x import _name``, not as ``module._name`` or ``obj._name`` (only ``self._name`` and
  ``cls._name``), not by importing a private module;
* the numerical cores and pure modules never import rclpy (pure core, thin node).

Checked on the source text (``ast``), so it covers code that no test runs.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("tdcr_model", "tdcr_driver", "tdcr_softening", "tdcr_msgs_py")
CHECKED = sorted(p for d in ("src", "tests", "bench") for p in (ROOT / d).rglob("*.py")
                 if "build" not in p.relative_to(ROOT).parts)
#: Modules that must not import rclpy (the pure cores and offline tools' modules), by package.
PURE = {
    "tdcr_model": ("batch", "calibration", "cli_support", "continuation", "critical", "design",
                   "diagram", "discovery", "graph", "jit", "newton", "plot", "problems", "rod",
                   "shape", "shooting", "stability", "statics", "stiffness"),
    "tdcr_driver": ("amplifier", "device_clock", "links", "pi_controller", "plant",
                    "protocol"),
    "tdcr_softening": ("bag", "planner", "experiment/data", "experiment/plots",
                       "experiment/protocol", "experiment/segments", "experiment/stiffness",
                       "experiment/tracking"),
}


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _project_module(node: ast.ImportFrom) -> bool:
    return node.level > 0 or (node.module or "").split(".")[0] in PROJECT


def private_uses(path: Path) -> list[str]:
    """Where ``path`` uses a private name of another project module (line: what)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and _project_module(node):
            parts = (node.module or "").split(".")
            if any(_private(p) for p in parts):
                found.append(f"{node.lineno}: from {'.' * node.level}{node.module} (a private "
                             "module)")
            for alias in node.names:
                if _private(alias.name):
                    found.append(f"{node.lineno}: imports {alias.name} from "
                                 f"{'.' * node.level}{node.module or ''}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] in PROJECT:
                    if any(_private(p) for p in parts):
                        found.append(f"{node.lineno}: import {alias.name} (a private module)")
    for node in ast.walk(tree):
        # a private attribute of anything but the object itself: another module's object
        # (or module); ``self._x``/``cls._x`` inside a class are its own
        if (isinstance(node, ast.Attribute) and _private(node.attr)
                and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
            owner = node.value.id if isinstance(node.value, ast.Name) else "(expression)"
            found.append(f"{node.lineno}: {owner}.{node.attr}")
    return found


def test_no_module_uses_a_private_name_of_another():
    offences = {str(p.relative_to(ROOT)): private_uses(p) for p in CHECKED}
    offences = {k: v for k, v in offences.items() if v}
    assert not offences, "private names used across modules:\n" + "\n".join(
        f"  {k}:{line}" for k, v in offences.items() for line in v)


@pytest.mark.parametrize("package", sorted(PURE))
def test_pure_modules_do_not_import_rclpy(package):
    for name in PURE[package]:
        path = ROOT / "src" / package / package / f"{name}.py"
        tree = ast.parse(path.read_text(encoding="utf-8"))
        imports = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        imports += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [m for m in imports if m.split(".")[0] == "rclpy"], f"{path} imports rclpy"


def test_the_check_finds_what_it_looks_for(tmp_path):
    """The checker itself: each kind of private use is found, public uses are not."""
    code = tmp_path / "m.py"
    code.write_text("from __future__ import annotations\n"
                    "from tdcr_model.statics import _newton, forward_statics\n"
                    "from ._jit import njit\n"
                    "import tdcr_model.stability as st\n"
                    "from tdcr_softening import bringup\n"
                    "x = st._disk_states\n"
                    "bringup._stop([])\n"
                    "self._ok = st.stability\n"
                    "result = st.stability(None)._cache\n"
                    "def f(plant):\n    return plant._offset\n")
    found = private_uses(code)
    assert len(found) == 6, found
    assert any("_newton" in f for f in found) and any("_jit" in f for f in found)
    assert any("st._disk_states" in f for f in found) and any("bringup._stop" in f
                                                              for f in found)
