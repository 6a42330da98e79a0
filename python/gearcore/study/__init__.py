"""The seed paper's study as one command (``gearcore reproduce``) and sweeps of one's own gear pair
(``gearcore sweep``): dataset, figures and a report comparing, point by point, what the paper states
with what gearcore computes."""
from __future__ import annotations

import json
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .. import analysis
from ..io_atomic import write_text_atomic
from ..model import Model, load_model
from ..simulate import simulate
from ..sweep import sweep, to_csv, to_netcdf
from . import figures
from .reading_runs import Reading, default_readings, readings
from .paper import (EXP, HYSTERESIS_XI, PAPER_FPT_UM, STUDY_RTOL, Comparison, comparison_table,
                    compare_with_paper)

def figures_for_sweep(ds: xr.Dataset, model: Model, out: Path, accuracy_C: float | None) -> list[Path]:
    """The study's figures of a sweep dataset (DF against speed per torque, order amplitudes as lines
    and colour maps, harmonic ratios between the loads) written into ``out``; ``accuracy_C`` is the
    ISO accuracy class (dimensionless, eq 31) whose Kv curve the DF figures draw, or None."""
    made: list[Path] = []
    exps = ds[EXP].values if EXP in ds.dims else [None]
    for t in ds["torque"].values:
        made.append(figures.df_vs_speed(ds, model, float(t), out / f"df_{t:g}Nm.png", accuracy_C))
        for n in exps:
            tag = f"n{n:g}_" if n is not None else ""
            made.append(figures.order_lines(ds, float(t), n, out / f"orders_{tag}{t:g}Nm.png"))
            made.append(figures.order_map(ds, float(t), n, out / f"order_map_{tag}{t:g}Nm.png"))
    if ds["torque"].size >= 2:
        made.append(figures.harmonic_ratios(ds, float(ds["torque"].max()), float(ds["torque"].min()),
                                            out / "harmonic_ratios.png"))
    return made


def reproduce(out: Path, points: int = 300, workers: int | None = None, progress: bool | None = None,
              hysteresis_points: int = 31) -> dict[str, Any]:
    """The seed's sections 4.1-4.3 on the chen2014 preset: n = 1.5 and 1.0, 5000 and 500 N m,
    50-3000 rpm; writes figures, study.nc, study.csv and report.md into ``out``.

    ``points``: the number of speeds, evenly spaced over 50-3000 rpm; ``hysteresis_points``: the
    number of speeds of the up and down continuation sweeps (2000-2600 rpm)."""
    t_start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    model = load_model("chen2014")
    rpm = np.linspace(50.0, 3000.0, points)
    # rtol 1e-8 keeps DF within 1e-6 of converged at every point of the 32-point accuracy grid (bench --grid)
    ds = sweep(model, rpm, [500.0, 5000.0], {EXP: [1.5, 1.0]}, workers=workers, progress=progress,
               rtol=STUDY_RTOL, atol=STUDY_RTOL * 1e-2)
    t_sweep = time.perf_counter() - t_start
    hyst = np.linspace(2000.0, 2600.0, hysteresis_points)
    # the continuation sweeps and the traces integrate in C++ without the GIL while this thread
    # draws the figures of the main sweep
    with ThreadPoolExecutor(max_workers=3) as side:
        jobs = _side_runs(side, model, hyst, workers, progress)
        made = _study_figures(ds, model, out)
        to_netcdf(ds, out / "study.nc")
        to_csv(ds, out / "study.csv")
        up, down, traces = (jobs[k].result() for k in ("up", "down", "traces"))
    made.append(figures.time_traces(traces, out / "traces.png"))
    made.append(figures.up_down_overlay(up, down, out / "updown_n1.0_500Nm.png",
                                        f"n = 1.0, 500 N m, xi = {HYSTERESIS_XI}: continuation up and down"))
    diff = np.abs(up["df"].values.ravel() - down["df"].values.ravel())
    acc = analysis.accuracy_class(model["gear.teeth"][0], model["gear.module_mm"], PAPER_FPT_UM)
    rows = compare_with_paper(ds, model)
    wall = time.perf_counter() - t_start
    report = _report(ds, model, rows, acc, t_sweep, wall, hyst, diff, made, out)
    write_text_atomic(out / "report.md", report)
    summary = {"points": int(ds["status"].size), "failed": int((ds["status"] == 1).sum()),
               "sweep_s": t_sweep, "wall_s": wall, "agree": int(sum(r.agrees for r in rows)), "checks": len(rows),
               "files": sorted(p.name for p in out.iterdir())}
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _side_runs(pool: ThreadPoolExecutor, model: Model, hyst: np.ndarray, workers: int | None,
               progress: bool | None) -> dict[str, Future]:
    """The continuation sweeps at light load with n = 1.0 (at the preset's xi = 0.07 up and down agree
    over 450-3000 rpm, searched; with xi = 0.03 the primary resonance region holds coexisting
    branches) and the three time traces, started on ``pool``."""
    m1 = model.with_overrides({EXP: 1.0, "mesh.damping_ratio": HYSTERESIS_XI})
    return {mode: pool.submit(sweep, m1, hyst, [500.0], mode=mode, workers=workers, progress=progress)
            for mode in ("up", "down")} | {
        "traces": pool.submit(lambda: [simulate(model, 600.0, 5000.0), simulate(model, 2400.0, 5000.0),
                                       simulate(model.with_overrides({EXP: 1.0}), 800.0, 500.0)])}


