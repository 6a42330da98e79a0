"""Working with a continued branch (the Dataset of :func:`continuation`): where it crosses a
parameter value, how far sweeps lie from its stable parts, and NetCDF / CSV output."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ..io_atomic import atomic_path
from ..model import Model, model_from_toml_text


def crossings(branch: xr.Dataset, value: float) -> list[dict[str, Any]]:
    """Where the branch crosses ``value`` of its parameter: for each crossing the point index
    before it, the fraction ``w`` to the next point, the interpolated state (the segment states,
    m x n, where the branch has them), DF and stability."""
    p = branch["value"].values
    segment = branch["segment"].values if "segment" in branch else np.zeros(p.size, int)
    out = []
    for i in range(p.size - 1):
        if segment[i] != segment[i + 1]:  # no crossing between the end of one segment and the next
            continue
        a, b = p[i] - value, p[i + 1] - value
        if a == 0 or a * b < 0 or (b == 0 and i == p.size - 2):
            w = 0.0 if a == 0 else (1.0 if b == 0 else a / (a - b))
            state = (1 - w) * branch["state"].values[i] + w * branch["state"].values[i + 1]
            if "segment_states" in branch:
                s = branch["segment_states"].values
                state = (1 - w) * s[i] + w * s[i + 1]
            df = (1 - w) * branch["df"].values[i] + w * branch["df"].values[i + 1]
            stable = bool(branch["stable"].values[i] and branch["stable"].values[i + 1])
            out.append({"index": i, "w": float(w), "state": state, "df": float(df), "stable": stable})
    return out


def model_of(branch: xr.Dataset) -> Model:
    """The model the branch was computed for (stored in its attributes)."""
    return model_from_toml_text(branch.attrs["model"], branch.attrs.get("model_name", "<branch>"))


def orbits_at(branch: xr.Dataset, value: float, **options: Any) -> list[Any]:
    """The periodic orbits at parameter ``value``, one per crossing of the branch, each by Newton
    from the interpolated branch state (``options`` go to :func:`periodic_orbit`)."""
    from .periodic_orbit import periodic_orbit

    model = model_of(branch)
    param = branch.attrs["param"]
    rpm, torque = float(branch["rpm"].values[0]), float(branch["torque"].values[0])
    if param == "rpm":
        rpm = value
    elif param == "torque":
        torque = value
    else:
        model = model.with_overrides({param: float(value)})
    kw = {k: branch.attrs[k] for k in ("rtol", "atol", "tol", "fd_step", "samples_per_mesh") if k in branch.attrs}
    if "shooting_segment" in branch.sizes:  # Newton from the branch's segment states: as many segments
        kw["segments"] = int(branch.sizes["shooting_segment"])
    kw.update(options)
    return [periodic_orbit(model, rpm, torque, guess=c["state"], param=param, **kw) for c in crossings(branch, value)]


def sweep_distance(branch: xr.Dataset, values: np.ndarray, df: np.ndarray) -> np.ndarray:
    """Per sweep point: the smallest relative DF difference to a stable crossing of the branch at
    the same parameter value (linear interpolation between branch points; NaN where none)."""
    out = np.full(np.size(values), np.nan)
    for j, (v, d) in enumerate(zip(np.asarray(values, float), np.asarray(df, float))):
        cands = [abs(c["df"] - d) / abs(d) for c in crossings(branch, float(v)) if c["stable"]]
        if cands and np.isfinite(d):
            out[j] = min(cands)
    return out


def _split_complex(ds: xr.Dataset) -> xr.Dataset:
    ds = ds.copy()
    for name in [n for n in ds.data_vars if np.iscomplexobj(ds[n].values)]:
        ds[f"{name}_real"] = ds[name].real.assign_attrs(ds[name].attrs)
        ds[f"{name}_imag"] = ds[name].imag
        ds = ds.drop_vars(name)
    for name in ds.data_vars:
        if ds[name].dtype == bool:
            ds[name] = ds[name].astype(np.int8)
    return ds


def to_netcdf(ds: xr.Dataset, path: str | Path) -> None:
    """Write a branch as NetCDF-4 (complex multipliers as ``multipliers_real``/``_imag``), whole or not at all."""
    with atomic_path(path) as tmp:
        _split_complex(ds).to_netcdf(str(tmp), engine="netcdf4")


def open_branch(path: str | Path) -> xr.Dataset:
    """Read a branch written by :func:`to_netcdf` (multipliers complex again, ``stable`` boolean)."""
    with xr.open_dataset(str(path), engine="netcdf4") as f:
        ds = f.load()
    if "multipliers_real" in ds:
        ds["multipliers"] = ds["multipliers_real"] + 1j * ds["multipliers_imag"]
        ds = ds.drop_vars(["multipliers_real", "multipliers_imag"])
    if "stable" in ds:
        ds["stable"] = ds["stable"].astype(bool)
    return ds


def to_csv(ds: xr.Dataset, path: str | Path) -> None:
    """One row per branch point: parameter, DF, DTEppv, stability, bifurcation, multipliers, state."""
    cols = [c for c in ("rpm", "torque", "value", "df", "dte_ppv", "stable", "bifurcation", "max_multiplier_modulus",
                        "contact_events", "separations", "back_impacts", "contact_class", "arclength", "residual")
            if c in ds]
    frame = ds[cols].to_dataframe()
    for k in ds["k"].values:
        mu = ds["multipliers"].sel(k=k).values
        frame[f"multiplier{k}_real"], frame[f"multiplier{k}_imag"] = mu.real, mu.imag
    for i, name in enumerate(ds["state_component"].values):
        frame[f"state_{name}"] = ds["state"].values[:, i]
    with atomic_path(path) as tmp:
        frame.to_csv(tmp)
