"""Where `gearcore folds`' time goes: one run of `fold_map` on the issue's case (chen2014, n = 1.0,
xi = 0.03, 800-2500 rpm), by default over a narrower torque range, its CPU time (user + sys, all
threads) and wall time by stage, and the revolutions of the shooting map integrated in each
(counted as in bench/frc_speed.py: every shooting segment of a revolution once).

The stages are the map's own steps, which run one after another in the calling thread (each with
its parallel evaluations on the pool): the seed `frc`, the check sweeps (`simulate` runs, not the
shooting map: counted in runs), locating each fold at the seed torque, the fold curves' marches at
each torque step (`locate_fold` inside `fold_curve`), their first-order moves (the state
sensitivities at the approach orbit), the grazing roots at the seed and along the grazing curves.
CPU time is the process's (getrusage) over each stage, exclusive of the stages nested in it.

    nice -n 10 .venv/bin/python bench/folds_profile.py --torque 900:1300 --check-torques 1100   # ~10 min

Writes bench/folds_profile_results.md (or --results).
"""
from __future__ import annotations

import argparse
import collections
import functools
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Callable

import gearcore
import importlib

fold_curves, fold_map, frequency_response, grazing = (
    importlib.import_module(f"gearcore.dynamics.{m}") for m in ("fold_curves", "fold_map", "frequency_response", "grazing"))

sys.path.insert(0, str(Path(__file__).resolve().parent))
from frc_speed import commit, counted, cpu_s  # noqa: E402  (the frc bench's revolution counter)

HERE = Path(__file__).resolve().parent
CASE = {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03}

#: the stage a wrapped call is, given the stages it runs inside (innermost last)
_ACTIVE: list[str] = []
CPU: collections.Counter = collections.Counter()
WALL: collections.Counter = collections.Counter()
CALLS: collections.Counter = collections.Counter()
#: per call of the root and march stages: (stage, torque N m, start rpm, result or error, CPU s, revolutions)
CALL_LOG: list[tuple[str, float, float, str, float, int]] = []
REVOLUTIONS = [0]


def _name(fn: str) -> str:
    inside = set(_ACTIVE)
    if fn == "locate_fold":
        return "fold curves: march through the turn (locate_fold)" if "fold_curve" in inside else \
            "fold seeds: locate at the seed torque (locate_fold)"
    if fn == "grazing_at_torque":
        return "grazing curves: roots (grazing_at_torque)" if "grazing_curve" in inside else \
            "grazing seeds: roots at the seed torque (grazing_at_torque)"
    return {"frequency_response": "seed frc (frequency_response)",
            "_check_sweeps": "check sweeps (simulate, up and down)",
            "_state_sensitivities": "fold curves: first-order move dY/dT, dY/drpm (_state_sensitivities)",
            "fold_curve": "fold curves: the rest (fold_curve)",
            "grazing_curve": "grazing curves: the rest (grazing_curve)",
            "fold_map": "the rest (fold_map: counts, dataset)"}[fn]


def timed(fn: Callable[..., Any], key: str) -> Callable[..., Any]:
    """``fn`` with its CPU and wall time (exclusive of the timed calls inside it) added to its stage."""
    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        stage = _name(key)
        CALLS[stage] += 1
        _ACTIVE.append(key)
        c0, t0, r0 = cpu_s(), time.perf_counter(), REVOLUTIONS[0]
        inner_c, inner_t = sum(CPU.values()), sum(WALL.values())
        outcome = "?"
        try:
            out = fn(*args, **kwargs)
            outcome = f"{out.rpm:.2f} rpm" if isinstance(getattr(out, "rpm", None), float) else "done"
            return out
        except Exception as e:
            outcome = f"{type(e).__name__}: {str(e)[:90]}"
            raise
        finally:
            if key in ("locate_fold", "grazing_at_torque"):
                CALL_LOG.append((stage, float(args[1]), float(args[3] if key == "locate_fold" else args[2]), outcome,
                                 cpu_s() - c0, REVOLUTIONS[0] - r0))
            _ACTIVE.pop()
            CPU[stage] += (cpu_s() - c0) - (sum(CPU.values()) - inner_c)
            WALL[stage] += (time.perf_counter() - t0) - (sum(WALL.values()) - inner_t)
    return wrapper


def patch() -> None:
    """Wrap the stages where the map and its helpers call them (they import the names directly)."""
    for module, names in ((fold_map, ("frequency_response", "_check_sweeps", "locate_fold", "fold_curve",
                                      "grazing_at_torque", "grazing_curve")),
                          (fold_curves, ("locate_fold", "_state_sensitivities")),
                          (grazing, ("grazing_at_torque",))):
        for n in names:
            setattr(module, n, timed(getattr(module, n), n))


def stage_of_stack() -> str:
    return _name(_ACTIVE[-1]) if _ACTIVE else "other"


SIMULATIONS: collections.Counter = collections.Counter()


