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


def frc_folds(model, torque: float, out: Path) -> tuple[list[float], float, float]:
    """frequency_response with `gearcore frc`'s defaults at ``torque`` alone: its folds (rpm), wall and
    CPU seconds (all threads of this process); the branch is kept as out/frc_<torque>.nc."""
    from gearcore.dynamics.branch import to_netcdf

    t, c = time.perf_counter(), time.process_time()
    branch, _ = frequency_response(model, (800.0, 2500.0), torque, workers=2, progress=False, **FRC_DEFAULTS)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    to_netcdf(branch, out / f"frc_{torque:g}.nc")
    folds = sorted(float(v) for v in branch["value"].values[branch["bifurcation"].values == "fold"])
    return folds, wall, cpu


def ladder(model, branch_path: Path, torque_range: tuple[float, float], dtorque: float) -> list[dict]:
    """Every fold of the branch in ``branch_path`` (one per cluster) located afresh and followed over
    ``torque_range`` (N m) in steps of ``dtorque`` (N m): the calls of `gearcore folds`' fold curves."""
    from concurrent.futures import ThreadPoolExecutor

    from gearcore.dynamics.branch import open_branch
    from gearcore.dynamics.fold_curves import FoldSettings, fold_curve, locate_fold
    from gearcore.dynamics.fold_map import approach_index, fold_seeds

    branch = open_branch(branch_path)
    torque = float(branch["torque"].values[0])
    s = FoldSettings(rpm_range=(800.0, 2500.0), y_scale=float(branch.attrs["y_scale"]),
                     segments=int(branch.attrs["shooting_segments"]), tol=FRC_DEFAULTS["tol"])
    value = branch["value"].values
    out = []
    with ThreadPoolExecutor(2) as pool:
        for i in fold_seeds(branch):
            j = approach_index(branch, i, s.approach_rpm)
            t, c = time.perf_counter(), time.process_time()
            try:
                f = locate_fold(model, torque, branch["segment_states"].values[j], float(value[j]), s, pool,
                                direction=1 if value[i] > value[j] else -1)
            except gearcore.SolverError as e:
                out.append({"seed_rpm": float(value[i]), "error": str(e)})
                continue
            curve = fold_curve(model, f, torque_range, s, dtorque=dtorque, executor=pool)
            out.append({"seed_rpm": float(value[i]), "points": [[q.torque, q.rpm, q.df, q.curvature, bool(q.corner)]
                                                                for q in curve.points],
                        "low": curve.stop_low, "high": curve.stop_high,
                        "wall_s": time.perf_counter() - t, "cpu_s": time.process_time() - c})
    return out


def first_separation_fine(model, torque: float, coarse: dict, step: float = 0.5) -> tuple[float, float]:
    """The first speed of an up sweep in ``step`` rpm steps at which `simulate` shows drive-flank
    separation after a stretch without: the fine sweep runs from 10 rpm below the coarse sweep's first
    onset, started from the coarse sweep's state there. Returns (fine speed, coarse speed)."""
    v, sep = coarse["value"], coarse["separations"]
    onset = next(i for i in range(1, v.size) if sep[i] > 0 and sep[i - 1] == 0)
    start = max(0, onset - 2)
    state = coarse["state"][start]
    for rpm in np.arange(v[start] + step, v[onset] + 5.0 + step / 2, step):
        r = _simulate(model, float(rpm), torque, state)
        state = r.final_state
        if r.separations > 0:
            return float(rpm), float(v[onset])
    return float("nan"), float(v[onset])


def _simulate(model, rpm: float, torque: float, state):
    """simulate from ``state``; near grazing at high load the contact chatters (tens of entries and
    exits in a mesh period), so the event limit is raised there."""
    kw = {} if state is None else dict(initial_state=list(state))
    try:
        return gearcore.simulate(model, rpm, torque, **kw)
    except gearcore.SolverError:
        return gearcore.simulate(model, rpm, torque, max_events_per_mesh_period=2000, **kw)


def sweep_with_separations(model, torque: float, values: np.ndarray) -> dict:
    """An up sweep (each step from the last one's end state) as far as the first onset of separation
    after a step without, and one step more."""
    sep, df, states = [], [], []
    state = None
    for rpm in values:
        r = _simulate(model, float(rpm), torque, state)
        state = r.final_state
        sep.append(int(r.separations))
        df.append(float(r.df))
        states.append(np.asarray(state))
        if len(sep) >= 3 and sep[-2] > 0 and sep[-3] == 0:
            break
    n = len(sep)
    return {"value": values[:n], "df": np.array(df), "separations": np.array(sep), "state": np.array(states)}


