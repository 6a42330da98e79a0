"""Which periodic response a record shows, where the model has more than one.

Near the mesh resonance a gear pair with backlash has coexisting stable periodic responses (the
jumps of a run-up and a run-down, docs/model.md and ``gearcore frc``). A simulation started from rest
lands on one of them; the rig lands on the one its history led to. A record far worse than every
other record of the set, under the causes found, is simulated again from the state each other record
of the same load ends in (as the rig reaches that point coming from that speed). Where one of those
starts reproduces the record, that start is kept for every later simulation of the record, and the
diagnosis says so. This is a discrete choice read from the data, not a fitted parameter: a start
is kept when the rule (rule.passes, Bonferroni over the starts tried) prefers it on that record.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .compare import Block, fitness, whiteness
from .fit import levenberg_marquardt, uncertainty_of
from .rule import is_white, passes, threshold

if TYPE_CHECKING:
    from .fit import Cause, Problem

#: a record is examined when the model misses at least this fraction of its band-limited RMS (a
#: response of another branch, not a detail of this one) and what it leaves is not noise
MISS_FRACTION = 0.3


def _blocks_by_record(problem: "Problem") -> dict[int, list[Block]]:
    """The blocks of each sample-by-sample compared record (records without blocks left out)."""
    out: dict[int, list[Block]] = {}
    for b in problem.blocks:
        if b.rec not in problem.statistical:
            out.setdefault(b.rec, []).append(b)
    return out


def record_levels(problem: "Problem", res: dict[int, np.ndarray | None],
                  blocks_of: dict[int, list[Block]] | None = None) -> dict[int, tuple[float, float]]:
    """Each sample-by-sample compared record's residual level over its noise (1 at the floor) and the
    fraction of the record's band-limited RMS that the residual is."""
    blocks_of = _blocks_by_record(problem) if blocks_of is None else blocks_of
    out: dict[int, tuple[float, float]] = {}
    for i in problem.all_idx:
        blocks = blocks_of.get(i)
        if blocks and i not in problem.statistical:
            f = fitness({i: res.get(i)}, blocks)
            y = math.sqrt(float(np.mean([b.band_power(problem.recs[i].y) for b in blocks])))
            out[i] = (f.level, f.rms / y if y > 0 else math.inf)
    return out


def _sources(problem: "Problem", i: int) -> list[int]:
    """The starts tried for record i: the records of its load just below and above it in speed, and
    the slowest and the fastest (where a run-up and a run-down begin)."""
    r = problem.recs[i]
    same = sorted((j for j in problem.all_idx if j != i and j not in problem.statistical
                   and math.isclose(problem.recs[j].torque, r.torque, rel_tol=1e-9, abs_tol=1e-9)),
                  key=lambda j: problem.recs[j].rpm)
    below = [j for j in same if problem.recs[j].rpm < r.rpm]
    above = [j for j in same if problem.recs[j].rpm >= r.rpm]
    picks = below[-1:] + above[:1] + same[:1] + same[-1:]
    return list(dict.fromkeys(picks))


def choose_responses(problem: "Problem", causes: Sequence["Cause"], warn: Any,
                     say_unchanged: bool = True) -> list[dict[str, Any]]:
    """Find records whose measured response is another periodic response of the model than the one
    reached from rest, and start their simulations where the rig came from. Returns one entry per
    examined record: {"file", "rpm", "torque_Nm", "level_before", "started_from", "started_from_rpm",
    "history", "changed", "level"} (``started_from`` None: from rest; ``history`` "rest", "run-up" or
    "run-down"; ``level``: the record's residual over the noise with the start kept)."""
    ev = problem.ev
    blocks_of = _blocks_by_record(problem)
    res = problem.residuals(causes, problem.all_idx)
    levels = record_levels(problem, res, blocks_of)
    out: list[dict[str, Any]] = []
    for i in sorted(levels, key=lambda k: -levels[k][0]):
        level, missed = levels[i]
        if not missed > MISS_FRACTION or is_white(whiteness({i: res.get(i)}, blocks_of[i])):
            continue
        r = problem.recs[i]
        current = ev.start_from.get(i)
        sources: list[int | None] = [j for j in _sources(problem, i) if j != current and not ev.leads_to(j, i)]
        if current is not None:   # started elsewhere by an earlier choice: rest is a start to try again
            sources = [None] + sources
        blocks = blocks_of[i]
        now = fitness({i: res.get(i)}, blocks)
        best = (now, current)
        last = current   # the start whose response the evaluator holds
        for j in sources:
            ev.set_start(i, j)
            f = fitness(problem.residuals(causes, [i]), blocks)
            last = j
            if f.chi2 < best[0].chi2:
                best = (f, j)
        kept = best[1] if passes(now, best[0], threshold(0, len(sources))) else current
        if kept != last:   # a later trial dropped the kept start's response: simulated again
            ev.set_start(i, kept)
            problem.residuals(causes, [i])
        entry = {"file": r.file, "rpm": r.rpm, "torque_Nm": r.torque, "level_before": level,
                 "started_from": None if kept is None else problem.recs[kept].file,
                 "started_from_rpm": None if kept is None else problem.recs[kept].rpm,
                 "history": "rest" if kept is None else ("run-up" if problem.recs[kept].rpm < r.rpm else "run-down"),
                 "changed": kept != current, "level": best[0].level if kept != current else level}
        out.append(entry)
        if kept != current and kept is not None:
            warn(f"{r.file}: the model has more than one periodic response at {r.rpm:.6g} rpm / {r.torque:.6g} N m; "
                 f"the record shows the one reached from the state {entry['started_from']} "
                 f"({entry['started_from_rpm']:.6g} rpm) ends in, as in a {entry['history']}: residual "
                 f"{entry['level']:.3g} x the noise, against {level:.3g} before. Its simulations start there")
        elif kept != current:
            warn(f"{r.file}: the response reached from rest fits the record better ({entry['level']:.3g} x the noise "
                 f"against {level:.3g}); its simulations start from rest again")
        elif say_unchanged:
            warn(f"{r.file}: the model misses {missed:.0%} of the record ({level:.3g} x the noise), and no start "
                 f"from another record's state at this load reproduces it better")
    return out


def refit_after_restart(problem: "Problem", causes: Sequence["Cause"], moved: Sequence[int]) -> list["Cause"]:
    """The causes refitted jointly on the training records once the start of a training record of
    ``moved`` changed (the selection fitted them against the other response there); kept only if
    the training chi2 goes down. Held-out gains stay those of the selection."""
    if not causes or not set(moved) & set(problem.train_idx):
        return list(causes)
    before = problem.score(causes, heldout=False).chi2
    fitted, _, unc = levenberg_marquardt(problem, [], list(causes), problem.train_idx, problem.train_blocks,
                                         max_iter=4)
    if not problem.score(fitted, heldout=False).chi2 < before:
        return list(causes)
    for c, old in zip(fitted, causes):
        c.heldout_gain, c.fit_gain = old.heldout_gain, old.fit_gain
        c.uncertainty = uncertainty_of(c, unc)
    return fitted
