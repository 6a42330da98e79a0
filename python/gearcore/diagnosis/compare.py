"""The comparison of a measurement with a model, sensor chain included: each record's operating
speed measured from the record itself, its start time after the marker honoured, the simulation
band-limited like the record and put on the record's own instants, a noise floor per band, and
residuals whitened by that floor on blocks of records (training and held-out).
"""
from __future__ import annotations

import math
import os
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Callable, Sequence

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal.windows import blackmanharris, tukey

from ..model import Model
from ..signal.angle import pair_revolutions
from ..signal.noise import NoiseFloor
from ..signal.orders import fractional_shift
from scipy.optimize import minimize_scalar
from scipy.special import gammaincc, gammaln, logsumexp
from ..simulate import SolverError, simulate

BAND_FRACTION = 0.25      # compare below 0.25 fs, where a rig's anti-alias filter is flat
OVERSAMPLE = 4            # simulations sampled at 4 fs: what the record folds from up to 2 fs is then a nuisance (compare.folded)
TAPER = 0.2               # Tukey taper of each block before its spectrum
#: the simulation's own error (its tolerance, the folded content left out) is kept below this share of
#: the noise in one bin (a line's error shows there): a tenth, so that it adds at most 1 % to the
#: noise power
SIMULATION_SHARE = 0.1


@dataclass(frozen=True)
class NuisanceRange:
    """The physical range of a nuisance parameter of every record (relative, dimensionless), as an
    effect's parameter has its range: what a rig does, not a threshold of any decision."""

    name: str
    low: float
    high: float
    why: str


#: a record's speed against its manifest's: a motor's slip, a set point given as the speed
SPEED_ERROR = NuisanceRange("speed_error", -0.1, 0.1, "a motor's slip (a few %), a set point given as the speed")
#: a record's linear speed change from its first sample to its last: a controller's wander over seconds
SPEED_DRIFT = NuisanceRange("speed_drift", -2e-3, 2e-3, "a speed controller's wander over a record")


def refinement_span(teeth: int) -> float:
    """Half-width (relative, dimensionless) of the speed refinement by the record's periodicity:
    half a mesh period (0.5 / z1). The record repeats nearly as well one mesh period off where the
    mesh lines dominate (1/z1 of the speed), so the refinement must stay inside half of it; the mesh
    lines' first estimate (:func:`mesh_line_speed`) resolves the speed far better than that."""
    return 0.5 / teeth


@dataclass
class Record:
    """One measured point prepared for comparison (t from the marker, s; y mean-removed, rad)."""

    file: str
    rpm_nominal: float
    rpm: float                  #: measured from the record
    torque: float
    t: np.ndarray
    y: np.ndarray
    fs: float
    band_hz: tuple[float, float]
    noise: NoiseFloor | None = None
    #: d(simulated DTE)/d(rpm) at the record's instants, rad/rpm: the residual's component along it
    #: is a speed error, removed as a nuisance parameter of each record
    speed_sensitivity: np.ndarray | None = field(default=None, repr=False)
    #: the simulated response's content above the record's Nyquist frequency as the record's own
    #: sampling folds it (rad, at the record's instants): a rig sampled without an anti-alias filter
    #: holds it, one with a filter does not; its share is a nuisance of each block (0 to 1, linear)
    alias: np.ndarray | None = field(default=None, repr=False)
    #: an angles set's record: the simulated response's slope along the pinion angle times the
    #: response itself, rad (at the record's instants). The pinion's encoder turns with the train
    #: plus a share of the relative motion (docs/runup.md: I2 Rb1^2 / (J Rb2^2) of the DTE where
    #: the drive's controller does not hold the pinion, none where it does), so a record tracked on
    #: that angle reads the response shifted by share x DTE; the share, between those bounds and
    #: set by a rig's controller, is a nuisance of each block
    tracking: np.ndarray | None = field(default=None, repr=False)
    #: an angles set's record, resampled onto the time base t' = (measured pinion angle) / (mean
    #: angular speed): its speed is measured by the encoder, never searched nor a nuisance
    angle_tracked: bool = False
    #: (lowest, highest) pinion speed within the record, rpm (angles sets: measured)
    speed_range_rpm: tuple[float, float] | None = None
    #: False for an angles set with reference "none": the pinion's zero is the encoder's arbitrary
    #: one, and the angle at the marker is estimated (:func:`align_zero`)
    zero_known: bool = True
    #: the pinion angle added to the measured one, rad (:func:`align_zero`)
    zero_offset_rad: float = 0.0
    #: relative speed change from the record's first sample to its last, measured (:func:`measure_speeds`)
    drift: float = 0.0
    #: pinion revolutions after which both shafts are back where they were (z2 / gcd(z1, z2)): a
    #: gear order is a line at a multiple of 1 / pair_revs pinion orders
    pair_revs: int = 1

    @property
    def lowest_bin(self) -> float:
        """A stretch is compared at its rfft bins above this many bins: from the third (a trend and
        the taper's leakage fill the first two), from the first where the gear turns slower than
        the pinion (its once-per-rev, on the first bin of a stretch of whole pair periods, is then
        below the pinion's second order and must be in the band)."""
        return 0.5 if self.pair_revs > 1 else 2.0

    @property
    def sim_t(self) -> np.ndarray:
        """Where the constant-speed simulation is read: the record's instants warped by its speed
        drift, t + drift (t^2/2 - t_mid t) / duration (zero at the record's middle)."""
        if self.drift == 0.0:
            return self.t
        duration = self.t.size / self.fs
        t_mid = self.t[0] + 0.5 * duration
        return self.t + self.drift / duration * (0.5 * self.t * self.t - t_mid * self.t)

    @property
    def theta(self) -> np.ndarray:
        """Pinion angle of each sample from the marker, rad: the mean speed's angle at the instants
        warped by the speed drift (:attr:`sim_t`), where the simulated response is read, so that a
        term of the measurement alone (an encoder's error) turns with the shaft as the response does."""
        return 2 * np.pi * self.rpm / 60.0 * self.sim_t

    @property
    def revolutions(self) -> float:
        return self.t.size / self.fs * self.rpm / 60.0


