"""What every command-line tool of the stack shares (tdcr-model, tdcr, tdcr_analyze,
tdcr_experiment, tdcr_rig): ``argparse`` ``type=`` converters that say what is wrong, a parser
whose errors are one line (exit code 2), JSON output that never holds NaN, and the ``main``
that ties them together.

Exit codes: 0 done, 1 the tool ran but could not do it (a tool documents when), 2 a bad
argument (one line on stderr naming it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Mapping

import numpy as np

__all__ = ["ArgumentParser", "UsageError", "finite", "integer", "jsonable", "nonnegative",
           "positive", "positive_integer", "run_subcommand"]

#: Exit code of a bad argument.
EXIT_USAGE = 2


class UsageError(Exception):
    """A bad command-line argument (exit code 2); the message names it."""


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse`` parser that raises :class:`UsageError` instead of printing the usage
    and exiting, so the tool prints one line; use it as ``parser_class`` of subparsers too."""

    def error(self, message: str):
        raise UsageError(message)


# ---------------------------------------------------------------------------- converters
def finite(text: str) -> float:
    """A finite float."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def nonnegative(text: str) -> float:
    """A finite float >= 0."""
    v = finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def positive(text: str) -> float:
    """A finite float > 0."""
    v = finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def integer(text: str) -> int:
    """An int."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def positive_integer(text: str) -> int:
    """An int >= 1."""
    v = integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


# ---------------------------------------------------------------------------- output
def jsonable(obj):
    """``obj`` with NaN/inf as None, numpy scalars as Python numbers and arrays as lists
    (strict JSON)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return jsonable(obj.item())
    return obj


def run_subcommand(prog: str, parser: argparse.ArgumentParser,
                   commands: Mapping[str, Callable], argv: list[str] | None = None,
                   usage_errors: tuple[type[BaseException], ...] = (ValueError,)) -> int:
    """Parse ``argv``, run ``commands[args.command](args, out)`` (it appends the text lines to
    ``out`` and returns the data behind them), print the text or, with ``--json``, one JSON
    object. :class:`UsageError` and ``usage_errors`` (validation in the cores raises
    ValueError naming the field) print ``<prog>: error: <message>`` and return 2."""
    try:
        args = parser.parse_args(argv)
        out: list[str] = []
        data = commands[args.command](args, out)
    except (UsageError, *usage_errors) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if getattr(args, "json", False):
        print(json.dumps(jsonable(data)))
    else:
        print("\n".join(out))
    return 0
