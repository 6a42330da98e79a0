"""Where a diagnosis spends its simulations and its time, by stage, on one set.

    .venv/bin/python bench/diagnosis_profile.py [--set DIR] [--effects a,b] [--workers 2]

Without ``--set`` it makes the reference 18-point set (6 speeds x 3 torques, 2 revolutions, a
rectangular-window tooth fault one mesh period wide + a runout of order 3 on the gear side, a speed
0.03 % off and coloured noise) in a temporary folder. Prints one row per stage: simulations, per
point, wall seconds; then the causes found. Stages are told apart by wrapping the functions of
``gearcore.diagnosis`` that run them (a simulation belongs to the innermost stage running).

With ``--suite K[,K...]`` it runs suite cases instead (bench/diagnosis_suite.py's case K of
``--cases``/``--seed``, drawn and synthesized as the suite does) and judges each; ``--jsonl`` then
gets one row per case: the judge's verdict, simulations per stage (each LM fit split into its
finite-difference Jacobians, its trials and its evaluation at the solution on every record; the
screening into its starts and its calibration range scans) and the repeats (a model simulated on a
record it had been simulated on before: a response the evaluator's cache had dropped).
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

import numpy as np

import gearcore
from gearcore.diagnosis import calibrate, compare, fit, noise, pipeline, propose, result, search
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
        self.repeats: dict[str, int] = {}
        self.wall: dict[str, float] = {}
        self.lock = threading.Lock()
        self.t_enter: list[float] = []
        self.seen: set[tuple] = set()

    def reset(self) -> None:
        self.__init__()

    def count(self, key: tuple | None = None) -> None:
        with self.lock:
            stage = self.stack[-1]
            self.sims[stage] = self.sims.get(stage, 0) + 1
            if key is not None:
                if key in self.seen:
                    self.repeats[stage] = self.repeats.get(stage, 0) + 1
                self.seen.add(key)

    def context(self) -> str:
        """The nearest enclosing fit context (what an LM fit or a score is part of)."""
        for name in reversed(self.stack):
            if name in CONTEXTS:
                return name
        return "other"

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


#: the stages an LM fit, a score or a range scan is attributed to (the nearest enclosing one)
CONTEXTS = ("screening", "candidate fit", "low-band refit", "joint refit", "calibration pair", "line check",
            "holds its own", "speed refinement", "verdict/report", "step")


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

    def counted(self, model, i, key=None):
        prof.count((compare._model_key(model), i, self.recs[i].rpm))
        return one(self, model, i, key)
    compare.Evaluator._one = counted
    _wrap(prof, pipeline, "measure_speeds", "speed measurement")
    _wrap(prof, pipeline, "align_zero", "speed measurement")
    _wrap(prof, noise, "estimate_noise", "noise floor")
    for mod in (search, pipeline):
        if hasattr(mod, "estimate_noise"):
            setattr(mod, "estimate_noise", noise.estimate_noise)
    _wrap(prof, search, "signature", "signature")
    _wrap(prof, search, "forward_step", "step")
    _wrap(prof, search, "propose", "screening")
    _wrap(prof, propose, "_score_starts", "screening: starts")
    _wrap(prof, calibrate, "scan_start", lambda *a, **k: f"{prof.context()}: range scans")
    _wrap(prof, propose, "remaining_lines", "screening: remaining line")
    _wrap(prof, search, "_fits_from_starts", "candidate fit")
    _wrap(prof, search, "low_band_refit", "low-band refit")
    _wrap(prof, search, "refine_speeds", "speed refinement")
    _wrap(prof, search, "backward", "backward elimination")
    _wrap(prof, result.Diagnosis, "build", "verdict/report")
    _wrap(prof, fit.Problem, "score", lambda *a, **k: f"{prof.context()}: scoring")
    _wrap(prof, fit._Fit, "sensitivities", lambda *a, **k: f"{prof.context()}: LM FD Jacobian")
    _wrap(prof, fit._Fit, "iterate", lambda *a, **k: f"{prof.context()}: LM trials")

    def lm_label(problem, fixed, free, *a, **k):
        ctx = prof.context()
        if ctx == "step" or ctx == "other":
            ctx = "joint refit" if len(free) > 1 else "candidate fit"
        return f"{ctx}: LM at the solution"
    _wrap(prof, fit, "levenberg_marquardt", lm_label)
    for mod in (search, calibrate):
        if hasattr(mod, "levenberg_marquardt"):
            setattr(mod, "levenberg_marquardt", fit.levenberg_marquardt)
    _wrap(prof, pipeline, "diagnose", "other")


def _stage_rows(prof: Profile, n: int) -> list[dict]:
    rows = []
    for k in sorted(set(prof.sims) | set(prof.wall), key=lambda k: -prof.sims.get(k, 0)):
        s = prof.sims.get(k, 0)
        rows.append({"stage": k, "simulations": s, "repeats": prof.repeats.get(k, 0), "per_point": s / n,
                     "wall_s": prof.wall.get(k, 0.0)})
    return rows


def _print_rows(rows: list[dict]) -> None:
    print(f"{'stage':44s} {'sims':>6s} {'rep':>5s} {'/point':>7s} {'wall s':>7s}")
    for r in rows:
        if r["simulations"] or r["wall_s"] > 0.05:
            print(f"{r['stage']:44s} {r['simulations']:6d} {r['repeats']:5d} {r['per_point']:7.2f} {r['wall_s']:7.2f}")


def suite_cases(args, prof: Profile) -> None:
    """The suite's cases ``args.suite``, each profiled and judged (one JSON row each)."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import diagnosis_suite as suite
    from support.hidden_effects import draw_case, judge, make_set

    plan = suite.plan(args.cases, args.seed)
    out = open(args.jsonl, "a") if args.jsonl else None
    for k in suite._parse_only(args.suite, len(plan)):
        kind, names = plan[k]
        case = draw_case(args.seed * 1000 + k, names)
        with tempfile.TemporaryDirectory() as tmp:
            path = make_set(case, Path(tmp) / "set")
            prof.reset()
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            d = pipeline.diagnose(path, effects=args.effects, workers=args.workers)
            wall = time.perf_counter() - t0
        doc = json.loads(d.to_json())
        j = judge(case, doc)
        n = d.points
        rows = _stage_rows(prof, n)
        print(f"case {k} ({kind}) {case.describe()}\n  -> {j.found} complete {j.complete}; "
              f"{'ok' if not j.failures else 'FAIL: ' + '; '.join(j.failures)}\n  {d.simulations} simulations "
              f"({d.simulations / n:.1f} per point), {wall:.1f} s, load before {load:.2f}", flush=True)
        _print_rows(rows)
        if out:
            out.write(json.dumps({"k": k, "kind": kind, "case": case.describe(), "found": j.found,
                                  "complete": j.complete, "failures": j.failures, "ok": not j.failures,
                                  "parameter_errors": j.parameter_errors, "causes": doc["causes"],
                                  "points": n, "simulations": d.simulations, "wall_s": wall, "load": load,
                                  "stages": rows}, default=str) + "\n")
            out.flush()


