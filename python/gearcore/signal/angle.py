"""Order tracking: records resampled to the pinion angle, synchronous averages, non-synchronous
residuals and order spectra of measured points."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import cumulative_simpson, quad
from scipy.interpolate import CubicSpline

from ..data.records import is_number as _is_number, validate_record
from .orders import order_spectrum as _order_spectrum



def _pinion_angle(t: np.ndarray, rpm: float, speed_profile: Callable[[np.ndarray], ArrayLike] | None) -> np.ndarray:
    """Pinion angle (rad) at times ``t``: 2π·rpm/60·t, or ∫_0^t 2π·speed_profile(s)/60 ds."""
    if speed_profile is None:
        return 2.0 * np.pi * (rpm / 60.0) * t
    speed = np.asarray(speed_profile(t), dtype=float)
    if speed.shape != t.shape or not np.all(np.isfinite(speed)) or np.any(speed <= 0):
        raise ValueError("speed_profile: expected a finite pinion speed > 0 rpm at every sample time")
    omega = 2.0 * np.pi * speed / 60.0
    theta = cumulative_simpson(omega, x=t, initial=0.0)
    if t[0] != 0.0:
        offset, _ = quad(lambda s: 2.0 * np.pi * float(np.asarray(speed_profile(np.array([s])))[0]) / 60.0,
                         0.0, float(t[0]), limit=200)
        theta = theta + offset
    return theta


def _check_track_args(t: ArrayLike, signal: ArrayLike, rpm: float, samples_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    if not _is_number(rpm) or not math.isfinite(rpm) or rpm <= 0:
        raise ValueError(f"rpm = {rpm!r}: expected a pinion speed > 0 rev/min")
    if int(samples_per_rev) != samples_per_rev or samples_per_rev < 2:
        raise ValueError(f"samples_per_rev = {samples_per_rev!r}: expected an integer >= 2")
    return validate_record(t, signal, None, "record", value_name="signal", uniform=False)


def resample_to_angle(t: ArrayLike, signal: ArrayLike, rpm: float, samples_per_rev: int,
                      speed_profile: Callable[[np.ndarray], ArrayLike] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Resample a time record onto a uniform pinion-angle grid over the whole revolutions available.

    The pinion angle is θ(t) = 2π·(rpm/60)·t (the once-per-rev marker is t = 0), or, with
    ``speed_profile(t)`` returning the pinion speed in rpm, θ(t) = ∫_0^t 2π·speed/60 dt.
    The grid is θ_j = θ_s + 2πj/samples_per_rev, where θ_s is the first multiple of
    2π/samples_per_rev at or after the first sample, over as many whole revolutions as the record
    covers (the record covers samples × step, so the last grid point may lie up to one sample
    step beyond the last sample). Values come from a cubic spline through the samples (not-a-knot):
    exact at the samples, relative error ~ (2π f h)^4/384 for a sinusoid of frequency f.

    Returns (angle_rad, values), both of length revolutions × samples_per_rev; angles are absolute
    (they may start in the middle of a revolution; ``angle mod 2π`` is the angle from the marker).
    """
    tt, x = _check_track_args(t, signal, rpm, samples_per_rev)
    spr = int(samples_per_rev)
    theta = _pinion_angle(tt, float(rpm), speed_profile)
    if np.any(np.diff(theta) <= 0):
        raise ValueError("speed_profile: the pinion angle must increase with time")
    dth = 2.0 * np.pi / spr
    k0 = math.ceil(theta[0] / dth - 1e-9)
    theta_max = theta[-1] + (theta[-1] - theta[-2])  # the record covers one step beyond its last sample
    npts = math.floor((theta_max - k0 * dth) / dth + 1e-9) + 1
    revs = npts // spr
    if revs < 1:
        raise ValueError(f"record: covers {(theta_max - theta[0]) / (2 * np.pi):.4g} pinion revolutions at "
                         f"{rpm:g} rpm; expected at least one whole revolution")
    grid = (k0 + np.arange(revs * spr)) * dth
    values = CubicSpline(theta, x, extrapolate=True)(grid)
    return grid, values


