"""The map of jumps over speed and torque: fold and grazing curves, the number of stable responses
between them, and the jumps of up and down sweeps at a few loads as a check.

The frequency response (:func:`frequency_response`) at a few seed torques gives the folds and the
grazings of its branch: first at one torque (default the middle of the range), then at the middle
of the widest stretch of the range without a seed, as many as asked (:func:`seed_torques`): there
may lie folds that reach no other seed (born at a cusp, or leaving the speed range, in between). Each fold and grazing found is located afresh (:func:`locate_fold`,
:func:`grazing_at_torque`) and followed over the torque range (:func:`fold_curve`,
:func:`grazing_curve`), except where a curve followed from an earlier seed already passes it at that
torque. The curves independent of each other are followed at once (each waits on its own
evaluations, whose segments share one pool of threads: two keep the pool busy while either does its
serial work). The number of stable periodic responses changes by one across a fold curve (a
saddle-node: a stable orbit and a saddle meet there), so it is counted from the branch at a seed
torque and carried to the other torques by the fold curves: S(rpm, T) = C + sum over folds of [rpm on
the side where the fold's pair exists], with C fixed by the seed's branch; each torque takes the
nearest seed at which every fold curve is known where it is known at that torque
(:func:`stable_count`). Beyond the end of a fold curve at a cusp or at grazing its speed is frozen at
the end's; beyond an end where it was lost the curve is not known, and the count there is left
unknown (NaN); where a curve leaves through an end of the speed range the pair lies wholly inside or
outside the range beyond.
"""
from __future__ import annotations

import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

from ..io_atomic import atomic_path
from ..model import Model
from ..simulate import SolverError
from .branch import crossings
from .fold_curves import FoldCurve, FoldPoint, FoldSettings, fold_curve, locate_fold
from .frequency_response import frequency_response, parameter_sweep
from .grazing import GrazingCurve, GrazingPoint, grazing_at_torque, grazing_curve
from .period_doubling import period_one_branch
from .periodic_orbit import ShootingError

KINDS = ("fold", "grazing", "period_doubling")
#: the frequency-response settings of ``gearcore frc`` (its defaults)
FRC_DEFAULTS: dict[str, Any] = dict(sweep_points=35, max_segments=5, ds_max=0.24, max_points=300, ds_min=2e-3,
                                    tol=1e-7, rtol=1e-10, atol=1e-12, segments=32)
#: the seed branch's settings on the forcing-period map (:func:`period_one_branch`; one segment a period)
PERIOD_MAP_DEFAULTS: dict[str, Any] = dict(ds=0.02, ds_max=0.1, max_points=300, tol=1e-9, rtol=1e-11, atol=1e-13,
                                           segments=1)
#: a fold or grazing of a seed branch this close (rev/min) to a curve of its kind at its torque, with
#: the DF within 5 %, lies on that curve (the curves are straight between points up to ``dtorque`` apart)
ON_CURVE_RPM = 5.0


def _pair(name: str, v: Any, lower: float) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a range (lo, hi), got {v!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lower < lo < hi):
        raise ValueError(f"{name}: expected finite {lower:g} < lo < hi, got ({lo:g}, {hi:g})")
    return lo, hi


def _clusters(values: np.ndarray, width: float) -> list[list[int]]:
    """Indices grouped where sorted values lie within ``width`` of their neighbour."""
    order = np.argsort(values)
    groups: list[list[int]] = []
    for i in order:
        if groups and values[i] - values[groups[-1][-1]] <= width:
            groups[-1].append(int(i))
        else:
            groups.append([int(i)])
    return groups


def fold_seeds(branch: xr.Dataset, width_rpm: float = 3.0) -> list[int]:
    """Branch points marked "fold", one per cluster (folds within ``width_rpm`` rev/min and 5 % in
    DF are one fold in a grazing cascade): the one whose tangent is most nearly vertical."""
    idx = np.flatnonzero(branch["bifurcation"].values == "fold")
    out = []
    for group in _clusters(branch["value"].values[idx], width_rpm):
        members = idx[group]
        df = branch["df"].values[members]
        for sub in _clusters(df / np.median(df), 0.05):
            m = members[sub]
            out.append(int(m[np.argmin(np.abs(branch["tangent_param"].values[m]))]))
    return out


