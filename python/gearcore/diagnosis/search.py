"""The fit and decide stages, in a forward–backward search: at each step the propose stage's
candidates are fitted (fit.levenberg_marquardt on the training blocks) and scored on the held-out
blocks; the rule (rule.py) names the best when its held-out chi2 gain beats the threshold; the
causes are then refitted jointly and the rule, backwards, drops any that no longer carries its own
gain; at the end a cause named where a lookalike fitted as well is tried as that lookalike. The
search stops when what remains is white (rule.is_white) or no candidate passes.

Every verdict is the rule's; the budget numbers below only bound the work (how many candidates are
fitted, on how many records a fit iterates): they decide nothing about a cause.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from .calibrate import NOMINAL_RESOLUTION, chi2_of
from .compare import Fitness, fitness, whiteness
from .fit import (Cause, Problem, _per_record, absorb_record_shares, below_mesh_order, levenberg_marquardt,
                  uncertainty_of)
from .noise import estimate_noise, rewhiten
from .propose import Proposal, Screen, calibration_nominal, is_calibration, propose, signature, slot
from .registry import BREADTH, EffectSpec, spec
from .result import StepRecord, params_text
from .rule import bonferroni_counts, determined_sigmas, gain_of, is_white, passes, statistic, threshold, ties, weakest
from .signature import Signature

#: at most this many causes (the catalogue's combinations beyond three are not identifiable in 18 points)
MAX_CAUSES = 3
#: nor one (model-side) predicted to remove < 30 % of what the best candidate removes (budget)
FIT_FRACTION = 0.3
#: the causes' response sets the speed and drift nuisance (and the speeds) where they leave at most
#: this RMS over the noise: beyond, a cause still missing would shape those columns
NUISANCE_LEVEL = 2.0

#: a low-band refit needs this many orders of the effect's shaft below its band (a window 3 mesh
#: periods wide: 0.3 cycles across it, 6.1 of 61); with fewer, the lines there are as much another
#: cause's (a once-per-rev of either shaft) as the loss's area (a 15-tooth pinion: 2.9 orders)
LOW_BAND_ORDERS = 6

Progress = Callable[[str, int, int], None]   # (stage, simulations done, simulations expected)


@dataclass
class Ledger:
    """What the search did, as the report reads it."""

    #: candidates fitted so far (the rule's Bonferroni count)
    tried: int = 0
    steps: list[StepRecord] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    not_identifiable: dict[str, str] = field(default_factory=dict)
    indistinguishable: list[list[str]] = field(default_factory=list)
    separating: dict[str, str] = field(default_factory=dict)
    #: residuals (every record) with the first k causes, as they stood when the (k+1)-th was sought
    stage_residuals: dict[int, dict[int, np.ndarray | None]] = field(default_factory=dict)
    responses: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Search:
    """One search's inputs and memory: the problem, the effects searched, the screening's cache."""

    problem: Problem
    specs: list[EffectSpec]
    ledger: Ledger
    progress: Progress | None = None
    screen: Screen = field(default_factory=Screen)

    def stage(self, name: str) -> None:
        if self.progress:
            self.progress(name, self.problem.ev.calls, 0)

    def warn(self, text: str) -> None:
        self.ledger.warnings.append(text)

    def limit(self, c: Cause, tried: float | None = None) -> float:
        """The rule's threshold for cause ``c``: its per-record nuisance parameters fitted on the
        held-out blocks counted (two for each harmonic in its phase, a record), Bonferroni over ``tried`` (a weighted count:
        rule.bonferroni_counts), by default the count ``c`` was named at, or the candidates tried
        so far for one not named yet."""
        if _per_record(c) and c.phase_harmonics is None:
            c.phase_harmonics, c.phase_powers = self.problem.phase_harmonics([c], 0)
        hs = c.phase_harmonics if _per_record(c) else None
        extra = 0 if hs is None else sum(2 * hs.get(b.rec, 1) for b in self.problem.held_blocks)
        if tried is None:
            tried = self.ledger.tried if c.family_count is None else c.family_count
        return threshold(extra, tried)

    def coarse_idx(self) -> list[int]:
        """The training records the fits iterate on (all are scored): every other one where that
        half still holds two records of every load the training records hold (what the screen
        needs: a contact exponent and a stiffness differ across loads, a speed dependence needs two
        speeds); else all of them."""
        p = self.problem
        train = list(p.train_idx)
        half = train[::2]
        if len(half) < 2:
            return train
        loads = Counter(round(p.recs[i].torque, 9) for i in train)
        kept = Counter(round(p.recs[i].torque, 9) for i in half)
        return half if all(kept[t] >= 2 for t in loads) else train

    def white(self, causes: Sequence[Cause]) -> bool:
        p = self.problem
        res = p.residuals(causes, p.all_idx)
        return is_white(whiteness(res, p.blocks, p.recs, _teeth(p)))


def _teeth(problem: Problem) -> tuple[int, int]:
    z1, z2 = (int(z) for z in problem.model["gear.teeth"])
    return z1, z2


def run_search(problem: Problem, specs: Sequence[EffectSpec], ledger: Ledger,
               progress: Progress | None = None) -> list[Cause]:
    """The causes of the data, found by the forward–backward search (module docstring)."""
    S = Search(problem, list(specs), ledger, progress)
    for _ in range(3):   # records compared by their spectra from here on, the floor without them
        if not problem.find_aperiodic(S.warn):
            break
        estimate_noise(problem, S.warn)
    sig = signature(problem, [])
    for s in S.specs:  # said whatever the verdict: what these data cannot show
        why = s.identifiable(sig) if s.identifiable else None
        if why:
            ledger.not_identifiable[s.name] = why
    causes: list[Cause] = []
    for _ in range(MAX_CAUSES):
        nuisance_from(S, causes)
        ledger.stage_residuals[len(causes)] = problem.residuals(causes, problem.all_idx)
        if S.white(causes):
            break
        before = causes
        new = forward_step(S, causes)
        if new is None:
            break
        causes = list(causes) + [new]
        refine_speeds(S, causes)
        estimate_noise(problem, S.warn, causes)
        if nuisance_from(S, causes) or len(causes) > 1:
            causes = refit_jointly(S, causes)
            causes, newest_dropped = backward(S, causes, new)
            if newest_dropped or not still_itself(S, causes):
                causes = before
                ledger.stage_residuals = {k: r for k, r in ledger.stage_residuals.items() if k <= len(causes)}
                estimate_noise(problem, S.warn, causes)
                break
    causes = swap_lookalikes(S, causes)
    if causes and len(S.coarse_idx()) < len(problem.train_idx):
        # the final values from every training record: the search's coarse optimum can leave the
        # record most sensitive to a parameter a line (a damping ratio 5e-5 off its full-data value
        # left 20 x the noise power at one point near the mesh resonance)
        causes = refit_jointly(S, causes, coarse=False)
    nuisance_from(S, causes)
    # the residual with every cause is the final values' (a swap or the last refit moved them)
    ledger.stage_residuals[len(causes)] = problem.residuals(causes, problem.all_idx)
    say_undetermined(S, causes)
    return causes


def forward_step(S: Search, causes: list[Cause]) -> Cause | None:
    """One forward step: the propose stage's candidates fitted, scored on the held-out blocks, and
    the best named when the rule passes it (None: none passes)."""
    p, L = S.problem, S.ledger
    sig = signature(p, causes)
    S.stage(f"screening candidates (cause {len(causes) + 1})")
    prop = propose(p, causes, S.specs, sig, S.screen, excluded=tuple(L.not_identifiable))
    held_before = p.score(causes, heldout=True)
    train_before = p.score(causes, heldout=False)
    todo = _to_fit(S, prop)
    coarse_blocks = [b for b in p.train_blocks if b.rec in S.coarse_idx()]
    base = chi2_of(p, [causes], S.coarse_idx(), coarse_blocks)[0]
    share = sum(b.bins.size for b in coarse_blocks) / max(sum(b.bins.size for b in p.train_blocks), 1)
    # the next ranked candidates that could pass the rule: each takes the place of one refused by
    # its effect's gates (a stand-in gives way, it does not end the step)
    limit0 = threshold(0, L.tried + 1)
    spare = [c.cause for c in prop.ranked[BREADTH:]
             if prop.removed(c) > limit0 and all(c.cause is not x for x in todo)]
    fits: list[tuple[Fitness, Fitness, Cause]] = []
    race = math.inf
    queue = list(todo)
    while queue:
        cand = queue.pop(0)
        S.stage(f"fitting {cand.name}")
        reach = base if is_calibration(cand.spec) else min(base, race * share)
        c = None
        for f, unc in _fits_from_starts(S, causes, cand, prop, reach if math.isfinite(reach) else None):
            absorb_record_shares(p, causes + [f])
            if f.spec.low_band:
                f, unc_low = low_band_refit(S, causes, f)
                unc.update(unc_low)
            held = p.score(causes + [f], heldout=True)
            train = p.score(causes + [f], heldout=False)
            if f.spec.canonical:
                f.params = f.spec.canonical(p.model, f.params)
            f.uncertainty = uncertainty_of(f, unc)
            if passes_gates(p, causes, f):
                c = f
                break
            if f.spec.gated_start is None or not f.spec.gated_start(p, f.params):
                break
        if c is None:
            if spare:
                queue.append(spare.pop(0))
            continue
        c.heldout_gain, c.fit_gain = gain_of(held, held_before), gain_of(train, train_before)
        fits.append((held, train, c))
        # a later candidate's fit stops where it cannot come within the rule's threshold of the best
        # training chi2 so far: it could neither win the step nor tie with its best (budget)
        race = min(race, train.chi2 + limit0)
    L.steps.append(StepRecord(len(causes), [(c.name, dict(c.params), c.heldout_gain, c.fit_gain, h.chi2 + t.chi2)
                                            for h, t, c in fits]))
    if not fits:
        return None
    fits.sort(key=lambda f: f[0].chi2)
    counts = bonferroni_counts([train_before.chi2 - t.chi2 for _, t, _ in fits], L.tried)
    L.tried += len(fits)
    for n, (held, _, best) in enumerate(fits):
        if not passes(held_before, held, S.limit(best, counts[n])):
            return None   # the best explanation left fails the rule: the step names nothing
        if off_nominal(S, sig, best):
            break
    else:
        return None
    best.family_count = counts[n]
    for h, _, other in fits[n + 1:]:
        # the named cause's advantage is what is tested: at the count it was named at
        if other.name != best.name and ties(held, h, S.limit(other, best.family_count)):
            call_indistinguishable(S, best, other)
    return best


def _to_fit(S: Search, prop: Proposal) -> list[Cause]:
    """The candidates a step fits: the best BREADTH predicted to be able to pass the rule,
    and the best start at the remaining line."""
    limit = threshold(0, S.ledger.tried + 1)
    best = prop.removed(prop.ranked[0]) if prop.ranked else 0.0
    todo: list[Cause] = []
    for cand in prop.ranked[:BREADTH]:
        removed = prop.removed(cand)
        if removed <= limit:
            break  # predicted to remove too little to ever pass the rule: no fit
        if todo and cand.cause.spec.side == "model" and removed < FIT_FRACTION * best:
            continue
        todo.append(cand.cause)
    line = prop.line_candidate(todo, limit)
    if line is not None:
        todo.append(line.cause)
    return todo


def _fits_from_starts(S: Search, causes: Sequence[Cause], cand: Cause, prop: Proposal,
                      give_up: float | None) -> list[tuple[Cause, dict[str, float]]]:
    """The candidate fitted from its screened start and the effect's alternates, least training
    chi2 first; a start that cannot get below ``give_up`` (a chi2) is dropped. An effect's
    ``later`` parameters (EffectSpec.later) are fitted with the rest from each start, and again
    from the fit of the rest with them held."""
    out: list[tuple[float, int, Cause, dict[str, float]]] = []
    def fit(start: Cause, only: Sequence[str] | None = None) -> tuple[Cause | None, float, dict[str, float]]:
        fitted, chi, unc = levenberg_marquardt(S.problem, causes, [start], S.problem.train_idx, S.problem.train_blocks,
                                               max_iter=cand.spec.fit_iterations, coarse_idx=S.coarse_idx(),
                                               give_up=give_up, only=only)
        return (None if give_up is not None and not math.isfinite(chi) else fitted[0]), chi, unc

    for n, start in enumerate([cand] + prop.alternates.get(cand.name, [])):
        tries = [start]
        held = [q for q in start.spec.later if q in start.params]
        if held:   # EffectSpec.later: also the others first, then all from there; the better fit kept
            first, _, _ = fit(start, only=[q.name for q in start.spec.parameters if q.name not in held])
            tries += [first] if first is not None else []
        for s in tries:
            fitted, chi, unc = fit(s)
            if fitted is not None:
                out.append((chi, n, fitted, unc))
    out.sort(key=lambda t: (t[0] if t[0] == t[0] else math.inf, t[1]))
    return [(f, unc) for _, _, f, unc in out]


def off_nominal(S: Search, sig: Signature, c: Cause) -> bool:
    """Whether a one-parameter calibration moved from its nominal by at least NOMINAL_RESOLUTION
    (relative); closer, it is reported as not moved (said in the warnings) and not named."""
    if not is_calibration(c.spec):
        return True
    nominal = near_nominal(c, sig)
    if nominal is None:
        return True
    S.warn(f"{c.name} fitted at {params_text(c.params)}, within {100 * NOMINAL_RESOLUTION:.0f} % of its nominal "
           f"{nominal:.4g} (held-out gain {c.heldout_gain:.3g}): not named")
    return False


def near_nominal(c: Cause, sig: Signature) -> float | None:
    """The nominal of one-parameter calibration ``c`` when ``c`` lies within NOMINAL_RESOLUTION
    (relative) of it, else None (also when it has no nominal, or a zero one)."""
    nominal = calibration_nominal(c.spec, c.spec.starts(sig))
    if not nominal or abs(float(c.params[c.spec.parameters[0].name]) / nominal - 1.0) >= NOMINAL_RESOLUTION:
        return None
    return nominal


def call_indistinguishable(S: Search, named: Cause, other: Cause) -> None:
    """``other`` fits the data as well as ``named`` (rule.ties): listed, with the measurement that
    would separate them (the effects' lookalikes)."""
    if [named.name, other.name] in S.ledger.indistinguishable:
        return   # (found again at a later step: said once)
    S.ledger.indistinguishable.append([named.name, other.name])
    S.ledger.separating[f"{named.name}/{other.name}"] = named.spec.lookalikes.get(
        other.name, other.spec.lookalikes.get(named.name, "another operating point (speed or load)"))


def passes_gates(problem: Problem, others: Sequence[Cause], c: Cause) -> bool:
    """Whether cause ``c`` beside ``others`` is the effect it claims to be: its fit bounds what makes
    it this effect (EffectSpec.determined) and it shows where only it can act (EffectSpec.shows)."""
    return determined(c) and (c.spec.shows is None or c.spec.shows(problem, others, c))


def determined(c: Cause) -> bool:
    """Whether every parameter of ``c.spec.determined`` is inside its range (not within 1 % of a
    bound) and lies rule.determined_sigmas() of its 1-sigma from zero (a parameter that makes the
    effect what it is, which the fit cannot tell from zero, leaves it not that effect)."""
    sigmas = determined_sigmas()
    for name in c.spec.determined:
        if name not in c.params:
            continue
        v, par = float(c.params[name]), c.spec.parameter(name)
        if not (par.low * 1.01 < v < par.high / 1.01 if par.low > 0 else par.low < v < par.high):
            return False
        if name in c.uncertainty and not sigmas * abs(float(c.uncertainty[name])) <= abs(v):
            return False
    return True


def low_band_refit(S: Search, fixed: Sequence[Cause], c: Cause, coarse: bool = True) -> tuple[Cause, dict[str, float]]:
    """``c``'s low-band parameters fitted again on the lines below its fraction of the mesh
    frequency (EffectSpec.low_band), the others held."""
    p = S.problem
    names, fraction = c.spec.low_band  # type: ignore[misc]
    fraction = float(fraction(c.params)) if callable(fraction) else float(fraction)
    z = int(p.model["gear.teeth"][0 if c.params.get("shaft", "pinion") == "pinion" else 1])
    if fraction * z < LOW_BAND_ORDERS:
        return c, {}
    low = below_mesh_order(p, p.train_blocks, fraction)
    refit, _, unc = levenberg_marquardt(p, list(fixed), [c], p.train_idx, low, only=names,
                                        coarse_idx=S.coarse_idx() if coarse else None, reuse=True)
    return refit[0], unc


def refit_jointly(S: Search, causes: list[Cause], coarse: bool = True) -> list[Cause]:
    """Every cause refitted at once (a few Levenberg–Marquardt iterations from their values, the
    low-band parameters then on their band); the held-out gains stay those of their steps.
    ``coarse``: iterate on every other training record (Search.coarse_idx), as the search does;
    else on all of them (the final values: a record left out of the iterations may be the one most
    sensitive to a parameter, and a coarse optimum then leaves it a line)."""
    S.stage("refitting the causes jointly" + ("" if coarse else " on every training record"))
    p = S.problem
    gains = [c.heldout_gain for c in causes]
    causes, _, unc = levenberg_marquardt(p, [], causes, p.train_idx, p.train_blocks,
                                         max_iter=4, coarse_idx=S.coarse_idx() if coarse else None, reuse=True)
    absorb_record_shares(p, causes)
    for k, c in enumerate(causes):
        if c.spec.low_band:
            causes[k], unc_low = low_band_refit(S, causes[:k] + causes[k + 1:], c, coarse)
            unc.update(unc_low)
    for c, g in zip(causes, gains):
        c.heldout_gain = g
        c.uncertainty = uncertainty_of(c, unc)
    return causes


def backward(S: Search, causes: list[Cause], newest: Cause) -> tuple[list[Cause], bool]:
    """The rule, backwards, after a joint refit: each cause must still remove more held-out chi2
    than its threshold against the others at their joint values; the one that carries least is
    dropped while one does not (the rest refitted). A calibration that the refit took back to its
    nominal, or one that fitted another cause's form mismatch, goes so. Returns the causes left and
    whether ``newest`` (the step's cause) was dropped (the step is then undone)."""
    p = S.problem
    while causes:
        full = p.score(causes, heldout=True)
        costs = [statistic(p.score(causes[:k] + causes[k + 1:], heldout=True), full) for k in range(len(causes))]
        k = weakest(costs, [S.limit(c) for c in causes])
        if k is None:
            return causes, False
        c = causes[k]
        others = [x.name for x in causes if x is not c]
        S.warn(f"{c.name} ({params_text(c.params)}) dropped: refitted jointly"
               f"{' with ' + ', '.join(others) if others else ''}, it removes only {costs[k]:.3g} of the held-out "
               f"chi2 (over the residual's dispersion where it acts), not more than the rule's {S.limit(c):.3g}")
        causes = causes[:k] + causes[k + 1:]
        if c is newest:
            return causes, True
        if causes:
            causes = refit_jointly(S, causes)
    return causes, False


def still_itself(S: Search, causes: list[Cause]) -> bool:
    """The newest cause, once all are refitted jointly, must still be the effect it claims to be
    (passes_gates): the refit can walk it out of what makes it this effect."""
    if not causes:
        return True
    newest, rest = causes[-1], causes[:-1]
    if passes_gates(S.problem, rest, newest):
        return True
    S.warn(f"{newest.name} was added ({params_text(newest.params)}) and dropped again: refitted jointly"
           f"{' with ' + ', '.join(c.name for c in rest) if rest else ''}, its fit no longer bounds what makes it "
           f"this effect or no longer shows where only it can act")
    return False


def swap_lookalikes(S: Search, causes: list[Cause]) -> list[Cause]:
    """Where the causes found leave more than the noise, each one named at a step where another
    effect fitted as well (indistinguishable) is tried again as that other, refitted jointly with
    the rest; the other replaces it when the rule passes the swap (it takes the held-out chi2 down
    by more than its threshold). At its step the two may differ only under a larger cause not yet
    found (a gear's runout and its encoder's eccentricity make the same once-per-revolution line,
    but only the runout modulates the mesh)."""
    L, p = S.ledger, S.problem
    if not causes or not L.indistinguishable or S.white(causes):
        return causes
    held = p.score(causes, heldout=True)
    for pair in list(L.indistinguishable):
        named, other = pair
        step = next((st for st in reversed(L.steps) if any(c[0] == named for c in st.candidates)
                     and any(c[0] == other for c in st.candidates)), None)
        if step is None:
            continue
        fit = next(cand for cand in step.candidates if cand[0] == other)
        was = slot(p.model, Cause(spec(named), dict(next(c[1] for c in step.candidates if c[0] == named))))
        k = next((j for j, c in enumerate(causes) if slot(p.model, c) == was), None)
        if k is None or slot(p.model, Cause(spec(other), dict(fit[1]))) in {slot(p.model, c) for c in causes}:
            continue
        S.stage(f"{other} in place of {named}")
        alt = causes[:k] + [Cause(spec(other), dict(fit[1]))] + causes[k + 1:]
        alt[k].heldout_gain, alt[k].fit_gain = fit[2], fit[3]
        alt = refit_jointly(S, alt)
        h = p.score(alt, heldout=True)
        if not passes_gates(p, alt[:k] + alt[k + 1:], alt[k]) or not passes(held, h, S.limit(alt[k])):
            continue
        S.warn(f"{other} ({params_text(alt[k].params)}) replaces {named}, indistinguishable from it at its step: "
               f"with every cause found, it takes the held-out chi2 from {held.chi2:.6g} to {h.chi2:.6g}")
        L.indistinguishable.remove(pair)
        L.separating.pop(f"{named}/{other}", None)
        causes, held = alt, h
    return causes


def nuisance_from(S: Search, causes: Sequence[Cause]) -> bool:
    """Each record's speed and drift nuisance columns from the response of ``causes``, not the
    nominal's, where they leave the residual near the noise (level at most NUISANCE_LEVEL): a speed
    or drift error moves the response the data hold, which the causes' response is the model's
    account of. Returns whether it set them."""
    if not causes:
        return False
    p = S.problem
    model = p.model_of(list(causes))
    res = p.residuals(causes, p.all_idx)
    if fitness(res, p.blocks).level > NUISANCE_LEVEL:
        return False
    for i, r in enumerate(p.recs):
        info = None if r.angle_tracked else p.ev.info(model, i)
        if info is not None:
            r.speed_sensitivity = info["speed_sensitivity"]
    rewhiten(p)
    return True


def refine_speeds(S: Search, causes: Sequence[Cause]) -> None:
    """A cause found may have biased a record's speed (a ripple in Hz does not repeat every
    revolution): once the residual is near the noise, the speed error it still shows is applied,
    and the records simulated again where it is determined (rule.determined_sigmas() of its 1-sigma
    under the record's noise: a smaller move is the noise's own)."""
    p = S.problem
    res = p.residuals(causes, p.all_idx)
    if fitness(res, p.blocks).level > NUISANCE_LEVEL:
        return
    moved: set[int] = set()
    for i, r in enumerate(p.recs):
        bl = [b for b in p.blocks if b.rec == i]
        if res[i] is None or not bl or r.angle_tracked:
            continue
        c = float(np.mean([b.speed_coefficient(b.raw_spectrum(res[i])) for b in bl]))
        sigma = math.sqrt(sum(b.speed_sigma() ** 2 for b in bl)) / len(bl)
        if abs(c) > determined_sigmas() * sigma:
            r.rpm += c
            moved.add(i)
    if moved:
        S.stage("refining the speeds")
        S.ledger.stage_residuals.clear()
        for key in [k for k in p.ev.cache if k[1] in moved]:
            del p.ev.cache[key]
        S.screen.clear()
        p.memory.clear()
        nominal = p.residuals([], p.all_idx)
        for i, r in enumerate(p.recs):
            info = p.ev.info(p.model, i)
            if info is not None and nominal[i] is not None and not r.angle_tracked:
                r.speed_sensitivity = info["speed_sensitivity"]
        rewhiten(p)


def say_undetermined(S: Search, causes: Sequence[Cause]) -> None:
    """A found cause's parameters the data cannot determine (EffectSpec.undetermined) are said, in
    the cause's ``not_identifiable``, the document's ``not_identifiable`` and the warnings; the
    fitted values stay."""
    p = S.problem
    band = min(r.band_hz[1] for r in p.recs)
    torques = sorted({float(r.torque) for r in p.recs})
    for c in causes:
        if c.spec.undetermined is None:
            continue
        for name, why in c.spec.undetermined(p.model, c.params, band, torques).items():
            c.not_identifiable.append(name)
            S.ledger.not_identifiable[f"{c.name}.{name}"] = why
            S.warn(f"{c.name}: {name} = {c.params[name]:.5g} is not identifiable: {why}")