#: the table's stage groups: a profiled stage label's prefix (before the colon) and its part
GROUPS = (("screening: range scans", "screening: calibration range scans"),
          ("screening: starts", "screening: starts"),
          ("candidate fit: LM FD Jacobian", "candidate LM fits: FD Jacobians"),
          ("candidate fit: LM trials", "candidate LM fits: trials (Broyden-updated)"),
          ("candidate fit: LM at the solution", "candidate LM fits: the other training records at the solution"),
          ("step: scoring", "held-out scoring of the candidates"),
          ("low-band refit", "low-band refits"),
          ("calibration pair", "calibration pairs (scans, fits, scores)"),
          ("joint refit", "joint refits"), ("other: LM", "joint refits"),
          ("holds its own", "holds its own (joint held-out scores)"),
          ("line check", "line checks"),
          ("speed refinement", "speed refinement + noise floor again"), ("noise floor", "speed refinement + noise floor again"),
          ("verdict/report", "verdict / report stages"),
          ("other", "nominal (and the rest)"))


def _group(stage: str) -> str:
    for prefix, name in GROUPS:
        if stage.startswith(prefix):
            return name
    return stage


def _paired_rows(paths: dict[str, Path]) -> tuple[dict[int, dict[str, dict]], list[int]]:
    """The rows of --suite --jsonl runs by case and tag, and the cases every run has."""
    rows: dict[int, dict[str, dict]] = {}
    for tag, path in paths.items():
        for line in path.read_text().splitlines():
            if line.strip():
                d = json.loads(line)
                rows.setdefault(d["k"], {})[tag] = d
    return rows, [k for k in rows if len(rows[k]) == len(paths)]


def compare_runs(before: Path, after: Path) -> str:
    """Markdown tables of two --suite --jsonl runs: sims per point per stage group, and per case."""
    rows, ks = _paired_rows({"before": before, "after": after})
    pts = sum(rows[k]["before"]["points"] for k in ks)
    tot = {"before": {}, "after": {}}
    for k in ks:
        for tag in tot:
            for st in rows[k][tag]["stages"]:
                g = _group(st["stage"])
                tot[tag][g] = tot[tag].get(g, 0) + st["simulations"]
    out = [f"| stage | before: sims per point | after: sims per point |", "|---|---|---|"]
    names = []
    for _, g in GROUPS:
        if g not in names:
            names.append(g)
    for g in names + sorted((set(tot["before"]) | set(tot["after"])) - set(names)):
        b, a = tot["before"].get(g, 0), tot["after"].get(g, 0)
        if b or a:
            out.append(f"| {g} | {b / pts:.2f} | {a / pts:.2f} |")
    sb, sa = sum(tot["before"].values()), sum(tot["after"].values())
    out.append(f"| **total** | **{sb / pts:.2f}** | **{sa / pts:.2f}** |")
    med = {tag: float(np.median([rows[k][tag]["simulations"] / rows[k][tag]["points"] for k in ks])) for tag in tot}
    secs = {tag: float(np.median([rows[k][tag]["wall_s"] for k in ks])) for tag in tot}
    out.append(f"| median of the cases (sims per point; seconds) | {med['before']:.1f}; {secs['before']:.0f} s | "
               f"{med['after']:.1f}; {secs['after']:.0f} s |")
    out += ["", "| case | kind | truth (suite) | found before → after | judge before → after | sims per point before → after "
            "| s before → after (load) |", "|---|---|---|---|---|---|---|"]
    for k in sorted(ks):
        b, a = rows[k]["before"], rows[k]["after"]
        verdict = lambda d: "ok" if d["ok"] else "FAIL"
        out.append(f"| {k} | {b['kind']} | {b['case'].split(' [')[0]} | {b['found']} → {a['found']} | "
                   f"{verdict(b)} → {verdict(a)} | {b['simulations'] / b['points']:.1f} → {a['simulations'] / a['points']:.1f} | "
                   f"{b['wall_s']:.0f} ({b['load']:.0f}) → {a['wall_s']:.0f} ({a['load']:.0f}) |")
    return "\n".join(out)


