"""Where `gearcore reproduce`'s sweep spends its time: per point CPU time, steps, transient and
recorded time, re-recorded revolutions, and the Python summary per point, over the study's grid
(every --stride-th of its speeds), one thread. Prints a markdown table by speed band and totals.

    python bench/reproduce_profile.py --stride 4 [--rtol 1e-8] [--opt name=value ...]
"""
from __future__ import annotations

import argparse
import ast
import time

import numpy as np

from gearcore import _core
from gearcore.model import load_model
from gearcore.simulate import make_options, simulate
from gearcore.study.paper import EXP, STUDY_RTOL
from gearcore.sweep import _summarise, default_orders


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=300, help="speeds per curve of the study (300)")
    ap.add_argument("--stride", type=int, default=4, help="every this many of the speeds")
    ap.add_argument("--rtol", type=float, default=STUDY_RTOL)
    ap.add_argument("--opt", action="append", default=[], help="solver option name=value")
    ap.add_argument("--bands", default="50,200,500,1000,2000,3001")
    args = ap.parse_args()
    extra = {k: ast.literal_eval(v) for k, v in (o.split("=", 1) for o in args.opt)}
    model = load_model("chen2014")
    rpms = np.linspace(50.0, 3000.0, args.points)[:: args.stride]
    orders = default_orders(model)
    spectrum = np.arange(3 * model["gear.teeth"][0] + 11, dtype=float)
    sim = dict(rtol=args.rtol, atol=args.rtol * 1e-2, **extra)
    make_options(**sim)
    rows = []
    for n in (1.5, 1.0):
        m = model.with_overrides({EXP: n})
        for torque in (500.0, 5000.0):
            for rpm in rpms:
                t0 = time.thread_time()
                r = simulate(m, float(rpm), torque, **sim)
                t1 = time.thread_time()
                s = _summarise(r, orders, spectrum)
                t2 = time.thread_time()
                rows.append(dict(n=n, torque=torque, rpm=rpm, cpu=t1 - t0, py=t2 - t1, steps=r.stats["steps"],
                                 transient=r.transient_s, record=r.revolutions * (1 + r.extra_revolutions) * 60 / rpm,
                                 extra=r.extra_revolutions, periodic=r.periodic, df=r.df,
                                 restarts=r.stats["restarts"], roots=r.stats["root_returns"], dfsum=s["df"]))
    bands = [float(b) for b in args.bands.split(",")]
    print(f"rtol {args.rtol:g}, options {extra or 'default'}, {len(rows)} points (every {args.stride}th speed)\n")
    print("| band (rpm) | points | CPU s | share | steps | µs/step | transient s | record s | extra revs | "
          "not periodic | Python ms/pt |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    total = sum(r["cpu"] for r in rows)
    for lo, hi in zip(bands[:-1], bands[1:]):
        b = [r for r in rows if lo <= r["rpm"] < hi]
        if not b:
            continue
        cpu = sum(r["cpu"] for r in b)
        steps = sum(r["steps"] for r in b)
        print(f"| {lo:g}-{hi:g} | {len(b)} | {cpu:.2f} | {100 * cpu / total:.0f} % | {steps} | "
              f"{1e6 * cpu / max(steps, 1):.2f} | {sum(r['transient'] for r in b):.3f} | "
              f"{sum(r['record'] for r in b):.3f} | {sum(r['extra'] for r in b)} | "
              f"{sum(not r['periodic'] for r in b)} | {1e3 * np.mean([r['py'] for r in b]):.2f} |")
    steps = sum(r["steps"] for r in rows)
    print(f"| all | {len(rows)} | {total:.2f} | 100 % | {steps} | {1e6 * total / steps:.2f} | "
          f"{sum(r['transient'] for r in rows):.3f} | {sum(r['record'] for r in rows):.3f} | "
          f"{sum(r['extra'] for r in rows)} | {sum(not r['periodic'] for r in rows)} | "
          f"{1e3 * np.mean([r['py'] for r in rows]):.2f} |")
    worst = sorted(rows, key=lambda r: -r["cpu"])[:8]
    print("\nmost expensive points: " + "; ".join(
        f"{r['rpm']:.0f} rpm {r['torque']:g} N m n {r['n']:g}: {r['cpu']:.2f} s, {r['steps']} steps, "
        f"{r['extra']} extra" for r in worst))
    np.save("/tmp/reproduce_profile_df.npy", np.array([[r["rpm"], r["torque"], r["n"], r["df"]] for r in rows]))


if __name__ == "__main__":
    main()
