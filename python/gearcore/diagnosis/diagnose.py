"""``gearcore diagnose``: where the simulation misses measured data, which effect of the catalogue
explains it, the fitted extension, and the gain on operating points the fit did not see.

Method (README, "Diagnosis"):

1. Compare. The nominal model is simulated on each record's own time grid (t = k / fs, t = 0 at the
   once-per-rev marker). The residual is measured minus simulated DTE, mean removed (the encoder
   zero is arbitrary), band-limited to ``band_fraction * fs`` where the rig's anti-alias filter is flat.
2. Noise floor from the data: the residual one revolution later minus the residual now cancels
   everything synchronous; the median of its periodogram in the band (robust to a few
   non-synchronous lines) gives the noise level.
3. Localise: residual order coefficients per point, normalised by the noise, and the
   non-synchronous remainder.
4. Explain: every catalogue effect is fitted on the training speeds (two of every three) with
   starting values and discrete parameters taken from the residual's signature, then scored on
   the held-out speeds (gain = 1 - r_extended / r_nominal), with BIC and a whiteness check.
5. Decide: ``none`` when the nominal residual is at the noise floor (r / noise < NONE_RATIO),
   else the best effect if its held-out gain >= MIN_HELDOUT_GAIN and its BIC beats the nominal
   model's by more than MIN_DELTA_BIC, else ``unexplained``.
"""
from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..data.measurement import MeasurementSet, read_measurement
from ..model import Model, load_model
from ..simulate import SolverError, simulate
from .effects import CATALOGUE, INFO, effect_overrides

NONE_RATIO = 1.2          # nominal residual / noise floor below this: the model explains the data
MIN_HELDOUT_GAIN = 0.5    # an effect must remove at least half the residual on unseen speeds ...
MIN_DELTA_BIC = 10.0      # ... and improve BIC by more than this
BAND_FRACTION = 0.25      # compare below 0.25 fs, where a rig's anti-alias filter is flat
SIM_RTOL, SIM_ATOL = 1e-6, 1e-8


@dataclass
class Record:
    """One measured point prepared for comparison."""

    file: str
    rpm: float
    torque: float
    t: np.ndarray
    y: np.ndarray          # measured DTE, rad, mean removed
    fs: float
    revolutions: int       # whole revolutions simulated to cover the record
    band: np.ndarray       # rfft mask of the compared band
    noise: float = 0.0     # in-band noise RMS per sample, rad
    n_eff: float = 0.0     # independent in-band values (2 per rfft bin)


def _bandlimit(x: np.ndarray, band: np.ndarray) -> np.ndarray:
    X = np.fft.rfft(x - x.mean())
    X[~band] = 0.0
    return np.fft.irfft(X, n=x.size)


def _fractional_shift(x: np.ndarray, delay_samples: float) -> np.ndarray:
    """x(t + delay) by band-limited (FFT) interpolation; edges wrap and are discarded by callers."""
    n = x.size
    f = np.fft.rfftfreq(n)
    return np.fft.irfft(np.fft.rfft(x) * np.exp(2j * np.pi * f * delay_samples), n=n)


def noise_floor(residual: np.ndarray, fs: float, rpm: float, band: np.ndarray) -> float:
    """In-band noise RMS (rad per sample) from the revolution-to-revolution difference of a residual."""
    lag = fs * 60.0 / rpm
    n = residual.size
    m = int(math.floor(lag))
    if n - m < 256:
        raise ValueError("record too short for a noise estimate: at least one revolution plus 256 samples needed")
    d = _fractional_shift(residual, lag) - residual
    margin = 32
    d = d[margin:n - m - margin]
    d = d - d.mean()
    P = np.abs(np.fft.rfft(d * np.hanning(d.size))) ** 2
    fd = np.fft.rfftfreq(d.size, 1.0 / fs)
    inband = (fd > 0) & (fd <= np.fft.rfftfreq(n, 1.0 / fs)[band].max())
    # white noise: E|X|^2 = sigma_d^2 sum(w^2); median of an exponential = ln 2 x mean
    sigma_d2 = np.median(P[inband]) / math.log(2.0) / np.sum(np.hanning(d.size) ** 2)
    sigma2 = sigma_d2 / 2.0  # d is the difference of two independent noises
    frac = band.sum() / band.size
    return math.sqrt(sigma2 * frac)


