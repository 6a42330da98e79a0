"""Small measurement sets for the diagnosis tests, made by the synthetic rig, and the shared way to
run them. The rig chain (a speed off the manifest and drifting, coloured noise, a record that
starts after the marker) is not what the fitted model has, but it is no form difference of the
cause: a test's truth should also be in a form the fit lacks (``keys``: another fault window or a
runout's second harmonic; ``truth_causes`` with ``point_keys``: a number that follows the operating
point, synth.OperatingPointLaw, or a hysteretic shaft; ``measurement_term``: an encoder error of
another shape). README, "Truths of another form"."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

import gearcore
from gearcore.data.measurement import write_measurement
from gearcore.diagnosis.effects import effect_overrides
from gearcore.diagnosis.registry import spec
from gearcore.synth import Cause, SensorChain, synth

SPEEDS = (700.0, 1300.0, 1900.0, 2500.0)
#: a rig's sensor chain, the default of every set: 0.03 % fast, drifting 0.02 % over the record,
#: low-pass coloured noise of 1e-7 rad on top of 2e-7 rad white (none of which the fitted model has)
RIG = SensorChain(noise_rad=2e-7, coloured_noise_rad=1e-7, speed_error=3e-4, speed_drift=2e-4)


def truth_model(causes: Sequence[tuple[str, Mapping[str, Any]]] = (), keys: Mapping[str, Any] | None = None):
    """The nominal chen2014 with catalogue causes and raw truth-side keys (window shapes, ...)."""
    nominal = gearcore.load_model("chen2014")
    ov: dict[str, Any] = {}
    for name, params in causes:
        ov.update(effect_overrides(nominal, name, params))
    ov.update(keys or {})
    return nominal, nominal.with_overrides(ov) if ov else nominal


def make_set(out: Path, causes=(), keys=None, speeds=SPEEDS, torques=(5000.0,), sensor: SensorChain | None = None,
             revolutions: int = 2, start_s: float = 0.0, seed: int = 5, measurement_term=None,
             truth_causes: Sequence[Cause] = ()) -> Path:
    """A rig set of the truth; ``start_s`` drops the first samples (the record then starts that
    long after the marker); ``measurement_term(theta1)`` adds a sensor-side DTE term of the true
    pinion angle (read at the drifting rig's angle, as synth reads an encoder error);
    ``truth_causes``: synth causes on top (their per-point forms, e.g. a hysteretic shaft damping)."""
    for name, _ in causes:
        if spec(name).measurement is not None:   # effect_overrides has no model keys for it: it would vanish
            raise ValueError(f"make_set: {name} acts on the measurement; give it as truth_causes or measurement_term")
    nominal, truth = truth_model(causes, keys)
    sensor = sensor or RIG
    pts, _ = synth(truth, speeds, torques, sensor=sensor, revolutions=revolutions, seed=seed, causes=truth_causes,
                   measurement_term=measurement_term)
    for p in pts:
        if start_s > 0:
            k = int(np.ceil(start_s * sensor.fs_hz))
            p.t, p.dte = p.t[k:], p.dte[k:]
    return write_measurement(out, pts, model="chen2014", unit="rad", description="diagnosis test", overwrite=True)


def diagnosis_problem(path: Path, with_nominal: bool = True) -> Any:
    """The diagnosis's Problem of a set, built as diagnose() builds it: speeds measured, blocks and
    noise floors; ``with_nominal``: also the nominal responses, the speed sensitivities and the
    re-blocking that follow them."""
    from gearcore.data.measurement import read_measurement
    from gearcore.diagnosis import noise
    from gearcore.diagnosis.compare import Evaluator, make_blocks, measure_speeds, prepare
    from gearcore.diagnosis.fit import Problem

    ms = read_measurement(path, ratio="report")
    model = ms.load_model()
    recs = prepare(ms, model)
    ev = Evaluator(recs, 2)
    measure_speeds(recs, model, ev)
    problem = Problem(model, recs, make_blocks(recs, lambda s: None), ev)
    noise.estimate_noise(problem, lambda s: None)
    if with_nominal:
        problem.residuals([], problem.all_idx)
        for i, r in enumerate(recs):
            r.speed_sensitivity = ev.info(model, i)["speed_sensitivity"]
        noise.rewhiten(problem)
    return problem
