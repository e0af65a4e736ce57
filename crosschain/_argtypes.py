"""argparse argument types shared by every subcommand: one parser per kind of argument, one message style.

Each raises argparse.ArgumentTypeError; argparse prefixes the argument's name and crosschain.cli.main
prints the one line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def integer(text: str) -> int:
    """An integer, written as one (no '2.5', no '1e3')."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    """An integer > 0."""
    value = integer(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    value = integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def vector(n: int, names: str = "") -> Callable[[str], tuple[float, ...]]:
    """The type of an argument of n comma-separated finite numbers (names, e.g. 'x,y,qw', in the message)."""
    what = f"{n} comma-separated numbers" + (f" {names}" if names else "")

    def parse(text: str) -> tuple[float, ...]:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) != n:
            raise argparse.ArgumentTypeError(f"expected {what}, got {len(parts)}: {text!r}")
        values = []
        for p in parts:
            try:
                v = float(p)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{p!r} is not a number") from None
            if not math.isfinite(v):
                raise argparse.ArgumentTypeError(f"contains NaN or infinity: {text!r}")
            values.append(v)
        return tuple(values)

    parse.__name__ = f"vector{n}"
    return parse


__all__ = ["finite_float", "integer", "nonnegative_int", "positive_float", "positive_int", "vector"]
