"""Order tracking through a speed ramp: a record (simulated or measured, uniformly sampled in time)
is resampled to the pinion angle (computed from a speed profile or measured by an encoder) and cut
into short windows of a few whole revolutions; each window's order spectrum is exact at the orders
that are multiples of 1/window_revs (the shaft and mesh orders), so the amplitude and phase of an
order against the window's mean speed form its track, and the spectra side by side the waterfall.

The angle grid is uniform at ``samples_per_rev`` per revolution (:func:`gearcore.signal.resample_to_angle`,
a cubic spline through the samples). Content above ``samples_per_rev / 2`` orders folds back; the
record's own sample rate must cover the highest order of interest at the top speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .angle import resample_to_angle


@dataclass(eq=False)
class OrderTracks:
    """Amplitude and phase of chosen orders against speed, one row per window.

    The signal is ≈ ``amplitude · sin(order · θ + phase_rad)`` within a window, θ the pinion angle
    from its marker.
    """

    time_s: np.ndarray          #: centre time of each window, s
    speed_rpm: np.ndarray       #: mean pinion speed over each window, rev/min
    orders: np.ndarray          #: pinion orders tracked (dimensionless)
    amplitude: np.ndarray       #: (windows, orders), in the signal's unit
    phase_rad: np.ndarray       #: (windows, orders), rad
    window_revolutions: int     #: whole pinion revolutions per window

    def at_speed(self, order: float, rpm: float) -> float:
        """Amplitude of ``order`` interpolated at pinion speed ``rpm`` (rev/min), signal's unit."""
        j = int(np.argmin(np.abs(self.orders - order)))
        if abs(self.orders[j] - order) > 1e-9:
            raise ValueError(f"order {order:g}: not tracked; tracked orders: {', '.join(f'{o:g}' for o in self.orders)}")
        lo, hi = float(np.min(self.speed_rpm)), float(np.max(self.speed_rpm))
        if not lo <= rpm <= hi:
            raise ValueError(f"rpm = {rpm:g}: outside the tracked speeds {lo:.6g} to {hi:.6g} rev/min")
        idx = np.argsort(self.speed_rpm)
        return float(np.interp(rpm, self.speed_rpm[idx], self.amplitude[idx, j]))


@dataclass(eq=False)
class Waterfall:
    """The order spectrum of every window against its mean speed."""

    time_s: np.ndarray          #: centre time of each window, s
    speed_rpm: np.ndarray       #: mean pinion speed over each window, rev/min
    orders: np.ndarray          #: pinion orders of the lines, resolution 1/window_revolutions
    amplitude: np.ndarray       #: (windows, lines), single-sided amplitudes in the signal's unit
    window_revolutions: int

    def frequencies_hz(self) -> np.ndarray:
        """(windows, lines): the frequency of every line, order × speed / 60, Hz."""
        return self.orders[None, :] * self.speed_rpm[:, None] / 60.0


@dataclass(eq=False)
class _Windows:
    time_s: np.ndarray
    speed_rpm: np.ndarray
    spectra: np.ndarray      # complex coefficients c with x ≈ Re(c e^{i k θ}), (windows, bins)
    orders: np.ndarray
    revs: int


def _windows(t: ArrayLike, signal: ArrayLike, angle_rad: ArrayLike, window_revs: int, hop_revs: int | None,
             samples_per_rev: int) -> _Windows:
    if int(window_revs) != window_revs or window_revs < 1:
        raise ValueError(f"window_revs = {window_revs!r}: expected a whole number of revolutions >= 1")
    hop = int(window_revs if hop_revs is None else hop_revs)
    if hop != (window_revs if hop_revs is None else hop_revs) or hop < 1:
        raise ValueError(f"hop_revs = {hop_revs!r}: expected a whole number of revolutions >= 1")
    tt = np.asarray(t, dtype=float)
    theta = np.asarray(angle_rad, dtype=float)
    if theta.shape != tt.shape:
        raise ValueError(f"angle_rad: expected one pinion angle per sample ({tt.size}), got shape {theta.shape}")
    if theta.size > 1 and theta[-1] < theta[0]:
        theta = -theta  # a record of a shaft counting the other way: the rotation counts as positive
    grid, values = resample_to_angle(tt, signal, None, int(samples_per_rev), angle_rad=theta)
    spr = int(samples_per_rev)
    w = int(window_revs)
    n = w * spr
    total = values.size // spr
    if total < w:
        raise ValueError(f"record: covers {total} whole pinion revolution(s); expected at least window_revs = {w}")
    starts = np.arange(0, total - w + 1, hop) * spr
    keep = np.concatenate([[True], np.diff(theta) > 0])
    t_grid = np.interp(grid, theta[keep], tt[keep])
    idx = starts[:, None] + np.arange(n)[None, :]
    x = values[idx]
    spec = np.fft.rfft(x, axis=1) / n
    k = np.arange(spec.shape[1]) / w                      # orders of the lines
    theta0 = grid[starts]                                   # absolute angle of each window's first sample
    coef = 2.0 * spec * np.exp(-1j * np.outer(theta0, k))  # relative to the marker
    coef[:, 0] *= 0.5
    t0, t1 = t_grid[starts], t_grid[starts + n - 1] + (t_grid[starts + n - 1] - t_grid[starts + n - 2])
    speed = w * 60.0 / (t1 - t0)
    return _Windows(time_s=0.5 * (t0 + t1), speed_rpm=speed, spectra=coef, orders=k, revs=w)


