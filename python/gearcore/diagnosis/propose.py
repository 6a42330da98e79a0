"""The propose stage: candidates for the next cause, by any heuristic (the effects' starts read
from the residual's signature, the remaining line's hypotheses, calibrations scanned over their
range), each start screened by the chi2 a best multiple of its simulated effect would leave on a few
training records. Nothing here names a cause: the screening only orders what the fit stage tries,
and drops what could not pass the rule (rule.threshold) even if fitted perfectly."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..model import Model
from . import calibrate
from .fit import Cause, Problem, _per_record, whitened_vector
from .lines import remaining_lines
from .registry import EffectSpec
from .signature import Signature

@dataclass
class Candidate:
    """A screened start: the training chi2 (dimensionless) a best multiple of its effect would
    leave on the screening records, and the start moved to that multiple."""

    chi2_left: float
    cause: Cause


@dataclass
class Proposal:
    """What the propose stage gives the fit stage for one step."""

    #: the best start of each effect, best first
    ranked: list[Candidate]
    #: every screened start, best first
    scored: list[Candidate]
    #: the screening chi2 of the causes already named (what a candidate's chi2_left is compared with)
    chi2_before: float
    #: per harmonic effect, the (parameter, value) of its starts placed at the remaining line
    line_values: dict[str, list[tuple[str, float]]] = field(default_factory=dict)
    #: per effect, the screened starts after its best that are fitted too (EffectSpec.fit_starts)
    alternates: dict[str, list[Cause]] = field(default_factory=dict)

    def removed(self, c: Candidate) -> float:
        """The screening chi2 a candidate is predicted to remove (dimensionless)."""
        return self.chi2_before - c.chi2_left

    def line_candidate(self, chosen: Sequence[Cause], limit: float) -> Candidate | None:
        """The best screened start of any harmonic effect at the remaining line, to be fitted beside
        the step's ``chosen`` candidates when it is not among them and is predicted to remove more
        than ``limit`` (rule.threshold, dimensionless): that line is off the mesh harmonics, where
        no calibration acts, and its start must not wait behind candidates that screen better on the
        mesh-periodic mismatch, nor behind its own effect's best start elsewhere."""
        for cand in self.scored:   # best first
            c = cand.cause
            if not any(k in c.params and abs(float(c.params[k]) - v) <= 1e-9 * max(abs(v), 1.0)
                       for k, v in self.line_values.get(c.name, [])):
                continue
            if self.removed(cand) <= limit or any(c is x for x in chosen):
                return None
            return cand
        return None


class Screen:
    """The screening's memory across the steps of one diagnosis: the records screened on, and the
    effect (residual change) of every start simulated there, so that a later step simulates only
    new starts (the effects of small causes add)."""

    def __init__(self) -> None:
        self.subset: list[int] = []
        #: start key -> (its linear parameter's value, residual change per screening record)
        self.effects: dict[tuple, tuple[float, dict[int, np.ndarray]]] = {}

    def clear(self) -> None:
        self.effects.clear()


def signature(problem: Problem, causes: Sequence[Cause]) -> Signature:
    """The residual's signature (what the effects read their starts from) on the training records."""
    res = problem.residuals(causes, problem.train_idx)
    lost = any((problem.ev.info(problem.model, i) or {}).get("contact_class") == "double_sided"
               for i in problem.all_idx)
    return Signature(problem.model, [problem.recs[i] for i in problem.train_idx],
                     [res[i] for i in problem.train_idx], lost)


