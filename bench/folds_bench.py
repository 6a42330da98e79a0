"""The checks of docs/folds.md: the fold/grazing map of the issue's case against `frc` at single
torques, fine sweeps and `simulate`; the period-doubled branch of the mesh-forced test case; the
wall times of `gearcore folds` and `gearcore frc`.

    .venv/bin/python bench/folds_bench.py --out results/folds_bench   # ~30 min on two shared cores

Writes bench/folds_results.md (the figures the docs cite) and the map's files under --out.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import gearcore
from gearcore.dynamics.fold_map import FRC_DEFAULTS, sweep_jumps
from gearcore.dynamics.frequency_response import frequency_response, parameter_sweep
from gearcore.dynamics.period_doubling import check_by_simulation, period_doubled_branch, period_one_branch

CASE = {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03}
SETS = [a for k, v in CASE.items() for a in ("--set", f"{k}={v}")]
PD_CASE = {"mesh.damping_ratio": 0.01, "mesh.exponent": 1.0, "te.shaft_orders_rad": [0.0] * 4}
HERE = Path(__file__).resolve().parent


def gearcore_cli() -> list[str]:
    return [sys.executable, "-m", "gearcore"]


def timed_cli(args: list[str], log: Path) -> float:
    t = time.perf_counter()
    with open(log, "w") as f:
        subprocess.run(gearcore_cli() + args, check=True, stdout=f, stderr=subprocess.STDOUT)
    return time.perf_counter() - t


def curve_rpm_at(ds, torque: float) -> list[tuple[int, str, float]]:
    """(curve, kind, rpm) of every curve that reaches ``torque`` (linear between its points)."""
    out = []
    for k in ds["curve_id"].values:
        sel = ds["curve"].values == k
        t, r = ds["torque"].values[sel], ds["rpm"].values[sel]
        if t.min() <= torque <= t.max():
            out.append((int(k), str(ds["curve_kind"].values[k]), float(np.interp(torque, t, r))))
    return out


def frc_folds(model, torque: float) -> tuple[list[float], float]:
    t = time.perf_counter()
    branch, _ = frequency_response(model, (800.0, 2500.0), torque, workers=2, progress=False, **FRC_DEFAULTS)
    folds = sorted(float(v) for v in branch["value"].values[branch["bifurcation"].values == "fold"])
    return folds, time.perf_counter() - t


def first_separation_fine(model, torque: float, coarse: dict, step: float = 0.5) -> tuple[float, float]:
    """The first speed of an up sweep in ``step`` rpm steps at which `simulate` shows drive-flank
    separation after a stretch without: the fine sweep runs from 10 rpm below the coarse sweep's first
    onset, started from the coarse sweep's state there. Returns (fine speed, coarse speed)."""
    v, sep = coarse["value"], coarse["separations"]
    onset = next(i for i in range(1, v.size) if sep[i] > 0 and sep[i - 1] == 0)
    start = max(0, onset - 2)
    state = coarse["state"][start]
    for rpm in np.arange(v[start] + step, v[onset] + 5.0 + step / 2, step):
        r = gearcore.simulate(model, float(rpm), torque, initial_state=list(state))
        state = r.final_state
        if r.separations > 0:
            return float(rpm), float(v[onset])
    return float("nan"), float(v[onset])


