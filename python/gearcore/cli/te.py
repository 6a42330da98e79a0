"""``gearcore te RECORD.csv --rpm R``: static TE harmonics of a slow-roll record (``t,te`` or a
measurement set's ``t,dte`` file)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..data.records import read_record_csv
from ..data.static_te import METHODS, WINDOWS, TEHarmonics, harmonics_from_record, write_te_model_file
from ..model import load_model
from ._args import Parser, add_model_arguments, count, output_file, overrides, positive_number


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``gearcore te`` (sets ``func=run``)."""
    p = subparsers.add_parser(
        "te", help="static TE harmonics h0..h6 of a slow-roll record (eq 25 or least squares)",
        description="Static transmission error harmonics (seed eq 24/25) from a slow-roll record "
                    "RECORD.csv with header t,te or t,dte (s, rad on the pinion; t = 0 at the once-per-rev "
                    "marker: a record starting at t > 0 started that long after it).")
    p.add_argument("record", metavar="RECORD.csv", help="CSV record with header t,te or t,dte (s, rad)")
    p.add_argument("--rpm", type=positive_number, required=True, help="pinion speed of the record, rev/min")
    p.add_argument("--teeth", type=count, default=None, help="pinion teeth z1 (default: the model's)")
    add_model_arguments(p)
    p.add_argument("--method", choices=METHODS, default="auto",
                   help="auto (default: eq25, the paper's, where it applies — uniform, whole revolutions, more "
                        "than --bandwidth-bins of them — else lstsq, with a note), eq25 or lstsq")
    p.add_argument("--window", choices=WINDOWS, default="rect", help="spectral window of eq25 (default rect)")
    p.add_argument("--bandwidth-bins", type=count, default=5, help="eq25 band half-width in lines (default 5)")
    p.add_argument("--zero-phases", action="store_true",
                   help="write phases 0 with signed amplitudes (the paper's choice) instead of the fitted phases")
    p.add_argument("--write", type=output_file, metavar="OUT.toml",
                   help="write the model with these TE harmonics (the model file's comments are kept: its [te] "
                        "keys are edited in place; OUT.toml may be the model file itself)")
    p.set_defaults(func=run)
    return p


def format_table(h: TEHarmonics) -> str:
    """The harmonics as a text table."""
    kinds = ["shaft", "shaft", "shaft", "mesh", "mesh", "mesh"]
    rows = [f"  {'term':<4} {'kind':<6} {'order':>6} {'amplitude_rad':>15} {'phase_rad':>10}",
            f"  {'h0':<4} {'mean':<6} {0:>6d} {h.shaft_orders_rad[0]:>15.6e} {'-':>10}"]
    for i, (k, a, p) in enumerate(zip(h.orders, h.amplitudes, h.phases), 1):
        p = 0.0 if abs(p) < 5e-6 else p  # no "-0.00000"
        rows.append(f"  {'h' + str(i):<4} {kinds[i - 1]:<6} {int(k):>6d} {a:>15.6e} {p:>10.5f}")
    return "\n".join(rows)


def _parse_argv(argv: Sequence[str]) -> argparse.Namespace:
    parser = Parser(prog="gearcore")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    register(sub)
    argv = list(argv)
    if not argv or argv[0] != "te":
        argv = ["te", *argv]
    return parser.parse_args(argv)


def run(args: argparse.Namespace | Sequence[str]) -> int:
    """``gearcore te RECORD.csv --rpm R [--teeth Z] [--model M] [--method eq25|lstsq] [--write OUT.toml]``.

    ``args``: the parsed namespace or an argv list (with or without a leading ``"te"``). Prints the
    table of harmonics; with ``--write`` writes the model TOML with them. Bad input raises
    ``ValueError`` naming the file and line. Returns 0.
    """
    if not isinstance(args, argparse.Namespace):
        args = _parse_argv(args)
    model = load_model(args.model, overrides(args.overrides))
    z_model = int(model["gear.teeth"][0])
    teeth = z_model if args.teeth is None else int(args.teeth)
    if teeth < 1:
        raise ValueError(f"--teeth {teeth}: expected a positive number of pinion teeth")
    if args.write and teeth != z_model:
        raise ValueError(f"--teeth {teeth} differs from the model's z1 = {z_model} ({model.name}); "
                         f"expected the same pinion for --write")
    record = Path(args.record)
    t, te = read_record_csv(record, ("te", "dte"), args.rpm)
    h = harmonics_from_record(t, te, args.rpm, teeth, method=args.method, bandwidth_bins=args.bandwidth_bins,
                              window=args.window, where=str(record))
    win = f", {h.window} window" if h.method == "eq25" else ""
    print(f"{record}: {h.method}{win}; {h.rpm:g} rpm, z1 = {h.teeth}, {h.revolutions:.6g} revolutions, "
          f"{t.size} samples at {1.0 / float(np.median(np.diff(t))):.6g} Hz")
    if h.note:
        print(f"  note: {h.note}")
    print(format_table(h))
    print(f"  residual rms {h.residual_rms_rad:.4e} rad")
    if args.write:
        _, kept = write_te_model_file(model, h, args.write, zero_phases=args.zero_phases,
                                      source_overrides=overrides(args.overrides))
        how = (f"the [te] keys of {args.model} edited in place, its comments kept" if kept else
               f"written fresh from the model ({args.model} could not be edited in place: no comments to keep)")
        print(f"wrote {args.write}: {how}")
    sys.stdout.flush()
    return 0
