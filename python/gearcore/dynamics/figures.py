"""Figures of the dynamics tools (no pyplot): the frequency-response curve with stability and
bifurcations, and the Poincaré bifurcation diagram."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
import xarray as xr

from ..plotting import save_png, subplots

MARKERS = {"fold": ("o", "tab:red"), "period_doubling": ("s", "tab:purple"),
           "neimark_sacker": ("D", "tab:orange"), "grazing": ("^", "tab:green")}


def _segments(stable: np.ndarray) -> list[tuple[int, int, bool]]:
    """(start, stop, stable) runs of equal stability; neighbouring runs share their end point."""
    runs, start = [], 0
    for i in range(1, stable.size + 1):
        if i == stable.size or stable[i] != stable[start]:
            runs.append((start, min(i + 1, stable.size), bool(stable[start])))
            start = i
    return runs


def plot_frc(branch: xr.Dataset, path: str | Path, sweeps: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
             title: str | None = None) -> Path:
    """DF against the parameter: stable parts solid, unstable dashed, bifurcations marked, and
    sweeps (name -> (parameter values, DF)) as dots. Written as PNG at ``path``."""
    fig, ax = subplots(figsize=(8.0, 5.0))
    p, df, stable = branch["value"].values, branch["df"].values, branch["stable"].values.astype(bool)
    segment = branch["segment"].values if "segment" in branch else np.zeros(p.size, int)
    for seg in np.unique(segment):  # each continued segment on its own: no line joins two segments
        idx = np.flatnonzero(segment == seg)
        for a, b, st in _segments(stable[idx]):
            ax.plot(p[idx[a:b]], df[idx[a:b]], color="black", lw=1.6 if st else 1.2, ls="-" if st else "--")
    ax.plot([], [], color="black", ls="-", label="periodic orbit, stable")
    ax.plot([], [], color="black", ls="--", label="periodic orbit, unstable")
    for name, (marker, color) in MARKERS.items():
        sel = branch["bifurcation"].values == name
        if np.any(sel):
            ax.plot(p[sel], df[sel], marker, color=color, ms=7, mfc="none", mew=1.6, ls="none",
                    label=name.replace("_", " "))
    styles = {"up": ("tab:blue", "o", 4.0), "down": ("tab:orange", ".", 6.0)}
    for name, (values, sdf) in (sweeps or {}).items():
        color, marker, ms = styles.get(name, ("tab:gray", ".", 4.0))
        ax.plot(values, sdf, marker, color=color, ms=ms, ls="none", alpha=0.8, label=f"sweep {name}",
                mfc="none" if marker == "o" else color)
    param = branch.attrs.get("param", "rpm")
    ax.set_xlabel("pinion speed, rpm" if param == "rpm" else ("torque, N m" if param == "torque" else param))
    ax.set_ylabel("dynamic factor DF = max|DMF| / SMF")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return save_png(fig, path)


def plot_bifurcation(sections: list[xr.Dataset], path: str | Path, title: str | None = None) -> Path:
    """The Poincaré bifurcation diagram: x = S/B at the section against speed, one colour per sweep
    direction. Written as PNG at ``path``."""
    fig, ax = subplots(figsize=(8.0, 5.0))
    colors = {"up": "tab:blue", "down": "tab:orange"}
    for ds in sections:
        rpm = np.repeat(ds["rpm"].values[:, None], ds.sizes["sample"], axis=1)
        d = ds.attrs.get("direction", "")
        ax.plot(rpm.ravel(), ds["x"].values.ravel(), ",", color=colors.get(d, "black"), alpha=0.9)
        ax.plot([], [], ".", color=colors.get(d, "black"), label=f"sweep {d}")
    ax.set_xlabel("pinion speed, rpm")
    ax.set_ylabel(f"x = S/B, sampled {sections[0].attrs.get('section', '')}" if sections else "x = S/B")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, markerscale=3)
    if title:
        ax.set_title(title, fontsize=10)
    return save_png(fig, path)


def plot_fold_map(ds: xr.Dataset, path: str | Path, title: str | None = None) -> Path:
    """The map of :func:`gearcore.dynamics.fold_map.fold_map`: fold curves (red), grazing curves
    (green) and period-doubling curves (purple) over speed x torque, the number of stable
    responses shaded, and the sweeps' jumps at the check loads (up: triangles, down: inverted).
    Written as PNG at ``path``."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    fig, ax = subplots(figsize=(8.5, 5.5))
    count = ds["stable_responses"].values
    if np.any(np.isfinite(count)):
        top = int(np.nanmax(count))
        levels = np.arange(0.5, max(top, 3) + 1.0)
        cmap = ListedColormap(["#ffffff", "#dbe9f6", "#9ecae1", "#4292c6", "#2171b5"][1:len(levels)])
        mesh = ax.pcolormesh(ds["grid_rpm"].values, ds["grid_torque"].values, np.ma.masked_invalid(count),
                             cmap=cmap, norm=BoundaryNorm(levels, cmap.N), shading="nearest", alpha=0.8)
        bar = fig.colorbar(mesh, ax=ax, ticks=np.arange(1, len(levels)))
        bar.set_label("stable periodic responses")
    colors = {"fold": "tab:red", "grazing": "tab:green", "period_doubling": "tab:purple"}
    for k in ds["curve_id"].values:
        sel = ds["curve"].values == k
        if not np.any(sel):
            continue
        kind = str(ds["curve_kind"].values[int(k)])
        ax.plot(ds["rpm"].values[sel], ds["torque"].values[sel], "-", color=colors.get(kind, "black"), lw=1.8,
                marker=".", ms=4)
    for kind, color in colors.items():
        if kind in ds["curve_kind"].values:
            ax.plot([], [], "-", color=color, lw=1.8, label=f"{kind.replace('_', ' ')} curve")
    for d, marker in (("up", "^"), ("down", "v")):
        sel = ds["jump_direction"].values == d
        if np.any(sel):
            ax.plot(ds["jump_rpm"].values[sel], ds["jump_torque"].values[sel], marker, color="black", mfc="none",
                    ms=7, ls="none", label=f"{d} sweep jump ({ds.attrs.get('check_step_rpm', 0):g} rpm steps)")
    ax.set_xlim(ds.attrs["rpm_lo"], ds.attrs["rpm_hi"])
    ax.set_ylim(ds.attrs["torque_lo"], ds.attrs["torque_hi"])
    ax.set_xlabel("pinion speed, rpm")
    ax.set_ylabel("pinion torque, N m")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return save_png(fig, path)
