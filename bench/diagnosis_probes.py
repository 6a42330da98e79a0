"""Out-of-suite probes of `gearcore diagnose`: fixed pairs of causes the suite's draws do not make
(two causes on one line, a calibration beside a harmonic), each through a rig sensor chain drawn
from its seed as the suite draws it (speed error and drift, coloured noise, late starts, encoder
quantisation), on the suite's 18 points (9 speeds 400-2800 rpm x 500 and 5000 N m, 2 revolutions).
Each is diagnosed with the whole catalogue, without the truth, and judged as the suite judges.

    .venv/bin/python bench/diagnosis_probes.py                       # every probe, its default seed
    .venv/bin/python bench/diagnosis_probes.py --only exp_runout --seeds 7,8,9,11
    .venv/bin/python bench/diagnosis_probes.py --jsonl probes.jsonl --out probes.md
    .venv/bin/python bench/diagnosis_probes.py --only exp_runout --seeds 9 --scan contact_exponent

``--scan NAME`` prints calibration NAME's chi2 over its
scan grid and at the truth's value on the records the first step screens on, and diagnoses nothing.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import gearcore
from gearcore.io_atomic import write_text_atomic
from gearcore.synth import Cause

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.hidden_effects import Case, draw_sensor, judge, make_set  # noqa: E402

#: name -> (causes, default seeds, what the probe asks)
PROBES: dict[str, tuple[tuple[Cause, ...], tuple[int, ...], str]] = {
    "exp_runout": ((Cause("contact_exponent", {"n": 1.3}),
                    Cause("runout", {"order": 1, "amplitude": 3e-5, "phase": 0.7}, {"effects.runout.shaft": "gear"})),
                   (7, 8, 9, 11), "a calibration beside a once-per-rev line that an encoder error makes alike"),
    "ripple2_enc2": ((Cause("torque_ripple", {"order": 2.0, "amplitude": 0.03, "phase": 0.4}),
                      Cause("encoder_eccentricity", {"order": 2, "amplitude": 1e-5, "phase": -1.0, "shaft": "pinion"})),
                     (3,), "two causes on one line: a ripple (grows with the load) and an encoder error (does not)"),
    "ripple1_runout1": ((Cause("torque_ripple", {"order": 1.0, "amplitude": 0.04, "phase": -0.8}),
                         Cause("runout", {"order": 1, "amplitude": 2e-5, "phase": 1.9}, {"effects.runout.shaft": "gear"})),
                        (3,), "two causes on one line: a ripple and a static-TE runout"),
    "fault_runout": ((Cause("tooth_fault", {"tooth": 12, "depth": 0.2, "width": 1.5, "offset": 0.1},
                            {"effects.tooth_fault.window": "asymmetric", "effects.tooth_fault.peak_fraction": 0.25}),
                      Cause("runout", {"order": 2, "amplitude": 2e-5, "phase": 1.2})),
                     (3,), "an asymmetric fault window beside a runout"),
    "damp_exp": ((Cause("damping", {"xi": 0.04}), Cause("contact_exponent", {"n": 1.75})),
                 (3,), "two calibrations at once"),
    "stiff_enc": ((Cause("mesh_stiffness", {"scale": 0.9}),
                   Cause("encoder_eccentricity", {"order": 1, "amplitude": 4e-5, "phase": 2.0, "shaft": "gear"})),
                  (3,), "a calibration beside the gear encoder's error"),
    "encgear3_rectfault": ((Cause("encoder_eccentricity", {"order": 3, "amplitude": 8e-6, "phase": 0.3, "shaft": "gear"}),
                            Cause("tooth_fault", {"tooth": 40, "depth": 0.1, "width": 1.0, "offset": 0.0},
                                  {"effects.tooth_fault.window": "rectangular",
                                   "effects.tooth_fault.width_mesh_periods": 1.0})),
                           (3,), "a rectangular fault window (not the fit's form) beside a gear encoder error"),
}


def run_probe(name: str, seed: int, tmp: Path) -> dict[str, Any]:
    from gearcore.diagnosis import diagnose

    causes = PROBES[name][0]
    case = Case(seed=seed, causes=causes, sensor=draw_sensor(np.random.default_rng(seed)))
    t0 = time.perf_counter()
    path = make_set(case, tmp / f"{name}_{seed}")
    doc = json.loads(diagnose(path).to_json())
    j = judge(case, doc)
    return {"probe": name, "seed": seed, "case": case.describe(), "found": j.found, "ok": not j.failures,
            "failures": j.failures, "complete": doc["complete"],
            "causes": [{"effect": c["effect"], "parameters": c["parameters"]} for c in doc["causes"]],
            "indistinguishable": doc["indistinguishable"],
            "warnings": [w for w in doc["warnings"] if "after the marker" not in w],
            "parameter_errors": j.parameter_errors, "simulations": doc["details"]["simulations"],
            "points": doc["details"]["points"], "s": time.perf_counter() - t0}


def scan(name: str, seed: int, effect: str, tmp: Path) -> None:
    """The chi2 of calibration ``effect`` over its scan grid (and at the truth's value) on the first
    step's screening records of probe ``name``."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
    from diagnosis_cases import diagnosis_problem
    from gearcore.diagnosis import calibrate, propose
    from gearcore.diagnosis.fit import Cause as FitCause
    from gearcore.diagnosis.registry import choose_names, spec

    causes = PROBES[name][0]
    case = Case(seed=seed, causes=causes, sensor=draw_sensor(np.random.default_rng(seed)))
    problem = diagnosis_problem(make_set(case, tmp / f"{name}_{seed}"))
    screen = propose.Screen()
    prop = propose.propose(problem, [], [spec(n) for n in choose_names(None)], propose.signature(problem, []), screen)
    s = spec(effect)
    q = s.parameters[0]
    blocks = [b for b in problem.train_blocks if b.rec in screen.subset]
    values = list(calibrate.grid(s)) + [float(c.params[q.name]) for c in causes if c.effect == effect]
    chis = calibrate.chi2_of(problem, [[FitCause(s, {q.name: float(v)})] for v in values], screen.subset, blocks)
    recs = ", ".join(f"{problem.recs[i].rpm:.0f} rpm / {problem.recs[i].torque:.0f} N m" for i in screen.subset)
    print(f"{effect} on the screening records of {name} seed {seed} ({recs}); nominal chi2 {prop.chi2_before:.4g}")
    for v, c in zip(values, chis):
        print(f"  {q.name} {v:.4f}  chi2 {c:.4g}")
    start = calibrate.scan_start(problem, [], s, screen.subset, blocks)
    if start is not None:
        print(f"  scan_start: {q.name} {start[1].params[q.name]:.5g}, chi2 {start[0]:.4g}")


def _fmt_causes(causes: list[dict[str, Any]]) -> str:
    return " + ".join(f"{c['effect']}(" + ", ".join(f"{k}={v:.5g}" if isinstance(v, float) else f"{k}={v}"
                                                   for k, v in c["parameters"].items()) + ")" for c in causes) or "none"


def summary(rows: list[dict[str, Any]]) -> str:
    lines = ["# Out-of-suite probes of gearcore diagnose", "",
             f"{len(rows)} probes run, {sum(r['ok'] for r in rows)} pass every criterion of the suite's judge "
             f"(tests/support/hidden_effects.py), {sum(bool(r['complete']) for r in rows)} say `complete`. Machine: "
             f"{platform.machine()}, Python {platform.python_version()}, gearcore {gearcore.__version__}. Command: "
             "`bench/diagnosis_probes.py` (bench/diagnosis_probes.py holds the truths).", "",
             "| probe | seed | truth [rig] | found | complete | simulations | failures |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['probe']} | {r['seed']} | {r['case']} | {_fmt_causes(r['causes'])} | {r['complete']} | "
                     f"{r['simulations']} | {'; '.join(r['failures'])} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="comma-separated probe names (default: all)")
    ap.add_argument("--seeds", help="comma-separated seeds (default: each probe's own)")
    ap.add_argument("--jsonl", help="write one row per probe here")
    ap.add_argument("--out", help="write the table (markdown) here")
    ap.add_argument("--scan", metavar="CALIBRATION", help="print this calibration's scan on the screening records")
    a = ap.parse_args(argv)
    names = a.only.split(",") if a.only else list(PROBES)
    bad = [n for n in names if n not in PROBES]
    if bad:
        ap.error(f"--only: unknown probe(s) {', '.join(bad)}; expected some of {', '.join(PROBES)}")
    rows = []
    if a.scan:
        with tempfile.TemporaryDirectory() as tmp:
            for n in names:
                for seed in ([int(x) for x in a.seeds.split(",")] if a.seeds else list(PROBES[n][1])):
                    scan(n, seed, a.scan, Path(tmp))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        for n in names:
            seeds = [int(s) for s in a.seeds.split(",")] if a.seeds else list(PROBES[n][1])
            for seed in seeds:
                r = run_probe(n, seed, Path(tmp))
                rows.append(r)
                print(f"{'ok  ' if r['ok'] else 'FAIL'} {n} seed {seed}: {_fmt_causes(r['causes'])} "
                      f"(complete {r['complete']}, {r['simulations']} sims, {r['s']:.0f} s) {'; '.join(r['failures'])}",
                      flush=True)
    if a.jsonl:
        write_text_atomic(Path(a.jsonl), "".join(json.dumps(r) + "\n" for r in rows))
    if a.out:
        write_text_atomic(Path(a.out), summary(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
