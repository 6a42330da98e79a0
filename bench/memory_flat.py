"""Memory over a long sweep: RSS after every block of points of a >= 2000-point sweep must stay flat.

    .venv/bin/python bench/memory_flat.py --points 2000
"""
from __future__ import annotations

import argparse
import resource
import sys
import time

import numpy as np

import gearcore
from gearcore.sweep import sweep


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--blocks", type=int, default=10)
    args = ap.parse_args(argv)
    model = gearcore.load_model()
    per = args.points // args.blocks
    rpm = np.linspace(2000.0, 3000.0, per)
    rows = []
    t0 = time.perf_counter()
    for b in range(args.blocks):
        ds = sweep(model, rpm, [5000.0 + b], progress=False)  # a distinct torque per block
        assert int((ds["status"] != 0).sum()) == 0
        del ds
        rows.append((per * (b + 1), rss_mb()))
        print(f"after {rows[-1][0]:5d} points: RSS {rows[-1][1]:.1f} MB", flush=True)
    first, last = rows[0][1], rows[-1][1]
    print(f"{args.points} points in {time.perf_counter() - t0:.0f} s; RSS after the first block {first:.1f} MB, "
          f"after the last {last:.1f} MB: growth {last - first:+.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
