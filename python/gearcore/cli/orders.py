"""``gearcore orders SET``: the DTE order spectrum of each point of a measurement set, in pinion
orders with the gear's orders marked, with the measured speed and the ratio check."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from ..data.measurement import read_measurement
from ..signal.angle import dte_order_spectrum
from ._args import positive_int, positive_number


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
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print the spectra; a set whose angle ratio is off z2/z1 is reported, not refused."""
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