def prepare(ms: MeasurementSet, band_fraction: float = BAND_FRACTION) -> list[Record]:
    recs = []
    for p in ms.points:
        fs = float(p.sample_rate_hz)
        t = np.asarray(p.t, float) - float(p.t[0])
        y = np.asarray(p.dte, float)
        revs = int(math.ceil(t.size / fs * p.rpm / 60.0 - 1e-9))
        freqs = np.fft.rfftfreq(t.size, 1.0 / fs)
        band = (freqs > 0) & (freqs <= band_fraction * fs)
        recs.append(Record(p.file, float(p.rpm), float(p.torque), t, y - y.mean(), fs, revs, band,
                           n_eff=2.0 * float(band.sum())))
    return recs


class Evaluator:
    """Simulates a model on every record's grid and returns band-limited residuals (threads)."""

    def __init__(self, records: Sequence[Record], workers: int | None):
        self.records = list(records)
        self.pool = ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1)
        self.calls = 0
        self.sim_seconds = 0.0

    rtol, atol = SIM_RTOL, SIM_ATOL

    def simulate(self, model: Model, idx: Sequence[int]) -> list[np.ndarray | None]:
        def one(i: int):
            r = self.records[i]
            t0 = time.perf_counter()
            try:
                res = simulate(model, r.rpm, r.torque, revolutions=r.revolutions, sample_interval_s=1.0 / r.fs,
                               rtol=self.rtol, atol=self.atol)
            except SolverError:
                return None, time.perf_counter() - t0
            y = res.dte[: r.y.size]
            return y - y.mean(), time.perf_counter() - t0

        out = list(self.pool.map(one, idx))
        self.calls += len(idx)
        self.sim_seconds += sum(o[1] for o in out)
        return [o[0] for o in out]

    def residuals(self, model: Model, idx: Sequence[int]) -> list[np.ndarray | None]:
        sims = self.simulate(model, idx)
        return [None if s is None else _bandlimit(self.records[i].y - s, self.records[i].band)
                for i, s in zip(idx, sims)]

    def close(self) -> None:
        self.pool.shutdown(wait=True)


def _stats(res: Sequence[np.ndarray | None], recs: Sequence[Record]) -> dict[str, float]:
    """RMS residual (mean over points of mean squares), chi2 against the noise, n_eff."""
    if any(r is None for r in res):
        return {"rms": math.inf, "chi2": math.inf, "n_eff": sum(r.n_eff for r in recs)}
    ms = [float(np.mean(r ** 2)) for r in res]
    chi2 = sum(m / rec.noise ** 2 * rec.n_eff for m, rec in zip(ms, recs))
    return {"rms": math.sqrt(float(np.mean(ms))), "chi2": chi2, "n_eff": sum(r.n_eff for r in recs)}


