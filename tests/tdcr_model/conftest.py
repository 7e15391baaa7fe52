"""Shared references for the model tests: the paper's numbers and the independent twins."""

from __future__ import annotations

import pytest
from support import references

from tdcr_model.design import preset


@pytest.fixture(scope="session")
def baseline():
    """The paper-style solver (solve_ivp RK45 + scipy.optimize.root), written independently."""
    return references.baseline


@pytest.fixture(scope="session")
def elastica():
    return references.elastica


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
