"""A noise floor per frequency band (coloured noise) from a record's revolution-to-revolution
difference: everything synchronous with the shaft cancels, the noise does not.

For a residual r and the revolution period T, d(t) = r(t + T) − r(t) has the noise spectrum
S(f)·2(1 − cos 2πfT). Its Hann-windowed periodogram, divided by that factor averaged over the
window's main lobe, estimates S(f); the median per band (robust to a few non-synchronous lines)
gives the level of each band. The level is expressed as the variance a white noise of the same
local density would have per sample (a white noise of standard deviation σ has level σ² in every
band).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .orders import fractional_shift

MIN_BINS_PER_BAND = 12


@dataclass(frozen=True)
class NoiseFloor:
    """Noise level per band: ``level[i]`` applies to ``edges_hz[i] < f <= edges_hz[i+1]``."""

    edges_hz: np.ndarray
    level: np.ndarray        #: white-equivalent variance per sample, rad^2
    method: str              #: "revolution_difference" or "residual_median" (short records)

    def at(self, f_hz: np.ndarray) -> np.ndarray:
        """Level at frequencies (the nearest band outside the edges)."""
        i = np.searchsorted(self.edges_hz, np.asarray(f_hz, float), side="left") - 1
        return self.level[np.clip(i, 0, self.level.size - 1)]

    def band_rms(self, f_bins_hz: np.ndarray, n_samples: int) -> float:
        """RMS (rad) of the noise band-limited to the rfft bins ``f_bins_hz`` of an n-sample record."""
        return math.sqrt(float(np.sum(self.at(f_bins_hz))) * 2.0 / n_samples)


def band_edges(f_lo: float, f_hi: float, df: float, count: int = 8) -> np.ndarray:
    """Log-spaced band edges from f_lo to f_hi, merged so that each band holds enough bins."""
    edges = list(np.geomspace(max(f_lo, df), f_hi, count + 1))
    out = [edges[0]]
    for e in edges[1:]:
        if (e - out[-1]) / df >= MIN_BINS_PER_BAND or e == edges[-1]:
            out.append(e)
    if len(out) > 2 and (out[-1] - out[-2]) / df < MIN_BINS_PER_BAND:
        del out[-2]
    out[0] = 0.0
    return np.array(out)


def _band_medians(ratio: np.ndarray, f: np.ndarray, ok: np.ndarray, edges: np.ndarray) -> np.ndarray:
    levels = np.empty(edges.size - 1)
    for i in range(levels.size):
        sel = ok & (f > edges[i]) & (f <= edges[i + 1])
        levels[i] = np.median(ratio[sel]) / math.log(2.0) if sel.sum() >= 3 else np.nan
    good = np.isfinite(levels)
    if not good.any():
        raise ValueError("noise floor: no usable frequency bin in the band")
    return np.interp(np.arange(levels.size), np.flatnonzero(good), levels[good])


def noise_floor(residual: np.ndarray, fs: float, period_s: float, f_hi: float, f_lo: float = 0.0,
                bands: int = 8) -> NoiseFloor:
    """Noise level per band of a residual (rad) sampled at ``fs`` whose synchronous content repeats
    every ``period_s``; bands from ``f_lo`` to ``f_hi`` Hz. Records shorter than one period plus 256
    samples fall back to the median of the residual's own periodogram (method "residual_median":
    an upper bound, since synchronous lines cannot be told from noise there)."""
    r = np.asarray(residual, float)
    n = r.size
    lag = fs * period_s
    m = int(math.ceil(lag))
    margin = 16
    if n - m - 2 * margin < 256:
        return _residual_median(r, fs, f_lo, f_hi, bands)
    shifted, valid = fractional_shift(r, lag)
    d = (shifted - r)[valid][margin:-margin]
    d = d - d.mean()
    nd = d.size
    h = np.hanning(nd)
    P = np.abs(np.fft.rfft(d * h)) ** 2
    f = np.fft.rfftfreq(nd, 1.0 / fs)
    # the factor 2(1 - cos 2 pi f T) averaged over the window's main lobe (8x finer grid)
    over = 8
    W = np.abs(np.fft.fft(h, over * nd)) ** 2
    W /= W.sum()

    f_fine = np.arange(over * nd) * fs / (over * nd)
    factor = 2.0 * (1.0 - np.cos(2 * np.pi * f_fine * period_s))
    eff = np.real(np.fft.ifft(np.fft.fft(factor) * np.conj(np.fft.fft(W))))[::over][: f.size]
    ok = (eff > 0.5) & (f > 0)
    ratio = np.where(ok, P / np.maximum(eff, 1e-12) / np.sum(h ** 2), np.nan)
    edges = band_edges(f_lo, f_hi, fs / nd, bands)
    return NoiseFloor(edges, _band_medians(ratio, f, ok, edges), "revolution_difference")


def _residual_median(r: np.ndarray, fs: float, f_lo: float, f_hi: float, bands: int) -> NoiseFloor:
    n = r.size
    h = np.hanning(n)
    P = np.abs(np.fft.rfft((r - r.mean()) * h)) ** 2 / np.sum(h ** 2)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    edges = band_edges(f_lo, f_hi, fs / n, bands)
    return NoiseFloor(edges, _band_medians(P, f, f > 0, edges), "residual_median")
