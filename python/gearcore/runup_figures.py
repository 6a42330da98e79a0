"""Figures of a run-up: the waterfall (DTE order spectrum against speed), the Campbell diagram
(frequency against speed with the order lines, the linear natural frequencies and the paper's speed
regions) and the order tracks; and a measured waterfall beside the model's with their difference."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .analysis import REGION_EDGES
from .plotting import subplots
from .runup import order_label
from .signal.order_tracking import OrderTracks, Waterfall

_FLOOR_DB = -200.0


def _db(amplitude_rad: np.ndarray) -> np.ndarray:
    """Amplitude in dB re 1 rad."""
    return 20.0 * np.log10(np.maximum(np.asarray(amplitude_rad, float), 10 ** (_FLOOR_DB / 20)))


def _image(ax: Any, wf: Waterfall, values_db: np.ndarray, norm: Normalize, cmap: str = "viridis") -> Any:
    order_edges = np.concatenate([wf.orders - 0.5 / wf.window_revolutions, [wf.orders[-1] + 0.5 / wf.window_revolutions]])
    idx = np.argsort(wf.speed_rpm)
    s = wf.speed_rpm[idx]
    mid = 0.5 * (s[1:] + s[:-1]) if s.size > 1 else s
    speed_edges = np.concatenate([[s[0] - (mid[0] - s[0]) if s.size > 1 else s[0] - 1], mid,
                                  [s[-1] + (s[-1] - mid[-1]) if s.size > 1 else s[-1] + 1]])
    return ax.pcolormesh(order_edges, speed_edges, values_db[idx], norm=norm, cmap=cmap, shading="flat",
                         rasterized=True)


def _norm(*amplitudes: np.ndarray, span_db: float = 80.0) -> Normalize:
    top = max(float(np.max(_db(a))) for a in amplitudes)
    return Normalize(vmin=top - span_db, vmax=top)


def waterfall_figure(wf: Waterfall, z1: int, title: str = "") -> Figure:
    """The waterfall as an image: pinion order across, speed up, DTE amplitude in dB re 1 rad."""
    fig, ax = subplots(figsize=(7.5, 5.0))
    im = _image(ax, wf, _db(wf.amplitude), _norm(wf.amplitude))
    for m in (1, 2, 3):
        if m * z1 <= wf.orders[-1]:
            ax.axvline(m * z1, color="w", lw=0.5, ls=":")
    ax.set_xlabel("pinion order")
    ax.set_ylabel("pinion speed (rpm)")
    ax.set_title(title or "DTE waterfall")
    fig.colorbar(im, ax=ax, label="DTE amplitude (dB re 1 rad)")
    return fig


def campbell_figure(wf: Waterfall, z1: int, natural_frequencies_hz: Sequence[float], fn_hz: float,
                    title: str = "") -> Figure:
    """Frequency against speed: every waterfall line within 60 dB of the largest as a dot coloured by
    its amplitude, the lines of shaft orders 1-3 and mesh orders 1-3, the linear natural
    frequencies, and the speed regions of the paper (N = f_mesh / f_n at 0.85, 1.15, 1.5)."""
    fig, ax = subplots(figsize=(7.5, 5.0))
    freq = wf.frequencies_hz()
    db = _db(wf.amplitude)
    norm = _norm(wf.amplitude, span_db=60.0)
    keep = db >= norm.vmin
    speed = np.broadcast_to(wf.speed_rpm[:, None], db.shape)
    order = np.argsort(db[keep])
    sc = ax.scatter(speed[keep][order], freq[keep][order], c=db[keep][order], s=2, norm=norm, cmap="viridis",
                    rasterized=True)
    s = np.array([wf.speed_rpm.min(), wf.speed_rpm.max()])
    for k, style in ((1, ":"), (2, ":"), (3, ":"), (z1, "-"), (2 * z1, "-"), (3 * z1, "-")):
        ax.plot(s, k * s / 60.0, color="0.4", lw=0.8, ls=style)
        ax.annotate(order_label(k, z1), (s[1], k * s[1] / 60.0), fontsize=7, color="0.3",
                    xytext=(2, 0), textcoords="offset points")
    for f in natural_frequencies_hz:
        ax.axhline(f, color="tab:red", lw=1.0, ls="--")
        ax.annotate(f"linear mode {f:.0f} Hz", (s[0], f), fontsize=7, color="tab:red", xytext=(2, 2),
                    textcoords="offset points")
    bounds = [N * fn_hz * 60.0 / z1 for N in REGION_EDGES]
    names = ("sub-critical", "resonance", "transitional", "super-critical")
    edges = [s[0], *[b for b in bounds], max(s[1], bounds[-1])]
    for i, name in enumerate(names):
        lo, hi = max(edges[i], s[0]), min(edges[i + 1], s[1])
        if hi > lo:
            ax.axvspan(lo, hi, color=("0.97", "tab:orange", "0.9", "0.97")[i], alpha=0.25, lw=0)
            ax.text(0.5 * (lo + hi), 0.98, name, transform=ax.get_xaxis_transform(), ha="center", va="top",
                    fontsize=7)
    ax.set_xlim(s)
    ax.set_ylim(0, max(3.3 * z1 * s[1] / 60.0, 1.1 * max(natural_frequencies_hz, default=0)))
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("frequency (Hz)")
    ax.set_title(title or "Campbell diagram of the DTE")
    fig.colorbar(sc, ax=ax, label="DTE amplitude (dB re 1 rad)")
    return fig


def tracks_figure(tracks: OrderTracks, z1: int, title: str = "") -> Figure:
    """Amplitude (log) and phase of every tracked order against speed."""
    fig, (a1, a2) = subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    for j, o in enumerate(tracks.orders):
        a1.semilogy(tracks.speed_rpm, tracks.amplitude[:, j], lw=0.9, label=order_label(o, z1))
        a2.plot(tracks.speed_rpm, np.unwrap(tracks.phase_rad[:, j]), lw=0.9)
    a1.set_ylabel("DTE amplitude (rad)")
    a1.legend(fontsize=7, ncol=3)
    a2.set_ylabel("phase (rad, unwrapped)")
    a2.set_xlabel("pinion speed (rpm)")
    a1.set_title(title or f"DTE order tracks ({tracks.window_revolutions}-revolution windows)")
    return fig


def comparison_figure(measured: Waterfall, model: Waterfall, difference_db: np.ndarray, title: str = "") -> Figure:
    """Measured waterfall | model waterfall (the same colour scale) | their difference in dB
    (measured − model, on the measured windows)."""
    fig, axes = subplots(1, 3, figsize=(14.0, 4.8), sharey=True)
    norm = _norm(measured.amplitude, model.amplitude)
    im = _image(axes[0], measured, _db(measured.amplitude), norm)
    _image(axes[1], model, _db(model.amplitude), norm)
    lim = max(3.0, float(np.nanpercentile(np.abs(difference_db), 99)))
    im2 = _image(axes[2], measured, difference_db, Normalize(-lim, lim), cmap="RdBu_r")
    for ax, name in zip(axes, ("measured", "nominal model", "measured − model")):
        ax.set_title(name)
        ax.set_xlabel("pinion order")
    axes[0].set_ylabel("pinion speed (rpm)")
    fig.colorbar(im, ax=axes[:2].tolist(), label="DTE amplitude (dB re 1 rad)", shrink=0.9)
    fig.colorbar(im2, ax=axes[2], label="difference (dB)")
    if title:
        fig.suptitle(title)
    return fig


__all__ = ["campbell_figure", "comparison_figure", "tracks_figure", "waterfall_figure"]
