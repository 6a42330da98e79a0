"""``gearcore bifurcation``: the Poincaré bifurcation diagram over a speed sweep (up and down)."""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._args import number, output_folder, overrides, parse_range, positive_int, positive_number


def _run(args: argparse.Namespace) -> int:
    from ..dynamics.figures import plot_bifurcation
    from ..dynamics.poincare import poincare_sweep
    from ..io_atomic import atomic_path
    from ..model import load_model

    t0 = time.perf_counter()
    rpms = parse_range(args.rpm)
    model = load_model(args.model, overrides(args.overrides))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    directions = ("up", "down") if args.direction == "both" else (args.direction,)
    sections = [poincare_sweep(model, rpms, args.torque, revolutions=args.revolutions,
                               transient_revolutions=args.transient_revolutions, direction=d, rtol=args.rtol,
                               atol=args.rtol * 1e-2) for d in directions]
    import xarray as xr

    combined = xr.concat(sections, dim=xr.DataArray(list(directions), dims="direction", name="direction"),
                         combine_attrs="drop_conflicts")
    with atomic_path(out / "bifurcation.nc") as tmp:
        combined.to_netcdf(str(tmp), engine="netcdf4")
    plot_bifurcation(sections, out / "bifurcation.png",
                     title=f"{model.name}: torque {args.torque:g} N m, Poincaré section {sections[0].attrs['section']}")
    for ds in sections:
        period = ds["period"].values
        labels = {1: "period 1", 0: "more than 8 points (quasi-periodic or chaotic)", -1: "failed"}
        counts = {int(k): int(np.sum(period == k)) for k in np.unique(period)}
        text = ", ".join(f"{c} {labels.get(k, f'period {k}')}" for k, c in sorted(counts.items(), key=lambda kv: -kv[1]))
        print(f"sweep {ds.attrs['direction']}: {rpms.size} speeds: {text}")
    print(f"  wrote {out / 'bifurcation.nc'}, bifurcation.png in {time.perf_counter() - t0:.0f} s")
    return 0


def register(sub: Any) -> None:
    """Register ``bifurcation``."""
    p = sub.add_parser("bifurcation", help="Poincaré bifurcation diagram: the state once per forcing period "
                                           "after the transient, over a speed sweep")
    p.add_argument("model", metavar="MODEL", help="preset name or model TOML file")
    p.add_argument("--rpm", required=True, help="speeds START:STOP:COUNT (or a,b,c), rev/min")
    p.add_argument("--torque", type=number, required=True, help="pinion torque, N*m")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.exponent=1.0 (repeatable)")
    p.add_argument("--revolutions", type=positive_int, default=40, help="recorded revolutions per speed (default 40)")
    p.add_argument("--transient-revolutions", type=positive_int, default=40,
                   help="revolutions integrated before each record (default 40)")
    p.add_argument("--direction", choices=("up", "down", "both"), default="both")
    p.add_argument("--rtol", type=positive_number, default=1e-8, help="CVODE relative tolerance (default 1e-8)")
    p.add_argument("--out", type=output_folder, required=True, metavar="DIR", help="folder for bifurcation.nc, bifurcation.png")
    p.set_defaults(func=_run)
