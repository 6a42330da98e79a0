"""`gearcore diagnose` on validation sets with a truth.json, judged (gearcore.synth.judge); and on the
real two-encoder record (outside `make test`).

Runs the CLI on every set of a folder (``--sets``; default: the rig cases of another code,
../shared/rig-cases/rig-cases.tar.xz unpacked in a temporary folder for the run), judges each diagnosis against the folder's
truth.json by the rig-cases README's rules, records the wall time and the simulation count per
case, and writes one result file (``--out``: .md table and .jsonl rows):

    .venv/bin/python bench/validation_rig_cases.py                       # the 12 rig cases
    .venv/bin/python bench/validation_rig_cases.py --cases p1,p5 --jobs 2
    .venv/bin/python bench/validation_rig_cases.py --sets /work/holdout-sets \\
        --truth /work/holdout-sets/truth.json --out bench/validation_holdout_results
    .venv/bin/python bench/validation_rig_cases.py --real               # the real record only

``--real`` diagnoses ../shared/real/tobias-degli twice: as the user wrote it (counts_per_rev 4000 /
4000: the ratio problem must be named) and with consistent counts (3883.08 / 4000 written into a
temporary copy outside the repository, and the counts the ratio check proposes: a gear once-per-rev named, at gear order 1 / pinion order
z1/z2, held-out gain >= 0.3, complete false), and writes bench/validation_real_record.md/.jsonl.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from gearcore.io_atomic import write_text_atomic
from gearcore.model import load_model
from gearcore.synth.judge import Nominal, judge, load_truth

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "real" / "tobias-degli"
CONSISTENT_COUNTS = (3883.08, 4000.0)


def machine() -> dict[str, Any]:
    """Where and when the figures were taken."""
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = None
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "load_1min": load,
            "python": platform.python_version(), "commit": commit,
            "date_utc": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def diagnose(set_dir: Path, out_json: Path, workers: int | None) -> tuple[dict[str, Any] | None, str, float]:
    """Run ``gearcore diagnose`` as a user would; (JSON or None, its stdout+stderr, wall s)."""
    cmd = [sys.executable, "-m", "gearcore", "diagnose", str(set_dir), "--json", str(out_json), "--quiet"]
    if workers:
        cmd += ["--workers", str(workers)]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    text = (run.stdout + run.stderr).strip()
    if run.returncode != 0 or not out_json.exists():
        return None, f"exit {run.returncode}: {text[-2000:]}", wall
    return json.loads(out_json.read_text()), text, wall


def nominal_of(set_dir: Path) -> Nominal:
    """The tolerances' nominal numbers from the set's own nominal model (its manifest's ``model``)."""
    manifest = tomllib.loads((set_dir / "measurement.toml").read_text())
    name = str(manifest.get("model", "chen2014"))
    path = set_dir / name
    return Nominal.of_model(load_model(str(path) if path.exists() else name))


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v)


def causes_text(named: list[dict[str, Any]]) -> str:
    keep = ("tooth", "shaft", "order", "frequency_hz", "scale", "xi", "n", "depth", "width", "amplitude")
    parts = []
    for c in named:
        p = ", ".join(f"{k} {_fmt(c['parameters'][k])}" for k in keep if k in c["parameters"])
        parts.append(f"{c['effect']}({p})")
    return " + ".join(parts) or "—"


def truth_text(case: dict[str, Any]) -> str:
    exp = case.get("expected") or {}
    listed = exp.get("causes") or ({case["verdict"]: {k: v for k, v in exp.items()
                                                      if k not in ("optional", "outside", "may_appear_as", "complete")}}
                                   if case.get("verdict") not in (None, "none") and "+" not in case["verdict"]
                                   and not str(case.get("verdict")).startswith("outside") else {})
    parts = [f"{k}({', '.join(f'{p} {_fmt(v)}' for p, v in ps.items())})" for k, ps in listed.items()]
    parts += [f"outside:{o}" for o in exp.get("outside") or []]
    return " + ".join(parts) or "none"


