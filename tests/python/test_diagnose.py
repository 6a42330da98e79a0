"""Hidden-effect tests of the diagnosis: an effect is hidden in synthetic rig data and diagnose()
must find it without access to the truth. The randomized suite (>= 40 cases) is
bench/diagnosis_suite.py; here a few fixed cases, including a confusable pair, keep CI quick."""
import json

import numpy as np
import pytest

import gearcore
from gearcore.diagnosis.diagnose import diagnose, explain, noise_floor, public, prepare
from support.hidden_effects import Case, draw_case, judge, make_set
from gearcore.data.measurement import read_measurement


def _run(case: Case, tmp_path, effects=None):
    print(f"hidden case: {case.describe()}")  # the seed is printed so a failure can be replayed
    path = make_set(case, tmp_path / "set")
    doc = diagnose(path, effects=effects)
    j = judge(case, doc)
    print(json.dumps(public(doc)["parameters"]), doc["gain"], j.failures)
    return doc, j


def test_null_case_gives_none(tmp_path):
    doc, j = _run(draw_case(11, "none"), tmp_path)
    assert doc["verdict"] == "none", j.failures
    assert doc["details"]["nominal_to_noise"] < 1.2
    # the noise floor is estimated from the data: band-limited white noise of 2e-7 rad -> 2e-7 * sqrt(0.5)
    assert doc["residual"]["noise_floor"] == pytest.approx(2e-7 * np.sqrt(0.5), rel=0.1)
    assert "explains the measurement" in explain(doc)


def test_tooth_fault_found_with_exact_tooth(tmp_path):
    doc, j = _run(Case("tooth_fault", {"tooth": 23, "depth": 0.12}, seed=3), tmp_path)
    assert j.ok, j.failures
    assert doc["ranking"][0]["effect"] == "tooth_fault"
    assert doc["parameters"]["tooth"] == 23
    # the extension brings the residual down to the noise floor
    assert doc["residual"]["extended"] < 1.5 * doc["residual"]["noise_floor"]


def test_runout_at_order_one_not_confused_with_ripple(tmp_path):
    """Confusable pair: runout at order 1 and torque ripple at order 1 both raise shaft order 1.
    (The pair alone keeps CI quick; the full catalogue runs on this pair in bench/diagnosis_suite.py.)"""
    doc, j = _run(Case("runout", {"order": 1, "amplitude": 1.5e-5, "phase": -0.4}, seed=4), tmp_path,
                  effects=["runout", "torque_ripple"])
    assert j.ok, j.failures
    ranks = {r["effect"]: r["heldout_gain"] for r in doc["ranking"]}
    assert ranks["runout"] > ranks["torque_ripple"]


def test_noise_floor_from_revolution_difference():
    rng = np.random.default_rng(0)
    fs, rpm = 25600.0, 1200.0
    n = int(2 * 60 / rpm * fs)
    t = np.arange(n) / fs
    sync = 1e-5 * np.sin(2 * np.pi * rpm / 60 * 3 * t) + 3e-6 * np.sin(2 * np.pi * rpm / 60 * 61 * t)
    y = sync + rng.normal(0, 2e-7, n)
    band = np.fft.rfftfreq(n, 1 / fs) <= 0.25 * fs
    band[0] = False
    # synchronous content cancels; what is left is the noise, in band
    assert noise_floor(y - y.mean(), fs, rpm, band) == pytest.approx(2e-7 * np.sqrt(band.sum() / band.size), rel=0.08)


def test_bad_input_through_diagnose(tmp_path):
    with pytest.raises(ValueError, match="no such measurement set|measurement.toml"):
        diagnose(tmp_path / "absent")
    case = Case("none", {}, seed=1)
    path = make_set(case, tmp_path / "s")
    with pytest.raises(ValueError, match="unknown effect"):
        diagnose(path, effects=["gremlins"])
    # a record that cannot belong to the model: its mesh line is at order 59, not z1 = 61
    from gearcore.synth import synth, write_synth

    wrong = gearcore.load_model("chen2014", {"gear.teeth": [59, 59]})
    pts, _ = synth(wrong, np.linspace(400, 2800, 3), [5000.0], seed=2)
    p2 = write_synth(tmp_path / "wrong", gearcore.load_model("chen2014"), pts, overwrite=True)
    doc = diagnose(p2)
    assert doc["verdict"] == "unexplained"
    assert "cannot belong" in doc["details"]["problem"]
    assert "not fitted" in explain(doc)


def test_prepare_band_and_grid(tmp_path):
    path = make_set(Case("none", {}, seed=2), tmp_path / "s")
    recs = prepare(read_measurement(path))
    assert len(recs) == 18
    for r in recs:
        assert r.revolutions == 2
        f = np.fft.rfftfreq(r.y.size, 1 / r.fs)
        assert f[r.band].max() <= 0.25 * r.fs
