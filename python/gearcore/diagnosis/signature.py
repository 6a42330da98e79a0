"""What a residual looks like, read for starting values: its strongest shaft orders, the angle
where its synchronous average deviates most, its strongest lines in Hz, where its energy sits in
frequency. The effect specs read their starts from a :class:`Signature`."""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Sequence

import numpy as np

from .. import _core
from ..model import Model
from ..signal.orders import order_coefficients
from ..signal.sinusoid import strongest_frequency
from .compare import Record

MESH_FRACTION_HARMONICS = 2   # Signature.mesh_fraction reads the pinion orders up to this many mesh orders


def worst_per_load(ranked: Sequence[int], torque_of: Callable[[int], float]) -> list[int]:
    """Of records ``ranked`` worst first, the worst of each load (``torque_of``, N m), and at least
    two (one record cannot show how the response changes with the speed); worst first."""
    per_load: dict[float, int] = {}
    for i in ranked:
        per_load.setdefault(float(torque_of(i)), i)
    chosen = list(per_load.values())
    chosen += [i for i in ranked if i not in chosen][:max(0, 2 - len(chosen))]
    return [i for i in ranked if i in chosen]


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

    @cached_property
    def _loudest(self) -> list[int]:
        """The records the nominal misses most, the worst of each load (as the screen reads)."""
        ranked = sorted(range(len(self.recs)), key=lambda i: -float(np.mean(self.residuals[i] ** 2)))
        return worst_per_load(ranked, lambda i: self.recs[i].torque)

    @cached_property
    def mesh_fraction(self) -> float:
        """The share of the residual's synchronous energy over the noise (pinion orders up to
        ``MESH_FRACTION_HARMONICS`` mesh orders, the loudest records) that sits at the mesh orders (multiples of the
        pinion's teeth). A calibration (k0, n, xi, the gap) changes only the mesh-periodic response:
        near 1 for its residual, about 1/z1 for a fault or a runout (every order alike)."""
        z = self.teeth("pinion")
        total = mesh = 0.0
        loudest = self._loudest
        for r, res in ((self.recs[i], self.residuals[i]) for i in loudest):
            kmax = min(int(r.band_hz[1] / (r.rpm / 60.0)), MESH_FRACTION_HARMONICS * z)
            if kmax < z:
                continue
            ks = np.arange(1, kmax + 1)
            c = np.concatenate([order_coefficients(res, r.theta, part) for part in np.array_split(ks, max(1, ks.size // 64))])
            # |c_k|^2 of white noise of RMS s over n samples is 4 s^2 / n on average: what exceeds it
            excess = np.maximum(np.abs(c) ** 2 * res.size / (4.0 * self._noise_rms(r) ** 2) - 1.0, 0.0)
            total += float(excess.sum())
            mesh += float(excess[ks % z == 0].sum())
        return mesh / total if total > 0 else 0.0

    @cached_property
    def mesh_change(self) -> float:
        """RMS of the residual at the first ``MESH_FRACTION_HARMONICS`` mesh orders over that of the
        measurement there (the loudest records): how far the model's mesh-periodic response is off.
        Small, a calibration's change is small too and its linearisation at the nominal holds."""
        z = self.teeth("pinion")
        res_e = meas_e = 0.0
        loudest = self._loudest
        for i in loudest:
            r = self.recs[i]
            ks = z * np.arange(1, MESH_FRACTION_HARMONICS + 1)
            ks = ks[ks * r.rpm / 60.0 < r.band_hz[1]]
            res_e += float(np.sum(np.abs(order_coefficients(self.residuals[i], r.theta, ks)) ** 2))
            meas_e += float(np.sum(np.abs(order_coefficients(r.y, r.theta, ks)) ** 2))
        return math.sqrt(res_e / meas_e) if meas_e > 0 else 0.0

    def tsa_peak(self, shaft: str) -> tuple[float, float]:
        """(angle of ``shaft`` in rad, score) where the residual's synchronous average deviates most."""
        smooth = self._tsa_deviation(shaft)
        k = int(np.argmax(smooth))
        return (k + 0.5) / smooth.size * 2 * np.pi, float(smooth[k])

    def tsa_centroid(self, shaft: str) -> float:
        """Angle of ``shaft`` (rad) at the centroid of the synchronous average's deviation over the
        run of bins about its peak above half the peak: the middle of a wide loss, whose peak may
        sit at either of its edges (a sudden loss and return)."""
        smooth = self._tsa_deviation(shaft)
        nb, k = smooth.size, int(np.argmax(smooth))
        half = 0.5 * smooth[k]
        lo = hi = 0
        while lo < nb // 2 and smooth[(k - lo - 1) % nb] > half:
            lo += 1
        while hi < nb // 2 and smooth[(k + hi + 1) % nb] > half:
            hi += 1
        idx = np.arange(k - lo, k + hi + 1)
        w = smooth[idx % nb]
        return (float((idx * w).sum() / w.sum()) + 0.5) / nb * 2 * np.pi

    def _tsa_deviation(self, shaft: str) -> np.ndarray:
        """Per bin (8 a tooth of ``shaft``): the residual's squared synchronous-average deviation
        over the noise, summed over the records and smoothed over 5 bins."""
        z = self.teeth(shaft)
        nb = 8 * z
        acc = np.zeros(nb)
        for r, res in zip(self.recs, self.residuals):
            ang = r.theta if shaft == "pinion" else r.theta * self.teeth("pinion") / z
            b = np.minimum(((ang % (2 * np.pi)) / (2 * np.pi) * nb).astype(int), nb - 1)
            s = np.bincount(b, weights=res, minlength=nb) / np.maximum(np.bincount(b, minlength=nb), 1)
            acc += ((s - s.mean()) / self._noise_rms(r)) ** 2
        return np.convolve(np.concatenate([acc[-2:], acc, acc[:2]]), np.ones(5) / 5, mode="valid")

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

    def low_band_excess(self, mesh_fraction: float, f_lo: float = 20.0) -> tuple[float, int]:
        """(chi2 over what the noise would give, bins) of the training residuals on their bins from
        ``f_lo`` Hz to ``mesh_fraction`` of each record's mesh frequency (Hann periodograms over the
        noise floor, 2 a bin from noise, whose sum's 1-sigma is 2 sqrt(bins)): how much there is
        below the mesh lines for a cause to explain."""
        z1 = self.teeth("pinion")
        excess, bins = 0.0, 0
        for r, res in zip(self.recs, self.residuals):
            if r.noise is None:
                continue
            w = np.hanning(res.size)
            f = np.fft.rfftfreq(res.size, 1.0 / r.fs)
            ok = (f >= max(f_lo, r.band_hz[0])) & (f < min(mesh_fraction * z1 * r.rpm / 60.0, r.band_hz[1]))
            if ok.any():
                X = np.fft.rfft((res - res.mean()) * w)[ok]
                excess += float(np.sum(2.0 * (np.abs(X) ** 2 / (r.noise.at(f[ok]) * np.sum(w * w)) - 1.0)))
                bins += int(ok.sum())
        return excess, bins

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
