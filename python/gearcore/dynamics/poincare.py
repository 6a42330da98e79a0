"""Poincaré sections over a speed sweep: the state sampled once per forcing period after the
transient, the data of a bifurcation diagram (one point per speed: period one; n points: period n;
a cloud: quasi-periodic or chaotic)."""
from __future__ import annotations

import sys
from typing import Any, Sequence

import numpy as np
import xarray as xr

from ..model import Model
from ..simulate import SolverError, simulate
from .flow_map import is_revolution_forced

DIRECTIONS = ("up", "down")


def _settings(revolutions: int, transient_revolutions: int, z1: int) -> dict[str, Any]:
    for name, v, lowest in (("revolutions", revolutions, 1), ("transient_revolutions", transient_revolutions, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lowest:
            raise ValueError(f"{name}: expected an integer >= {lowest}, got {v!r}")
    # exactly transient_revolutions revolutions before the record, nothing re-recorded
    return dict(revolutions=int(revolutions), samples_per_mesh=1, transient_time_constants=0.0,
                min_transient_mesh_periods=int(transient_revolutions) * z1,
                max_transient_revolutions=int(transient_revolutions), max_extra_revolutions=0)


def poincare_sweep(model: Model, rpm: Sequence[float], torque: float, *, revolutions: int = 40,
                   transient_revolutions: int = 40, direction: str = "up", max_samples: int = 400,
                   rtol: float = 1e-8, atol: float = 1e-10, progress: bool | None = None,
                   **solver: Any) -> xr.Dataset:
    """The Poincaré section at each speed of ``rpm`` (rev/min) at ``torque`` (N m).

    Speeds run in ``direction`` ("up" or "down"), each starting from the last state of the previous
    one (the first from static equilibrium), so coexisting attractors are followed. At each speed
    ``transient_revolutions`` pinion revolutions are integrated, then ``revolutions`` are recorded
    and the state (x = S/B, dx/dtau) is sampled once per forcing period: once per revolution at the
    marker when the excitation has shaft orders, else once per mesh period (at most ``max_samples``,
    the number of section points kept, the last ones). ``rtol``: CVODE's relative tolerance
    (dimensionless); ``atol``: its absolute tolerance on the state (dimensionless). A speed whose integration fails is left NaN with its ``error``.

    Returns a Dataset with dims (rpm, sample): ``x``, ``dx_dtau``, ``df`` per speed and ``period``
    (distinct section points up to period 8, 0 when there are more: quasi-periodic or chaotic).
    """
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model, got {type(model).__name__}")
    if direction not in DIRECTIONS:
        raise ValueError(f"direction: expected 'up' or 'down', got {direction!r}")
    rpms = np.asarray(rpm, dtype=float).reshape(-1)
    if rpms.size == 0 or not np.all(np.isfinite(rpms)) or np.any(rpms <= 0):
        raise ValueError(f"rpm: expected speeds > 0 rpm, got {rpms.tolist()[:5]}")
    z1 = int(model["gear.teeth"][0])
    settings = _settings(revolutions, transient_revolutions, z1)
    per_revolution = is_revolution_forced(model)
    n_samples = min(int(revolutions) if per_revolution else int(revolutions) * z1, int(max_samples))
    order = np.argsort(rpms) if direction == "up" else np.argsort(rpms)[::-1]
    x = np.full((rpms.size, n_samples), np.nan)
    v = np.full_like(x, np.nan)
    df = np.full(rpms.size, np.nan)
    errors = np.full(rpms.size, "", dtype=object)
    from tqdm.auto import tqdm

    state = None
    for i in tqdm(order, disable=not (sys.stderr.isatty() if progress is None else progress), leave=False,
                  desc=f"poincare ({direction})", unit="rpm"):
        kw = dict(settings, rtol=rtol, atol=atol, **solver)
        if state is not None:
            kw["initial_state"] = list(state)
        try:
            r = simulate(model, float(rpms[i]), torque, **kw)
        except (SolverError, ValueError) as e:
            if state is None:
                raise
            errors[i], state = f"{type(e).__name__}: {e}", None
            continue
        step = z1 if per_revolution else 1
        idx = np.arange(0, r.x.size, step)[-n_samples:]
        x[i, : idx.size], v[i, : idx.size] = r.x[idx], r.dx_dtau[idx]
        df[i], state = r.df, r.final_state
    period = np.array([section_period(x[i], v[i]) for i in range(rpms.size)], dtype=np.int16)
    ds = xr.Dataset(
        {"x": (("rpm", "sample"), x, {"long_name": "S/B at the section"}),
         "dx_dtau": (("rpm", "sample"), v, {"long_name": "dx/dtau at the section"}),
         "df": ("rpm", df, {"long_name": "dynamic factor over the record"}),
         "period": ("rpm", period, {"long_name": "distinct section points (0: more than 8)"}),
         "error": ("rpm", errors.astype(str))},
        coords={"rpm": ("rpm", rpms, {"units": "rev/min"}), "sample": np.arange(n_samples)})
    ds.attrs.update({"model": model.to_toml(), "model_name": model.name, "torque": float(torque),
                     "direction": direction, "section": "once per revolution" if per_revolution else "once per mesh period",
                     "revolutions": int(revolutions), "transient_revolutions": int(transient_revolutions)})
    return ds


def section_period(x: np.ndarray, v: np.ndarray, max_period: int = 8, rel_tol: float = 1e-4) -> int:
    """Smallest n <= ``max_period`` with the section repeating every n samples (0: none, -1: no data).

    ``x``: the section's x = S/B (dimensionless); ``v``: its dx/dtau (dimensionless); ``rel_tol``:
    the match tolerance relative to the section's span (dimensionless).
    """
    ok = np.isfinite(x) & np.isfinite(v)
    x, v = x[ok], v[ok]
    if x.size < 2:
        return -1
    span = max(float(np.ptp(x)), float(np.ptp(v)), 1e-12)
    tol = rel_tol * max(span, 1e-3 * max(float(np.max(np.abs(x))), 1.0))
    for n in range(1, min(max_period, x.size - 1) + 1):
        if np.max(np.abs(x[n:] - x[:-n])) <= tol and np.max(np.abs(v[n:] - v[:-n])) <= tol:
            return n
    return 0
