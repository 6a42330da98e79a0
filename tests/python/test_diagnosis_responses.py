"""Coexisting periodic responses: the rig's history, not the simulation's start, chooses the response.

At n = 1.0, xi = 0.03, 500 N m the preset has two stable responses from about 870 to 2370 rpm (the
README's frequency-response figure): from rest a simulation at 2000 or 2200 rpm lands on the lower
one (contact kept most of the time), while a rig running down from 2400 rpm stays on the upper one.
The truth here is a run-down recorded through a rig chain (pink noise, speed error, a late start);
the diagnosis starts every simulation from rest unless the data show another response.
"""
from __future__ import annotations

import numpy as np
import pytest

from gearcore.diagnosis import diagnose
from gearcore.model import load_model
from gearcore.synth import SensorChain, synth, write_synth

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

SENSOR = SensorChain(noise_rad=1e-7, coloured_noise_rad=5e-8, coloured_noise_kind="pink", speed_error=2e-4,
                     start_time_s=0.004)


def _model():
    return load_model("chen2014").with_overrides({"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03})


def test_history_is_validated():
    with pytest.raises(ValueError, match="history"):
        synth(_model(), [2000], [500], history="sideways")


def test_run_down_records_are_explained_by_the_response_they_are_on(tmp_path):
    model = _model()
    points, _ = synth(model, [2000, 2200, 2400], [500], sensor=SENSOR, revolutions=2, seed=3, history="run-down")
    rest, _ = synth(model, [2000], [500], sensor=SENSOR, revolutions=2, seed=3)
    # the history matters: from rest the rig would have shown another response at 2000 rpm
    gap = np.sqrt(np.mean((points[0].truth_dte - points[0].truth_dte.mean()
                           - (rest[0].truth_dte - rest[0].truth_dte.mean())) ** 2))
    assert gap > 100 * SENSOR.noise_rad
    write_synth(tmp_path / "set", model, points)
    d = diagnose(tmp_path / "set", effects="damping,mesh_stiffness,contact_exponent")
    doc = d.to_dict()
    # nothing is wrong with the model: no cause, and the explanation is complete
    assert d.verdict == "none" and d.complete and not d.causes
    moved = {e["file"]: e for e in doc["details"]["coexisting_responses"] if e["changed"]}
    assert set(moved) == {"p000.csv", "p001.csv"}
    for e in moved.values():   # started from a record the run-down passed before it (2400 or 2200 rpm)
        assert e["started_from"] in {"p001.csv", "p002.csv"} and e["started_from"] != e["file"]
        assert e["history"] == "run-down"
        assert e["level"] < 1.5 < 100 < e["level_before"]
    assert any("more than one periodic response" in w for w in d.warnings)
    # the choice costs a few simulations, not a search for causes that are not there
    assert d.simulations <= 6 * len(points)
