"""Starts of the calibrations (one model number off: k0, n, xi, the backlash) from a scan over
their whole range, not from a linearisation at the nominal.

A calibration's chi2 is far from quadratic in its parameter: a 12-28 % stiffness change moves the
resonances by 6-13 %, across their half-power width, so the residual's change at the nominal
(+2 %) predicts neither the value nor the gain, and Levenberg–Marquardt from such a start stops in
a side valley; another cause (a partial fit of another calibration, a shaft mode) then wins the
step and the rest is soaked up by stand-ins. The scan evaluates the chi2 on the screening
records at a grid finer than the valley around the truth (effects._calibration.SCAN_STEPS), takes
the best grid point and searches between its neighbours to the reporting resolution: a start
inside the truth's valley and the chi2 actually left there (the screen's score).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from .compare import Block
from .effects._calibration import SCAN_STEPS
from .fit import Cause, Problem, whitened_vector
from .registry import EffectSpec
from .signature import Signature, worst_per_load


#: the resolution calibrations are reported at: one fitted closer than 1 % to its nominal is "not
#: moved" (the rig cases and the own suite judge a calibration to a tenth of its change), and a
#: scan's valley is searched to it
NOMINAL_RESOLUTION = 0.01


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


def screen_records(problem: Problem, residuals: dict[int, np.ndarray | None]) -> list[int]:
    """The training records the screen (and the scans) read: the worst-fitted record (mean square
    of ``residuals``) at each load, worst first.

    A contact exponent changes the load-dependent stiffness n k0 (F/k0)^((n-1)/n), a stiffness scale
    changes it alike at every load: at one load the two changes are much alike, across loads they
    are not (an n 0.17 low beside a smoothed stiffness wave: both screening records at 5000 N m, the
    exponent's scan on top of a compromise k0 stayed at its nominal and it was never fitted). One
    record per load keeps the load dependence in every screen."""
    ms = {i: float(np.mean(residuals[i] ** 2)) if residuals.get(i) is not None else -math.inf
          for i in problem.train_idx}
    ranked = sorted(problem.train_idx, key=lambda i: -ms[i])
    return worst_per_load(ranked, lambda i: problem.recs[i].torque)


def grid(s: EffectSpec) -> np.ndarray:
    """The scan's values of ``s``'s parameter over its range (both ends included)."""
    q = s.parameters[0]
    spacing, step = SCAN_STEPS[s.name]
    if spacing == "log":
        n = int(math.ceil(math.log(q.high / q.low) / step)) + 1
        return np.geomspace(q.low, q.high, n)
    n = int(math.ceil((q.high - q.low) / step)) + 1
    return np.linspace(q.low, q.high, n)


def chi2_of(problem: Problem, sets: Sequence[Sequence[Cause]], idx: Sequence[int], blocks: Sequence[Block]) -> list[float]:
    """The whitened chi2 (dimensionless) each set of causes leaves on the records ``idx`` (their
    ``blocks``); inf where a record fails to simulate."""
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
    chis = chi2_of(problem, [list(causes) + [Cause(s, {q.name: float(v)})] for v in values], idx, blocks)
    k = int(np.argmin(chis))
    if not math.isfinite(chis[k]):
        return None
    best, chi_best = float(values[k]), chis[k]
    if 0 < k < values.size - 1:
        # searched between the grid neighbours (bounded Brent) to the resolution calibrations are
        # reported at, not read off a parabola: the valley may be narrower than the grid (a response
        # that switches near the truth: n 1.3 beside a gear runout left chi2 2.8e8, 5.0e7, 1.4e9 at
        # n 1.19, 1.26, 1.34 and 7.3e5 at 1.3, where the parabola's vertex lay at 1.24)
        u0, u1 = (np.log(values[k - 1:k + 2:2]) if log else values[k - 1:k + 2:2])
        seen: list[tuple[float, float]] = []

        def chi_at(u: float) -> float:
            v = float(np.exp(u) if log else u)
            chi = chi2_of(problem, [list(causes) + [Cause(s, {q.name: v})]], idx, blocks)[0]
            seen.append((chi, v))
            return chi

        resolution = math.log1p(NOMINAL_RESOLUTION) if log else NOMINAL_RESOLUTION * abs(best)
        minimize_scalar(chi_at, bounds=(float(u0), float(u1)), method="bounded", options={"xatol": resolution})
        chi_v, v = min(seen)
        if chi_v < chi_best:
            best, chi_best = v, chi_v
    return chi_best, Cause(s, {q.name: best})