def _vector(res: Sequence[np.ndarray | None], recs: Sequence[Record]) -> np.ndarray:
    """Residuals normalised so that each point weighs by its noise (for least squares)."""
    parts = []
    for r, rec in zip(res, recs):
        if r is None:
            parts.append(np.full(64, 1e3))
        else:
            step = max(1, r.size // 2048)  # the band is oversampled 4x: thin for speed
            parts.append(r[::step] / rec.noise * math.sqrt(rec.n_eff / r[::step].size))
    return np.concatenate(parts)


# ------------------------------------------------------------------------------ signatures

def order_coefficients(res: np.ndarray, rec: Record, orders: np.ndarray) -> np.ndarray:
    """Complex amplitudes c_k of the residual at shaft orders (residual ~ Re(c e^{i k theta}))."""
    theta = 2 * np.pi * rec.rpm / 60.0 * rec.t
    return 2.0 * (np.exp(-1j * np.outer(orders, theta)) @ res) / res.size


def residual_map(res: Sequence[np.ndarray], recs: Sequence[Record], max_order: int) -> tuple[np.ndarray, np.ndarray]:
    """|residual order coefficient| / noise of a coefficient, points x orders 1..max_order, and the
    non-synchronous remainder / in-band noise per point."""
    orders = np.arange(1, max_order + 1, dtype=float)
    rows, nonsync = [], []
    for r, rec in zip(res, recs):
        c = order_coefficients(r, rec, orders)
        coef_noise = rec.noise * math.sqrt(2.0 / (rec.n_eff / 2.0)) if rec.n_eff else 1.0
        rows.append(np.abs(c) / coef_noise)
        sync_power = float(np.sum(np.abs(c) ** 2) / 2.0)
        nonsync.append(math.sqrt(max(0.0, float(np.mean(r ** 2)) - sync_power)) / rec.noise)
    return np.array(rows), np.array(nonsync)


def _tsa_peak_angle(res: Sequence[np.ndarray], recs: Sequence[Record], z1: int) -> float:
    """Pinion angle (rad) where the synchronous average of the residual deviates most."""
    nb = 8 * z1
    acc = np.zeros(nb)
    for r, rec in zip(res, recs):
        theta = (2 * np.pi * rec.rpm / 60.0 * rec.t) % (2 * np.pi)
        b = np.minimum((theta / (2 * np.pi) * nb).astype(int), nb - 1)
        s = np.bincount(b, weights=r, minlength=nb) / np.maximum(np.bincount(b, minlength=nb), 1)
        acc += (s / rec.noise) ** 2
    k = int(np.argmax(np.convolve(acc, np.ones(5) / 5, mode="same")))
    return (k + 0.5) / nb * 2 * np.pi


def _sinusoid_frequency(r: np.ndarray, fs: float, fmin: float, fmax: float) -> float:
    """Frequency (Hz) of the strongest sinusoid in fmin..fmax, refined by nonlinear least squares."""
    n = r.size
    pad = 16 * n
    P = np.abs(np.fft.rfft(r * np.hanning(n), n=pad))
    f = np.fft.rfftfreq(pad, 1.0 / fs)
    sel = (f >= fmin) & (f <= fmax)
    if not sel.any():
        return float("nan")
    f0 = float(f[sel][np.argmax(P[sel])])
    t = np.arange(n) / fs

    def fun(p):
        w = 2 * np.pi * p[0]
        return r - (p[1] * np.sin(w * t) + p[2] * np.cos(w * t) + p[3])

    A = np.column_stack([np.sin(2 * np.pi * f0 * t), np.cos(2 * np.pi * f0 * t), np.ones(n)])
    ab = np.linalg.lstsq(A, r, rcond=None)[0]
    sol = least_squares(fun, [f0, *ab], x_scale=[max(f0, 1.0) * 0.01, 1e-6, 1e-6, 1e-6], max_nfev=200)
    return float(sol.x[0])


# ------------------------------------------------------------------------------ candidates

def minimize_1d(f: Callable[[float], float], grid: Sequence[float], bounds: tuple[float, float],
                refinements: int = 2) -> float:
    """Minimise an expensive f: a coarse grid, then parabolas through the best point and its
    neighbours (stepping outward when the best lies on the edge). Returns the best x evaluated."""
    memo: dict[float, float] = {}

    def ev(x: float) -> float:
        x = float(min(max(x, bounds[0]), bounds[1]))
        if x not in memo:
            memo[x] = f(x)
        return memo[x]

    for g in grid:
        ev(g)
    for _ in range(refinements + 2):
        xs = sorted(memo)
        i = xs.index(min(memo, key=memo.get))
        if i == 0 or i == len(xs) - 1:  # on the edge: step outward once, within bounds
            j = 1 if i == 0 else len(xs) - 2
            step = xs[i] - xs[j]
            nxt = xs[i] + 1.5 * step
            if bounds[0] <= nxt <= bounds[1] and nxt not in memo:
                ev(nxt)
                continue
            if len(xs) < 3:
                break
            i = 1 if i == 0 else len(xs) - 2
        if refinements <= 0:
            break
        x0, x1, x2 = xs[i - 1], xs[i], xs[i + 1]
        f0, f1, f2 = memo[x0], memo[x1], memo[x2]
        den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        if den == 0 or not np.isfinite(den):
            break
        xv = x1 - 0.5 * ((x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)) / den
        xv = min(max(xv, x0), x2)
        if any(abs(xv - x) <= 1e-6 * max(abs(x1), 1e-12) for x in memo):
            break
        ev(xv)
        refinements -= 1
    return min(memo, key=memo.get)


@dataclass
class Fit:
    effect: str
    params: dict[str, Any]
    train: dict[str, float]
    heldout: dict[str, float] = field(default_factory=dict)
    all_chi2: float = math.inf
    bic: float = math.inf
    uncertainty: dict[str, float] = field(default_factory=dict)
    whiteness: float = math.nan
    note: str = ""


class Diagnoser:
    def __init__(self, model: Model, records: list[Record], ev: Evaluator, train: list[int], held: list[int]):
        self.model, self.recs, self.ev, self.train, self.held = model, records, ev, train, held
        self.z1 = int(model["gear.teeth"][0])
        self.eps = float(model.geometry["contact_ratio"])
        self.nominal_train = ev.residuals(model, train)
        self.trecs = [records[i] for i in train]
        self.hrecs = [records[i] for i in held]
        self.stats_nom_train = _stats(self.nominal_train, self.trecs)

    # helpers -------------------------------------------------------------
    def model_for(self, effect: str, params: dict[str, Any]) -> Model | None:
        try:
            return self.model.with_overrides(effect_overrides(self.model, effect, params))
        except ValueError:
            return None

    def train_stats(self, effect: str, params: dict[str, Any]) -> tuple[dict[str, float], list]:
        m = self.model_for(effect, params)
        if m is None:
            return {"rms": math.inf, "chi2": math.inf, "n_eff": 1.0}, []
        res = self.ev.residuals(m, self.train)
        return _stats(res, self.trecs), res

    def _linear_pair(self, effect: str, base: dict[str, Any], amp_key: str, a0: float, phase_key: str):
        """Linear fit of a small harmonic effect A sin(. + phase): the residual's sensitivities to its
        two quadratures (phase 0 and pi/2 at amplitude a0) give A cos(phase) and A sin(phase)."""
        r0 = self.ev.residuals(self.model_for(effect, {**base, amp_key: a0, phase_key: 0.0}), self.train)
        r1 = self.ev.residuals(self.model_for(effect, {**base, amp_key: a0, phase_key: math.pi / 2}), self.train)
        cols, rhs = [], []
        for k, rec in enumerate(self.trecs):
            if r0[k] is None or r1[k] is None:
                return None
            w = 1.0 / (rec.noise * a0)
            cols.append(np.column_stack([(self.nominal_train[k] - r0[k]) * w, (self.nominal_train[k] - r1[k]) * w]))
            rhs.append(self.nominal_train[k] / rec.noise)
        (alpha, beta), *_ = np.linalg.lstsq(np.vstack(cols), np.concatenate(rhs), rcond=None)
        return float(alpha), float(beta)

    # effects -------------------------------------------------------------
    def fit_runout(self) -> Fit:
        orders = np.arange(1, 7, dtype=float)
        energy = np.zeros(6)
        for r, rec in zip(self.nominal_train, self.trecs):
            energy += np.abs(order_coefficients(r, rec, orders)) ** 2 / rec.noise ** 2
        best: Fit | None = None
        for k in (np.argsort(energy)[::-1][:2] + 1):
            lin = self._linear_pair("runout", {"order": int(k)}, "amplitude", 1e-5, "phase")
            if lin is None:
                continue
            a, b = lin
            params = {"order": int(k), "amplitude": float(math.hypot(a, b)), "phase": float(math.atan2(b, a))}
            st, _ = self.train_stats("runout", params)
            if best is None or st["chi2"] < best.train["chi2"]:
                best = Fit("runout", params, st)
        return best or Fit("runout", {}, {"rms": math.inf, "chi2": math.inf})

    def fit_torque_ripple(self) -> Fit:
        f1 = np.array([rec.rpm / 60.0 for rec in self.trecs])
        fr = np.array([_sinusoid_frequency(r, rec.fs, 2.0, 600.0) for r, rec in zip(self.nominal_train, self.trecs)])
        # frequency precision grows as SNR x duration^3: long (slow) records dominate the estimate
        weights = np.array([np.mean(r ** 2) / rec.noise ** 2 * (rec.t.size / rec.fs) ** 3
                            for r, rec in zip(self.nominal_train, self.trecs)])
        ok = np.isfinite(fr)
        cands: list[dict[str, Any]] = []
        if ok.any():
            hz = float(np.average(fr[ok], weights=weights[ok]))
            orders = fr[ok] / f1[ok]
            order = float(np.average(orders, weights=weights[ok]))
            spread_hz = float(np.std(fr[ok]) / max(hz, 1e-9))
            spread_order = float(np.std(orders) / max(order, 1e-9))
            cands = [{"frequency_hz": hz}, {"order": order}] if spread_hz <= spread_order else \
                [{"order": order}, {"frequency_hz": hz}]
            if abs(order - round(order)) < 0.05 and round(order) >= 1:
                cands.append({"order": float(round(order))})
        best: Fit | None = None
        for base in cands[:3]:
            key = "frequency_hz" if "frequency_hz" in base else "order"
            x = float(base[key])
            if not x > 0:
                continue
            lin = self._linear_pair("torque_ripple", {key: x}, "amplitude", 0.02, "phase")
            if lin is None:
                continue
            amp = math.hypot(*lin)
            if not 0 < amp < 0.9:
                continue
            p = {key: x, "amplitude": amp, "phase": math.atan2(lin[1], lin[0])}
            st, _ = self.train_stats("torque_ripple", p)
            if best is None or st["chi2"] < best.train["chi2"]:
                best = Fit("torque_ripple", p, st)
        return best or Fit("torque_ripple", {}, {"rms": math.inf, "chi2": math.inf})

    def fit_tooth_fault(self) -> Fit:
        theta = _tsa_peak_angle(self.nominal_train, self.trecs, self.z1)
        u = theta * self.z1 / (2 * np.pi) - self.eps / 2.0
        j0 = int(round(u)) % self.z1
        best: Fit | None = None
        d0 = 0.1
        for dj in (0, -1, 1, -2, 2):
            j = (j0 + dj) % self.z1
            sims = self.ev.simulate(self.model_for("tooth_fault", {"tooth": j, "depth": d0}), self.train)
            if any(s is None for s in sims):
                continue
            num = den = 0.0
            for k, rec in enumerate(self.trecs):
                sens = (self.nominal_train[k] - _bandlimit(rec.y - sims[k], rec.band)) / d0
                num += float(sens @ self.nominal_train[k]) / rec.noise ** 2
                den += float(sens @ sens) / rec.noise ** 2
            depth = min(max(num / den, 0.0), 0.9) if den > 0 else 0.0
            chi_lin = sum(float(np.sum((self.nominal_train[k] - depth * (self.nominal_train[k] -
                          _bandlimit(rec.y - sims[k], rec.band)) / d0) ** 2)) / rec.noise ** 2
                          for k, rec in enumerate(self.trecs))
            if best is None or chi_lin < best.train["chi2_lin"]:
                best = Fit("tooth_fault", {"tooth": j, "depth": depth}, {"chi2_lin": chi_lin})
        if best is None:
            return Fit("tooth_fault", {}, {"rms": math.inf, "chi2": math.inf})
        j = best.params["tooth"]
        d1 = max(best.params["depth"], 1e-3)
        d = minimize_1d(lambda x: self.train_stats("tooth_fault", {"tooth": j, "depth": x})[0]["chi2"],
                        (d1 * 0.9, d1, d1 * 1.1), (0.0, 0.95), refinements=1)
        st, _ = self.train_stats("tooth_fault", {"tooth": j, "depth": d})
        return Fit("tooth_fault", {"tooth": j, "depth": d}, st)

    def _fit_scalar(self, effect: str, key: str, grid: Sequence[float], bounds: tuple[float, float],
                    nominal: float) -> Fit:
        """A coarse grid brackets the minimum; a bounded Brent search refines it to 0.1 %."""
        from scipy.optimize import minimize_scalar

        memo: dict[float, float] = {nominal: self.stats_nom_train["chi2"]}

        def f(x: float) -> float:
            x = float(x)
            if x not in memo:
                memo[x] = self.train_stats(effect, {key: x})[0]["chi2"]
            return memo[x]

        for g in grid:
            f(g)
        xs = sorted(memo)
        i = xs.index(min(memo, key=memo.get))
        while i in (0, len(xs) - 1):  # extend the bracket outward while the best is on its edge
            step = (xs[1] - xs[0]) if i == 0 else (xs[-1] - xs[-2])
            nxt = xs[i] - 1.5 * step if i == 0 else xs[i] + 1.5 * step
            nxt = min(max(nxt, bounds[0]), bounds[1])  # clamp to the bounds, then stop there
            if nxt in memo:
                break
            f(nxt)
            xs = sorted(memo)
            i = xs.index(min(memo, key=memo.get))
        lo, hi = xs[max(0, i - 1)], xs[min(len(xs) - 1, i + 1)]
        if hi > lo:
            minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3 * abs(xs[i]), "maxiter": 10})
        xb = min(memo, key=memo.get)
        st, _ = self.train_stats(effect, {key: xb})
        return Fit(effect, {key: float(xb)}, st)

    def fit_mesh_stiffness(self) -> Fit:
        return self._fit_scalar("mesh_stiffness", "scale", (0.85, 1.15), (0.6, 1.5), 1.0)

    def fit_damping(self) -> Fit:
        xi0 = float(self.model["mesh.damping_ratio"])
        return self._fit_scalar("damping", "xi", (xi0 * 0.6, xi0 * 1.5), (0.003, 0.4), xi0)

    def fit_contact_exponent(self) -> Fit:
        n0 = float(self.model["mesh.exponent"])
        return self._fit_scalar("contact_exponent", "n", (n0 - 0.3, n0 + 0.2), (0.8, 2.5), n0)

    def fit_shaft_compliance(self) -> Fit:
        """The added mode makes sharp resonances: a dense log-frequency grid on half the training
        points finds the basin, bounded 1-D searches refine frequency, inertia ratio, frequency."""
        memo: dict[tuple[float, float, bool], float] = {}
        half = self.train[::2]
        half_recs = [self.recs[i] for i in half]

        def chi2(lf: float, lr: float, subset: bool = False) -> float:
            if not (math.log(50.0) <= lf <= math.log(10000.0) and math.log(0.05) <= lr <= math.log(50.0)):
                return math.inf  # keep the searches to physical shaft modes and inertia ratios
            key = (round(lf, 10), round(lr, 10), subset)
            if key not in memo:
                m = self.model_for("shaft_compliance", {"frequency_hz": math.exp(lf), "inertia_ratio": math.exp(lr)})
                if m is None:
                    memo[key] = math.inf
                elif subset:
                    memo[key] = _stats(self.ev.residuals(m, half), half_recs)["chi2"]
                else:
                    memo[key] = _stats(self.ev.residuals(m, self.train), self.trecs)["chi2"]
            return memo[key]

        lr = math.log(2.0)
        grid = np.log(np.geomspace(180.0, 2400.0, 15))  # 20 % steps
        vals = [chi2(g, lr, subset=True) for g in grid]
        i = int(np.argmin(vals))
        lo, hi = grid[max(0, i - 1)], grid[min(len(grid) - 1, i + 1)]
        from scipy.optimize import minimize_scalar

        lf = minimize_scalar(lambda x: chi2(x, lr), bounds=(lo, hi), method="bounded",
                             options={"xatol": 2e-3, "maxiter": 9}).x
        lr_grid = [math.log(0.7), lr, math.log(5.0)]
        vals = [chi2(lf, g) for g in lr_grid]
        j = int(np.argmin(vals))
        lr = minimize_scalar(lambda x: chi2(lf, x), bounds=(lr_grid[max(0, j - 1)] - (0.5 if j == 0 else 0),
                                                             lr_grid[min(2, j + 1)] + (0.5 if j == 2 else 0)),
                             method="bounded", options={"xatol": 0.02, "maxiter": 5}).x
        lf = minimize_scalar(lambda x: chi2(x, lr), bounds=(lf - 0.05, lf + 0.05), method="bounded",
                             options={"xatol": 1e-3, "maxiter": 6}).x
        # frequency and inertia ratio trade off along a curved valley: a short Nelder-Mead follows it
        from scipy.optimize import minimize

        best = min((k for k in memo if not k[2]), key=memo.get)
        minimize(lambda v: chi2(v[0], v[1]), np.array(best[:2]), method="Nelder-Mead",
                 options={"initial_simplex": np.array([best[:2], (best[0] + 0.04, best[1]), (best[0], best[1] + 0.3)]),
                          "maxfev": 24, "xatol": 1e-3, "fatol": 1e-6 * memo[best]})
        best = min((k for k in memo if not k[2]), key=memo.get)
        p = {"frequency_hz": float(math.exp(best[0])), "inertia_ratio": float(math.exp(best[1]))}
        st, _ = self.train_stats("shaft_compliance", p)
        return Fit("shaft_compliance", p, st)

    def heldout(self, fit: Fit) -> None:
        m = self.model_for(fit.effect, fit.params) if fit.params else None
        if m is None:
            fit.heldout = {"rms": math.inf, "chi2": math.inf}
            return
        res = self.ev.residuals(m, self.held)
        fit.heldout = _stats(res, self.hrecs)
        fit.whiteness = _whiteness(res, self.hrecs)


