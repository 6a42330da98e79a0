"""Figures of a :class:`~gearcore.diagnosis.result.Diagnosis`, drawn from what it holds (nothing
is simulated again): the residual before and after each added cause as synchronous averages and
order spectra, each cause's contribution per point, the measured speed per point.

Each function returns the matplotlib Figure and writes a PNG when given a path."""
from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..plotting import save_png, subplots
from ..signal.angle import order_spectrum_of, synchronous_average


def _stage_labels(d: Any) -> list[str]:
    names = [c["effect"] for c in d.causes]
    return ["nominal"] + [f"+ {n}" for n in names]


def _telling(d: Any) -> int:
    """The record where the nominal residual stands highest over its noise."""
    recs, res0 = d.data["records"], d.data["residuals"][0]
    return int(np.argmax([np.mean(res0[i] ** 2) / np.mean(r.noise.level) for i, r in enumerate(recs)]))


def _signature_orders(d: Any, max_order: float) -> list[tuple[float, str]]:
    """Orders (pinion) to mark: mesh orders, the gear's once-per-rev, and each cause's own."""
    z1, z2 = (int(z) for z in d.data["model"]["gear.teeth"])
    marks = [(k * z1, "mesh") for k in range(1, int(max_order // z1) + 1)]
    if z1 != z2:
        marks.append((z1 / z2, "gear 1x"))
    rec = d.data["records"][_telling(d)]
    for c in d.causes:
        p = c["parameters"]
        ratio = z1 / z2 if p.get("shaft") == "gear" else 1.0
        if "order" in p:
            marks.append((float(p["order"]) * ratio, c["effect"]))
        elif "frequency_hz" in p:
            marks.append((float(p["frequency_hz"]) / (rec.rpm / 60.0), c["effect"]))
    return [(o, n) for o, n in marks if 0 < o <= max_order]


def residuals(d: Any, path: str | Path | None = None):
    """Synchronous average over the pinion angle (and the gear's when a gear-side cause is in
    play) and order spectrum of the residual, before and after each cause, at the telling point."""
    i = _telling(d)
    rec = d.data["records"][i]
    gear_side = any(c["parameters"].get("shaft") == "gear" for c in d.causes)
    ncols = 3 if gear_side else 2
    fig, axes = subplots(1, ncols, figsize=(6.2 * ncols, 4.2), squeeze=False)
    axes = axes[0]
    z1, z2 = (int(z) for z in d.data["model"]["gear.teeth"])
    spr = max(8 * z1, 64)
    max_order = min(3 * z1, rec.band_hz[1] / (rec.rpm / 60.0))
    for k, (label, res) in enumerate(zip(_stage_labels(d), d.data["residuals"])):
        r = res[i]
        if r is None:
            continue
        sa = synchronous_average(rec.t, r, rec.rpm, spr)
        axes[0].plot(np.degrees(sa.angle_rad), sa.average * 1e6, lw=1, label=label)
        orders, amp = order_spectrum_of(SimpleNamespace(t=rec.t, dte=r, rpm=rec.rpm), max_order, spr)
        axes[1].semilogy(orders[1:], np.maximum(amp[1:], 1e-12), lw=0.8, label=label)
        if gear_side:
            sg = synchronous_average(rec.t, r, rec.rpm * z1 / z2, max(8 * z2, 64))
            axes[2].plot(np.degrees(sg.angle_rad), sg.average * 1e6, lw=1, label=label)
    for o, name in _signature_orders(d, max_order):
        axes[1].axvline(o, color="0.6", lw=0.6, ls=":")
        axes[1].text(o, axes[1].get_ylim()[1], name, rotation=90, fontsize=6, va="top", ha="right")
    axes[0].set_xlabel("pinion angle from the marker (deg)")
    axes[0].set_ylabel("residual, synchronous average (urad)")
    axes[1].set_xlabel("pinion order (-)")
    axes[1].set_ylabel("residual amplitude (rad)")
    axes[0].set_title(f"{rec.file}: {rec.rpm_nominal:g} rpm, {rec.torque:g} N m")
    axes[1].set_title("order spectrum of the residual")
    if gear_side:
        axes[2].set_xlabel("gear angle (deg)")
        axes[2].set_title("synchronous average over the gear")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    if path is not None:
        save_png(fig, path)
    return fig


def contributions(d: Any, path: str | Path | None = None):
    """RMS of each cause's contribution (the residual it removed) at every point, held-out points
    hatched, with the noise floor of each point."""
    recs, stages = d.data["records"], d.data["residuals"]
    held = {b.rec for b in d.data["blocks"] if b.heldout}
    fig, ax = subplots(figsize=(max(7.0, 0.45 * len(recs)), 4.2))
    x = np.arange(len(recs))
    width = 0.8 / max(1, len(d.causes))
    for k, c in enumerate(d.causes):
        vals = [math.sqrt(float(np.mean((stages[k][i] - stages[k + 1][i]) ** 2)))
                if stages[k][i] is not None and stages[k + 1][i] is not None else 0.0 for i in range(len(recs))]
        bars = ax.bar(x + (k - (len(d.causes) - 1) / 2) * width, vals, width, label=c["effect"])
        for i, b in enumerate(bars):
            if i in held:
                b.set_hatch("//")
    floor = [math.sqrt(float(np.mean(r.noise.level))) for r in recs]
    ax.plot(x, floor, "k_", ms=14, label="noise floor")
    ax.set_yscale("log")
    ax.set_xticks(x, [f"{r.rpm_nominal:g}/{r.torque:g}" + (" (h)" if i in held else "") for i, r in enumerate(recs)],
                  rotation=70, fontsize=7)
    ax.set_xlabel("point: rpm / N m ((h): held out, hatched)")
    ax.set_ylabel("contribution to the DTE, RMS (rad)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    if path is not None:
        save_png(fig, path)
    return fig


def speed(d: Any, path: str | Path | None = None):
    """Measured against nominal speed per point (parts per million), held-out points apart."""
    recs = d.data["records"]
    held = {b.rec for b in d.data["blocks"] if b.heldout}
    fig, ax = subplots(figsize=(7.0, 4.0))
    for flag, style, label in ((False, "o", "fitted"), (True, "s", "held out")):
        idx = [i for i in range(len(recs)) if (i in held) == flag]
        ax.plot([recs[i].rpm_nominal for i in idx],
                [1e6 * (d.speed[recs[i].file]["measured_rpm"] / recs[i].rpm_nominal - 1) for i in idx],
                style, mfc="none" if flag else None, label=label)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("nominal speed (rpm)")
    ax.set_ylabel("measured / nominal - 1 (ppm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if path is not None:
        save_png(fig, path)
    return fig
