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

from .compare import Block
from .effects._calibration import SCAN_STEPS
from .fit import Cause, Problem, whitened_vector
from .registry import EffectSpec


def scanned(s: EffectSpec) -> bool:
    """Whether ``s`` is a one-parameter calibration screened by a scan."""
    return s.name in SCAN_STEPS and s.overrides is not None and len(s.parameters) == 1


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
    if 0 < k < values.size - 1 and all(math.isfinite(chis[j]) for j in (k - 1, k + 1)):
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
