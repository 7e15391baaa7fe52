"""What the model benchmarks (model_bench.py, bifurcation_bench.py) share.

The baseline's design arguments of a RobotDesign, the machine description printed with every
report, and the command line: ``--json`` and ``--repeats``, then the report as a table or as
one JSON object. Importing this module puts this checkout's ``src/tdcr_model`` first on
``sys.path``, so the benchmarks measure the source next to them, not an installed copy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
_SRC = _ROOT / "src" / "tdcr_model"
if _SRC.is_dir() and str(_SRC) not in sys.path:
    sys.path.insert(0, str(_SRC))  # benchmark this checkout's source, not an installed copy

import numba  # noqa: E402
import scipy  # noqa: E402

import tdcr_model  # noqa: E402
from tdcr_model.design import RobotDesign  # noqa: E402

__all__ = ["baseline_kwargs", "bench_parser", "machine_info", "report_head", "report_main"]


def baseline_kwargs(design: RobotDesign) -> dict:
    """The design arguments of the baseline's solvers (bench/baseline.py) for ``design``."""
    return {"length": design.length_m, "n_disks": design.num_disks,
            "r_d": design.hole_distance_m, "E": design.youngs_modulus_pa,
            "I": design.second_moment_m4, "mu": design.friction_coefficient}


def machine_info() -> dict:
    """CPU, load, platform and library versions, and where tdcr_model was imported from."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        load = None
    return {"cpu": cpu, "logical_cpus": os.cpu_count(), "load_average": load,
            "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "tdcr_model": str(Path(tdcr_model.__file__).resolve().parent)}


def report_head(title: str, machine: dict) -> list[str]:
    """The first lines of a report table: ``title``, the machine (from :func:`machine_info`)
    and an empty line."""
    m = machine
    return [
        title,
        f"CPU: {m['cpu']} ({m['logical_cpus']} logical), load average {m['load_average']}",
        f"Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, numba {m['numba']}; "
        f"{m['platform']}",
        f"tdcr_model from {m['tdcr_model']}",
        "",
    ]


def bench_parser(doc: str, default_repeats: int, repeats_help: str) -> argparse.ArgumentParser:
    """The options of every model benchmark: ``--json`` and ``--repeats`` (described by
    ``repeats_help``); the description is the first paragraph of ``doc``."""
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeats", type=int, default=default_repeats,
                        help=f"{repeats_help} (default {default_repeats})")
    return parser


def report_main(parser: argparse.ArgumentParser, argv: list[str] | None,
                run: Callable[[argparse.Namespace], dict],
                format_table: Callable[[dict], str]) -> int:
    """Parse ``argv``, run the benchmark with the options and print its report (a table, or
    JSON with ``--json``); returns the exit status."""
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    report = run(args)
    print(json.dumps(report, indent=2) if args.json else format_table(report))
    return 0