@dataclass(eq=False)
class SynchronousAverage:
    """Time-synchronous average over whole revolutions (angles from the marker, rad).

    ``std`` is the revolution-to-revolution standard deviation per angle sample (ddof = 1), and
    ``scatter_rms`` = sqrt(mean(std²)) estimates the RMS of the non-synchronous content (noise)
    per sample of the resampled signal.
    """

    angle_rad: np.ndarray    #: 0 … 2π (endpoint excluded), samples_per_rev values
    average: np.ndarray      #: the averaged revolution, in the signal's unit
    std: np.ndarray          #: revolution-to-revolution scatter per angle sample
    scatter_rms: float       #: RMS of the scatter over the revolution (noise level per sample)
    revolutions: int         #: number of whole revolutions averaged
    samples_per_rev: int

    @property
    def noise_floor_rms(self) -> float:
        """RMS noise left in the average: scatter_rms / sqrt(revolutions)."""
        return self.scatter_rms / math.sqrt(self.revolutions)

    @property
    def order_noise_floor(self) -> float:
        """Expected RMS amplitude of a noise-only bin of the single-sided order spectrum (of the
        record over its whole revolutions, or of the average at integer orders):
        2·scatter_rms / sqrt(revolutions·samples_per_rev), for white noise."""
        return 2.0 * self.scatter_rms / math.sqrt(self.revolutions * self.samples_per_rev)

    def order_spectrum(self, max_order: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(integer orders, single-sided amplitudes) of the averaged revolution."""
        return _order_spectrum(self.average, 1, max_order)


def _revolution_matrix(t: ArrayLike, signal: ArrayLike, rpm: float, samples_per_rev: int,
                       speed_profile: Callable[[np.ndarray], ArrayLike] | None) -> tuple[np.ndarray, np.ndarray, int]:
    """Resampled record as rows of whole revolutions, and the shift that aligns column 0 to the marker."""
    grid, values = resample_to_angle(t, signal, rpm, samples_per_rev, speed_profile)
    spr = int(samples_per_rev)
    shift = int(round(grid[0] / (2.0 * np.pi / spr))) % spr  # position in the revolution of the first sample
    return grid, values.reshape(-1, spr), shift


def synchronous_average(t: ArrayLike, signal: ArrayLike, rpm: float, samples_per_rev: int,
                        speed_profile: Callable[[np.ndarray], ArrayLike] | None = None) -> SynchronousAverage:
    """Time-synchronous average of a record over its whole revolutions (see :func:`resample_to_angle`).

    The averaged revolution starts at the marker (angle 0). With one revolution only, the scatter
    is undefined (NaN).
    """
    _, rows, shift = _revolution_matrix(t, signal, rpm, samples_per_rev, speed_profile)
    spr = rows.shape[1]
    revs = rows.shape[0]
    avg = np.roll(rows.mean(axis=0), shift)
    if revs > 1:
        std = np.roll(rows.std(axis=0, ddof=1), shift)
        scatter = float(np.sqrt(np.mean(std**2)))
    else:
        std = np.full(spr, np.nan)
        scatter = math.nan
    return SynchronousAverage(angle_rad=2.0 * np.pi * np.arange(spr) / spr, average=avg, std=std,
                              scatter_rms=scatter, revolutions=revs, samples_per_rev=spr)


@dataclass(eq=False)
class NonsynchronousResidual:
    """The resampled signal minus its synchronous average repeated over every revolution."""

    angle_rad: np.ndarray   #: absolute pinion angle of each sample, rad
    residual: np.ndarray    #: in the signal's unit
    rms: float              #: RMS of the residual


def nonsynchronous_residual(t: ArrayLike, signal: ArrayLike, rpm: float, samples_per_rev: int,
                            speed_profile: Callable[[np.ndarray], ArrayLike] | None = None) -> NonsynchronousResidual:
    """Non-synchronous content: resampled signal minus its synchronous average (over the whole
    revolutions of :func:`resample_to_angle`). Its RMS equals scatter_rms·sqrt((R−1)/R)."""
    grid, rows, _ = _revolution_matrix(t, signal, rpm, samples_per_rev, speed_profile)
    res = (rows - rows.mean(axis=0)).ravel()
    return NonsynchronousResidual(angle_rad=grid, residual=res, rms=float(np.sqrt(np.mean(res**2))))


def default_samples_per_rev(sample_rate_hz: float, rpm: float) -> int:
    """The record's own sample density per revolution: rounded when it is an integer (to 1e-6),
    else rounded up; at least 2."""
    s = sample_rate_hz / (rpm / 60.0)
    r = round(s)
    return max(2, int(r) if abs(s - r) <= 1e-6 * s else math.ceil(s))


def order_spectrum_of(point: Any, max_order: float | None = None, samples_per_rev: int | None = None,
                      speed_profile: Callable[[np.ndarray], ArrayLike] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(shaft orders, single-sided amplitudes in rad) of a point's DTE over its whole revolutions.

    ``point`` is a :class:`MeasurementPoint` (or anything with ``t``, ``dte``, ``rpm``). The record
    is resampled to the angle domain (``samples_per_rev`` default: the record's own density, see
    :func:`default_samples_per_rev`), then :func:`gearcore.signal.order_spectrum` gives the
    spectrum at a resolution of 1/revolutions orders.
    """
    t = np.asarray(point.t, dtype=float)
    if samples_per_rev is None:
        samples_per_rev = default_samples_per_rev(1.0 / float(np.median(np.diff(t))), float(point.rpm))
    grid, values = resample_to_angle(t, point.dte, float(point.rpm), samples_per_rev, speed_profile)
    revs = values.size // int(samples_per_rev)
    return _order_spectrum(values, revs, max_order)
