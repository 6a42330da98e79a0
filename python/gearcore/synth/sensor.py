"""The synthetic rig's sensor chain: what the drive, the encoders and the acquisition do between
the true dynamic transmission error and the numbers in a point file.

In order: the rig's true speed differs from the manifest's (a constant error, and a linear drift
within the record); the record starts ``start_time_s`` after the once-per-rev marker (the ``t``
column says so); an anti-alias filter (zero-phase, as the linear-phase decimation filter of a
delta-sigma ADC with its delay removed, or a causal analog Butterworth with its phase lag); sampling
at ``fs``; white and coloured noise; the encoder zero; quantisation, either of the DTE channel as
one ADC (``line_count``) or, as a rig with two encoders, of each shaft angle before the DTE is formed
(``counts_per_rev``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfilt, sosfilt_zi, sosfiltfilt

from .noise import check_noise_settings, coloured_noise

ANTI_ALIAS = ("zero_phase", "causal", "none")


@dataclass(frozen=True)
class SensorChain:
    """What the rig's drive, encoders and acquisition do to the true DTE."""

    fs_hz: float = 25600.0               #: sample rate, Hz
    noise_rad: float = 2e-7              #: white noise standard deviation, rad
    coloured_noise_rad: float = 0.0      #: RMS of coloured noise, rad
    coloured_corner_hz: float = 20.0     #: corner of the "lowpass" coloured noise, Hz
    coloured_noise_kind: str = "lowpass"  #: "lowpass", "pink" (1/f) or "band" (see synth.noise)
    coloured_band_hz: tuple[float, float] = (100.0, 1000.0)  #: band of the "band" noise, Hz
    line_count: int | None = None        #: DTE channel quantised in steps of 2 pi / line_count rad
    counts_per_rev: tuple[int, int] | None = None  #: pinion and gear encoder counts per revolution
    speed_error: float = 0.0             #: the rig runs at rpm (1 + speed_error) but reports rpm; dimensionless
    speed_drift: float = 0.0             #: relative speed change from the record's start to its end, dimensionless
    start_time_s: float = 0.0            #: time of the first sample after the once-per-rev marker, s
    dc_offset_rad: float | None = None   #: None: drawn uniformly in +-1e-3 rad per point
    anti_alias_fraction: float = 0.4     #: low-pass corner as a fraction of fs, dimensionless
    anti_alias: str = "zero_phase"       #: "zero_phase", "causal" (analog Butterworth) or "none"
    anti_alias_order: int = 8            #: Butterworth order of the anti-alias filter

    def validate(self) -> None:
        """Raise ValueError naming the first setting that cannot work."""
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ValueError(f"fs: expected a sample rate > 0 Hz, got {self.fs_hz!r}")
        for name in ("noise_rad", "coloured_noise_rad"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
        if self.coloured_noise_rad > 0:
            check_noise_settings(self.coloured_noise_kind, self.coloured_corner_hz, tuple(self.coloured_band_hz),
                                 self.fs_hz)
        if self.line_count is not None and self.line_count < 1:
            raise ValueError(f"line_count: expected an integer >= 1, got {self.line_count!r}")
        if self.counts_per_rev is not None and (len(self.counts_per_rev) != 2 or min(self.counts_per_rev) < 1):
            raise ValueError(f"counts_per_rev: expected [pinion, gear] integers >= 1, got {self.counts_per_rev!r}")
        if not abs(self.speed_error) < 0.1:
            raise ValueError(f"speed_error: expected |error| < 0.1, got {self.speed_error!r}")
        if not abs(self.speed_drift) < 0.1:
            raise ValueError(f"speed_drift: expected |drift| < 0.1, got {self.speed_drift!r}")
        if not (0 <= self.start_time_s < 10 and math.isfinite(self.start_time_s)):
            raise ValueError(f"start_time_s: expected 0 <= t0 < 10 s, got {self.start_time_s!r}")
        if not 0 < self.anti_alias_fraction < 0.5:
            raise ValueError(f"anti_alias_fraction: expected 0 < f < 0.5, got {self.anti_alias_fraction!r}")
        if self.anti_alias not in ANTI_ALIAS:
            raise ValueError(f"anti_alias: expected one of {', '.join(ANTI_ALIAS)}, got {self.anti_alias!r}")
        if not 1 <= self.anti_alias_order <= 16:
            raise ValueError(f"anti_alias_order: expected 1..16, got {self.anti_alias_order!r}")

    def sample_times(self, duration_s: float) -> np.ndarray:
        """The ``t`` column: measured seconds after the marker, from ``start_time_s`` on."""
        n_out = int(np.floor(duration_s * self.fs_hz + 1e-9))
        return self.start_time_s + np.arange(n_out) / self.fs_hz

    def simulation_time(self, t: np.ndarray, duration_s: float) -> np.ndarray:
        """The time of the simulation (run at the constant true speed) at which the shafts stand
        where they stand at measured time ``t``: tau(t) = int_0^t (1 + s(t')) dt' with the relative
        speed deviation s(t) = speed_drift (t - t_mid) / duration, zero at the record's middle.

        The drift is a warp of the constant-speed solution's time: exact for what is locked to the
        shafts' angles (static TE, mesh, faults), for what is fixed in Hz (a ripple, a shaft mode) a
        frequency error of at most |speed_drift| / 2 and a change of the response with speed
        that is neglected."""
        if self.speed_drift == 0.0:
            return t
        t_mid = self.start_time_s + 0.5 * duration_s
        return t + self.speed_drift / duration_s * (0.5 * t * t - t_mid * t)

    def time_needed_s(self, duration_s: float) -> float:
        """The last simulation time the record reads."""
        t_end = self.start_time_s + duration_s
        return float(self.simulation_time(np.array([t_end]), duration_s)[0])


def _anti_alias(sensor: SensorChain, t_fine: np.ndarray, dte_fine: np.ndarray, periodic: bool) -> np.ndarray:
    if sensor.anti_alias == "none":
        return dte_fine
    fs_fine = 1.0 / (t_fine[1] - t_fine[0])
    sos = butter(sensor.anti_alias_order, sensor.anti_alias_fraction * sensor.fs_hz, fs=fs_fine, output="sos")
    if sensor.anti_alias == "zero_phase":
        if periodic:  # wrap the periodic record so the zero-phase filter sees no edges
            pad = dte_fine.size // 4
            ext = np.concatenate([dte_fine[-pad:], dte_fine, dte_fine[:pad]])
            return sosfiltfilt(sos, ext)[pad:pad + dte_fine.size]
        return sosfiltfilt(sos, dte_fine)
    if periodic:  # causal: run over the periodic record once to settle, keep the second pass
        return sosfilt(sos, np.concatenate([dte_fine, dte_fine]))[dte_fine.size:]
    return sosfilt(sos, dte_fine, zi=sosfilt_zi(sos) * dte_fine[0])[0]


def _quantise_encoders(y: np.ndarray, tau: np.ndarray, rpm: float, gear_ratio: float, counts: tuple[int, int],
                       rng: np.random.Generator) -> np.ndarray:
    """Form the two shaft angles of DTE ``y`` (pinion turning at ``rpm``, gear at rpm / gear_ratio),
    count each with its encoder (a counter truncates), and form the DTE again."""
    q1, q2 = 2 * math.pi / counts[0], 2 * math.pi / counts[1]
    theta1 = 2 * math.pi * rpm / 60.0 * tau + rng.uniform(0.0, q1)
    theta2 = (theta1 - y) / gear_ratio + rng.uniform(0.0, q2)
    return np.floor(theta1 / q1) * q1 - gear_ratio * (np.floor(theta2 / q2) * q2)


def sense(t_fine: np.ndarray, dte_fine: np.ndarray, periodic: bool, sensor: SensorChain, duration_s: float,
          rng: np.random.Generator, rpm: float | None = None, gear_ratio: float = 1.0,
          measurement: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sensor chain on one fine record of the true DTE (rad, uniformly sampled, starting at
    the marker; ``periodic``: it repeats with its own length). Returns (t column, measured dte,
    noiseless band-limited dte at the same instants). ``t_fine``: the fine record's times, s from
    the marker; ``dte_fine``: its DTE, rad. ``rpm`` (the true pinion speed, rev/min) is needed for
    ``counts_per_rev`` and ``measurement``; ``gear_ratio`` z2/z1 (dimensionless) only for
    ``counts_per_rev``. ``measurement``: (pinion angle, rad)
    -> an error of the encoders in rad of DTE (it is in the measurement, and in the noiseless record)."""
    filt = _anti_alias(sensor, t_fine, dte_fine, periodic)
    t = sensor.sample_times(duration_s)
    tau = sensor.simulation_time(t, duration_s)
    dt_fine = t_fine[1] - t_fine[0]
    span = t_fine[-1] + dt_fine
    if periodic:
        spline = CubicSpline(np.append(t_fine, span), np.append(filt, filt[0]))
        clean = spline(np.mod(tau, span))
    else:
        if tau[-1] > t_fine[-1] + 1e-12:
            raise ValueError(f"sense: the record reads the truth up to {tau[-1]:.6g} s, the simulation "
                             f"ends at {t_fine[-1]:.6g} s")
        clean = CubicSpline(t_fine, filt)(tau)
    if measurement is not None:
        if rpm is None:
            raise ValueError("sense: a measurement-side term needs the true pinion speed rpm")
        clean = clean + measurement(2 * math.pi * rpm / 60.0 * tau)
    y = clean.copy()
    if sensor.noise_rad > 0:
        y += rng.normal(0.0, sensor.noise_rad, size=t.size)
    if sensor.coloured_noise_rad > 0:
        y += coloured_noise(t.size, sensor.fs_hz, sensor.coloured_noise_rad, sensor.coloured_noise_kind, rng,
                            sensor.coloured_corner_hz, tuple(sensor.coloured_band_hz))
    y += sensor.dc_offset_rad if sensor.dc_offset_rad is not None else rng.uniform(-1e-3, 1e-3)
    if sensor.counts_per_rev:
        if rpm is None:
            raise ValueError("sense: counts_per_rev needs the true pinion speed rpm")
        y = _quantise_encoders(y, tau, rpm, gear_ratio, tuple(sensor.counts_per_rev), rng)
    if sensor.line_count:
        q = 2 * math.pi / sensor.line_count
        y = np.round(y / q) * q
    return t, y, clean
