"""Fitting causes to the data: predictions of a set of causes (the model's dynamics plus
measurement-side terms), their whitened residual vector, and a Levenberg–Marquardt fit whose
sensitivities come from finite differences once (one parallel batch), are updated by Broyden from
every trial and kept for the next fit; parameters that enter the prediction linearly (an encoder's
angle error) are solved by linear least squares at every step (variable projection)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np

from ..model import Model
from .compare import NONPERIODIC_LEVEL, NONPERIODIC_SHARE, Block, _model_key, Evaluator, Fitness, Record, fitness, make_blocks, nonperiodicity
from ..signal.angle import pair_revolutions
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
    #: the Bonferroni count (dimensionless) it was named at (rule.bonferroni_counts): kept by it
    family_count: float | None = None
    #: for a cause whose phase is a nuisance of each record: per record, how many harmonics in that
    #: phase its response is resolved to (Problem.phase_harmonics; None: not chosen yet at these
    #: parameters)
    phase_harmonics: dict[int, int] | None = None
    #: per record, the amplitude they were chosen at and the largest whitened power of each harmonic
    #: 1 .. h + 1 there (Problem.phase_harmonics), from which they are chosen again at another
    #: amplitude (harmonic j grows as amplitude^j)
    phase_powers: dict[int, tuple[float, list[float]]] | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    def copy(self, params: dict[str, Any] | None = None) -> "Cause":
        return Cause(self.spec, dict(self.params if params is None else params), dict(self.uncertainty),
                     self.heldout_gain, self.fit_gain, list(self.not_identifiable), self.family_count,
                     None if self.phase_harmonics is None else dict(self.phase_harmonics),
                     None if self.phase_powers is None else dict(self.phase_powers))


class Problem:
    """The records, their blocks, the nominal model and the evaluator of one diagnosis."""

    def __init__(self, model: Model, recs: Sequence[Record], blocks: Sequence[Block], ev: Evaluator):
        self.model, self.recs, self.blocks, self.ev = model, list(recs), list(blocks), ev
        self.train_blocks = [b for b in blocks if not b.heldout]
        self.held_blocks = [b for b in blocks if b.heldout]
        self.train_idx = sorted({b.rec for b in self.train_blocks})
        self.held_idx = sorted({b.rec for b in self.held_blocks})
        self.all_idx = list(range(len(recs)))
        #: sensitivities left by fits, per (cause, its discrete parameters, slot, record): time
        #: series d(residual)/d(parameter), reused by the next joint refit
        self.memory: dict[tuple, np.ndarray] = {}
        #: records compared only statistically (their response is not periodic), record -> why:
        #: {"nonperiodicity": measured (compare.nonperiodicity) or None, "nominal_aperiodic": bool}
        self.statistical: dict[int, dict[str, Any]] = {}
        self.periodicity_tested = False   #: find_aperiodic has run (its warnings are said once)
        #: the encoders' white rounding floor, rad^2 per sample (noise.quantisation_floor; 0: none)
        self.quantisation = 0.0
        #: phase_harmonics already chosen (counts and powers), by the models of the causes at two phases
        self.harmonics_memory: dict[tuple, tuple[dict[int, int], dict[int, tuple[float, list[float]]]]] = {}

    def find_aperiodic(self, warn: Callable[[str], None]) -> bool:
        """Records whose response is not periodic are taken out of every sample-wise comparison
        (chi2, held-out gains, acceptance, level and whiteness) and compared by their spectra
        (compare.spectral_check, in the verdict). Decided from the data and the nominal simulation,
        before any candidate is seen, so that every candidate is scored on the same records: a
        record is statistical when the measurement itself does not repeat from one revolution to
        the next (compare.nonperiodicity: its revolution difference above the noise over at least
        NONPERIODIC_SHARE of the band, which no periodic explanation can remove) or, where the
        record is too short to tell, when the nominal simulation there is not periodic. A nominal
        response that is aperiodic where the measurement repeats stays sample-wise (the nominal
        model is then wrong there: evidence, said in a warning). Called again once the floor is
        estimated without the records taken out (a floor raised by them hides others), it adds
        only new ones. Returns whether any record was added."""
        taken: dict[int, dict[str, Any]] = {}
        first, self.periodicity_tested = not self.periodicity_tested, True
        for i, r in enumerate(self.recs):
            if i in self.statistical:
                continue
            info = self.ev.info(self.model, i) or {}
            nominal_aperiodic = bool(info.get("aperiodic", False))
            measured = nonperiodicity(r, pair_revolutions(tuple(int(z) for z in self.model["gear.teeth"])))
            if (measured is not None and measured >= NONPERIODIC_SHARE) or (measured is None and nominal_aperiodic):
                taken[i] = {"nonperiodicity": measured, "nominal_aperiodic": nominal_aperiodic}
            elif nominal_aperiodic and first:
                warn(f"{r.file}: the nominal model's response is not periodic there (the state does not repeat over "
                     f"the record) while the measurement repeats every revolution: compared sample by sample, the "
                     f"nominal model is wrong there")
        if not taken:
            return False
        if len(taken) + len(self.statistical) == len(self.recs):
            warn("no record left that repeats every revolution: " + ", ".join(self.recs[i].file for i in taken)
                 + " compared sample by sample nevertheless (a response that is not periodic cannot match sample by "
                 "sample: no verdict on them can be complete)")
            return False
        for i, why in taken.items():
            r = self.recs[i]
            self.ev.aperiodic.add(i)
            measured = why["nonperiodicity"]
            reason = (f"the record does not repeat from one revolution to the next (its revolution difference is "
                      f"above {NONPERIODIC_LEVEL:g} x the noise floor, in the lower quartile of 16-bin stretches, over "
                      f"{100 * measured:.0f} % of the band, where a periodic record's is at the floor)"
                      if measured is not None else "the nominal simulation there is not periodic and the record is too "
                      "short to test its own periodicity")
            warn(f"{r.file}: compared only statistically (band powers of its spectrum), not sample by sample: {reason}; "
                 f"a response that is not periodic (chaotic) depends on the transient's details and cannot be matched "
                 f"sample by sample; it is left out of the chi2, the held-out gains and the acceptance")
        self.statistical.update(taken)
        self.set_blocks([b for b in self.blocks if b.rec not in self.statistical])
        if not self.train_blocks or not self.held_blocks:   # the split is made again on the records left
            self.set_blocks(make_blocks(self.recs, warn, [i for i in range(len(self.recs)) if i not in self.statistical]))
        return True

    def set_blocks(self, blocks: Sequence[Block]) -> None:
        """The sample-wise blocks (training and held-out), and the records they hold."""
        self.blocks = list(blocks)
        self.train_blocks = [b for b in self.blocks if not b.heldout]
        self.held_blocks = [b for b in self.blocks if b.heldout]
        self.train_idx = sorted({b.rec for b in self.train_blocks})
        self.held_idx = sorted({b.rec for b in self.held_blocks})

    def model_of(self, causes: Sequence[Cause]) -> Model | None:
        ov: dict[str, Any] = {}
        for c in causes:  # in canonical form: one model (and one cached response) however it is written
            params = c.spec.canonical(self.model, c.params) if c.spec.canonical else c.params
            ov.update(c.spec.model_overrides(self.model, params))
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

    def phase_harmonics(self, causes: Sequence[Cause], k: int) -> tuple[dict[int, int], dict[int, tuple[float, list[float]]]]:
        """Per record, how many harmonics h in its phase phi the response to cause ``k`` (a cause
        whose phase is a nuisance of each record) is resolved to (:func:`harmonics_needed` of the
        largest whitened power of each harmonic over the record's bins), and those powers with the
        amplitude they were read at. Read from the simulations alone, at 2h + 3 phases (harmonic
        h + 1 then aliases only with h + 2 and above, which a series that shrinks makes smaller):
        no data enter it."""
        c = causes[k]
        key = tuple(_model_key(m) if m is not None else None for m in (self.model_of(s) for s in _phases(causes, k, 2)))
        if key in self.harmonics_memory:   # copies: a cause's counts are its own to choose again
            counts, powers_read = self.harmonics_memory[key]
            return dict(counts), dict(powers_read)
        blocks: dict[int, list[Block]] = {}
        for b in self.blocks:
            blocks.setdefault(b.rec, []).append(b)
        amplitude = float(c.params[c.spec.harmonic[0]])  # type: ignore[index]
        out: dict[int, int] = {}
        powers: dict[int, tuple[float, list[float]]] = {}
        pending, h = sorted(blocks), 1
        while pending:
            n = 2 * h + 3
            sims = self.ev.simulate_many([self.model_of(s) for s in _phases(causes, k, n)], pending)
            for i in list(pending):
                if any(x[i] is None for x in sims):
                    out[i] = h
                    pending.remove(i)
                    continue
                comps = _phase_components([x[i] for x in sims], h + 1)
                p = [max(float(np.max(np.abs(b.whitened(comps[2 * j - 1])) ** 2 + np.abs(b.whitened(comps[2 * j])) ** 2,
                                      initial=0.0)) for b in blocks[i]) for j in range(1, h + 2)]
                got = harmonics_needed(p)
                if got is not None:
                    out[i], powers[i] = got, (amplitude, p)
                    pending.remove(i)
            h += 1
        self.harmonics_memory[key] = (out, powers)
        return out, powers

    def _harmonics_of(self, causes: Sequence[Cause], k: int, idx: Sequence[int]) -> dict[int, int]:
        """Cause k's phase_harmonics, chosen (and kept on it) where not chosen yet for ``idx``."""
        c, compared = causes[k], {b.rec for b in self.blocks}
        if c.phase_harmonics is None or any(i not in c.phase_harmonics for i in idx if i in compared):
            c.phase_harmonics, c.phase_powers = self.phase_harmonics(causes, k)
        return c.phase_harmonics

    def _phase_groups(self, causes: Sequence[Cause], k: int, idx: Sequence[int]) -> dict[int, list[int]]:
        """The records of ``idx`` by the number of harmonics cause k's response is resolved to there
        (a record without blocks: one)."""
        hs = self._harmonics_of(causes, k, idx)
        groups: dict[int, list[int]] = {}
        for i in idx:
            groups.setdefault(hs.get(i, 1), []).append(i)
        return groups

    def residuals_many(self, sets: Sequence[Sequence[Cause]], idx: Sequence[int]) -> list[dict[int, np.ndarray | None]]:
        """Measured minus predicted DTE for each set of causes, simulated in one batch. A cause
        whose phase is a nuisance of each record (EffectSpec.phase_per_record) is profiled out per
        record (:meth:`record_phase`), its response resolved there to the record's phase_harmonics
        (chosen at its parameters where not chosen yet): the records are simulated in groups of the
        same count, each at that count's phases."""
        jobs: dict[tuple[int, ...], list[Model | None]] = {}
        plan = []
        for s in sets:
            k = next((j for j, c in enumerate(s) if _per_record(c)), None)
            groups = {0: list(idx)} if k is None else self._phase_groups(s, k, idx)
            entry = []
            for h, ids in groups.items():
                models = jobs.setdefault(tuple(ids), [])
                entry.append((h, ids, len(models)))
                models += [self.model_of(s)] if k is None else [self.model_of(x) for x in _phases(s, k, 2 * h + 1)]
            plan.append((k, entry))
        sims = {ids: self.ev.simulate_many(models, list(ids)) for ids, models in jobs.items()}
        out = []
        for s, (k, entry) in zip(sets, plan):
            res: dict[int, np.ndarray | None] = {}
            for h, ids, at in entry:
                got = sims[tuple(ids)]
                n = 1 if k is None else 2 * h + 1
                for i in ids:
                    if any(got[at + j][i] is None for j in range(n)):
                        res[i] = None
                        continue
                    if k is None:
                        pred = got[at][i] + self._measurement_terms(s, i)
                    else:
                        mean, *parts = _phase_components([got[at + j][i] for j in range(n)], h)
                        pred = mean + self._measurement_terms(s, i)
                        coef = self.record_phase(i, self.recs[i].y - (pred - np.mean(pred)), parts)
                        pred = pred + sum(c * d for c, d in zip(coef, parts))
                    res[i] = self.recs[i].y - (pred - np.mean(pred))
            out.append({i: res[i] for i in idx})
        return out

    def record_phase(self, i: int, r: np.ndarray, parts: Sequence[np.ndarray]) -> list[float]:
        """The coefficients minimising the whitened residual r - sum(c_j parts_j) over record i's
        blocks: the nuisance phase (and share) of a cause not locked to the rotation on that record,
        (a cos phi, a sin phi) and those of its higher harmonics (Cause.phase_harmonics)."""
        blocks = [b for b in self.blocks if b.rec == i]
        if not blocks:
            return [1.0] + [0.0] * (len(parts) - 1)
        D = np.column_stack([np.concatenate([np.concatenate([z.real, z.imag]) for z in (b.whitened(x) for b in blocks)])
                             for x in parts])
        y = np.concatenate([np.concatenate([z.real, z.imag]) for z in (b.whitened(r) for b in blocks)])
        coef, *_ = np.linalg.lstsq(D, y, rcond=None)
        return [float(c) for c in coef]

    def record_shares(self, causes: Sequence[Cause], idx: Sequence[int]) -> dict[int, float]:
        """Per record, |a + i b| of the cause whose phase is profiled per record (1: the cause's own
        amplitude fits there), {} when there is none."""
        k = next((j for j, c in enumerate(causes) if _per_record(c)), None)
        if k is None:
            return {}
        out = {}
        for h, ids in self._phase_groups(causes, k, idx).items():
            sims = self.ev.simulate_many([self.model_of(s) for s in _phases(causes, k, 2 * h + 1)], ids)
            for i in ids:
                if any(x[i] is None for x in sims):
                    continue
                mean, *parts = _phase_components([x[i] for x in sims], h)
                pred = mean + self._measurement_terms(causes, i)
                coef = self.record_phase(i, self.recs[i].y - (pred - np.mean(pred)), parts)
                out[i] = math.hypot(coef[0], coef[1])
        return out

    def residuals(self, causes: Sequence[Cause], idx: Sequence[int]) -> dict[int, np.ndarray | None]:
        return self.residuals_many([causes], idx)[0]

    def score(self, causes: Sequence[Cause], heldout: bool) -> Fitness:
        blocks = self.held_blocks if heldout else self.train_blocks
        return fitness(self.residuals(causes, self.held_idx if heldout else self.train_idx), blocks)


def _phases(causes: Sequence[Cause], k: int, n: int) -> list[list[Cause]]:
    """The causes with cause k at ``n`` equally spaced phases (n = 2h + 1 resolve the response's
    mean and its first h harmonics in that phase: harmonic j holds the cause's sidebands of order j,
    which turn j times as fast as the phase)."""
    c = causes[k]
    ph = c.spec.harmonic[1]  # type: ignore[index]
    return [[x if j != k else c.copy({**c.params, ph: 2.0 * math.pi * m / n}) for j, x in enumerate(causes)]
            for m in range(n)]


def _phase_components(values: Sequence[np.ndarray], harmonics: int) -> list[np.ndarray]:
    """[m, c1, s1, ..., ch, sh] of the response m + sum_j (cj cos j phi + sj sin j phi), j up to
    ``harmonics``, from its values at len(values) >= 2 harmonics + 1 equally spaced phases (a
    discrete Fourier series in the phase)."""
    n = len(values)
    phi = 2.0 * math.pi * np.arange(n) / n
    out = [sum(values) / n]
    for h in range(1, harmonics + 1):
        out.append(sum(v * math.cos(h * p) for v, p in zip(values, phi)) * 2.0 / n)
        out.append(sum(v * math.sin(h * p) for v, p in zip(values, phi)) * 2.0 / n)
    return out


def harmonics_needed(powers: Sequence[float]) -> int | None:
    """How many harmonics in its phase a response is resolved to, from the largest whitened power of
    each harmonic 1, 2, ... over a record's bins (dimensionless: 1 is the noise): the least h for
    which harmonic h + 1 is below the noise (a line left there is not told from noise by the
    whiteness tests, whose limit for one bin is the Bonferroni tail over all bins) or no smaller than
    harmonic h (the series does not shrink: the response is not smooth in the phase, and more terms
    would only fit the record's noise). None when ``powers`` does not reach that far."""
    for h in range(1, len(powers)):
        if powers[h] <= 1.0 or powers[h] >= powers[h - 1]:
            return h
    return None


def rechoose_harmonics(c: Cause) -> None:
    """Cause c's phase_harmonics chosen again at its present amplitude from the powers read at
    another (harmonic j's power scales as the amplitude ratio^2j: the j-th order sideband); left
    to be simulated again where the powers read do not reach the count now needed."""
    if c.phase_powers is None or c.spec.harmonic is None:
        c.phase_harmonics = None
        return
    a = float(c.params[c.spec.harmonic[0]])
    out = dict(c.phase_harmonics or {})   # a record whose simulations failed keeps its count
    for i, (a0, p) in c.phase_powers.items():
        r = (a / a0) ** 2 if a0 > 0 else math.inf
        got = harmonics_needed([x * r ** j for j, x in enumerate(p, 1)])
        if got is None:
            c.phase_harmonics = c.phase_powers = None
            return
        out[i] = got
    c.phase_harmonics = out


def _per_record(c: Cause) -> bool:
    """Whether cause ``c``'s phase is a nuisance of each record (EffectSpec.phase_per_record)."""
    return c.spec.phase_per_record is not None and c.spec.phase_per_record in c.params and c.spec.harmonic is not None


def absorb_record_shares(problem: "Problem", causes: Sequence[Cause]) -> None:
    """The amplitude of a cause whose phase is profiled per record set to the median over the
    training records of what their profiles give (its phase reported 0: it has none of its own)."""
    shares = problem.record_shares(causes, problem.train_idx)
    for c in causes:
        if _per_record(c) and shares:
            a_name, ph = c.spec.harmonic  # type: ignore[misc]
            c.params[a_name] = float(c.params[a_name]) * float(np.median(list(shares.values())))
            c.params[ph] = 0.0
            rechoose_harmonics(c)
            return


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
    #: exactly linear in the prediction (a measurement-side harmonic in quadrature): solved by linear
    #: least squares at every evaluation (variable projection), never simulated
    linear: bool = False
    #: the largest move of one iteration (a trust region: far steps of a nonlinear parameter, a
    #: window's width or position, land in another valley)
    cap: float = math.inf


def _in_space(c: Cause) -> bool:
    return c.spec.fit_space is not None and all(p.name in c.params for p in c.spec.fit_space.parameters)


def _to_space(model: Model, c: Cause) -> Cause:
    """The cause with its fit coordinates added to its parameters (EffectSpec.fit_space)."""
    if c.spec.fit_space is None:
        return c
    return c.copy({**c.params, **c.spec.fit_space.to_fit(model, c.params)})


def _parameter(c: Cause, name: str) -> Any:
    if _in_space(c):
        for p in c.spec.fit_space.parameters:  # type: ignore[union-attr]
            if p.name == name:
                return p
    return c.spec.parameter(name)


def _slots(causes: Sequence[Cause], only: Sequence[str] | None = None) -> list[_Slot]:
    slots = []
    for ci, c in enumerate(causes):
        names = c.spec.fitted_names(c.params)
        if _in_space(c):   # fitted in the spec's own coordinates (those replace the ones they map from)
            space = c.spec.fit_space
            names = [n for n in names if n not in space.replaces] + [p.name for p in space.parameters]  # type: ignore[union-attr]
        names = [n for n in names if only is None or n in only]
        if _per_record(c):   # its amplitude and phase are profiled per record, not fitted
            names = [n for n in names if n not in c.spec.harmonic]
        elif c.spec.harmonic and all(n in c.params for n in c.spec.harmonic) and (only is None or c.spec.harmonic[0] in only):
            a_name, ph_name = c.spec.harmonic
            names = [n for n in names if n not in c.spec.harmonic]
            hi = c.spec.parameter(a_name).high
            step = max(0.05 * abs(float(c.params[a_name])), 1e-9)
            lin = c.spec.measurement is not None
            slots += [_Slot(ci, (a_name, ph_name, q), -hi, hi, step, lin) for q in ("c", "s")]
        for n in names:
            p = _parameter(c, n)
            v = float(c.params[n])
            step = p.step * max(abs(v), 1e-12) if p.relative_step else p.step
            cap = max(0.5 * abs(v), step) if p.relative_step else 0.15 * (p.high - p.low)
            slots.append(_Slot(ci, (n,), p.low, p.high, step, cap=cap))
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


def _unpack(causes: Sequence[Cause], slots: Sequence[_Slot], x: np.ndarray, model: Model | None = None) -> list[Cause]:
    """Causes with the slots' values; with ``model``, fit coordinates mapped back to the spec's parameters."""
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
    if model is not None:
        for c in out:
            if _in_space(c):
                c.params = c.spec.fit_space.from_fit(model, c.params)  # type: ignore[union-attr]
    return out


Residuals = dict[int, np.ndarray]   # per record, time domain (rad)


def _whiten(res: Residuals, blocks: Sequence[Block]) -> np.ndarray:
    """Whitened vector of per-record time series, or of (samples x k) columns (k columns)."""
    parts = []
    for b in blocks:
        r = res[b.rec]
        if r.ndim == 1:
            z = b.whitened(r)
            parts += [z.real, z.imag]
        else:
            z = np.column_stack([b.whitened(r[:, j]) for j in range(r.shape[1])])
            parts += [z.real, z.imag]
    if not parts:
        return np.zeros(0)
    return math.sqrt(2.0) * np.concatenate(parts, axis=0)


class _Fit:
    """One least-squares fit of ``free`` causes (``fixed`` held). Sensitivities are kept per record
    in the time domain (so that they survive a reweighting of the blocks and serve the next fit):
    finite differences, then Broyden updates from every trial; the exactly linear slots are
    projected out (variable projection) and cost no simulation."""

    def __init__(self, problem: Problem, fixed: Sequence[Cause], free: Sequence[Cause], blocks: Sequence[Block],
                 only: Sequence[str] | None = None):
        self.p, self.fixed, self.all_blocks = problem, list(fixed), list(blocks)
        self.free = [_to_space(problem.model, c) for c in free]
        self.slots = _slots(self.free, only)
        self.nl = [j for j, s in enumerate(self.slots) if not s.linear]
        self.lin = [j for j, s in enumerate(self.slots) if s.linear]
        self.x = _pack(self.free, self.slots)
        self.lo = np.array([s.lo for s in self.slots])
        self.hi = np.array([s.hi for s in self.slots])
        self.steps = np.array([s.step for s in self.slots])
        self.caps = np.array([s.cap for s in self.slots])
        self.x[self.lin] = 0.0        # the linear slots are solved, not iterated
        self.Jt: dict[int, np.ndarray] = {}    # record -> (samples x nonlinear slots) d(residual)/dx
        self.fresh = True             # Jt from finite differences at the current x (not updated, not reused)
        self.untested = False         # Jt (partly) from an earlier fit, no trial made with it yet
        self._basis: dict[int, np.ndarray] = {}
        self.gave_up = False          # stopped: it could not reach its give_up chi2 (iterate)

    # -- evaluation ------------------------------------------------------------------------------
    def residuals(self, xs: Sequence[np.ndarray], ids: Sequence[int]) -> list[Residuals | None]:
        sets = [self.fixed + _unpack(self.free, self.slots, xv, self.p.model) for xv in xs]
        out = []
        for res in self.p.residuals_many(sets, ids):
            out.append(None if any(res[i] is None for i in ids) else res)  # type: ignore[misc]
        return out

    def basis(self, i: int) -> np.ndarray:
        """d(residual)/d(linear slots) on record i: minus the centred unit harmonics."""
        if i not in self._basis:
            cols = []
            for j in self.lin:
                s = self.slots[j]
                c = self.free[s.cause]
                unit = {**c.params, s.names[0]: 1.0, s.names[1]: 0.0 if s.names[2] == "c" else 0.5 * math.pi}
                term = np.asarray(c.spec.measurement(self.p.model, self.p.recs[i].theta, unit), float)
                cols.append(-(term - term.mean()))
            self._basis[i] = np.column_stack(cols) if cols else np.zeros((self.p.recs[i].y.size, 0))
        return self._basis[i]

    def projector(self, blocks: Sequence[Block]) -> np.ndarray | None:
        if not self.lin:
            return None
        B = _whiten({b.rec: self.basis(b.rec) for b in blocks}, blocks)
        u, sv, _ = np.linalg.svd(B, full_matrices=False)
        return u[:, sv > 1e-10 * max(float(sv.max(initial=0.0)), 1e-300)]

    @staticmethod
    def project(Q: np.ndarray | None, v: np.ndarray) -> np.ndarray:
        return v if Q is None else v - Q @ (Q.T @ v)

    # -- sensitivities ---------------------------------------------------------------------------
    def memory_key(self, j: int, i: int) -> tuple:
        s = self.slots[j]
        c = self.free[s.cause]
        discrete = tuple(sorted((k, repr(v)) for k, v in c.params.items() if k not in c.spec.fitted_names(c.params)
                                and not (c.spec.harmonic and k in c.spec.harmonic)))
        return (c.name, discrete, s.names, i)

    def sensitivities(self, res0: Residuals, ids: Sequence[int], reuse: bool) -> bool:
        """Fill Jt for ``ids`` (from the problem's memory when ``reuse``, else finite differences)."""
        missing = [i for i in ids if i not in self.Jt]
        if reuse:
            for i in list(missing):
                keys = [self.memory_key(j, i) for j in self.nl]
                if all(k in self.p.memory for k in keys):
                    self.Jt[i] = np.column_stack([self.p.memory[k] for k in keys])
                    missing.remove(i)
                    self.fresh, self.untested = False, True
        if not missing or not self.nl:
            return True
        h = np.where(self.x + self.steps > self.hi, -self.steps, self.steps)
        xs = []
        for j in self.nl:
            xj = self.x.copy()
            xj[j] += h[j]
            xs.append(xj)
        cols = self.residuals(xs, missing)
        if any(c is None for c in cols):
            return False
        for i in missing:
            self.Jt[i] = np.column_stack([(c[i] - res0[i]) / h[j] for c, j in zip(cols, self.nl)])  # type: ignore[index]
        return True

    def refresh(self, res0: Residuals, ids: Sequence[int]) -> bool:
        self.Jt = {}
        self.fresh = True
        return self.sensitivities(res0, ids, reuse=False)

    def broyden(self, res0: Residuals, res1: Residuals, dx: np.ndarray, ids: Sequence[int]) -> None:
        """Rank-one update of every record's sensitivities from one trial (steps scaled by the FD steps)."""
        d = dx[self.nl]
        w = d / self.steps[self.nl] ** 2
        den = float(d @ w)
        if den <= 0:
            return
        for i in ids:
            self.Jt[i] = self.Jt[i] + np.outer(res1[i] - res0[i] - self.Jt[i] @ d, w) / den
        self.fresh = False

    def remember(self, ids: Sequence[int]) -> None:
        for i in ids:
            for k, j in enumerate(self.nl):
                self.p.memory[self.memory_key(j, i)] = self.Jt[i][:, k]

    # -- iterations ------------------------------------------------------------------------------
    def iterate(self, ids: Sequence[int], max_iter: int, reuse: bool,
                give_up: float | None = None) -> tuple[float, Residuals | None]:
        """Levenberg–Marquardt on the records ``ids``. Stops when the whitened chi2 a step gains (or
        is predicted to gain) is below its uncertainty, max(1, chi2/dof): the parameters then move
        by less than their 1-sigma. With ``give_up`` (a chi2 on these records) it also stops, and
        sets ``gave_up``, when the chi2 it would reach in the iterations left, gaining each as much
        as the last one did, stays above it (a start in another valley crawling down a slope), or
        when it ends above it."""
        blocks = [b for b in self.all_blocks if b.rec in set(ids)]
        Q = self.projector(blocks)
        res0 = self.residuals([self.x], ids)[0]
        if res0 is None:
            return math.inf, None
        f0 = self.project(Q, _whiten(res0, blocks))
        chi = float(f0 @ f0)
        if not self.nl or not self.sensitivities(res0, ids, reuse):
            return chi, res0
        lam = 1e-3
        for it in range(max_iter):
            tol = max(1.0, chi / max(1, f0.size))
            accepted = False
            for _attempt in range(4):
                J = self.project(Q, _whiten({i: self.Jt[i] for i in ids}, blocks))
                A, g = J.T @ J, J.T @ f0
                dx = np.zeros_like(self.x)
                try:
                    dx[self.nl] = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-30), g)
                except np.linalg.LinAlgError:
                    break
                dx *= min(1.0, float(np.min(self.caps / np.maximum(np.abs(dx), 1e-300))))
                xn = np.clip(self.x + dx, self.lo, self.hi)
                dx = xn - self.x
                lin = f0 + J @ dx[self.nl]
                if chi - float(lin @ lin) < tol and not self.untested:
                    break   # converged: no step would gain beyond the uncertainty
                res1 = self.residuals([xn], ids)[0]
                self.untested = False
                f1 = None if res1 is None else self.project(Q, _whiten(res1, blocks))
                if f1 is not None:
                    self.broyden(res0, res1, dx, ids)  # type: ignore[arg-type]
                if f1 is not None and float(f1 @ f1) < chi:
                    gained = chi - float(f1 @ f1)
                    self.x, res0, f0, chi, lam = xn, res1, f1, float(f1 @ f1), lam / 10
                    accepted = True
                    break
                if not self.fresh and _attempt > 0:   # an updated or reused Jacobian misled twice:
                    if not self.refresh(res0, ids):      # finite differences again
                        break
                else:
                    lam *= 10
            if not accepted or gained < tol:
                break
            if give_up is not None and chi - (max_iter - 1 - it) * gained > give_up:
                break
        if give_up is not None and chi > give_up:
            self.gave_up = True
        return chi, res0

    def solve_linear(self, res0: Residuals, ids: Sequence[int]) -> None:
        """The linear slots at their least-squares values for the current nonlinear ones."""
        if not self.lin:
            return
        blocks = [b for b in self.all_blocks if b.rec in set(ids)]
        B = _whiten({b.rec: self.basis(b.rec) for b in blocks}, blocks)
        r = _whiten(res0, blocks)
        self.x[self.lin] = np.clip(np.linalg.lstsq(B, -r, rcond=None)[0], self.lo[self.lin], self.hi[self.lin])

    def jacobian(self, ids: Sequence[int]) -> np.ndarray:
        """The whitened Jacobian of every slot (slot order) on ``ids``."""
        blocks = [b for b in self.all_blocks if b.rec in set(ids)]
        J = np.zeros((0, len(self.slots)))
        cols = {}
        if self.nl:
            Jn = _whiten({i: self.Jt[i] for i in ids}, blocks)
            cols.update({j: Jn[:, k] for k, j in enumerate(self.nl)})
        if self.lin:
            Bl = _whiten({b.rec: self.basis(b.rec) for b in blocks}, blocks)
            cols.update({j: Bl[:, k] for k, j in enumerate(self.lin)})
        if cols:
            J = np.column_stack([cols[j] for j in range(len(self.slots))])
        return J


