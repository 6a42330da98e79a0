"""What a residual looks like, read for starting values: its strongest shaft orders, the angle
where its synchronous average deviates most, its strongest lines in Hz, where its energy sits in
frequency. The effect specs read their starts from a :class:`Signature`."""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from .. import _core
from ..model import Model
from ..signal.orders import order_coefficients
from ..signal.sinusoid import strongest_frequency
from .compare import Record


@dataclass
class Signature:
    model: Model
    recs: Sequence[Record]            #: the training records
    residuals: Sequence[np.ndarray]   #: their current residuals, rad
    back_flank_contact: bool          #: the nominal reaches the back flank at some operating point

    def teeth(self, shaft: str) -> int:
        return int(self.model["gear.teeth"][0 if shaft == "pinion" else 1])

    @property
    def contact_ratio(self) -> float:
        return float(self.model.geometry["contact_ratio"])

    @cached_property
    def _keys(self) -> set[str]:
        return {k["key"] for k in _core.config_keys()}

    def supports(self, key: str) -> bool:
        """Whether the model knows a key (some effect keys arrive with newer cores)."""
        return key in self._keys

    @property
    def band_limit_hz(self) -> float:
        return min(r.band_hz[1] for r in self.recs)

    def _noise_rms(self, r: Record) -> float:
        return math.sqrt(float(np.mean(r.noise.level))) if r.noise is not None else 1.0

    def _pinion_order(self, shaft: str, k: float) -> float:
        return k if shaft == "pinion" else k * self.teeth("pinion") / self.teeth("gear")

    def strongest_orders(self, shaft: str, kmax: int, count: int) -> list[tuple[int, float]]:
        """The ``count`` orders of ``shaft`` (1..kmax) where the residual is strongest over the
        training records (noise-weighted), with their mean amplitude (rad on the pinion)."""
        ks = np.arange(1, max(kmax, 1) + 1)
        orders = np.array([self._pinion_order(shaft, k) for k in ks])
        energy = np.zeros(ks.size)
        amp = np.zeros(ks.size)
        for r, res in zip(self.recs, self.residuals):
            ok = orders * r.rpm / 60.0 < r.band_hz[1]
            c = np.abs(order_coefficients(res, r.theta, orders)) * ok
            energy += (c / self._noise_rms(r)) ** 2
            amp += c / len(self.recs)
        best = np.argsort(energy)[::-1][:count]
        return [(int(ks[i]), float(amp[i])) for i in best if energy[i] > 0]

    def tsa_peak(self, shaft: str) -> tuple[float, float]:
        """(angle of ``shaft`` in rad, score) where the residual's synchronous average deviates most."""
        z = self.teeth(shaft)
        nb = 8 * z
        acc = np.zeros(nb)
        for r, res in zip(self.recs, self.residuals):
            ang = r.theta if shaft == "pinion" else r.theta * self.teeth("pinion") / z
            b = np.minimum(((ang % (2 * np.pi)) / (2 * np.pi) * nb).astype(int), nb - 1)
            s = np.bincount(b, weights=res, minlength=nb) / np.maximum(np.bincount(b, minlength=nb), 1)
            acc += ((s - s.mean()) / self._noise_rms(r)) ** 2
        smooth = np.convolve(np.concatenate([acc[-2:], acc, acc[:2]]), np.ones(5) / 5, mode="valid")
        k = int(np.argmax(smooth))
        return (k + 0.5) / nb * 2 * np.pi, float(smooth[k])

    def strongest_lines(self, f_lo: float, f_hi: float) -> list[tuple[float, float, float]]:
        """Per training record: (frequency Hz, shaft frequency Hz, amplitude / noise) of the
        residual's strongest line between f_lo and f_hi (least squares on the frequency)."""
        out = []
        for r, res in zip(self.recs, self.residuals):
            f, a = strongest_frequency(res, r.fs, f_lo, min(f_hi, r.band_hz[1]))
            if math.isfinite(f):
                out.append((f, r.rpm / 60.0, a / self._noise_rms(r)))
        return out

    def common_line(self, f_lo: float, f_hi: float, orders: bool) -> tuple[float, float] | None:
        """(frequency Hz, or pinion order, and its score) of the line common to every training
        record: the peak of the sum of their noise-normalised, zero-padded periodograms on one
        axis (Hz, or orders when ``orders``), refined by a parabola. A ripple fixed in Hz is one
        peak in Hz; one fixed at an order, one peak in orders."""
        spans = [r.t.size / r.fs for r in self.recs]
        unit = [1.0 if not orders else r.rpm / 60.0 for r in self.recs]
        lo = f_lo / min(unit) if orders else f_lo
        hi = min((min(f_hi, r.band_hz[1]) / u for r, u in zip(self.recs, unit)))
        step = 1.0 / (8.0 * max(s / (1.0 / u) for s, u in zip(spans, unit)))  # an eighth of the finest bin
        axis = np.arange(lo, hi, step)
        if axis.size < 3:
            return None
        total = np.zeros(axis.size)
        for r, res, u in zip(self.recs, self.residuals, unit):
            n = res.size
            pad = int(2 ** math.ceil(math.log2(16 * n)))
            P = np.abs(np.fft.rfft((res - res.mean()) * np.hanning(n), n=pad)) ** 2
            f = np.fft.rfftfreq(pad, 1.0 / r.fs) / u
            total += np.interp(axis, f, P) / (self._noise_rms(r) ** 2 * n)
        k = int(np.argmax(total[1:-1])) + 1
        a, b, c = total[k - 1], total[k], total[k + 1]
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float(axis[k] + shift * step), float(b)

    def resonance_hz(self, f_lo: float, f_hi: float) -> float | None:
        """Where in frequency (Hz, 1/6-octave bins) the training residuals hold most energy over the
        noise: the frequency of a resonance the model lacks."""
        edges = np.geomspace(f_lo, f_hi, max(2, int(6 * math.log2(f_hi / f_lo)) + 1))
        energy = np.zeros(edges.size - 1)
        for r, res in zip(self.recs, self.residuals):
            X = np.abs(np.fft.rfft(res * np.hanning(res.size))) ** 2
            f = np.fft.rfftfreq(res.size, 1.0 / r.fs)
            idx = np.searchsorted(edges, f) - 1
            ok = (idx >= 0) & (idx < energy.size)
            energy += np.bincount(idx[ok], weights=X[ok], minlength=energy.size) / self._noise_rms(r) ** 2 / res.size
        if not energy.any():
            return None
        i = int(np.argmax(energy))
        return float(math.sqrt(edges[i] * edges[i + 1]))
