"""``diagnose``: compare, estimate the noise floor, then forward selection of causes.

Each step reads starting values from the current residual's signature (one spec per effect),
screens every candidate's starts on a few training records, fits the most promising candidates by
Levenberg–Marquardt on the training blocks, scores them on held-out blocks, and adds the one with
the largest held-out gain when that gain beats its uncertainty and the BIC; all chosen causes are
then refitted jointly. It stops when the residual is at the noise floor (level and whiteness) or
nothing adds held-out gain (docs/data-format.md, "What the diagnosis writes").
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy.stats import chi2 as chi2_law

from ..data.measurement import MeasurementSet, read_measurement
from ..model import Model, load_model
from ..simulate import SolverError
from . import calibrate
from .compare import (Evaluator, Fitness, align_zero, folded, fitness, make_blocks, measure_speeds, prepare, reweight,
                      strongest_line, whiteness)
from .fit import Cause, Problem, _per_record, absorb_record_shares, below_mesh_order, levenberg_marquardt, uncertainty_of, whitened_vector
from .registry import EffectSpec, choose_names, spec
from .responses import choose_responses, refit_after_restart
from .result import Diagnosis, StepRecord, params_text
from .signature import Signature
from ..signal.angle import pair_revolutions
from ..signal.noise import pooled_noise_floor, quantisation_variance

#: the one decision rule's error rate: the probability, on data that are the nominal model plus noise
#: drawn from the measured noise model, that a diagnosis names any cause or calls an explanation
#: not complete (familywise, Bonferroni over the candidates tried and the bins tested): see
#: docs/decision-rule.md
FAMILY_ALPHA = 0.01
#: the causes' response sets the speed and drift nuisance (and the speeds) where they leave at most
#: this RMS over the noise: beyond, a cause still missing would shape the columns
NUISANCE_LEVEL = 2.0
MAX_CAUSES = 3
SCREEN_RECORDS = 2         # starts are screened on this many training records
FIT_CANDIDATES = 3         # this many candidates are fitted fully per step
LOW_BAND_ORDERS = 6        # a low-band refit needs this many orders of the effect's shaft in its band (a window 3 mesh periods wide: 0.3 cycles across it, 6.1 of 61)
COARSE_MIN_RECORDS = 8     # fits iterate on every other training record from this many on
FIT_FRACTION = 0.3         # nor one (model-side) removing < 30 % of what the best candidate removes
#: once a step's best fit leaves a training chi2 below RACE_AT_NOISE x its degrees of freedom (what
#: remains is about the noise), a later candidate (not a calibration: a pair may need its fit) stops
#: when it cannot come below RACE_BEHIND x that chi2 (levenberg_marquardt's give_up): it could
#: neither win the step nor fit the data as well (indistinguishable: within 2 %)
RACE_AT_NOISE = 1.5
RACE_BEHIND = 2.0
NOMINAL_RESOLUTION = 0.01  # a calibration fitted closer than 1 % to its nominal is not a cause
UNDETERMINED_REL = 0.5     # a parameter of EffectSpec.determined with a larger relative 1-sigma: not named

Progress = Callable[[str, int, int], None]   # (stage, simulations done, simulations expected)


def threshold(extra_dof: int, tried: int) -> float:
    """The held-out chi2 a cause must remove to be named (and by which two explanations must differ
    to be told apart): the (1 - FAMILY_ALPHA / tried) quantile of chi2 with 1 + ``extra_dof``
    degrees of freedom. Under the null (the cause absent, Gaussian noise at the measured level),
    the held-out gain of parameters fitted on other data is at most a chi2(1) tail (linearised:
    gain = 2 x'g - x'Hx with g independent of x, sup over x of P(gain > T) = P(chi2_1 > T) / 2),
    and every parameter profiled on the held-out blocks themselves (a phase per record) adds its
    chi2(1); Bonferroni over the ``tried`` candidates fitted in the diagnosis so far."""
    return float(chi2_law.isf(FAMILY_ALPHA / max(tried, 1), 1 + extra_dof))


def white_limit() -> float:
    """-ln p below which what remains is noise: whiteness is the Bonferroni -ln p of its most
    significant bin off the shaft orders, group of bins and shaft order over every record (three
    tests)."""
    return -math.log(FAMILY_ALPHA / 3.0)


def _teeth(model: Model) -> tuple[int, int]:
    z1, z2 = (int(z) for z in model["gear.teeth"])
    return z1, z2


def _at_floor(white: float) -> bool:
    return white < white_limit()


class _Run:
    """One diagnosis in progress (keeps diagnose() short)."""

    def __init__(self, problem: Problem, specs: Sequence[EffectSpec], progress: Progress | None):
        self.p, self.specs, self.progress = problem, list(specs), progress
        self.steps: list[StepRecord] = []
        #: candidates fitted so far (the rule's Bonferroni count)
        self.tried = 0
        self.warnings: list[str] = []
        self.not_identifiable: dict[str, str] = {}
        self.indistinguishable: list[list[str]] = []
        #: a step's cause fitted with a partner on its line (by id) -> the causes before it, the
        #: partner among them (with_partner_on_its_line)
        self.separating: dict[str, str] = {}
        self.screen_subset: list[int] = []
        #: harmonic causes that fitted their line's frequency but not its form (belongs)
        self.cannot_belong: list[LineCheck] = []
        #: the remaining line as ("hz" | "order", value) hypotheses of the current step (remaining_lines)
        self.remaining: list[tuple[str, float]] = []
        #: per effect, its screened starts after the best, to be fitted too (EffectSpec.fit_starts)
        self.alternates: dict[str, list[Cause]] = {}
        #: residuals (every record) with the first k causes, as they stood when the (k+1)-th was
        #: sought: the report's stages, kept so that it simulates nothing again
        self.stage_residuals: dict[int, dict[int, np.ndarray | None]] = {}
        #: per harmonic effect, the (parameter, value) of its starts at the remaining line (line_starts)
        self.line_values: dict[str, list[tuple[str, float]]] = {}
        #: every screened start of the current step, (chi2 left, start), best first (screen)
        self.scored: list[tuple[float, Cause]] = []
        #: screened starts' effects on the screening records: start key -> (its linear value, residual change)
        self.effects: dict[tuple, tuple[float, dict[int, np.ndarray]]] = {}

    def stage(self, name: str) -> None:
        if self.progress:
            self.progress(name, self.p.ev.calls, 0)

    def signature(self, causes: Sequence[Cause]) -> Signature:
        res = self.p.residuals(causes, self.p.train_idx)
        lost = any((self.p.ev.info(self.p.model, i) or {}).get("contact_class") == "double_sided"
                   for i in self.p.all_idx)
        return Signature(self.p.model, [self.p.recs[i] for i in self.p.train_idx],
                         [res[i] for i in self.p.train_idx], lost)

    def screen(self, causes: list[Cause], sig: Signature) -> list[tuple[float, Cause]]:
        """Every candidate's best start by the chi2 a scaled copy of its start would leave, on the
        records the nominal misses most. A start's effect (its residual minus the base's) is kept
        and serves the later steps too (effects of small causes add): only new starts are simulated."""
        base_res = self.p.residuals(causes, self.p.train_idx)
        self.remaining = remaining_lines(self.p, base_res)
        if not self.screen_subset:
            self.screen_subset = calibrate.screen_records(self.p, base_res, SCREEN_RECORDS)   # one a load first
        subset = self.screen_subset
        blocks = [b for b in self.p.train_blocks if b.rec in subset]
        r0 = whitened_vector(base_res, blocks)
        self.screen_chi0 = float(r0 @ r0)
        scored = []
        taken = {_slot(self.p.model, c) for c in causes}   # (an encoder's error at another order: the terms add)
        named = {c.name for c in causes}
        for s in self.specs:
            if (s.name in named and s.measurement is None) or s.name in self.not_identifiable:
                continue
            if calibrate.worth_scanning(s, sig):   # a calibration scanned over its range, not linearised (calibrate.py)
                scanned = calibrate.scan_start(self.p, causes, s, subset, blocks) if s.starts(sig) else None
                scored += [scanned] if scanned else []
                continue
            own = [st for st in s.starts(sig) if _slot(self.p.model, Cause(s, s.normalise(st))) not in taken]
            starts = [_perturbed(Cause(s, s.normalise(st))) for st in own[:s.max_starts] + self.line_starts(s, own)]
            starts = [c for c in starts if _slot(self.p.model, c) not in taken]
            nominal = _calibration_nominal(s, own)
            found = self._score_starts(causes, subset, base_res, blocks, r0, starts, nominal)
            if nominal is not None and any(abs(alpha) >= CALIBRATION_NONLINEAR for _, _, alpha in found):
                # a 2 % step's best multiple this large: a change beyond its linear range, screened
                # again from starts of the change's own size
                extra = [Cause(s, s.normalise(st)) for st in _calibration_starts(s, own)]
                found += self._score_starts(causes, subset, base_res, blocks, r0, extra, nominal)
            scored += [(chi, c) for chi, c, _ in found]
        scored.sort(key=lambda t: t[0])
        self.scored = scored
        self.alternates = {s.name: self._alternates(s, [c for _, c in scored if c.name == s.name]) for s in self.specs}
        best: dict[str, tuple[float, Cause]] = {}
        for chi, c in scored:
            if c.name not in best or chi < best[c.name][0]:
                best[c.name] = (chi, c)
        return sorted(best.values(), key=lambda t: t[0])

    def _alternates(self, s: EffectSpec, starts: Sequence[Cause]) -> list[Cause]:
        """The screened starts fitted after the best (``starts``: the effect's, best first): the
        next ``fit_starts - 1``, and where one of those fitted may be refused by the effect's gate
        (EffectSpec.gated_start), the best that cannot be as well."""
        alts = list(starts[1:s.fit_starts])
        if s.gated_start is not None and any(s.gated_start(self.p, c.params) for c in starts[:s.fit_starts]):
            extra = next((c for c in starts[s.fit_starts:] if not s.gated_start(self.p, c.params)), None)
            if extra is not None:
                alts.append(extra)
        return alts

    def _score_starts(self, causes: Sequence[Cause], subset: Sequence[int], base_res: dict, blocks: Sequence,
                      r0: np.ndarray, starts: Sequence[Cause], nominal: float | None) -> list[tuple[float, Cause, float]]:
        """(chi2 left, the start at its best multiple, that multiple) of each start: simulated on
        the screening records unless its effect is known (a harmonic with its quadrature)."""
        quads = [_quadrature(c) for c in starts] if starts and starts[0].spec.harmonic else []
        new = [c for c in list(starts) + quads if _effect_key(c) not in self.effects]
        outs = self.p.residuals_many([list(causes) + [c] for c in new], subset)
        for c, res in zip(new, outs):
            if all(res[i] is not None for i in subset):
                self.effects[_effect_key(c)] = (_linear_value(c), {i: res[i] - base_res[i] for i in subset})
        scored = []
        for n, c in enumerate(starts):
            if _effect_key(c) not in self.effects:
                continue
            d = self._effect(c, blocks)   # the start's effect, linearised
            if quads and _effect_key(quads[n]) in self.effects:
                D = np.column_stack([d, self._effect(quads[n], blocks)])
                a, *_ = np.linalg.lstsq(D, r0, rcond=None)
                left = r0 - D @ a
                amp = math.hypot(a[0], a[1])   # a0 sin(.) + a1 cos(.) = amp sin(. + atan2(a1, a0))
                scored.append((float(left @ left), _scaled(c, amp, turn=math.atan2(a[1], a[0])), amp))
                continue
            dd = float(d @ d)
            alpha = float(r0 @ d) / dd if dd > 0 else 0.0
            chi = float(r0 @ r0) - alpha * float(r0 @ d)   # chi2 left by its best multiple
            scored.append((chi, _scaled(c, alpha, nominal=nominal), alpha))
        return scored

    def line_starts(self, s: EffectSpec, own: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
        """Starts of a harmonic effect at the remaining line(s) (remaining_lines) that its own
        starts do not already hold: its first start moved to that frequency or order."""
        self.line_values[s.name] = []
        if not s.harmonic or not own or not self.remaining:
            return []
        names = {q.name for q in s.parameters}
        out: list[dict[str, Any]] = []
        for unit, value in self.remaining:
            key = "frequency_hz" if unit == "hz" else "order"
            if key not in names:
                continue
            q = s.parameter(key)
            v = float(round(value)) if q.kind == "int" else float(value)
            if not q.low <= v <= q.high:
                continue
            st = {k: x for k, x in own[0].items() if k not in ("frequency_hz", "order")}
            st[key] = int(v) if q.kind == "int" else v
            near = [o for o in list(own) + out if key in o and abs(float(o[key]) - v) <= 2e-3 * max(abs(v), 1.0)
                    and o.get("shaft") == st.get("shaft")]
            if not near:
                out.append(st)
            self.line_values[s.name].append((key, v))
        return out

    def line_candidate(self, chosen: Sequence[Cause]) -> tuple[float, Cause] | None:
        """The best screened start of any harmonic effect at the remaining line (line_starts), to be
        fitted beside the step's candidates (``chosen``) when it is not among them and removes at
        more of the screening chi2 than the rule's threshold. That line is off the mesh harmonics, where no
        calibration acts: candidates that screen better on the mesh-periodic mismatch (a contact
        exponent fitted back to its nominal, a shaft mode at its range's end) are often refused, and
        the start that reads the line (a ripple above the band, from its sidebands) must not wait
        behind them, nor behind its own effect's best start elsewhere."""
        for chi, c in self.scored:   # best first
            if not any(k in c.params and abs(float(c.params[k]) - v) <= 1e-9 * max(abs(v), 1.0)
                       for k, v in self.line_values.get(c.name, [])):
                continue
            if self.screen_chi0 - chi <= threshold(0, self.tried + 1) or any(c is x for x in chosen):
                return None
            return chi, c
        return None

    def _effect(self, c: Cause, blocks: Sequence) -> np.ndarray:
        """Whitened change of the residual that start ``c`` makes (its stored effect, scaled to its
        linear parameter's value), sign such that the residual with it is r0 - effect."""
        value, effect = self.effects[_effect_key(c)]
        k = _linear_value(c) / value if value else 1.0
        return -k * whitened_vector(effect, blocks)

    def coarse_idx(self, causes: Sequence[Cause]) -> list[int]:
        """Every other training record (by speed and load) when there are enough of them: the records
        a fit iterates on (the others are evaluated at its solution)."""
        train = self.p.train_idx
        return train[::2] if len(train) >= COARSE_MIN_RECORDS else list(train)

    def step(self, causes: list[Cause]) -> Cause | None:
        sig = self.signature(causes)
        self.stage(f"screening candidates (cause {len(causes) + 1})")
        ranked = self.screen(causes, sig)
        held_before = self.p.score(causes, heldout=True)
        train_before = self.p.score(causes, heldout=False)
        fits = []
        # the chi2 a candidate's fit must be able to reach on the records it iterates on (fit_candidate):
        # that of the causes alone, then (RACE_*) twice the best fit's, scaled to those records
        coarse = self.coarse_idx(causes)
        coarse_blocks = [b for b in self.p.train_blocks if b.rec in coarse]
        base = whitened_vector(self.p.residuals(causes, coarse), coarse_blocks)
        give_up = math.inf if base is None else float(base @ base)
        share = sum(b.bins.size for b in coarse_blocks) / max(sum(b.bins.size for b in self.p.train_blocks), 1)
        race = math.inf
        chi_now = ranked[0][0] if ranked else 0.0
        todo: list[Cause] = []
        for chi_screen, cand in ranked[:FIT_CANDIDATES]:
            removed = self.screen_chi0 - chi_screen
            if removed <= threshold(0, self.tried + 1):
                break  # predicted to remove too little to ever pass the rule: no fit
            if todo and cand.spec.side == "model" and removed < FIT_FRACTION * (self.screen_chi0 - chi_now):
                continue  # removes much less than the best candidate: not worth a fit
            todo.append(cand)
        line = self.line_candidate(todo)
        if line is not None:
            todo.append(line[1])
        # the next ranked candidates that could pass the rule: each takes the place of one refused
        # by its effect's gates (a stand-in gives way, it does not end the step)
        spare = [cand for chi_screen, cand in ranked[FIT_CANDIDATES:]
                 if self.screen_chi0 - chi_screen > threshold(0, self.tried + 1) and all(cand is not x for x in todo)]
        queue = list(todo)
        while queue:
            cand = queue.pop(0)
            self.stage(f"fitting {cand.name}")
            reach = give_up if _is_calibration(cand.spec) else min(give_up, race * share)  # (a pair may need a calibration's fit)
            c = None
            # (none when no start got below the chi2 without it: it would fail the acceptance)
            for fitted, unc in self.fit_candidate_all(causes, cand, reach if math.isfinite(reach) else None):
                f = fitted[0]
                absorb_record_shares(self.p, causes + [f])
                if f.spec.low_band:
                    f, unc_low = self.low_band_refit(causes, f)
                    unc.update(unc_low)
                # (a cause's model is built from its canonical form: scored before or after, one response)
                held = self.p.score(causes + [f], heldout=True)
                train = self.p.score(causes + [f], heldout=False)
                if f.spec.canonical:
                    f.params = f.spec.canonical(self.p.model, f.params)
                f.uncertainty = uncertainty_of(f, unc)
                # a stand-in: its fit cannot bound what makes it this effect (EffectSpec.determined),
                # or it does not show where only it can act (EffectSpec.shows)
                if _passes_gates(self.p, causes, f):
                    c = f
                    break
                if f.spec.gated_start is None or not f.spec.gated_start(self.p, f.params):
                    break
                # a refused fit of the kind the gate judges (a shaft mode below every mesh line) gives
                # way to the effect's next best fit, from another start
            if c is None:
                if spare:
                    queue.append(spare.pop(0))
                continue
            c.heldout_gain, c.fit_gain = gain_of(held, held_before), gain_of(train, train_before)
            fits.append((held, train, c))
            if train.chi2 <= RACE_AT_NOISE * train.dof:
                race = min(race, RACE_BEHIND * train.chi2)
        self.steps.append(StepRecord(len(causes), [(c.name, dict(c.params), c.heldout_gain, c.fit_gain,
                                                     h.chi2 + t.chi2) for h, t, c in fits]))
        if not fits:
            return None
        fits.sort(key=lambda f: f[0].chi2)
        self.tried += len(fits)
        for n, (held, train, best) in enumerate(fits):
            if held_before.chi2 - held.chi2 <= self.threshold(best):
                return None   # the best left fails the rule: so do the others (larger chi2)
            if self.off_nominal(sig, best):
                break
        else:
            return None
        for h, _, other in fits[n + 1:]:
            if other.name != best.name and h.chi2 - held.chi2 <= self.threshold(other):
                self.call_indistinguishable(best, other)
        return best

    def threshold(self, c: Cause) -> float:
        """The rule's threshold for cause ``c`` (:func:`threshold`): its per-record nuisance
        parameters fitted on the held-out blocks counted, Bonferroni over the candidates tried."""
        return threshold(4 * len(self.p.held_blocks) if _per_record(c) else 0, self.tried)

    def call_indistinguishable(self, named: Cause, other: Cause) -> None:
        """``other`` fits the data as well as ``named``: listed, with the measurement that would
        separate them (the effects' lookalikes)."""
        self.indistinguishable.append([named.name, other.name])
        self.separating[f"{named.name}/{other.name}"] = named.spec.lookalikes.get(
            other.name, other.spec.lookalikes.get(named.name, "another operating point (speed or load)"))

    def fit_candidate(self, causes: Sequence[Cause], cand: Cause,
                      give_up: float | None = None) -> tuple[list[Cause], dict[str, float]]:
        """The candidate fitted from its screened start, and from the effect's next best ones
        (EffectSpec.fit_starts): the fit of the least training chi2 with its uncertainties; ([], {})
        when no start can get below ``give_up``, a chi2 on the records the fits iterate on
        (levenberg_marquardt's give_up; step passes that of ``causes`` alone, where such a fit
        removes nothing and would fail the acceptance, or less: RACE_BEHIND)."""
        fits = self.fit_candidate_all(causes, cand, give_up)
        return fits[0] if fits else ([], {})

    def fit_candidate_all(self, causes: Sequence[Cause], cand: Cause,
                          give_up: float | None = None) -> list[tuple[list[Cause], dict[str, float]]]:
        """fit_candidate's fits from every start that did not give up, least training chi2 first."""
        coarse = self.coarse_idx(causes)
        out: list[tuple[float, int, list[Cause], dict[str, float]]] = []
        for n, start in enumerate([cand] + self.alternates.get(cand.name, [])):
            fitted, chi, unc = levenberg_marquardt(self.p, causes, [start], self.p.train_idx, self.p.train_blocks,
                                                   max_iter=cand.spec.fit_iterations, coarse_idx=coarse,
                                                   give_up=give_up)
            if give_up is not None and not math.isfinite(chi):
                continue   # gave up
            out.append((chi, n, fitted, unc))
        out.sort(key=lambda t: (t[0] if t[0] == t[0] else math.inf, t[1]))   # (ties: the earlier start, as before)
        return [(fitted, unc) for _, _, fitted, unc in out]

    def off_nominal(self, sig: Signature, c: Cause) -> bool:
        """Whether a one-parameter calibration moved from its nominal by at least NOMINAL_RESOLUTION
        (relative). Closer, the data cannot tell it from the nominal model at the precision it is
        judged by (5 %); what it fits is the mismatch of another cause's form (a mesh stiffness
        fitted 0.1 % off beside a ripple it lacks), and it is not named (said in the warnings)."""
        if not _is_calibration(c.spec):
            return True
        nominal = near_nominal(c, sig)
        if nominal is None:
            return True
        self.warnings.append(
            f"{c.name} fitted at {params_text(c.params)}, within {100 * NOMINAL_RESOLUTION:.0f} % of its nominal "
            f"{nominal:.4g} (held-out gain {c.heldout_gain:.3g}): not named, what it fits is another form's mismatch")
        return False

    def low_band_refit(self, fixed: Sequence[Cause], c: Cause) -> tuple[Cause, dict[str, float]]:
        """``c``'s low-band parameters fitted again on the lines below its fraction of the mesh
        frequency (EffectSpec.low_band; a fraction that depends on the fitted parameters, e.g. a
        window's width, is read at them), the others held."""
        names, fraction = c.spec.low_band  # type: ignore[misc]
        fraction = float(fraction(c.params)) if callable(fraction) else float(fraction)
        z = int(self.p.model["gear.teeth"][0 if c.params.get("shaft", "pinion") == "pinion" else 1])
        if fraction * z < LOW_BAND_ORDERS:
            return c, {}   # too few of the shaft's orders below that band to read anything from
        low = below_mesh_order(self.p, self.p.train_blocks, fraction)
        refit, _, unc = levenberg_marquardt(self.p, list(fixed), [c], self.p.train_idx, low, only=names,
                                            coarse_idx=self.coarse_idx(fixed), reuse=True)
        return refit[0], unc

    def refine_speeds(self, causes: Sequence[Cause]) -> None:
        """A cause found may have biased a record's speed (a ripple in Hz does not repeat every
        revolution): once the residual is near the noise, the speed error it still shows is
        applied, and the records simulated again where it exceeds 2e-7."""
        res = self.p.residuals(causes, self.p.all_idx)
        if fitness(res, self.p.blocks).level > NUISANCE_LEVEL:
            return  # a cause still missing would bias the speeds it is read from
        moved: set[int] = set()
        for i, r in enumerate(self.p.recs):
            bl = [b for b in self.p.blocks if b.rec == i]
            if res[i] is None or not bl or r.angle_tracked:
                continue
            c = float(np.mean([b.speed_coefficient(b.raw_spectrum(res[i])) for b in bl]))
            if abs(c) > 2e-7 * r.rpm:
                r.rpm += c
                moved.add(i)
        if moved:
            self.stage("refining the speeds")
            self.stage_residuals.clear()
            # only the moved records' responses are stale (the cache is keyed by model and record):
            # the others' stay, an identical simulation spared
            for key in [k for k in self.p.ev.cache if k[1] in moved]:
                del self.p.ev.cache[key]
            self.effects.clear()
            self.p.memory.clear()
            nominal = self.p.residuals([], self.p.all_idx)
            for i, r in enumerate(self.p.recs):
                info = self.p.ev.info(self.p.model, i)
                if info is not None and nominal[i] is not None and not r.angle_tracked:
                    r.speed_sensitivity = info["speed_sensitivity"]
            _reblock(self.p)

    def select(self) -> list[Cause]:
        for _ in range(3):   # records compared by their spectra from here on (Problem.find_aperiodic), the floor without them
            if not self.p.find_aperiodic(self.warnings.append):
                break
            _noise_floors(self.p, self.warnings.append)
        sig = self.signature([])
        for s in self.specs:  # said whatever the verdict: what these data cannot show
            why = s.identifiable(sig) if s.identifiable else None
            if why:
                self.not_identifiable[s.name] = why
        causes: list[Cause] = []
        for _ in range(MAX_CAUSES):
            self.nuisance_from(causes)
            res = self.p.residuals(causes, self.p.all_idx)
            self.stage_residuals[len(causes)] = res
            if _at_floor(whiteness(res, self.p.blocks, self.p.recs, _teeth(self.p.model))):
                break
            before = causes
            new = self.step(causes)
            if new is None:
                break
            causes = list(causes) + [new]
            self.refine_speeds(causes)
            _noise_floors(self.p, self.warnings.append, causes)
            # the speed and drift nuisance from the causes' response, and the causes refitted with it
            # (a lone calibration too: fitted against the nominal's nuisance, suite case #23's
            # stiffness stayed 8 sigma off and the verdict not complete); several causes are refitted
            # jointly in any case
            if self.nuisance_from(causes) or len(causes) > 1:
                causes = self.refit_jointly(causes)
                back = self.nominal_again(causes)
                if back and back[-1] is not causes[-1]:   # an earlier calibration was the new one's stand-in
                    causes = self.refit_jointly([c for c in causes if all(c is not b for b in back)])
                if (back and back[-1] is causes[-1]) or not self.still_itself(causes) \
                        or (len(causes) > 1 and not self.holds_its_own(causes)):
                    causes = before
                    self.stage_residuals = {k: r for k, r in self.stage_residuals.items() if k <= len(causes)}
                    _noise_floors(self.p, self.warnings.append, causes)
                    break
        causes = self.lookalikes_again(causes)
        self.nuisance_from(causes)
        self.say_undetermined(causes)
        return causes

    def lookalikes_again(self, causes: list[Cause]) -> list[Cause]:
        """Where the causes found leave more than the noise, each one named at a step where another
        effect fitted as well (``indistinguishable``) is tried again as that other, fitted jointly
        with the rest from its step's fit; the other replaces it when it passes its gates and takes
        the held-out chi2 down by the margin that made them indistinguishable (said in the warnings).
        At its step the two may differ only under a larger cause not yet found: a gear's runout and
        its encoder's eccentricity make the same once-per-revolution line, but only the runout
        modulates the mesh (sidebands at the mesh orders +- 1), which the mismatch of a contact
        exponent 0.2 low hid until the exponent was found."""
        if not causes or not self.indistinguishable:
            return causes
        res = self.p.residuals(causes, self.p.all_idx)
        if _at_floor(whiteness(res, self.p.blocks, self.p.recs, _teeth(self.p.model))):
            return causes
        held = self.p.score(causes, heldout=True)
        for pair in list(self.indistinguishable):
            named, other = pair
            step = next((st for st in reversed(self.steps) if any(c[0] == named for c in st.candidates)
                         and any(c[0] == other for c in st.candidates)), None)
            if step is None:
                continue
            fit = next(cand for cand in step.candidates if cand[0] == other)
            was = _slot(self.p.model, Cause(spec(named), dict(next(c[1] for c in step.candidates if c[0] == named))))
            k = next((j for j, c in enumerate(causes) if _slot(self.p.model, c) == was), None)
            if k is None or _slot(self.p.model, Cause(spec(other), dict(fit[1]))) in {_slot(self.p.model, c) for c in causes}:
                continue
            self.stage(f"{other} in place of {named}")
            alt = causes[:k] + [Cause(spec(other), dict(fit[1]))] + causes[k + 1:]
            alt[k].heldout_gain, alt[k].fit_gain = fit[2], fit[3]
            alt = self.refit_jointly(alt)
            h = self.p.score(alt, heldout=True)
            # (the other fitting worse here does not tell them apart: the causes leave more than the
            # noise, and a form they lack can favour either; a gear runout beside an exponent change
            # whose stiffness steps are ramps fitted 3x worse than its encoder lookalike)
            if not _passes_gates(self.p, alt[:k] + alt[k + 1:], alt[k]) or held.chi2 - h.chi2 <= self.threshold(alt[k]):
                continue
            self.warnings.append(
                f"{other} ({params_text(alt[k].params)}) replaces {named}, indistinguishable from it at its step: "
                f"with every cause found, it takes the held-out chi2 from {held.chi2:.6g} to {h.chi2:.6g}")
            self.indistinguishable.remove(pair)
            self.separating.pop(f"{named}/{other}", None)
            causes, held = alt, h
        return causes

    def refit_jointly(self, causes: list[Cause]) -> list[Cause]:
        """Every cause refitted at once (a few Levenberg–Marquardt iterations from their values, the
        low-band parameters then on their band); the held-out gains stay those of their steps."""
        self.stage("refitting the causes jointly")
        gains = [c.heldout_gain for c in causes]
        causes, _, unc = levenberg_marquardt(self.p, [], causes, self.p.train_idx, self.p.train_blocks,
                                             max_iter=4, coarse_idx=self.coarse_idx(causes), reuse=True)
        absorb_record_shares(self.p, causes)
        for k, c in enumerate(causes):
            if c.spec.low_band:
                causes[k], unc_low = self.low_band_refit(causes[:k] + causes[k + 1:], c)
                unc.update(unc_low)
        for c, g in zip(causes, gains):
            c.heldout_gain = g
            c.uncertainty = uncertainty_of(c, unc)
        return causes

    def nominal_again(self, causes: list[Cause]) -> list[Cause]:
        """The calibrations among ``causes`` that their joint refit took back to within
        NOMINAL_RESOLUTION of their nominal, said in the warnings. One found earlier was the stand-in
        of a cause found later (a contact exponent 0.2 low beside a gear runout: a mesh stiffness 13 %
        high won the second step, and refitted with the exponent the third step found it came back
        to 1.0000017, yet was named and the verdict not complete); it is dropped and the rest
        refitted. The newest at its nominal adds nothing: the step is undone."""
        sig = None
        out = []
        for c in causes:
            if not _is_calibration(c.spec):
                continue
            sig = sig or self.signature(causes)
            nominal = near_nominal(c, sig)
            if nominal is not None:
                out.append(c)
                others = [x.name for x in causes if x is not c]
                self.warnings.append(
                    f"{c.name} was refitted jointly{' with ' + ', '.join(others) if others else ''} back to "
                    f"{params_text(c.params)}, within {100 * NOMINAL_RESOLUTION:.0f} % of its nominal {nominal:.4g}: "
                    f"dropped, what it had fitted was another cause's change")
        return out

    def nuisance_from(self, causes: Sequence[Cause]) -> bool:
        """Each record's speed and drift nuisance columns (Block.nuisance) from the response of
        ``causes``, not the nominal's (none: nothing changes). A speed or drift error moves the
        response the data hold, which the causes' response is the model's account of. Taken from
        the nominal's alone, a cause that changes the response much leaves the measured drift's own
        error standing far above the noise: suite case #23 (mesh stiffness 18 % up, a drift of
        -0.049 % measured to 5e-7) had chi2/dof 7 at four full-load records with the truth itself,
        so it was called not complete, with its scale 8 sigma off; from the truth's response, 0.8-0.9
        at every record. Only where the causes leave the residual near the noise (level at most
        NUISANCE_LEVEL), as refine_speeds: the columns matter there, and elsewhere the form the causes
        miss would shape them (the CI's hysteretic 900 Hz shaft, level 24 with its viscous fit: refitted
        with its own columns it went from 893 to 890 Hz). Returns whether it set them. The
        causes' responses are mostly cached (the step scored them on every record); a record whose
        response is not is simulated."""
        if not causes:
            return False
        model = self.p.model_of(list(causes))
        res = self.p.residuals(causes, self.p.all_idx)   # the responses whose columns are read below
        if fitness(res, self.p.blocks).level > NUISANCE_LEVEL:
            return False
        for i, r in enumerate(self.p.recs):
            info = None if r.angle_tracked else self.p.ev.info(model, i)
            if info is not None:
                r.speed_sensitivity = info["speed_sensitivity"]
        _reblock(self.p)
        return True

    def say_undetermined(self, causes: Sequence[Cause]) -> None:
        """A found cause's parameters the data cannot determine (a shaft whose upper coupled mode
        makes no resonance in the band: EffectSpec.undetermined) are said, in the cause's
        ``not_identifiable``, the document's ``not_identifiable`` ("effect.parameter") and the
        warnings; the fitted values stay (the model they make is what the residuals show)."""
        band = min(r.band_hz[1] for r in self.p.recs)
        torques = sorted({float(r.torque) for r in self.p.recs})
        for c in causes:
            if c.spec.undetermined is None:
                continue
            for name, why in c.spec.undetermined(self.p.model, c.params, band, torques).items():
                c.not_identifiable.append(name)
                self.not_identifiable[f"{c.name}.{name}"] = why
                self.warnings.append(f"{c.name}: {name} = {c.params[name]:.5g} is not identifiable: {why}")

    def still_itself(self, causes: list[Cause]) -> bool:
        """The newest cause, once all are refitted jointly, must still pass the gates its step's fit
        passed (EffectSpec.determined and .shows): the refit can walk it out of what makes it this
        effect. (Hard case half_backlash_plus_5: a 233 Hz shaft added beside the stiffness came out
        of the refit at inertia ratio 0.192, an absorber's, which shows_low_mode refuses.)"""
        newest, rest = causes[-1], causes[:-1]
        if _passes_gates(self.p, rest, newest):
            return True
        self.warnings.append(
            f"{newest.name} was added ({params_text(newest.params)}) and dropped again: refitted jointly"
            f"{' with ' + ', '.join(c.name for c in rest) if rest else ''}, its fit no longer bounds what makes it "
            f"this effect or no longer shows where only it can act")
        return False

    def holds_its_own(self, causes: list[Cause]) -> bool:
        """The newest cause, once all are refitted jointly, must still carry a held-out gain of its
        own (by the acceptance rule: 25 in chi2 and 2 % of the RMS) against the others at their joint
        values. A calibration added after a cause of another form often fits that form's mismatch
        (a damping 1e-4 off the nominal beside a sin^2 fault window): the joint refit takes it back
        to the others, and the cause is dropped (said in the warnings)."""
        newest, rest = causes[-1], causes[:-1]
        full, without = self.p.score(causes, heldout=True), self.p.score(rest, heldout=True)
        cost = without.chi2 - full.chi2
        own = gain_of(full, without)
        if cost > self.threshold(newest):
            return True
        self.warnings.append(
            f"{newest.name} was added ({params_text(newest.params)}) and dropped again: refitted jointly with "
            f"{', '.join(c.name for c in rest)}, it keeps a held-out gain of only {own:.3g} ({cost:.3g} in chi2) of its "
            f"own; what it fitted is the others' form mismatch, not a cause")
        return False


def line_hz(c: Cause, model: Model, rpm: float) -> float | None:
    """The frequency (Hz) of a harmonic cause's own line at a pinion speed ``rpm``: fixed in Hz, or
    its order of the pinion's (or the gear's) revolution; None for a cause without one line."""
    if not c.spec.harmonic:
        return None
    if "frequency_hz" in c.params:
        return float(c.params["frequency_hz"])
    if "order" not in c.params:
        return None
    z1, z2 = (int(z) for z in model["gear.teeth"])
    shaft_hz = rpm / 60.0 * (z1 / z2 if c.params.get("shaft", "pinion") == "gear" else 1.0)
    return float(c.params["order"]) * shaft_hz


@dataclass
class LineCheck:
    """How much of a harmonic cause's own line it leaves, summed over the records: the whitened
    power at its line's bins with every cause (``left``) and with this one removed (``without``),
    less the noise's expected share (one per bin), and the bins counted."""

    effect: str
    params: dict[str, Any]
    left: float
    without: float
    bins: int
    #: the record where the line is left strongest, and the line's frequency there (Hz)
    worst_file: str | None = None
    worst_hz: float | None = None
    #: set when the cause is refused because its line is this mesh harmonic (_mesh_harmonic_of)
    mesh_harmonic: int | None = None

    @property
    def fraction_left(self) -> float:
        return self.left / self.without if self.without > 0 else 0.0


REMAINING_HZ_STARTS = 2        # the remaining line's best-scored frequency hypotheses (Hz) given as starts
LINE_SCAN_BINS = 1.5           # a hypothesis is scanned +-this many bins of the record its line was read from ...
LINE_SCAN_STEPS = 16           # ... this many steps a bin


def remaining_lines(problem: Problem, res: dict[int, np.ndarray | None]) -> list[tuple[str, float]]:
    """Where what remains has its strongest line (compare.strongest_line on the training records),
    as the frequencies and orders a harmonic cause could make it from. [("hz"|"order", value)].

    In Hz, a line at f may be a line of its own (a ripple at f) or a sideband k f_mesh +- F that a
    ripple at F modulates onto a mesh harmonic k: F = f + k f_mesh or |f - k f_mesh| for every k
    with F up to the record's Nyquist frequency (a ripple above the compared band shows only so).
    On the record the line was read from, these hypotheses all put lines at the same places; at
    another speed they do not (the sidebands of a ripple fixed in Hz keep their distance in Hz from
    harmonics that move), so each is scored by the noise-weighted power over the noise at every
    line it predicts on every training record at once (refine_line), and the REMAINING_HZ_STARTS best
    are kept, refined, with the distance from the nearest harmonic. As an order o, every o + k z1 predicts the same lines at every speed (the
    sidebands move with the harmonics): the line itself and, beside a mesh harmonic, its distance
    from the nearest one (the smallest order that makes it) are kept. When the strongest line sits
    on a mesh harmonic (the calibrations' and the effects' own starts are there), the strongest one
    off them is read instead (strongest_line_off_mesh): a ripple above the band beside a stiffness
    error leaves its sidebands below the mesh lines that error's fit leaves."""
    z1 = int(problem.model["gear.teeth"][0])
    line = strongest_line(res, problem.train_blocks, problem.recs, z1)
    if line is not None and line["mesh_harmonic"] is not None:
        line = strongest_line_off_mesh(res, problem.train_blocks, problem.recs, z1)
    if line is None or line["minus_ln_p"] < white_limit():
        return []
    rec = next(r for r in problem.recs if r.file == line["file"])
    f, f1 = float(line["frequency_hz"]), rec.rpm / 60.0
    fm = z1 * f1
    spectra = _line_spectra(problem, res)
    if not spectra:
        return []
    bin_hz = f1 / rec.revolutions
    hyps = [f] + [f + k * fm for k in range(1, int((0.5 * rec.fs - f) / fm) + 1)]
    hyps += [abs(f - k * fm) for k in range(1, int((f + 0.5 * rec.fs) / fm) + 1)]
    hyps = [h for h in hyps if h >= 0.5]   # the ripple's range starts at 0.5 Hz
    scored = sorted((refine_line(problem, spectra, h, "hz", None, bin_hz) for h in hyps), key=lambda t: -t[1])
    out: list[tuple[str, float]] = []
    for value, _ in scored:
        if len(out) == REMAINING_HZ_STARTS:
            break
        if all(abs(value - v) > bin_hz for _, v in out):
            out.append(("hz", value))
    k = round(f / fm)
    d = abs(f - k * fm)
    near = k >= 1 and d / f1 > 0.5
    if near:   # the distance from the nearest harmonic too: a ripple so low that its sidebands sit
        # within the Hann lobe of the mesh lines at most speeds scores nothing, and is kept as read
        value = refine_line(problem, spectra, d, "hz", None, bin_hz)[0]
        if all(abs(value - v) > bin_hz for _, v in out):
            out.append(("hz", value))
    out.append(("order", refine_line(problem, spectra, f / f1, "order", (0,), 1.0 / rec.revolutions)[0]))
    if near:
        out.append(("order", refine_line(problem, spectra, d / f1, "order", None, 1.0 / rec.revolutions)[0]))
    return out


LEAK_MARGIN = 10.0   # an off-mesh bin counts as a line where its power exceeds the mesh lines' leakage this many times


def strongest_line_off_mesh(residuals: dict[int, np.ndarray | None], blocks: Sequence, recs: Sequence,
                            z1: int) -> dict[str, Any] | None:
    """compare.strongest_line among the bins off the mesh harmonics (farther than 1 % of z1 and
    1.5 of the block's bins from every one) whose power is more than LEAK_MARGIN times what the
    mesh lines leak there: the strongest line a sideband, or a line of its own, makes where a
    mesh-periodic mismatch is stronger. The leakage of the block's taper (a Tukey, rectangular but
    for its ends) falls as 1 / (pi k)^2 at k bins from a line: a mismatch of 1e8 over the noise at
    a mesh line puts 2e6 two bins away. None where no block has such a bin."""
    masked = []
    for b in blocks:
        r = residuals.get(b.rec)
        if r is None or not b.bins.size:
            continue
        rec = recs[b.rec]
        order = b.freqs / (rec.rpm / 60.0)
        block_revs = (b.stop - b.start) / rec.fs * rec.rpm / 60.0
        h = np.round(order / z1)
        on = (h >= 1) & (np.abs(order - h * z1) <= max(0.01 * z1, 1.5 / block_revs))
        if not (~on).any():
            continue
        p = np.abs(b.whitened(r)) ** 2
        leak = np.zeros(p.size)
        for j in np.flatnonzero(on):   # every mesh-line bin leaks into the others
            k = np.abs(np.arange(p.size) - j).astype(float)
            k[k == 0] = np.inf
            leak += p[j] / (np.pi * k) ** 2
        keep = ~on & (p > LEAK_MARGIN * leak)
        if keep.any():
            masked.append(_MaskedBlock(b, keep))
    return strongest_line(residuals, masked, recs, z1) if masked else None


class _MaskedBlock:
    """A block read only at some of its bins (strongest_line_off_mesh): the bins it keeps, and
    the rest of the block's interface."""

    def __init__(self, block: Any, keep: np.ndarray):
        self.b, self.keep = block, keep
        self.rec, self.freqs, self.bins = block.rec, block.freqs[keep], block.bins[keep]
        self.start, self.stop = block.start, block.stop
        self.floor_ln_var = block.floor_ln_var[keep] if block.floor_ln_var is not None else None

    def whitened(self, r: np.ndarray) -> np.ndarray:
        return self.b.whitened(r)[self.keep]


@dataclass
class _LineSpectrum:
    """A training record's residual periodogram over the noise (Hann window, zero-padded 16 times,
    read by interpolation): 1 on average where the residual is noise."""

    axis_hz: np.ndarray
    power: np.ndarray
    f1: float            #: the pinion's revolution frequency, Hz
    band_hz: tuple[float, float]
    lobe_hz: float       #: the Hann main lobe's half width (2 bins), Hz


def _line_spectra(problem: Problem, res: dict[int, np.ndarray | None]) -> list[_LineSpectrum]:
    out = []
    for i in problem.train_idx:
        if res.get(i) is None:
            continue
        r, x = problem.recs[i], res[i]
        n = x.size
        w = np.hanning(n)
        pad = int(2 ** math.ceil(math.log2(16 * n)))
        axis = np.fft.rfftfreq(pad, 1.0 / r.fs)
        p = np.abs(np.fft.rfft((x - np.mean(x)) * w, n=pad)) ** 2
        level = r.noise.at(np.maximum(axis, 1e-3)) if r.noise is not None else np.full(axis.size, float(np.var(x)))
        out.append(_LineSpectrum(axis, p / (level * float(np.sum(w * w))), r.rpm / 60.0, r.band_hz, 2.0 * r.fs / n))
    return out


def refine_line(problem: Problem, spectra: Sequence[_LineSpectrum], centre: float, unit: str,
                mesh_harmonics: Sequence[int] | None, bin_width: float) -> tuple[float, float]:
    """(value, score) of the line near ``centre`` (Hz, or pinion order when ``unit`` is "order")
    that holds most of the training residuals' power over the noise (``spectra``, _line_spectra),
    summed over every record at the line itself (k = 0) and at its sidebands |k f_mesh +- it| for
    the mesh harmonics k (``mesh_harmonics``; None: every k that puts one in a record's band), each
    in the band and off the Hann main lobe of every mesh harmonic (there it is the harmonic's
    leakage, not a sideband): a scan of +-LINE_SCAN_BINS bins (``bin_width``, in the unit: of the
    record the line was read from), 1/LINE_SCAN_STEPS bin apart. The score is the power over the
    noise less the noise's own share (1 a line and record): a hypothesis that predicts more lines
    gains nothing from the noise they hold."""
    z1 = int(problem.model["gear.teeth"][0])
    half = int(LINE_SCAN_BINS * LINE_SCAN_STEPS)
    grid = centre + bin_width * np.arange(-half, half + 1) / LINE_SCAN_STEPS
    grid = grid[grid > 0]
    if not grid.size or not spectra:
        return centre, 0.0
    excess = np.zeros(grid.size)
    for s in spectra:
        g = grid * (1.0 if unit == "hz" else s.f1)
        fm = z1 * s.f1
        ks = mesh_harmonics if mesh_harmonics is not None else range(int((s.band_hz[1] + g[-1]) / fm) + 1)
        for k in ks:
            for sign in ((1.0,) if k == 0 else (1.0, -1.0)):
                f = np.abs(k * fm + sign * g)
                ok = (f > s.band_hz[0]) & (f < s.band_hz[1]) & (np.abs(f - np.round(f / fm) * fm) > s.lobe_hz)
                if ok.any():
                    excess[ok] += np.interp(f[ok], s.axis_hz, s.power) - 1.0
    j = int(np.argmax(excess))
    return float(grid[j]), float(excess[j])


def _linear_measurement(c: Cause) -> bool:
    """A measurement-side harmonic (an encoder's angle error): linear in the measured DTE, solved by
    linear least squares in a fit, never simulated."""
    return c.spec.measurement is not None and c.spec.harmonic is not None


def _passes_gates(problem: Problem, others: Sequence[Cause], c: Cause) -> bool:
    """Whether cause ``c`` beside ``others`` passes its effect's gates: its fit bounds what makes
    it this effect (EffectSpec.determined) and it shows where only it can act (EffectSpec.shows)."""
    return _determined(c) and (c.spec.shows is None or c.spec.shows(problem, others, c))


def _determined(c: Cause) -> bool:
    """Whether every parameter of ``c.spec.determined`` is inside its range (not within 1 % of a
    bound: the data push it beyond what the effect can be) and has a relative 1-sigma of at most
    UNDETERMINED_REL (a missing uncertainty counts as determined; NaN or infinite does not)."""
    for name in c.spec.determined:
        if name not in c.params:
            continue
        v, par = float(c.params[name]), c.spec.parameter(name)
        if not (par.low * 1.01 < v < par.high / 1.01 if par.low > 0 else par.low < v < par.high):
            return False
        if name in c.uncertainty and not abs(float(c.uncertainty[name])) <= UNDETERMINED_REL * abs(v):
            return False
    return True


def _linear_value(c: Cause) -> float:
    name = c.spec.linear_scale
    return float(c.params[name]) if name and name in c.params else 1.0


def near_nominal(c: Cause, sig: Signature) -> float | None:
    """The nominal of one-parameter calibration ``c`` when ``c`` lies within NOMINAL_RESOLUTION
    (relative) of it, else None (also when it has no nominal, or a zero one)."""
    nominal = _calibration_nominal(c.spec, c.spec.starts(sig))
    if not nominal or abs(float(c.params[c.spec.parameters[0].name]) / nominal - 1.0) >= NOMINAL_RESOLUTION:
        return None
    return nominal


def gain_of(after: Fitness, before: Fitness) -> float:
    """The share of ``before``'s RMS that ``after`` removes (0 where there was none)."""
    return 1.0 - after.rms / before.rms if before.rms > 0 else 0.0


def _slot(model: Model, c: Cause) -> tuple:
    """What a cause takes up in a model: its effect, which the model holds once (a second runout
    would replace the first), and for a measurement-side effect its line too: encoder errors add,
    and a real encoder has several (a disc mounted off centre and out of round: orders 1 and 2)."""
    if c.spec.measurement is None:
        return (c.name,)
    p = c.spec.canonical(model, c.params) if c.spec.canonical else c.params
    return (c.name, int(p["order"]), p.get("shaft", "pinion"))


def _effect_key(c: Cause) -> tuple:
    """A start, less the value of its linear parameter (its effect scales with it)."""
    return (c.name, tuple(sorted((k, repr(v)) for k, v in c.params.items() if k != c.spec.linear_scale)))


def _quadrature(c: Cause) -> Cause:
    """A harmonic start a quarter period on (its phase + pi/2)."""
    ph = c.spec.harmonic[1]  # type: ignore[index]
    return c.copy({**c.params, ph: math.remainder(float(c.params.get(ph, 0.0)) + 0.5 * math.pi, 2 * math.pi)})


CALIBRATION_SPAN = 0.15    # a calibration is screened from its nominal too at +-15 % (clipped to its range) ...
CALIBRATION_NONLINEAR = 5.0  # ... when the best multiple of its 2 % step is at least this (a 10 % change)


def _is_calibration(s: EffectSpec) -> bool:
    """A model number off by a factor or of another value: one parameter, no line, no depth."""
    return s.overrides is not None and len(s.parameters) == 1 and not s.linear_scale and not s.harmonic


def _calibration_nominal(s: EffectSpec, own: Sequence[dict[str, Any]]) -> float | None:
    """A one-parameter calibration's nominal value (its own start), else None."""
    if not _is_calibration(s) or not own:
        return None
    v = own[0].get(s.parameters[0].name)
    return float(v) if isinstance(v, (int, float)) else None


def _calibration_starts(s: EffectSpec, own: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Starts of a one-parameter calibration CALIBRATION_SPAN either side of its nominal: a change
    of 20-30 % (a mesh stiffness, a contact exponent) moves a resonance, and the response to a 2 %
    step from the nominal then points the wrong way; a step of the change's own size does not."""
    nominal = _calibration_nominal(s, own)
    if nominal is None or nominal == 0.0:
        return []
    q = s.parameters[0]
    out = []
    for sign in (-1.0, 1.0):
        v = float(np.clip(nominal * (1.0 + sign * CALIBRATION_SPAN), q.low, q.high))
        if abs(v - nominal) > 0.5 * CALIBRATION_SPAN * abs(nominal):
            out.append({q.name: v})
    return out


def _scaled(c: Cause, alpha: float, turn: float = 0.0, nominal: float | None = None) -> Cause:
    """The start moved to the best multiple ``alpha`` of its effect (the screening's linearisation):
    its depth or amplitude times alpha (a harmonic's phase turned by ``turn``), or a calibration's
    step from the nominal (``nominal``, by default the start less _perturbed's 2 %) times alpha."""
    p = dict(c.params)
    if not math.isfinite(alpha) or alpha == 0.0:
        return c
    name = c.spec.linear_scale
    if turn and c.spec.harmonic:
        ph = c.spec.harmonic[1]
        p[ph] = math.remainder(float(p.get(ph, 0.0)) + turn, 2 * math.pi)
    if name and name in p:
        if alpha < 0 and not c.spec.harmonic:
            return c     # a loss of the opposite sign: not this effect; fitted from its start if at all
        if alpha < 0:
            p[c.spec.harmonic[1]] = math.remainder(float(p.get(c.spec.harmonic[1], 0.0)) + math.pi, 2 * math.pi)
        q = c.spec.parameter(name)
        # at most half the range: a multiple that large means a chance correlation, not this effect
        p[name] = float(np.clip(abs(alpha) * float(p[name]), q.low + 1e-12 * (q.high - q.low), 0.5 * q.high))
        return c.copy(p)
    if c.spec.overrides is not None and len(c.spec.parameters) == 1 and c.spec.parameters[0].name in p:
        q = c.spec.parameters[0]
        if nominal is None:
            nominal = float(p[q.name]) / 1.02   # _perturbed moved the nominal start by 2 %
        p[q.name] = float(np.clip(nominal + min(max(alpha, -10.0), 10.0) * (float(p[q.name]) - nominal), q.low, q.high))
        return c.copy(p)
    return c


def _perturbed(c: Cause) -> Cause:
    """A start equal to the nominal (a calibration) is moved by 2 % so that it shows a direction."""
    if c.spec.overrides is None:
        return c
    p = dict(c.params)
    for n in c.spec.fitted_names(p):
        if len(c.spec.parameters) == 1:
            p[n] = float(p[n]) * 1.02
    return c.copy(p)


def quantisation_floor(ms: MeasurementSet, recs: Sequence[Any], teeth: tuple[int, int]) -> float:
    """The noise level (rad^2 per sample) the encoders' resolution alone gives, where it is white:
    q^2/12 per encoder (signal.noise.quantisation_variance) when each shaft moves at least one
    count a sample at every record (successive rounding errors are then nearly independent); 0
    otherwise (a slower shaft's rounding error is a sawtooth at its count rate, not white) and
    where the resolution is not known."""
    cpr = getattr(ms, "counts_per_rev", None)
    if not cpr:
        return 0.0
    for r in recs:
        f1 = r.rpm / 60.0
        if min(cpr[0] * f1, cpr[1] * f1 * teeth[0] / teeth[1]) < r.fs:
            return 0.0
    return quantisation_variance(cpr, teeth)


def _noise_floors(problem: Problem, warn: Callable[[str], None], causes: Sequence[Cause] | None = None) -> None:
    """Per record and frequency, from the record itself: a revolution later everything synchronous
    (the model's response included) repeats, the noise does not. With ``causes``, from what they
    leave (a non-synchronous cause, a ripple in Hz, no longer counts as noise once found)."""
    # records compared statistically (not revolution-periodic) are left out: their revolution
    # difference is no noise; they take the floor of their sensor chain
    own = [i for i in problem.all_idx if i not in problem.statistical]
    res = problem.residuals(causes, own) if causes else {i: problem.recs[i].y for i in own}
    groups: dict[float, list[int]] = {}
    for i in own:  # one sensor chain per sample rate: pooled
        if res[i] is not None:
            groups.setdefault(problem.recs[i].fs, []).append(i)
    for fs, idx in groups.items():
        recs = [problem.recs[i] for i in idx]
        pair = pair_revolutions(tuple(int(z) for z in problem.model["gear.teeth"]))
        floor = pooled_noise_floor([(res[i], fs, pair * 60.0 / problem.recs[i].rpm) for i in idx],
                                   max(r.band_hz[1] for r in recs), min(r.band_hz[0] for r in recs),
                                   floor=getattr(problem, "quantisation", 0.0))
        for r in recs + [problem.recs[i] for i in problem.statistical if problem.recs[i].fs == fs]:
            r.noise = floor
        if floor.method != "revolution_difference" and not causes:
            warn(f"{', '.join(r.file for r in recs)}: too short for a revolution-to-revolution noise estimate; the "
                 f"noise floor is the residual's own median level (an upper bound)")
    _reblock(problem)


def _reblock(problem: Problem) -> None:
    problem.blocks = reweight(problem.blocks, problem.recs)
    problem.train_blocks = [b for b in problem.blocks if not b.heldout]
    problem.held_blocks = [b for b in problem.blocks if b.heldout]


def diagnose(measurement: MeasurementSet | str | Path, model: Model | str | None = None,
             effects: Sequence[str] | str | None = None, workers: int | None = None,
             progress: Progress | None = None) -> Diagnosis:
    """Diagnose a measurement set (or its folder) against a model (default: the manifest's).

    ``effects`` limits the catalogue (names, or a comma-separated string); ``progress(stage,
    simulations_done, 0)`` is called as the work proceeds (the library never prints). Returns a
    :class:`Diagnosis` (``to_json()`` gives the gearcore-diagnosis/2 document).
    """
    t_start = time.perf_counter()
    names = choose_names(effects)
    ms = measurement if isinstance(measurement, MeasurementSet) else read_measurement(measurement, ratio="report")
    model = ms.load_model() if model is None else model if isinstance(model, Model) else load_model(model)
    bad_ratio = [c for c in ms.ratio_checks if not c.consistent]
    if bad_ratio:  # a wrong encoder scale makes every angle wrong: named, nothing compared
        return Diagnosis.measurement_chain_error(ms, bad_ratio, model.name, time.perf_counter() - t_start)
    warnings: list[str] = []
    recs = prepare(ms, model, warn=warnings.append)
    ev = Evaluator(recs, workers, progress=(lambda n: progress("simulating", ev.calls, 0)) if progress else None)
    try:
        if progress:
            progress("measuring each point's speed", 0, 0)
        measure_speeds(recs, model, ev, warnings.append)
        align_zero(recs, model, ev, warnings.append)
        problem = Problem(model, recs, make_blocks(recs, warnings.append), ev)
        teeth = tuple(int(z) for z in model["gear.teeth"])
        problem.quantisation = quantisation_floor(ms, recs, teeth)  # type: ignore[attr-defined]
        if progress:
            progress("comparing with the nominal model", 0, 0)
        _noise_floors(problem, warnings.append)
        scale = float(model["mesh.half_backlash_m"]) / float(model.geometry["base_radius_m"][0])
        floor = min(math.sqrt(float(np.min(r.noise.level))) for r in recs)
        # simulation error well below the noise: DTE error ~ 0.6 (B/Rb1) rtol off resonance, more near one
        ev.rtol = float(np.clip(0.1 * floor / (0.6 * scale), 1e-8, 1e-6))
        nominal = problem.residuals([], problem.all_idx)
        bad = [recs[i].file for i in problem.all_idx if nominal[i] is None]
        if bad:
            raise SolverError(f"the nominal model fails to simulate at {', '.join(bad)}")
        # a record on another periodic response of the model than the one reached from rest (the rig's
        # history chose it): its simulations start where the rig came from, before anything is fitted
        responses = [dict(e, stage="nominal") for e in choose_responses(problem, [], warnings.append, say_unchanged=False)]
        for i, r in enumerate(recs):  # an encoder-measured speed is no nuisance to fit
            info = ev.info(model, i)
            r.speed_sensitivity = None if r.angle_tracked else info["speed_sensitivity"]
            # what the nominal response holds above the Nyquist frequency, folded by the record's
            # sampling: a nuisance of unknown share (the record's anti-alias filter is not known)
            r.alias = None if r.angle_tracked else folded(info["above_nyquist"], r.sim_t, r.fs)
        _reblock(problem)
        run = _Run(problem, [spec(n) for n in names], progress)
        run.warnings = warnings
        causes = run.select()
        # again with the causes found; a training record started elsewhere then has its causes refitted
        before = dict(problem.ev.start_from)
        run.responses = responses + [dict(e, stage="causes") for e in
                                     (choose_responses(problem, causes, run.warnings.append) if causes else [])]
        if problem.ev.start_from != before:
            moved = [i for i in problem.all_idx if problem.ev.start_from.get(i) != before.get(i)]
            causes = refit_after_restart(problem, causes, moved)
            run.stage_residuals = {}   # every stage again, with those starts
        return Diagnosis.build(problem, causes, run, time.perf_counter() - t_start, math.inf, white_limit())
    finally:
        ev.close()