def run_case(name: str, case: dict[str, Any], sets: Path, work: Path, workers: int | None) -> dict[str, Any]:
    set_dir = sets / name
    doc, text, wall = diagnose(set_dir, work / f"{name}.json", workers)
    row: dict[str, Any] = {"case": name, "truth": truth_text(case), "truth_case": case, "seconds": round(wall, 1)}
    if doc is None:
        row.update(right=False, reasons=[f"diagnose failed: {text}"], named=[], complete=None, complete_expected=None,
                   complete_right=None, gain_heldout=None, simulations=None, verdict=None)
        return row
    v = judge(case, doc, nominal_of(set_dir))
    details = doc.get("details") or {}
    row.update(v.as_dict())
    row.update(verdict=doc.get("verdict"), simulations=details.get("simulations"),
               diagnosis_wall_s=details.get("wall_s"), noise_floor_rad=(doc.get("residual") or {}).get("noise_floor"),
               warnings=doc.get("warnings") or [])
    return row


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    nulls = [r for r in rows if r["truth"] == "none"]
    comp = [r for r in rows if r.get("complete_expected") is True]
    out_cat = [r for r in rows if r.get("complete_expected") is False]
    secs = [r["seconds"] for r in rows]
    return {"cases": len(rows), "right": sum(r["right"] for r in rows),
            "nulls_none": f"{sum(r['right'] for r in nulls)}/{len(nulls)}",
            "complete_where_expected": f"{sum(bool(r['complete']) for r in comp)}/{len(comp)}",
            "outside_called_complete": f"{sum(bool(r['complete']) for r in out_cat)}/{len(out_cat)}",
            "median_s": round(statistics.median(secs), 1) if secs else None,
            "median_simulations": statistics.median([r["simulations"] for r in rows if r.get("simulations")] or [0])}


