"""``gearcore frc``: the frequency-response curve by continuation of periodic orbits, with stability,
bifurcations and the up and down sweeps for comparison."""
from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ._args import CliError, number, output_folder, overrides, positive_int, positive_number


def interval_or_number(text: str) -> tuple[float, float] | float:
    """``LO:HI`` (a range) or a single number."""
    if ":" not in text:
        return number(text)
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected LO:HI or a number, got {text!r}")
    lo, hi = number(parts[0]), number(parts[1])
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"expected LO < HI, got {text!r}")
    return lo, hi


def _ranges(args: argparse.Namespace) -> tuple[str, Any, Any, tuple[float, float] | None]:
    param = args.param
    rng = {"rpm": args.rpm, "torque": args.torque}
    for name, v in rng.items():
        if isinstance(v, tuple) != (name == param):
            want = "a range LO:HI" if name == param else "a number (only the --param takes a range)"
            raise CliError(f"frc: --{name}: expected {want}, got {v!r}")
    bounds = None
    if param not in rng:
        if args.range is None or not isinstance(args.range, tuple):
            raise CliError(f"frc: --param {param}: give its range as --range LO:HI")
        bounds = args.range
    elif args.range is not None:
        raise CliError(f"frc: --range is for a model key as --param; give {param} as --{param} LO:HI")
    return param, args.rpm, args.torque, bounds


def _run(args: argparse.Namespace) -> int:
    from ..dynamics.branch import sweep_distance, to_csv, to_netcdf
    from ..dynamics.figures import plot_frc
    from ..dynamics.frequency_response import frequency_response
    from ..model import load_model

    t0, c0 = time.perf_counter(), time.process_time()
    param, rpm, torque, bounds = _ranges(args)
    model = load_model(args.model, overrides(args.overrides))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)  # an unusable output folder fails before the computation
    branch, sweeps = frequency_response(model, rpm, torque, param=param, bounds=bounds, sweep_points=args.sweep_points,
                                        max_segments=args.max_segments, ds_max=args.ds_max,
                                        max_points=args.max_points, ds_min=args.ds_min, tol=args.tol,
                                        rtol=args.rtol, atol=args.rtol * 1e-2, segments=args.shooting_segments,
                                        workers=args.workers, jacobian_method=args.jacobian)
    dots = {}
    for name, s in sweeps.items():
        dim = f"sweep_{name}_value"
        branch = branch.assign_coords({dim: s["value"]})
        branch[f"sweep_{name}_df"] = (dim, s["df"], {"long_name": f"DF of the {name} sweep"})
        branch[f"sweep_{name}_distance"] = (dim, sweep_distance(branch, s["value"], s["df"]),
                                            {"long_name": "relative DF difference to the nearest stable branch crossing"})
        dots[name] = (s["value"], s["df"])
    title = (f"{model.name}: torque {branch['torque'].values[0]:g} N m" if param != "torque" else model.name)
    to_netcdf(branch, out / "frc.nc")
    to_csv(branch.drop_dims([d for d in branch.dims if d.startswith("sweep_")]), out / "frc.csv")
    plot_frc(branch, out / "frc.png", dots, title=title)
    _summary(branch, dots, out, time.perf_counter() - t0, time.process_time() - c0)
    return 0


def _summary(branch: Any, sweeps: dict, out: Path, wall_s: float, cpu_s: float) -> None:
    param = branch.attrs["param"]
    n, stable = branch.sizes["point"], int(branch["stable"].sum())
    print(f"{branch.attrs['model_name']}: {n} branch points in {branch.attrs['segments']} segments over {param} "
          f"{branch.attrs['lo']:g}..{branch.attrs['hi']:g} ({stable} stable, {n - stable} unstable)")
    for reason in branch.attrs["stop_reason"].split(" | "):
        print(f"  {reason}")
    for i in np.flatnonzero(branch["bifurcation"].values != ""):
        print(f"  segment {int(branch['segment'].values[i])}: {branch['bifurcation'].values[i]:16s} at {param} = {branch['value'].values[i]:.6g}, "
              f"DF = {branch['df'].values[i]:.5g}, max|multiplier| = {branch['max_multiplier_modulus'].values[i]:.4g}")
    for name in sweeps:
        d = branch[f"sweep_{name}_distance"].values
        if np.any(np.isfinite(d)):
            print(f"  sweep {name}: DF within {np.nanmax(d):.2e} (relative) of a stable branch crossing "
                  f"at {int(np.sum(np.isfinite(d)))} of {d.size} points")
    print(f"  wrote {out / 'frc.nc'}, frc.csv, frc.png in {wall_s:.0f} s wall, {cpu_s:.0f} s CPU")


def register(sub: Any) -> None:
    """Register ``frc``."""
    p = sub.add_parser("frc", help="frequency-response curve: continuation of periodic orbits with stability "
                                   "and bifurcations")
    p.add_argument("model", metavar="MODEL", help="preset name or model TOML file")
    p.add_argument("--rpm", type=interval_or_number, required=True,
                   help="pinion speed, rev/min: LO:HI when continuing in speed, else a number")
    p.add_argument("--torque", type=interval_or_number, required=True,
                   help="pinion torque, N*m: a number, or LO:HI with --param torque")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.exponent=1.0 (repeatable)")
    p.add_argument("--param", default="rpm", help="continuation parameter: rpm (default), torque or a numeric "
                                                   "model key (then give --range)")
    p.add_argument("--range", type=interval_or_number, help="LO:HI of a model key given as --param")
    p.add_argument("--out", type=output_folder, required=True, metavar="DIR", help="folder for frc.nc, frc.csv, frc.png")
    p.add_argument("--sweep-points", type=positive_int, default=35,
                   help="points of the up and down sweeps that seed the segments and are drawn (default 35)")
    p.add_argument("--max-segments", type=positive_int, default=5, help="most branch segments (default 5)")
    p.add_argument("--ds-max", type=positive_number, default=0.24, help="largest continuation step (default 0.24)")
    p.add_argument("--shooting-segments", type=positive_int, default=32,
                   help="multiple-shooting segments per revolution, whole mesh periods each (default 32: the saddle "
                        "of the n = 1 case expands 5e36 per revolution, ~14 per segment; 1: single shooting, which "
                        "cannot hold strongly unstable orbits)")
    p.add_argument("--ds-min", type=positive_number, default=2e-3,
                   help="smallest step: a segment ends where steps this short fail (default 2e-3)")
    p.add_argument("--max-points", type=positive_int, default=300,
                   help="most points per segment and direction (default 300)")
    p.add_argument("--tol", type=positive_number, default=1e-7,
                   help="Newton tolerance on max|P(y) - y|, dimensionless state (default 1e-7)")
    p.add_argument("--rtol", type=positive_number, default=1e-10, help="CVODE relative tolerance (default 1e-10)")
    p.add_argument("--workers", type=positive_int, default=2, help="threads (default 2)")
    p.add_argument("--jacobian", choices=("auto", "variational", "differences"), default="auto",
                   help="the segment Jacobians: from the variational equations, by finite differences, or auto "
                        "(default: variational where the model allows them)")
    p.set_defaults(func=_run)
