"""The run-up benchmark: a 30 s run-up of the chen2014 preset at 5000 N m over 300-2500 rpm on one
core (the target is 10 s), and the check that its mesh-order-1 DTE track at 800, 1400 and 2200 rpm
is within 5 % of steady ``gearcore.simulate`` at those speeds (exit 1 when it is not).

    .venv/bin/python bench/runup_bench.py --out bench/runup_results.md

The simulation runs ``--repeat`` times; the figure quoted is the fastest wall time (the machine may
be shared: the load average before and after is written beside it)."""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import gearcore
from gearcore.io_atomic import write_text_atomic
from gearcore.runup import SpeedRamp, simulate_runup

SPEEDS = (800.0, 1400.0, 2200.0)
TOLERANCE = 0.05


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write the results as Markdown here")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    model = gearcore.load_model("chen2014")
    ramp = SpeedRamp.linear(300.0, 2500.0, 30.0)
    load_before = os.getloadavg()
    walls, cpus, run = [], [], None
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        run = simulate_runup(model, ramp, 5000.0)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    load_after = os.getloadavg()
    assert run is not None
    z1 = run.teeth[0]
    t0 = time.perf_counter()
    tracks = run.order_tracks([float(z1)], window_revs=4)
    track_s = time.perf_counter() - t0
    rows, ok = [], True
    for rpm in SPEEDS:
        ramp_amp = tracks.at_speed(float(z1), rpm)
        steady = float(gearcore.simulate(model, rpm, 5000.0).order_amplitudes([float(z1)])[0])
        rel = ramp_amp / steady - 1.0
        ok &= abs(rel) <= TOLERANCE
        rows.append((rpm, ramp_amp, steady, rel))
    lines = [
        "# Run-up benchmark (bench/runup_bench.py)",
        "",
        f"`.venv/bin/python bench/runup_bench.py --out bench/runup_results.md`; gearcore {gearcore.__version__}, "
        f"SUNDIALS {gearcore._core.sundials_version}, {_cpu()}, one thread (the core integrates on the calling thread).",
        f"Load average before / after: {load_before[0]:.2f} / {load_after[0]:.2f} (the machine's 2 cores were shared "
        f"with other jobs when this is above ~1).",
        "",
        "## 30 s run-up, chen2014, 5000 N m, 300 -> 2500 rpm (target <= 10 s)",
        "",
        "| runs | fastest wall (s) | its CPU (s) | all walls (s) | samples | CVODE steps | separations | tracking (s) |",
        "|---|---|---|---|---|---|---|---|",
        f"| {args.repeat} | {min(walls):.2f} | {cpus[int(np.argmin(walls))]:.2f} | "
        f"{', '.join(f'{w:.2f}' for w in walls)} | {run.t.size} | {run.stats['steps']} | {run.separations} | "
        f"{track_s:.2f} |",
        "",
        f"## Mesh order 1 of the run-up against steady `simulate` (tolerance {TOLERANCE:.0%})",
        "",
        "| rpm | run-up track (rad) | steady (rad) | difference |",
        "|---|---|---|---|",
        *[f"| {rpm:g} | {a:.5e} | {s:.5e} | {r:+.2%} |" for rpm, a, s, r in rows],
        "",
        "The track is the 4-revolution window's mesh-order-1 amplitude, interpolated at the speed; the steady value "
        "is the order-61 amplitude of one revolution of `gearcore.simulate` at that speed.",
        "",
        f"Result: {'PASS' if ok else 'FAIL'}",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        write_text_atomic(args.out, text)
    return 0 if ok and min(walls) <= 10.0 else 1


if __name__ == "__main__":
    sys.exit(main())