def uncertainty_of(c: Cause, unc: dict[str, float]) -> dict[str, float]:
    """``c``'s own 1-sigma uncertainties from a joint fit's ``unc`` (keys "effect.parameter")."""
    return {k.split(".", 1)[1]: v for k, v in unc.items() if k.startswith(c.name + ".")}


def levenberg_marquardt(problem: Problem, fixed: Sequence[Cause], free: Sequence[Cause], idx: Sequence[int],
                        blocks: Sequence[Block], max_iter: int = 8,
                        coarse_idx: Sequence[int] | None = None,
                        reuse: bool = False, only: Sequence[str] | None = None,
                        give_up: float | None = None
                        ) -> tuple[list[Cause], float, dict[str, float]]:
    """Fit the continuous parameters of ``free`` (with ``fixed`` causes held) on ``blocks``.

    With ``coarse_idx`` the iterations run on those records only and the others of ``idx`` are
    evaluated at the solution (the simulations of a fit scale with its records: half the records
    halve them); ``reuse`` starts from the sensitivities earlier
    fits left in ``problem.memory`` (a joint refit). Returns the fitted causes, their chi2 and
    1-sigma uncertainties ("cause.param"). ``only``: fit these parameters, hold the others.
    ``give_up``: a chi2 on the iterated records that the fit must be able to reach (_Fit.iterate),
    else it stops there and returns an infinite chi2 without evaluating the other records (a
    candidate's start that cannot get below the chi2 without it: it would fail the step's test)."""
    every = list(fixed) + list(free)
    for k, c in enumerate(every):   # the harmonics its response needs, chosen once at the start: every trial copies them
        if _per_record(c) and c.phase_harmonics is None:
            problem._harmonics_of(every, k, idx)
    f = _Fit(problem, fixed, free, blocks, only)
    if not f.slots:
        r = whitened_vector(problem.residuals(list(fixed) + list(free), idx), blocks)
        return list(free), (math.inf if r is None else float(r @ r)), {}
    fit_idx = list(coarse_idx) if coarse_idx is not None and 0 < len(coarse_idx) < len(idx) else list(idx)
    chi, res0 = f.iterate(fit_idx, max_iter, reuse, give_up)
    if res0 is None or f.gave_up:
        return _unpack(f.free, f.slots, f.x, problem.model) if res0 is not None else list(free), math.inf, {}
    f.solve_linear(res0, fit_idx)
    have_j = not f.nl or all(i in f.Jt for i in fit_idx)
    if f.nl and have_j:
        f.remember(fit_idx)
    # the other records are only evaluated at the solution (their responses serve the scores); the
    # covariance is the fitted records' scaled to all of idx (each record adds about as much)
    x = f.x
    causes = _unpack(f.free, f.slots, x, problem.model)
    full = whitened_vector(problem.residuals(list(fixed) + causes, idx), blocks)
    chi_all = math.inf if full is None else float(full @ full)
    n_fit = sum(2 * b.bins.size for b in blocks if b.rec in set(fit_idx))
    n_all = sum(2 * b.bins.size for b in blocks if b.rec in set(idx))
    J = f.jacobian(fit_idx) * math.sqrt(n_all / max(n_fit, 1)) if have_j else None
    slots = f.slots
    if J is not None and any(_in_space(c) for c in f.free):
        slots = _slots(causes, only)
        x, J = _pack(causes, slots), J @ _space_derivative(problem.model, causes, slots, f.free, f.slots)
    return causes, chi_all, _uncertainty(causes, slots, x, J, chi_all, n_all)


