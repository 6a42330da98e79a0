"""The shaft mode's starts read from the residual (no simulation of the diagnosis): the coupled
modes the starts are placed by are the model's linearised ones at the record's load, and a pair of
measured modes gives back the shaft that has them — up to an open frequency far above the mesh
mode (the issue's range: 20 Hz to the band limit)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import gearcore
from gearcore.analysis import linear_modes_hz
from gearcore.diagnosis.effects import shaft_compliance as sc
from gearcore.diagnosis.registry import BREADTH
from gearcore.signal.noise import NoiseFloor

MODEL = gearcore.load_model("chen2014")


def _with_shaft(f_hz: float, ratio: float):
    return MODEL.with_overrides({"effects.shaft_compliance.frequency_hz": f_hz,
                                 "effects.shaft_compliance.inertia_ratio": ratio})


@pytest.mark.parametrize("f_hz, ratio, torque", [(55.0, 2.5, 5000.0), (775.0, 2.28, 500.0),
                                                 (3697.0, 1.49, 5000.0), (4773.0, 0.84, 500.0)])
def test_coupled_modes_at_the_load_are_the_models(f_hz, ratio, torque):
    k = sc._loaded_stiffness(MODEL, torque)
    ours = sc._modes_hz(MODEL, f_hz, ratio, k)
    theirs = linear_modes_hz(_with_shaft(f_hz, ratio), torque)
    assert ours == pytest.approx(theirs, rel=5e-3)


@pytest.mark.parametrize("f_hz, ratio", [(775.0, 2.28), (2387.0, 7.8), (3697.0, 1.49)])
def test_a_pair_of_modes_gives_the_shaft_back(f_hz, ratio):
    k = sc._loaded_stiffness(MODEL, 5000.0)
    lower, upper = sc._modes_hz(MODEL, f_hz, ratio, k)
    found = sc._open_hz_for_modes(MODEL, lower, upper, k)
    assert any(abs(f / f_hz - 1) < 1e-3 and abs(r / ratio - 1) < 1e-2 for f, r in found), found
    # one mode alone, at the ratio: the open frequency, from the lower and from the upper mode
    for mode in (lower, upper):
        assert any(abs(f / f_hz - 1) < 1e-4 for f in sc._open_hz_for_mode(MODEL, mode, ratio, k))


def test_starts_sit_where_a_predicted_line_is_amplified():
    """A record whose prediction has a line at 1600 Hz that the measurement shows 5 times larger
    (a resonance the model lacks there), and a line the prediction lacks (another cause): the
    first starts put a coupled mode at 1600 Hz, broadly damped; the grid's nearest the residual's
    energy peak follow at the model's default damping, then the grid's other frequencies from the
    lowest mesh frequency up, broadly damped."""
    fs, n = 25600.0, 8192
    t = np.arange(n) / fs
    pred = 1e-5 * np.sin(2 * np.pi * 1600.0 * t) + 1e-5 * np.sin(2 * np.pi * 400.0 * t)
    y = 5 * 1e-5 * np.sin(2 * np.pi * 1600.0 * t) + 1e-5 * np.sin(2 * np.pi * 400.0 * t) + 1e-5 * np.sin(2 * np.pi * 900.0 * t)
    rec = SimpleNamespace(y=y, fs=fs, band_hz=(10.0, 6400.0), torque=5000.0, rpm=1000.0,
                          noise=NoiseFloor(np.array([1.0, 1e4]), np.array([1e-14, 1e-14]), "revolution_difference"))
    sig = SimpleNamespace(recs=[rec], residuals=[y - pred], model=MODEL, band_limit_hz=6400.0,
                          resonance_hz=lambda lo, hi: 900.0,
                          low_band_excess=lambda fraction: (0.0, 1))   # the low band at the noise: no low start
    lines = sc._amplified_lines(sig)
    assert len(lines) == 1 and lines[0][0] == pytest.approx(1600.0, rel=2e-3)
    starts = sc.SPEC.starts(sig)
    k = sc._loaded_stiffness(MODEL, 5000.0)
    first = starts[0]
    modes = sc._modes_hz(MODEL, first["frequency_hz"], first["inertia_ratio"], k)
    assert min(abs(math.log(m / 1600.0)) for m in modes) < 1e-3
    assert first["damping_ratio"] == sc.START_DAMPING
    assert sc.default_damping(MODEL) == 0.02   # the core's (docs/model.md §11.4)
    grid = [s for s in starts if s["damping_ratio"] == sc.default_damping(MODEL)]
    assert len(grid) == 2 * BREADTH and {s["inertia_ratio"] for s in grid} == {0.7, 3.0}
    # the grid's frequencies nearest the residual's energy peak (900 Hz), from a grid 20 Hz ... 6400 Hz
    assert min(abs(math.log(s["frequency_hz"] / 900.0)) for s in grid) < math.log(1.6) / 2
    # then every mode from the record's mesh frequency (1016.7 Hz) to the band limit lies within
    # half the grid's step of a start with the broad damping (a mode no amplified line marks)
    mesh_hz = 1000.0 / 60.0 * int(MODEL["gear.teeth"][0])
    ratio = math.sqrt(sc._PARAMS[1].low * sc._PARAMS[1].high)
    broad = [s for s in starts if s["damping_ratio"] == sc.START_DAMPING and s["inertia_ratio"] == ratio]
    assert broad and all(s["frequency_hz"] >= mesh_hz for s in broad)
    every = [s["frequency_hz"] for s in broad + grid]
    for mode_hz in np.geomspace(mesh_hz * 1.3, 6400.0, 25):
        assert min(abs(math.log(mode_hz / f)) for f in every) <= math.log(1.62) / 2 + 1e-9, mode_hz


def test_the_best_two_screened_starts_are_fitted_and_the_better_fit_kept(monkeypatch):
    """The shaft asks for its best two screened starts to be fitted (a start at the right frequency
    and the wrong inertia ratio ends in another basin, suite case #16): the candidate's fit is the
    one of the least training chi2, each from its own start with the shaft's iteration budget."""
    from gearcore.diagnosis import search
    from gearcore.diagnosis.fit import Cause

    assert sc.SPEC.fit_starts == 2 and sc.SPEC.fit_iterations > 8
    screened = Cause(sc.SPEC, {"frequency_hz": 936.0, "inertia_ratio": 0.7, "damping_ratio": 0.02})
    second = Cause(sc.SPEC, {"frequency_hz": 936.0, "inertia_ratio": 3.0, "damping_ratio": 0.02})
    calls = []

    def fake_fit(problem, fixed, free, idx, blocks, max_iter=8, coarse_idx=None, **_):
        calls.append((dict(free[0].params), max_iter))
        chi = 6.1e7 if free[0].params["inertia_ratio"] == 3.0 else 1.4e8
        return [Cause(sc.SPEC, {**free[0].params, "frequency_hz": 776.0})], chi, {"shaft_compliance.frequency_hz": chi}

    monkeypatch.setattr(search, "levenberg_marquardt", fake_fit)
    run = search.Search(SimpleNamespace(train_idx=[0, 1], train_blocks=[]), [sc.SPEC], search.Ledger())
    prop = SimpleNamespace(alternates={sc.SPEC.name: [second]})
    fitted, unc = search._fits_from_starts(run, [], screened, prop, None)[0]
    assert [c["inertia_ratio"] for c, _ in calls] == [0.7, 3.0]
    assert all(n == sc.SPEC.fit_iterations for _, n in calls)
    assert fitted.params["inertia_ratio"] == 3.0 and unc["shaft_compliance.frequency_hz"] == 6.1e7
    # an effect asking for one start is fitted once
    calls.clear()
    prop.alternates = {sc.SPEC.name: []}
    search._fits_from_starts(run, [], screened, prop, None)
    assert len(calls) == 1


def test_a_low_start_in_a_fitted_slot_brings_the_best_in_band_start_too(monkeypatch):
    """A start below every mesh line that screens among the fitted ones (EffectSpec.gated_start)
    takes a slot an in-band mode needs: the best in-band start after them is fitted as well (the
    CI's hysteretic 900 Hz shaft is fitted from 936 Hz / 3.0); without one, the slots are as
    before. The fits come back least training chi2 first, so that a low fit the gate refuses gives
    way to the next (search.forward_step). No simulation."""
    from gearcore.diagnosis import propose, search
    from gearcore.diagnosis.fit import Cause

    model = gearcore.load_model("chen2014")
    problem = SimpleNamespace(model=model, recs=[SimpleNamespace(rpm=r) for r in (700.0, 1300.0, 1900.0)],
                              train_idx=[0, 1], train_blocks=[])
    low = Cause(sc.SPEC, {"frequency_hz": 113.1, "inertia_ratio": 2.0, "damping_ratio": 0.05})
    a = Cause(sc.SPEC, {"frequency_hz": 1513.2, "inertia_ratio": 0.7, "damping_ratio": 0.02})
    b = Cause(sc.SPEC, {"frequency_hz": 935.7, "inertia_ratio": 3.0, "damping_ratio": 0.02})
    c = Cause(sc.SPEC, {"frequency_hz": 2421.1, "inertia_ratio": 0.7, "damping_ratio": 0.02})
    assert sc.SPEC.gated_start is sc.low_start
    assert sc.low_start(problem, low.params) and not any(sc.low_start(problem, s.params) for s in (a, b, c))
    run = search.Search(problem, [sc.SPEC], search.Ledger())
    assert propose._alternates(problem, sc.SPEC, [a, low, b, c]) == [low, b]
    assert propose._alternates(problem, sc.SPEC, [low, a, b, c]) == [a, b]
    assert propose._alternates(problem, sc.SPEC, [a, b, low, c]) == [b]   # no low start fitted: as before
    assert propose._alternates(problem, sc.SPEC, [a, low]) == [low]        # no in-band start left to add

    chis = {113.1: 1e6, 1513.2: 3e6, 935.7: 2e6}

    def fake_fit(problem, fixed, free, idx, blocks, max_iter=8, coarse_idx=None, **_):
        return [free[0]], chis[free[0].params["frequency_hz"]], {}

    monkeypatch.setattr(search, "levenberg_marquardt", fake_fit)
    prop = SimpleNamespace(alternates={sc.SPEC.name: propose._alternates(problem, sc.SPEC, [a, low, b])})
    fits = search._fits_from_starts(run, [], a, prop, None)
    assert [f.params["frequency_hz"] for f, _ in fits] == [113.1, 935.7, 1513.2]


def test_a_joint_refit_that_walks_the_newest_out_of_its_gates_drops_it():
    """search.still_itself (no simulation): after the joint refit the newest cause must pass
    the gates its step passed. A 233 Hz shaft (below every mesh line of a 400 rpm record) at inertia
    ratio 0.192 is an absorber's (shows_low_mode refuses it before any simulation) and is dropped
    with a warning; at 2.0 beside an unbounded inertia ratio (EffectSpec.determined), too; an
    in-band shaft (lines pass through it) with a bounded ratio stays."""
    from gearcore.diagnosis import search
    from gearcore.diagnosis.fit import Cause
    from gearcore.diagnosis.registry import spec

    problem = SimpleNamespace(model=MODEL, recs=[SimpleNamespace(rpm=400.0, torque=5000.0)])
    run = SimpleNamespace(problem=problem, warnings=[])
    run.warn = run.warnings.append
    stiff = Cause(spec("mesh_stiffness"), {"scale": 0.974})
    absorber = Cause(spec("shaft_compliance"), {"frequency_hz": 233.0, "inertia_ratio": 0.192, "damping_ratio": 0.115})
    assert not search.still_itself(run, [stiff, absorber])
    assert len(run.warnings) == 1 and run.warnings[0].startswith("shaft_compliance was added (")
    assert "refitted jointly with mesh_stiffness" in run.warnings[0]
    unbounded = Cause(spec("shaft_compliance"), {"frequency_hz": 1500.0, "inertia_ratio": 2.0, "damping_ratio": 0.05},
                      uncertainty={"inertia_ratio": 5.0})
    assert not search.still_itself(run, [stiff, unbounded])
    in_band = Cause(spec("shaft_compliance"), {"frequency_hz": 1500.0, "inertia_ratio": 2.0, "damping_ratio": 0.05},
                    uncertainty={"inertia_ratio": 0.05, "frequency_hz": 3.0})
    assert search.still_itself(run, [stiff, in_band])
    assert len(run.warnings) == 2
