"""``gearcore reproduce`` (the seed's study) and ``gearcore sweep``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .. import analysis
from ..model import load_model, parse_override
from ..study import figures_for_sweep, readings, reproduce
from ..sweep import SweepInterrupted, sweep, to_csv, to_netcdf
from ._args import add_model_arguments, number, output_folder, parse_range, positive_int


def _reproduce(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.readings:
        r = readings(out, points=args.readings_points, workers=args.workers)
        print(f"gearcore reproduce --readings: {r['readings']} readings x {r['statements']} statements in "
              f"{r['wall_s']:.1f} s; best reading {r['best']} ({r['best_agree']} of {r['statements']}); "
              f"wrote {out}/readings.md, readings.csv, readings_df.png")
        return 0
    s = reproduce(out, points=args.points, workers=args.workers)
    print(f"gearcore reproduce: {s['points']} points ({s['failed']} failed) in {s['wall_s']:.1f} s; "
          f"{s['agree']} of {s['checks']} paper checks agree; wrote {out}/report.md")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    if args.model_file is not None:
        args.model = args.model_file
    model = load_model(args.model, dict(parse_override(p) for p in (args.overrides or [])))
    grid = {}
    for g in args.grid or []:
        key, values = parse_override(g)
        grid[key] = values if isinstance(values, list) else [values]
    rpm, torque = parse_range(args.rpm), parse_range(args.torque)
    out = Path(args.out)
    try:
        ds = sweep(model, rpm, torque, grid, mode=args.mode, workers=args.workers, revolutions=args.revolutions,
                   rtol=args.rtol)
        code = 0
    except SweepInterrupted as e:
        ds, code = e.dataset, 130
        print("gearcore sweep: interrupted; writing the finished points", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    to_netcdf(ds, out / "sweep.nc")
    to_csv(ds, out / "sweep.csv")
    acc_C = None
    if args.fpt:
        acc_C = analysis.accuracy_class(model["gear.teeth"][0], model["gear.module_mm"], args.fpt).C
    figures_for_sweep(ds, model, out, acc_C)
    failed = int((ds["status"] == 1).sum())
    print(f"gearcore sweep: {ds['status'].size} points, {failed} failed; wrote {out}/sweep.nc, sweep.csv and figures")
    return code


def register(sub: Any) -> None:
    """Register ``reproduce`` and ``sweep``."""
    p = sub.add_parser("reproduce", help="the seed paper's whole study on the chen2014 preset, with report.md")
    p.add_argument("--out", type=output_folder, default="results", help="output folder (default: results)")
    p.add_argument("--points", type=positive_int, default=300, help="speeds per curve (default 300)")
    p.add_argument("--workers", type=positive_int, default=None, help="threads (default: all cores)")
    p.add_argument("--readings", action="store_true",
                   help="instead of the study, run it under each alternative reading of the paper (lighter grid) "
                        "and write readings.csv / readings.md: which reading reproduces which statement")
    p.add_argument("--readings-points", type=positive_int, default=120,
                   help="speeds per curve with --readings (default 120: 25 rpm steps, fine enough for the peak statements)")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("sweep", help="sweep speed x torque (x model overrides) for a gear pair")
    p.add_argument("model_file", nargs="?", default=None, help="model TOML file or preset (same as --model)")
    add_model_arguments(p)
    p.add_argument("--rpm", required=True, help="speeds: START:STOP:COUNT or a,b,c (rpm)")
    p.add_argument("--torque", required=True, help="torques: START:STOP:COUNT or a,b,c (N m)")
    p.add_argument("--grid", action="append", metavar="KEY=[V1,V2]", help="an override dimension, e.g. "
                   "--grid mesh.exponent=[1.0,1.5] (repeatable)")
    p.add_argument("--mode", choices=("independent", "up", "down"), default="independent")
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--revolutions", type=positive_int, default=1)
    p.add_argument("--rtol", type=number, default=1e-8)
    p.add_argument("--fpt", type=number, default=None, help="single pitch deviation f_pt (um) for the ISO curve")
    p.add_argument("--out", type=output_folder, required=True, help="output folder")
    p.set_defaults(func=_sweep)