def approach_index(branch: xr.Dataset, i: int, approach_rpm: float) -> int:
    """The branch point nearest ``approach_rpm`` (rev/min) before the fold at point ``i`` on either
    side of it along its segment (both sides of a fold approach it from the same side in speed), at
    least a quarter of that away, on the side whose orbit grows perturbations least (the stable
    one where there is one); ``i - 1`` or ``i + 1`` where none is."""
    value = branch["value"].values
    seg = branch["segment"].values if "segment" in branch else np.zeros(value.size, int)
    growth = branch["max_multiplier_modulus"].values if "max_multiplier_modulus" in branch else np.ones(value.size)
    sides = []
    for step in (-1, 1):
        best, best_gap, j = None, np.inf, i + step
        while 0 <= j < value.size and seg[j] == seg[i]:
            d = abs(value[j] - value[i])
            if d >= 0.25 * approach_rpm and abs(d - approach_rpm) < best_gap:
                best, best_gap = j, abs(d - approach_rpm)
            if d > 4 * approach_rpm:
                break
            j += step
        if best is not None:
            sides.append(best)
    if not sides:
        return i - 1 if i > 0 and seg[i - 1] == seg[i] else i + 1
    return int(min(sides, key=lambda j: growth[j]))  # the less unstable side: its orbit is the easier to hold


def grazing_seeds(branch: xr.Dataset, width_rpm: float = 5.0) -> list[tuple[int, int]]:
    """Pairs of neighbouring branch points (same segment) between which drive-flank separation
    begins or ends (separations per revolution 0 on one, > 0 on the other), the first point the
    one without; one pair per cluster within ``width_rpm`` rev/min."""
    sep = branch["separations"].values
    seg = branch["segment"].values if "segment" in branch else np.zeros(sep.size, int)
    pairs = [(i, i + 1) if sep[i] == 0 else (i + 1, i) for i in range(sep.size - 1)
             if seg[i] == seg[i + 1] and (sep[i] == 0) != (sep[i + 1] == 0)]
    if not pairs:
        return []
    rpm = np.array([branch["value"].values[a] for a, _ in pairs])
    return [pairs[g[0]] for g in _clusters(rpm, width_rpm)]


def sweep_jumps(values: np.ndarray, df: np.ndarray, threshold: float = 0.1) -> list[float]:
    """Speeds (rev/min, midpoints of the steps) where a sweep's DF changes by more than
    ``threshold`` (relative) in one step: its jumps."""
    out = []
    for i in range(values.size - 1):
        a, b = df[i], df[i + 1]
        if np.isfinite(a) and np.isfinite(b) and abs(b - a) > threshold * min(abs(a), abs(b)):
            out.append(0.5 * (values[i] + values[i + 1]))
    return out


def seed_torques(lo: float, hi: float, first: float, count: int) -> list[float]:
    """``count`` seed torques (N m) in ``lo``..``hi`` (N m): ``first``, then each at the middle of the
    widest stretch between the seeds so far and the range's ends; of equal stretches the lowest (at
    light load the excitation relative to the mean load is largest, and the response the most
    nonlinear)."""
    seeds = [float(first)]
    while len(seeds) < count:
        edges = sorted({float(lo), float(hi), *seeds})
        a, b = max(zip(edges[:-1], edges[1:]), key=lambda e: (e[1] - e[0], -e[0]))
        seeds.append(0.5 * (a + b))
    return seeds