def write_results(out: Path, title: str, rows: list[dict[str, Any]], meta: dict[str, Any], command: str) -> None:
    s = summary(rows)
    lines = [f"# {title}", "",
             f"`{command}` — {meta['date_utc']}, {meta['host']} ({meta['cpu']}, {meta['cores']} cores, "
             f"1-min load {meta['load_1min']:.1f} at the start, {meta.get('load_1min_end', float('nan')):.1f} at the end: "
             f"the machine is shared, the seconds are not a quiet machine's), commit {meta['commit']}.",
             "", "Judged by `gearcore.synth.judge` (the rig-cases README's rules; docs/validation-sets.md).", "",
             f"**{s['right']} / {s['cases']} right**; null sets `none`: {s['nulls_none']}; `complete` where expected "
             f"(truth all in the catalogue, found right): {s['complete_where_expected']}; outside the catalogue "
             f"called complete: {s['outside_called_complete']}; median {s['median_s']} s and "
             f"{s['median_simulations']} simulations a case.", "",
             "| case | truth | named | held-out gain | complete (expected) | right | why | s | simulations |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        gain = "—" if r.get("gain_heldout") is None else f"{r['gain_heldout']:.3f}"
        exp = {True: "yes", False: "no", None: "—"}[r.get("complete_expected")]
        comp = {True: "yes", False: "no", None: "—"}[r.get("complete")]
        why = "; ".join(r.get("reasons") or []) or "—"
        named = causes_text(r.get("named") or []) if r.get("named") else (r.get("verdict") or "—")
        lines.append(f"| {r['case']} | {r['truth']} | {named} | {gain} | {comp} ({exp}) | "
                     f"{'right' if r['right'] else 'wrong'} | {why.replace('|', '/')} | {r['seconds']:.1f} | "
                     f"{r.get('simulations') if r.get('simulations') is not None else '—'} |")
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")
    jsonl = [json.dumps({"machine": meta, **r}, allow_nan=False) for r in rows]   # a kept row keeps its own machine
    write_text_atomic(out.with_suffix(".jsonl"), "\n".join(jsonl) + "\n")


# ------------------------------------------------------------------------------------------------
# the real record
# ------------------------------------------------------------------------------------------------


def consistent_copy(src: Path, dest: Path, counts: tuple[float, float]) -> Path:
    """A copy of the real set with ``counts_per_rev`` replaced (the data files linked, not copied
    into the repository: ``dest`` lies outside it)."""
    dest.mkdir(parents=True, exist_ok=True)
    for f in src.iterdir():
        if f.suffix == ".csv" or f.name == "model.toml":
            shutil.copy2(f, dest / f.name)
    text = (src / "measurement.toml").read_text()
    out = []
    for line in text.splitlines():
        if line.strip().startswith("counts_per_rev"):
            line = f"counts_per_rev = [{counts[0]!r}, {counts[1]!r}]"
        out.append(line)
    (dest / "measurement.toml").write_text("\n".join(out) + "\n")
    return dest


def judge_real(doc: dict[str, Any] | None, consistent: bool, teeth: tuple[int, int]) -> tuple[bool, list[str]]:
    """The issue's done-when for the real record: as written, the ratio problem named; with
    consistent counts (3883.08 / 4000, or the ratio check's proposal) a gear once-per-rev (runout or encoder eccentricity at gear order 1, or
    pinion order z1/z2) named, held-out gain >= 0.3, complete false."""
    if doc is None:
        return False, ["diagnose failed"]
    reasons = []
    if not consistent:
        if not doc.get("measurement_chain"):
            reasons.append("the counts_per_rev ratio problem not named")
        return not reasons, reasons
    z1, z2 = teeth
    hit = False
    for c in doc.get("causes") or []:
        p = c.get("parameters") or {}
        if c.get("effect") not in ("runout", "encoder_eccentricity") or p.get("order") is None:
            continue
        order = float(p["order"])
        if (p.get("shaft") == "gear" and abs(order - 1) <= 0.05) or \
                (p.get("shaft", "pinion") == "pinion" and abs(order - z1 / z2) <= 0.05 * z1 / z2):
            hit = True
    if not hit:
        reasons.append("no gear once-per-rev (runout / encoder_eccentricity at gear order 1) named")
    gain = (doc.get("gain") or {}).get("heldout")
    if gain is None or not gain >= 0.3:
        reasons.append(f"held-out gain {gain} < 0.3")
    if doc.get("complete"):
        reasons.append("complete: true")
    return not reasons, reasons


def run_real(src: Path, work: Path, workers: int | None) -> list[dict[str, Any]]:
    rows = []
    teeth = tuple(int(v) for v in load_model(str(src / "model.toml"))["gear.teeth"])
    variants = [("as written (4000 / 4000)", src, False),
                (f"consistent ({CONSISTENT_COUNTS[0]:g} / {CONSISTENT_COUNTS[1]:g})",
                 consistent_copy(src, work / "real-consistent", CONSISTENT_COUNTS), True)]
    k = 0
    while k < len(variants):
        label, set_dir, consistent = variants[k]
        k += 1
        doc, text, wall = diagnose(set_dir, work / f"real-{k}.json", workers)
        fixes = [f.get("counts_per_rev_fix") for f in (doc or {}).get("measurement_chain") or []]
        if not consistent and fixes and fixes[0]:   # and as the ratio check proposes
            fix = (float(fixes[0][0]), float(fixes[0][1]))
            variants.append((f"as the ratio check proposes ({fix[0]:.6g} / {fix[1]:.6g})",
                             consistent_copy(src, work / "real-proposed", fix), True))
        right, reasons = judge_real(doc, consistent, teeth)  # type: ignore[arg-type]
        details = (doc or {}).get("details") or {}
        named = [{"effect": c["effect"], "parameters": c.get("parameters") or {}} for c in (doc or {}).get("causes") or []]
        rows.append({"case": label, "verdict": (doc or {}).get("verdict"), "named": named,
                     "gain_heldout": ((doc or {}).get("gain") or {}).get("heldout"), "complete": (doc or {}).get("complete"),
                     "residual": (doc or {}).get("residual"), "measurement_chain": (doc or {}).get("measurement_chain"),
                     "right": right, "reasons": reasons, "seconds": round(wall, 1),
                     "simulations": details.get("simulations"), "says": text})
    return rows


def write_real(out: Path, rows: list[dict[str, Any]], meta: dict[str, Any], command: str) -> None:
    lines = ["# The real two-encoder record (../shared/real/tobias-degli, not in the repository)", "",
             f"`{command}` — {meta['date_utc']}, {meta['host']} ({meta['cpu']}, {meta['cores']} cores, 1-min load "
             f"{meta['load_1min']:.1f} at the start: the machine is shared), commit {meta['commit']}.", "",
             "Right as written: the counts_per_rev ratio problem named. Right with consistent counts: a gear "
             "once-per-rev named (runout or encoder eccentricity at gear order 1), held-out gain >= 0.3, "
             "complete false.", "",
             "| set | verdict | named | held-out gain | complete | right | why | s | simulations |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        gain = "—" if r["gain_heldout"] is None else f"{r['gain_heldout']:.3f}"
        lines.append(f"| {r['case']} | {r['verdict']} | {causes_text(r['named'])} | {gain} | {r['complete']} | "
                     f"{'right' if r['right'] else 'wrong'} | {'; '.join(r['reasons']) or '—'} | {r['seconds']:.1f} | "
                     f"{r['simulations']} |")
    for r in rows:
        lines += ["", f"## What `gearcore diagnose` says: {r['case']}", "", "```", r["says"], "```"]
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")
    write_text_atomic(out.with_suffix(".jsonl"),
                      "\n".join(json.dumps({**r, "machine": meta}, allow_nan=False) for r in rows) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=Path, default=None,
                    help="folder of the sets (default: ../shared/rig-cases/rig-cases.tar.xz unpacked in a temporary folder)")
    ap.add_argument("--truth", type=Path, default=None,
                    help="truth.json (default: SETS/truth.json, else ../shared/rig-cases/truth.json)")
    ap.add_argument("--cases", default=None, help="comma-separated case names (default: all in the truth)")
    ap.add_argument("--jobs", type=int, default=1, help="diagnoses at once (default 1)")
    ap.add_argument("--workers", type=int, default=None, help="--workers of each diagnosis (default: the CLI's)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "validation_rig_cases",
                    help="result file stem (.md and .jsonl)")
    ap.add_argument("--update", action="store_true",
                    help="keep the rows of the cases not run from the existing result file (each row keeps its machine)")
    ap.add_argument("--title", default="`gearcore diagnose` on the rig cases (another code's rig)")
    ap.add_argument("--real", action="store_true", help="diagnose the real record instead (bench/validation_real_record)")
    ap.add_argument("--real-dir", type=Path, default=REAL)
    args = ap.parse_args(argv)
    command = "python bench/validation_rig_cases.py " + " ".join(argv if argv is not None else sys.argv[1:])
    meta = machine()
    with tempfile.TemporaryDirectory(prefix="gearcore-validation-") as tmp:
        work = Path(tmp)
        if args.real:
            if not (args.real_dir / "measurement.toml").exists():
                print(f"--real-dir {args.real_dir}: no measurement.toml there", file=sys.stderr)
                return 2
            rows = run_real(args.real_dir, work, args.workers)
            out = args.out if args.out != ROOT / "bench" / "validation_rig_cases" else ROOT / "bench" / "validation_real_record"
            write_real(out, rows, meta, command)
            for r in rows:
                print(f"{r['case']}: {r['verdict']} {causes_text(r['named'])} gain {r['gain_heldout']} "
                      f"complete {r['complete']} -> {'right' if r['right'] else 'wrong'} {r['reasons']} {r['seconds']} s")
            return 0
        if args.sets is None:   # the shared archive, unpacked for this run only
            archive = ROOT.parent / "shared" / "rig-cases" / "rig-cases.tar.xz"
            if not archive.exists():
                print(f"{archive}: not found; give --sets (a folder of unpacked sets)", file=sys.stderr)
                return 2
            with tarfile.open(archive) as tar:
                tar.extractall(work / "sets", filter="data")
            found = sorted({m.parent for m in (work / "sets").rglob("measurement.toml")})
            args.sets = found[0].parent if found else work / "sets"
        truth_path = args.truth or (args.sets / "truth.json" if (args.sets / "truth.json").exists()
                                    else ROOT.parent / "shared" / "rig-cases" / "truth.json")
        try:
            truth = load_truth(truth_path)
        except ValueError as e:
            print(e, file=sys.stderr)
            return 2
        names = list(truth["cases"]) if not args.cases else [c.strip() for c in args.cases.split(",") if c.strip()]
        missing = [n for n in names if n not in truth["cases"] or not (args.sets / n / "measurement.toml").exists()]
        if missing:
            print(f"--cases: not in {truth_path} or no set under {args.sets}: {', '.join(missing)}", file=sys.stderr)
            return 2

        old = args.out.with_suffix(".jsonl")
        kept: dict[str, dict[str, Any]] = {}
        if args.update and old.exists():
            kept = {r["case"]: r for r in map(json.loads, old.read_text().splitlines()) if r["case"] not in names}
            command += "  (rows of other cases kept from the previous run: see each row's machine in the .jsonl)"
        done: dict[str, dict[str, Any]] = {}
        lock = threading.Lock()

        def save() -> None:   # after every case: an interrupted run keeps what it measured
            meta["load_1min_end"] = machine()["load_1min"]
            for r in done.values():
                r["machine"] = dict(meta)
            by_name = {**kept, **done}
            write_results(args.out, args.title, [by_name[n] for n in truth["cases"] if n in by_name], meta, command)

        def one(name: str) -> dict[str, Any]:
            row = run_case(name, truth["cases"][name], args.sets, work, args.workers)
            with lock:
                done[name] = row
                save()
            print(f"{name}: {row['truth']} -> {causes_text(row.get('named') or []) if row.get('named') else row.get('verdict')}"
                  f" gain {row.get('gain_heldout')} complete {row.get('complete')} "
                  f"{'right' if row['right'] else 'wrong'} {row.get('reasons')} {row['seconds']} s "
                  f"{row.get('simulations')} sims", flush=True)
            return row

        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            rows = list(pool.map(one, names))
    print(json.dumps(summary(rows)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
