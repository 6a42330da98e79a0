"""Sinusoids by least squares: the amplitude of known lines, the frequency of the strongest line in
a range, and the common fundamental of a set of harmonic lines (a shaft speed)."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.optimize import minimize_scalar


def line_fit(t: np.ndarray, x: np.ndarray, freqs_hz: Sequence[float]) -> tuple[np.ndarray, float]:
    """Least-squares fit of sum_k (a_k cos 2πf_k t + b_k sin 2πf_k t) + c: (complex a_k − i b_k per
    line, residual sum of squares). ``t``: the sample times, s; ``x``: the samples, in any unit
    (rad for a DTE; the coefficients come out in it)."""
    cols = [np.ones_like(t)]
    for f in freqs_hz:
        w = 2 * np.pi * f * t
        cols += [np.cos(w), np.sin(w)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, x, rcond=None)
    rss = float(np.sum((x - A @ coef) ** 2))
    return coef[1::2] - 1j * coef[2::2], rss


def strongest_frequency(x: np.ndarray, fs: float, f_lo: float, f_hi: float) -> tuple[float, float]:
    """(frequency Hz, amplitude) of the strongest sinusoid between f_lo and f_hi: the zero-padded
    periodogram's peak refined by least squares on the frequency. ``x``: uniformly spaced samples,
    in any unit (rad for a DTE; the amplitude comes out in it); ``fs``: their sample rate, Hz."""
    n = x.size
    pad = 16 * n
    P = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), n=pad))
    f = np.fft.rfftfreq(pad, 1.0 / fs)
    sel = (f >= f_lo) & (f <= f_hi)
    if not sel.any():
        return math.nan, 0.0
    f0 = float(f[sel][np.argmax(P[sel])])
    t = np.arange(n) / fs
    step = fs / pad
    res = minimize_scalar(lambda v: line_fit(t, x, [v])[1], bounds=(max(f_lo, f0 - 2 * step), min(f_hi, f0 + 2 * step)),
                          method="bounded", options={"xatol": 1e-4 * step})
    c, _ = line_fit(t, x, [res.x])
    return float(res.x), float(abs(c[0]))


def fundamental(t: np.ndarray, x: np.ndarray, f0: float, orders: Sequence[float], rel_range: float = 0.02) -> float:
    """The fundamental f (Hz) near f0 whose harmonics ``orders`` · f best fit x by least squares:
    a coarse scan fine enough for the highest order, then a bounded refinement. ``t``: the sample
    times, s; ``x``: the samples, in any unit; ``f0``: the first guess, Hz; ``orders``: the
    harmonic numbers (multiples of f, dimensionless); ``rel_range``: the half-width of the scan
    around ``f0`` as a fraction of it (dimensionless)."""
    duration = float(t[-1] - t[0]) + float(t[1] - t[0])
    df = 1.0 / (8.0 * max(orders) * duration)  # a quarter turn of the highest line's phase over the record
    span = rel_range * f0
    grid = np.linspace(f0 - span, f0 + span, max(3, min(4001, int(2 * span / df) + 1)))
    rss = [line_fit(t, x, [k * g for k in orders])[1] for g in grid]
    i = int(np.argmin(rss))
    lo, hi = grid[max(0, i - 1)], grid[min(grid.size - 1, i + 1)]
    res = minimize_scalar(lambda g: line_fit(t, x, [k * g for k in orders])[1], bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-9 * f0})
    return float(res.x)
