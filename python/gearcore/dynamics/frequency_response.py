"""The frequency-response curve as the union of continued branch segments, seeded from up and down sweeps.

Multiple shooting holds strongly unstable orbits (the saddle between the two stable responses of
the issue's case expands perturbations by 5e36 per revolution at 1600 rpm), so a segment follows a
branch through its folds; but a curve may have pieces that no single branch joins, and a segment
ends where the corrector fails (with 16 shooting segments one did at 1266 rpm, multipliers ~9e40).
So the curve is assembled from several segments: one from each end of the range, and one (in both
directions) from every sweep point that no segment found so far explains; a segment stops where it
runs into one found before.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import xarray as xr

from ..model import Model
from ..simulate import SolverError, simulate
from .branch import crossings
from .continuation import _parameter_range, continuation
from .flow_map import resolve_jacobian_method


def parameter_sweep(model: Model, rpm: float, torque: float, param: str, values: np.ndarray,
                    **sim: Any) -> dict[str, np.ndarray]:
    """A continuation sweep in ``param`` over ``values`` (in that order): each point starts from the
    last state of the previous one (the first, or one after a failure, from static equilibrium),
    with ``simulate``'s own transient. ``rpm``: the pinion speed (rev/min) and ``torque`` the pinion
    torque (N m) where ``param`` does not replace them. Returns values, df, final states and ok flags."""
    df, ok = np.full(values.size, np.nan), np.zeros(values.size, bool)
    states: np.ndarray | None = None  # values x n, n from the first result (2, or 4 with shaft compliance)
    state = None
    for i, v in enumerate(values):
        m, r_rpm, r_torque = model, rpm, torque
        if param == "rpm":
            r_rpm = float(v)
        elif param == "torque":
            r_torque = float(v)
        else:
            m = model.with_overrides({param: float(v)})
        kw = dict(sim, initial_state=list(state)) if state is not None else dict(sim)
        try:
            r = simulate(m, r_rpm, r_torque, **kw)
        except SolverError:
            state = None
            continue
        if states is None:
            states = np.full((values.size, np.asarray(r.final_state).size), np.nan)
        df[i], states[i], ok[i], state = r.df, np.asarray(r.final_state), True, r.final_state
    if states is None:
        states = np.full((values.size, 2), np.nan)
    return {"value": np.asarray(values, float), "df": df, "state": states, "ok": ok}


def _explained(segments: list[xr.Dataset], value: float, df: float, state: np.ndarray, tolerance: float) -> bool:
    """A sweep point (DF ``df``, dimensionless, and marker ``state``) lies on a stable crossing of a
    segment: the crossing's DF within ``tolerance`` (relative), or its marker state within 0.2 F0
    of the sweep's (the test by which a segment joins another: between branch points far apart the
    interpolated DF errs by more than 1e-3)."""
    return any(c["stable"] and (abs(c["df"] - df) <= tolerance * abs(df)
                                or np.max(np.abs(np.atleast_2d(c["state"])[0] - state)) < 0.2 * seg.attrs["y_scale"])
               for seg in segments for c in crossings(seg, value))


def _segment(model: Model, rpm: Any, torque: Any, param: str, bounds: Any, start: float, state: np.ndarray,
             both: bool, options: dict[str, Any]) -> xr.Dataset:
    """A segment from ``start``: upward, and with ``both`` also downward (joined in parameter order)."""
    up = continuation(model, rpm, torque, param=param, bounds=bounds, start=start, guess=state, direction="up",
                      **options)
    if not both:
        return up
    down = continuation(model, rpm, torque, param=param, bounds=bounds, start=start, guess=state,
                        direction="down", **options)
    down = down.isel(point=slice(None, None, -1))
    joined = xr.concat([down, up.isel(point=slice(1, None))], dim="point", data_vars="all",
                       combine_attrs="override")
    joined.attrs["stop_reason"] = f"down: {down.attrs['stop_reason']}; up: {up.attrs['stop_reason']}"
    return joined.assign_coords(point=np.arange(joined.sizes["point"]))


def frequency_response(model: Model, rpm: Any, torque: Any, *, param: str = "rpm", bounds: Any = None,
                       sweep_points: int = 41, max_segments: int = 6, seed_tolerance: float = 1e-3,
                       workers: int = 2, progress: bool | None = None,
                       **options: Any) -> tuple[xr.Dataset, dict[str, dict[str, np.ndarray]]]:
    """Branch segments of periodic orbits over the range of ``param`` and the up/down sweeps.

    Arguments as for :func:`continuation`. Up and down sweeps over ``sweep_points`` (the number of
    values, evenly spaced over the range) values run
    first; a segment starts at each end of the range from the sweep's state there, then from every
    sweep point whose DF differs by more than ``seed_tolerance`` (relative) from all stable
    crossings found so far and whose marker state lies 0.2 F0 or more from theirs, in both
    directions, up to ``max_segments`` segments; each stops where it runs into a segment found before.

    Returns (branch, sweeps): the Dataset of :func:`continuation` with a ``segment`` variable along
    ``point`` and ``attrs["stop_reason"]`` per segment, and {"up": ..., "down": ...} with each
    sweep's ``value``, ``df``, ``state`` and ``ok`` arrays.
    """
    lo, hi, rpm0, torque0 = _parameter_range(param, rpm, torque, bounds)
    if isinstance(sweep_points, bool) or not isinstance(sweep_points, int) or sweep_points < 2:
        raise ValueError(f"sweep_points: expected an integer >= 2, got {sweep_points!r}")
    if "jacobian_method" in options:  # before the sweeps: the segments' failures are collected, not raised
        resolve_jacobian_method(model, options["jacobian_method"])
    values = np.linspace(lo, hi, sweep_points)
    with ThreadPoolExecutor(max_workers=2) as pool:
        jobs = {d: pool.submit(parameter_sweep, model, rpm0, torque0, param, v) for d, v in
                (("up", values), ("down", values[::-1]))}
        sweeps = {d: j.result() for d, j in jobs.items()}
    options = dict(options, workers=workers, progress=progress)
    seeds: list[tuple[float, np.ndarray, bool]] = []
    for d in ("up", "down"):  # each sweep's first point: the lower and the upper end of the range
        if sweeps[d]["ok"][0]:
            seeds.append((float(sweeps[d]["value"][0]), sweeps[d]["state"][0], False))
    segments: list[xr.Dataset] = []
    failures: list[str] = []
    tried: set[tuple[float, ...]] = set()
    while len(segments) < max_segments:
        if not seeds and segments:
            seeds.extend(_unexplained(sweeps, segments, seed_tolerance, tried))
        if not seeds:
            break
        start, state, both = seeds.pop(0)
        key = (start, *np.asarray(state, float).tolist())
        if key in tried:
            continue
        tried.add(key)
        if segments and _explained(segments, start, _sweep_df_at(sweeps, start, state), state, seed_tolerance):
            continue
        options["join"] = list(segments)  # a segment stops where it runs into one found before
        try:
            if not both and start == hi:  # the upper end: continue downward, store in parameter order
                seg = continuation(model, rpm, torque, param=param, bounds=bounds, guess=state, direction="down",
                                   **options).isel(point=slice(None, None, -1))
                seg = seg.assign_coords(point=np.arange(seg.sizes["point"]))
            else:
                seg = _segment(model, rpm, torque, param, bounds, start, state, both, options)
        except (SolverError, ValueError) as e:
            failures.append(f"seed at {param} = {start:g}: {e}")
            continue
        segments.append(seg)
    merged = _merge(segments, param)
    merged.attrs["seed_failures"] = " | ".join(failures)
    return merged, sweeps


def _sweep_df_at(sweeps: dict[str, dict[str, np.ndarray]], value: float, state: np.ndarray) -> float:
    for s in sweeps.values():
        hit = np.flatnonzero((s["value"] == value) & np.all(s["state"] == state, axis=1))
        if hit.size:
            return float(s["df"][hit[0]])
    return float("nan")


def _unexplained(sweeps: dict[str, dict[str, np.ndarray]], segments: list[xr.Dataset], tolerance: float,
                 tried: set[tuple[float, ...]]) -> list[tuple[float, np.ndarray, bool]]:
    """The first untried sweep point (of each sweep) that no stable segment crossing explains."""
    out = []
    for s in sweeps.values():
        for v, df, st, ok in zip(s["value"], s["df"], s["state"], s["ok"]):
            if (ok and (float(v), *st.tolist()) not in tried
                    and not _explained(segments, float(v), float(df), st, tolerance)):
                out.append((float(v), st, True))
                break
    return out


def _merge(segments: list[xr.Dataset], param: str) -> xr.Dataset:
    if not segments:
        raise SolverError(f"frequency_response: no branch segment could be continued in {param}")
    parts = [seg.assign(segment=("point", np.full(seg.sizes["point"], i, dtype=np.int16)))
             for i, seg in enumerate(segments)]
    merged = xr.concat(parts, dim="point", data_vars="all", combine_attrs="override")
    merged = merged.assign_coords(point=np.arange(merged.sizes["point"]))
    merged.attrs["stop_reason"] = " | ".join(f"segment {i}: {seg.attrs['stop_reason']}" for i, seg in enumerate(segments))
    merged.attrs["segments"] = len(segments)
    return merged