def _study_figures(ds: xr.Dataset, model: Model, out: Path) -> list[Path]:
    """Figs 4, 6-15 of the paper from the study's sweep ``ds``, written into ``out``."""
    acc = analysis.accuracy_class(model["gear.teeth"][0], model["gear.module_mm"], PAPER_FPT_UM)
    made = [figures.kv_curves(out / "fig04_kv_curves.png")]
    names = {(5000.0, 1.5): "fig06", (500.0, 1.5): "fig07", (5000.0, 1.0): "fig11", (500.0, 1.0): "fig12"}
    orders = {(5000.0, 1.5): "fig08", (500.0, 1.5): "fig09", (5000.0, 1.0): "fig13", (500.0, 1.0): "fig14"}
    for (t, n), fig in names.items():
        made.append(figures.df_vs_speed(ds.sel({EXP: [n]}), model, t, out / f"{fig}_df_n{n:g}_{t:g}Nm.png", acc.C))
        made.append(figures.order_lines(ds, t, n, out / f"{orders[(t, n)]}_orders_n{n:g}_{t:g}Nm.png"))
        made.append(figures.order_map(ds, t, n, out / f"map_orders_n{n:g}_{t:g}Nm.png"))
    for t in (5000.0, 500.0):
        made.append(figures.df_vs_speed(ds, model, t, out / f"df_both_n_{t:g}Nm.png", acc.C))
    made.append(figures.harmonic_ratios(ds.sel({EXP: [1.5]}), 5000.0, 500.0, out / "fig10_ratios_n1.5.png"))
    made.append(figures.harmonic_ratios(ds.sel({EXP: [1.0]}), 5000.0, 500.0, out / "fig15_ratios_n1.0.png"))
    return made


def _report(ds, model, rows, acc, t_sweep, wall, hyst, diff, made, out: Path) -> str:
    agree = sum(r.agrees for r in rows)
    geo = model.geometry
    jump = int(np.argmax(diff))
    lines = [
        "# gearcore reproduce: Chen, Tang & Wu (2014) on the chen2014 preset", "",
        f"{ds['status'].size} operating points (n = 1.5 and 1.0; 500 and 5000 N m; {ds['rpm'].size} speeds "
        f"{ds['rpm'].values.min():g}-{ds['rpm'].values.max():g} rpm), {int((ds['status'] == 1).sum())} failed; "
        f"sweep {t_sweep:.1f} s, whole study {wall:.1f} s.", "",
        f"Model: z = {model['gear.teeth']}, m = {model['gear.module_mm']} mm, contact ratio "
        f"{geo['contact_ratio']:.4f}, me = {geo['equivalent_mass_kg']} kg (Table 2 gives "
        f"{geo['derived_equivalent_mass_kg']:.4f}), fn = {geo['natural_frequency_hz']:.1f} Hz; DF is the true maximum "
        f"of the continuous contact force over one revolution after the transient.", "",
        f"## Comparison with the paper ({agree} of {len(rows)} agree)", "",
        comparison_table(rows), "",
        "Where gearcore differs, the model was not tuned to agree: the table states the computed figure and the "
        "likely reason.", "",
        f"## Continuation sweeps (n = 1.0, 500 N m, xi lowered to {HYSTERESIS_XI})", "",
        "At the preset's xi = 0.07 the up and down sweeps agree everywhere searched (450-3000 rpm, "
        "differences < 3e-6); with lighter damping the primary resonance region holds two branches.", "",
        f"Up and down sweeps over {hyst.min():g}-{hyst.max():g} rpm ({hyst.size} speeds): the largest DF difference "
        f"between the branches is {diff[jump]:.3f} at {hyst[jump]:.0f} rpm"
        + (" - coexisting solutions (a jump)." if diff[jump] > 0.01 else " - no coexisting solutions found here."), "",
        "## Figures", "",
    ]
    for p in made:
        lines.append(f"- [{p.name}]({p.name})")
    lines += ["", "![DF at 5000 N m](df_both_n_5000Nm.png)", "", "![DF at 500 N m](df_both_n_500Nm.png)", ""]
    return "\n".join(lines)


__all__ = ["Comparison", "Reading", "compare_with_paper", "comparison_table", "default_readings", "figures_for_sweep",
           "readings", "reproduce"]
