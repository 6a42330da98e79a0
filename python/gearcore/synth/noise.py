"""Coloured measurement noise for the synthetic rig: white Gaussian noise shaped in the frequency
domain to a requested amplitude spectrum, then scaled to a requested RMS.

Rig noise is rarely white: encoder interpolation errors, cable pick-up and the drive's speed
control put most of it into bands. A diagnosis whose noise floor assumes whiteness is tested
against these shapes:

- ``"lowpass"``: a first-order low-pass shape, power density ∝ 1 / (1 + (f/fc)²);
- ``"pink"``: 1/f power density from the record's lowest resolvable frequency up;
- ``"band"``: flat power density inside [f_lo, f_hi] Hz, none outside.
"""
from __future__ import annotations

import math

import numpy as np

NOISE_KINDS = ("lowpass", "pink", "band")


def noise_power_shape(kind: str, f_hz: np.ndarray, corner_hz: float, band_hz: tuple[float, float]) -> np.ndarray:
    """The one-sided power density shape (arbitrary scale) of noise ``kind`` at frequencies ``f_hz``."""
    f = np.asarray(f_hz, dtype=float)
    if kind == "lowpass":
        return 1.0 / (1.0 + (f / corner_hz) ** 2)
    if kind == "pink":
        out = np.zeros_like(f)
        pos = f > 0
        out[pos] = 1.0 / f[pos]
        return out
    if kind == "band":
        lo, hi = band_hz
        return ((f >= lo) & (f <= hi)).astype(float)
    raise ValueError(f"coloured_noise_kind: expected one of {', '.join(NOISE_KINDS)}, got {kind!r}")


def coloured_noise(n: int, fs_hz: float, rms: float, kind: str, rng: np.random.Generator,
                   corner_hz: float = 20.0, band_hz: tuple[float, float] = (100.0, 1000.0)) -> np.ndarray:
    """``n`` samples at ``fs_hz`` of zero-mean Gaussian noise with power density shape ``kind`` and
    RMS exactly ``rms`` (rad). The spectrum is shaped on a record twice as long as asked, of which
    the first half is returned, so the noise is not periodic over the record."""
    if n < 2:
        raise ValueError(f"coloured noise: expected at least 2 samples, got {n}")
    m = 2 * n
    spectrum = np.fft.rfft(rng.normal(0.0, 1.0, size=m))
    f = np.fft.rfftfreq(m, 1.0 / fs_hz)
    shape = noise_power_shape(kind, f, corner_hz, band_hz)
    shape[0] = 0.0  # zero mean: the encoder zero is the DC offset's business
    if not np.any(shape[1:] > 0):
        raise ValueError(f"coloured noise {kind!r}: the band {band_hz} Hz holds no frequency of a "
                         f"{n / fs_hz:.4g} s record at {fs_hz:g} Hz")
    x = np.fft.irfft(spectrum * np.sqrt(shape), m)[:n]
    x -= x.mean()
    s = float(np.std(x))
    return x * (rms / s) if s > 0 else x


def check_noise_settings(kind: str, corner_hz: float, band_hz: tuple[float, float], fs_hz: float) -> None:
    """Clear errors for coloured-noise settings that cannot work."""
    if kind not in NOISE_KINDS:
        raise ValueError(f"coloured_noise_kind: expected one of {', '.join(NOISE_KINDS)}, got {kind!r}")
    if not (corner_hz > 0 and math.isfinite(corner_hz)):
        raise ValueError(f"coloured_corner_hz: expected a corner frequency > 0 Hz, got {corner_hz!r}")
    lo, hi = band_hz
    if not (0 <= lo < hi <= fs_hz / 2):
        raise ValueError(f"coloured_band_hz: expected 0 <= f_lo < f_hi <= fs/2 = {fs_hz / 2:g} Hz, got {band_hz!r}")
