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


def _check_track_args(t: ArrayLike, signal: ArrayLike, rpm: float | None, samples_per_rev: int,
                      measured: bool = False) -> tuple[np.ndarray, np.ndarray]:
    if not measured and (not _is_number(rpm) or not math.isfinite(rpm) or rpm <= 0):
        raise ValueError(f"rpm = {rpm!r}: expected a pinion speed > 0 rev/min")
    if int(samples_per_rev) != samples_per_rev or samples_per_rev < 2:
        raise ValueError(f"samples_per_rev = {samples_per_rev!r}: expected an integer >= 2")
    return validate_record(t, signal, None, "record", value_name="signal", uniform=False)


def _measured_angle(angle_rad: ArrayLike, n: int) -> np.ndarray:
    theta = np.asarray(angle_rad, dtype=float)
    if theta.shape != (n,) or not np.all(np.isfinite(theta)):
        raise ValueError(f"angle_rad: expected {n} finite pinion angles (one per sample), got shape {theta.shape}")
    return theta


def resample_to_angle(t: ArrayLike, signal: ArrayLike, rpm: float | None, samples_per_rev: int,
                      speed_profile: Callable[[np.ndarray], ArrayLike] | None = None, *,
                      angle_rad: ArrayLike | None = None,
                      revolutions: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Resample a time record onto a uniform pinion-angle grid over the whole revolutions available.

    ``t``: the sample times, s; ``signal``: the samples, in any unit (rad for a DTE; the
    resampled values keep it); ``rpm``: the constant pinion speed, rev/min; ``samples_per_rev``:
    the number of grid points per revolution.
    The pinion angle is θ(t) = 2π·(rpm/60)·t (the once-per-rev marker is t = 0), or, with
    ``speed_profile(t)`` returning the pinion speed in rpm, θ(t) = ∫_0^t 2π·speed/60 dt, or the
    measured pinion angle ``angle_rad`` at the samples (rad, zero = the marker, increasing; e.g.
    :attr:`MeasurementPoint.pinion_angle_rad` of an angles set: ``rpm`` may then be None). With
    ``revolutions``, only that many whole revolutions are kept (e.g. a whole number of gear
    revolutions, so that gear orders fall on the spectrum's lines).
    The grid is θ_j = θ_s + 2πj/samples_per_rev, where θ_s is the first multiple of
    2π/samples_per_rev at or after the first sample, over as many whole revolutions as the record
    covers (the record covers samples × step, so the last grid point may lie up to one sample
    step beyond the last sample). Values come from a cubic spline through the samples (not-a-knot):
    exact at the samples, relative error ~ (2π f h)^4/384 for a sinusoid of frequency f.

    Returns (angle_rad, values), both of length revolutions × samples_per_rev; angles are absolute
    (they may start in the middle of a revolution; ``angle mod 2π`` is the angle from the marker).
    """
    tt, x = _check_track_args(t, signal, rpm, samples_per_rev, measured=angle_rad is not None)
    spr = int(samples_per_rev)
    if angle_rad is not None:
        theta = _measured_angle(angle_rad, tt.size)
        keep = np.concatenate([[True], np.diff(theta) > 0])  # a measured angle may stand still between edges
        tt, x, theta = tt[keep], x[keep], theta[keep]
        if theta.size < 2:
            raise ValueError("angle_rad: the pinion angle does not increase; expected a turning pinion")
    else:
        theta = _pinion_angle(tt, float(rpm), speed_profile)
    if np.any(np.diff(theta) <= 0):
        raise ValueError("speed_profile: the pinion angle must increase with time")
    dth = 2.0 * np.pi / spr
    k0 = math.ceil(theta[0] / dth - 1e-9)
    theta_max = theta[-1] + (theta[-1] - theta[-2])  # the record covers one step beyond its last sample
    npts = math.floor((theta_max - k0 * dth) / dth + 1e-9) + 1
    revs = npts // spr
    if revs < 1:
        at = "of measured angle" if angle_rad is not None else f"at {rpm:g} rpm"
        raise ValueError(f"record: covers {(theta_max - theta[0]) / (2 * np.pi):.4g} pinion revolutions {at}; "
                         f"expected at least one whole revolution")
    if revolutions is not None:
        if int(revolutions) != revolutions or not 1 <= revolutions <= revs:
            raise ValueError(f"revolutions = {revolutions!r}: expected a whole number from 1 to {revs} (the whole "
                             f"revolutions of the record)")
        revs = int(revolutions)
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
        """(integer orders, single-sided amplitudes) of the averaged revolution, up to
        ``max_order`` (pinion orders; None: all)."""
        return _order_spectrum(self.average, 1, max_order)


def _revolution_matrix(t: ArrayLike, signal: ArrayLike, rpm: float | None, samples_per_rev: int,
                       speed_profile: Callable[[np.ndarray], ArrayLike] | None,
                       angle_rad: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Resampled record as rows of whole revolutions, and the shift that aligns column 0 to the marker."""
    grid, values = resample_to_angle(t, signal, rpm, samples_per_rev, speed_profile, angle_rad=angle_rad)
    spr = int(samples_per_rev)
    shift = int(round(grid[0] / (2.0 * np.pi / spr))) % spr  # position in the revolution of the first sample
    return grid, values.reshape(-1, spr), shift


def synchronous_average(t: ArrayLike, signal: ArrayLike, rpm: float | None, samples_per_rev: int,
                        speed_profile: Callable[[np.ndarray], ArrayLike] | None = None, *,
                        angle_rad: ArrayLike | None = None) -> SynchronousAverage:
    """Time-synchronous average of a record over its whole revolutions (see :func:`resample_to_angle`;
    ``angle_rad``: the measured pinion angle to track on). ``t``: the sample times, s;
    ``signal``: the samples, in any unit (rad for a DTE; the average keeps it); ``rpm``: the
    constant pinion speed, rev/min; ``speed_profile``: a function of t (s) returning the pinion
    speed in rpm, instead of ``rpm``.

    The averaged revolution starts at the marker (angle 0). With one revolution only, the scatter
    is undefined (NaN).
    """
    _, rows, shift = _revolution_matrix(t, signal, rpm, samples_per_rev, speed_profile, angle_rad)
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
    rms: float              #: RMS of the residual, in the signal's unit (rad for a DTE)


def nonsynchronous_residual(t: ArrayLike, signal: ArrayLike, rpm: float | None, samples_per_rev: int,
                            speed_profile: Callable[[np.ndarray], ArrayLike] | None = None, *,
                            angle_rad: ArrayLike | None = None) -> NonsynchronousResidual:
    """Non-synchronous content: resampled signal minus its synchronous average (over the whole
    revolutions of :func:`resample_to_angle`). Its RMS equals scatter_rms·sqrt((R−1)/R).
    ``t``: the sample times, s; ``rpm``: the constant pinion speed, rev/min; ``speed_profile``: a
    function of t (s) returning the pinion speed in rpm, instead of ``rpm``."""
    grid, rows, _ = _revolution_matrix(t, signal, rpm, samples_per_rev, speed_profile, angle_rad)
    res = (rows - rows.mean(axis=0)).ravel()
    return NonsynchronousResidual(angle_rad=grid, residual=res, rms=float(np.sqrt(np.mean(res**2))))


def default_samples_per_rev(sample_rate_hz: float, rpm: float) -> int:
    """The record's own sample density per revolution, ``sample_rate_hz`` / (``rpm``/60) with
    ``rpm`` the pinion speed in rev/min: rounded when it is an integer (to 1e-6), else rounded
    up; at least 2."""
    s = sample_rate_hz / (rpm / 60.0)
    r = round(s)
    return max(2, int(r) if abs(s - r) <= 1e-6 * s else math.ceil(s))


def pair_revolutions(teeth: tuple[int, int]) -> int:
    """Pinion revolutions after which the pair is back in the same relative position:
    z2/gcd(z1, z2), for ``teeth`` = (z1, z2), the pinion's and the gear's number of teeth. Over a
    multiple of it every gear order falls on a line of the spectrum."""
    z1, z2 = (int(z) for z in teeth)
    return z2 // math.gcd(z1, z2)


def gear_orders(teeth: tuple[int, int], max_order: float) -> np.ndarray:
    """Pinion orders k·z1/z2 (k = 1, 2, …) up to ``max_order`` at which the gear's shaft orders
    fall, without those that are also pinion orders (integers): the lines to mark as the gear's
    in a spectrum in pinion orders (order 0.5 = the gear's once-per-rev for z 15/30). ``teeth`` =
    (z1, z2): the pinion's and the gear's number of teeth; ``max_order`` in pinion orders."""
    z1, z2 = (int(z) for z in teeth)
    k = np.arange(1, int(math.floor(max_order * z2 / z1 + 1e-9)) + 1)
    orders = k * z1 / z2
    return orders[(k * z1) % z2 != 0]


@dataclass(eq=False)
class OrderSpectrum:
    """Single-sided amplitude spectrum of a DTE in pinion orders, with the gear's orders marked."""

    orders: np.ndarray        #: pinion orders of the lines (resolution 1/revolutions)
    amplitude_rad: np.ndarray
    revolutions: int          #: whole pinion revolutions analysed
    gear_line: np.ndarray     #: True where the line is a gear order that is not a pinion order

    def at(self, order: float) -> float:
        """Amplitude of the line nearest ``order``, rad."""
        return float(self.amplitude_rad[int(np.argmin(np.abs(self.orders - order)))])

    def table(self, count: int = 8, teeth: tuple[int, int] | None = None) -> str:
        """The ``count`` largest lines (order 0 excluded) as text, gear orders marked; ``teeth``
        = (z1, z2), the pinion's and the gear's number of teeth, names the mesh and gear orders."""
        idx = np.argsort(self.amplitude_rad[1:])[::-1][:count] + 1
        rows = [f"  {'order':>8} {'amplitude_rad':>14}  shaft"]
        for i in sorted(idx, key=lambda j: self.orders[j]):
            o = self.orders[i]
            tag = "pinion"
            if teeth and o > 0 and abs(o / teeth[0] - round(o / teeth[0])) < 1e-9:
                tag = f"mesh order {round(o / teeth[0])}"
            if self.gear_line[i]:
                tag = f"gear order {o * teeth[1] / teeth[0]:.3g}" if teeth else "gear"
            rows.append(f"  {o:>8.4g} {self.amplitude_rad[i]:>14.4e}  {tag}")
        return "\n".join(rows)


def order_spectrum_of(point: Any, max_order: float | None = None, samples_per_rev: int | None = None,
                      speed_profile: Callable[[np.ndarray], ArrayLike] | None = None, *,
                      revolutions: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(shaft orders, single-sided amplitudes in rad) of a point's DTE over its whole revolutions,
    up to ``max_order`` (pinion orders; None: all).

    ``point`` is a :class:`MeasurementPoint` (or anything with ``t``, ``dte``, ``rpm``). The record
    is resampled to the angle domain (``samples_per_rev`` default: the record's own density, see
    :func:`default_samples_per_rev`) — on the measured pinion angle where the point has one
    (``pinion_angle_rad`` of an angles set), else at ``rpm`` or ``speed_profile`` — then
    :func:`gearcore.signal.order_spectrum` gives the spectrum at a resolution of 1/revolutions
    orders (``revolutions``: how many whole revolutions to use; default all).
    """
    t = np.asarray(point.t, dtype=float)
    measured = getattr(point, "pinion_angle_rad", None)
    if samples_per_rev is None:
        samples_per_rev = default_samples_per_rev(1.0 / float(np.median(np.diff(t))), float(point.rpm))
    grid, values = resample_to_angle(t, point.dte, float(point.rpm), samples_per_rev,
                                     None if measured is not None else speed_profile, angle_rad=measured,
                                     revolutions=revolutions)
    revs = values.size // int(samples_per_rev)
    return _order_spectrum(values, revs, max_order)


def dte_order_spectrum(point: Any, teeth: tuple[int, int], max_order: float | None = None,
                       samples_per_rev: int | None = None) -> OrderSpectrum:
    """The DTE order spectrum of a point in pinion orders with the gear's orders marked, over the
    largest whole number of pair periods (:func:`pair_revolutions`) the record holds — so that
    every gear order sits on a line — or over all its whole revolutions when it holds none.
    ``teeth`` = (z1, z2): the pinion's and the gear's number of teeth; ``max_order``: the highest
    line kept, in pinion orders (None: all); ``samples_per_rev`` as in :func:`order_spectrum_of`."""
    t = np.asarray(point.t, dtype=float)
    measured = getattr(point, "pinion_angle_rad", None)
    theta = measured if measured is not None else 2 * np.pi * float(point.rpm) / 60.0 * t
    step = float(theta[-1] - theta[-2])
    whole = int(math.floor((theta[-1] + step - theta[0]) / (2 * np.pi) + 1e-9))
    pair = pair_revolutions(teeth)
    revs = (whole // pair) * pair or None
    orders, amp = order_spectrum_of(point, max_order, samples_per_rev, revolutions=revs)
    z1, z2 = teeth
    gear_line = np.abs(orders * z2 / z1 - np.round(orders * z2 / z1)) < 1e-9
    gear_line &= np.abs(orders - np.round(orders)) > 1e-9
    return OrderSpectrum(orders=orders, amplitude_rad=amp, revolutions=revs or whole, gear_line=gear_line)
