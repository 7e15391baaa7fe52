"""The independent references the model tests compare with, as modules: the closed-form
cantilever elastica (:mod:`support.elastica`) and the paper-style solver of
``bench/baseline.py`` (``solve_ivp`` RK45 + ``scipy.optimize.root``, written without the
model's code; the benchmarks measure against it too)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from support import elastica

__all__ = ["baseline", "bench_module", "elastica"]

BENCH = Path(__file__).resolve().parents[2] / "bench"


def bench_module(name: str):
    """``bench/<name>.py`` as a module (once; bench/ is not a package): the references and
    the scenarios the benchmarks run, which tests run shorter."""
    qualified = f"tdcr_bench_{name}"
    if qualified not in sys.modules:
        spec = importlib.util.spec_from_file_location(qualified, BENCH / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[qualified] = module  # dataclasses resolve annotations through sys.modules
        spec.loader.exec_module(module)
    return sys.modules[qualified]


baseline = bench_module("baseline")
