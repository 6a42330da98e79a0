"""C++ threads (gearcore._core.simulate_many) against a Python thread pool over the GIL-free core
(gearcore.sweep.sweep), same points, same options, 1 and 2 workers, measured side by side.

    .venv/bin/python bench/sweep_threads.py --points 60
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

import gearcore
from gearcore import _core
from gearcore.simulate import make_options
from gearcore.sweep import sweep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=60)
    args = ap.parse_args(argv)
    model = gearcore.load_model()
    rpm = np.linspace(500.0, 3000.0, args.points)
    opts = make_options(rtol=1e-7, atol=1e-9)
    rows = []
    for workers in (1, os.cpu_count() or 2):
        t0 = time.perf_counter()
        out = _core.simulate_many([model.config] * rpm.size, list(rpm), [5000.0] * rpm.size, opts, workers)
        t_cpp = time.perf_counter() - t0
        t0 = time.perf_counter()
        ds = sweep(model, rpm, [5000.0], workers=workers, rtol=1e-7, atol=1e-9, progress=False)
        t_py = time.perf_counter() - t0
        same = np.array_equal(ds["df"].values.ravel(), np.array([o.df for o in out]))
        rows.append((workers, t_cpp, t_py, same))
        print(f"{workers} worker(s): C++ threads {t_cpp:.2f} s, Python thread pool {t_py:.2f} s "
              f"(ratio {t_py / t_cpp:.3f}); identical DF: {same}", flush=True)
    (w1, c1, p1, _), (w2, c2, p2, _) = rows
    print(f"parallel efficiency on {w2} cores: C++ threads {c1 / (w2 * c2):.1%}, Python pool {p1 / (w2 * p2):.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