def count_sweeps() -> None:
    sim = frequency_response.simulate

    def counted_simulate(*args: Any, **kwargs: Any) -> Any:
        SIMULATIONS[stage_of_stack()] += 1
        return sim(*args, **kwargs)
    frequency_response.simulate = counted_simulate


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--torque", default="900:1300", help="torque range, N m (lo:hi)")
    ap.add_argument("--rpm", default="800:2500", help="speed range, rev/min (lo:hi)")
    ap.add_argument("--seed-torque", type=float, default=1100.0, help="seed torque, N m")
    ap.add_argument("--seeds", type=int, default=1,
                    help="seed frequency responses (default 1, as in folds_profile_results.md; the map's default is 2)")
    ap.add_argument("--check-torques", default="1100", help="check sweep torques, N m (a,b,...)")
    ap.add_argument("--dtorque", type=float, default=100.0, help="largest torque step, N m")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--curve-workers", type=int, default=1,
                    help="curves followed at once (default 1: the stages' CPU times need them one after another)")
    ap.add_argument("--frc-cache", default=None, help="NetCDF file of the seed frc (read if present, else written; "
                    "_<torque> added to its name for each seed torque)")
    ap.add_argument("--results", default=str(HERE / "folds_profile_results.md"))
    args = ap.parse_args()
    model = gearcore.load_model("chen2014", CASE)
    patch()
    count_sweeps()
    fm = timed(fold_map.fold_map, "fold_map")
    counts, undo = counted()
    from frc_speed import _stage as inner_stage

    # revolutions keyed by the map's stage (the frc bench's own stage inside it)
    import frc_speed

    def stage() -> str:
        REVOLUTIONS[0] += 1  # called once per counted evaluation or Jacobian
        return f"{stage_of_stack()} | {inner_stage()}"
    frc_speed._stage = stage
    if args.frc_cache:  # the seed frc from a file written by an earlier run (its CPU then not in the figures)
        from gearcore.dynamics.branch import open_branch, to_netcdf

        frc = fold_map.frequency_response

        def cached(*a: Any, **k: Any) -> Any:
            cache = Path(args.frc_cache.replace(".nc", f"_{float(a[2]):g}.nc"))  # one file per seed torque
            if cache.exists():
                return open_branch(cache), {}
            branch, sweeps = frc(*a, **k)
            to_netcdf(branch, cache)
            return branch, sweeps
        fold_map.frequency_response = cached
    load = os.getloadavg()
    c0, t0 = cpu_s(), time.perf_counter()
    lo_r, hi_r = (float(v) for v in args.rpm.split(":"))
    lo_t, hi_t = (float(v) for v in args.torque.split(":"))
    try:
        ds = fm(model, (lo_r, hi_r), (lo_t, hi_t), seed_torque=args.seed_torque, seed_count=args.seeds,
                check_torques=[float(t) for t in args.check_torques.split(",") if t], dtorque=args.dtorque,
                workers=args.workers, curve_workers=args.curve_workers, progress=False)
    finally:
        undo()
    cpu, wall = cpu_s() - c0, time.perf_counter() - t0
    revs: collections.Counter = collections.Counter()
    for (_, stage), v in counts.items():
        revs[stage.split(" | ")[0]] += v
    total = sum(revs.values())
    lines = ["# Where `gearcore folds`' time goes (bench/folds_profile.py)", "",
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, commit {commit()}, {platform.node()} "
             f"({os.cpu_count()} cores, shared), load average {load[0]:.1f} at the start, "
             f"{os.getloadavg()[0]:.1f} at the end; run under the caller's nice level.", "",
             f"chen2014, n = 1.0, xi = 0.03, {args.rpm} rpm, {args.torque} N·m, seed {args.seed_torque:g} N·m, "
             f"check sweeps at {args.check_torques} N·m, torque steps up to {args.dtorque:g} N·m, "
             f"{args.workers} workers.", "",
             f"- CPU time (user + sys, all threads): **{cpu:.0f} s**; wall time {wall:.0f} s "
             f"(CPU / wall = {cpu / wall:.2f} cores).",
             *([f"- The seed frc read from {Path(args.frc_cache).name}, written by an earlier run: its time is not in "
                "these figures (`bench/frc_speed.py` measures it)."] if args.frc_cache else []),
             f"- Wall time waiting on the shooting map's parallel evaluations and Jacobians (each evaluation's "
             f"segments on the {args.workers} workers): {frc_speed.PARALLEL_WALL[0]:.0f} s of {wall:.0f} s"
             + (" (the curves one after another)." if args.curve_workers == 1 else
                f" (summed over the {args.curve_workers} curves followed at once)."),
             f"- Revolutions of the shooting map integrated: **{total}**; `simulate` runs of the check sweeps: "
             f"{sum(SIMULATIONS.values())}.", "",
             "| stage | calls | CPU s | share | wall s | revolutions | CPU ms / revolution |", "|---|---|---|---|---|---|---|"]
    for stage, c in CPU.most_common():
        r = revs.get(stage, 0)
        per = f"{1000 * c / r:.0f}" if r else "—"
        lines.append(f"| {stage} | {CALLS[stage]} | {c:.0f} | {100 * c / cpu:.0f} % | {WALL[stage]:.0f} | "
                     f"{r or SIMULATIONS.get(stage, 0) and f'{SIMULATIONS[stage]} runs'} | {per} |")
    lines += ["", "Revolutions by stage and kind (the frc bench's inner stage after the bar):", "",
              "| work | stage | revolutions |", "|---|---|---|"]
    lines += [f"| {k} | {s} | {v} |" for (k, s), v in counts.most_common()]
    lines += ["", "Calls (stage, torque N·m, start rpm, result, CPU s, evaluations and Jacobians counted):", "",
              "| stage | torque | start rpm | result | CPU s | counted |", "|---|---|---|---|---|---|"]
    lines += [f"| {a} | {b:g} | {c:.2f} | {d} | {e:.1f} | {f} |" for a, b, c, d, e, f in CALL_LOG]
    lines += ["", "Curves:", "", "| curve | kind | points | low end | high end |", "|---|---|---|---|---|"]
    for k in ds["curve_id"].values:
        sel = ds["curve"].values == k
        pts = " · ".join(f"{t:g}: {r:.2f}" for t, r in zip(ds["torque"].values[sel], ds["rpm"].values[sel]))
        lines.append(f"| {k} | {ds['curve_kind'].values[k]} | {pts} | {ds['curve_stop_low'].values[k][:80]} | "
                     f"{ds['curve_stop_high'].values[k][:80]} |")
    lines.append("")
    Path(args.results).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