def _space_derivative(model: Model, causes: Sequence[Cause], slots: Sequence[_Slot], space_causes: Sequence[Cause],
                      space_slots: Sequence[_Slot]) -> np.ndarray:
    """d(fit coordinates)/d(spec parameters) by central differences of the (closed-form) map."""
    x = _pack(causes, slots)
    D = np.zeros((len(space_slots), len(slots)))
    for j, s in enumerate(slots):
        h = 1e-4 * max(abs(x[j]), s.step)
        cols = []
        for sign in (1.0, -1.0):
            xj = x.copy()
            xj[j] += sign * h
            moved = [_to_space(model, c) for c in _unpack(causes, slots, xj)]
            cols.append(_pack(moved, space_slots))
        D[:, j] = (cols[0] - cols[1]) / (2 * h)
    return D


def below_mesh_order(problem: Problem, blocks: Sequence[Block], fraction: float) -> list[Block]:
    """The blocks restricted to their lines below ``fraction`` of their record's mesh frequency."""
    z1 = int(problem.model["gear.teeth"][0])
    out = []
    for b in blocks:
        keep = b.freqs < fraction * z1 * problem.recs[b.rec].rpm / 60.0
        if keep.any():
            out.append(replace(b, freqs=b.freqs[keep], bins=b.bins[keep], weight=b.weight[keep],
                               nuisance=None if b.nuisance is None else b.nuisance[keep], _pinv=None))
    return out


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
