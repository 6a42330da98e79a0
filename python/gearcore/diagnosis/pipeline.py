"""``diagnose()``: the pipeline, stage by stage (docs/decision-rule.md):

    compare  (compare.py)  each record's speed, start, band and sensor chain; the nominal model's
                           response on the record's instants; training and held-out blocks
    noise    (noise.py)    each record's noise spectrum where no shaft line can be
    propose  (propose.py)  candidates by any heuristic, screened
    fit      (fit.py)      Levenberg–Marquardt on the whitened training residual, nuisance profiled
    decide   (rule.py)     the one rule, applied forwards and backwards by search.py
    report   (result.py)   the gearcore-diagnosis/2 document, its words and figures
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..data.measurement import MeasurementSet, read_measurement
from ..model import Model, load_model
from ..simulate import SolverError
from .compare import SIMULATION_SHARE, Evaluator, align_zero, folded, make_blocks, measure_speeds, prepare
from .fit import Problem
from .noise import estimate_noise, quantisation_floor, rewhiten
from .registry import choose_names, spec
from .responses import choose_responses, refit_after_restart
from .result import Diagnosis
from .rule import white_limit
from .search import Ledger, Progress, run_search


def compare(ms: MeasurementSet, model: Model, workers: int | None, warn: Callable[[str], None],
            progress: Progress | None) -> tuple[Problem, list[dict[str, Any]]]:
    """The compare stage: the records prepared, their speeds measured, the nominal model simulated
    on their instants (simulation error well below the noise; a record on another periodic response
    than the one reached from rest started where the rig came from), the blocks whitened by the
    noise stage's first estimate, and each record's nuisance columns (speed, drift, folded
    content). Returns the problem and the responses chosen."""
    recs = prepare(ms, model, warn=warn)
    ev = Evaluator(recs, workers, progress=(lambda n: progress("simulating", ev.calls, 0)) if progress else None)
    try:
        if progress:
            progress("measuring each point's speed", 0, 0)
        measure_speeds(recs, model, ev, warn)
        align_zero(recs, model, ev, warn)
        problem = Problem(model, recs, make_blocks(recs, warn), ev)
        teeth = tuple(int(z) for z in model["gear.teeth"])
        problem.quantisation = quantisation_floor(ms, recs, teeth)
        if progress:
            progress("comparing with the nominal model", 0, 0)
        estimate_noise(problem, warn)
        scale = float(model["mesh.half_backlash_m"]) / float(model.geometry["base_radius_m"][0])
        # simulation error a share of the noise in one bin, where a line's error shows: a line of
        # amplitude e over n samples has |rfft| = e n / 2 against the noise's sigma sqrt(n), so the
        # line-level noise is 2 sigma / sqrt(n) (the longest record's, the finest); a line's DTE error
        # is ~ 0.6 (B/Rb1) rtol off resonance
        line_floor = min(2.0 * math.sqrt(float(np.min(r.noise.level)) / r.y.size) for r in recs)
        ev.rtol = float(np.clip(SIMULATION_SHARE * line_floor / (0.6 * scale), 1e-8, 1e-6))
        nominal = problem.residuals([], problem.all_idx)
        bad = [recs[i].file for i in problem.all_idx if nominal[i] is None]
        if bad:
            raise SolverError(f"the nominal model fails to simulate at {', '.join(bad)}")
        responses = [dict(e, stage="nominal") for e in choose_responses(problem, [], warn, say_unchanged=False)]
        for i, r in enumerate(recs):  # an encoder-measured speed is no nuisance to fit
            info = ev.info(model, i)
            r.speed_sensitivity = None if r.angle_tracked else info["speed_sensitivity"]
            # what the nominal response holds above the Nyquist frequency, folded by the record's
            # sampling: a nuisance of unknown share (the record's anti-alias filter is not known)
            r.alias = None if r.angle_tracked else folded(info["above_nyquist"], r.sim_t, r.fs)
            r.tracking = info["tracking"] if r.angle_tracked else None
        rewhiten(problem)
        return problem, responses
    except BaseException:
        ev.close()
        raise


def diagnose(measurement: MeasurementSet | str | Path, model: Model | str | None = None,
             effects: Sequence[str] | str | None = None, workers: int | None = None,
             progress: Progress | None = None) -> Diagnosis:
    """Diagnose a measurement set (or its folder) against a model (default: the manifest's).

    ``effects`` limits the catalogue (names, or a comma-separated string); ``workers`` is the
    number of simulations run at once (a count; default: the cores); ``progress(stage,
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
    ledger = Ledger()
    problem, ledger.responses = compare(ms, model, workers, ledger.warnings.append, progress)
    try:
        causes = run_search(problem, [spec(n) for n in names], ledger, progress)
        # again with the causes found; a training record started elsewhere then has its causes refitted
        before = dict(problem.ev.start_from)
        if causes:
            ledger.responses += [dict(e, stage="causes") for e in choose_responses(problem, causes, ledger.warnings.append)]
        if problem.ev.start_from != before:
            moved = [i for i in problem.all_idx if problem.ev.start_from.get(i) != before.get(i)]
            causes = refit_after_restart(problem, causes, moved)
            ledger.stage_residuals = {}
        return Diagnosis.build(problem, causes, ledger, time.perf_counter() - t_start, math.inf, white_limit())
    finally:
        problem.ev.close()
