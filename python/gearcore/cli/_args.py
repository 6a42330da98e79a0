"""Argument types and shared options of the ``gearcore`` commands (argparse lives only in ``gearcore.cli``)."""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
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


def _usable_parent(path: Path) -> None:
    """The nearest existing ancestor of ``path`` must be a writable folder."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"{str(path)!r}: {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK):
        raise argparse.ArgumentTypeError(f"{str(path)!r}: cannot write in {str(parent)!r}")


def output_file(text: str) -> str:
    """A file to write: checked before any work starts (not a folder, in a writable place)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a file path, got ''")
    p = Path(text)
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder; expected a file path")
    _usable_parent(p)
    return text


def output_folder(text: str) -> str:
    """A folder to write into: checked before any work starts (not a file, in a writable place)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a folder path, got ''")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file; expected a folder")
    if p.is_dir():
        if not os.access(p, os.W_OK):
            raise argparse.ArgumentTypeError(f"cannot write in {text!r}")
    else:
        _usable_parent(p)
    return text