def _whiteness(res: Sequence[np.ndarray | None], recs: Sequence[Record]) -> float:
    """Largest in-band periodogram bin over its median (a white residual stays near ln(n) ~ 10-15)."""
    worst = 0.0
    for r, rec in zip(res, recs):
        if r is None:
            return math.inf
        P = np.abs(np.fft.rfft(r)) ** 2
        P = P[rec.band]
        worst = max(worst, float(P.max() / (np.median(P) / math.log(2.0))))
    return worst


def _check_belongs(recs: Sequence[Record], z1: int) -> str | None:
    """A set whose strongest line near the mesh order is not at z1 cannot belong to the model."""
    bad = []
    orders = np.arange(max(2, z1 // 2), 2 * z1 + 1, dtype=float)
    for rec in recs:
        if 2 * z1 * rec.rpm / 60.0 > BAND_FRACTION * rec.fs:
            continue
        c = np.abs(order_coefficients(_bandlimit(rec.y, rec.band), rec, orders))
        peak = int(orders[int(np.argmax(c))])
        if peak % z1 != 0:
            bad.append((rec.file, peak))
    if len(bad) > len(recs) // 2:
        f, k = bad[0]
        return (f"the measured mesh-order line is at shaft order {k} ({f}; {len(bad)} of {len(recs)} records), "
                f"but the model's pinion has z1 = {z1} teeth: this measurement cannot belong to this model")
    return None


def diagnose(measurement: MeasurementSet | str | Path, model: Model | str | None = None,
             effects: Sequence[str] | None = None, workers: int | None = None) -> dict[str, Any]:
    """Diagnose a measurement set (or its folder) against a model (default: the one its manifest
    names). Returns the JSON document of DATA.md with extra detail under ``details``."""
    t_start = time.perf_counter()
    ms = measurement if isinstance(measurement, MeasurementSet) else read_measurement(measurement)
    if model is None:
        model = ms.load_model()
    elif not isinstance(model, Model):
        model = load_model(model)
    effects = list(effects) if effects else list(CATALOGUE)
    for e in effects:
        if e not in INFO:
            raise ValueError(f"effects: unknown effect {e!r}; the catalogue has {', '.join(CATALOGUE)}")
    recs = prepare(ms)
    if len(recs) < 3:
        raise ValueError(f"{ms.path}: a diagnosis needs at least 3 operating points (training and held-out), got {len(recs)}")
    z1 = int(model["gear.teeth"][0])
    problem = _check_belongs(recs, z1)
    ev = Evaluator(recs, workers)
    try:
        all_idx = list(range(len(recs)))
        nominal = ev.residuals(model, all_idx)
        if any(r is None for r in nominal):
            bad = [recs[i].file for i, r in enumerate(nominal) if r is None]
            raise SolverError(f"the nominal model fails to simulate at {', '.join(bad)}")
        for r, rec in zip(nominal, recs):
            rec.noise = noise_floor(r, rec.fs, rec.rpm, rec.band)
        st_nom = _stats(nominal, recs)
        # fits need simulation errors well below the noise: DTE error ~ 0.6 (B/Rb1) rtol
        scale = float(model["mesh.half_backlash_m"]) / float(model.geometry["base_radius_m"][0])
        ev.rtol = float(np.clip(0.1 * min(rec.noise for rec in recs) / (0.6 * scale), 1e-8, 1e-5))
        ev.atol = ev.rtol * 1e-2
        noise_rms = math.sqrt(float(np.mean([rec.noise ** 2 for rec in recs])))
        ratio = st_nom["rms"] / noise_rms
        max_order = int(min(BAND_FRACTION * rec.fs / (rec.rpm / 60.0) for rec in recs))
        rmap, nonsync = residual_map(nominal, recs, min(max_order, 3 * z1))
        speeds = sorted(set(rec.rpm for rec in recs))
        held_speeds = set(speeds[1::3]) if len(speeds) >= 3 else {speeds[-1]}
        held = [i for i, rec in enumerate(recs) if rec.rpm in held_speeds]
        train = [i for i in all_idx if i not in held]
        doc: dict[str, Any] = {"format": "gearcore-diagnosis/1"}
        fits: list[Fit] = []
        verdict = "none"
        if problem:
            verdict = "unexplained"
        elif ratio >= NONE_RATIO:
            dg = Diagnoser(model, recs, ev, train, held)
            for e in effects:
                fit = getattr(dg, f"fit_{e}")()
                dg.heldout(fit)
                fits.append(fit)
            nom_held = _stats([nominal[i] for i in held], [recs[i] for i in held])
            n_eff = st_nom["n_eff"]
            bic_nom = st_nom["chi2"]
            for fit in fits:
                fit.train["gain"] = 1.0 - fit.train.get("rms", math.inf) / dg.stats_nom_train["rms"]
                fit.heldout["gain"] = 1.0 - fit.heldout.get("rms", math.inf) / nom_held["rms"]
                k = len(fit.params)
                fit.all_chi2 = fit.train.get("chi2", math.inf) + fit.heldout.get("chi2", math.inf)
                fit.bic = fit.all_chi2 + k * math.log(n_eff)
            fits.sort(key=lambda f: (-f.heldout.get("gain", -math.inf), f.bic))
            best = fits[0] if fits else None
            if best and best.heldout["gain"] >= MIN_HELDOUT_GAIN and best.bic < bic_nom - MIN_DELTA_BIC:
                verdict = best.effect
                best.uncertainty = _uncertainty(dg, best)
            else:
                verdict = "unexplained"
        doc["verdict"] = verdict
        chosen = next((f for f in fits if f.effect == verdict), None)
        doc["parameters"] = _clean(chosen.params) if chosen else {}
        if chosen and chosen.uncertainty:
            doc["uncertainty"] = _clean(chosen.uncertainty)
        doc["gain"] = {"fit": chosen.train["gain"], "heldout": chosen.heldout["gain"]} if chosen else \
            {"fit": 0.0, "heldout": 0.0}
        ext_rms = None
        if chosen:
            ext = ev.residuals(model.with_overrides(effect_overrides(model, chosen.effect, chosen.params)), all_idx)
            ext_rms = _stats(ext, recs)["rms"]
        doc["residual"] = {"nominal": st_nom["rms"], "extended": ext_rms if ext_rms is not None else st_nom["rms"],
                           "noise_floor": noise_rms}
        doc["ranking"] = [{"effect": f.effect, "heldout_gain": f.heldout.get("gain"), "fit_gain": f.train.get("gain"),
                           "bic": f.bic, "whiteness": f.whiteness, "parameters": _clean(f.params)} for f in fits]
        doc["details"] = {
            "model": model.name, "points": len(recs), "training_points": [recs[i].file for i in train],
            "heldout_points": [recs[i].file for i in held], "nominal_to_noise": ratio,
            "thresholds": {"none_ratio": NONE_RATIO, "min_heldout_gain": MIN_HELDOUT_GAIN,
                           "min_delta_bic": MIN_DELTA_BIC, "band_fraction_of_fs": BAND_FRACTION},
            "bic_nominal": st_nom["chi2"], "noise_per_point": [rec.noise for rec in recs],
            "residual_map_max": float(rmap.max()) if rmap.size else 0.0,
            "nonsynchronous_max": float(nonsync.max()) if nonsync.size else 0.0,
            "simulations": ev.calls, "simulation_cpu_s": ev.sim_seconds, "wall_s": time.perf_counter() - t_start,
        }
        if problem:
            doc["details"]["problem"] = problem
        doc["_internal"] = {"records": recs, "nominal": nominal, "map": rmap, "nonsync": nonsync, "model": model,
                            "chosen": chosen}
        return doc
    finally:
        ev.close()


def _uncertainty(dg: Diagnoser, fit: Fit) -> dict[str, float]:
    """1-sigma uncertainties of the continuous parameters from the Gauss-Newton covariance."""
    cont = [k for k, v in fit.params.items() if isinstance(v, float) and k not in ("phase",)]
    if not cont:
        return {}
    base_res = dg.ev.residuals(dg.model_for(fit.effect, fit.params), dg.train)
    r0 = _vector(base_res, dg.trecs)
    cols = []
    steps = {}
    for k in cont:
        h = abs(fit.params[k]) * 1e-3 or 1e-6
        steps[k] = h
        res = dg.ev.residuals(dg.model_for(fit.effect, {**fit.params, k: fit.params[k] + h}), dg.train)
        cols.append((_vector(res, dg.trecs) - r0) / h)
    J = np.column_stack(cols)
    dof = max(1.0, r0.size - len(cont))
    s2 = float(r0 @ r0) / dof
    try:
        cov = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        return {}
    return {k: float(math.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(cont)}


def _clean(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, float)):
            out[k] = float(v)
        elif isinstance(v, (np.integer, int)):
            out[k] = int(v)
        else:
            out[k] = v
    return out


def public(doc: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready part of a diagnosis."""
    return {k: v for k, v in doc.items() if not k.startswith("_")}


def explain(doc: dict[str, Any]) -> str:
    """A plain-language paragraph: what the simulation got wrong, the cause, the extension, the gain."""
    v = doc["verdict"]
    r = doc["residual"]
    d = doc["details"]
    if v == "none":
        return (f"The nominal model explains the measurement: its residual ({r['nominal']:.3g} rad RMS) is "
                f"{d['nominal_to_noise']:.2f} times the noise floor estimated from the data ({r['noise_floor']:.3g} rad), "
                f"below the threshold {NONE_RATIO}. No extension is needed.")
    if v == "unexplained":
        if "problem" in d:
            return "The measurement was not fitted: " + d["problem"] + "."
        best = doc["ranking"][0] if doc["ranking"] else None
        return (f"The nominal model misses the measurement (residual {r['nominal']:.3g} rad RMS, "
                f"{d['nominal_to_noise']:.1f} x the noise floor), but no effect of the catalogue explains it on held-out "
                f"speeds" + (f"; the best candidate, {best['effect']}, removes only {100 * best['heldout_gain']:.0f} %"
                             if best else "") + ".")
    info = INFO[v]
    params = ", ".join(f"{k} = {val:.4g}" if isinstance(val, float) else f"{k} = {val}"
                       for k, val in doc["parameters"].items())
    runner = doc["ranking"][1] if len(doc["ranking"]) > 1 else None
    return (f"The nominal simulation misses the measured DTE by {r['nominal']:.3g} rad RMS, {d['nominal_to_noise']:.1f} times "
            f"the noise floor of {r['noise_floor']:.3g} rad. The cause is {v.replace('_', ' ')}: {info.description}. "
            f"Extending the model with {v} ({params}) brings the residual to {r['extended']:.3g} rad and removes "
            f"{100 * doc['gain']['heldout']:.0f} % of it on speeds the fit did not see "
            f"({100 * doc['gain']['fit']:.0f} % on the fitted ones)"
            + (f"; the next candidate, {runner['effect']}, removes {100 * runner['heldout_gain']:.0f} %." if runner else "."))
