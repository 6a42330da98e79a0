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
    first starts put a coupled mode at 1600 Hz; an octave grid up to the band limit follows."""
    fs, n = 25600.0, 8192
    t = np.arange(n) / fs
    pred = 1e-5 * np.sin(2 * np.pi * 1600.0 * t) + 1e-5 * np.sin(2 * np.pi * 400.0 * t)
    y = 5 * 1e-5 * np.sin(2 * np.pi * 1600.0 * t) + 1e-5 * np.sin(2 * np.pi * 400.0 * t) + 1e-5 * np.sin(2 * np.pi * 900.0 * t)
    rec = SimpleNamespace(y=y, fs=fs, band_hz=(10.0, 6400.0), torque=5000.0, rpm=1000.0,
                          noise=NoiseFloor(np.array([1.0, 1e4]), np.array([1e-14, 1e-14]), "revolution_difference"))
    sig = SimpleNamespace(recs=[rec], residuals=[y - pred], model=MODEL, band_limit_hz=6400.0)
    lines = sc._amplified_lines(sig)
    assert len(lines) == 1 and lines[0][0] == pytest.approx(1600.0, rel=2e-3)
    starts = sc.SPEC.starts(sig)
    k = sc._loaded_stiffness(MODEL, 5000.0)
    first = starts[0]
    modes = sc._modes_hz(MODEL, first["frequency_hz"], first["inertia_ratio"], k)
    assert min(abs(math.log(m / 1600.0)) for m in modes) < 1e-3
    assert all(s["damping_ratio"] == sc.START_DAMPING for s in starts)
    grid = [s["frequency_hz"] for s in starts if s["inertia_ratio"] == 1.5]
    assert min(grid) == pytest.approx(20.0) and max(grid) == pytest.approx(6400.0, rel=0.01)
    assert len(starts) <= sc.SPEC.max_starts
