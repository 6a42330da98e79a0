"""The ``gearcore`` command line. Bad input prints one line and exits with code 2.

Each command lives in its own module with a ``register(subparsers)`` function; argparse is used
nowhere else in the package, and no library module imports this one.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from .. import __version__
from ..simulate import SolverError
from ._args import CliError, Parser

#: command modules, in the order ``gearcore --help`` lists them
COMMANDS = ("simulate", "study", "te", "synth", "diagnose", "ingest", "orders", "frc", "bifurcation", "folds",
            "runup")


def build_parser() -> argparse.ArgumentParser:
    """The whole ``gearcore`` parser, every command registered."""
    parser = Parser(prog="gearcore", description="Gear-pair dynamics with backlash and impact damping.")
    parser.add_argument("--version", action="version", version=f"gearcore {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``gearcore`` with ``argv`` (default: the process's); returns the exit code."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except SystemExit as e:  # --help, --version
        return int(e.code or 0) if isinstance(e.code, int) or e.code is None else 2
    except (CliError, ValueError, OSError) as e:  # bad input, unusable paths: one line, exit 2
        print(f"gearcore: error: {e}", file=sys.stderr)
        return 2
    except SolverError as e:
        print(f"gearcore: solver failed: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("gearcore: interrupted", file=sys.stderr)
        return 130


__all__ = ["CliError", "build_parser", "main"]
