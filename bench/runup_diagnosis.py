"""Diagnosis from run-ups: a runout and a tooth fault, each hidden in a pair of synthetic run-ups
(500 and 5000 N m, 350 -> 2850 rpm in 30 s or ``--seconds``, made by ``gearcore.synth.ramp`` apart from the fit),
diagnosed by ``gearcore diagnose`` on the ramp set's quasi-steady windows and judged by the rules
of ../shared/rig-cases/README.md (``gearcore.synth.judge``).

    .venv/bin/python bench/runup_diagnosis.py --out bench/runup_diagnosis_results.md

Each case: the synthetic set (CPU time of its truth's integration), the windows taken and refused,
what ``diagnose`` prints (its verdict, causes and held-out gain), and the judge's verdict. Exit 1
when a case is not named right."""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import gearcore
from gearcore.cli import main as cli
from gearcore.data.ramp_set import read_ramp_set
from gearcore.data.ramp_windows import ramp_windows
from gearcore.io_atomic import write_text_atomic
from gearcore.synth.judge import judge
from gearcore.synth.ramp import synth_ramp_set
from runup_bench import _cpu_s  # bench/ is the script's folder

#: the hidden causes: the rig cases' runout (p6) and tooth fault (p1), README truth format
CASES = {
    "runout": ("runout", {"amplitude": 2.5e-5, "order": 3, "phase": -0.6},
               {"verdict": "runout", "expected": {"order": 3}}),
    "tooth_fault": ("tooth_fault", {"depth": 0.09, "tooth": 12, "width": 1.3},
                    {"verdict": "tooth_fault", "expected": {"tooth": 12}}),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write the results as Markdown here")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated: " + ", ".join(CASES))
    ap.add_argument("--keep", type=Path, default=None, help="keep the sets and diagnoses in this folder")
    ap.add_argument("--seconds", type=float, default=30.0, help="duration of each run-up, s (default 30)")
    ap.add_argument("--reuse", action="store_true", help="with --keep: read the sets already there instead of making them")
    args = ap.parse_args()
    model = gearcore.load_model("chen2014")
    lines = ["# Diagnosis from run-ups (bench/runup_diagnosis.py)", "",
             f"`.venv/bin/python bench/runup_diagnosis.py --out bench/runup_diagnosis_results.md`; gearcore "
             f"{gearcore.__version__}. Each case: two synthetic run-ups of chen2014 with the cause hidden (500 and "
             f"5000 N m, 350 -> 2850 rpm in {args.seconds:g} s, 25.6 kHz, 2^24-count encoders with reference \"index\"), "
             f"`gearcore diagnose` on the set's quasi-steady windows (2 revolutions at 9 speeds a ramp), judged "
             f"by the rig-cases rules.", ""]
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        for name in args.cases.split(","):
            effect, params, truth = CASES[name]
            c0 = _cpu_s()
            reused = args.reuse and (work / name / "measurement.toml").is_file()
            if reused:
                folder = work / name
            else:
                folder, _ = synth_ramp_set(work / name, model, effect, params, seconds=args.seconds)
            synth_cpu = _cpu_s() - c0
            windows = ramp_windows(read_ramp_set(folder))
            out = io.StringIO()
            c1 = time.perf_counter()
            with contextlib.redirect_stdout(out):
                rc = cli(["diagnose", str(folder), "--json", str(work / f"{name}.json"), "--quiet"])
            diag_wall = time.perf_counter() - c1
            text = out.getvalue()
            print(text)
            if rc != 0:
                ok = False
                lines += [f"## {name}", "", f"`gearcore diagnose` exit code {rc}", "", "```", text.strip(), "```", ""]
                continue
            doc = json.loads((work / f"{name}.json").read_text())
            v = judge(truth, doc)
            ok &= v.right
            lines += [f"## {name}: {params}", "",
                      ("- synthetic set: read from --keep" if reused else
                       f"- synthetic set: {synth_cpu:.1f} s of CPU for the truth's two ramps"),
                      f"- windows: {len(windows.measurement.points)} taken, {len(windows.refused)} refused "
                      f"({', '.join(f'{w.target_rpm:.0f} rpm at {w.ramp}' for w in windows.refused) or 'none'})",
                      f"- diagnosis: {diag_wall:.0f} s wall; verdict {doc.get('verdict')}, held-out gain "
                      f"{(doc.get('gain') or {}).get('heldout')}",
                      f"- judged: {'RIGHT' if v.right else 'WRONG'}" + (f" ({'; '.join(v.reasons)})" if v.reasons else ""),
                      "", "```", text.strip(), "```", ""]
    lines.append(f"Result: {'PASS' if ok else 'FAIL'}")
    text = "\n".join(lines) + "\n"
    if args.out:
        write_text_atomic(args.out, text)
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
