"""The noise stage: each record's noise spectrum, estimated where no line of either shaft can be
(the residual minus itself one pair period later: both shafts are back where they were, so every
synchronous line cancels, a gear order at a fractional pinion order too), floored by the encoders'
own resolution where their rounding is white; the blocks are whitened by it (docs/decision-rule.md,
"The noise model")."""
from __future__ import annotations

from typing import Any, Callable, Sequence

from ..data.measurement import MeasurementSet
from ..signal.angle import pair_revolutions
from ..signal.noise import NoiseFloor, pooled_noise_floor, quantisation_variance
from .compare import reweight
from .fit import Cause, Problem
from .rule import determined_sigmas


def quantisation_floor(ms: MeasurementSet, recs: Sequence[Any], teeth: tuple[int, int]) -> float:
    """The noise level (rad^2 per sample) the encoders' resolution alone gives, where it is white:
    q^2/12 per encoder (signal.noise.quantisation_variance) when each shaft moves at least one
    count a sample at every record (successive rounding errors are then nearly independent); 0
    otherwise (a slower shaft's rounding error is a sawtooth at its count rate, not white) and
    where the resolution is not known. ``teeth``: (z1, z2), counts."""
    cpr = getattr(ms, "counts_per_rev", None)
    if not cpr:
        return 0.0
    for r in recs:
        f1 = r.rpm / 60.0
        if min(cpr[0] * f1, cpr[1] * f1 * teeth[0] / teeth[1]) < r.fs:
            return 0.0
    return quantisation_variance(cpr, teeth)


def estimate_noise(problem: Problem, warn: Callable[[str], None],
                   causes: Sequence[Cause] | None = None) -> dict[float, NoiseFloor]:
    """Each record's noise floor from the record itself, one per sensor chain (sample rate), set on
    the records and the blocks re-whitened by it; returns {sample rate Hz: floor}. With ``causes``,
    from what they leave (a non-synchronous cause, a ripple in Hz, is no noise once found).

    Records compared statistically (their response is not periodic) take the floor of their sensor
    chain: their pair-period difference is no noise."""
    own = [i for i in problem.all_idx if i not in problem.statistical]
    res = problem.residuals(causes, own) if causes else {i: problem.recs[i].y for i in own}
    groups: dict[float, list[int]] = {}
    for i in own:
        if res[i] is not None:
            groups.setdefault(problem.recs[i].fs, []).append(i)
    pair = pair_revolutions(tuple(int(z) for z in problem.model["gear.teeth"]))
    floors: dict[float, NoiseFloor] = {}
    for fs, idx in groups.items():
        recs = [problem.recs[i] for i in idx]
        floor = pooled_noise_floor([(res[i], fs, pair * 60.0 / problem.recs[i].rpm) for i in idx],
                                   max(r.band_hz[1] for r in recs), min(r.band_hz[0] for r in recs),
                                   floor=problem.quantisation, sigmas=determined_sigmas())
        for r in recs + [problem.recs[i] for i in problem.statistical if problem.recs[i].fs == fs]:
            r.noise = floor
        floors[fs] = floor
        if floor.method != "revolution_difference" and not causes:
            warn(f"{', '.join(r.file for r in recs)}: too short for a pair-period noise estimate; the "
                 f"noise floor is the residual's own median level (an upper bound)")
    rewhiten(problem)
    return floors


def rewhiten(problem: Problem) -> None:
    """The blocks whitened again by the records' current noise floors and nuisance columns."""
    problem.set_blocks(reweight(problem.blocks, problem.recs))
