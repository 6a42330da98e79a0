"""gearcore's C++ binary with SUNDIALS' serial N_Vector and with its fixed-size one, and the numba
RK4 peer, timed side by side in interleaved rounds at the matched-accuracy settings of
bench/results.md (DF error <= 1e-6), with each setting's DF error checked against gearcore at
rtol 1e-12. Prints a markdown table; a shorter companion of run_bench.py for A/B runs.

    python bench/side_by_side.py --bench-binary build/bench/gearcore_bench [--rounds 5]
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

# point: (rpm, torque N m, exponent), gearcore rtol, RK4 steps per natural period (results.md)
POINTS = [((300, 5000, 1.5), 1e-6, 283), ((1000, 5000, 1.5), 1e-7, 566), ((2500, 5000, 1.5), 3e-7, 400),
          ((800, 500, 1.0), 3e-7, 283)]
LINE = re.compile(r"DF (\S+) steps (\d+) .* time (\S+) ms")


def run_binary(binary: str, point, rtol: float, vector: str, repeat: int) -> tuple[float, float, int]:
    """(median wall time s of `repeat` runs in one process, DF, steps)."""
    rpm, torque, n = point
    out = subprocess.run([binary, "--profile", "--points", f"{rpm}:{torque}:{n}", "--rtol", repr(rtol), "--atol",
                          repr(rtol * 1e-2), "--vector", vector, "--repeat", str(repeat)],
                         check=True, capture_output=True, text=True).stdout
    m = LINE.search(out)
    if not m:
        raise RuntimeError(f"unexpected output of {binary}: {out!r}")
    return float(m.group(3)) * 1e-3, float(m.group(1)), int(m.group(2))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench-binary", default=str(HERE.parent / "build/bench/gearcore_bench"))
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds; the median is kept")
    ap.add_argument("--repeat", type=int, default=3, help="runs per round (median within the round)")
    args = ap.parse_args(argv)
    from peers import model as pm
    from peers import rk4_numba
    rk4_numba.warm_up()
    load0 = os.getloadavg()
    rows = []
    for point, rtol, rk4_n in POINTS:
        _, ref, _ = run_binary(args.bench_binary, point, 1e-12, "small", 1)
        params = pm.make_params(*point)
        t = {"serial": [], "small": [], "rk4": []}
        res = {}
        for _ in range(args.rounds):
            for v in ("serial", "small"):
                dt, df, steps = run_binary(args.bench_binary, point, rtol, v, args.repeat)
                t[v].append(dt)
                res[v] = (df, steps)
            times = []
            for _ in range(args.repeat):
                r = rk4_numba.simulate(params, rk4_n)
                times.append(r["wall_s"])
            t["rk4"].append(statistics.median(times))
            res["rk4"] = (r["df"], r["steps"])
        med = {k: statistics.median(v) for k, v in t.items()}
        err = {k: abs(res[k][0] / ref - 1.0) for k in res}
        rows.append((point, rtol, rk4_n, med, err, res))
    print(f"load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, end "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; {args.rounds} interleaved rounds x {args.repeat} runs\n")
    print("| point | gearcore serial N_Vector | gearcore fixed-size N_Vector | RK4 numba | serial / fixed-size | "
          "RK4 / fixed-size | DF error gearcore / RK4 |")
    print("|---|---|---|---|---|---|---|")
    for point, rtol, rk4_n, med, err, res in rows:
        label = f"{point[0]} rpm / {point[1]} N m / n {point[2]}"
        print(f"| {label} | {med['serial'] * 1e3:.1f} ms (rtol {rtol:.0e}) | {med['small'] * 1e3:.1f} ms | "
              f"{med['rk4'] * 1e3:.1f} ms (T_n/{rk4_n}) | {med['serial'] / med['small']:.2f} | "
              f"{med['rk4'] / med['small']:.2f} | {err['small']:.1e} / {err['rk4']:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