def nearest(ds, torque: float, kind: str, rpm: float, ladder: list[dict] = ()) -> float | None:
    """The speed of the curve of ``kind`` nearest ``rpm`` at ``torque``: the map's, and for folds
    also the ladder's fold curves."""
    cands = [c[2] for c in curve_rpm_at(ds, torque) if c[1] == kind] if ds is not None else []
    if kind == "fold":
        for c in ladder:
            pts = np.array(c.get("points", []), float).reshape(-1, 5)
            if pts.size and pts[:, 0].min() <= torque <= pts[:, 0].max():
                cands.append(float(np.interp(torque, pts[:, 0], pts[:, 1])))
    return min(cands, key=lambda r: abs(r - rpm)) if cands else None


def compute(model, raw_path: Path, frc_torques: tuple[float, ...], with_ladder: bool = False) -> dict:
    """Everything that does not need the map, cheapest first, each result saved as it comes: the
    period-doubled branch, the first separations, the 5 rpm sweeps at 1000 N m, frc at single torques
    and, ``with_ladder``, the fold curves followed from frc's folds at the first of them."""
    raw: dict = json.loads(raw_path.read_text()) if raw_path.exists() else {}

    def save() -> None:
        raw_path.write_text(json.dumps(raw, indent=1, default=float))

    if "period_doubling" not in raw:
        pd_model = gearcore.load_model("chen2014", PD_CASE)
        t = time.perf_counter()
        one = period_one_branch(pd_model, (4880.0, 4920.0), 100.0, direction="down", ds=0.05, ds_max=0.2, workers=2,
                                progress=False)
        i = int(np.flatnonzero(one["bifurcation"].values == "period_doubling")[0])
        two = period_doubled_branch(pd_model, (4800.0, 4920.0), 100.0, float(one["value"].values[i]),
                                    one["state"].values[i], workers=2, progress=False)
        checks = [check_by_simulation(pd_model, two, j) for j in range(two.sizes["point"])]
        raw["period_doubling"] = {"pd_rpm": float(one["value"].values[i]), "wall_s": time.perf_counter() - t,
                                  "rpm_range": [float(two["value"].min()), float(two["value"].max())],
                                  "points": int(two.sizes["point"]), "stable_points": int(two["stable"].sum()),
                                  "max_df_rel_diff": max(c[0] for c in checks),
                                  "max_state_diff": max(c[1] for c in checks), "stop_reason": two.attrs["stop_reason"]}
        save()
    values = np.arange(800.0, 2500.0 + 2.5, 5.0)
    for torque in (300.0, 1000.0, 1800.0):
        if f"grazing_{torque:g}" not in raw:
            coarse = sweep_with_separations(model, torque, values)
            fine, coarse_rpm = first_separation_fine(model, torque, coarse)
            raw[f"grazing_{torque:g}"] = {"first_separation_rpm": fine, "coarse_onset_rpm": coarse_rpm}
            save()
    for d, v in (("up", values), ("down", values[::-1])):
        if f"jumps_1000_{d}" not in raw:
            s = parameter_sweep(model, 800.0, 1000.0, "rpm", v)
            raw[f"jumps_1000_{d}"] = sweep_jumps(s["value"], s["df"])
            save()
    for torque in frc_torques:
        if f"frc_{torque:g}" not in raw:
            load = os.getloadavg()[0]
            folds, wall, cpu = frc_folds(model, torque, raw_path.parent)
            raw[f"frc_{torque:g}"] = {"wall_s": wall, "cpu_s": cpu, "folds": folds, "load_average": load}
            save()
    if with_ladder and "ladder" not in raw:
        raw["ladder"] = ladder(model, raw_path.parent / "frc_500.nc", LADDER_TORQUES, LADDER_DTORQUE)
        save()
    return raw


#: the fold curves followed from `frc`'s folds at 500 N m (the first torque of the list) over these torques
LADDER_TORQUES, LADDER_DTORQUE = (500.0, 1500.0), 250.0


