"""Argument types and shared options of the ``gearcore`` commands (argparse lives only in ``gearcore.cli``)."""
from __future__ import annotations

import argparse
import math
from typing import Any, Sequence

import numpy as np

from ..model import parse_override


class CliError(ValueError):
    """Bad command-line input."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are exceptions (one line, exit 2), like every other bad input."""

    def error(self, message: str) -> None:
        raise CliError(f"{self.prog}: {message}")


def overrides(pairs: Sequence[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` pairs as a dict of model overrides."""
    return dict(parse_override(p) for p in (pairs or []))


def _integer(text: str, lowest: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < lowest:
        raise argparse.ArgumentTypeError(f"expected an integer >= {lowest}, got {v}")
    return v


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return _integer(text, 1)


def count(text: str) -> int:
    """An integer >= 0."""
    return _integer(text, 0)


def number(text: str) -> float:
    """Any finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def positive_number(text: str) -> float:
    """A finite number > 0."""
    v = number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return v


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:COUNT`` (inclusive, evenly spaced) or ``a,b,c`` as an array."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            n_i = int(n)
            if n_i < 1:
                raise ValueError
            return np.linspace(float(a), float(b), n_i)
        return np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise CliError(f"range {text!r}: expected START:STOP:COUNT or a comma-separated list of numbers") from None


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """--model and --set, shared by every command that takes a model."""
    p.add_argument("--model", default="chen2014", help="preset name or model TOML file (default chen2014)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.exponent=1.0 (repeatable)")