def fold_map(model: Model, rpm: Any, torque: Any, *, seed_torque: float | None = None, seed_count: int = 2,
             check_torques: Any = None, check_step_rpm: float = 25.0, dtorque: float = 100.0,
             grid_points: int = 120, workers: int = 2, curve_workers: int | None = None,
             frc_options: dict[str, Any] | None = None, forcing_period_map: bool = False,
             progress: bool | None = None) -> xr.Dataset:
    """Fold and grazing curves of ``model`` over ``rpm=(lo, hi)`` (rev/min) and
    ``torque=(lo, hi)`` (N m), as an ``xarray.Dataset``.

    The frequency responses at ``seed_count`` (a count) seed torques seed the curves, each with
    ``frc_options`` (default: ``gearcore frc``'s): the first at ``seed_torque`` (N m; default the
    middle of the torque range), the others by :func:`seed_torques` (each at the middle of the
    widest stretch without a seed: by default the middle of the lower half); a fold or grazing of a
    later seed's branch that a curve followed from an earlier one passes at its torque is not
    followed again. The curves are followed in torque steps of up to ``dtorque`` (N m). Up and down
    sweeps in steps of ``check_step_rpm`` (rev/min) at ``check_torques`` (N m; default the quarter
    points of the range) give the jumps to check them by; a jump that no fold curve passes seeds one
    more. ``grid_points`` speeds and torques (a count) sample the stable-response count; ``workers``
    threads (a count) integrate the shooting segments, and ``curve_workers`` threads (a count,
    default ``workers``; 1: one curve after another, in the calling thread) follow independent
    curves at once, their segments on the same ``workers``. ``forcing_period_map``: shoot over one
    forcing period (a mesh period for a model forced at mesh orders only), the seed branches by
    :func:`period_one_branch` (``frc_options`` default :data:`PERIOD_MAP_DEFAULTS`).

    Returns a Dataset with, along ``point``: ``curve`` (index), ``kind`` (fold / grazing /
    period_doubling), ``rpm`` (rev/min), ``torque`` (N m), ``df`` (dimensionless); along ``curve_id``:
    ``curve_kind``, ``curve_seed_torque`` (N m), ``curve_stop_low``, ``curve_stop_high``;
    ``stable_responses`` over (``grid_torque``, ``grid_rpm``) (NaN where not known); along ``jump``:
    ``jump_rpm``, ``jump_torque``, ``jump_direction``; attributes: the model, the ranges, the first
    seed torque ``seed_torque`` and all of them ``seed_torques`` (N m), ``seeds_on_curves`` (the
    seeds not followed again), ``curves_joined`` (curves from a later seed that trace the fold of one
    lost before it, joined to that one), the frequency responses' stop reasons and the failures, and
    ``wall_s`` (s).
    """
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
    lo_r, hi_r = _pair("rpm", rpm, 0.0)
    lo_t, hi_t = _pair("torque", torque, 0.0)
    t0 = time.perf_counter()
    seed_t = 0.5 * (lo_t + hi_t) if seed_torque is None else float(seed_torque)
    if not lo_t <= seed_t <= hi_t:
        raise ValueError(f"seed_torque: expected a torque in [{lo_t:g}, {hi_t:g}] N m, got {seed_t:g}")
    if isinstance(seed_count, bool) or not isinstance(seed_count, int) or seed_count < 1:
        raise ValueError(f"seed_count: expected an integer >= 1, got {seed_count!r}")
    checks = np.linspace(lo_t, hi_t, 5)[1:-1] if check_torques is None else np.atleast_1d(np.asarray(check_torques, float))
    if checks.size and (not np.all(np.isfinite(checks)) or checks.min() <= 0):
        raise ValueError(f"check_torques: expected torques > 0 N m, got {checks.tolist()}")
    if not (isinstance(check_step_rpm, (int, float)) and 0 < check_step_rpm <= hi_r - lo_r):
        raise ValueError(f"check_step_rpm: expected a step in (0, {hi_r - lo_r:g}] rpm, got {check_step_rpm!r}")
    n_drivers = workers if curve_workers is None else curve_workers
    if isinstance(n_drivers, bool) or not isinstance(n_drivers, int) or n_drivers < 1:
        raise ValueError(f"curve_workers: expected an integer >= 1, got {curve_workers!r}")
    opts = dict(PERIOD_MAP_DEFAULTS if forcing_period_map else FRC_DEFAULTS, **(frc_options or {}))
    torques = seed_torques(lo_t, hi_t, seed_t, seed_count)
    folds: list[FoldCurve] = []
    grazings: list[GrazingCurve] = []
    seeded_at: dict[int, float] = {}  # id(curve) -> the torque (N m) of its seed
    on_curves: list[tuple[str, float, float, Any]] = []  # (kind, rpm, torque, the curve it lies on)
    joined: list[tuple[float, float, float, FoldCurve]] = []  # (torques N m of a curve, its seed's, the one it joined)
    failures: list[str] = []
    with ThreadPoolExecutor(max_workers=workers) as pool, \
            (ThreadPoolExecutor(max_workers=n_drivers) if n_drivers > 1 else _InCallingThread()) as drivers:

        def seed_branch(t: float) -> xr.Dataset:
            if forcing_period_map:
                return period_one_branch(model, (lo_r, hi_r), t, direction="down", executor=pool, progress=progress,
                                         **opts)
            return frequency_response(model, (lo_r, hi_r), t, workers=workers, progress=progress, **opts)[0]

        branches = [(torques[0], seed_branch(torques[0]))]
        first = branches[0][1]
        settings = FoldSettings(rpm_range=(lo_r, hi_r), y_scale=float(first.attrs["y_scale"]),
                                segments=int(first.attrs["shooting_segments"]), tol=opts["tol"], rtol=opts["rtol"],
                                atol=opts["atol"], forcing_period_map=forcing_period_map)
        # Newton from a root iterate's neighbour converges in 1-4 iterations on the case; one that
        # has not in 6 is past a fold or on another branch, and each further iteration costs 1-6 evaluations
        orbit_options = dict(segments=settings.segments, tol=opts["tol"], rtol=opts["rtol"], atol=opts["atol"],
                             max_iterations=6, forcing_period_map=forcing_period_map)
        sweeps = _check_sweeps(model, lo_r, hi_r, checks, check_step_rpm, pool)
        jumps = [(r, t, d) for (t, d), sw in sweeps.items() for r in sweep_jumps(sw["value"], sw["df"])]

        def locate(torque: float, states: np.ndarray, start: float, direction: int, where: str,
                   known: list[FoldCurve]) -> FoldPoint | None:
            """The fold from a branch point, or None where it fails, leaves the range or lies on a known curve."""
            try:
                f = locate_fold(model, torque, states, start, settings, pool, direction=direction)
            except (ShootingError, SolverError) as e:
                failures.append(f"fold seed {where}: {e}")
                return None
            if not lo_r <= f.rpm <= hi_r or any(_on_curve(c, f, 1.0) for c in known):
                return None
            return f

        def follow_all(seeds: list[FoldPoint]) -> list[Future[FoldCurve]]:
            # the curves are independent: each on a driver thread, their segments on the shared pool
            # (a driver waits on its evaluations; two keep the pool busy between them)
            return [drivers.submit(fold_curve, model, f, (lo_t, hi_t), settings, dtorque=dtorque, executor=pool)
                    for f in seeds]

        def seed_curves(t: float, branch: xr.Dataset) -> tuple[float, list[Future[FoldCurve]],
                                                               list[Future[GrazingCurve]]]:
            """The curves from the folds and grazings of ``branch`` (at ``t`` N m) that no curve so far passes."""
            value, df = branch["value"].values, branch["df"].values
            new_folds: list[FoldPoint] = []
            for i in fold_seeds(branch):
                j = approach_index(branch, i, settings.approach_rpm)
                up = bool(value[i] > value[j])
                on = _fold_on_curves(folds, t, float(value[i]), float(df[i]), up)
                if on is not None:
                    on_curves.append(("fold", float(value[i]), t, on))
                    continue
                f = locate(t, branch["segment_states"].values[j], float(value[j]), 1 if up else -1,
                           f"at {float(value[i]):.2f} rpm, {t:g} N m", folds + [FoldCurve([g]) for g in new_folds])
                if f is not None:
                    new_folds.append(f)
            fold_jobs = follow_all(new_folds)
            new_grazings: list[GrazingPoint] = []
            for a, b in grazing_seeds(branch):
                on = _grazing_on_curves(grazings, t, float(value[a]), float(value[b]), float(df[a]))
                if on is not None:
                    on_curves.append(("grazing", 0.5 * float(value[a] + value[b]), t, on))
                    continue
                try:
                    g = grazing_at_torque(model, t, float(value[a]), float(value[b]), branch["segment_states"].values[a],
                                          orbit_options=orbit_options, executor=pool)
                except (ShootingError, SolverError) as e:
                    failures.append(f"grazing seed at {float(value[a]):.2f} rpm, {t:g} N m: {e}")
                    continue
                if not lo_r <= g.rpm <= hi_r or any(abs(g.rpm - h.rpm) < 0.5 and abs(g.df - h.df) < 0.01 * h.df
                                                    for h in new_grazings):
                    continue
                new_grazings.append(g)
            grazing_jobs = [drivers.submit(grazing_curve, model, g, (lo_t, hi_t), rpm_range=(lo_r, hi_r),
                                           dtorque=dtorque, orbit_options=orbit_options, executor=pool)
                            for g in new_grazings]
            return t, fold_jobs, grazing_jobs

        def collect(jobs: tuple[float, list[Future[FoldCurve]], list[Future[GrazingCurve]]]) -> None:
            t, fold_jobs, grazing_jobs = jobs
            for fj in fold_jobs:
                c = fj.result()
                for k, old in enumerate(folds):  # the fold of a curve lost before this seed: one curve, counted once
                    both = _joined(old, c)
                    if both is not None:
                        joined.append((c.points[0].torque, c.points[-1].torque, t, both))
                        folds[k] = both
                        seeded_at[id(both)] = seeded_at[id(old)]
                        break
                else:
                    folds.append(c)
                    seeded_at[id(c)] = t
            for gj in grazing_jobs:
                grazings.append(gj.result())
                seeded_at[id(grazings[-1])] = t

        first_jobs = seed_curves(*branches[0])
        branches += [(t, seed_branch(t)) for t in torques[1:]]  # while the first seed's curves are followed
        collect(first_jobs)
        for t, branch in branches[1:]:  # each after the curves so far: those they pass are not followed again
            collect(seed_curves(t, branch))
        # the jumps of the check sweeps at folds no curve passes (folds that reach no seed torque)
        for (t, d), sw in sweeps.items():
            for r in sweep_jumps(sw["value"], sw["df"]):
                ascending = sw["value"] if d == "up" else -sw["value"]  # the sweep's point before the jump
                k = int(np.searchsorted(ascending, r if d == "up" else -r)) - 1
                if not (0 <= k < sw["value"].size and sw["ok"][k]):
                    continue
                near = [c for c in folds if _rpm_at(c, t) is not None and abs(_rpm_at(c, t) - r) <= check_step_rpm]
                if near:
                    continue
                f = locate(t, sw["state"][k], float(sw["value"][k]), 1 if d == "up" else -1,
                           f"from the {d} sweep's jump at {r:.1f} rpm, {t:g} N m", folds)
                if f is not None:
                    collect((t, follow_all([f]), []))
    curves: list[tuple[str, FoldCurve | GrazingCurve]] = [("fold", c) for c in folds] + [("grazing", c) for c in grazings]
    index = {id(c): k for k, (_, c) in enumerate(curves)}
    grid_rpm = np.linspace(lo_r, hi_r, grid_points)
    grid_torque = np.linspace(lo_t, hi_t, grid_points)
    count = stable_count(branches, folds, grid_rpm, grid_torque, lo_r, hi_r)
    return _dataset(model, curves, [seeded_at[id(c)] for _, c in curves], count, grid_rpm, grid_torque, jumps, dict(
        rpm_lo=lo_r, rpm_hi=hi_r, torque_lo=lo_t, torque_hi=hi_t, seed_torque=seed_t,
        seed_torques=np.array(torques, float),
        seeds_on_curves=" | ".join(f"{kind} {r:.2f} rpm at {t:g} N m: on curve {index[id(c)]}"
                                   for kind, r, t, c in on_curves),
        curves_joined=" | ".join(f"the fold curve from {t:g} N m over {a:g}..{b:g} N m: the fold of curve "
                                 f"{index[id(c)]}, joined to it" for a, b, t, c in joined),
        frc_stop_reason=" || ".join(f"{t:g} N m: {b.attrs['stop_reason']}" for t, b in branches),
        failures=" | ".join(failures), check_step_rpm=float(check_step_rpm), wall_s=time.perf_counter() - t0))