def track_orders(t: ArrayLike, signal: ArrayLike, angle_rad: ArrayLike, orders: ArrayLike, window_revs: int = 4,
                 hop_revs: int | None = None, samples_per_rev: int = 1024) -> OrderTracks:
    """Order tracks of ``signal`` sampled at times ``t`` (s) with pinion angles ``angle_rad`` (rad
    from the marker, increasing; a decreasing record is turned round): the amplitude and phase of
    each of ``orders`` (pinion orders, multiples of 1/window_revs) over windows of ``window_revs``
    whole revolutions, every ``hop_revs`` revolutions (default: adjacent windows), on an angle grid
    of ``samples_per_rev`` samples per revolution."""
    k = np.atleast_1d(np.asarray(orders, dtype=float))
    win = _windows(t, signal, angle_rad, window_revs, hop_revs, samples_per_rev)
    bins = k * win.revs
    if np.any(np.abs(bins - np.round(bins)) > 1e-9) or np.any(k < 0):
        raise ValueError(f"orders: expected orders >= 0 that are multiples of 1/window_revs = 1/{win.revs}")
    if np.any(np.round(bins) >= win.spectra.shape[1] - 1):
        raise ValueError(f"orders: the highest order must stay below samples_per_rev / 2 = {samples_per_rev // 2}")
    c = win.spectra[:, np.round(bins).astype(np.intp)]
    return OrderTracks(time_s=win.time_s, speed_rpm=win.speed_rpm, orders=k, amplitude=np.abs(c),
                       phase_rad=np.angle(c) + np.pi / 2.0, window_revolutions=win.revs)


def waterfall(t: ArrayLike, signal: ArrayLike, angle_rad: ArrayLike, window_revs: int = 4,
              hop_revs: int | None = None, samples_per_rev: int = 1024,
              max_order: float | None = None) -> Waterfall:
    """The order spectrum of every window (see :func:`track_orders`) up to ``max_order`` (pinion
    order, default: samples_per_rev / 2), against the window's mean speed."""
    win = _windows(t, signal, angle_rad, window_revs, hop_revs, samples_per_rev)
    keep = win.orders <= (max_order if max_order is not None else math.inf)
    return Waterfall(time_s=win.time_s, speed_rpm=win.speed_rpm, orders=win.orders[keep],
                     amplitude=np.abs(win.spectra[:, keep]), window_revolutions=win.revs)


def speed_from_angle(t: ArrayLike, angle_rad: ArrayLike, window_s: float) -> np.ndarray:
    """Pinion speed (rev/min) at each sample from a measured angle (rad): a least-squares line
    through the angle over a centred window of ``window_s`` seconds, which averages the encoder's
    count steps and the mesh-rate wobble (a ramp's speed is linear over a short window, so the
    line's slope is the speed at the centre)."""
    tt = np.asarray(t, dtype=float)
    th = np.asarray(angle_rad, dtype=float)
    step = float(np.median(np.diff(tt)))
    half = max(1, int(round(0.5 * window_s / step)))
    m = 2 * half + 1
    if tt.size < m:
        raise ValueError(f"window_s = {window_s:g} s: longer than the record ({tt.size * step:.4g} s)")
    # slope of the centred least-squares line = sum(j * th[i + j]) / sum(j^2), j = -half..half
    j = np.arange(-half, half + 1, dtype=float)
    slope = np.convolve(th, j[::-1], mode="valid") / (np.sum(j**2) * step)
    out = np.empty_like(th)
    out[half:-half] = slope
    out[:half], out[-half:] = slope[0], slope[-1]
    return out * 60.0 / (2.0 * np.pi)


__all__ = ["OrderTracks", "Waterfall", "speed_from_angle", "track_orders", "waterfall"]
