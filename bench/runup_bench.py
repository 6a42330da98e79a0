"""The run-up benchmark: a 30 s run-up of the chen2014 preset at 5000 N m over 300-2500 rpm on one
core (the target is 10 s), and the check that its mesh-order-1 DTE track at 800, 1400 and 2200 rpm
is within 5 % of steady ``gearcore.simulate`` at those speeds (exit 1 when it is not).

    .venv/bin/python bench/runup_bench.py --out bench/runup_results.md

The default run is timed ``--repeat`` times and quoted by its CPU time (user + sys of the process,
which a shared machine changes far less than the wall time; the load average before and after is
written beside it); the reference run at the steady path's settings (rtol 1e-8, atol 1e-10, kink
roots) runs once, and the default's order tracks are compared with its. ``--docs-figures DIR`` also
makes the figures of docs/runup.md there: the run-up's (``gearcore runup``) and a measured-style
ramp set's waterfall beside the model's (``gearcore orders``)."""
from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import sys
import tempfile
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


def _cpu_s() -> float:
    """User + sys CPU time of this process, s."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write the results as Markdown here")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--docs-figures", type=Path, default=None, metavar="DIR",
                    help="write the figures of docs/runup.md into DIR (runup_*.png)")
    ap.add_argument("--skip-timing", action="store_true", help="only the figures")
    args = ap.parse_args()
    if args.docs_figures:
        docs_figures(args.docs_figures)
        if args.skip_timing:
            return 0
    model = gearcore.load_model("chen2014")
    ramp = SpeedRamp.linear(300.0, 2500.0, 30.0)
    z1 = int(model["gear.teeth"][0])
    steady = {rpm: float(gearcore.simulate(model, rpm, 5000.0).order_amplitudes([float(z1)])[0]) for rpm in SPEEDS}
    lines = [
        "# Run-up benchmark (bench/runup_bench.py)",
        "",
        f"`.venv/bin/python bench/runup_bench.py --out bench/runup_results.md`; gearcore {gearcore.__version__}, "
        f"SUNDIALS {gearcore._core.sundials_version}, {_cpu()}, one thread (the core integrates on the calling thread).",
        "",
        "## 30 s run-up, chen2014, 5000 N m, 300 -> 2500 rpm (target <= 10 s)",
        "",
        "| settings | runs | least CPU (s) | all CPU (s) | all walls (s) | load avg before / after | samples | "
        "CVODE steps | separations | tracking (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    checks, ok, least_cpu, tracks_of = [], True, {}, {}
    settings = (("default: rtol 1e-6, atol 1e-7, no kink roots", {}, args.repeat),
                ("reference: rtol 1e-8, atol 1e-10, kink roots", {"rtol": 1e-8, "atol": 1e-10, "kink_roots": True}, 1))
    for name, tol, repeat in settings:
        load_before = os.getloadavg()
        walls, cpus, run = [], [], None
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), _cpu_s()
            run = simulate_runup(model, ramp, 5000.0, **tol)
            walls.append(time.perf_counter() - t0)
            cpus.append(_cpu_s() - c0)
        load_after = os.getloadavg()
        assert run is not None
        t0 = time.perf_counter()
        tracks = run.order_tracks(window_revs=4)
        track_s = time.perf_counter() - t0
        tracks_of[name] = tracks
        least_cpu[name] = min(cpus)
        lines.append(f"| {name} | {repeat} | {min(cpus):.2f} | {', '.join(f'{c:.2f}' for c in cpus)} | "
                     f"{', '.join(f'{w:.2f}' for w in walls)} | {load_before[0]:.2f} / {load_after[0]:.2f} | "
                     f"{run.t.size} | {run.stats['steps']} | {run.separations} | {track_s:.2f} |")
        for rpm in SPEEDS:
            a = tracks.at_speed(float(z1), rpm)
            rel = a / steady[rpm] - 1.0
            ok &= abs(rel) <= TOLERANCE
            checks.append((name, rpm, a, steady[rpm], rel))
        del run
    (n0, t0_), (n1, t1_) = tracks_of.items()
    moved = np.abs(t0_.amplitude / t1_.amplitude - 1.0)
    lines += [
        "",
        "CPU is user + sys of the process over the simulation. The load average is that of the machine's two cores, "
        "shared with other jobs when it is above ~1: the wall times are then longer than one quiet core's, the CPU "
        "times less so.",
        f"The default's order tracks (shaft orders 1-3, mesh orders 1-3, {moved.size} values) differ from the "
        f"reference's by {np.percentile(moved, 99):.1e} relative at the 99th percentile and {moved.max():.1e} at most.",
        "",
        f"## Mesh order 1 of the run-up against steady `simulate` (tolerance {TOLERANCE:.0%})",
        "",
        "| tolerances | rpm | run-up track (rad) | steady (rad) | difference |",
        "|---|---|---|---|---|",
        *[f"| {n} | {rpm:g} | {a:.5e} | {s_:.5e} | {r:+.2%} |" for n, rpm, a, s_, r in checks],
        "",
        "The track is the 4-revolution window's mesh-order-1 amplitude, interpolated at the speed; the steady value "
        "is the order-61 amplitude of one revolution of `gearcore.simulate` at that speed (rtol 1e-8).",
        "",
        f"Result: {'PASS' if ok else 'FAIL'} (tracks); default run {least_cpu[n0]:.2f} s of CPU (target 10 s)",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        write_text_atomic(args.out, text)
    return 0 if ok else 1


def docs_figures(folder: Path) -> None:
    """The run-up's figures and a measured-style ramp's waterfall beside the model's, into ``folder``."""
    from gearcore.cli import main as cli
    from gearcore.data.ramp_set import RampAngles, measured_style_angles, write_ramp_angle_set

    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        assert cli(["runup", "chen2014", "--rpm", "300:2500", "--seconds", "30", "--torque", "5000",
                    "--out", str(work / "runup")]) == 0
        for name in ("waterfall", "campbell", "tracks"):
            shutil.copy(work / "runup" / f"{name}.png", folder / f"runup_{name}.png")
        model = gearcore.load_model("chen2014")
        seconds = 6.0
        tk = np.linspace(0.0, seconds, 600)
        drifted = (600.0 + 900.0 * tk / seconds) * (1 + 0.02 * np.sin(2 * np.pi * 1.5 * tk))
        run = simulate_runup(model, SpeedRamp.table(tk, drifted), 5000.0)
        t, pc, gc = measured_style_angles(run, (65536, 65536), sample_rate_hz=20000.0, seed=3)
        ramp = write_ramp_angle_set(work / "ramp", [RampAngles(t, pc, gc, 5000.0, 600.0, 1500.0)],
                                    counts_per_rev=(65536, 65536), description="measured-style run-up at 5000 N m")
        assert cli(["orders", str(ramp), "--out", str(work / "fig")]) == 0
        shutil.copy(work / "fig" / "r000_waterfall.png", folder / "runup_measured_vs_model.png")


if __name__ == "__main__":
    sys.exit(main())
