"""argparse ``type=`` converters shared by the project's command-line tools (tdcr-model,
tdcr_analyze, tdcr_experiment): each turns the text into a number or raises
``argparse.ArgumentTypeError`` with a message that says what is wrong."""

from __future__ import annotations

import argparse
import math

__all__ = ["finite", "integer", "nonnegative", "positive", "positive_integer"]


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
