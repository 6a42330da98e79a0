"""How the rule's statistic of a cause compares with the same effect fitted at the residual's other
lines: a probe of the look-elsewhere null docs/decision-rule.md ("Where the rule is weak") proposes
(outside `make test`).

Suite case N's set (bench/diagnosis_suite.py --hard --cases 64 --seed 2026) is made and diagnosed;
the last cause named, an order-locked harmonic cause (a torque ripple at a pinion order), is taken
away, and the same effect is fitted beside the other causes from each order named by --offsets
around its own, the rule's statistic (held-out chi2 change over the dispersion) printed for each,
with the threshold at 10 and 30 candidates tried.

    .venv/bin/python bench/diagnosis_look_elsewhere.py --case 51
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import diagnosis_suite as suite  # noqa: E402
from support.hidden_effects import draw_case, make_set  # noqa: E402

from gearcore.data.measurement import read_measurement  # noqa: E402
from gearcore.diagnosis import diagnose  # noqa: E402
from gearcore.diagnosis.fit import Cause, Problem, levenberg_marquardt  # noqa: E402
from gearcore.diagnosis.pipeline import compare  # noqa: E402
from gearcore.diagnosis.registry import spec  # noqa: E402
from gearcore.diagnosis.rule import statistic, threshold  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=51, help="suite case index (default 51)")
    ap.add_argument("--offsets", default="-9,-6,-3,0,3,6", help="pinion orders from the named cause's")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    cases = [("hard", f()) for f in suite.HARD_CASES.values()]
    cases += [(kind, draw_case(2026 * 1000 + i, names)) for i, (kind, names) in enumerate(suite.plan(64, 2026))]
    with tempfile.TemporaryDirectory() as tmp:
        path = make_set(cases[args.case][1], Path(tmp) / "set")
        d = diagnose(path, workers=args.workers)
        causes = [Cause(spec(c["effect"]), dict(c["parameters"])) for c in d.causes]
        if not causes or "order" not in causes[-1].params:
            print(f"case {args.case}: the last cause named is not at a pinion order ({d.verdict}); nothing to probe")
            return 1
        last, others = causes[-1], causes[:-1]
        ms = read_measurement(path, ratio="report")
        # the compare stage again (diagnose() keeps its problem to itself): the same records and noise model
        problem, _ = compare(ms, ms.load_model(), args.workers, lambda s: None, None)
        try:
            _probe(problem, args, causes, others, last)
        finally:
            problem.ev.close()
    return 0


def _probe(problem: Problem, args: argparse.Namespace, causes: list[Cause], others: list[Cause], last: Cause) -> None:
    """The table: ``last`` refitted from each offset order beside ``others``."""
    base = problem.score(others, heldout=True)
    print(f"case {args.case}: {', '.join(c.name for c in causes)}; the held-out level beside "
          f"{', '.join(c.name for c in others) or 'nothing'}: {base.level:.3g} x the noise")
    print("| fitted from pinion order | order | statistic |")
    print("|---|---|---|")
    for off in (float(x) for x in args.offsets.split(",")):
        start = Cause(last.spec, {**last.params, "order": float(last.params["order"]) + off})
        fitted, _, _ = levenberg_marquardt(problem, others, [start], problem.train_idx, problem.train_blocks)
        stat = statistic(base, problem.score(others + fitted, heldout=True))
        print(f"| {float(start.params['order']):.3g} | {float(fitted[0].params['order']):.6g} | {stat:.1f} |")
    print(f"threshold: {threshold(0, 10):.1f} (10 tried), {threshold(0, 30):.1f} (30 tried)")


if __name__ == "__main__":
    sys.exit(main())
