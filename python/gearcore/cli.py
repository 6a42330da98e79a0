"""The ``gearcore`` command line. Bad input prints one line and exits with code 2."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from .io_atomic import write_text_atomic
from .model import load_model, parse_override
from .simulate import SolverError, simulate


class CliError(ValueError):
    """Bad command-line input."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, like every other bad input
        raise CliError(f"{self.prog}: {message}")


def _overrides(pairs: Sequence[str] | None) -> dict[str, Any]:
    return dict(parse_override(p) for p in (pairs or []))


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """--model and --set, shared by every command that takes a model."""
    p.add_argument("--model", default="chen2014", help="preset name or model TOML file (default chen2014)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.exponent=1.0 (repeatable)")


def _cmd_simulate(args: argparse.Namespace) -> int:
    model = load_model(args.model, _overrides(args.overrides))
    r = simulate(model, args.rpm, args.torque, revolutions=args.revolutions,
                 samples_per_mesh=args.samples_per_mesh, rtol=args.rtol, atol=args.atol)
    summary = {
        "model": model.name, "rpm": r.rpm, "torque_Nm": r.torque, "df": r.df,
        "max_dmf_N": r.max_dmf, "smf_N": r.smf, "dte_ppv_rad": r.dte_ppv, "dte_rms_rad": r.dte_rms,
        "contact_class": r.contact_class, "separations": r.separations, "back_impacts": r.back_impacts,
        "revolutions": r.revolutions, "periodic": r.periodic, "mesh_frequency_hz": r.mesh_frequency_hz,
        "speed_ratio_N": r.mesh_frequency_hz / r.natural_frequency_hz,
    }
    print(f"{model.name}: {r.rpm:g} rpm, {r.torque:g} N*m  (N = {summary['speed_ratio_N']:.4f})")
    print(f"  DF = {r.df:.6f}   max DMF = {r.max_dmf:.6g} N   SMF = {r.smf:.6g} N")
    print(f"  DTE ppv = {r.dte_ppv:.4e} rad   rms = {r.dte_rms:.4e} rad")
    print(f"  contact: {r.contact_class}; {r.separations} drive-flank separations, {r.back_impacts} back-flank"
          f" impacts in {r.revolutions} revolution(s)" + ("" if r.periodic else "; record not periodic"))
    if args.json:
        write_text_atomic(Path(args.json), json.dumps(summary, indent=2) + "\n")
    return 0


Command = Callable[[argparse.Namespace], int]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gearcore", description="Gear-pair dynamics with backlash and impact damping.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("simulate", help="simulate one operating point and print DF and the contact summary")
    add_model_arguments(p)
    p.add_argument("--rpm", type=_float, required=True, help="pinion speed, rev/min")
    p.add_argument("--torque", type=_float, required=True, help="pinion torque, N*m")
    p.add_argument("--revolutions", type=_positive_int, default=1)
    p.add_argument("--samples-per-mesh", type=_positive_int, default=32)
    p.add_argument("--rtol", type=_float, default=1e-8)
    p.add_argument("--atol", type=_float, default=1e-10)
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON")
    p.set_defaults(func=_cmd_simulate)

    for register in _extra_commands():
        register(sub)
    return parser


def _extra_commands() -> list[Callable[[Any], None]]:
    """Subcommands that live in their own modules (they register themselves with argparse)."""
    regs: list[Callable[[Any], None]] = []
    for module, name in (("study", "add_study_parsers"), ("te", "add_te_parser"), ("synth", "add_synth_parser"),
                         ("diagnose", "add_diagnose_parser")):
        try:
            mod = __import__(f"gearcore.{module}", fromlist=[name])
        except ModuleNotFoundError as e:
            if e.name == f"gearcore.{module}":
                continue
            raise
        if hasattr(mod, name):
            regs.append(getattr(mod, name))
    return regs


def main(argv: Sequence[str] | None = None) -> int:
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


if __name__ == "__main__":
    sys.exit(main())
