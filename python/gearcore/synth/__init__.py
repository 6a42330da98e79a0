"""A synthetic test rig: measurement sets with a hidden effect, made the way a rig makes them.

The truth is solved at a tighter tolerance (rtol 1e-10) and a finer sampling (at least four samples
per output sample) than any diagnosis uses, then passed through a sensor chain: anti-alias
low-pass and sampling at ``fs``, optional encoder quantisation, white and coloured noise, a small
optional speed error, an arbitrary DC offset (the encoder zero). Fitting data made by the very
discretisation that fits it (the "inverse crime") would prove nothing.
"""
from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from ..data.measurement import write_measurement
from ..diagnosis.effects import parse_effect, with_effect
from ..model import PRESETS, Model, load_model
from ..simulate import simulate


@dataclass(frozen=True)
class SensorChain:
    """What the rig's encoders and acquisition do to the true DTE."""

    fs_hz: float = 25600.0               #: sample rate, Hz
    noise_rad: float = 2e-7              #: white noise standard deviation, rad
    coloured_noise_rad: float = 0.0      #: RMS of low-pass (1st order) coloured noise, rad
    coloured_corner_hz: float = 20.0     #: corner of the coloured noise, Hz
    line_count: int | None = None        #: encoder lines per revolution (quantisation 2 pi / lines)
    speed_error: float = 0.0             #: the rig runs at rpm (1 + speed_error) but reports rpm
    dc_offset_rad: float | None = None   #: None: drawn uniformly in +-1e-3 rad per point
    anti_alias_fraction: float = 0.4     #: low-pass corner as a fraction of fs

    def validate(self) -> None:
        if not (self.fs_hz > 0 and math.isfinite(self.fs_hz)):
            raise ValueError(f"fs: expected a sample rate > 0 Hz, got {self.fs_hz!r}")
        for name in ("noise_rad", "coloured_noise_rad"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
        if self.line_count is not None and self.line_count < 1:
            raise ValueError(f"line_count: expected an integer >= 1, got {self.line_count!r}")
        if not abs(self.speed_error) < 0.1:
            raise ValueError(f"speed_error: expected |error| < 0.1, got {self.speed_error!r}")
        if not 0 < self.anti_alias_fraction < 0.5:
            raise ValueError(f"anti_alias_fraction: expected 0 < f < 0.5, got {self.anti_alias_fraction!r}")


@dataclass
class SynthPoint:
    file: str
    rpm: float
    torque: float
    t: np.ndarray
    dte: np.ndarray
    truth_dte: np.ndarray = field(repr=False)  # the noiseless, band-limited DTE at the same instants


def sense(t_fine: np.ndarray, dte_fine: np.ndarray, periodic: bool, sensor: SensorChain, duration_s: float,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sensor chain on one fine record: (t, measured dte, noiseless band-limited dte)."""
    fs_fine = 1.0 / (t_fine[1] - t_fine[0])
    sos = butter(8, sensor.anti_alias_fraction * sensor.fs_hz, fs=fs_fine, output="sos")
    if periodic:  # wrap the periodic record so the zero-phase filter sees no edges
        pad = dte_fine.size // 4
        ext = np.concatenate([dte_fine[-pad:], dte_fine, dte_fine[:pad]])
        filt = sosfiltfilt(sos, ext)[pad:pad + dte_fine.size]
    else:
        filt = sosfiltfilt(sos, dte_fine)
    n_out = int(np.floor(duration_s * sensor.fs_hz + 1e-9))
    t = np.arange(n_out) / sensor.fs_hz
    spline = CubicSpline(np.append(t_fine, t_fine[-1] + (t_fine[1] - t_fine[0])),
                         np.append(filt, filt[0] if periodic else filt[-1]))
    clean = spline(t)
    y = clean.copy()
    if sensor.noise_rad > 0:
        y += rng.normal(0.0, sensor.noise_rad, size=n_out)
    if sensor.coloured_noise_rad > 0:
        w = rng.normal(0.0, 1.0, size=n_out + 2048)
        a = math.exp(-2 * math.pi * sensor.coloured_corner_hz / sensor.fs_hz)
        c = np.empty_like(w)
        acc = 0.0
        for i, v in enumerate(w):  # 1st-order low-pass
            acc = a * acc + (1 - a) * v
            c[i] = acc
        c = c[2048:]
        y += sensor.coloured_noise_rad * c / np.std(c)
    offset = sensor.dc_offset_rad if sensor.dc_offset_rad is not None else rng.uniform(-1e-3, 1e-3)
    y += offset
    if sensor.line_count:
        q = 2 * math.pi / sensor.line_count
        y = np.round(y / q) * q
    return t, y, clean


def synth(model: Model, rpm: Sequence[float], torque: Sequence[float], effect: str | None = None,
          params: Mapping[str, Any] | None = None, sensor: SensorChain = SensorChain(), revolutions: int = 2,
          seed: int = 1, workers: int | None = None, truth_rtol: float = 1e-10) -> tuple[list[SynthPoint], Model]:
    """Rig-like records of ``model`` with ``effect`` (a catalogue name) hidden in them, at every
    (rpm, torque). Returns the points and the true model. Deterministic for a seed."""
    sensor.validate()
    if revolutions < 1:
        raise ValueError(f"revolutions: expected an integer >= 1, got {revolutions!r}")
    truth = with_effect(model, effect, params)
    ops = [(float(r), float(t)) for t in torque for r in rpm]
    for r, t in ops:  # checked before any work starts
        if not (math.isfinite(r) and 0 < r <= 1e6):
            raise ValueError(f"rpm: expected pinion speeds in (0, 1e6] rpm, got {r!r}")
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"torque: expected torques >= 0 N*m, got {t!r}")
    if not ops:
        raise ValueError("rpm/torque: expected at least one operating point")
    z1 = truth["gear.teeth"][0]
    seeds = np.random.SeedSequence(seed).spawn(len(ops))

    def one(i: int) -> SynthPoint:
        r_nom, tq = ops[i]
        r_true = r_nom * (1.0 + sensor.speed_error)
        fm = z1 * r_true / 60.0
        spm = max(64, int(math.ceil(4.0 * sensor.fs_hz / fm)))
        res = simulate(truth, r_true, tq, revolutions=revolutions, samples_per_mesh=spm, rtol=truth_rtol,
                       atol=truth_rtol * 1e-2)
        t, y, clean = sense(res.t, res.dte, res.periodic, sensor, revolutions * 60.0 / r_true,
                            np.random.default_rng(seeds[i]))
        return SynthPoint(f"p{i:03d}.csv", r_nom, tq, t, y, clean)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        points = list(pool.map(one, range(len(ops))))
    return points, truth


def write_synth(out: Path, model: Model, points: Sequence[SynthPoint], description: str = "",
                overwrite: bool = False) -> Path:
    """Write the points as a measurement set (DATA.md) whose manifest names the nominal model."""
    # name the preset only when the model is exactly it; otherwise the set carries its own model.toml
    preset = model.source in PRESETS and model == load_model(model.source)
    return write_measurement(out, points, model=model.source if preset else model,
                             unit="rad", description=description, overwrite=overwrite)