def propose(problem: Problem, causes: Sequence[Cause], specs: Sequence[EffectSpec], sig: Signature,
            screen: Screen, excluded: Sequence[str] = ()) -> Proposal:
    """Every effect's starts (but those of ``excluded`` effects and of slots ``causes`` hold)
    screened on the records the nominal misses most, best first (see the module docstring)."""
    causes = list(causes)
    base_res = problem.residuals(causes, problem.train_idx)
    remaining = remaining_lines(problem, base_res)
    if not screen.subset:
        screen.subset = calibrate.screen_records(problem, base_res)
    subset = screen.subset
    blocks = [b for b in problem.train_blocks if b.rec in subset]
    r0 = whitened_vector(base_res, blocks)
    scored: list[Candidate] = []
    line_values: dict[str, list[tuple[str, float]]] = {}
    taken = {slot(problem.model, c) for c in causes}   # (an encoder's error at another order: the terms add)
    named = {c.name for c in causes}
    for s in specs:
        if (s.name in named and s.measurement is None) or s.name in excluded:
            continue
        if calibrate.worth_scanning(s, sig):   # a calibration scanned over its range, not linearised
            scanned = calibrate.scan_start(problem, causes, s, subset, blocks) if s.starts(sig) else None
            scored += [Candidate(*scanned)] if scanned else []
            continue
        own = [st for st in s.starts(sig) if slot(problem.model, Cause(s, s.normalise(st))) not in taken]
        at_line, line_values[s.name] = _line_starts(s, own, remaining)
        starts = [_perturbed(Cause(s, s.normalise(st))) for st in own[:s.max_starts] + at_line]
        starts = [c for c in starts if slot(problem.model, c) not in taken]
        nominal = calibration_nominal(s, own)
        found = _score_starts(problem, screen, causes, subset, base_res, blocks, r0, starts, nominal)
        # the start whose best multiple of the step is largest, if that multiple is above 1
        far = max(found, key=lambda a: abs(a[2]), default=None) if nominal is not None else None
        if far is not None and abs(far[2]) > 1.0:
            # the 2 % step's best multiple extrapolates beyond the step: a change that large moves a
            # resonance, and the linearisation may point the wrong way; screened again from starts
            # of the predicted change's own size, either side of the nominal
            extra = [Cause(s, s.normalise(st)) for st in _calibration_starts(s, nominal, far[1])]
            found += _score_starts(problem, screen, causes, subset, base_res, blocks, r0, extra, nominal)
        scored += [Candidate(chi, c) for chi, c, _ in found]
    scored.sort(key=lambda t: t.chi2_left)
    alternates = {s.name: _alternates(problem, s, [c.cause for c in scored if c.cause.name == s.name]) for s in specs}
    best: dict[str, Candidate] = {}
    for c in scored:
        if c.cause.name not in best or c.chi2_left < best[c.cause.name].chi2_left:
            best[c.cause.name] = c
    ranked = sorted(best.values(), key=lambda t: t.chi2_left)
    return Proposal(ranked, scored, float(r0 @ r0) if r0 is not None else 0.0, line_values, alternates)


def _alternates(problem: Problem, s: EffectSpec, starts: Sequence[Cause]) -> list[Cause]:
    """The screened starts fitted after the best (``starts``: the effect's, best first): the next
    ``fit_starts - 1``, and where one of those may be refused by the effect's gate
    (EffectSpec.gated_start), the best that cannot be as well."""
    alts = list(starts[1:s.fit_starts])
    if s.gated_start is not None and any(s.gated_start(problem, c.params) for c in starts[:s.fit_starts]):
        extra = next((c for c in starts[s.fit_starts:] if not s.gated_start(problem, c.params)), None)
        if extra is not None:
            alts.append(extra)
    return alts


def _screened(c: Cause, subset: Sequence[int]) -> Cause:
    """The start as screened: a cause whose phase is profiled per record with its first harmonic
    alone (the screen proposes; the fit chooses the harmonics its response needs)."""
    if not _per_record(c) or c.phase_harmonics is not None:
        return c
    out = c.copy()
    out.phase_harmonics = {i: 1 for i in subset}
    return out


