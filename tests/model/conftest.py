"""Shared references for the model tests: the paper's numbers and the independent twins."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from tdcr_model.design import preset

_HERE = Path(__file__).resolve().parent


def load_by_path(name: str, path: Path):
    """Import a module from a file (the references live outside the installed packages)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def baseline():
    """The paper-style solver (solve_ivp RK45 + scipy.optimize.root), written independently."""
    return load_by_path("tdcr_bench_baseline", _HERE.parents[1] / "bench" / "baseline.py")


@pytest.fixture(scope="session")
def elastica():
    return load_by_path("tdcr_tests_elastica_reference", _HERE / "elastica_reference.py")


@pytest.fixture(scope="session")
def one_disk():
    return preset("paper-1disk")


@pytest.fixture(scope="session")
def two_disk():
    return preset("paper-2disk")


@pytest.fixture(scope="session")
def two_disk_frictionless():
    return preset("paper-2disk").with_overrides(friction_coefficient=0.0)


@pytest.fixture(scope="session")
def baseline_kwargs():
    """The baseline solver's design arguments for a RobotDesign."""

    def convert(design) -> dict:
        return {"length": design.length_m, "n_disks": design.num_disks,
                "r_d": design.hole_distance_m, "E": design.youngs_modulus_pa,
                "I": design.second_moment_m4, "mu": design.friction_coefficient}

    return convert
