"""``gearcore synth``: a synthetic rig measurement set with hidden causes."""
from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..io_atomic import write_text_atomic
from ..model import load_model
from ..synth import HISTORIES, Cause, SensorChain, parse_cause, parse_point_law, synth, write_synth
from ._args import CliError, add_model_arguments, number, output_file, output_folder, overrides, parse_range, positive_int


def band(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    if not sep:
        raise CliError(f"--coloured-band {text!r}: expected F_LO:F_HI in Hz")
    return number(lo), number(hi)


def _cause(flag: str, text: str, catalogue_only: bool = False) -> Cause:
    try:
        cause = parse_cause(text)
    except ValueError as e:
        msg = str(e).replace("--cause", flag)
        raise CliError(msg if msg.startswith(flag) else f"{flag} {text!r}: {msg}") from None
    if catalogue_only and not cause.in_catalogue:
        raise CliError(f"{flag} {text!r}: {cause.effect} is not in the catalogue; pass it with --cause")
    return cause


def _sensor(args: argparse.Namespace) -> SensorChain:
    counts = None if args.counts_per_rev is None else (args.counts_per_rev, args.counts_per_rev)
    return SensorChain(fs_hz=args.fs, noise_rad=args.noise, coloured_noise_rad=args.coloured_noise,
                       coloured_noise_kind=args.coloured_kind, coloured_corner_hz=args.coloured_corner,
                       coloured_band_hz=args.coloured_band, line_count=args.line_count, counts_per_rev=counts,
                       speed_error=args.speed_error, speed_drift=args.speed_drift, start_time_s=args.start_time,
                       anti_alias=args.anti_alias)


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model, overrides(args.overrides))
    causes = [_cause("--effect", t, catalogue_only=True) for t in args.effect or []]
    causes += [_cause("--cause", t) for t in args.cause or []]
    sensor = _sensor(args)
    laws = [parse_point_law(text) for text in args.point_laws or []]   # (a ValueError: one line, exit 2)
    points, truth = synth(model, parse_range(args.rpm), parse_range(args.torque), sensor=sensor,
                          revolutions=args.revolutions, seed=args.seed, workers=args.workers, causes=causes,
                          truth_keys=overrides(args.truth_keys), history=args.history, point_laws=laws)
    out = write_synth(Path(args.out), model, points, description=args.description, overwrite=args.overwrite)
    if args.truth:
        first = causes[0] if causes else None
        doc = {"effect": first.effect if first else "none", "parameters": dict(first.params) if first else {},
               "causes": [{"effect": c.effect, "parameters": dict(c.params), "keys": dict(c.keys),
                           "in_catalogue": c.in_catalogue} for c in causes],
               "truth_keys": overrides(args.truth_keys), "point_laws": [asdict(law) for law in laws],
               "sensor": asdict(sensor), "seed": args.seed,
               "true_rpm": {p.file: p.true_rpm for p in points},
               "contact": {p.file: p.contact_class for p in points}}
        write_text_atomic(Path(args.truth), json.dumps(doc, indent=2) + "\n")
    print(f"gearcore synth: {len(points)} records at {args.fs:g} Hz written to {out}")
    return 0


def register(sub: Any) -> None:
    """Register ``synth``."""
    p = sub.add_parser("synth", help="synthesize a rig measurement set with hidden causes")
    add_model_arguments(p)
    p.add_argument("--rpm", required=True, help="speeds: START:STOP:COUNT or a,b,c")
    p.add_argument("--torque", required=True, help="torques: START:STOP:COUNT or a,b,c (N m)")
    p.add_argument("--effect", action="append", default=None,
                   help="NAME:key=value,... a catalogue effect, e.g. tooth_fault:tooth=17,depth=0.1 (repeatable)")
    p.add_argument("--cause", action="append", default=None,
                   help="like --effect, or a cause outside the catalogue: half_backlash:scale=1.05, "
                        "pitch_error:tooth=3,amplitude=1e-5, mesh_te:scale=1.5, smoothed_wave:transition=0.15, "
                        "contact_law:law=flores (repeatable)")
    p.add_argument("--truth-key", action="append", default=None, metavar="KEY=VALUE", dest="truth_keys",
                   help="a model key of the truth only, e.g. effects.tooth_fault.window=rectangular (repeatable)")
    p.add_argument("--point-law", action="append", default=None, dest="point_laws",
                   metavar="KEY:reference_rpm=R,speed_exponent=A,...",
                   help="a number of the truth that follows the operating point: KEY's value times "
                        "(rpm/R)^speed_exponent (torque/reference_torque)^torque_exponent, e.g. "
                        "mesh.damping_ratio:reference_rpm=1500,speed_exponent=0.3 (repeatable)")
    p.add_argument("--noise", type=number, default=2e-7, help="white noise, rad (default 2e-7)")
    p.add_argument("--coloured-noise", type=number, default=0.0, help="coloured noise RMS, rad")
    p.add_argument("--coloured-kind", default="lowpass", choices=("lowpass", "pink", "band"),
                   help="spectrum of the coloured noise (default lowpass)")
    p.add_argument("--coloured-corner", type=number, default=20.0, help="corner of lowpass noise, Hz (default 20)")
    p.add_argument("--coloured-band", type=band, default=(100.0, 1000.0), help="band of band noise F_LO:F_HI, Hz")
    p.add_argument("--line-count", type=positive_int, default=None, help="DTE channel quantisation 2 pi / lines")
    p.add_argument("--counts-per-rev", type=positive_int, default=None,
                   help="quantise each shaft angle with an encoder of this many counts per revolution")
    p.add_argument("--speed-error", type=number, default=0.0, help="relative speed error of the rig")
    p.add_argument("--speed-drift", type=number, default=0.0, help="relative speed change across each record")
    p.add_argument("--start-time", type=number, default=0.0, help="first sample this many s after the marker")
    p.add_argument("--anti-alias", default="zero_phase", choices=("zero_phase", "causal", "none"),
                   help="anti-alias filter (default zero_phase)")
    p.add_argument("--fs", type=number, default=25600.0, help="sample rate, Hz")
    p.add_argument("--revolutions", type=positive_int, default=2)
    p.add_argument("--history", default="rest", choices=HISTORIES,
                   help="how the rig reaches each point: from rest (default), or at each torque running up / down "
                        "through the speeds, each point started from the state the last one ended in")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--description", default="synthetic rig data (gearcore synth)")
    p.add_argument("--truth", type=output_file, default=None, help="also write the hidden truth as JSON to this file")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--out", type=output_folder, required=True)
    p.set_defaults(func=_run)