class _InCallingThread:
    """An executor that runs each job when it is submitted (curves one after another)."""

    def __enter__(self) -> "_InCallingThread":
        return self

    def __exit__(self, *exc: Any) -> None:
        return None

    def submit(self, fn: Any, *args: Any, **kwargs: Any) -> Future[Any]:
        job: Future[Any] = Future()
        try:
            job.set_result(fn(*args, **kwargs))
        except BaseException as e:  # re-raised by result(), as a thread pool's job would
            job.set_exception(e)
        return job


def _check_sweeps(model: Model, lo: float, hi: float, torques: np.ndarray, step: float,
                  pool: ThreadPoolExecutor) -> dict[tuple[float, str], dict[str, np.ndarray]]:
    """Up and down sweeps in ``step`` rev/min over lo..hi rev/min at each of ``torques`` (N m)."""
    values = np.arange(lo, hi + 0.5 * step, step)
    jobs = {(float(t), d): pool.submit(parameter_sweep, model, lo, float(t), "rpm", v)
            for t in torques for d, v in (("up", values), ("down", values[::-1]))}
    return {key: job.result() for key, job in jobs.items()}


def _curve_at(curve: FoldCurve | GrazingCurve, torque: float) -> tuple[float, float] | None:
    """The curve's (speed rev/min, DF) at ``torque`` (N m; linear between its points), None outside its torques."""
    t = np.array([p.torque for p in curve.points])
    if not t.min() <= torque <= t.max():
        return None
    return (float(np.interp(torque, t, [p.rpm for p in curve.points])),
            float(np.interp(torque, t, [p.df for p in curve.points])))


