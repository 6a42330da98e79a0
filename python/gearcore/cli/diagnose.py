"""``gearcore diagnose SET``: what the model misses in measured data, and why."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..diagnosis import diagnose, explain, public
from ..diagnosis.report import write_report
from ..io_atomic import write_text_atomic
from ._args import positive_int


def _run(args: argparse.Namespace) -> int:
    effects = [e.strip() for e in args.effects.split(",")] if args.effects else None
    doc = diagnose(args.meas_dir, model=args.model, effects=effects, workers=args.workers)
    pub = public(doc)
    print(f"verdict: {doc['verdict']}")
    if doc["parameters"]:
        print("parameters: " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                                         for k, v in doc["parameters"].items()))
    print(f"residual: nominal {doc['residual']['nominal']:.3e} rad, extended {doc['residual']['extended']:.3e} rad, "
          f"noise floor {doc['residual']['noise_floor']:.3e} rad; held-out gain {doc['gain']['heldout']:.3f}")
    print(explain(doc))
    if args.json:
        write_text_atomic(Path(args.json), json.dumps(pub, indent=2) + "\n")
    if args.report:
        p = write_report(doc, Path(args.report))
        print(f"report: {p}")
    return 0


def register(sub: Any) -> None:
    """Register ``diagnose``."""
    p = sub.add_parser("diagnose", help="find what the model misses in measured data, name the cause, fit it")
    p.add_argument("meas_dir", help="measurement set folder (measurement.toml + CSV files)")
    p.add_argument("--model", default=None, help="nominal model (default: the manifest's)")
    p.add_argument("--effects", default=None, help="comma-separated catalogue effects to consider (default: all)")
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--json", default=None, help="write the diagnosis JSON here")
    p.add_argument("--report", default=None, help="write report.md and figures into this folder")
    p.set_defaults(func=_run)