@dataclass
class Block:
    """A stretch of one record scored on its own: its band's rfft bins and their noise weights."""

    rec: int
    start: int
    stop: int
    heldout: bool
    freqs: np.ndarray = field(repr=False)
    taper: np.ndarray = field(repr=False)
    bins: np.ndarray = field(repr=False)
    weight: np.ndarray = field(repr=False)   #: 1 / sqrt(noise level x sum(taper^2)) per bin
    #: spectra (bins x 2) of the response's sensitivity to the speed and to a linear speed drift
    nuisance: np.ndarray | None = field(default=None, repr=False)
    #: variance of ln(noise level) per bin: how far the floor these weights come from may be off
    floor_ln_var: np.ndarray | None = field(default=None, repr=False)
    _pinv: np.ndarray | None = field(default=None, repr=False)

    def raw_spectrum(self, r: np.ndarray) -> np.ndarray:
        x = r[self.start:self.stop]
        return np.fft.rfft((x - x.mean()) * self.taper)[self.bins]

    def _nuisance_coefficients(self, X: np.ndarray) -> np.ndarray:
        """The (speed error rpm, speed drift, folded shares) that best explain a spectrum, by
        noise-weighted least squares on the nuisance columns (their pseudo-inverse, made once)."""
        if self._pinv is None:
            Q = self.nuisance * self.weight[:, None]
            self._pinv = np.linalg.pinv(np.concatenate([Q.real, Q.imag]))
        y = X * self.weight
        return self._pinv @ np.concatenate([y.real, y.imag])

    def speed_coefficient(self, X: np.ndarray) -> float:
        """The speed error (rpm, at the record's middle) that best explains a spectrum."""
        if self.nuisance is None:
            return 0.0
        return float(self._nuisance_coefficients(X)[0])

    def speed_sigma(self) -> float:
        """The 1-sigma (rpm) of speed_coefficient where the spectrum is the record's noise: the
        least-squares coefficient's spread under unit-variance whitened bins (real and imaginary
        parts each of variance 1/2). 0 without a speed column."""
        if self.nuisance is None:
            return 0.0
        self._nuisance_coefficients(np.zeros(self.bins.size, complex))   # makes the pseudo-inverse
        return float(math.sqrt(0.5 * float(np.sum(self._pinv[0] ** 2))))

    def spectrum(self, r: np.ndarray) -> np.ndarray:
        """In-band spectrum of r with the record's speed error and drift projected out."""
        X = self.raw_spectrum(r)
        return X if self.nuisance is None else X - self.nuisance @ self._nuisance_coefficients(X)

    def whitened(self, r: np.ndarray) -> np.ndarray:
        """In-band spectrum over the noise: unit-variance complex values where r is noise."""
        return self.spectrum(r) * self.weight

    def group_dof(self, size: int) -> float:
        """The effective degrees of freedom (dimensionless) of a sum of ``size`` neighbouring
        whitened bin powers where the record is white noise: the taper correlates neighbouring bins
        (correlation rho_d of bins d apart from the taper's own spectrum), so the sum has variance
        sum over pairs of rho^2 rather than ``size``, and is Gamma with shape size^2 / variance."""
        return _group_dof(self.taper.size, size)

    def band_power(self, r: np.ndarray) -> float:
        """Mean square (rad^2) of r band-limited to the block's band."""
        X = self.spectrum(r)
        return float(2.0 * np.sum(np.abs(X) ** 2) / ((self.stop - self.start) * np.sum(self.taper ** 2)))


@lru_cache(maxsize=256)
def _group_dof(n: int, size: int) -> float:
    """Block.group_dof for a block of ``n`` samples under the TAPER Tukey taper."""
    w2 = tukey(n, TAPER) ** 2
    d = np.arange(size)
    rho = np.abs(np.exp(-2j * np.pi * np.outer(d, np.arange(n)) / n) @ w2) / np.sum(w2)
    lag = np.abs(d[:, None] - d[None, :])
    return float(size ** 2 / np.sum(rho[lag] ** 2))


