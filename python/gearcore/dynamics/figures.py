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