def _rpm_at(curve: FoldCurve, torque: float) -> float | None:
    """The curve's speed at ``torque`` (N m; linear between its points), None outside its torques."""
    at = _curve_at(curve, torque)
    return None if at is None else at[0]


def _on_curve(curve: FoldCurve, fold: Any, width_rpm: float) -> bool:
    """``fold`` lies on ``curve``: within ``width_rpm`` rev/min at its torque, of the same kind, 5 % in DF."""
    r = _rpm_at(curve, fold.torque)
    if r is None or abs(r - fold.rpm) > width_rpm or (curve.points[0].curvature < 0) != (fold.curvature < 0):
        return False
    k = int(np.argmin([abs(p.torque - fold.torque) for p in curve.points]))
    return abs(curve.points[k].df - fold.df) < 0.05 * fold.df


def _joined(old: FoldCurve, new: FoldCurve) -> FoldCurve | None:
    """One curve from ``old`` and ``new`` where they trace the same fold (of the same kind, within
    1 rev/min and 5 % in DF at each point of either inside the torques both reach): ``old``'s points
    and ``new``'s beyond them, each end's stop reason from the curve that reaches further; else None."""
    lo = max(old.points[0].torque, new.points[0].torque)
    hi = min(old.points[-1].torque, new.points[-1].torque)
    if lo > hi or (old.points[0].curvature < 0) != (new.points[0].curvature < 0):
        return None
    inside = [(p, new) for p in old.points if lo <= p.torque <= hi] + [(p, old) for p in new.points if lo <= p.torque <= hi]
    if not all(_on_curve(other, p, 1.0) for p, other in inside):
        return None
    below = [p for p in new.points if p.torque < old.points[0].torque]
    above = [p for p in new.points if p.torque > old.points[-1].torque]
    return FoldCurve(below + old.points + above, new.stop_low if below else old.stop_low,
                     new.stop_high if above else old.stop_high)


