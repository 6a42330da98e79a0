"""``gearcore folds``: the map of fold and grazing curves over speed and torque, with the number of
stable responses and the jumps of up and down sweeps at a few loads."""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._args import CliError, number, output_folder, overrides, positive_int, positive_number


def _range(text: str) -> tuple[float, float]:
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected LO:HI, got {text!r}")
    lo, hi = number(parts[0]), number(parts[1])
    if not 0 < lo < hi:
        raise argparse.ArgumentTypeError(f"expected 0 < LO < HI, got {text!r}")
    return lo, hi


def _numbers(text: str) -> list[float]:
    try:
        return [number(t) for t in text.split(",")]
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"expected numbers a,b,c: {e}") from None


def _run(args: argparse.Namespace) -> int:
    from ..dynamics.figures import plot_fold_map
    from ..dynamics.fold_map import fold_map, to_csv, to_netcdf
    from ..model import load_model

    t0, c0 = time.perf_counter(), time.process_time()
    lo_t, hi_t = args.torque
    if args.seed_torque is not None and not lo_t <= args.seed_torque <= hi_t:
        raise CliError(f"folds: --seed-torque: expected a torque in {lo_t:g}..{hi_t:g} N*m, got {args.seed_torque:g}")
    model = load_model(args.model, overrides(args.overrides))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)  # an unusable output folder fails before the computation
    ds = fold_map(model, args.rpm, args.torque, seed_torque=args.seed_torque, seed_count=args.seeds,
                  check_torques=args.check_torques,
                  check_step_rpm=args.check_step, dtorque=args.dtorque, workers=args.workers,
                  frc_options=dict(rtol=args.rtol, atol=args.rtol * 1e-2))
    to_csv(ds, out / "folds.csv")
    to_netcdf(ds, out / "folds.nc")
    plot_fold_map(ds, out / "folds.png", title=f"{model.name}: folds and grazing over speed and torque "
                                               f"(seeded at {_torques(ds)} N m)")
    _summary(ds, out, time.perf_counter() - t0, time.process_time() - c0)
    return 0


def _torques(ds: Any) -> str:
    """The seed torques, N m, as text."""
    return ", ".join(f"{t:g}" for t in np.atleast_1d(ds.attrs["seed_torques"]))


def _summary(ds: Any, out: Path, wall_s: float, cpu_s: float) -> None:
    print(f"{ds.attrs['model_name']}: {ds.sizes['curve_id']} curves over rpm {ds.attrs['rpm_lo']:g}..{ds.attrs['rpm_hi']:g}, "
          f"torque {ds.attrs['torque_lo']:g}..{ds.attrs['torque_hi']:g} N*m (seeded at {_torques(ds)} N*m)")
    if ds.attrs["seeds_on_curves"]:
        print(f"  seeds already on a curve, not followed again: {ds.attrs['seeds_on_curves']}")
    if ds.attrs["curves_joined"]:
        print(f"  curves joined: {ds.attrs['curves_joined']}")
    for k in ds["curve_id"].values:
        sel = ds["curve"].values == k
        rpm, torque = ds["rpm"].values[sel], ds["torque"].values[sel]
        seed = int(np.argmin(np.abs(torque - float(ds["curve_seed_torque"].values[k]))))
        print(f"  curve {int(k)} {str(ds['curve_kind'].values[k]):8s}: {rpm[seed]:.2f} rpm at {torque[seed]:g} N*m; "
              f"{torque.min():g}..{torque.max():g} N*m ({rpm[0]:.1f}..{rpm[-1]:.1f} rpm), {int(sel.sum())} points")
        print(f"      low end: {ds['curve_stop_low'].values[k]}")
        print(f"      high end: {ds['curve_stop_high'].values[k]}")
    for d in ("up", "down"):
        sel = ds["jump_direction"].values == d
        if np.any(sel):
            text = ", ".join(f"{r:.1f}" for r in ds["jump_rpm"].values[sel])
            loads = ", ".join(f"{t:g}" for t in sorted(set(ds["jump_torque"].values[sel].tolist())))
            print(f"  {d} sweep jumps ({ds.attrs['check_step_rpm']:g} rpm steps) at [{loads}] N*m: {text} rpm")
    if ds.attrs["failures"]:
        print(f"  seeds not followed: {ds.attrs['failures']}")
    print(f"  wrote {out / 'folds.csv'}, folds.nc, folds.png in {wall_s:.0f} s wall, {cpu_s:.0f} s CPU")


def register(sub: Any) -> None:
    """Register ``folds``."""
    p = sub.add_parser("folds", help="fold and grazing curves over speed x torque: where responses coexist and "
                                     "where sweeps jump")
    p.add_argument("model", metavar="MODEL", help="preset name or model TOML file")
    p.add_argument("--rpm", type=_range, required=True, help="pinion speed range LO:HI, rev/min")
    p.add_argument("--torque", type=_range, required=True, help="pinion torque range LO:HI, N*m")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.exponent=1.0 (repeatable)")
    p.add_argument("--out", type=output_folder, required=True, metavar="DIR",
                   help="folder for folds.csv, folds.nc, folds.png")
    p.add_argument("--seed-torque", type=number, default=None,
                   help="torque of the first frequency response that seeds the curves, N*m (default: mid-range)")
    p.add_argument("--seeds", type=positive_int, default=2,
                   help="frequency responses that seed the curves (default 2: the first, then each at the middle of "
                        "the widest stretch of the torque range without a seed, the lowest of equal ones)")
    p.add_argument("--check-torques", type=_numbers, default=None,
                   help="loads of the check sweeps a,b,c, N*m (default: the quarter points of the range)")
    p.add_argument("--check-step", type=positive_number, default=25.0,
                   help="speed step of the check sweeps, rev/min (default 25)")
    p.add_argument("--dtorque", type=positive_number, default=100.0,
                   help="torque step of the curve tracking, N*m (default 100; halved where a step fails)")
    p.add_argument("--rtol", type=positive_number, default=1e-10, help="CVODE relative tolerance (default 1e-10)")
    p.add_argument("--workers", type=int, default=2, help="threads (default 2)")
    p.set_defaults(func=_run)
