"""The one decision rule (docs/decision-rule.md): every verdict of the diagnosis — a cause named,
kept after the joint refit, swapped for a lookalike, two called indistinguishable, the explanation
called complete — is a comparison of a held-out chi2 change (over the residual's dispersion where
the explanations differ), or of a whiteness statistic, with a threshold that follows from the noise
model and the familywise error rate alone.

The functions here take numbers and return numbers or verdicts: no search, no simulation.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.stats import chi2 as chi2_law
from scipy.stats import norm

from .compare import Fitness

#: the rule's familywise error rate: the probability, on data that are the nominal model plus noise
#: drawn from the measured noise model, that a diagnosis names any cause (Bonferroni over the
#: candidates fitted) or calls an explanation not complete (Bonferroni over the three whiteness tests)
FAMILY_ALPHA = 0.01


def threshold(extra_dof: int, tried: float) -> float:
    """The held-out chi2 a cause must remove to be named, kept or swapped in (and by which two
    explanations must differ to be told apart), dimensionless: the (1 - FAMILY_ALPHA / ``tried``)
    quantile of chi2 with 1 + ``extra_dof`` degrees of freedom.

    Under the null (the cause absent, Gaussian noise at the measured level) the held-out gain of
    parameters fitted on other data is at most a chi2(1) tail (linearised: gain = 2 x'g - x'Hx with
    g independent of x; sup over x of P(gain > T) = P(chi2_1 > T) / 2); every parameter profiled on
    the held-out blocks themselves (``extra_dof``: a phase per record) adds its chi2(1); Bonferroni
    over the ``tried`` candidates fitted so far (a count; a weighted candidate's count is
    :func:`bonferroni_counts`'s, infinite for a candidate given no share of the error rate)."""
    if not math.isfinite(tried):
        return math.inf
    return float(chi2_law.isf(FAMILY_ALPHA / max(tried, 1), 1 + extra_dof))


def bonferroni_counts(training_gains: Sequence[float], before: int) -> list[float]:
    """The Bonferroni count (dimensionless) at which each of one step's candidates is tested:
    ``before`` (the candidates of the earlier steps) plus 1 / w_i, the step's error rate shared by
    weights w_i proportional to the training chi2 each candidate removed (``training_gains``, clipped
    at 0; equal shares where none removed any). Weighted Bonferroni holds the step's rate at
    FAMILY_ALPHA for any weights fixed without the held-out blocks, and the training blocks are
    apart from them: a candidate that explains the training data gets the rate that a candidate that
    explains none of them would waste (a calibration fitted to its range's end, say)."""
    g = [max(float(x), 0.0) if math.isfinite(x) else 0.0 for x in training_gains]
    total = sum(g)
    if total <= 0.0:
        return [float(before + len(g))] * len(g)
    return [before + total / x if x > 0.0 else math.inf for x in g]


def white_limit() -> float:
    """-ln p (dimensionless) below which what remains is noise: the whiteness statistic is the
    Bonferroni -ln p over its tests (compare.whiteness), tested at FAMILY_ALPHA."""
    return -math.log(FAMILY_ALPHA)


def determined_sigmas() -> float:
    """How many of its 1-sigma (dimensionless) a fitted parameter must lie from zero to be
    determined: the two-sided normal quantile at FAMILY_ALPHA (2.58)."""
    return float(norm.isf(FAMILY_ALPHA / 2.0))


def is_white(whiteness: float) -> bool:
    """Whether a residual of whiteness ``whiteness`` (-ln p, dimensionless) is noise by the rule."""
    return whiteness < white_limit()


def gain_of(after: Fitness, before: Fitness) -> float:
    """The share of ``before``'s RMS that ``after`` removes (dimensionless; 0 where there was none):
    the reported gain, not a decision."""
    return 1.0 - after.rms / before.rms if before.rms > 0 else 0.0


def dispersion(worse: Fitness, better: Fitness) -> float:
    """The residual's dispersion (dimensionless, at least 1) where two explanations differ: the
    mean whitened power that ``better`` leaves in the bins, weighted by the power of the difference
    between the two (|z_worse - z_better|^2). 1 where what ``better`` leaves there is noise; above,
    where it leaves structure that neither explains (a misspecified residual, in which a chi2 change
    measured against the noise alone overstates what the difference shows)."""
    a, b = worse.whitened, better.whitened
    if a is None or b is None or a.shape != b.shape or not (math.isfinite(worse.chi2) and math.isfinite(better.chi2)):
        return 1.0
    d = np.abs(a - b) ** 2
    total = float(np.sum(d))
    return max(1.0, float(np.sum(d * np.abs(b) ** 2)) / total) if total > 0.0 else 1.0


def statistic(worse: Fitness, better: Fitness) -> float:
    """The rule's statistic (dimensionless): the held-out chi2 that ``better`` removes from
    ``worse``, over the dispersion of what ``better`` leaves where they differ (quasi-likelihood:
    on a residual that is noise, the chi2 change itself)."""
    return (worse.chi2 - better.chi2) / dispersion(worse, better)


def passes(before: Fitness, after: Fitness, limit: float) -> bool:
    """The rule: ``after``'s explanation beats ``before``'s by more than ``limit`` (threshold())."""
    return statistic(before, after) > limit


def ties(named: Fitness, other: Fitness, limit: float) -> bool:
    """Two explanations the data cannot tell apart: ``named`` does not beat ``other`` by the rule."""
    return not passes(other, named, limit)


def weakest(costs: Sequence[float], limits: Sequence[float]) -> int | None:
    """Backward elimination: of causes whose removal costs ``costs`` (statistic(), dimensionless;
    the others at their joint values), the index of the one that carries least
    over its own ``limits`` when that is not above its limit (it is dropped), else None."""
    margins = [c - t for c, t in zip(costs, limits)]
    if not margins:
        return None
    k = min(range(len(margins)), key=margins.__getitem__)
    return k if margins[k] <= 0.0 else None
