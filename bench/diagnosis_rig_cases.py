"""The decision rule on data it did not make: the rig cases of another code (and any folder of
sets with a truth.json in their format), judged by their README's rules (gearcore.synth.judge),
with the wall time and simulation count of each diagnosis, as one Markdown table (outside
`make test`).

    .venv/bin/python bench/diagnosis_rig_cases.py --runs DIR --out bench/diagnosis_rig_cases.md

``--runs DIR`` holds one ``<case>.json`` per set, written by ``gearcore diagnose SET --json
DIR/<case>.json`` (and optionally ``DIR/times.txt``, lines "case seconds"); without it the sets are
diagnosed here, one after the other (``--workers`` threads each).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from gearcore.io_atomic import write_text_atomic
from gearcore.synth.judge import judge, load_truth

SETS = Path("/work/rig-cases")
TRUTH = Path(__file__).resolve().parents[2] / "shared" / "rig-cases" / "truth.json"


def run(sets: Path, cases: list[str], runs: Path, workers: int) -> dict[str, float]:
    """Diagnose each case with the CLI; {case: wall seconds}."""
    runs.mkdir(parents=True, exist_ok=True)
    times = {}
    for name in cases:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gearcore", "diagnose", str(sets / name), "--json",
                        str(runs / f"{name}.json"), "--quiet", "--workers", str(workers)], check=False,
                       capture_output=True)
        times[name] = time.perf_counter() - t0
    return times


def table(truth: dict[str, Any], runs: Path, times: dict[str, float]) -> tuple[str, dict[str, Any]]:
    rows, right, in_cat, complete_right, seconds = [], 0, 0, 0, []
    for name, case in truth["cases"].items():
        path = runs / f"{name}.json"
        if not path.exists():
            rows.append(f"| {name} | {case.get('verdict')} | not run | | | | | |")
            continue
        doc = json.loads(path.read_text())
        v = judge(case, doc).as_dict()
        det = doc.get("details") or {}
        named = "+".join(c["effect"] for c in doc.get("causes", [])) or doc.get("verdict")
        ok = bool(v.get("right"))
        right += ok
        if ok:
            in_cat += 1
            complete_right += bool(doc.get("complete"))
        s = times.get(name)
        if s is not None:
            seconds.append(s)
        gain = (doc.get("gain") or {}).get("heldout")
        why = "; ".join(v.get("reasons") or [])
        rows.append(f"| {name} | {case.get('verdict')} | {named} | {'right' if ok else 'wrong'} | "
                    f"{doc.get('complete')} | {gain:.3f} | {'' if s is None else f'{s:.0f}'} | "
                    f"{det.get('simulations')} | {why} |".replace("| None |", "| - |"))
    head = ["| case | truth | named | judged | complete | held-out gain | s | simulations | why |",
            "|---|---|---|---|---|---|---|---|---|"]
    summary = {"right": right, "cases": len(truth["cases"]), "complete_of_right": complete_right,
               "median_s": statistics.median(seconds) if seconds else None}
    text = "\n".join(head + rows) + (
        f"\n\nRight: {right} of {len(truth['cases'])}; complete among the right: {complete_right} of {in_cat}; "
        f"median wall time {summary['median_s'] and round(summary['median_s'])} s.\n")
    return text, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=Path, default=SETS)
    ap.add_argument("--truth", type=Path, default=TRUTH)
    ap.add_argument("--runs", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    truth = load_truth(a.truth)
    if a.runs is None:
        a.runs = Path("/tmp/diagnosis-rig-cases")
        times = run(a.sets, list(truth["cases"]), a.runs, a.workers)
    else:
        times = {}
        tfile = a.runs / "times.txt"
        if tfile.exists():
            for line in tfile.read_text().splitlines():
                name, s = line.split()
                times[name] = float(s)
    text, _ = table(truth, a.runs, times)
    text = ("# The decision rule on another code's rig cases (bench/diagnosis_rig_cases.py)\n\n"
            "Judged by ../shared/rig-cases/README.md's rules (gearcore.synth.judge). Wall seconds as run "
            "(see docs/decision-rule.md for the machine's load).\n\n" + text)
    if a.out:
        write_text_atomic(a.out, text)
    print(text)


if __name__ == "__main__":
    main()