def _score_starts(problem: Problem, screen: Screen, causes: Sequence[Cause], subset: Sequence[int], base_res: dict,
                  blocks: Sequence, r0: np.ndarray, starts: Sequence[Cause],
                  nominal: float | None) -> list[tuple[float, Cause, float]]:
    """(chi2 left, the start at its best multiple, that multiple) of each start: simulated on the
    screening records unless its effect is known (a harmonic with its quadrature)."""
    quads = [_quadrature(c) for c in starts] if starts and starts[0].spec.harmonic else []
    new = [c for c in list(starts) + quads if _effect_key(c) not in screen.effects]
    outs = problem.residuals_many([list(causes) + [_screened(c, subset)] for c in new], subset)
    for c, res in zip(new, outs):
        if all(res[i] is not None for i in subset):
            screen.effects[_effect_key(c)] = (_linear_value(c), {i: res[i] - base_res[i] for i in subset})
    scored = []
    for n, c in enumerate(starts):
        if _effect_key(c) not in screen.effects:
            continue
        d = _effect(screen, c, blocks)   # the start's effect, linearised
        if quads and _effect_key(quads[n]) in screen.effects:
            D = np.column_stack([d, _effect(screen, quads[n], blocks)])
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


def _effect(screen: Screen, c: Cause, blocks: Sequence) -> np.ndarray:
    """Whitened change of the residual that start ``c`` makes (its stored effect, scaled to its
    linear parameter's value), sign such that the residual with it is r0 - effect."""
    value, effect = screen.effects[_effect_key(c)]
    k = _linear_value(c) / value if value else 1.0
    return -k * whitened_vector(effect, blocks)


def _line_starts(s: EffectSpec, own: Sequence[dict[str, Any]],
                 remaining: Sequence[tuple[str, float]]) -> tuple[list[dict[str, Any]], list[tuple[str, float]]]:
    """Starts of a harmonic effect at the remaining line(s) (lines.remaining_lines) that its own
    starts do not already hold (its first start moved to that frequency or order), and the
    (parameter, value) pairs placed there."""
    values: list[tuple[str, float]] = []
    if not s.harmonic or not own or not remaining:
        return [], values
    names = {q.name for q in s.parameters}
    out: list[dict[str, Any]] = []
    for unit, value in remaining:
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
        values.append((key, v))
    return out, values


def _linear_value(c: Cause) -> float:
    name = c.spec.linear_scale
    return float(c.params[name]) if name and name in c.params else 1.0



def slot(model: Model, c: Cause) -> tuple:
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


#: a calibration's start is its nominal moved by this (relative) so that its screen shows a direction:
#: two of the resolution calibrations are reported at, so that the start is itself a calibration
#: "moved" and its best multiple resolves the resolution
CALIBRATION_STEP = calibrate.NOMINAL_RESOLUTION * 2.0


def is_calibration(s: EffectSpec) -> bool:
    """A model number off by a factor or of another value: one parameter, no line, no depth."""
    return s.overrides is not None and len(s.parameters) == 1 and not s.linear_scale and not s.harmonic


def calibration_nominal(s: EffectSpec, own: Sequence[dict[str, Any]]) -> float | None:
    """A one-parameter calibration's nominal value (its own start), else None."""
    if not is_calibration(s) or not own:
        return None
    v = own[0].get(s.parameters[0].name)
    return float(v) if isinstance(v, (int, float)) else None


def _calibration_starts(s: EffectSpec, nominal: float, predicted: Cause) -> list[dict[str, Any]]:
    """Starts of a one-parameter calibration either side of its ``nominal`` by the change the
    linearised screen predicted (``predicted``, its best multiple of the CALIBRATION_STEP step), clipped to its
    range: a change of 20-30 % (a mesh stiffness, a contact exponent) moves a resonance, and the
    response to a 2 % step from the nominal then points the wrong way; a step of the change's own
    size does not. None that lies within CALIBRATION_STEP of the nominal."""
    q = s.parameters[0]
    change = abs(float(predicted.params[q.name]) - nominal)
    out = []
    for sign in (-1.0, 1.0):
        v = float(np.clip(nominal + sign * change, q.low, q.high))
        if abs(v - nominal) > CALIBRATION_STEP * abs(nominal):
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
            nominal = float(p[q.name]) / (1.0 + CALIBRATION_STEP)   # _perturbed moved the nominal start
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
            p[n] = float(p[n]) * (1.0 + CALIBRATION_STEP)
    return c.copy(p)