def _fold_on_curves(curves: Sequence[FoldCurve], torque: float, rpm: float, df: float,
                    maximum: bool) -> FoldCurve | None:
    """The curve that passes a branch's fold at ``rpm`` (rev/min) and ``torque`` (N m) with DF ``df``
    (dimensionless), a speed maximum or not: within :data:`ON_CURVE_RPM` there, DF within 5 %."""
    for c in curves:
        at = _curve_at(c, torque)
        if (at is not None and abs(at[0] - rpm) <= ON_CURVE_RPM and abs(at[1] - df) < 0.05 * df
                and (c.points[0].curvature < 0) == maximum):
            return c
    return None


def _grazing_on_curves(curves: Sequence[GrazingCurve], torque: float, rpm_a: float, rpm_b: float,
                       df: float) -> GrazingCurve | None:
    """The grazing curve that passes between a branch's neighbouring points at ``rpm_a`` and
    ``rpm_b`` (rev/min, one with drive-flank separation and one without) at ``torque`` (N m), or
    within :data:`ON_CURVE_RPM` of them, with DF within 10 % of ``df`` (dimensionless; the points lie up
    to tens of rpm from the grazing)."""
    for c in curves:
        at = _curve_at(c, torque)
        if (at is not None and min(rpm_a, rpm_b) - ON_CURVE_RPM <= at[0] <= max(rpm_a, rpm_b) + ON_CURVE_RPM
                and abs(at[1] - df) < 0.1 * df):
            return c
    return None


