"""Randomized hidden-effect suite of `gearcore diagnose` (>= 40 cases).

Each case draws an effect of the catalogue (or none) and its parameters from the acceptance
ranges (tests/support/hidden_effects.py), synthesizes a rig set (9 speeds 400-2800 rpm, 500 and 5000 N m,
noise 2e-7 rad, 25.6 kHz, 2 revolutions), diagnoses it without the truth, and judges the result.
Prints and writes: accuracy per effect, the confusion matrix, false discoveries on null cases,
parameter errors and seconds per case.

    .venv/bin/python bench/diagnosis_suite.py --cases 40 --seed 2026 --out bench/diagnosis_results.md
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

import gearcore
from gearcore.diagnosis.diagnose import diagnose, public
from gearcore.io_atomic import write_text_atomic

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.hidden_effects import EFFECTS_AND_NONE, draw_case, judge, make_set  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out", default="bench/diagnosis_results.md")
    ap.add_argument("--jsonl", default="bench/diagnosis_results.jsonl")
    ap.add_argument("--summarize", action="store_true", help="only rebuild --out from the rows in --jsonl")
    args = ap.parse_args(argv)
    if args.summarize:
        rows = [json.loads(line) for line in Path(args.jsonl).read_text().splitlines() if line.strip()]
        report = summarize(rows, sum(r["synth_s"] + r["diagnose_s"] for r in rows), args)
        write_text_atomic(Path(args.out), report)
        print(report)
        return 0
    Path(args.jsonl).write_text("")  # rows are appended as cases finish: an interrupted run keeps them
    # every effect and the null case appear equally often, in a random order
    rng = np.random.default_rng(args.seed)
    effects = [EFFECTS_AND_NONE[i % len(EFFECTS_AND_NONE)] for i in range(args.cases)]
    rng.shuffle(effects)
    rows = []
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, eff in enumerate(effects):
            case = draw_case(args.seed * 1000 + i, eff)
            t0 = time.perf_counter()
            path = make_set(case, Path(tmp) / f"case{i}")
            t1 = time.perf_counter()
            try:
                doc = diagnose(path)
                j = judge(case, doc)
                verdict, failures, perr = doc["verdict"], j.failures, j.parameter_errors
                gain = doc["gain"]["heldout"]
                params = public(doc)["parameters"]
            except Exception as e:  # a crash is a failure of the case, reported, not hidden
                verdict, failures, perr, gain, params = "error", [f"{type(e).__name__}: {e}"], {}, float("nan"), {}
            t2 = time.perf_counter()
            row = {"i": i, "case": case.describe(), "effect": case.effect, "truth": case.params, "verdict": verdict,
                   "parameters": params, "heldout_gain": gain, "ok": not failures, "failures": failures,
                   "parameter_errors": perr, "synth_s": t1 - t0, "diagnose_s": t2 - t1}
            rows.append(row)
            with open(args.jsonl, "a") as f:
                f.write(json.dumps(row, default=float) + "\n")
            print(f"[{i + 1}/{len(effects)}] {'ok  ' if row['ok'] else 'FAIL'} {case.describe()} -> {verdict} "
                  f"gain {gain:.3f} ({t2 - t1:.0f} s) {'; '.join(failures)}", flush=True)
    wall = time.perf_counter() - t_all
    report = summarize(rows, wall, args)
    write_text_atomic(Path(args.out), report)
    print(report)
    return 0


def summarize(rows, wall, args) -> str:
    labels = list(EFFECTS_AND_NONE) + ["unexplained", "error"]
    conf = Counter((r["effect"], r["verdict"]) for r in rows)
    per = defaultdict(lambda: [0, 0])
    for r in rows:
        per[r["effect"]][0] += r["ok"]
        per[r["effect"]][1] += 1
    nulls = [r for r in rows if r["effect"] == "none"]
    false_disc = sum(r["verdict"] not in ("none",) for r in nulls)
    false_named = sum(r["verdict"] not in ("none", "unexplained") for r in rows if r["effect"] == "none")
    perr = defaultdict(list)
    for r in rows:
        for k, v in r["parameter_errors"].items():
            perr[(r["effect"], k)].append(v)
    secs = [r["diagnose_s"] for r in rows]
    lines = [
        "# Hidden-effect suite of gearcore diagnose", "",
        f"{len(rows)} cases{'' if len(rows) >= args.cases else f' (of {args.cases} requested: the run was stopped)'}, "
        f"seed {args.seed}; {sum(r['ok'] for r in rows)} pass all criteria "
        f"(verdict; tooth and runout order exact; frequencies and orders within 1 %; scale, xi, n within 5 %; "
        f"held-out gain >= 0.8). Machine: {platform.machine()}, {platform.processor() or 'cpu'}, "
        f"Python {sys.version.split()[0]}, gearcore {gearcore.__version__}. Wall time {wall:.0f} s.", "",
        "## Accuracy per effect", "", "| effect | passed | cases |", "|---|---|---|",
    ]
    for e in EFFECTS_AND_NONE:
        if per[e][1]:
            lines.append(f"| {e} | {per[e][0]} | {per[e][1]} |")
    lines += ["", "## Confusion matrix (rows: truth, columns: verdict)", "",
              "| truth \\ verdict | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for e in EFFECTS_AND_NONE:
        lines.append(f"| {e} | " + " | ".join(str(conf.get((e, v), 0)) for v in labels) + " |")
    lines += ["", f"False discoveries on null cases: {false_named} named an effect, {false_disc - false_named} "
                  f"said unexplained, of {len(nulls)} null cases.", "",
              "## Parameter errors (relative)", "", "| effect | parameter | median | max | n |", "|---|---|---|---|---|"]
    for (e, k), v in sorted(perr.items()):
        lines.append(f"| {e} | {k} | {np.median(v):.2e} | {np.max(v):.2e} | {len(v)} |")
    lines += ["", f"Seconds per diagnosis: median {np.median(secs):.1f}, max {np.max(secs):.1f} "
                  f"(18-point sets, 2 cores).", "", "## Cases", "", "| # | case | verdict | held-out gain | s | failures |",
              "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['i']} | {r['case']} | {r['verdict']} | {r['heldout_gain']:.3f} | {r['diagnose_s']:.0f} | "
                     f"{'; '.join(r['failures'])} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
