"""The one decision rule (docs/decision-rule.md): every verdict of the diagnosis — a cause named,
kept after the joint refit, swapped for a lookalike, two called indistinguishable, the explanation
called complete — is a comparison of a held-out chi2 change, or of a whiteness statistic, with a
threshold that follows from the noise model and the familywise error rate alone.

The functions here take numbers and return numbers or verdicts: no search, no simulation.
"""
from __future__ import annotations

import math
from typing import Sequence

from scipy.stats import chi2 as chi2_law

from .compare import Fitness

#: the rule's familywise error rate: the probability, on data that are the nominal model plus noise
#: drawn from the measured noise model, that a diagnosis names any cause (Bonferroni over the
#: candidates fitted) or calls an explanation not complete (Bonferroni over the three whiteness tests)
FAMILY_ALPHA = 0.01
#: the number of whiteness tests that `complete` combines (a bin, a group, a shaft order)
WHITENESS_TESTS = 3


def threshold(extra_dof: int, tried: int) -> float:
    """The held-out chi2 a cause must remove to be named, kept or swapped in (and by which two
    explanations must differ to be told apart), dimensionless: the (1 - FAMILY_ALPHA / ``tried``)
    quantile of chi2 with 1 + ``extra_dof`` degrees of freedom.

    Under the null (the cause absent, Gaussian noise at the measured level) the held-out gain of
    parameters fitted on other data is at most a chi2(1) tail (linearised: gain = 2 x'g - x'Hx with
    g independent of x; sup over x of P(gain > T) = P(chi2_1 > T) / 2); every parameter profiled on
    the held-out blocks themselves (``extra_dof``: a phase per record) adds its chi2(1); Bonferroni
    over the ``tried`` candidates fitted so far (a count)."""
    return float(chi2_law.isf(FAMILY_ALPHA / max(tried, 1), 1 + extra_dof))


def white_limit() -> float:
    """-ln p (dimensionless) below which what remains is noise: the whiteness statistic is the
    Bonferroni -ln p of the most significant of its tests (compare.whiteness), each at
    FAMILY_ALPHA / WHITENESS_TESTS."""
    return -math.log(FAMILY_ALPHA / WHITENESS_TESTS)


def is_white(whiteness: float) -> bool:
    """Whether a residual of whiteness ``whiteness`` (-ln p, dimensionless) is noise by the rule."""
    return whiteness < white_limit()


def gain_of(after: Fitness, before: Fitness) -> float:
    """The share of ``before``'s RMS that ``after`` removes (dimensionless; 0 where there was none):
    the reported gain, not a decision."""
    return 1.0 - after.rms / before.rms if before.rms > 0 else 0.0


def passes(chi2_before: float, chi2_after: float, limit: float) -> bool:
    """The rule: the held-out chi2 (dimensionless) falls by more than ``limit`` (threshold())."""
    return chi2_before - chi2_after > limit


def ties(chi2_named: float, chi2_other: float, limit: float) -> bool:
    """Two explanations the data cannot tell apart: held-out chi2 values within ``limit``."""
    return chi2_other - chi2_named <= limit


def weakest(costs: Sequence[float], limits: Sequence[float]) -> int | None:
    """Backward elimination: of causes whose removal raises the held-out chi2 by ``costs``
    (dimensionless, the others at their joint values), the index of the one that carries least
    over its own ``limits`` when that is not above its limit (it is dropped), else None."""
    margins = [c - t for c, t in zip(costs, limits)]
    if not margins:
        return None
    k = min(range(len(margins)), key=margins.__getitem__)
    return k if margins[k] <= 0.0 else None
