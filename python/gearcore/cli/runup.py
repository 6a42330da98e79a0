"""``gearcore runup MODEL --rpm LO:HI --seconds S --torque T --out DIR``: a run-up (or, with LO > HI,
a coast-down) along a linear speed ramp; writes runup.nc, runup.csv and the figures."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..analysis import linear_modes_hz
from ..model import load_model
from ..plotting import save_png
from ..runup import SpeedRamp, order_label, simulate_runup, to_dataset, window_df, write_netcdf, write_tracks_csv
from ..runup_figures import campbell_figure, tracks_figure, waterfall_figure
from ._args import output_folder, overrides, positive_int, positive_number


def rpm_range(text: str) -> tuple[float, float]:
    """``LO:HI`` (rev/min, both > 0, different): a run-up when LO < HI, a coast-down otherwise."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI in rev/min, e.g. 300:2500, got {text!r}") from None
    if not (lo > 0 and hi > 0) or lo != lo or hi != hi or lo == hi or lo == float("inf") or hi == float("inf"):
        raise argparse.ArgumentTypeError(f"expected two different finite speeds > 0 rev/min, got {text!r}")
    return lo, hi


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model, overrides(args.overrides))
    lo, hi = args.rpm
    out = Path(args.out)
    ramp = SpeedRamp.linear(lo, hi, args.seconds)
    tolerances = {k: v for k, v in (("rtol", args.rtol), ("atol", args.atol)) if v is not None}
    run = simulate_runup(model, ramp, args.torque, samples_per_mesh=args.samples_per_mesh, **tolerances)
    z1 = run.teeth[0]
    tracks = run.order_tracks(window_revs=args.window_revs)
    wf = run.waterfall(window_revs=args.window_revs)
    kind = "run-up" if hi > lo else "coast-down"
    print(f"{model.name}: {kind} {lo:g} -> {hi:g} rpm in {args.seconds:g} s at {args.torque:g} N*m")
    print(f"  {run.t.size} samples every {run.sample_interval_s * 1e6:.4g} us, {run.stats['steps']} CVODE steps; "
          f"{run.separations} drive-flank separations, {run.back_impacts} back-flank impacts")
    print(f"  largest sampled DMF {run.max_dmf:.6g} N = {run.max_dmf / run.smf:.4f} SMF at "
          f"{float(ramp.rpm_at(run.max_dmf_time_s)):.5g} rpm")
    for j, o in enumerate(tracks.orders):
        i = int(tracks.amplitude[:, j].argmax())
        print(f"  {order_label(o, z1):>8}: peak {tracks.amplitude[i, j]:.4e} rad at {tracks.speed_rpm[i]:.5g} rpm")
    out.mkdir(parents=True, exist_ok=True)
    write_netcdf(to_dataset(run, tracks, wf), out / "runup.nc")
    write_tracks_csv(tracks, z1, out / "runup.csv", window_df(run, tracks))
    title = f"{model.name}, {kind} {lo:g}-{hi:g} rpm in {args.seconds:g} s, {args.torque:g} N m"
    save_png(waterfall_figure(wf, z1, "DTE waterfall: " + title), out / "waterfall.png")
    modes = linear_modes_hz(model, args.torque)
    save_png(campbell_figure(wf, z1, modes, float(model.geometry["natural_frequency_hz"]), "Campbell: " + title),
             out / "campbell.png")
    save_png(tracks_figure(tracks, z1, "Order tracks: " + title), out / "tracks.png")
    print(f"  wrote {out / 'runup.nc'}, runup.csv, waterfall.png, campbell.png, tracks.png")
    return 0


def register(sub: Any) -> None:
    """Register ``runup``."""
    p = sub.add_parser("runup", help="simulate a run-up or coast-down and track its orders",
                       description="Simulate the model along a linear pinion speed ramp from LO to HI rpm in S "
                                   "seconds with torque T as the load; write runup.nc (the record and the order "
                                   "tracks), runup.csv (the tracks) and waterfall.png, campbell.png, tracks.png.")
    p.add_argument("model", metavar="MODEL", help="preset name or model TOML file")
    p.add_argument("--rpm", type=rpm_range, required=True, metavar="LO:HI", help="pinion speeds at start and end, rev/min")
    p.add_argument("--seconds", type=positive_number, required=True, help="duration of the ramp, s")
    p.add_argument("--torque", type=positive_number, required=True, help="pinion torque (the load), N*m")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                   help="override a model key, e.g. --set mesh.damping_ratio=0.01 (repeatable)")
    p.add_argument("--out", type=output_folder, required=True, metavar="DIR", help="folder for the files")
    p.add_argument("--window-revs", type=positive_int, default=4, help="pinion revolutions per tracking window (4)")
    p.add_argument("--samples-per-mesh", type=positive_int, default=16, help="samples per mesh period at the top speed")
    p.add_argument("--rtol", type=positive_number, default=None, help="CVODE relative tolerance (default 1e-6)")
    p.add_argument("--atol", type=positive_number, default=None, help="CVODE absolute tolerance (default 1e-7)")
    p.set_defaults(func=_run)


__all__ = ["register", "rpm_range"]
