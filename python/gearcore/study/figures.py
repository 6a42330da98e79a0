"""The plots of the trade (matplotlib, PNG): Kv curves, DF over speed with the ISO curve and the
speed regions, order amplitudes over speed (lines and colour maps), harmonic ratios between loads,
time traces, phase portraits and DMF over a mesh period, up/down sweep overlays."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import xarray as xr

from .. import analysis
from ..model import Model
from ..plotting import save_png, subplots

REGION_COLOURS = ("#ffffff", "#fde0dd", "#e0ecf4", "#e5f5e0")


def _shade_regions(ax, model: Model, rpm_max: float) -> None:
    edges = [0.0, *analysis.region_bounds_rpm(model), max(rpm_max, 1.0) * 2]
    for i in range(1, 4):
        lo, hi = edges[i], min(edges[i + 1], rpm_max)
        if lo < rpm_max:
            ax.axvspan(lo, hi, color=REGION_COLOURS[i], zorder=0,
                       label=analysis.REGIONS[i].replace("_", "-") + " region")


def kv_curves(path: Path, classes: Sequence[int] = range(6, 13), v_max: float = 50.0) -> Path:
    """Fig 4: ISO dynamic factor Kv against pitch-line velocity for accuracy classes C."""
    fig, ax = subplots(figsize=(6, 4.5))
    v = np.linspace(0.0, v_max, 501)
    for C in classes:
        kv, valid, vmax = analysis.iso_kv(v, C)
        ax.plot(v[valid], kv[valid], label=f"C = {C}")
        ax.plot(v[~valid], kv[~valid], ":", color=ax.lines[-1].get_color())
    ax.set_xlabel("pitch-line velocity v (m/s)")
    ax.set_ylabel("ISO dynamic factor Kv (-)")
    ax.set_title("ISO dynamic factor (eqs 29-30); dotted beyond v_max")
    ax.grid(alpha=0.3)
    ax.legend(ncol=2, fontsize=8)
    return save_png(fig, path)


def df_vs_speed(ds: xr.Dataset, model: Model, torque: float, path: Path, accuracy_class: float | None = None,
                exponent_dim: str = "mesh.exponent") -> Path:
    """Figs 6, 7, 11, 12: DF over speed at one torque, one line per exponent; the ISO curve of the
    gear's class, the speed regions shaded, points with contact loss marked."""
    fig, ax = subplots(figsize=(7, 4.5))
    sub = ds.sel(torque=torque)
    rpm = sub["rpm"].values
    _shade_regions(ax, model, rpm.max())
    lines = sub[exponent_dim].values if exponent_dim in sub.dims else [None]
    for n in lines:
        s = sub.sel({exponent_dim: n}) if n is not None else sub
        df = s["df"].values
        ax.plot(rpm, df, "-", lw=1.2, label=f"n = {n:g}" if n is not None else "gearcore")
        loss = s["contact_class"].values > 0
        if loss.any():
            ax.plot(rpm[loss], df[loss], "o", ms=3, mfc="none", color="red",
                    label=f"contact loss (n = {n:g})" if n is not None else "contact loss")
    if accuracy_class is not None:
        v = analysis.pitch_line_velocity(model, rpm)
        kv, valid, _ = analysis.iso_kv(v, accuracy_class)
        ax.plot(rpm, kv, "k-", lw=1.5, label=f"ISO Kv, C = {accuracy_class:.3g}")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("dynamic factor DF (-)")
    ax.set_title(f"DF against speed at {torque:g} N m")
    ax.set_xlim(rpm.min(), rpm.max())
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return save_png(fig, path)


def _at(ds: xr.Dataset, torque: float, exponent: float | None, exponent_dim: str) -> xr.Dataset:
    """The sweep at one torque (and one exponent where the sweep has that dimension)."""
    sub = ds.sel(torque=torque)
    if exponent is not None and exponent_dim in sub.dims:
        sub = sub.sel({exponent_dim: exponent})
    return sub


def order_lines(ds: xr.Dataset, torque: float, exponent: float | None, path: Path,
                exponent_dim: str = "mesh.exponent") -> Path:
    """Figs 8, 9, 13, 14: DTE amplitude of shaft orders 1-3 and mesh orders 1-3 over speed."""
    sub = _at(ds, torque, exponent, exponent_dim)
    fig, axes = subplots(1, 2, figsize=(11, 4), sharex=True)
    rpm = sub["rpm"].values
    for i, label in enumerate(sub["order_label"].values):
        ax = axes[0] if label.startswith("shaft") else axes[1]
        ax.semilogy(rpm, sub["order_amplitude"].isel(order=i).values, label=label)
    for ax, title in zip(axes, ("shaft orders", "mesh orders")):
        ax.set_xlabel("pinion speed (rpm)")
        ax.set_ylabel("DTE amplitude (rad)")
        ax.set_title(f"{title}, {torque:g} N m" + (f", n = {exponent:g}" if exponent is not None else ""))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    return save_png(fig, path)


