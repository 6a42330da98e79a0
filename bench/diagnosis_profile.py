"""Where a diagnosis spends its simulations and its time, by stage, on one set.

    .venv/bin/python bench/diagnosis_profile.py [--set DIR] [--effects a,b] [--workers 2]

Without ``--set`` it makes the reference 18-point set (6 speeds x 3 torques, 2 revolutions, a
rectangular-window tooth fault one mesh period wide + a runout of order 3 on the gear side, a speed
0.03 % off and coloured noise) in a temporary folder. Prints one row per stage: simulations, per
point, wall seconds; then the causes found. Stages are told apart by wrapping the functions of
``gearcore.diagnosis`` that run them (a simulation belongs to the innermost stage running).
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import tempfile
import threading
import time
from pathlib import Path

import gearcore
from gearcore.diagnosis import compare, fit, select
from gearcore.synth import Cause, SensorChain, synth, write_synth

SPEEDS = (600.0, 1000.0, 1400.0, 1800.0, 2200.0, 2600.0)
TORQUES = (500.0, 2000.0, 5000.0)


def reference_set(out: Path) -> Path:
    model = gearcore.load_model("chen2014")
    causes = (Cause("tooth_fault", {"tooth": 23, "depth": 0.12, "width": 1.0},
                    {"effects.tooth_fault.window": "rectangular"}),
              Cause("runout", {"order": 3, "amplitude": 2e-5, "phase": 0.7}, {"effects.runout.shaft": "gear"}))
    sensor = SensorChain(noise_rad=2e-7, coloured_noise_rad=1e-7, speed_error=3e-4)
    pts, _ = synth(model, SPEEDS, TORQUES, sensor=sensor, revolutions=2, seed=3, causes=causes)
    return write_synth(out, model, pts, description="profile set", overwrite=True)


class Profile:
    """Simulations and wall time per stage (innermost wrapped function)."""

    def __init__(self) -> None:
        self.stack: list[str] = ["other"]
        self.sims: dict[str, int] = {}
        self.wall: dict[str, float] = {}
        self.lock = threading.Lock()
        self.t_enter: list[float] = []

    def count(self) -> None:
        with self.lock:
            self.sims[self.stack[-1]] = self.sims.get(self.stack[-1], 0) + 1

    @contextlib.contextmanager
    def stage(self, name: str):
        now = time.perf_counter()
        if self.t_enter:  # pause the enclosing stage's clock
            outer = self.stack[-1]
            self.wall[outer] = self.wall.get(outer, 0.0) + now - self.t_enter[-1]
        self.stack.append(name)
        self.t_enter.append(now)
        try:
            yield
        finally:
            end = time.perf_counter()
            self.wall[name] = self.wall.get(name, 0.0) + end - self.t_enter.pop()
            self.stack.pop()
            if self.t_enter:
                self.t_enter[-1] = end


def _wrap(prof: Profile, owner, attr: str, name) -> None:
    f = getattr(owner, attr)

    @functools.wraps(f)
    def g(*a, **k):
        label = name(*a, **k) if callable(name) else name
        with prof.stage(label):
            return f(*a, **k)
    setattr(owner, attr, g)


def instrument(prof: Profile) -> None:
    one = compare.Evaluator._one

    def counted(self, model, i):
        prof.count()
        return one(self, model, i)
    compare.Evaluator._one = counted
    _wrap(prof, select, "measure_speeds", "speed measurement")
    _wrap(prof, select, "align_zero", "speed measurement")
    _wrap(prof, select, "_noise_floors", "noise floor")
    _wrap(prof, select._Run, "signature", "signature")
    _wrap(prof, select._Run, "screen", "screening")
    _wrap(prof, select._Run, "refine_speeds", "speed refinement")
    _wrap(prof, fit.Problem, "score", "held-out / training scoring")

    def lm_label(problem, fixed, free, *a, **k):
        return "joint refits" if len(free) > 1 else "candidate LM fits"
    _wrap(prof, select, "levenberg_marquardt", lm_label)
    _wrap(prof, select, "diagnose", "other")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", type=Path)
    ap.add_argument("--effects")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write the stage table as JSON here")
    args = ap.parse_args()
    prof = Profile()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.set or reference_set(Path(tmp) / "set")
        instrument(prof)
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        d = select.diagnose(path, effects=args.effects, workers=args.workers)
        wall = time.perf_counter() - t0
    n = d.points
    print(f"{n} points, {d.simulations} simulations ({d.simulations / n:.1f} per point), {wall:.1f} s wall, "
          f"load before {load:.2f}")
    print(f"{'stage':32s} {'sims':>6s} {'/point':>7s} {'wall s':>7s}")
    rows = []
    for k in sorted(set(prof.sims) | set(prof.wall), key=lambda k: -prof.sims.get(k, 0)):
        s = prof.sims.get(k, 0)
        rows.append({"stage": k, "simulations": s, "per_point": s / n, "wall_s": prof.wall.get(k, 0.0)})
        print(f"{k:32s} {s:6d} {s / n:7.2f} {prof.wall.get(k, 0.0):7.2f}")
    print(d.explain())
    if args.json:
        args.json.write_text(json.dumps({"points": n, "simulations": d.simulations, "wall_s": wall, "load": load,
                                         "stages": rows, "causes": d.causes}, indent=1, default=str))


if __name__ == "__main__":
    main()
