"""How often noise alone is called not white against the floor measured from it (outside `make test`).

Each set is a rig set's 18 records of white plus coloured noise of one kind
(tests/python/noise_sets.py: a band with sharp edges, a low-pass corner, pink), the floor pooled
from the set's revolution differences as the diagnosis pools it, and the
residual (the noise itself) is tested by `compare.whiteness` against `rule.white_limit()`: under
the rule, at most FAMILY_ALPHA (1 %) of the sets are called not white.

    .venv/bin/python bench/noise_null_rate.py --sets 30 --out bench/noise_null_rate.md
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from gearcore.diagnosis.compare import whiteness
from gearcore.diagnosis.rule import FAMILY_ALPHA, white_limit
from gearcore.io_atomic import write_text_atomic

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
from noise_sets import KINDS, noise_set  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=30, help="sets of each kind (default 30)")
    ap.add_argument("--seed", type=int, default=1000, help="first seed (default 1000)")
    ap.add_argument("--out", type=Path, default=Path("bench/noise_null_rate.md"))
    args = ap.parse_args(argv)
    if args.sets < 1:
        ap.error(f"--sets: expected at least 1, got {args.sets}")
    limit = white_limit()
    t0 = time.perf_counter()
    rows = []
    for kind in KINDS:
        w = np.array([whiteness({i: r.y for i, r in enumerate(recs)}, blocks, recs, (61, 61))
                      for recs, blocks in (noise_set(args.seed + s, kind) for s in range(args.sets))])
        rows.append((kind, int(np.sum(w >= limit)), float(np.median(w)), float(np.max(w))))
        print(f"{kind}: {rows[-1][1]} of {args.sets} called not white", flush=True)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    lines = ["# Noise alone against its own floor (bench/noise_null_rate.py)", "",
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, commit {commit}, {platform.node()} "
             f"({os.cpu_count()} cores), {time.perf_counter() - t0:.0f} s. `{' '.join(['python', 'bench/noise_null_rate.py', '--sets', str(args.sets), '--seed', str(args.seed)])}`", "",
             f"Sets of 18 records of white plus coloured noise, the floor measured from each set; a set is called "
             f"not white when `compare.whiteness` reaches the rule's limit ({limit:.2f}). The rule allows "
             f"{FAMILY_ALPHA:.0%} of the sets.", "",
             "| noise | sets called not white | median whiteness | largest |", "|---|---|---|---|"]
    lines += [f"| {k} | {n} of {args.sets} | {m:.2f} | {x:.2f} |" for k, n, m, x in rows]
    write_text_atomic(args.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