def _known_torques(curve: FoldCurve) -> tuple[float, float]:
    """The torques (N m) over which the fold curve's side is known: its points' torques, and beyond
    an end at a cusp or grazing or where it left the speed range (not beyond one where it was lost)."""
    t = [p.torque for p in curve.points]
    beyond = ("ends at", "left the speed range")
    return (-np.inf if curve.stop_low.startswith(beyond) else min(t),
            np.inf if curve.stop_high.startswith(beyond) else max(t))


def _fold_side(curve: FoldCurve, torque: float, rpm: np.ndarray, lo: float, hi: float) -> np.ndarray | None:
    """1 where the fold's two orbits exist at ``torque`` (below its speed for curvature < 0), 0
    where not; None where the curve is not known at that torque."""
    t = np.array([p.torque for p in curve.points])
    r = np.array([p.rpm for p in curve.points])
    below = curve.points[0].curvature < 0
    known_lo, known_hi = _known_torques(curve)
    if not known_lo <= torque <= known_hi:
        return None
    if t.min() <= torque <= t.max():
        fold_rpm = float(np.interp(torque, t, r))
    else:
        end_rpm, reason = (r[0], curve.stop_low) if torque < t.min() else (r[-1], curve.stop_high)
        if reason.startswith("ends at"):  # a cusp: the pair vanishes there, and the partner fold's term with this one
            fold_rpm = end_rpm             # frozen at the cusp's speed sums to one pair's worth everywhere
        else:  # left the speed range
            fold_rpm = np.inf if abs(end_rpm - hi) < abs(end_rpm - lo) else -np.inf
    return (rpm < fold_rpm if below else rpm > fold_rpm).astype(float)