def sweep_with_separations(model, torque: float, values: np.ndarray) -> dict:
    sep, df, states = np.zeros(values.size, int), np.full(values.size, np.nan), []
    state = None
    for i, rpm in enumerate(values):
        r = gearcore.simulate(model, float(rpm), torque, **({} if state is None else dict(initial_state=list(state))))
        state, sep[i], df[i] = r.final_state, r.separations, r.df
        states.append(np.asarray(state))
    return {"value": values, "df": df, "separations": sep, "state": np.array(states)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="results/folds_bench")
    ap.add_argument("--skip-map", action="store_true", help="reuse the map in --out")
    ap.add_argument("--skip-frc", action="store_true", help="leave out frc at 500 and 1500 N m")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = gearcore.load_model("chen2014", CASE)
    load = os.getloadavg()
    rows: dict = {"load_average_at_start": load}

    # the map
    if not args.skip_map:
        rows["map_wall_s"] = timed_cli(["folds", "chen2014", "--rpm", "800:2500", "--torque", "200:2000", *SETS,
                                        "--out", str(out)], out / "folds.log")
    from gearcore.dynamics.branch import open_branch  # noqa: F401  (netcdf engine import)
    import xarray as xr

    with xr.open_dataset(out / "folds.nc") as f:
        ds = f.load()
    rows["curves"] = [{"curve": int(k), "kind": str(ds["curve_kind"].values[k]),
                       "low": str(ds["curve_stop_low"].values[k]), "high": str(ds["curve_stop_high"].values[k])}
                      for k in ds["curve_id"].values]

    # folds of frc at single torques against the fold curves
    if not args.skip_frc:
        for torque in (500.0, 1500.0):
            folds, wall = frc_folds(model, torque)
            curves = [c for c in curve_rpm_at(ds, torque) if c[1] == "fold"]
            rows[f"frc_{torque:g}"] = {"wall_s": wall, "folds": [
                {"rpm": f, "nearest_fold_curve_rpm": min((c[2] for c in curves), key=lambda r: abs(r - f), default=None)}
                for f in folds]}

    # every jump of 5 rpm up and down sweeps at 1000 N m against the fold curves
    values = np.arange(800.0, 2500.0 + 2.5, 5.0)
    curves = [c for c in curve_rpm_at(ds, 1000.0) if c[1] == "fold"]
    sweeps = {}
    for d, v in (("up", values), ("down", values[::-1])):
        s = parameter_sweep(model, 800.0, 1000.0, "rpm", v)
        sweeps[d] = s
        rows[f"jumps_1000_{d}"] = [{"rpm": j, "nearest_fold_curve_rpm": min((c[2] for c in curves),
                                                                            key=lambda r: abs(r - j), default=None)}
                                   for j in sweep_jumps(s["value"], s["df"])]

    # grazing: the first drive-flank separation of an up sweep (0.5 rpm steps near it) against the curves
    for torque in (300.0, 1000.0, 1800.0):
        coarse = sweep_with_separations(model, torque, values)
        fine, coarse_rpm = first_separation_fine(model, torque, coarse)
        graze = [c for c in curve_rpm_at(ds, torque) if c[1] == "grazing"]
        rows[f"grazing_{torque:g}"] = {"first_separation_rpm": fine, "coarse_onset_rpm": coarse_rpm,
                                       "nearest_grazing_curve_rpm": min((c[2] for c in graze),
                                                                        key=lambda r: abs(r - fine), default=None)}

    # the period-doubled branch of the mesh-forced test case
    pd_model = gearcore.load_model("chen2014", PD_CASE)
    t = time.perf_counter()
    one = period_one_branch(pd_model, (4880.0, 4920.0), 100.0, direction="down", ds=0.05, ds_max=0.2, workers=2,
                            progress=False)
    i = int(np.flatnonzero(one["bifurcation"].values == "period_doubling")[0])
    two = period_doubled_branch(pd_model, (4800.0, 4920.0), 100.0, float(one["value"].values[i]),
                                one["state"].values[i], workers=2, progress=False)
    checks = [check_by_simulation(pd_model, two, j) for j in range(two.sizes["point"])]
    rows["period_doubling"] = {"pd_rpm": float(one["value"].values[i]), "wall_s": time.perf_counter() - t,
                               "rpm_range": [float(two["value"].min()), float(two["value"].max())],
                               "points": int(two.sizes["point"]), "stable_points": int(two["stable"].sum()),
                               "max_df_rel_diff": max(c[0] for c in checks), "max_state_diff": max(c[1] for c in checks),
                               "stop_reason": two.attrs["stop_reason"]}

    # frc alone at 500 N m (the command of README's frequency-response section)
    rows["frc_cli_500_wall_s"] = timed_cli(["frc", "chen2014", "--rpm", "800:2500", "--torque", "500", *SETS,
                                            "--out", str(out / "frc500")], out / "frc500.log")
    rows["load_average_at_end"] = os.getloadavg()
    (out / "folds_bench.json").write_text(json.dumps(rows, indent=1, default=float))
    write_results(rows, HERE / "folds_results.md")
    print(json.dumps(rows, indent=1, default=float))
    return 0