def compare(raw: dict, ds) -> dict:
    rows = dict(raw)
    lad = raw.get("ladder", [])
    rows["curves"] = [{"curve": int(k), "kind": str(ds["curve_kind"].values[k]),
                       "low": str(ds["curve_stop_low"].values[k]), "high": str(ds["curve_stop_high"].values[k])}
                      for k in ds["curve_id"].values]
    for torque in (500.0, 1500.0):
        key = f"frc_{torque:g}"
        if key not in raw:
            continue
        rows[key] = dict(raw[key], folds=[{"rpm": f, "nearest_fold_curve_rpm": nearest(ds, torque, "fold", f, lad)}
                                          for f in raw[key]["folds"]])
    for d in ("up", "down"):
        rows[f"jumps_1000_{d}"] = [{"rpm": j, "nearest_fold_curve_rpm": nearest(ds, 1000.0, "fold", j, lad)}
                                   for j in raw[f"jumps_1000_{d}"]]
    for torque in (300.0, 1000.0, 1800.0):
        g = dict(raw[f"grazing_{torque:g}"])
        g["nearest_grazing_curve_rpm"] = nearest(ds, torque, "grazing", g["first_separation_rpm"])
        rows[f"grazing_{torque:g}"] = g
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="results/folds_bench")
    ap.add_argument("--frc-torques", default="500,1500", help="torques (N m) at which frc runs alone, a,b "
                    "(default 500,1500; the fold ladder starts from the first)")
    ap.add_argument("--skip-map", action="store_true",
                    help="do not run the map: wait for --out/folds.nc and folds.log (its output) from a run of gearcore folds")
    ap.add_argument("--ladder", action="store_true",
                    help=f"also follow frc's folds at the first --frc-torques torque over {LADDER_TORQUES[0]:g}-"
                         f"{LADDER_TORQUES[1]:g} N m in steps of {LADDER_DTORQUE:g} N m, apart from the map")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = gearcore.load_model("chen2014", CASE)
    frc_torques = tuple(float(t) for t in args.frc_torques.split(",") if t)
    load_start = os.getloadavg()
    if args.skip_map:
        raw = compute(model, out / "raw.json", frc_torques, args.ladder)
        log = out / "folds.log"
        while not (log.exists() and "wrote" in log.read_text()):
            time.sleep(10)
    else:
        map_wall = timed_cli(["folds", "chen2014", "--rpm", "800:2500", "--torque", "200:2000", *SETS,
                              "--out", str(out)], out / "folds.log")
        raw = compute(model, out / "raw.json", frc_torques, args.ladder)
    import xarray as xr

    with xr.open_dataset(out / "folds.nc") as f:
        ds = f.load()
    rows = compare(raw, ds)
    rows["load_average_at_start"], rows["load_average_at_end"] = load_start, os.getloadavg()
    if (out / "folds.log").exists():
        text = (out / "folds.log").read_text().split("\tCommand being timed")[0]  # without /usr/bin/time -v's report
        rows["map_summary"] = "\n".join(line for line in text.splitlines() if "load average:" not in line)
        import re

        up = re.findall(r"load average: ([\d.]+), ([\d.]+), ([\d.]+)", text)
        if up:  # an uptime line after the map's output
            rows["map_load"] = f"load averages {', '.join(up[-1])} (1, 5, 15 min) as it ended"
        found = re.search(r"in (\d+) s wall, (\d+) s CPU", text)
        if found:
            rows["map_wall_s"], rows["map_cpu_s"] = float(found.group(1)), float(found.group(2))
    if not args.skip_map:
        rows["map_wall_s"] = map_wall
    (out / "folds_bench.json").write_text(json.dumps(rows, indent=1, default=float))
    figure(raw, ds, HERE.parent / "docs" / "figures" / "folds_chen2014_n1.0.png")
    write_results(rows, HERE / "folds_results.md")
    print(json.dumps(rows, indent=1, default=float))
    return 0


def figure(raw: dict, ds, path: Path) -> None:
    """The docs' figure: the map as `gearcore folds` draws it (its curves, the stable-response
    shading, its check sweeps' jumps) with the jumps of the 5 rpm sweeps at 1000 N m added."""
    import xarray as xr

    from gearcore.dynamics.figures import plot_fold_map

    extra = [(j, 1000.0, d) for d in ("up", "down") for j in raw[f"jumps_1000_{d}"]]
    both = ds.drop_dims("jump").assign(
        jump_rpm=("jump", np.append(ds["jump_rpm"].values, [j[0] for j in extra])),
        jump_torque=("jump", np.append(ds["jump_torque"].values, [j[1] for j in extra])),
        jump_direction=("jump", np.append(ds["jump_direction"].values.astype(str), [j[2] for j in extra])))
    seeds = ", ".join(f"{t:g}" for t in np.atleast_1d(ds.attrs["seed_torques"]))
    plot_fold_map(both, path, title=f"chen2014, n = 1.0, xi = 0.03: folds and grazing over speed and torque "
                                    f"(seeded at {seeds} N m)")


def _load(value: float | None) -> str:
    return "load average not recorded" if value is None else f"load average {value:.1f} at its start"


def _fmt(c: float | None) -> str:
    return "—" if c is None else f"{c:.2f}"


def _dist(c: float | None, ref: float) -> str:
    return "—" if c is None else f"{abs(c - ref):.2f}"