def sensitivity_bound(base: Path, exact: Path) -> str:
    """What forward sensitivities could save at most, from two --suite --jsonl runs of the same cases:
    ``base`` the diagnosis as it is, ``exact`` the same with GC_EXACT_JACOBIAN=1 (an experiment
    kept in git history, not in the tree: a fresh finite-difference Jacobian at every accepted LM
    point, no Broyden update, no reuse). A sensitivity run gives the residuals and their
    exact Jacobian in one simulation, so the exact run's simulations less its FD Jacobians' are what
    an LM fit on sensitivities would need; the CPU of each such run grows with its parameters."""
    rows, ks = _paired_rows({"base": base, "exact": exact})
    fd = lambda d: sum(st["simulations"] for st in d["stages"] if "FD Jacobian" in st["stage"])
    out = ["| case | kind | found (base / exact) | judge (base / exact) | base sims per point (FD Jacobians) | "
           "exact-Jacobian run (FD Jacobians) | on sensitivities, at most | change |", "|---|---|---|---|---|---|---|---|"]
    tot_b = tot_s = 0
    per_b, per_s = [], []
    for k in ks:
        b, e = rows[k]["base"], rows[k]["exact"]
        n = b["points"]
        sens = e["simulations"] - fd(e)
        tot_b, tot_s = tot_b + b["simulations"], tot_s + sens
        per_b.append(b["simulations"] / n)
        per_s.append(sens / n)
        verdict = lambda d: "ok" if d["ok"] else "FAIL"
        out.append(f"| {k} | {b['kind']} | {b['found']} / {e['found']} | {verdict(b)} / {verdict(e)} | "
                   f"{b['simulations'] / n:.1f} ({fd(b) / n:.1f}) | {e['simulations'] / n:.1f} ({fd(e) / n:.1f}) | "
                   f"{sens / n:.1f} | {100 * (sens / b['simulations'] - 1):+.0f} % |")
    pts = sum(rows[k]["base"]["points"] for k in ks)
    out.append(f"| **all** | | | | **{tot_b / pts:.2f}** | | **{tot_s / pts:.2f}** | **{100 * (tot_s / tot_b - 1):+.0f} %** |")
    out.append(f"| median of the cases | | | | {float(np.median(per_b)):.1f} | | {float(np.median(per_s)):.1f} | |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", type=Path)
    ap.add_argument("--effects")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write the stage table as JSON here")
    ap.add_argument("--suite", help="suite case indices instead of one set, e.g. 0,3,12-14")
    ap.add_argument("--cases", type=int, default=64, help="the suite's random cases (with --suite)")
    ap.add_argument("--seed", type=int, default=2026, help="the suite's seed (with --suite)")
    ap.add_argument("--jsonl", type=Path, help="with --suite: append one row per case here")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"),
                    help="print the tables of two --suite --jsonl runs (no diagnosis)")
    ap.add_argument("--sensitivity-bound", nargs=2, type=Path, metavar=("BASE", "EXACT"),
                    help="print what forward sensitivities could save at most (sensitivity_bound; no diagnosis)")
    args = ap.parse_args()
    if args.sensitivity_bound:
        print(sensitivity_bound(*args.sensitivity_bound))
        return
    if args.compare:
        print(compare_runs(*args.compare))
        return
    prof = Profile()
    instrument(prof)
    if args.suite:
        suite_cases(args, prof)
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = args.set or reference_set(Path(tmp) / "set")
        prof.reset()
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        d = pipeline.diagnose(path, effects=args.effects, workers=args.workers)
        wall = time.perf_counter() - t0
    n = d.points
    print(f"{n} points, {d.simulations} simulations ({d.simulations / n:.1f} per point), {wall:.1f} s wall, "
          f"load before {load:.2f}")
    rows = _stage_rows(prof, n)
    _print_rows(rows)
    print(d.explain())
    if args.json:
        args.json.write_text(json.dumps({"points": n, "simulations": d.simulations, "wall_s": wall, "load": load,
                                         "stages": rows, "causes": d.causes}, indent=1, default=str))


if __name__ == "__main__":
    main()
