"""Fitting causes to the data: predictions of a set of causes (the model's dynamics plus
measurement-side terms), their whitened residual vector, and a Levenberg–Marquardt fit on
finite-difference sensitivities whose simulations run in one parallel batch per iteration."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..model import Model
from .compare import Block, Evaluator, Fitness, Record, fitness
from .registry import EffectSpec


@dataclass
class Cause:
    """One effect with its parameters, and what is known about it after fitting."""

    spec: EffectSpec
    params: dict[str, Any]
    uncertainty: dict[str, float] = field(default_factory=dict)
    heldout_gain: float | None = None
    fit_gain: float | None = None
    not_identifiable: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.spec.name

    def copy(self, params: dict[str, Any] | None = None) -> "Cause":
        return Cause(self.spec, dict(self.params if params is None else params), dict(self.uncertainty),
                     self.heldout_gain, self.fit_gain, list(self.not_identifiable))


class Problem:
    """The records, their blocks, the nominal model and the evaluator of one diagnosis."""

    def __init__(self, model: Model, recs: Sequence[Record], blocks: Sequence[Block], ev: Evaluator):
        self.model, self.recs, self.blocks, self.ev = model, list(recs), list(blocks), ev
        self.train_blocks = [b for b in blocks if not b.heldout]
        self.held_blocks = [b for b in blocks if b.heldout]
        self.train_idx = sorted({b.rec for b in self.train_blocks})
        self.held_idx = sorted({b.rec for b in self.held_blocks})
        self.all_idx = list(range(len(recs)))

    def model_of(self, causes: Sequence[Cause]) -> Model | None:
        ov: dict[str, Any] = {}
        for c in causes:
            ov.update(c.spec.model_overrides(self.model, c.params))
        try:
            return self.model.with_overrides(ov) if ov else self.model
        except ValueError:
            return None

    def _measurement_terms(self, causes: Sequence[Cause], i: int) -> np.ndarray | float:
        out: np.ndarray | float = 0.0
        for c in causes:
            if c.spec.measurement is not None:
                out = out + c.spec.measurement(self.model, self.recs[i].theta, c.params)
        return out

    def residuals_many(self, sets: Sequence[Sequence[Cause]], idx: Sequence[int]) -> list[dict[int, np.ndarray | None]]:
        """Measured minus predicted DTE for each set of causes, simulated in one batch."""
        sims = self.ev.simulate_many([self.model_of(s) for s in sets], idx)
        out = []
        for s, sim in zip(sets, sims):
            res: dict[int, np.ndarray | None] = {}
            for i in idx:
                if sim[i] is None:
                    res[i] = None
                else:
                    pred = sim[i] + self._measurement_terms(s, i)
                    res[i] = self.recs[i].y - (pred - np.mean(pred))
            out.append(res)
        return out

    def residuals(self, causes: Sequence[Cause], idx: Sequence[int]) -> dict[int, np.ndarray | None]:
        return self.residuals_many([causes], idx)[0]

    def score(self, causes: Sequence[Cause], heldout: bool) -> Fitness:
        blocks = self.held_blocks if heldout else self.train_blocks
        return fitness(self.residuals(causes, self.held_idx if heldout else self.train_idx), blocks)


def whitened_vector(res: dict[int, np.ndarray | None], blocks: Sequence[Block]) -> np.ndarray | None:
    """The whitened residual spectra of ``blocks`` as one real vector (None if a record failed)."""
    parts = []
    for b in blocks:
        r = res.get(b.rec)
        if r is None:
            return None
        z = b.whitened(r)
        parts += [z.real, z.imag]
    return math.sqrt(2.0) * np.concatenate(parts)


@dataclass
class _Slot:
    cause: int
    names: tuple[str, ...]   # one parameter, or the harmonic pair (amplitude, phase) in quadrature
    lo: float
    hi: float
    step: float


def _slots(causes: Sequence[Cause]) -> list[_Slot]:
    slots = []
    for ci, c in enumerate(causes):
        names = c.spec.fitted_names(c.params)
        if c.spec.harmonic and all(n in c.params for n in c.spec.harmonic):
            a_name, ph_name = c.spec.harmonic
            names = [n for n in names if n not in c.spec.harmonic]
            hi = c.spec.parameter(a_name).high
            step = max(0.05 * abs(float(c.params[a_name])), 1e-9)
            slots += [_Slot(ci, (a_name, ph_name, "c"), -hi, hi, step), _Slot(ci, (a_name, ph_name, "s"), -hi, hi, step)]
        for n in names:
            p = c.spec.parameter(n)
            v = float(c.params[n])
            step = p.step * max(abs(v), 1e-12) if p.relative_step else p.step
            slots.append(_Slot(ci, (n,), p.low, p.high, step))
    return slots


def _pack(causes: Sequence[Cause], slots: Sequence[_Slot]) -> np.ndarray:
    x = []
    for s in slots:
        p = causes[s.cause].params
        if len(s.names) == 3:
            a, ph = float(p[s.names[0]]), float(p.get(s.names[1], 0.0))
            x.append(a * math.cos(ph) if s.names[2] == "c" else a * math.sin(ph))
        else:
            x.append(float(p[s.names[0]]))
    return np.array(x)


def _unpack(causes: Sequence[Cause], slots: Sequence[_Slot], x: np.ndarray) -> list[Cause]:
    out = [c.copy() for c in causes]
    quad: dict[tuple[int, str, str], list[float]] = {}
    for s, v in zip(slots, x):
        if len(s.names) == 3:
            quad.setdefault((s.cause, s.names[0], s.names[1]), [0.0, 0.0])[0 if s.names[2] == "c" else 1] = float(v)
        else:
            out[s.cause].params[s.names[0]] = float(v)
    for (ci, a_name, ph_name), (c, sn) in quad.items():
        out[ci].params[a_name] = math.hypot(c, sn)
        out[ci].params[ph_name] = math.atan2(sn, c)
    return out


def levenberg_marquardt(problem: Problem, fixed: Sequence[Cause], free: Sequence[Cause], idx: Sequence[int],
                        blocks: Sequence[Block], max_iter: int = 6,
                        coarse_idx: Sequence[int] | None = None) -> tuple[list[Cause], float, dict[str, float]]:
    """Fit the continuous parameters of ``free`` (with ``fixed`` causes held) on ``blocks``.

    With ``coarse_idx`` the iterations run on those records first and one more on all of ``idx``
    (the simulations of a fit scale with its records). Returns the fitted causes, their chi2 and
    1-sigma uncertainties ("cause.param")."""
    slots = _slots(free)
    x = _pack(free, slots)
    if not slots:
        r = whitened_vector(problem.residuals(list(fixed) + list(free), idx), blocks)
        return list(free), (math.inf if r is None else float(r @ r)), {}
    bounds = (np.array([s.lo for s in slots]), np.array([s.hi for s in slots]))
    steps = np.array([s.step for s in slots])

    def vectors_on(ids: Sequence[int]):
        bl = [b for b in blocks if b.rec in set(ids)]

        def vectors(xs: Sequence[np.ndarray]) -> list[np.ndarray | None]:
            sets = [list(fixed) + _unpack(free, slots, xv) for xv in xs]
            return [whitened_vector(r, bl) for r in problem.residuals_many(sets, ids)]
        return vectors

    if coarse_idx is not None and len(coarse_idx) < len(idx):
        x, _, _, _ = _iterate(vectors_on(coarse_idx), x, bounds, steps, max_iter)
        max_iter = 1
    x, chi, J, r0 = _iterate(vectors_on(idx), x, bounds, steps, max_iter)
    n = 0 if r0 is None else r0.size
    return _unpack(free, slots, x), chi, _uncertainty(free, slots, x, J, chi, n)


def _iterate(vectors: Any, x: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], steps: np.ndarray,
             max_iter: int) -> tuple[np.ndarray, float, np.ndarray | None, np.ndarray | None]:
    """Levenberg–Marquardt iterations; every Jacobian's columns are simulated in one batch. Stops
    when an iteration gains less than max(2, 1e-3 chi2): below that the gain is noise."""
    lo, hi = bounds
    r0 = vectors([x])[0]
    if r0 is None:
        return x, math.inf, None, None
    chi = float(r0 @ r0)
    lam, J = 1e-3, None
    for _ in range(max_iter):
        h = np.where(x + steps > hi, -steps, steps)
        cols = vectors([x + h[j] * np.eye(x.size)[j] for j in range(x.size)])
        if any(c is None for c in cols):
            break
        J = np.column_stack([(c - r0) / h[j] for j, c in enumerate(cols)])
        A, g = J.T @ J, J.T @ r0
        gained = 0.0
        for _ in range(3):
            dx = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-30), g)
            xn = np.clip(x + dx, lo, hi)
            rn = vectors([xn])[0]
            if rn is not None and float(rn @ rn) < chi:
                gained = chi - float(rn @ rn)
                x, r0, chi, lam = xn, rn, float(rn @ rn), lam / 10
                break
            lam *= 10
        if gained < max(2.0, 1e-3 * chi):
            break
    return x, chi, J, r0


def _uncertainty(free: Sequence[Cause], slots: Sequence[_Slot], x: np.ndarray, J: np.ndarray | None,
                 chi: float, n: int) -> dict[str, float]:
    """1-sigma from the Gauss–Newton covariance (scaled by the reduced chi2 when above 1); the
    quadrature pair becomes amplitude and phase. Infinite where the data do not determine it."""
    if J is None:
        return {}
    scale = max(1.0, chi / max(1, n - x.size))
    try:
        cov = np.linalg.pinv(J.T @ J) * scale
    except np.linalg.LinAlgError:
        return {}
    out: dict[str, float] = {}
    done = set()
    for j, s in enumerate(slots):
        key = f"{free[s.cause].name}.{s.names[0]}"
        if len(s.names) == 3:
            if (s.cause, s.names[0]) in done:
                continue
            done.add((s.cause, s.names[0]))
            c, sn = x[j], x[j + 1]
            a = math.hypot(c, sn) or 1e-300
            g_a = np.array([c / a, sn / a])
            g_p = np.array([-sn / a ** 2, c / a ** 2])
            C = cov[j:j + 2, j:j + 2]
            out[key] = math.sqrt(max(float(g_a @ C @ g_a), 0.0))
            out[f"{free[s.cause].name}.{s.names[1]}"] = math.sqrt(max(float(g_p @ C @ g_p), 0.0))
        else:
            out[key] = math.sqrt(max(float(cov[j, j]), 0.0))
    return out