def write_results(rows: dict, path: Path) -> None:
    lines = ["# gearcore folds: checks of the fold/grazing map (bench/folds_bench.py)", "",
             "chen2014 with mesh.exponent = 1.0, mesh.damping_ratio = 0.03, 800–2500 rpm, 200–2000 N·m; "
             f"load average {rows['load_average_at_start'][0]:.1f} at the start, "
             f"{rows['load_average_at_end'][0]:.1f} at the end (two cores, shared).", ""]
    if "map_wall_s" in rows:
        lines += [f"- `gearcore folds` wall time: {rows['map_wall_s']:.0f} s (target 600 s).", ""]
    lines += ["| curve | kind | low end | high end |", "|---|---|---|---|"]
    lines += [f"| {c['curve']} | {c['kind']} | {c['low']} | {c['high']} |" for c in rows["curves"]]
    for torque in ("500", "1500"):
        key = f"frc_{torque}"
        if key in rows:
            lines += ["", f"Folds of `frc` at {torque} N·m alone ({rows[key]['wall_s']:.0f} s) and the nearest fold curve:", "",
                      "| frc fold, rpm | fold curve, rpm | distance, rpm |", "|---|---|---|"]
            for f in rows[key]["folds"]:
                c = f["nearest_fold_curve_rpm"]
                lines.append(f"| {f['rpm']:.2f} | {'—' if c is None else f'{c:.2f}'} | "
                             f"{'—' if c is None else f'{abs(c - f['rpm']):.2f}'} |")
    for d in ("up", "down"):
        lines += ["", f"Jumps of the {d} sweep at 1000 N·m in 5 rpm steps (midpoints) and the nearest fold curve:", "",
                  "| jump, rpm | fold curve, rpm | distance, rpm |", "|---|---|---|"]
        for j in rows[f"jumps_1000_{d}"]:
            c = j["nearest_fold_curve_rpm"]
            lines.append(f"| {j['rpm']:.1f} | {'—' if c is None else f'{c:.2f}'} | "
                         f"{'—' if c is None else f'{abs(c - j['rpm']):.2f}'} |")
    lines += ["", "First drive-flank separation of an up sweep (0.5 rpm steps near the onset of a 5 rpm sweep) and the "
              "nearest grazing curve:", "", "| torque, N·m | first separation, rpm | grazing curve, rpm | distance, rpm |",
              "|---|---|---|---|"]
    for torque in ("300", "1000", "1800"):
        g = rows[f"grazing_{torque}"]
        c = g["nearest_grazing_curve_rpm"]
        lines.append(f"| {torque} | {g['first_separation_rpm']:.1f} | {'—' if c is None else f'{c:.2f}'} | "
                     f"{'—' if c is None else f'{abs(c - g['first_separation_rpm']):.2f}'} |")
    p = rows["period_doubling"]
    lines += ["", f"Period-doubled branch (mesh-forced case of tests/python/test_dynamics.py, 100 N·m): born at "
              f"{p['pd_rpm']:.3f} rpm, followed over {p['rpm_range'][0]:.1f}–{p['rpm_range'][1]:.1f} rpm "
              f"({p['points']} points, {p['stable_points']} stable; {p['stop_reason']}); `simulate` over two forcing "
              f"periods from each point's state: DF within {p['max_df_rel_diff']:.1e} (relative), state within "
              f"{p['max_state_diff']:.1e}; {p['wall_s']:.0f} s.",
              "", f"- `gearcore frc` at 500 N·m (README's command): {rows['frc_cli_500_wall_s']:.0f} s wall (target 60 s).", ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    raise SystemExit(main())
