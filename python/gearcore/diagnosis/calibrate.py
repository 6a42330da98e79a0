"""Starts of the calibrations (one model number off: k0, n, xi, the backlash) from a scan over
their whole range, not from a linearisation at the nominal.

A calibration's chi2 is far from quadratic in its parameter: a 12-28 % stiffness change moves the
resonances by 6-13 %, across their half-power width, so the residual's change at the nominal
(+2 %) predicts neither the value nor the gain, and Levenberg–Marquardt from such a start stops in
a side valley; another cause (a partial fit of another calibration, a shaft mode) then wins the
step and the rest is soaked up by stand-ins. The scan evaluates the chi2 on the screening
records at a grid finer than the valley around the truth (effects._calibration.SCAN_STEPS), takes
the best grid point and a parabola through it and its neighbours: one batch of simulations, a
start inside the truth's valley and the chi2 actually left there (the screen's score).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from .compare import Block
from .effects._calibration import SCAN_STEPS
from .fit import Cause, Problem, levenberg_marquardt, uncertainty_of, whitened_vector
from .registry import EffectSpec
from .signature import Signature


def scanned(s: EffectSpec) -> bool:
    """Whether ``s`` is a one-parameter calibration screened by a scan."""
    return s.name in SCAN_STEPS and s.overrides is not None and len(s.parameters) == 1


#: a calibration is scanned when at least this share of the residual's synchronous energy is at
#: the mesh orders (Signature.mesh_fraction): it changes nothing else. Below, a fault's or a
#: runout's residual (~1/z1 there), it is screened by the linearisation and costs one simulation
SCAN_MESH_FRACTION = 0.3
#: ... and the residual at the mesh orders is at least this share of the measurement there
#: (Signature.mesh_change): a smaller change is linear enough for the screen's linearisation
SCAN_MESH_CHANGE = 0.05


def worth_scanning(s: EffectSpec, sig: Signature) -> bool:
    """Whether calibration ``s`` is scanned against the residual of ``sig``."""
    return scanned(s) and sig.mesh_fraction >= SCAN_MESH_FRACTION and sig.mesh_change >= SCAN_MESH_CHANGE


def screen_records(problem: Problem, residuals: dict[int, np.ndarray | None], count: int) -> list[int]:
    """The ``count`` training records the screen (and the scans) read: the worst-fitted record
    (mean square of ``residuals``) at each load first, worst loads first, then the worst of the rest.

    A contact exponent changes the load-dependent stiffness n k0 (F/k0)^((n-1)/n), a stiffness scale
    changes it alike at every load: at one load the two changes are much alike, across loads they
    are not (an n 0.17 low beside a smoothed stiffness wave: both screening records at 5000 N m, the
    exponent's scan on top of a compromise k0 stayed at its nominal and it was never fitted). One
    record per load keeps the load dependence in every screen."""
    ms = {i: float(np.mean(residuals[i] ** 2)) if residuals.get(i) is not None else -math.inf
          for i in problem.train_idx}
    ranked = sorted(problem.train_idx, key=lambda i: -ms[i])
    per_load: dict[float, int] = {}
    for i in ranked:   # the worst of each load, in the order of their misfit
        per_load.setdefault(float(problem.recs[i].torque), i)
    chosen = set(list(per_load.values())[:count])
    chosen |= set([i for i in ranked if i not in chosen][:count - len(chosen)])
    return [i for i in ranked if i in chosen]   # worst first, as before


def grid(s: EffectSpec) -> np.ndarray:
    """The scan's values of ``s``'s parameter over its range (both ends included)."""
    q = s.parameters[0]
    spacing, step = SCAN_STEPS[s.name]
    if spacing == "log":
        n = int(math.ceil(math.log(q.high / q.low) / step)) + 1
        return np.geomspace(q.low, q.high, n)
    n = int(math.ceil((q.high - q.low) / step)) + 1
    return np.linspace(q.low, q.high, n)


def _chi2(problem: Problem, sets: Sequence[Sequence[Cause]], idx: Sequence[int], blocks: Sequence[Block]) -> list[float]:
    out = []
    for res in problem.residuals_many(sets, idx):
        w = whitened_vector(res, blocks)
        out.append(math.inf if w is None else float(w @ w))
    return out


#: a scan's best grid point whose neighbours both leave at least this many times its chi2 sits in a
#: valley narrower than the grid (a response that switches near the truth) ...
NARROW_VALLEY = 3.0
#: ... searched between those neighbours (bounded Brent) with at most this many more evaluations
NARROW_EVALUATIONS = 6


def scan_start(problem: Problem, causes: Sequence[Cause], s: EffectSpec, idx: Sequence[int],
               blocks: Sequence[Block]) -> tuple[float, Cause] | None:
    """(chi2 left, the cause at its best value) of calibration ``s`` added to ``causes``, scanned
    over its range on the records ``idx`` (their ``blocks``); None when no value simulates."""
    q = s.parameters[0]
    values = grid(s)
    log = SCAN_STEPS[s.name][0] == "log"
    chis = _chi2(problem, [list(causes) + [Cause(s, {q.name: float(v)})] for v in values], idx, blocks)
    k = int(np.argmin(chis))
    if not math.isfinite(chis[k]):
        return None
    best, chi_best = float(values[k]), chis[k]
    if 0 < k < values.size - 1 and min(chis[k - 1], chis[k + 1]) >= NARROW_VALLEY * chis[k]:
        # a valley narrower than the grid: searched between the neighbours, not read off a parabola
        # (n 1.3 beside a gear runout: chi2 2.8e8, 5.0e7, 1.4e9 at n 1.19, 1.26, 1.34, and 7.3e5 at 1.3;
        # the parabola's vertex lay at 1.24, the exponent was screened fifth and never fitted)
        u0, u1 = (np.log(values[k - 1:k + 2:2]) if log else values[k - 1:k + 2:2])
        seen: list[tuple[float, float]] = []

        def chi_at(u: float) -> float:
            v = float(np.exp(u) if log else u)
            chi = _chi2(problem, [list(causes) + [Cause(s, {q.name: v})]], idx, blocks)[0]
            seen.append((chi, v))
            return chi

        minimize_scalar(chi_at, bounds=(float(u0), float(u1)), method="bounded",
                        options={"maxiter": NARROW_EVALUATIONS, "xatol": 1e-3 * float(u1 - u0)})
        chi_v, v = min(seen)
        if chi_v < chi_best:
            best, chi_best = v, chi_v
    elif 0 < k < values.size - 1 and all(math.isfinite(chis[j]) for j in (k - 1, k + 1)):
        u = np.log(values[k - 1:k + 2]) if log else values[k - 1:k + 2]
        a, b, c = chis[k - 1:k + 2]
        den = a - 2 * b + c
        if den > 0:   # the parabola's vertex, within the neighbours' interval
            shift = 0.5 * (a - c) / den * (u[2] - u[0]) / 2
            v = float(np.exp(u[1] + shift) if log else u[1] + shift)
            chi_v = _chi2(problem, [list(causes) + [Cause(s, {q.name: v})]], idx, blocks)[0]
            if chi_v < chi_best:
                best, chi_best = v, chi_v
    return chi_best, Cause(s, {q.name: best})


#: a calibration fitted alone that removes this much of the training RMS but fails the held-out
#: test hints at a second calibration it is traded against (n and xi, k0 and n)
PAIR_MIN_FIT_GAIN = 0.05
PAIR_FIRSTS = 2   # this many such calibrations are tried as the first of a pair
#: a rival pair is fitted only when its scan leaves less than this share of the winner's chi2 on the
#: screening records (a single calibration's truth: the other's scan stays at its nominal, ~1). The
#: scan holds the winner at its compromise, which soaks up most of what the second would remove
#: (k0 7 % high and n 0.27 low: n fitted alone at 1.17, the stiffness's scan over it left 0.69 of
#: the winner's chi2; the pair fitted jointly comes to both truths): a gain of a fifth is enough
PAIR_SCAN_LEFT = 0.8


def joint_pair(run, causes: Sequence[Cause]) -> list[Cause] | None:
    """Two calibrations that only explain the data together, or None.

    When the last selection step failed but calibrations fitted alone removed much of the training
    residual, each of them (the best ``PAIR_FIRSTS``) is held at its fitted value while every other
    calibration is scanned over its range; the pair whose scan leaves least is fitted jointly and
    accepted by the step's rules (held-out chi2 and gain, BIC for two parameters). An n off by 0.45
    beside a damping five times lower moves the resonances and their heights at once: alone, each
    fit compensates the other's error and does not generalise to the held-out blocks."""
    if not run.steps or not run.screen_subset:
        return None
    return _pair(run, causes, _firsts(run, None), list(causes)) or completion(run, causes)


def completion(run, causes: Sequence[Cause]) -> list[Cause] | None:
    """The calibrations found so far refitted jointly with one more, or None.

    Calibrations all move the same resonances, so one that is missing biases those found: beside a
    stiffness wave smoothed (outside the catalogue: its harmonics lower, which looks like more
    damping) the stiffness and the exponent fitted without the damping settled at k0 +14 %, n 0.10
    high, and the damping, scanned with them held, stayed at its nominal and was never fitted; all
    three fitted together come to n within 0.1 % of the truth and less than half the held-out chi2.
    When a step finds nothing and calibrations are among ``causes``, every other calibration (from
    its scan with ``causes`` held) is fitted jointly with the found ones (the other causes held);
    the best is accepted by the step's rules against ``causes`` (held-out chi2 and gain, BIC for one
    parameter) when the new calibration is off its nominal. Returned: the found calibrations at
    their new values and the new one last (they replace their namesakes in ``causes``)."""
    from . import select as sel   # (imported here: select imports this module)

    found = [c for c in causes if scanned(c.spec)]
    if not found or not run.screen_subset:
        return None
    p = run.p
    sig = run.signature(causes)
    taken = {c.name for c in causes}
    others = [c for c in causes if not scanned(c.spec)]
    blocks = [b for b in p.train_blocks if b.rec in run.screen_subset]
    held_base, train_base = p.score(causes, heldout=True), p.score(causes, heldout=False)
    best: tuple[float, list[Cause], dict[str, float], object, object] | None = None
    for s in run.specs:
        if s.name in taken or s.name in run.not_identifiable or not worth_scanning(s, sig) or not s.starts(sig):
            continue
        # the failed step screened it with ``causes`` held (its scan): that start, else a scan
        start = next((c for _, c in run.scored if c.name == s.name), None)
        if start is None:
            scan = scan_start(p, causes, s, run.screen_subset, blocks)
            if scan is None:
                continue
            start = scan[1]
        run.stage(f"fitting {s.name} jointly with {', '.join(c.name for c in found)}")
        fitted, _, unc = levenberg_marquardt(p, others, [c.copy() for c in found] + [start.copy()], p.train_idx,
                                             p.train_blocks, coarse_idx=run.coarse_idx(causes))
        held, train = p.score(others + fitted, heldout=True), p.score(others + fitted, heldout=False)
        if best is None or held.chi2 < best[0]:
            best = (held.chi2, fitted, unc, held, train)
    if best is None:
        return None
    _, fitted, unc, held, train = best
    new = fitted[-1]
    gain = sel.gain_of(held, held_base)
    if not sel.passes_acceptance(held_base, train_base, held, train, gain, 1):
        return None
    if sel.near_nominal(new, sig) is not None:
        return None   # the new one at its nominal: the gain is the found ones' refit, not a cause
    for c, old in zip(fitted[:-1], found):
        c.heldout_gain, c.fit_gain = old.heldout_gain, old.fit_gain
    new.heldout_gain = gain
    new.fit_gain = sel.gain_of(train, train_base)
    for c in fitted:
        c.uncertainty = uncertainty_of(c, unc)
    return fitted


def rival_pair(run, causes: Sequence[Cause], winner: Cause) -> list[Cause] | None:
    """A pair of calibrations that explains the data better than the step's ``winner`` (itself a
    calibration), or None.

    When two calibrations fitted alone both removed much of the training residual (k0 7 % and n
    0.235 high: each alone fits half of the other's change), the winner alone is a compromise;
    the next step then finds the other calibration's change small and a shaft mode or a ripple at
    twice the mesh order soaks it up. The pair (joint_pair's search) replaces the winner when it
    passes the step's acceptance against the winner and its second calibration is off its nominal."""
    from . import select as sel   # (imported here: select imports this module)

    if winner.name not in SCAN_STEPS or not run.steps:
        return None
    firsts = [f for f in _firsts(run, winner.name) if f[0] == winner.name]
    # the second: another calibration that, fitted alone at this step, removed much too (one scan each)
    seconds = {f[0] for f in _firsts(run, None) if f[0] != winner.name}
    if not firsts or not seconds:
        return None
    pair = _pair(run, causes, firsts, list(causes) + [winner], seconds, PAIR_SCAN_LEFT)
    if pair is None:
        return None
    sig = run.signature(causes)
    for c in pair:
        if sel.near_nominal(c, sig) is not None:
            return None   # one of the two at its nominal: the winner alone is the answer
    return pair


def _firsts(run, winner: str | None) -> list:
    """The last step's calibrations that removed at least PAIR_MIN_FIT_GAIN of the training RMS
    (the best PAIR_FIRSTS; ``winner`` first when given)."""
    cands = [c for c in run.steps[-1].candidates if c[0] in SCAN_STEPS and (c[3] or 0.0) >= PAIR_MIN_FIT_GAIN]
    cands.sort(key=lambda c: (c[0] != winner, -(c[3] or 0.0)))
    return cands[:PAIR_FIRSTS]


def _pair(run, causes: Sequence[Cause], firsts: Sequence, baseline: list[Cause], seconds: set[str] | None = None,
          scan_left: float | None = None) -> list[Cause] | None:
    """Each of ``firsts`` held while every other calibration (of ``seconds`` when given) is scanned;
    the best pair fitted jointly (only when its scan leaves less than ``scan_left`` of ``baseline``'s
    chi2 on the screening records, when given), accepted against ``baseline`` by the step's rules
    (held-out chi2 and gain, BIC for the pair's extra parameters); its gains are reported against
    ``causes``."""
    from .registry import spec as spec_of
    from . import select as sel   # (imported here: select imports this module)

    if not firsts or not run.screen_subset:
        return None
    taken = {c.name for c in causes}
    p = run.p
    sig = run.signature(causes)
    if not any(worth_scanning(s, sig) for s in run.specs):
        return None
    blocks = [b for b in p.train_blocks if b.rec in run.screen_subset]
    best: tuple[float, list[Cause]] | None = None
    for name, params, *_ in firsts:
        first = Cause(spec_of(name), dict(params))
        for s in run.specs:
            if s.name in taken or s.name == name or s.name in run.not_identifiable or not scanned(s) or not s.starts(sig):
                continue
            if seconds is not None and s.name not in seconds:
                continue
            found = scan_start(p, list(causes) + [first], s, run.screen_subset, blocks)
            if found and (best is None or found[0] < best[0]):
                best = (found[0], [first, found[1]])
    if best is None:
        return None
    if scan_left is not None and best[0] >= scan_left * _chi2(p, [baseline], run.screen_subset, blocks)[0]:
        return None   # the pair's start barely improves on the baseline: not worth a joint fit
    run.stage(f"fitting {best[1][0].name} and {best[1][1].name} jointly")
    pair, _, unc = levenberg_marquardt(p, list(causes), best[1], p.train_idx, p.train_blocks,
                                       coarse_idx=run.coarse_idx(causes))
    held_base, train_base = p.score(baseline, heldout=True), p.score(baseline, heldout=False)
    held, train = p.score(list(causes) + pair, heldout=True), p.score(list(causes) + pair, heldout=False)
    gain = sel.gain_of(held, held_base)
    extra = len(pair) - (len(baseline) - len(causes))   # parameters the pair adds over the baseline
    if not sel.passes_acceptance(held_base, train_base, held, train, gain, extra):
        return None
    held_before, train_before = p.score(causes, heldout=True), p.score(causes, heldout=False)
    for c in pair:
        c.heldout_gain, c.fit_gain = sel.gain_of(held, held_before), sel.gain_of(train, train_before)
        c.uncertainty = uncertainty_of(c, unc)
    return pair
