"""``gearcore simulate``: one operating point, DF and the contact summary."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..io_atomic import write_text_atomic
from ..model import load_model
from ..simulate import simulate
from ._args import add_model_arguments, number, output_file, overrides, positive_int


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model, overrides(args.overrides))
    if args.json:  # an unusable output path fails before the computation, not after it
        Path(args.json).resolve().parent.mkdir(parents=True, exist_ok=True)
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


def register(sub: Any) -> None:
    """Register ``simulate``."""
    p = sub.add_parser("simulate", help="simulate one operating point and print DF and the contact summary")
    add_model_arguments(p)
    p.add_argument("--rpm", type=number, required=True, help="pinion speed, rev/min")
    p.add_argument("--torque", type=number, required=True, help="pinion torque, N*m")
    p.add_argument("--revolutions", type=positive_int, default=1)
    p.add_argument("--samples-per-mesh", type=positive_int, default=32)
    p.add_argument("--rtol", type=number, default=1e-8)
    p.add_argument("--atol", type=number, default=1e-10)
    p.add_argument("--json", type=output_file, metavar="FILE", help="write the summary as JSON")
    p.set_defaults(func=_run)