def _scan(cost: Callable[[float], float], centre: float, span: float, step: float, xatol: float | None = None) -> float:
    """Minimise a sharp 1-D cost: a scan at ``step``, then a bounded refinement (to ``xatol``,
    by default 1e-10 of the centre)."""
    grid = np.linspace(centre - span, centre + span, max(3, min(2001, int(2 * span / step) + 1)))
    i = int(np.argmin([cost(g) for g in grid]))
    lo, hi = grid[max(0, i - 1)], grid[min(grid.size - 1, i + 1)]
    tol = 1e-10 * centre if xatol is None else xatol
    return float(minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": tol}).x)


def mesh_line_speed(rec: "Record", teeth: int) -> float | None:
    """The pinion speed (rpm) within the SPEED_ERROR range of the manifest's at which the record's mesh
    lines (orders z1, 2 z1, 3 z1 inside the band) carry the most power, read off an 8-fold
    zero-padded spectrum of the Hann-windowed record; None when no mesh line is in the band.

    The revolution's own periodicity (measure_speed) cannot tell the speed from one a mesh period
    off (1/z1, 1.6 % on 61 teeth): where the mesh lines dominate, the record repeats nearly as well
    after either. The mesh lines can: they are a gear pair's strongest, and at a wrong speed all of
    them miss their frequencies at once."""
    f1 = rec.rpm_nominal
    hi = rec.band_hz[1] / (1.0 + SPEED_ERROR.high)
    orders = [k * teeth for k in (1, 2, 3) if k * teeth * f1 / 60.0 <= hi]
    if not orders:
        return None
    y = rec.y - rec.y.mean()
    n = y.size
    pad = 8 * (1 << int(math.ceil(math.log2(n))))
    power = np.abs(np.fft.rfft(y * np.hanning(n), pad)) ** 2
    df = rec.fs / pad
    duration = n / rec.fs
    step = 60.0 / (8.0 * orders[-1] * duration)          # an eighth of the highest line's peak width
    grid = np.arange(f1 * (1 + SPEED_ERROR.low), f1 * (1 + SPEED_ERROR.high) + step, step)
    comb = sum(np.interp(o * grid / 60.0 / df, np.arange(power.size), power) for o in orders)
    return float(grid[int(np.argmax(comb))])


def measure_speed(rec: "Record", angle_rad: np.ndarray, nominal: np.ndarray, teeth: int) -> float:
    """The pinion speed (rpm) of a record: within the SPEED_ERROR range of the manifest's speed,
    first from the mesh lines of the pinion's ``teeth`` (:func:`mesh_line_speed`; the manifest's
    speed where no mesh line is in the band), then refined within :func:`refinement_span` (half a
    mesh period, 0.82 % on 61 teeth) of that.

    The refinement, with more than 1.2 revolutions: the revolution period T that makes the record most periodic,
    min sum (y(t + T) − y(t))^2 — every synchronous component counts, whatever the model says, so
    that an unmodelled synchronous effect (a tooth fault) cannot bias it. Shorter records: the
    speed at which the nominal response, as a function of the pinion angle, best fits the record."""
    t, y = rec.t, rec.y
    f1 = rec.rpm_nominal
    duration = t.size / rec.fs
    z_hi = rec.band_hz[1] / (f1 / 60.0)       # the highest order in the band
    step = 60.0 / (8.0 * z_hi * duration)     # a quarter turn of the highest line over the record
    if rec.revolutions > 1.2:
        def cost(rpm: float) -> float:
            shifted, valid = fractional_shift(y, 60.0 / rpm * rec.fs)
            return float(np.mean((shifted[valid] - y[valid]) ** 2))
    else:
        period = angle_rad[-1] + angle_rad[1] - angle_rad[0]
        shape = CubicSpline(np.append(angle_rad, period), np.append(nominal, nominal[0]), bc_type="periodic")

        def cost(rpm: float) -> float:
            s = shape(2 * np.pi * rpm / 60.0 * t)
            A = np.column_stack([s, np.ones_like(s)])
            coef, *_ = np.linalg.lstsq(A, y, rcond=None)
            return float(np.sum((y - A @ coef) ** 2))
    first = mesh_line_speed(rec, teeth)
    centre = f1 if first is None else first
    return _scan(cost, centre, refinement_span(teeth) * centre, step)


def prepare(ms: Any, model: Model, band_fraction: float = BAND_FRACTION,
            warn: Callable[[str], None] = lambda s: None) -> list[Record]:
    """Records of a measurement set: start time honoured, band chosen (speeds: :func:`measure_speeds`).

    An angles set's records are order-tracked on the measured pinion angle (:func:`angle_tracked`)."""
    recs = []
    for p in ms.points:
        fs = float(p.sample_rate_hz)
        if getattr(p, "pinion_angle_rad", None) is not None:
            t, y, rng = angle_tracked(p)
            rpm, nominal = float(p.rpm), float(p.nominal_rpm or p.rpm)
        else:
            t, rng = np.asarray(p.t, float), None
            y = np.asarray(ms.to_rad(p.dte), float)
            rpm = nominal = float(p.rpm)
            if abs(t[0]) > 0.5 / fs:
                warn(f"{p.file}: the record starts {t[0]:.6g} s after the marker; its phases are read from there")
        pair = pair_revolutions(tuple(int(z) for z in model["gear.teeth"]))
        f_lo = max((0.5 if pair > 1 else 2.0) * fs / t.size, 0.5)
        recs.append(Record(p.file, nominal, rpm, float(p.torque), t, y - y.mean(), fs, (f_lo, band_fraction * fs),
                           angle_tracked=rng is not None, speed_range_rpm=rng,
                           zero_known=rng is None or getattr(ms, "reference", "") != "none", pair_revs=pair))
    return recs


def angle_tracked(p: Any) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """An angles-set point on its equivalent constant-speed time base: t' = θ1 / ω̄ (θ1 the measured
    pinion angle from the marker, ω̄ the mean measured speed), the DTE resampled (cubic) onto a
    uniform grid of t' at the record's rate. Returns (t' s, DTE rad, (lowest, highest) speed rpm):
    at a quasi-static speed the DTE is a function of the pinion angle, so a simulation at ω̄ on
    these instants is the comparison, whatever the speed drift."""
    theta = np.asarray(p.pinion_angle_rad, float)
    y = np.asarray(p.dte, float)
    keep = np.concatenate([[True], np.diff(theta) > 0])   # the tracking angle never decreases; ties dropped
    theta, y = theta[keep], y[keep]
    w = 2.0 * np.pi * float(p.rpm) / 60.0
    fs = float(p.sample_rate_hz)
    tp = theta / w
    grid = tp[0] + np.arange(int(math.floor((tp[-1] - tp[0]) * fs + 1e-9)) + 1) / fs
    speed = np.asarray(p.speed_rpm(), float)
    return grid, CubicSpline(tp, y)(grid), (float(speed.min()), float(speed.max()))


def make_blocks(recs: Sequence[Record], warn: Callable[[str], None], idx: Sequence[int] | None = None) -> list[Block]:
    """Training and held-out blocks: whole records at every third distinct speed when there are at
    least three speeds, else alternate whole revolutions of each record (halves when a record holds
    fewer than two). ``idx``: only these records (by default all)."""
    idx = list(range(len(recs))) if idx is None else list(idx)
    speeds = sorted({round(recs[i].rpm_nominal, 6) for i in idx})
    blocks: list[Block] = []
    if len(speeds) >= 3:
        held_speeds = set(speeds[1::3])
        for i in idx:
            r = recs[i]
            blocks.append(_block(recs, i, 0, r.t.size, round(r.rpm_nominal, 6) in held_speeds))
        return blocks
    warn(f"{len(speeds)} distinct speed(s): held-out scoring on revolutions of the records that the fit did not see")
    for i in idx:
        r = recs[i]
        spr = r.fs * 60.0 / r.rpm
        nrev = int(math.floor(r.t.size / spr + 1e-3))
        if r.pair_revs > 1 and nrev > r.pair_revs:
            # training on whole pair periods (the gear's orders resolved), held out: the revolutions after
            train = r.pair_revs * ((nrev - 1) // r.pair_revs)
            edges = [0] + [int(round(k * spr)) for k in range(train, nrev)] + [r.t.size]
            for b in range(len(edges) - 1):
                blocks.append(_block(recs, i, edges[b], edges[b + 1], b > 0))
            continue
        if nrev >= 2:
            edges = [int(round(k * spr)) for k in range(nrev)] + [r.t.size]
        else:
            warn(f"{r.file}: fewer than two revolutions ({r.revolutions:.3g}); held out: its second half")
            edges = [0, r.t.size // 2, r.t.size]
        for b in range(len(edges) - 1):
            blocks.append(_block(recs, i, edges[b], edges[b + 1], b % 2 == 1))
    return blocks


def _block(recs: Sequence[Record], i: int, start: int, stop: int, heldout: bool) -> Block:
    r = recs[i]
    n = stop - start
    f = np.fft.rfftfreq(n, 1.0 / r.fs)
    lo, hi = max(r.band_hz[0], r.lowest_bin * r.fs / n), r.band_hz[1]
    bins = np.flatnonzero((f > lo) & (f <= hi))
    taper = tukey(n, TAPER)
    level = r.noise.at(f[bins]) if r.noise is not None else np.ones(bins.size)
    b = Block(i, start, stop, heldout, f[bins], taper, bins, 1.0 / np.sqrt(level * np.sum(taper ** 2)),
              floor_ln_var=r.noise.ln_var_at(f[bins]) if r.noise is not None else None)
    cols = []
    if r.speed_sensitivity is not None:
        cols += [b.raw_spectrum(r.speed_sensitivity), b.raw_spectrum(drift_sensitivity(r))]
    if r.alias is not None:
        cols += [b.raw_spectrum(r.alias[:, j]) for j in range(r.alias.shape[1])]
    if r.tracking is not None:
        cols.append(b.raw_spectrum(r.tracking))
    if cols:
        b.nuisance = np.column_stack(cols)
    return b


def drift_sensitivity(r: Record) -> np.ndarray:
    """d(simulated DTE)/d(drift) for a speed that drifts linearly by ``drift`` (relative) over the
    record, zero at its middle: the shafts stand at time t where the constant-speed solution is at
    t + drift (t^2/2 - t_mid t) / duration, so the DTE moves by y'(t) times that; from the speed
    sensitivity y'(t) t / rpm. A rig's drive is never perfectly steady: unprojected, a drift of
    1e-4 over two revolutions shows as structure far above the noise."""
    duration = r.t.size / r.fs
    t_mid = r.t[0] + 0.5 * duration
    return r.speed_sensitivity * r.rpm * (0.5 * r.t - t_mid) / duration


def reweight(blocks: Sequence[Block], recs: Sequence[Record]) -> list[Block]:
    """The blocks again, weighted by the records' noise floors (once those are known)."""
    return [_block(recs, b.rec, b.start, b.stop, b.heldout) for b in blocks]


@dataclass
class Fitness:
    """chi2 (sum of squared whitened values), its degrees of freedom, and the band-limited RMS;
    ``whitened`` holds the whitened complex bins, the blocks' in order (what the rule weighs)."""

    chi2: float
    dof: int
    rms: float
    whitened: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def level(self) -> float:
        """RMS over the noise floor (1 at the floor)."""
        return math.sqrt(self.chi2 / self.dof) if self.dof else math.nan


def fitness(residuals: dict[int, np.ndarray | None], blocks: Sequence[Block]) -> Fitness:
    chi2, dof, power, bins = 0.0, 0, [], []
    for b in blocks:
        r = residuals.get(b.rec)
        if r is None:
            return Fitness(math.inf, 1, math.inf)
        z = b.whitened(r)
        bins.append(z)
        chi2 += 2.0 * float(np.sum(np.abs(z) ** 2))
        dof += 2 * z.size
        power.append(b.band_power(r))
    return Fitness(chi2, dof, math.sqrt(float(np.mean(power))) if power else math.nan,
                   np.concatenate(bins) if bins else np.zeros(0, complex))


#: bins in a group: whiteness's test of broad structure sums this many neighbouring bins, and a
#: statistically compared record's spectrum is read in bands of as many
WHITE_GROUP = 16


_HERMITE = np.polynomial.hermite.hermgauss(12)


def _log_tail(x: np.ndarray, ln_var: np.ndarray, dof: int) -> np.ndarray:
    """ln P(S > x) for S, the sum of ``dof`` unit exponential values (one whitened bin: 1; a group:
    its size) scaled by a noise floor whose ln is off by N(0, ln_var): the tail averaged over the
    floor's own error (Gauss-Hermite), so that a floor estimated from few bins is no structure."""
    nodes, weights = _HERMITE
    rho = np.exp(np.sqrt(2.0 * np.asarray(ln_var, float))[:, None] * nodes[None, :])  # (n, 12)
    y = np.asarray(x, float)[:, None] / rho
    if dof == 1:
        log_q = -y
    else:
        q = gammaincc(dof, y)
        # far in the tail, Q(a, y) ~ y^(a-1) e^-y / Gamma(a) (1 + (a-1)/y)
        asym = (dof - 1) * np.log(np.maximum(y, 1e-300)) - y - gammaln(dof) + np.log1p((dof - 1) / np.maximum(y, 1e-300))
        log_q = np.where(q > 1e-280, np.log(np.maximum(q, 1e-300)), asym)
    return logsumexp(log_q + np.log(weights)[None, :], axis=1) - 0.5 * math.log(math.pi)


def whiteness(residuals: dict[int, np.ndarray | None], blocks: Sequence[Block], recs: Sequence[Record] | None = None,
              teeth: tuple[int, int] | None = None) -> float:
    """How far the whitened residual is from white noise at the measured floor: -ln of the
    Bonferroni p-value (over the tests and their bins) of the most significant of three tests, each tail allowing for the floor's
    own estimation error: a bin off every shaft order (a line), a group of 16 neighbouring bins
    (broad structure), and, with ``recs`` and ``teeth``, a shaft order tested jointly over every
    record (the bins within half a bin of one pinion or gear order, summed over the blocks: a
    synchronous line is the same line at every point, so its bins are one test, not one test per
    record). About 0 (or below) for noise."""
    line, broad, joint, n_bins, n_groups = -math.inf, -math.inf, -math.inf, 0, 0
    orders: dict[tuple[str, int], list[tuple[float, float]]] = {}   # (power, floor's ln variance)
    for b in blocks:
        r = residuals.get(b.rec)
        if r is None:
            return math.inf
        p = np.abs(b.whitened(r)) ** 2
        if not p.size:
            continue
        v = b.floor_ln_var if b.floor_ln_var is not None else np.zeros(p.size)
        single = np.ones(p.size, bool)
        if recs is not None and teeth is not None:
            rec = recs[b.rec]
            f1 = rec.rpm / 60.0
            half = 0.5 * rec.fs / (b.stop - b.start) / f1   # half a bin, in pinion orders
            for shaft, per in (("pinion", 1.0), ("gear", teeth[0] / teeth[1])):
                o = b.freqs / (f1 * per)
                k = np.round(o)
                on = (k >= 1) & (np.abs(o - k) <= half / per)
                for j in np.flatnonzero(on & single):
                    orders.setdefault((shaft, int(k[j])), []).append((float(p[j]), float(v[j])))
                single &= ~on
        if single.any():
            n_bins += int(single.sum())
            line = max(line, float(-np.min(_log_tail(p[single], v[single], 1))))
        m = p.size // WHITE_GROUP
        if m:
            n_groups += m
            sums = p[: WHITE_GROUP * m].reshape(m, WHITE_GROUP).sum(axis=1)
            vg = v[: WHITE_GROUP * m].reshape(m, WHITE_GROUP).mean(axis=1)
            nu = b.group_dof(WHITE_GROUP)   # (the taper's correlation of neighbouring bins)
            broad = max(broad, float(-np.min(_log_tail(sums * nu / WHITE_GROUP, vg, nu))))
    for bins in orders.values():
        # the floor's error taken as common to the order's bins (one smooth floor: a conservative
        # bound where its errors at their frequencies are only partly correlated), as for a group
        power, ln_var = np.array(bins).T
        joint = max(joint, float(-_log_tail(np.array([power.sum()]), np.array([ln_var.mean()]), len(bins))[0]))
    if not n_bins and not orders:
        return 0.0
    line = line - math.log(n_bins) if n_bins else -math.inf
    broad = broad - math.log(n_groups) if n_groups else -math.inf
    joint = joint - math.log(len(orders)) if orders else -math.inf
    tests = [x for x in (line, broad, joint) if x > -math.inf]
    return max(tests) - math.log(len(tests))   # Bonferroni over the tests run


def strongest_line(residuals: dict[int, np.ndarray | None], blocks: Sequence[Block], recs: Sequence[Record],
                   z1: int, z2: int | None = None) -> dict[str, Any] | None:
    """The most significant whitened bin of a residual (what makes it not white, when it is not):
    its record, frequency, pinion order, the mesh harmonic it sits on (within 1 % of an order, or
    None), its power over the noise floor there, and -ln of its Bonferroni p-value."""
    best: tuple[float, Block, int, float] | None = None
    n_bins = sum(b.bins.size for b in blocks)
    for b in blocks:
        r = residuals.get(b.rec)
        if r is None or not b.bins.size:
            continue
        p = np.abs(b.whitened(r)) ** 2
        v = b.floor_ln_var if b.floor_ln_var is not None else np.zeros(p.size)
        stat = -_log_tail(p, v, 1)
        k = int(np.argmax(stat))
        if best is None or stat[k] > best[0]:
            best = (float(stat[k]), b, k, float(p[k]))
    if best is None:
        return None
    stat, b, k, power = best
    i = b.rec
    f = float(b.freqs[k])
    order = f / (recs[i].rpm / 60.0)
    harmonic = round(order / z1)
    # a bin is 1/(revolutions) orders wide: within one bin of a mesh harmonic counts as on it
    on_mesh = harmonic >= 1 and abs(order - harmonic * z1) <= max(0.01 * z1, 1.0 / recs[i].revolutions)
    # synchronous with a shaft when within half a bin of one of its orders (z2: the gear's too)
    half_bin = 0.5 / max((b.stop - b.start) / recs[i].fs * recs[i].rpm / 60.0, 1e-9)
    gear_order = order * z2 / z1 if z2 else None
    synchronous = ("pinion" if abs(order - round(order)) <= half_bin else
                   "gear" if gear_order is not None and abs(gear_order - round(gear_order)) <= half_bin * z2 / z1 else None)
    return {"file": recs[i].file, "frequency_hz": f, "pinion_order": order,
            "mesh_harmonic": int(harmonic) if on_mesh else None, "power_over_noise": power,
            "minus_ln_p": stat - math.log(max(n_bins, 1)), "synchronous": synchronous}


class Evaluator:
    """Simulates models on every record's instants (threads; the GIL is released in the core),
    caches the responses by model, and counts the simulations."""

    def __init__(self, recs: Sequence[Record], workers: int | None, rtol: float = 1e-6,
                 progress: Callable[[int], None] | None = None, cache_size: int = 400):
        self.recs = list(recs)
        self.pool = ThreadPoolExecutor(max_workers=workers or min(os.cpu_count() or 1, 8))
        self.rtol = rtol
        self.calls = 0
        self.cpu_s = 0.0
        self.progress = progress
        self.cache: OrderedDict[tuple, tuple[np.ndarray | None, Any]] = OrderedDict()
        self.cache_size = cache_size
        self.lock = threading.Lock()
        self.stop = threading.Event()
        #: records whose measured response is not revolution-periodic (compared statistically): their
        #: simulations are not re-recorded while waiting for a periodicity that does not come (the
        #: core's default, up to 8 more records, costs up to 9 simulations' time)
        self.aperiodic: set[int] = set()
        #: record -> the record whose end state its simulation starts from (responses.choose_responses:
        #: where the model has several periodic responses, the one the rig's history reached), else from rest
        self.start_from: dict[int, int] = {}
        #: (model key, record) -> the state the simulation ended in (at a revolution marker)
        self.end_states: dict[tuple, np.ndarray] = {}

    def leads_to(self, j: int, i: int) -> bool:
        """Whether record j's simulations start, through the chain of starts, from record i's end."""
        seen = set()
        while j in self.start_from and j not in seen:
            seen.add(j)
            j = self.start_from[j]
            if j == i:
                return True
        return False

    def set_start(self, i: int, source: int | None) -> None:
        """Start record ``i``'s simulations from the end state of record ``source`` (None: from rest;
        the source may itself start from another record's end, a run-up or run-down chain); the
        cached responses of i and of every record started from it are dropped."""
        if source is not None and (source == i or self.leads_to(source, i)):
            raise ValueError(f"set_start: record {source} starts from record {i}'s end: a cycle")
        if source is None:
            self.start_from.pop(i, None)
        else:
            self.start_from[i] = source
        hit = {i} | {j for j in self.start_from if self.leads_to(j, i)}
        for key in [k for k in self.cache if k[1] in hit]:
            del self.cache[key]
        for key in [k for k in self.end_states if k[1] in hit]:
            del self.end_states[key]

    def _start_state(self, model: Model, key: tuple, i: int) -> list[float] | None:
        j = self.start_from.get(i)
        if j is None:
            return None
        with self.lock:
            end = self.end_states.get((key, j))
        if end is None:   # the source's response under this model: simulated here (counted), not cached
            self._one(model, j, key)
            with self.lock:
                end = self.end_states.get((key, j))
        return None if end is None else [float(v) for v in end]

    def _one(self, model: Model, i: int, key: tuple | None = None) -> tuple[np.ndarray | None, Any]:
        if self.stop.is_set():
            raise KeyboardInterrupt
        key = _model_key(model) if key is None else key
        start = self._start_state(model, key, i)
        if i in self.start_from and start is None:   # the source failed: so does this start
            return None, None
        r = self.recs[i]
        f1 = r.rpm / 60.0
        t_read = r.sim_t
        revs = max(1, int(math.ceil((t_read[-1] + 1.0 / r.fs) * f1 - 1e-9)))
        # whole pair periods (z2/gcd pinion revolutions), over which the gear's orders are periodic
        # too, unless that more than doubles the work (the periodic wrap then sits past the record)
        pair = pair_revolutions(tuple(int(z) for z in model["gear.teeth"]))
        if pair * math.ceil(revs / pair) <= 2 * revs:
            revs = pair * math.ceil(revs / pair)
        t0 = time.perf_counter()
        try:
            extra: dict[str, Any] = {"max_extra_revolutions": 0} if i in self.aperiodic else {}
            if start is not None:
                extra["initial_state"] = start
            res = simulate(model, r.rpm, r.torque, revolutions=revs, sample_interval_s=1.0 / (OVERSAMPLE * r.fs),
                           rtol=self.rtol, atol=self.rtol * 1e-2, **extra)
        except SolverError:
            return None, None
        finally:
            with self.lock:
                self.calls += 1
                self.cpu_s += time.perf_counter() - t0
            if self.progress:
                self.progress(1)
        with self.lock:
            self.end_states[(key, i)] = np.array(res.final_state)
            while len(self.end_states) > 4 * self.cache_size:
                self.end_states.pop(next(iter(self.end_states)))
        x = res.dte - res.dte.mean()
        X = np.fft.rfft(x)
        # limited to the record's Nyquist frequency (whole revolutions: periodic), not to the compared
        # band: a line just above the band would otherwise leak into it from the record alone
        X[np.fft.rfftfreq(x.size, res.t[1] - res.t[0]) >= 0.5 * r.fs] = 0.0
        high = np.fft.rfftfreq(x.size, res.t[1] - res.t[0]) >= 0.5 * r.fs
        Xh = np.where(high, np.fft.rfft(x), 0.0)
        xb = np.fft.irfft(X, n=x.size)
        period = revs / f1
        spline = CubicSpline(np.append(res.t, period), np.append(xb, xb[0]), bc_type="periodic")
        s = spline(t_read)
        slope = spline.derivative()(t_read)   # dy/dt at the record's instants, rad/s
        return s - s.mean(), {"contact_class": res.contact_class, "angle_rad": 2 * np.pi * f1 * res.t,
                              # the core's flag: the state at the record's end repeats its start (a model
                              # that is not revolution-periodic, a ripple in Hz, has NaN and is not flagged)
                              "aperiodic": (not bool(res.periodic)) and math.isfinite(float(res.periodicity_residual)),
                              "periodicity_residual": float(res.periodicity_residual),
                              "band_limited": xb, "speed_sensitivity": slope * t_read / r.rpm,
                              # dy/dtheta (rad/rad) times y (rad): what reading y at an angle shifted
                              # by a share of y itself changes (Record.tracking)
                              "tracking": slope / (2 * np.pi * f1) * (s - s.mean()),
                              "above_nyquist": _strongest_bins(Xh, x.size, revs / f1)}

    def simulate(self, model: Model, idx: Sequence[int]) -> dict[int, np.ndarray | None]:
        """Simulated DTE (band-limited, mean removed, on the record's instants) per record index."""
        return self.simulate_many([model], idx)[0]

    def simulate_many(self, models: Sequence[Model | None], idx: Sequence[int]) -> list[dict[int, np.ndarray | None]]:
        """:meth:`simulate` for several models at once, all simulations in one parallel batch."""
        keys = [None if m is None else _model_key(m) for m in models]
        todo = list({(k, i): (m, i) for m, k in zip(models, keys) if m is not None for i in idx
                     if (k, i) not in self.cache}.items())
        for ((k, i), _), out in zip(todo, self.pool.map(lambda kv: self._one(kv[1][0], kv[1][1], kv[0][0]), todo)):
            self.cache[(k, i)] = out
        for k in keys:  # least recently used first out: the nominal and the current fit stay
            for i in idx:
                if k is not None:
                    self.cache.move_to_end((k, i))
        outs = [{i: (None if k is None else self.cache[(k, i)][0]) for i in idx} for k in keys]
        while len(self.cache) > self.cache_size:
            self.cache.popitem(last=False)
        return outs

    def info(self, model: Model, i: int) -> Any:
        return self.cache.get((_model_key(model), i), (None, None))[1]

    def close(self) -> None:
        self.stop.set()
        self.pool.shutdown(wait=True, cancel_futures=True)


def _strongest_bins(X: np.ndarray, n: int, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies Hz, complex Fourier-series coefficients) of the bins of a periodic signal's rfft
    ``X`` (n samples over ``period_s``) that hold all but 1e-8 of its power: the lines above the
    record's Nyquist frequency, kept to fold them later (:func:`folded`)."""
    p = np.abs(X) ** 2
    if not p.any():
        return np.zeros(0), np.zeros(0, complex), period_s
    order = np.argsort(p)[::-1]
    keep = order[: int(np.searchsorted(np.cumsum(p[order]), (1.0 - 1e-8) * p.sum())) + 1]
    return keep / period_s, 2.0 * X[keep] / n, period_s


def folded(lines: tuple, t: np.ndarray, fs: float) -> np.ndarray:
    """The lines (:func:`_strongest_bins`: frequencies Hz, complex amplitudes rad, and, when they are
    the harmonics of one period, that period s) read at the instants ``t`` (s), mean removed, as six
    columns (samples x 6): sampled at the record's rate ``fs`` (Hz) they fold below its Nyquist
    frequency as a rig without an anti-alias filter records them; the columns are the lines times 1,
    i, f/fs, i f/fs, (f/fs)^2 and i (f/fs)^2: a complex response of the sensor chain above the
    Nyquist frequency that varies smoothly (to second order) with the frequency (a rig's filter, its
    integrator's phase error at the highest harmonics) as linear nuisance coefficients.

    Harmonics of a period are summed by an inverse FFT on a grid of at least 16 points a period of
    the highest line, read by a periodic cubic spline (error below 3e-4 of each line); other lines
    one by one."""
    f, c = lines[0], lines[1]
    period = lines[2] if len(lines) > 2 else None
    out = np.zeros((t.size, 6))
    if not f.size:
        return out
    rel = f / fs
    weights = (np.ones_like(rel), 1j * np.ones_like(rel), rel, 1j * rel, rel * rel, 1j * rel * rel)
    if period is not None:
        k = np.rint(f * period).astype(int)
        n = int(2 ** math.ceil(math.log2(16 * int(k.max()) + 2)))
        grid = np.append(np.arange(n) * period / n, period)
        for j, w in enumerate(weights):
            Y = np.zeros(n // 2 + 1, complex)
            Y[k] = 0.5 * n * c * w
            y = np.fft.irfft(Y, n)
            out[:, j] = CubicSpline(grid, np.append(y, y[0]), bc_type="periodic")(t)
    else:
        C = c[:, None] * np.column_stack(weights)
        step = max(1, int(2 ** 22 // f.size))   # samples a chunk: a few million exponentials at once
        for k0 in range(0, t.size, step):
            out[k0:k0 + step] = np.real(np.exp(2j * np.pi * np.outer(t[k0:k0 + step], f)) @ C)
    return out - out.mean(axis=0)


def _model_key(model: Model) -> tuple:
    """Models equal to 12 significant digits share a response (a fitted value that went through a
    change of parameters, e.g. amplitude and phase from their quadrature pair, is the same model)."""
    return tuple(sorted((k, _rounded(v)) for k, v in model.entries.items()))


def _rounded(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.12g}"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_rounded(x) for x in v) + "]"
    return repr(v)


def measure_speeds(recs: Sequence[Record], model: Model, ev: "Evaluator",
                   warn: Callable[[str], None] = lambda s: None) -> None:
    """Set each record's ``rpm`` to its measured speed and its ``drift`` (:func:`measure_drift`):
    from the record's own periodicity when it holds more than 1.2 revolutions (no simulation),
    else from one nominal simulation (no drift); an angles set's records keep the speed their
    encoder measured. A speed further off the manifest's than the periodicity alone would reach
    (:func:`refinement_span`: the mesh lines found it) is said (``warn``)."""
    idx = [i for i, r in enumerate(recs) if not r.angle_tracked]
    # a record of more than 1.2 revolutions is measured by its own periodicity: no simulation
    short = [i for i in idx if recs[i].revolutions <= 1.2]
    if short:
        ev.simulate(model, short)
    teeth = int(model["gear.teeth"][0])
    for i in idx:
        r = recs[i]
        if i not in short:
            r.rpm = measure_speed(r, np.zeros(0), np.zeros(0), teeth)
            r.drift = measure_drift(r)
            continue
        info = ev.info(model, i)
        if info is not None:
            r.rpm = measure_speed(r, info["angle_rad"], info["band_limited"], teeth)
    for i in idx:
        r = recs[i]
        off = r.rpm / r.rpm_nominal - 1.0
        if abs(off) > refinement_span(teeth):
            warn(f"{r.file}: the record runs at {r.rpm:.6g} rpm, {100 * off:+.2f} % off the manifest's "
                 f"{r.rpm_nominal:.6g} rpm (its mesh lines say so: a motor's slip, or a set point given as the "
                 f"speed?); the measured speed is used")
    if short:
        ev.cache.clear()


def measure_drift(rec: Record) -> float:
    """A record's linear speed drift (relative change from its first sample to its last), from
    the record alone: the drift whose warp of the revolution period makes the record most periodic.
    Everything synchronous counts (as for the speed), whatever the model says, so that a cause the
    model lacks cannot bias it. 0 for records of fewer than 1.2 revolutions."""
    if rec.revolutions <= 1.2:
        return 0.0
    t, y = rec.t, rec.y
    duration = t.size / rec.fs
    t_mid = t[0] + 0.5 * duration
    period = 60.0 / rec.rpm
    shape = CubicSpline(t, y)

    def cost(drift: float) -> float:
        # one revolution after t at the drifting speed (its speed at the revolution's middle)
        later = t + period / (1.0 + drift * (t + 0.5 * period - t_mid) / duration)
        ok = later <= t[-1]
        return float(np.mean((shape(later[ok]) - y[ok]) ** 2))

    span = SPEED_DRIFT.high
    return _scan(cost, 0.0, span, span / 20, xatol=1e-8)


def _tooth_is_resolved(r: Record, nominal: np.ndarray, z1: int, z2: int) -> bool:
    """Whether the nominal response ``nominal`` (rad, on the record's samples, lined up) fixes which
    tooth the marker is at: the record's line at the nominal's strongest pinion order m (1..3; least
    squares on the pinion and gear orders up to 3 pinion orders, so that a gear line beside it does
    not leak in) differs from the nominal's by less than sin(pi m / z1) of it. A line the nominal
    lacks at that order (an encoder's eccentricity, a runout) turns the phase by at most the arcsine
    of that ratio, and within pi m / z1 the tooth chosen is the nearest; a stronger one could move
    the choice by a tooth, and the encoder's own zero is kept."""
    theta = r.theta
    orders = [1.0, 2.0, 3.0] + [k * z1 / z2 for k in range(1, int(3 * z2 / z1) + 1)
                                if all(abs(k * z1 / z2 - m) > 1e-9 for m in (1.0, 2.0, 3.0))]
    cols = [np.ones_like(theta), theta - theta.mean()]
    for q in orders:
        cols += [np.cos(q * theta), np.sin(q * theta)]
    A = np.column_stack(cols)
    coef = np.linalg.lstsq(A, np.column_stack([r.y, nominal]), rcond=None)[0]
    measured = coef[2:8:2, 0] + 1j * coef[3:8:2, 0]   # pinion orders 1, 2, 3
    predicted = coef[2:8:2, 1] + 1j * coef[3:8:2, 1]
    j = int(np.argmax(np.abs(predicted)))
    ref = float(abs(predicted[j]))
    return ref > 0.0 and float(abs(measured[j] - predicted[j])) < ref * math.sin(math.pi * (j + 1) / z1)


def align_zero(recs: Sequence[Record], model: Model, ev: "Evaluator", warn: Callable[[str], None]) -> None:
    """Records whose pinion zero is arbitrary (angles sets with reference "none"): the pinion angle
    at which the nominal model's response lines up best with the record's (least squares, the
    marker angle a nuisance of each record), added to the measured angle (the record's t' shifted).
    Within a tooth pitch the angle is read from the lines from half the mesh order up (Hann-windowed,
    so that a strong shaft-order line does not leak into them): a shaft-order cause not yet in the
    model moves the low lines, not these. Which tooth: where the nominal model has a static TE at
    pinion orders (te.shaft_orders_rad), its response is not tooth-periodic, and of the z1 angles a
    pitch apart the one whose whole band lines up best is taken (a shaft-order cause moves that
    choice only where it rivals the static TE at a pitch's angle); without one, every tooth lines
    up alike, and the angle nearest the encoder's zero is kept (a zero written at the marker stays
    there). Phases of shaft-order causes are then relative to this zero."""
    idx = [i for i, r in enumerate(recs) if not r.zero_known]
    if not idx:
        return
    z1 = int(model["gear.teeth"][0])
    tooth_resolved = any(float(v) != 0.0 for v in list(model["te.shaft_orders_rad"])[1:])
    ev.simulate(model, idx)
    for i in idx:
        r, info = recs[i], ev.info(model, i)
        if info is None:
            continue
        ang, xb = info["angle_rad"], info["band_limited"]
        period = ang[-1] + ang[1] - ang[0]
        shape = CubicSpline(np.append(ang, period), np.append(xb, xb[0]), bc_type="periodic")
        w = np.hanning(r.t.size)
        keep = np.fft.rfftfreq(r.t.size, 1.0 / r.fs) >= 0.5 * z1 * r.rpm / 60.0
        Y = np.fft.rfft(r.y * w)[keep]

        def cost(offset: float) -> float:
            S = np.fft.rfft(shape(np.mod(r.theta + offset, period)) * w)[keep]
            return -float(np.real(np.vdot(S, Y)))
        # the mesh lines fix the zero to within a tooth pitch only: the offset nearest the encoder's
        # zero is taken (a zero written at the marker stays there)
        grid = np.linspace(-np.pi / z1, np.pi / z1, 32, endpoint=False)
        k = int(np.argmin([cost(g) for g in grid]))
        step = grid[1] - grid[0]
        offset = float(minimize_scalar(cost, bounds=(grid[k] - step, grid[k] + step), method="bounded",
                                       options={"xatol": 1e-6}).x)
        how = ("mesh-order response lines up with the record at {:.4g} rad from the encoder's zero (to within "
               f"a tooth pitch, {2 * np.pi / z1:.4g} rad)")
        if tooth_resolved:
            band = np.fft.rfftfreq(r.t.size, 1.0 / r.fs) <= r.band_hz[1]
            Yb = np.fft.rfft((r.y - r.y.mean()) * w)[band]

            def whole(offset: float) -> float:
                s = shape(np.mod(r.theta + offset, period))
                return -float(np.real(np.vdot(np.fft.rfft((s - s.mean()) * w)[band], Yb)))
            pitch = 2.0 * np.pi / z1
            tooth = int(np.argmin([whole(offset + k * pitch) for k in range(z1)]))
            moved = float(np.mod(offset + tooth * pitch + np.pi, 2.0 * np.pi) - np.pi)
            if _tooth_is_resolved(r, shape(np.mod(r.theta + moved, period)), z1, int(model["gear.teeth"][1])):
                offset = moved
                how = ("response lines up with the record at {:.4g} rad from the encoder's zero (the tooth from the "
                       "static TE's pinion orders, the angle within it from the mesh lines)")
        r.t = r.t + offset / (2.0 * np.pi * r.rpm / 60.0)
        r.zero_offset_rad = offset
        warn(f"{r.file}: reference \"none\": the pinion's angle at the marker is not recorded; the nominal model's "
             + how.format(offset) + ", taken as the marker (shaft-order phases are relative to it)")
    ev.cache.clear()


# ------------------------------------------------------------------------------------------------
# records whose response is not periodic: compared by their spectra, not sample by sample
# ------------------------------------------------------------------------------------------------

#: a stretch of WHITE_GROUP bins of a record's revolution-to-revolution difference is above the
#: noise when its lower quartile of whitened power is above this: at the floor a bin exceeds 5 with
#: p = e^-5, a quartile (12 of 16 bins, ~6 independent under the window) with p ~ 1e-12; a line of
#: something deterministic but not revolution-periodic (a ripple in Hz or at a fractional order, its
#: sidebands) holds a few bins of a stretch under the window's steep leakage (Blackman-Harris, -92 dB
#: sidelobes) and does not move its lower quartile, a broadband (chaotic) difference does
NONPERIODIC_LEVEL = 5.0
#: a record is not revolution-periodic when this share of its band's stretches (at least two of
#: them) are above NONPERIODIC_LEVEL
NONPERIODIC_SHARE = 0.1


def _revolution_difference(rec: Record, revolutions: int = 1) -> tuple[np.ndarray, np.ndarray] | None:
    """(frequencies Hz, the revolution difference's power over what noise at the floor gives) of a
    record: d(t) = y(t + T) - y(t), Blackman-Harris windowed (so a strong line's leakage stays
    within a few bins), its periodogram divided by the floor times 2(1 - cos 2 pi f T) (bins where
    that factor is below 0.5, near the orders, dropped: there everything synchronous cancels). None
    when the record holds less than a revolution and 256 samples more."""
    period_s = revolutions * 60.0 / rec.rpm   # the pair's period: the gear's orders cancel too
    n, m = rec.y.size, int(math.ceil(rec.fs * period_s))
    if rec.noise is None or n - m - 32 < 256:
        return None
    shifted, valid = fractional_shift(rec.y, rec.fs * period_s)
    d = (shifted - rec.y)[valid][16:-16]
    d = d - d.mean()
    w = blackmanharris(d.size)
    f = np.fft.rfftfreq(d.size, 1.0 / rec.fs)
    factor = 2.0 * (1.0 - np.cos(2.0 * np.pi * f * period_s))
    keep = (factor > 0.5) & (f > rec.band_hz[0]) & (f <= rec.band_hz[1])
    P = np.abs(np.fft.rfft(d * w)[keep]) ** 2 / np.sum(w ** 2)
    return f[keep], P / (factor[keep] * rec.noise.at(f[keep]))


def nonperiodicity(rec: Record, revolutions: int = 1) -> float | None:
    """How much of a measured record fails to repeat from one revolution to the next: the share
    of its band (in stretches of WHITE_GROUP bins of its revolution difference) whose lower
    quartile of power is above NONPERIODIC_LEVEL times what the noise floor gives. 0 for a
    periodic record whatever its synchronous content, and for a deterministic line that is not
    synchronous (and 0 when only one stretch is above); a chaotic response fills much of the band.
    None when the record is too short for a revolution difference or its floor is unknown."""
    d = _revolution_difference(rec, revolutions)
    if d is None:
        return None
    q = d[1]
    m = q.size // WHITE_GROUP
    if m < 2:
        return None
    quartile = np.percentile(q[: m * WHITE_GROUP].reshape(m, WHITE_GROUP), 25, axis=1)
    above = int(np.sum(quartile > NONPERIODIC_LEVEL))
    return above / m if above >= 2 else 0.0   # one stretch alone is no broadband difference


@dataclass
class SpectralCheck:
    """A record compared by its spectrum: the measured and the simulated (plus noise) power in bands
    of WHITE_GROUP bins, ``chi2`` = sum over bands of (ln P_measured - ln(P_simulated + noise))^2
    / var, var the log-power variance of a band of that many tapered bins on both sides;
    ``minus_ln_p`` is -ln of its chi2 tail (bands dof); ``power_ratio`` the in-band power measured
    over simulated plus noise."""

    chi2: float
    bands: int
    minus_ln_p: float
    power_ratio: float

    def agrees(self, limit: float) -> bool:
        return self.minus_ln_p < limit


def spectral_check(rec: Record, measured: np.ndarray, simulated: np.ndarray,
                   band_bins: int = WHITE_GROUP) -> SpectralCheck | None:
    """The statistical comparison of a record whose response is not periodic (a chaotic response
    depends on the transient's details: no simulation matches it sample by sample, but one on the
    same attractor has the same spectrum). Both spectra over the whole record (Tukey-tapered),
    whitened by the record's floor, summed in bands; the measured band power is compared with the
    simulated one plus the noise's expected share. The variance of a band's log power is that of a
    random signal (a conservative bound for a band holding a steady line), c/m on each side (m bins,
    c the taper's variance factor), the simulated side's weighted by its share of the sum, plus the
    floor's own log-variance weighted by the noise's share. None without a floor or bands."""
    if rec.noise is None:
        return None
    n = measured.size
    w = tukey(n, TAPER)
    f = np.fft.rfftfreq(n, 1.0 / rec.fs)
    bins = np.flatnonzero((f > rec.band_hz[0]) & (f <= rec.band_hz[1]))
    m = bins.size // band_bins
    if m < 1:
        return None
    bins = bins[: m * band_bins]
    level = rec.noise.at(f[bins]) * np.sum(w ** 2)
    Y = (np.abs(np.fft.rfft((measured - measured.mean()) * w)[bins]) ** 2 / level).reshape(m, band_bins).sum(axis=1)
    S = (np.abs(np.fft.rfft((simulated - simulated.mean()) * w)[bins]) ** 2 / level).reshape(m, band_bins).sum(axis=1)
    c = n * float(np.sum(w ** 4)) / float(np.sum(w ** 2)) ** 2
    expected = S + band_bins
    share_sim, share_noise = S / expected, band_bins / expected
    ln_var = rec.noise.ln_var_at(f[bins]).reshape(m, band_bins).mean(axis=1)
    var = c / band_bins * (1.0 + share_sim ** 2) + share_noise ** 2 * ln_var
    z2 = (np.log(np.maximum(Y, 1e-300)) - np.log(expected)) ** 2 / var
    chi2 = float(np.sum(z2))
    q = float(gammaincc(0.5 * m, 0.5 * chi2))
    if q > 1e-280:
        minus_ln_p = -math.log(q)
    else:  # far tail: Q(a, x) ~ x^(a-1) e^-x / Gamma(a)
        a, x = 0.5 * m, 0.5 * chi2
        minus_ln_p = x - (a - 1.0) * math.log(x) + float(gammaln(a))
    return SpectralCheck(chi2, m, minus_ln_p, float(np.sum(Y) / np.sum(expected)))