def write_results(rows: dict, path: Path) -> None:
    lines = ["# gearcore folds: checks of the fold/grazing map (bench/folds_bench.py)", "",
             "chen2014 with mesh.exponent = 1.0, mesh.damping_ratio = 0.03, 800–2500 rpm, 200–2000 N·m; "
             f"load average {rows['load_average_at_start'][0]:.1f} at the start of the bench, "
             f"{rows['load_average_at_end'][0]:.1f} at its end (two cores, shared)"
             + (f"; the map ran on its own before (`--skip-map`): {rows['map_load']}." if rows.get("map_load") else "."),
             ""]
    if "map_wall_s" in rows:
        cpu = f", {rows['map_cpu_s']:.0f} s CPU (user + sys, all threads)" if "map_cpu_s" in rows else ""
        lines += [f"- `gearcore folds` wall time: {rows['map_wall_s']:.0f} s{cpu} (target 600 s wall on two free cores).", ""]
    if "map_summary" in rows:
        lines += ["```", "$ gearcore folds chen2014 --rpm 800:2500 --torque 200:2000 --set mesh.exponent=1.0 "
                  "--set mesh.damping_ratio=0.03 --out results/folds", rows["map_summary"].strip(), "```", ""]
    lines += ["| curve | kind | low end | high end |", "|---|---|---|---|"]
    lines += [f"| {c['curve']} | {c['kind']} | {c['low']} | {c['high']} |" for c in rows["curves"]]
    if rows.get("ladder"):
        lines += ["", f"Fold curves followed from `frc`'s folds at 500 N·m over {LADDER_TORQUES[0]:g}–{LADDER_TORQUES[1]:g} "
                  f"N·m in steps of up to {LADDER_DTORQUE:g} N·m (torque N·m: speed rpm; `*`: a corner, the fold lies at grazing):", "",
                  "| seed, rpm | fold curve | low end | high end | CPU s |", "|---|---|---|---|---|"]
        for c in rows["ladder"]:
            if "error" in c:
                lines.append(f"| {c['seed_rpm']:.2f} | not located: {c['error']} | | | |")
                continue
            pts = " · ".join(f"{t:g}: {r:.2f}{'*' if corner else ''}" for t, r, _, _, corner in c["points"])
            lines.append(f"| {c['seed_rpm']:.2f} | {pts} | {c['low']} | {c['high']} | {c['cpu_s']:.0f} |")
    for torque in ("500", "1500"):
        key = f"frc_{torque}"
        if key in rows:
            lines += ["", f"Folds of `frc` at {torque} N·m alone ({rows[key]['wall_s']:.0f} s wall, {rows[key]['cpu_s']:.0f} s "
                      f"CPU, {_load(rows[key].get('load_average'))}) and the nearest fold curve:", "",
                      "| frc fold, rpm | fold curve, rpm | distance, rpm |", "|---|---|---|"]
            for f in rows[key]["folds"]:
                c = f["nearest_fold_curve_rpm"]
                lines.append(f"| {f['rpm']:.2f} | {_fmt(c)} | {_dist(c, f['rpm'])} |")
    for d in ("up", "down"):
        lines += ["", f"Jumps of the {d} sweep at 1000 N·m in 5 rpm steps (midpoints) and the nearest fold curve:", "",
                  "| jump, rpm | fold curve, rpm | distance, rpm |", "|---|---|---|"]
        for j in rows[f"jumps_1000_{d}"]:
            c = j["nearest_fold_curve_rpm"]
            lines.append(f"| {j['rpm']:.1f} | {_fmt(c)} | {_dist(c, j['rpm'])} |")
    lines += ["", "First drive-flank separation of an up sweep (0.5 rpm steps near the onset of a 5 rpm sweep) and the "
              "nearest grazing curve:", "", "| torque, N·m | first separation, rpm | grazing curve, rpm | distance, rpm |",
              "|---|---|---|---|"]
    for torque in ("300", "1000", "1800"):
        g = rows[f"grazing_{torque}"]
        c = g["nearest_grazing_curve_rpm"]
        lines.append(f"| {torque} | {g['first_separation_rpm']:.1f} | {_fmt(c)} | {_dist(c, g['first_separation_rpm'])} |")
    p = rows["period_doubling"]
    lines += ["", f"Period-doubled branch (mesh-forced case of tests/python/test_dynamics.py, 100 N·m): born at "
              f"{p['pd_rpm']:.3f} rpm, followed over {p['rpm_range'][0]:.1f}–{p['rpm_range'][1]:.1f} rpm "
              f"({p['points']} points, {p['stable_points']} stable; {p['stop_reason']}); `simulate` over two forcing "
              f"periods from each point's state: DF within {p['max_df_rel_diff']:.1e} (relative), state within "
              f"{p['max_state_diff']:.1e}; {p['wall_s']:.0f} s.",
              ""]
    if "frc_500" in rows:
        f = rows["frc_500"]
        lines += [f"- `frc` at 500 N·m (frequency_response with `gearcore frc`'s defaults): {f['wall_s']:.0f} s wall, "
                  f"{f['cpu_s']:.0f} s CPU on the shared machine (target: 60 s wall on two free cores, i.e. at most "
                  "120 s CPU).", ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    raise SystemExit(main())
