"""Randomized hidden-cause suite of `gearcore diagnose` (>= 60 cases; outside `make test`).

Each case draws its causes — none, one catalogue effect, two at once, or one outside the catalogue
(alone or with a catalogue effect) — and a rig's sensor chain from physical ranges
(tests/support/hidden_effects.py), synthesizes a rig set (9 speeds 400-2800 rpm, 500 and 5000 N m,
2 revolutions, 25.6 kHz, white noise 2e-7 rad plus coloured noise, speed error and drift, late
starts, encoder quantisation), diagnoses it without the truth, and judges the result. With
``--hard`` the fixed hard cases of issue 11 (tests/support/hard_cases.py) run first.

Prints the seed, and writes the confusion matrix (true cause set vs found), the accuracy per kind
of case, parameter errors and seconds per case:

    .venv/bin/python bench/diagnosis_suite.py --cases 64 --seed 2026 --out bench/diagnosis_results.md
    .venv/bin/python bench/diagnosis_suite.py --hard --cases 0          # only the hard cases
    .venv/bin/python bench/diagnosis_suite.py --only 0-9 --quick        # part of the suite, small sets
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from dataclasses import asdict
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

import gearcore
from gearcore.synth import HISTORIES
from gearcore.io_atomic import write_text_atomic

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.hard_cases import HARD_CASES  # noqa: E402
from support.hidden_effects import (CATALOGUE_DRAWN, OUTSIDE_DRAWN, Case, as_v2, draw_case, judge,  # noqa: E402
                                    make_set, quick)


def plan(n: int, seed: int) -> list[tuple[str, tuple[str, ...]]]:
    """(kind, cause names) of ``n`` cases: at least 15 with two causes, 5 with a cause outside the
    catalogue and 4 null cases once n >= 60; the rest one catalogue effect each, every effect
    equally often; shuffled by ``seed``."""
    rng = np.random.default_rng(seed)
    n_two = min(n, max(15 if n >= 60 else 0, round(0.3 * n)))
    n_out = min(n - n_two, max(5 if n >= 60 else 0, round(0.12 * n)))
    n_null = min(n - n_two - n_out, max(4 if n >= 60 else 0, round(0.12 * n)))
    n_one = n - n_two - n_out - n_null
    out: list[tuple[str, tuple[str, ...]]] = [("null", ())] * n_null
    out += [("one", (CATALOGUE_DRAWN[i % len(CATALOGUE_DRAWN)],)) for i in range(n_one)]
    fixed_pairs = [("torque_ripple", "shaft_compliance"), ("tooth_fault", "mesh_stiffness"),
                   ("runout", "torque_ripple"), ("runout", "encoder_eccentricity")]
    for i in range(n_two):
        pair = fixed_pairs[i] if i < len(fixed_pairs) else tuple(rng.choice(CATALOGUE_DRAWN, 2, replace=False))
        out.append(("two", tuple(str(e) for e in pair)))
    for i in range(n_out):
        outside = OUTSIDE_DRAWN[i % len(OUTSIDE_DRAWN)]
        with_one = (str(rng.choice(CATALOGUE_DRAWN)),) if i % 2 else ()
        out.append(("outside", (outside,) + with_one))
    order = rng.permutation(len(out))
    return [out[i] for i in order]


DIAGNOSIS_MODULE: str | None = None  # --diagnosis: a module with diagnose(path), instead of this branch's


def run_diagnosis(path: Path) -> dict[str, Any]:
    """The diagnosis on this branch (or ``--diagnosis``'s), as a version-2 JSON dict (version 1 read
    through ``as_v2``)."""
    if DIAGNOSIS_MODULE:
        import importlib

        return as_v2(_as_dict(importlib.import_module(DIAGNOSIS_MODULE).diagnose(path)))
    from gearcore.diagnosis import diagnose

    return as_v2(_as_dict(diagnose(path)))


def _as_dict(result: Any) -> dict[str, Any]:
    return json.loads(result.to_json()) if hasattr(result, "to_json") else result


def _parse_only(text: str | None, n: int) -> list[int]:
    if not text:
        return list(range(n))
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return [i for i in out if 0 <= i < n]


def run_case(i: int, kind: str, case: Case, tmp: Path) -> dict[str, Any]:
    t0 = time.perf_counter()
    path = make_set(case, tmp / f"case{i}")
    t1 = time.perf_counter()
    try:
        doc = run_diagnosis(path)
        j = judge(case, doc)
        found, failures, perr, complete = j.found, j.failures, j.parameter_errors, j.complete
        causes = [{"effect": c["effect"], "parameters": c.get("parameters")} for c in doc["causes"]]
        # (each refused line's share left: what a change of select.LINE_LEFT_MAX could act on)
        refused = [{"effect": c["effect"], "line_left": c.get("line_left"), "mesh_harmonic": c.get("mesh_harmonic")}
                   for c in (doc.get("details") or {}).get("cannot_belong", [])]
        extra = {"indistinguishable": doc.get("indistinguishable"), "warnings": doc.get("warnings"),
                 "cannot_belong": refused}
        sims = (doc.get("details") or {}).get("simulations", doc.get("simulations"))
    except Exception as e:  # a crash is a failure of the case, reported, not hidden
        found, failures, perr, complete, causes, sims = "error", [f"{type(e).__name__}: {e}"], {}, None, [], None
        extra = {}
    t2 = time.perf_counter()
    truth_causes = [{"effect": c.effect, "parameters": dict(c.params), "keys": dict(c.keys)} for c in case.causes]
    return {"i": i, "kind": kind, "case": case.describe(), "truth": case.truth_label(), "truth_causes": truth_causes,
            "sensor": asdict(case.sensor), "found": found,
            "set_ok": not any(("not found" in f or "named" in f or "null case" in f or f.startswith("complete"))
                              for f in failures) and found != "error",
            "complete": complete, "causes": causes, "ok": not failures, "failures": failures,
            "parameter_errors": perr, "contact": sorted(set(case.contact_classes)), "simulations": sims,
            "points": len(case.speeds_rpm) * len(case.torques_Nm), "synth_s": t1 - t0, "diagnose_s": t2 - t1, **extra}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=64, help="random cases (default 64)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--hard", action="store_true", help="run the hard cases of issue 11 first")
    ap.add_argument("--only", default=None, help="run only these case indices, e.g. 0-9,20")
    ap.add_argument("--hysteretic-shaft", action="store_true",
                    help="drawn shaft modes damped by a loss factor (per-record viscous equivalent), not viscously")
    ap.add_argument("--forms", action="store_true",
                    help="every drawn catalogue cause in a form the fitted one does not have (hidden_effects._other_form: "
                         "fault windows not sin^2, runout and encoder errors with a second harmonic, ripple amplitude and "
                         "mesh damping following the speed, stiffness steps as ramps, hysteretic shafts; the same draws otherwise)")
    ap.add_argument("--history", default="rest", choices=HISTORIES,
                    help="how the rig reaches each point: from rest (default), or running up / down through the "
                         "speeds at each torque (synth's history; the same draws otherwise)")
    ap.add_argument("--quick", action="store_true", help="small sets (3 speeds at 5000 N m) instead of 18 points")
    ap.add_argument("--diagnosis", default=None, help="module whose diagnose(path) to run (default: this branch's)")
    ap.add_argument("--out", default="bench/diagnosis_results.md")
    ap.add_argument("--jsonl", default="bench/diagnosis_results.jsonl")
    ap.add_argument("--summarize", action="store_true", help="only rebuild --out from the rows in --jsonl")
    ap.add_argument("--append", action="store_true", help="append to --jsonl (a run continued) instead of starting it")
    args = ap.parse_args(argv)
    global DIAGNOSIS_MODULE
    DIAGNOSIS_MODULE = args.diagnosis
    print(f"diagnosis suite: seed {args.seed}, {args.cases} random cases{', hard cases first' if args.hard else ''}",
          flush=True)
    if args.summarize:
        rows = [json.loads(line) for line in Path(args.jsonl).read_text().splitlines() if line.strip()]
        report = summarize(rows, sum(r["synth_s"] + r["diagnose_s"] for r in rows), args)
        write_text_atomic(Path(args.out), report)
        print(report)
        return 0
    cases: list[tuple[str, Case]] = [("hard", f()) for f in HARD_CASES.values()] if args.hard else []
    for i, (kind, names) in enumerate(plan(args.cases, args.seed)):
        c = draw_case(args.seed * 1000 + i, names, hysteretic_shaft=args.hysteretic_shaft, forms=args.forms)
        c.history = args.history
        cases.append((kind, quick(c) if args.quick else c))
    selected = _parse_only(args.only, len(cases))
    if not args.append:
        Path(args.jsonl).write_text("")  # rows are appended as cases finish: an interrupted run keeps them
    rows = []
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for n, i in enumerate(selected):
            kind, case = cases[i]
            row = run_case(i, kind, case, Path(tmp))
            rows.append(row)
            with open(args.jsonl, "a") as f:
                f.write(json.dumps(row, default=float) + "\n")
            print(f"[{n + 1}/{len(selected)}] {'ok  ' if row['ok'] else 'FAIL'} {row['case']} -> {row['found']} "
                  f"(complete {row['complete']}, {row['diagnose_s']:.0f} s) {'; '.join(row['failures'])}", flush=True)
    if args.append:  # the report covers every row of the run
        rows = [json.loads(line) for line in Path(args.jsonl).read_text().splitlines() if line.strip()]
    report = summarize(rows, time.perf_counter() - t_all, args)
    write_text_atomic(Path(args.out), report)
    print(report)
    return 0


def _confusion(rows: list[dict[str, Any]]) -> list[str]:
    truths = sorted({r["truth"] for r in rows})
    founds = sorted({r["found"] for r in rows})
    conf = Counter((r["truth"], r["found"]) for r in rows)
    lines = ["| truth \\ found | " + " | ".join(founds) + " |", "|---" * (len(founds) + 1) + "|"]
    for t in truths:
        lines.append(f"| {t} | " + " | ".join(str(conf.get((t, f), "")) for f in founds) + " |")
    return lines


def _complete_line(rows: list[dict[str, Any]]) -> str:
    """The issue's count of `complete`: among the cases whose truth is all catalogue effects (null
    cases included) and whose set of causes was found right, how many were called complete."""
    from gearcore.diagnosis.registry import catalogue
    names = set(catalogue())
    inside = [r for r in rows if r["set_ok"] and all(c["effect"] in names for c in r["truth_causes"])]
    done = sum(bool(r["complete"]) for r in inside)
    share = f" ({100 * done / len(inside):.0f} %)" if inside else ""
    return (f"`complete` where the truth is all in the catalogue and the set of causes was found right: "
            f"{done} of {len(inside)}{share}.")


def summarize(rows: list[dict[str, Any]], wall: float, args: argparse.Namespace) -> str:
    per = defaultdict(lambda: [0, 0, 0])
    for r in rows:
        per[r["kind"]][0] += r["ok"]
        per[r["kind"]][1] += r["set_ok"]
        per[r["kind"]][2] += 1
    perr = defaultdict(list)
    for r in rows:
        for k, v in r["parameter_errors"].items():
            if v is not None:
                perr[k].append(v)
    secs = [r["diagnose_s"] for r in rows] or [0.0]
    outside = [r for r in rows if "outside:" in r["truth"]]
    named_on_null = sum(bool(r["causes"]) for r in rows if r["truth"] == "none")
    lines = [
        "# Hidden-cause suite of gearcore diagnose", "",
        f"Seed {args.seed}; {len(rows)} cases run ({'small sets' if args.quick else 'full sets'}"
        f"{'; shaft modes damped hysteretically' if getattr(args, 'hysteretic_shaft', False) else ''}"
        f"{'; every catalogue cause in another form than the fitted one' if getattr(args, 'forms', False) else ''}"
        f"{'; the rig ' + args.history.replace('-', 's ') + ' through the speeds' if getattr(args, 'history', 'rest') != 'rest' else ''}); "
        f"{sum(r['ok'] for r in rows)} pass every criterion, {sum(r['set_ok'] for r in rows)} have the right set of "
        f"causes. Criteria (tests/support/hidden_effects.py `judge`): the set of causes; tooth and orders exact, "
        f"frequencies 1 %, scale, xi, n 5 %, amplitudes 10 %, phases and the rest as the registry's tolerances; a "
        f"fault's loss area 10 % and centroid 0.1 mesh period; `complete` false when a visible cause is outside the "
        f"catalogue; nothing named on a null case. Machine: {platform.machine()}, Python {sys.version.split()[0]}, "
        f"gearcore {gearcore.__version__}, diagnosis {getattr(args, 'diagnosis', None) or 'of this branch'}. "
        f"Wall time {wall:.0f} s.", "",
        "## Per kind of case", "", "| kind | all criteria | right set of causes | cases |", "|---|---|---|---|"]
    for k in ("hard", "null", "one", "two", "outside"):
        if per[k][2]:
            lines.append(f"| {k} | {per[k][0]} | {per[k][1]} | {per[k][2]} |")
    lines += ["", "## Confusion matrix (rows: true cause set, columns: causes found)", ""] + _confusion(rows)
    lines += ["", f"Null cases with a cause named: {named_on_null} of {sum(r['truth'] == 'none' for r in rows)}. "
                  f"Cases with a cause outside the catalogue called complete: "
                  f"{sum(any(f.startswith('complete = true') for f in r['failures']) for r in outside)} of "
                  f"{len(outside)} (a plain half-backlash change is exempt: it is the catalogue's backlash, mesh "
                  f"stiffness and damping together). {_complete_line(rows)}", "",
              "## Parameter errors", "", "| parameter | median | max | n |", "|---|---|---|---|"]
    for k, v in sorted(perr.items()):
        lines.append(f"| {k} | {np.median(v):.2e} | {np.max(v):.2e} | {len(v)} |")
    lines += ["", f"Seconds per diagnosis: median {np.median(secs):.1f}, max {np.max(secs):.1f}.", "",
              "## Cases", "", "| # | kind | case | found | complete | s | failures |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['i']} | {r['kind']} | {r['case']} | {r['found']} | {r['complete']} | {r['diagnose_s']:.0f} | "
                     f"{'; '.join(r['failures'])} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
