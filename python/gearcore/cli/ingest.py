"""``gearcore ingest OUT --ab FILE --counts-per-rev P G --torque T``: an angles measurement set from
raw encoder files (sampled A/B channels, or edge timestamps)."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from ..data.ingest import read_ab_samples, read_edge_files
from ..data.measurement import AngleRecord, read_measurement, write_angle_set
from ..model import load_model
from ._args import CliError, add_model_arguments, number, positive_number


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``gearcore ingest`` (sets ``func=run``)."""
    p = subparsers.add_parser(
        "ingest", help="write an angles measurement set from raw encoder files (A/B samples or edge timestamps)",
        description="Decode raw encoder files into an angles measurement set (quantity = angles, unit = counts): "
                    "--ab files with header t,pinion_a,pinion_b,gear_a,gear_b (x4 decoding, illegal transitions "
                    "counted), or --edges PINION GEAR files with header t or tick (optional direction column), "
                    "the elapsed-time method. One operating point per file (or pair of files). The mean angle "
                    "ratio is checked against z2/z1 and reported.")
    p.add_argument("out", metavar="OUT", help="the measurement set folder to write")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--ab", action="append", metavar="FILE.csv", help="sampled A/B channels of both encoders "
                                                                        "(repeatable: one point each)")
    src.add_argument("--edges", action="append", nargs=2, metavar=("PINION.csv", "GEAR.csv"),
                     help="edge timestamps of each encoder (repeatable: one point per pair)")
    p.add_argument("--counts-per-rev", type=positive_number, nargs=2, required=True, metavar=("PINION", "GEAR"),
                   help="x4 counts per revolution of each encoder (4 x lines)")
    p.add_argument("--torque", type=number, nargs="+", required=True, help="pinion torque per point, N m (one "
                                                                          "value for all, or one per point)")
    p.add_argument("--rpm", type=positive_number, nargs="+", help="nominal pinion speed per point (optional: the "
                                                                  "speed is measured)")
    p.add_argument("--fs", type=positive_number, help="output sample rate, Hz (default: the A/B file's own; "
                                                      "required with --edges)")
    p.add_argument("--threshold", type=number, help="analog A/B samples: the logic threshold (default: 0/1 levels)")
    p.add_argument("--timer-resolution", type=positive_number, metavar="S",
                   help="edge timer tick, s (needed for tick timestamps; gives the error bound)")
    p.add_argument("--reference", choices=("none", "index"), default="none",
                   help="none (default): arbitrary zeros; index: count 0 of each encoder is its index mark")
    p.add_argument("--description", default="", help="free text for the manifest")
    p.add_argument("--overwrite", action="store_true", help="replace an existing set")
    add_model_arguments(p)
    p.set_defaults(func=run)
    return p


def _per_point(values: list[float] | None, n: int, name: str) -> list[float | None]:
    if values is None:
        return [None] * n
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise CliError(f"{name}: {len(values)} values for {n} point(s); expected one value, or one per point")
    return values


def run(args: argparse.Namespace) -> int:
    """Decode, write the set (whole or not at all), print what decoding and the ratio check found."""
    from ._args import overrides

    model = load_model(args.model, overrides(args.overrides))
    cpr = (float(args.counts_per_rev[0]), float(args.counts_per_rev[1]))
    sources = args.ab if args.ab else args.edges
    torques = _per_point(args.torque, len(sources), "--torque")
    if any(tq is not None and tq < 0 for tq in torques):
        raise CliError("--torque: expected pinion torques >= 0 N m")
    rpms = _per_point(args.rpm, len(sources), "--rpm")
    if args.edges and args.fs is None:
        raise CliError("--edges: expected --fs, the output sample rate in Hz")
    records = []
    for src, tq, rpm in zip(sources, torques, rpms):
        if args.ab:
            rec = read_ab_samples(src, cpr, args.fs, args.threshold)
        else:
            rec = read_edge_files(src[0], src[1], cpr, args.fs, args.timer_resolution)
        print(rec.summary())
        records.append(AngleRecord(t=rec.t, pinion=rec.pinion_counts, gear=rec.gear_counts, torque=float(tq),
                                   rpm=rpm))
    counts = [int(c) if c.is_integer() else c for c in cpr]
    # a preset or model file is named in the manifest; with --set overrides the model is copied in
    path = write_angle_set(args.out, records, model=model if args.overrides else args.model, unit="counts",
                           counts_per_rev=counts, reference=args.reference, description=args.description,
                           overwrite=args.overwrite)
    s = read_measurement(path, ratio="report")
    for p in s.points:
        print(f"{p.file}: {p.measured_rpm:.6g} rpm measured"
              + (f" (nominal {p.nominal_rpm:g})" if p.nominal_rpm is not None else "")
              + f", {p.revolutions:.4g} revolutions")
        assert p.ratio is not None
        print(("  ratio check: " if p.ratio.consistent else "  RATIO CHECK FAILED: ") + p.ratio.message)
    print(f"wrote {path}" + ("" if s.consistent else " (inconsistent: fix counts_per_rev in its manifest "
                                                        "before using it)"))
    sys.stdout.flush()
    return 0