def order_map(ds: xr.Dataset, torque: float, exponent: float | None, path: Path,
              exponent_dim: str = "mesh.exponent") -> Path:
    """Colour map of DTE amplitude over (speed, shaft order), log scale."""
    sub = _at(ds, torque, exponent, exponent_dim)
    amp = sub["spectrum"].values  # (rpm, spectrum_order)
    fig, ax = subplots(figsize=(8, 4.5))
    with np.errstate(divide="ignore"):
        data = np.log10(np.where(amp > 0, amp, np.nan)).T
    mesh = ax.pcolormesh(sub["rpm"].values, sub["spectrum_order"].values, data, shading="nearest", cmap="viridis",
                         vmin=np.nanpercentile(data, 5), vmax=np.nanmax(data))
    fig.colorbar(mesh, ax=ax, label="log10 DTE amplitude (rad)")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("shaft order (-)")
    ax.set_title(f"DTE order map, {torque:g} N m" + (f", n = {exponent:g}" if exponent is not None else ""))
    return save_png(fig, path)


def harmonic_ratios(ds: xr.Dataset, high: float, low: float, path: Path, exponent_dim: str = "mesh.exponent") -> Path:
    """Figs 10, 15: ratios of the order amplitudes between two loads, per exponent."""
    lines = ds[exponent_dim].values if exponent_dim in ds.dims else [None]
    fig, axes = subplots(1, len(lines), figsize=(5.5 * len(lines), 4), squeeze=False)
    rpm = ds["rpm"].values
    for ax, n in zip(axes[0], lines):
        s = ds.sel({exponent_dim: n}) if n is not None else ds
        for i, label in enumerate(s["order_label"].values):
            r = analysis.harmonic_ratio(s["order_amplitude"].sel(torque=high).isel(order=i).values,
                                        s["order_amplitude"].sel(torque=low).isel(order=i).values)
            ax.semilogy(rpm, r, label=label)
        ax.axhline(high / low, color="k", ls="--", lw=0.8, label=f"load ratio {high / low:g}")
        ax.set_xlabel("pinion speed (rpm)")
        ax.set_ylabel(f"amplitude ratio {high:g} / {low:g} N m (-)")
        ax.set_title("harmonic ratios" + (f", n = {n:g}" if n is not None else ""))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    return save_png(fig, path)


def time_traces(responses: Sequence, path: Path) -> Path:
    """DTE over the record, the phase portrait (x, dx/dtau) and DMF over one mesh period."""
    fig, axes = subplots(len(responses), 3, figsize=(13, 3.0 * len(responses)), squeeze=False)
    for row, r in zip(axes, responses):
        title = f"{r.rpm:g} rpm, {r.torque:g} N m"
        row[0].plot(r.t * 1e3, r.dte * 1e3, lw=0.8)
        row[0].set_xlabel("time (ms)")
        row[0].set_ylabel("DTE (mrad)")
        row[0].set_title("DTE, " + title)
        row[1].plot(r.x, r.dx_dtau, lw=0.6)
        row[1].set_xlabel("x = S/B (-)")
        row[1].set_ylabel("dx/dtau (-)")
        row[1].set_title("phase portrait")
        spm = r.samples_per_mesh
        k = int(np.argmax(np.abs(r.dmf))) // spm * spm  # the mesh period with the largest force
        seg = slice(k, k + spm + 1)
        row[2].plot((r.t[seg] - r.t[k]) * r.mesh_frequency_hz, r.dmf[seg] / 1e3, "o-", ms=2, lw=0.8)
        row[2].axhline(r.smf / 1e3, color="k", ls="--", lw=0.8, label="SMF")
        row[2].set_xlabel("mesh cycle (-)")
        row[2].set_ylabel("DMF (kN)")
        row[2].set_title("DMF over the mesh period of the peak")
        row[2].legend(fontsize=8)
        for ax in row:
            ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_png(fig, path)


def up_down_overlay(up: xr.Dataset, down: xr.Dataset, path: Path, title: str) -> Path:
    """DF of an up and a down continuation sweep; where they differ, coexisting solutions."""
    fig, ax = subplots(figsize=(7, 4.5))
    ax.plot(up["rpm"].values, up["df"].values.ravel(), "-^", ms=3, lw=1, label="speed up")
    ax.plot(down["rpm"].values, down["df"].values.ravel(), "-v", ms=3, lw=1, label="speed down")
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("dynamic factor DF (-)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return save_png(fig, path)
