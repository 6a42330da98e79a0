"""``gearcore diagnose SET``: what the model misses in measured data, and why."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ._args import output_file, output_folder, positive_int


class _Progress:
    """A tqdm bar on a terminal (stage, simulations done, time left from a running estimate of the
    simulations a diagnosis needs); nothing when not a terminal or quiet."""

    def __init__(self, points: int, enabled: bool):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=max(1, 30 * points), unit="sim", dynamic_ncols=True, leave=False,
                            bar_format="{desc} {n_fmt}/~{total_fmt} sims [{elapsed}<{remaining}]")
        self.points = points
        self.stage = ""

    def __call__(self, stage: str, done: int, _expected: int) -> None:
        if self.bar is None:
            return
        if stage != "simulating":
            self.stage = stage
        if done >= self.bar.total:  # the estimate was short: grow it by another pass per point
            self.bar.total = done + 5 * self.points
        self.bar.set_description_str(f"{self.stage} ({self.points} points)", refresh=False)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run(args: argparse.Namespace) -> int:
    from ..data.measurement import read_measurement
    from ..diagnosis import diagnose
    from ..diagnosis.report import write_report
    from ..io_atomic import write_text_atomic

    from ..data.ramp_set import is_ramp_set, read_ramp_set
    from ..data.ramp_windows import ramp_windows

    if is_ramp_set(args.meas_dir):  # a ramp set: its quasi-steady windows, each a steady record
        windows = ramp_windows(read_ramp_set(args.meas_dir))
        ms = windows.measurement
        print(f"ramp set: {len(ms.points)} quasi-steady windows of {len(windows.windows)} at "
              f"{', '.join(f'{p.rpm:.5g}' for p in ms.points)} rpm")
        for w in windows.refused:
            print(f"refused: {w.ramp} at {w.target_rpm:.5g} rpm: {w.reason}")
    else:
        ms = read_measurement(args.meas_dir, ratio="report")  # a scale error is the diagnosis's to name
    progress = _Progress(len(ms.points), sys.stderr.isatty() and not args.quiet)
    t0 = time.perf_counter()
    try:
        d = diagnose(ms, model=args.model, effects=args.effects, workers=args.workers, progress=progress)
    except KeyboardInterrupt:
        progress.close()
        print(f"gearcore diagnose: interrupted after {time.perf_counter() - t0:.0f} s; nothing written", file=sys.stderr)
        return 130
    progress.close()
    print(f"verdict: {d.verdict} (complete: {'yes' if d.complete else 'no'})")
    for k, c in enumerate(d.causes):
        params = ", ".join(f"{n} = {v:.6g}" if isinstance(v, float) else f"{n} = {v}" for n, v in c["parameters"].items())
        print(f"cause {k + 1}: {c['effect']}: {params}; held-out gain {c['heldout_gain']:.3f}")
    for f in d.measurement_chain:
        fix = f["counts_per_rev_fix"]
        print(f"measurement chain: {f['file']}: angle ratio {f['measured_ratio']:.5g} (expected {f['expected_ratio']:.5g})"
              f"; {'the ' + f['encoder'] + ' encoder' if f['encoder'] else 'an encoder'}'s scale is off"
              + (f"; counts_per_rev = [{fix[0]:.6g}, {fix[1]:.6g}] makes the set consistent" if fix else ""))
    if d.residual["nominal"] is not None:
        print(f"residual: nominal {d.residual['nominal']:.3e} rad, with the causes {d.residual['extended']:.3e} rad, "
              f"noise floor {d.residual['noise_floor']:.3e} rad")
    for name, sp in d.speed.items():
        if "drift" in sp:
            print(f"speed: {name}: {sp['measured_rpm']:.6g} rpm measured by the pinion encoder "
                  f"({sp['min_rpm']:.5g} .. {sp['max_rpm']:.5g} rpm, drift ±{100 * sp['drift']:.2g} %)")
    print(d.explain())
    for w in d.warnings:
        print(f"warning: {w}")
    print(f"{d.simulations} simulations ({d.passes:.1f} per point) in {d.wall_s:.1f} s")
    if args.json:
        write_text_atomic(Path(args.json), d.to_json() + "\n")
    if args.report:
        print(f"report: {write_report(d, Path(args.report))}")
    return 0


def register(sub: Any) -> None:
    """Register ``diagnose``."""
    p = sub.add_parser("diagnose", help="find what the model misses in measured data, name the causes, fit them")
    p.add_argument("meas_dir", help="measurement set folder (measurement.toml + CSV files), or a ramp set (its quasi-steady windows)")
    p.add_argument("--model", default=None, help="nominal model (default: the manifest's)")
    p.add_argument("--effects", default=None, help="comma-separated catalogue effects to consider (default: all)")
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--json", type=output_file, default=None, help="write the diagnosis JSON (gearcore-diagnosis/2) here")
    p.add_argument("--report", type=output_folder, default=None, help="write report.md and figures into this folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
