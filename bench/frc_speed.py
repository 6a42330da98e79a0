"""Where `gearcore frc`'s time goes on the issue's case: one run of the CLI (chen2014, n = 1.0,
xi = 0.03, 800-2500 rpm, 500 N m or --torque, its defaults), its CPU time (user + sys, all threads) and wall
time, and the revolution-map work by stage, counted in revolutions integrated (every shooting
segment of the revolution once; a Jacobian by forward differences is n + 1 = 3 of them, by central
ones 6; a variational one is one revolution with the variational equations, unless the
evaluation at its states had them, the parameter's column included for the speed or the torque
as the parameter: else 1 (forward) or 2 (central) more for that column).
``--jacobian differences`` runs the finite-difference Jacobians for comparison.

    nice -n 10 .venv/bin/python bench/frc_speed.py --out /tmp/frc_speed   # ~3-4 min on two shared cores

Writes bench/frc_speed_results.md and the run's frc.nc, frc.csv, frc.png under --out. Compare two
runs' branches with bench/frc_compare.py.
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import io
import os
import platform
import resource
import subprocess
import time
import traceback
from pathlib import Path
from typing import Any

from gearcore.cli import main as gearcore_main
from gearcore.dynamics import flow_map

HERE = Path(__file__).resolve().parent
ARGS = ["chen2014", "--rpm", "800:2500", "--set", "mesh.exponent=1.0", "--set", "mesh.damping_ratio=0.03"]
#: the callers that name a stage, innermost last
STAGES = ("newton", "orbit_at", "solve", "advance", "correct", "locate")


def _stage() -> str:
    names = {f.name for f in traceback.extract_stack()}
    return "/".join(n for n in reversed(STAGES) if n in names) or "other"


#: wall time (s) that callers spent waiting on FlowMap's parallel evaluations and Jacobians
PARALLEL_WALL = [0.0]


def counted() -> tuple[collections.Counter, Any]:
    """Patch FlowMap so that every evaluation and Jacobian adds its revolutions to a counter keyed
    by (kind, stage), and its wall time to PARALLEL_WALL; returns the counter and a function that
    undoes the patch."""
    counts: collections.Counter = collections.Counter()
    evaluate, shifted = flow_map.FlowMap.evaluate, flow_map.FlowMap.shifted_images
    variational = flow_map.FlowMap._variational_jacobian

    def ev(self, states, value, tolerance_factor=1.0, with_jacobian=False):
        kind = "evaluation, CVODE tolerances x100" if tolerance_factor != 1.0 else "evaluation"
        if with_jacobian and self.variational:
            kind += ", with the variational equations"
        counts[(kind, _stage())] += 1
        t = time.perf_counter()
        try:
            return evaluate(self, states, value, tolerance_factor, with_jacobian)
        finally:
            PARALLEL_WALL[0] += time.perf_counter() - t

    def var(self, states, value, scale, with_param, base, forward):
        in_core = with_param and self.variational_param
        if base is None or any(v.state_jacobian is None or in_core and v.param_derivative is None for v in base):
            counts[("Jacobian, variational equations", _stage())] += 1
        if with_param and not in_core:
            kind = "Jacobian, parameter column, " + ("forward" if forward else "central")
            counts[(kind, _stage())] += 1 if forward else 2
        t = time.perf_counter()
        try:
            return variational(self, states, value, scale, with_param, base, forward)
        finally:
            PARALLEL_WALL[0] += time.perf_counter() - t

    def sh(self, states, value, signs, state_steps, param_step, with_param=True):
        kind = "Jacobian, forward differences" if len(signs) == 1 else "Jacobian, central differences"
        counts[(kind, _stage())] += len(signs) * (self.size + int(with_param))
        t = time.perf_counter()
        try:
            return shifted(self, states, value, signs, state_steps, param_step, with_param)
        finally:
            PARALLEL_WALL[0] += time.perf_counter() - t

    flow_map.FlowMap.evaluate, flow_map.FlowMap.shifted_images = ev, sh
    flow_map.FlowMap._variational_jacobian = var

    def undo() -> None:
        flow_map.FlowMap.evaluate, flow_map.FlowMap.shifted_images = evaluate, shifted
        flow_map.FlowMap._variational_jacobian = variational

    return counts, undo


def cpu_s() -> float:
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="/tmp/frc_speed", help="folder for the run's frc.nc, frc.csv, frc.png")
    ap.add_argument("--results", default=str(HERE / "frc_speed_results.md"))
    ap.add_argument("--torque", default="500", help="pinion torque, N m (default 500: the issue's case)")
    ap.add_argument("--rtol", default=None, help="CVODE relative tolerance (default: gearcore frc's)")
    ap.add_argument("--jacobian", default=None, help="gearcore frc's --jacobian (default: its own)")
    args = ap.parse_args()
    cli = [*ARGS, "--torque", args.torque, *(["--rtol", args.rtol] if args.rtol else []),
           *(["--jacobian", args.jacobian] if args.jacobian else [])]
    counts, undo = counted()
    load = os.getloadavg()
    c0, t0 = cpu_s(), time.perf_counter()
    text = io.StringIO()
    try:
        with contextlib.redirect_stdout(text):
            rc = gearcore_main(["frc", *cli, "--out", args.out])
    finally:
        undo()
    cpu, wall = cpu_s() - c0, time.perf_counter() - t0
    if rc != 0:
        raise SystemExit(f"gearcore frc failed (exit {rc}):\n{text.getvalue()}")
    total = sum(counts.values())
    by_kind: collections.Counter = collections.Counter()
    for (kind, _), v in counts.items():
        by_kind[kind] += v
    summary = [line for line in text.getvalue().splitlines() if "grazing " not in line]
    lines = ["# `gearcore frc` on the issue's case: time and revolution-map work by stage (bench/frc_speed.py)", "",
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, commit {commit()}, {platform.node()} "
             f"({os.cpu_count()} cores, shared), load average "
             f"{load[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; run under the caller's nice level.", "",
             f"- CPU time (user + sys, all threads): **{cpu:.0f} s**; wall time {wall:.0f} s "
             f"(CPU / wall = {cpu / wall:.2f} cores).",
             f"- Revolutions integrated: **{total}** ({cpu / total * 1000:.0f} ms CPU each, the rest of the run included).",
             f"- Wall time waiting on the map's parallel evaluations and Jacobians: {PARALLEL_WALL[0]:.0f} s; "
             f"the rest, {wall - PARALLEL_WALL[0]:.0f} s, is the up and down sweeps (two threads) and the serial "
             "work between evaluations (the corrector's linear algebra, multipliers, bookkeeping, output).",
             "", "| work | revolutions | share |", "|---|---|---|"]
    lines += [f"| {k} | {v} | {100 * v / total:.1f} % |" for k, v in by_kind.most_common()]
    lines += ["", "By stage (the innermost caller last: `solve` is the corrector, `advance` a new point's Jacobians, "
              "`orbit_at` central differences at a point, `locate` closing in on a bifurcation):", "",
              "| work | stage | revolutions |", "|---|---|---|"]
    lines += [f"| {k} | {s} | {v} |" for (k, s), v in counts.most_common()]
    lines += ["", "```", f"$ gearcore frc {' '.join(cli)} --out {args.out}", *summary, "```", ""]
    Path(args.results).write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
