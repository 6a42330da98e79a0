"""``gearcore synth``: a synthetic rig measurement set with a hidden effect."""
from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..diagnosis.effects import parse_effect
from ..io_atomic import write_text_atomic
from ..model import load_model
from ..synth import SensorChain, synth, write_synth
from ._args import add_model_arguments, number, overrides, parse_range, positive_int


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model, overrides(args.overrides))
    effect, params = parse_effect(args.effect) if args.effect else (None, {})
    sensor = SensorChain(fs_hz=args.fs, noise_rad=args.noise, coloured_noise_rad=args.coloured_noise,
                         line_count=args.line_count, speed_error=args.speed_error)
    points, truth = synth(model, parse_range(args.rpm), parse_range(args.torque), effect, params, sensor,
                          revolutions=args.revolutions, seed=args.seed, workers=args.workers)
    out = write_synth(Path(args.out), model, points, description=args.description, overwrite=args.overwrite)
    if args.truth:
        write_text_atomic(Path(args.truth), json.dumps({"effect": effect or "none", "parameters": params,
                                                        "sensor": asdict(sensor), "seed": args.seed}, indent=2) + "\n")
    print(f"gearcore synth: {len(points)} records at {args.fs:g} Hz written to {out}")
    return 0


def register(sub: Any) -> None:
    """Register ``synth``."""
    p = sub.add_parser("synth", help="synthesize a rig measurement set with a hidden effect")
    add_model_arguments(p)
    p.add_argument("--rpm", required=True, help="speeds: START:STOP:COUNT or a,b,c")
    p.add_argument("--torque", required=True, help="torques: START:STOP:COUNT or a,b,c (N m)")
    p.add_argument("--effect", default=None, help="NAME:key=value,... e.g. tooth_fault:tooth=17,depth=0.1")
    p.add_argument("--noise", type=number, default=2e-7, help="white noise, rad (default 2e-7)")
    p.add_argument("--coloured-noise", type=number, default=0.0, help="coloured noise RMS, rad")
    p.add_argument("--line-count", type=positive_int, default=None, help="encoder lines (quantisation)")
    p.add_argument("--speed-error", type=number, default=0.0, help="relative speed error of the rig")
    p.add_argument("--fs", type=number, default=25600.0, help="sample rate, Hz")
    p.add_argument("--revolutions", type=positive_int, default=2)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--description", default="synthetic rig data (gearcore synth)")
    p.add_argument("--truth", default=None, help="also write the hidden truth as JSON to this file")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_run)
