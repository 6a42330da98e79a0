"""The null distribution of the diagnosis's verdict statistics, and its power on causes outside the
catalogue (outside `make test`).

Null sets: no effect, a rig's sensor chain drawn per seed (coloured noise of a drawn kind and
level, speed error, a late start; with ``--drift`` also the speed drift and encoder quantisation
that `support.hidden_effects.draw_sensor` draws), small sets (3 speeds at 5000 N m, 2
revolutions). For each the nominal model's level over the noise floor and whiteness statistic are
recorded, and the verdict of the full catalogue's diagnosis. Outside sets: the same chains with
the first mesh-order static TE 60 % larger, or a pitch error of one gear tooth: they must come
out ``complete: false``.

    .venv/bin/python bench/diagnosis_null.py --seeds 24 --outside 3 --out notes/diag-verdict-null.md
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gearcore.diagnosis import diagnose
from gearcore.diagnosis.rule import FAMILY_ALPHA, white_limit
from gearcore.io_atomic import write_text_atomic
from gearcore.synth import Cause

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.hidden_effects import Case, draw_sensor, make_set  # noqa: E402

SPEEDS_RPM = (600.0, 1400.0, 2200.0)
OUTSIDE = {"mesh_te_plus_60": Cause("mesh_te", {"scale": 1.6}),
           "pitch_error": Cause("pitch_error", {"tooth": 10, "amplitude": 1e-5, "width": 1.5})}


def rig(seed: int, drift: bool) -> Any:
    """A drawn rig chain with a late start (5-20 ms); speed drift and encoder counts only with ``drift``."""
    rng = np.random.default_rng(10_000 + seed)
    s = draw_sensor(rng)
    s = replace(s, start_time_s=float(rng.uniform(0.005, 0.02)))
    return s if drift else replace(s, speed_drift=0.0, counts_per_rev=None)


def run(label: str, case: Case, tmp: Path) -> dict[str, Any]:
    t0 = time.perf_counter()
    d = diagnose(make_set(case, tmp / label))
    return {"label": label, "case": case.describe(), "verdict": d.verdict, "causes": [c["effect"] for c in d.causes],
            "complete": d.complete, "level_nominal": d.level["nominal"], "white_nominal": d.whiteness["nominal"],
            "level_extended": d.level["extended"], "white_extended": d.whiteness["extended"],
            "simulations": d.simulations, "s": time.perf_counter() - t0}


def _pct(v: list[float], q: float) -> float:
    return float(np.percentile(v, q)) if v else float("nan")


def summarize(rows: list[dict[str, Any]]) -> str:
    lines = ["# Null distribution of the verdict statistics (bench/diagnosis_null.py)", "",
             f"The rule (docs/decision-rule.md): familywise {FAMILY_ALPHA:g}; complete when whiteness < "
             f"{white_limit():.3g} (-ln of the Bonferroni p-value of the largest bin and of the largest group). Small sets: {len(SPEEDS_RPM)} speeds ({', '.join(f'{s:g}' for s in SPEEDS_RPM)} "
             f"rpm) at 5000 N m, 2 revolutions, 25.6 kHz, white noise 2e-7 rad.", ""]
    for group in ("null", "null_drift"):
        g = [r for r in rows if r["label"].startswith(group + ":")]
        if not g:
            continue
        lv, wh = [r["level_nominal"] for r in g], [r["white_nominal"] for r in g]
        under = sum(b < white_limit() for b in wh)
        lines += [f"## {group} ({len(g)} seeds)", "",
                  "| statistic | median | 95 % | max | threshold |", "|---|---|---|---|---|",
                  f"| level (nominal) | {_pct(lv, 50):.3f} | {_pct(lv, 95):.3f} | {max(lv):.3f} | - |",
                  f"| whiteness (nominal) | {_pct(wh, 50):.2f} | {_pct(wh, 95):.2f} | {max(wh):.2f} | {white_limit():.3g} |",
                  "", f"Under the threshold: {under} of {len(g)} ({100 * under / len(g):.0f} %). "
                  f"Verdict `none`: {sum(r['verdict'] == 'none' for r in g)} of {len(g)}; a cause named: "
                  f"{sum(bool(r['causes']) for r in g)}.", ""]
    out = [r for r in rows if r["label"].startswith("outside")]
    if out:
        lines += ["## Causes outside the catalogue (must be `complete: false`)", "",
                  "| case | causes named | complete | level nominal / extended | whiteness nominal / extended |",
                  "|---|---|---|---|---|"]
        for r in out:
            lines.append(f"| {r['case']} | {'+'.join(r['causes']) or r['verdict']} | {r['complete']} | "
                         f"{r['level_nominal']:.3g} / {r['level_extended']:.3g} | "
                         f"{r['white_nominal']:.3g} / {r['white_extended']:.3g} |")
        lines += ["", f"Called complete: {sum(r['complete'] for r in out)} of {len(out)}.", ""]
    lines += ["## Runs", "", "| label | case | verdict | level | whiteness | s |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['label']} | {r['case']} | {r['verdict']} | {r['level_nominal']:.3f} | "
                     f"{r['white_nominal']:.2f} | {r['s']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=24, help="null sets per group (default 24)")
    ap.add_argument("--drift", action="store_true", help="also a group with speed drift and encoder counts")
    ap.add_argument("--outside", type=int, default=3, help="seeds per outside-catalogue cause (default 3)")
    ap.add_argument("--out", default="bench/diagnosis_null_results.md")
    args = ap.parse_args(argv)
    plan = [(f"null:{s}", Case(label=f"null {s}", seed=s, sensor=rig(s, False))) for s in range(args.seeds)]
    if args.drift:
        plan += [(f"null_drift:{s}", Case(label=f"null+drift {s}", seed=s, sensor=rig(s, True)))
                 for s in range(args.seeds)]
    for name, cause in OUTSIDE.items():
        plan += [(f"outside:{name}:{s}", Case(label=name, seed=s, causes=(cause,), sensor=rig(s, False)))
                 for s in range(args.outside)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, case in plan:
            case = replace(case, speeds_rpm=SPEEDS_RPM, torques_Nm=(5000.0,), revolutions=2)
            row = run(label.replace(":", "_"), case, Path(tmp))
            row["label"] = label
            rows.append(row)
            print(json.dumps(row), flush=True)
    write_text_atomic(Path(args.out), summarize(rows))
    print(summarize(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