def stable_count(seeds: Sequence[tuple[float, xr.Dataset]], folds: list[FoldCurve], grid_rpm: np.ndarray,
                 grid_torque: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The number of stable responses over (grid_torque N m, grid_rpm rev/min) from the branches
    at the seed torques (``seeds``: (torque N m, branch) pairs) and the fold curves (module notes):
    S = C + the sum of the curves' sides, C the most common value over the speeds of the seed's
    count less the sides there. Each torque takes the nearest seed (of equal ones the first) at
    whose torque the same fold curves are known as at its own (all of them, away from the seed's
    own torque); NaN where none is."""
    counts = [(float(t), np.array([sum(c["stable"] for c in crossings(b, float(r))) for r in grid_rpm], float))
              for t, b in seeds]
    sides = {t: [_fold_side(c, t, grid_rpm, lo, hi) for c in folds] for t in {*map(float, grid_torque), *(t for t, _ in counts)}}
    out = np.full((grid_torque.size, grid_rpm.size), np.nan)
    for i, t in enumerate(map(float, grid_torque)):
        for ts, seed_count in sorted(counts, key=lambda s: abs(s[0] - t)):
            here, there = sides[t], sides[ts]
            if any((x is None) != (y is None) or (x is None and t != ts) for x, y in zip(here, there)):
                continue  # a curve not known at one of the two torques: its fold's change between them is not known
            carried = [(x, y) for x, y in zip(here, there) if x is not None]
            values, n = np.unique(seed_count - sum((y for _, y in carried), np.zeros(grid_rpm.size)),
                                  return_counts=True)
            out[i] = float(values[np.argmax(n)]) + sum((x for x, _ in carried), np.zeros(grid_rpm.size))
            break
    return out


def _dataset(model: Model, curves: list[tuple[str, Any]], seeded_at: list[float], count: np.ndarray, grid_rpm: np.ndarray,
             grid_torque: np.ndarray, jumps: list[tuple[float, float, str]], attrs: dict[str, Any]) -> xr.Dataset:
    curve_idx, kind, rpm, torque, df = [], [], [], [], []
    for k, (name, c) in enumerate(curves):
        for p in c.points:
            curve_idx.append(k)
            kind.append(name)
            rpm.append(p.rpm)
            torque.append(p.torque)
            df.append(p.df)
    ds = xr.Dataset(
        {"curve": ("point", np.array(curve_idx, dtype=np.int32)),
         "kind": ("point", np.array(kind, dtype=str), {"flag_values": " ".join(KINDS)}),
         "rpm": ("point", np.array(rpm, float), {"units": "rev/min", "long_name": "pinion speed"}),
         "torque": ("point", np.array(torque, float), {"units": "N m", "long_name": "pinion torque"}),
         "df": ("point", np.array(df, float), {"long_name": "dynamic factor of the orbit there (eq 37)"}),
         "curve_kind": ("curve_id", np.array([n for n, _ in curves], dtype=str)),
         "curve_seed_torque": ("curve_id", np.array(seeded_at, float),
                               {"units": "N m", "long_name": "torque of the seed the curve was followed from"}),
         "curve_stop_low": ("curve_id", np.array([c.stop_low for _, c in curves], dtype=str)),
         "curve_stop_high": ("curve_id", np.array([c.stop_high for _, c in curves], dtype=str)),
         "stable_responses": (("grid_torque", "grid_rpm"), count,
                              {"long_name": "number of stable periodic responses (NaN: not known)"}),
         "jump_rpm": ("jump", np.array([j[0] for j in jumps], float), {"units": "rev/min"}),
         "jump_torque": ("jump", np.array([j[1] for j in jumps], float), {"units": "N m"}),
         "jump_direction": ("jump", np.array([j[2] for j in jumps], dtype=str))},
        coords={"point": np.arange(len(kind)), "curve_id": np.arange(len(curves)),
                "grid_rpm": ("grid_rpm", grid_rpm, {"units": "rev/min"}),
                "grid_torque": ("grid_torque", grid_torque, {"units": "N m"}), "jump": np.arange(len(jumps))})
    ds.attrs.update({"model": model.to_toml(), "model_name": model.name, **attrs})
    return ds


def to_csv(ds: xr.Dataset, path: str | Path) -> None:
    """folds.csv: one row per curve point, columns ``curve, kind, rpm, torque, df``; whole or not at all."""
    frame = ds[["curve", "kind", "rpm", "torque", "df"]].to_dataframe()
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")


def to_netcdf(ds: xr.Dataset, path: str | Path) -> None:
    """The whole map as NetCDF-4, whole or not at all."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(str(tmp), engine="netcdf4")
