"""A noise floor as a function of frequency (coloured noise) from a record's revolution-to-revolution
difference: everything synchronous with the shaft cancels, the noise does not.

For a residual r and the revolution period T, d(t) = r(t + T) − r(t) has the noise spectrum
S(f)·2(1 − cos 2πfT). Its Hann-windowed periodogram, divided by that factor averaged over the
window's main lobe, estimates S(f); a running median (robust to a few non-synchronous lines)
gives the level at each frequency, over the widest window that the narrower ones do not
contradict (Lepski's rule), so that a flat stretch is averaged widely and the edge of a band of
noise is followed. The level is expressed as the variance a white noise of the same
local density would have per sample (a white noise of standard deviation σ has level σ² in every
band).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .orders import fractional_shift

SMOOTHING = 1.25        # the level at f is a median over at most f / 1.25 .. 1.25 f ...
MIN_BINS = 31           # ... and at least this many bins (a median of 31 is good to ~30 %)
MIN_LINE_BINS = 15      # else a local log-log line through the nearest this many bins
# neighbouring bins of a Hann-windowed periodogram are correlated: n bins hold about n / 1.5
# independent values (its equivalent noise bandwidth, 1.5 bins)
HANN_BINS_PER_VALUE = 1.5
# how far (in standard errors of ln level) a wider smoothing window may move the level before it is
# taken to reach a level the spectrum does not have here: the two-sided 1 % normal quantile (the
# diagnosis passes its own, rule.determined_sigmas(), at its familywise rate)
LEVEL_SIGMAS = 2.576


@dataclass(frozen=True)
class NoiseFloor:
    """Noise level as a function of frequency (log-frequency smoothed, so that coloured noise is
    followed down to the lowest bins)."""

    freqs_hz: np.ndarray
    level: np.ndarray        #: white-equivalent variance per sample, rad^2
    method: str              #: "revolution_difference" or "residual_median" (short records)
    #: variance of ln(level) as an estimate (a median of n periodogram bins: ~3/n): how far the
    #: floor itself may be off, which a test of the residual against it must allow for
    ln_var: np.ndarray | None = None

    def at(self, f_hz: np.ndarray) -> np.ndarray:
        """Level at frequencies (log-log interpolation; the end values outside)."""
        f = np.clip(np.asarray(f_hz, float), self.freqs_hz[0], self.freqs_hz[-1])
        return np.exp(np.interp(np.log(f), np.log(self.freqs_hz), np.log(self.level)))

    def ln_var_at(self, f_hz: np.ndarray) -> np.ndarray:
        """Variance of ln(level) at frequencies (0 where unknown)."""
        if self.ln_var is None:
            return np.zeros(np.shape(f_hz))
        f = np.clip(np.asarray(f_hz, float), self.freqs_hz[0], self.freqs_hz[-1])
        return np.interp(np.log(f), np.log(self.freqs_hz), self.ln_var)

    def band_rms(self, f_bins_hz: np.ndarray, n_samples: int) -> float:
        """RMS (rad) of the noise band-limited to the rfft bins ``f_bins_hz`` of a record of
        ``n_samples`` samples (the number of samples the rfft was taken over)."""
        return math.sqrt(float(np.sum(self.at(f_bins_hz))) * 2.0 / n_samples)


def _exponential_loglog(x: np.ndarray, y: np.ndarray, x0: float) -> tuple[float, float]:
    """(ln(mean) at x0, its variance) of exponential values y whose ln(mean) is a straight line in
    x, by maximum likelihood, robust to a line of the signal in a few bins (values far above the fit dropped).

    Not a least-squares line through ln y: ln of an exponential value has a heavy lower tail (one
    bin in 150 lies 5 below its mean), and three such bins among a dozen tilt the line so far that
    the floor extrapolated to the lowest bins is off by orders of magnitude. The likelihood
    sum(y/mu + ln mu) weighs a low value by y/mu, not by ln y."""
    A = np.column_stack([np.ones_like(x), x - x0])
    # start from the least-squares line through ln y (E[ln X] = ln mean - Euler's gamma): biased by
    # low values, but not pulled up by a strong line, so that the first trimming finds the line
    ly = np.log(np.maximum(y, 1e-300))
    coef = np.linalg.lstsq(A, ly, rcond=None)[0] + np.array([np.euler_gamma, 0.0])
    keep = y * np.exp(-(A @ coef)) < 8.0
    if keep.sum() < 4:
        keep = np.ones(x.size, bool)
    for _ in range(5):
        Ak, yk = A[keep], y[keep]
        for _ in range(30):  # Newton steps on the exponential likelihood (log link)
            ratio = yk * np.exp(-(Ak @ coef))
            grad = Ak.T @ (1.0 - ratio)
            hess = (Ak * ratio[:, None]).T @ Ak
            step = np.linalg.solve(hess + 1e-12 * np.eye(2), grad)
            coef = coef - np.clip(step, -2.0, 2.0)
            if np.max(np.abs(step)) < 1e-8:
                break
        new = y * np.exp(-(A @ coef)) < 8.0   # P(X > 8 mean) = 3e-4: a signal's line, not the noise
        if new.sum() < 4 or np.array_equal(new, keep):
            break
        keep = new
    cov = np.linalg.inv(A[keep].T @ A[keep] + 1e-12 * np.eye(2))  # the likelihood's Fisher information
    return float(coef[0]), HANN_BINS_PER_VALUE * float(cov[0, 0])


def _adaptive_median(ru: np.ndarray, centre: int, lo: int, hi: int, bins_per_value: float,
                     sigmas: float) -> tuple[float, float]:
    """(level, variance of ln level) at the bin index ``centre`` from the exponential values
    ``ru``: the median of the MIN_BINS nearest bins, then of twice, four times as many ... up to
    the whole of [lo, hi), each wider window taken only while its ln level lies within ``sigmas``
    standard errors of every narrower window's (Lepski's rule: a wider window averages more,
    until it reaches a level the spectrum does not have here, as beyond the edge of a band)."""
    ln2 = math.log(2.0)
    kept: list[tuple[float, float]] = []
    n = MIN_BINS
    while True:
        n = min(n, hi - lo)
        a = min(max(centre - n // 2, lo), hi - n)
        ln_level = math.log(max(float(np.median(ru[a:a + n])) / ln2, 1e-300))
        var = bins_per_value / (n * ln2 * ln2)
        if any(abs(ln_level - l0) > sigmas * math.sqrt(v0) for l0, v0 in kept):
            break
        kept.append((ln_level, var))
        if n == hi - lo:
            break
        n *= 2
    ln_level, var = kept[-1]
    return math.exp(ln_level), var


def _smoothed(ratio: np.ndarray, f: np.ndarray, ok: np.ndarray, f_lo: float, f_hi: float,
              bins_per_value: float = HANN_BINS_PER_VALUE,
              sigmas: float = LEVEL_SIGMAS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Running median of ratio over at most f/SMOOTHING .. f SMOOTHING (at least MIN_BINS usable
    bins, the window chosen by :func:`_adaptive_median` with ``sigmas``, dimensionless), on a grid
    from f_lo to f_hi: log-spaced, and at every (MIN_BINS // 2)-th usable bin, so that the
    narrowest windows overlap by half and an edge they follow is not lost between grid points;
    the median of exponential values is ln 2 x their mean. Returns (grid, level, variance of ln
    level): the median of n independent exponential values has var(ln median) = 1 / (n ln^2 2)."""
    fu, ru = f[ok], ratio[ok]
    if fu.size < MIN_LINE_BINS:
        raise ValueError("noise floor: too few usable frequency bins in the band")
    g_lo, g_hi = max(min(f_lo, fu[0]), 1e-3), max(f_hi, fu[0] * 1.01)
    inside = fu[(fu > g_lo) & (fu < g_hi)][:: MIN_BINS // 2]
    grid = np.union1d(np.geomspace(g_lo, g_hi, 48), inside)
    level, ln_var = np.empty(grid.size), np.empty(grid.size)
    for i, g in enumerate(grid):
        lo, hi = np.searchsorted(fu, g / SMOOTHING), np.searchsorted(fu, g * SMOOTHING)
        if hi - lo >= MIN_BINS:
            level[i], ln_var[i] = _adaptive_median(ru, int(np.searchsorted(fu, g)), int(lo), int(hi),
                                                   bins_per_value, sigmas)
            continue
        # too few bins near g (the low end, where coloured noise is steep and short records hold
        # few bins): a straight line in log-log through the nearest bins, by the exponential
        # likelihood; local, so that a band of noise is followed rather than averaged with white
        near = np.sort(np.argsort(np.abs(np.log(fu) - math.log(g)))[:MIN_LINE_BINS])
        # below the lowest usable bin nothing is measured: the level there is held at the lowest
        # bin's (not extrapolated along a steep slope), its uncertainty a factor f_lowest / f
        below = max(math.log(fu[0] / g), 0.0)
        ln_level, ln_var[i] = _exponential_loglog(np.log(fu[near]), ru[near], math.log(max(g, fu[0])))
        ln_var[i] += below * below
        level[i] = math.exp(ln_level)
    return grid, np.maximum(level, 1e-300), ln_var


def _difference_ratio(r: np.ndarray, fs: float, period_s: float) -> tuple[np.ndarray, np.ndarray] | None:
    """(frequencies, noise-level samples) of a record's revolution difference, or None when the
    record is too short (one period plus 256 samples)."""
    n = r.size
    m = int(math.ceil(fs * period_s))
    margin = 16
    if n - m - 2 * margin < 256:
        return None
    shifted, valid = fractional_shift(r, fs * period_s)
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
    return f[ok], P[ok] / eff[ok] / np.sum(h ** 2)


def noise_floor(residual: np.ndarray, fs: float, period_s: float, f_hi: float, f_lo: float = 0.0) -> NoiseFloor:
    """Noise level of a residual (rad) sampled at ``fs`` whose synchronous content repeats every
    ``period_s``, from ``f_lo`` to ``f_hi`` Hz. Records shorter than one period plus 256 samples
    fall back to the median of the residual's own periodogram (method "residual_median": an upper
    bound, since synchronous lines cannot be told from noise there)."""
    return pooled_noise_floor([(residual, fs, period_s)], f_hi, f_lo)


def pooled_noise_floor(records: list[tuple[np.ndarray, float, float]], f_hi: float, f_lo: float = 0.0,
                       floor: float = 0.0, sigmas: float = LEVEL_SIGMAS) -> NoiseFloor:
    """One noise level from several records of the same sensor chain, (residual, fs, period) each:
    their difference samples pooled on one frequency axis, so that a short record's few
    low-frequency bins are not on their own. ``period`` (s) is the one after which both shafts are
    back where they were (the pair's period: every line of either shaft cancels in the difference,
    a gear order at a fractional pinion order too). ``floor``: the lowest level the record's own
    resolution allows (rad^2 per sample, :func:`quantisation_variance`; 0: unknown). ``sigmas``
    (dimensionless): how far a wider smoothing window may move the level (:func:`_adaptive_median`)."""
    parts = [p for p in (_difference_ratio(np.asarray(r, float), fs, T) for r, fs, T in records) if p is not None]
    if not parts:
        return _residual_median(records, f_lo, f_hi, floor, sigmas)
    f = np.concatenate([p[0] for p in parts])
    ratio = np.concatenate([p[1] for p in parts])
    order = np.argsort(f)
    f, ratio = f[order], ratio[order]
    grid, level, ln_var = _smoothed(ratio, f, np.ones(f.size, bool), f_lo, f_hi, sigmas=sigmas)
    return NoiseFloor(grid, np.maximum(level, floor), "revolution_difference", ln_var)


def _residual_median(records: list[tuple[np.ndarray, float, float]], f_lo: float, f_hi: float,
                     floor: float, sigmas: float = LEVEL_SIGMAS) -> NoiseFloor:
    """The running median of the records' own periodograms, pooled (an upper bound: where a
    record is shorter than the pair's period, its lines cannot be told from the noise; the median
    is robust to the few bins they hold)."""
    fs_all, ps = [], []
    for r, fs, _ in records:
        r = np.asarray(r, float)
        h = np.hanning(r.size)
        fs_all.append(np.fft.rfftfreq(r.size, 1.0 / fs))
        ps.append(np.abs(np.fft.rfft((r - r.mean()) * h)) ** 2 / np.sum(h ** 2))
    f, P = np.concatenate(fs_all), np.concatenate(ps)
    order = np.argsort(f)
    f, P = f[order], P[order]
    grid, level, ln_var = _smoothed(P, f, f > 0, f_lo, f_hi, sigmas=sigmas)
    return NoiseFloor(grid, np.maximum(level, floor), "residual_median", ln_var)


def quantisation_variance(counts_per_rev: tuple[float, float] | None, teeth: tuple[int, int]) -> float:
    """Variance (rad^2 per sample) the encoders' resolution alone puts on the DTE theta1 - (z2/z1)
    theta2: a count is 2 pi / counts rad, a rounded angle is off by a uniform error of variance
    count^2 / 12, the two encoders independently. 0 when the resolution is not known."""
    if not counts_per_rev:
        return 0.0
    q1, q2 = (2.0 * math.pi / float(c) for c in counts_per_rev)
    ratio = float(teeth[1]) / float(teeth[0])
    return (q1 * q1 + ratio * ratio * q2 * q2) / 12.0
