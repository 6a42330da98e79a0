"""``gearcore orders SET``: the DTE order spectrum of each point of a measurement set, in pinion
orders with the gear's orders marked, with the measured speed and the ratio check. For a ramp set
(docs/runup.md): the order tracks of each measured ramp beside the nominal model's along the
measured speed, and with ``--out`` the waterfalls of measurement and model side by side with their
difference."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from pathlib import Path

import numpy as np

from ..data.measurement import read_measurement
from ..data.ramp_set import is_ramp_set, read_ramp_set
from ..signal.angle import dte_order_spectrum
from ._args import output_folder, positive_int, positive_number


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``gearcore orders`` (sets ``func=run``)."""
    p = subparsers.add_parser(
        "orders", help="DTE order spectrum of a measurement set (pinion orders, gear orders marked)",
        description="For each point of a measurement set: the measured speed, the ratio check (angles sets) and the "
                    "largest lines of the DTE order spectrum, tracked on the measured pinion angle where the set "
                    "has one, over whole pair periods (z2/gcd(z1, z2) pinion revolutions) so that gear orders "
                    "fall on lines.")
    p.add_argument("set", metavar="SET", help="measurement set folder")
    p.add_argument("--lines", type=positive_int, default=8, help="how many of the largest lines to list (default 8)")
    p.add_argument("--max-order", type=positive_number, default=None, help="highest pinion order (default: all)")
    p.add_argument("--out", type=output_folder, default=None, metavar="DIR",
                   help="ramp sets: write each ramp's waterfall beside the model's (RAMP_waterfall.png) here")
    p.add_argument("--window-revs", type=positive_int, default=4, help="ramp sets: revolutions per window (4)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print the spectra; a set whose angle ratio is off z2/z1 is reported, not refused."""
    if is_ramp_set(args.set):
        return run_ramp(args)
    s = read_measurement(args.set, ratio="report")
    teeth = s.teeth
    assert teeth is not None
    print(f"{s.path}: {s.quantity} set, {len(s)} point(s), z {teeth[0]}/{teeth[1]}")
    for p in s.points:
        speed = (f"{p.measured_rpm:.6g} rpm measured" + (f" (nominal {p.nominal_rpm:g})" if p.nominal_rpm else "")
                 if p.measured_rpm is not None else f"{p.rpm:g} rpm nominal")
        print(f"{p.file}: {speed}, {p.torque:g} N m, {p.revolutions:.4g} revolutions")
        if p.ratio is not None:
            print(("  ratio check: " if p.ratio.consistent else "  RATIO CHECK FAILED: ") + p.ratio.message)
        sp = dte_order_spectrum(p, teeth, args.max_order)
        print(f"  DTE order spectrum over {sp.revolutions} revolution(s), resolution 1/{sp.revolutions} order:")
        print(sp.table(args.lines, teeth))
    sys.stdout.flush()
    return 0


def run_ramp(args: argparse.Namespace) -> int:
    """A ramp set: per ramp, the measured speed, the tracks' peaks of measurement and model (the
    nominal model simulated along the measured speed), and the side-by-side waterfall figure."""
    from ..plotting import save_png
    from ..runup import SpeedRamp, order_label, simulate_runup
    from ..runup_figures import comparison_figure
    from ..signal.order_tracking import track_orders, waterfall

    s = read_ramp_set(args.set)
    model = s.load_model()
    z1, z2 = s.teeth
    top = args.max_order if args.max_order is not None else 3.5 * z1
    orders = [1.0, 2.0, 3.0, float(z1), 2.0 * z1, 3.0 * z1]
    print(f"{s.path}: ramp set ({s.quantity}), {len(s)} ramp(s), z {z1}/{z2}")
    for w in s.warnings:
        print(f"  warning: {w}")
    for r in s.ramps:
        revs = (r.pinion_angle_rad[-1] - r.pinion_angle_rad[0]) / (2 * np.pi)
        print(f"{r.file}: {r.direction}, measured {r.speed_rpm[0]:.5g} -> {r.speed_rpm[-1]:.5g} rpm (manifest "
              f"{r.rpm_start:g} -> {r.rpm_end:g}), {r.torque:g} N m, {revs:.4g} revolutions")
        if r.ratio is not None:
            print("  ratio check: " + r.ratio.message)
        meas_wf = waterfall(r.t, r.dte, r.pinion_angle_rad, args.window_revs, max_order=top)
        meas_tr = track_orders(r.t, r.dte, r.pinion_angle_rad, orders, args.window_revs)
        tk, rk = r.speed_table()
        sim = simulate_runup(model, SpeedRamp.table(tk, rk), r.torque)
        sim_wf = sim.waterfall(args.window_revs, max_order=top)
        sim_tr = sim.order_tracks(orders, args.window_revs)
        print(f"  order tracks over {args.window_revs}-revolution windows, peak (rad) at speed (rpm): measured | "
              f"nominal model along the measured speed")
        for j, o in enumerate(orders):
            i, k = int(meas_tr.amplitude[:, j].argmax()), int(sim_tr.amplitude[:, j].argmax())
            print(f"  {order_label(o, z1):>8}: {meas_tr.amplitude[i, j]:.4e} at {meas_tr.speed_rpm[i]:6.0f} | "
                  f"{sim_tr.amplitude[k, j]:.4e} at {sim_tr.speed_rpm[k]:6.0f}")
        if args.out:
            idx = np.argsort(sim_wf.speed_rpm)
            model_on_meas = np.stack([np.interp(meas_wf.speed_rpm, sim_wf.speed_rpm[idx], sim_wf.amplitude[idx, c])
                                      for c in range(sim_wf.amplitude.shape[1])], axis=1)
            n = min(model_on_meas.shape[1], meas_wf.amplitude.shape[1])
            diff = 20 * np.log10(np.maximum(meas_wf.amplitude[:, :n], 1e-30) / np.maximum(model_on_meas[:, :n], 1e-30))
            out = Path(args.out) / f"{Path(r.file).stem}_waterfall.png"
            save_png(comparison_figure(meas_wf, sim_wf, diff, f"{r.file}: {r.direction}, {r.torque:g} N m"), out)
            print(f"  wrote {out}")
    sys.stdout.flush()
    return 0
