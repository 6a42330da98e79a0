"""Fixed small diagnosis cases whose data the fitted model did not make (every set but one goes
through diagnosis_cases.RIG: a speed off the manifest and drifting, coloured noise): a rectangular fault
window of one mesh period, a speed 0.05 % off the manifest, coloured noise, a record that starts
12.3 ms after the marker, a torque ripple at 47.3 Hz (off any grid), a cause outside the catalogue,
two causes at once, one operating point. Every fitter of the catalogue but backlash runs here
(backlash needs back-flank impacts: bench/diagnosis_suite.py); the tolerances are the issue's."""
from __future__ import annotations

import json
import math

import pytest

import numpy as np

from diagnosis_cases import SPEEDS, make_set, truth_model
from support.hidden_effects import _fault_moments, window_shape
from gearcore.diagnosis import diagnose
from gearcore.synth import Cause, SensorChain, hysteretic_shaft_damping, OperatingPointLaw

pytestmark = pytest.mark.slow
U = (np.arange(4000) + 0.5) / 4000   # across a fault window, for its mean


def _strict(d) -> dict:
    text = d.to_json()
    assert "NaN" not in text and "Infinity" not in text
    doc = json.loads(text)
    assert doc["format"] == "gearcore-diagnosis/2"
    assert doc["details"]["simulations"] == d.simulations > 0
    return doc


def test_null_case_through_the_sensor_chain(tmp_path):
    """No effect; the rig runs 0.05 % fast, adds coloured noise to the white, and the records start
    12.3 ms after the marker: nothing is named, every speed is measured."""
    sensor = SensorChain(noise_rad=2e-7, coloured_noise_rad=2e-7, speed_error=5e-4)
    d = diagnose(make_set(tmp_path / "s", sensor=sensor, start_s=0.0123))
    doc = _strict(d)
    assert d.verdict == "none" and d.complete and not d.causes, d.explain()
    assert d.level["nominal"] < 1.2
    for v in doc["speed"].values():
        assert v["measured_rpm"] / v["nominal_rpm"] - 1 == pytest.approx(5e-4, abs=2e-6)
    assert any("after the marker" in w for w in d.warnings)


def test_rectangular_fault_window_is_found_with_its_shape(tmp_path):
    """The truth's stiffness loss is a rectangle one mesh period wide; the fit starts from sin^2 and
    fits the window's shape: the tooth is exact, the loss centred where it is, its area and width
    the truth's, its taper that of a rectangle."""
    path = make_set(tmp_path / "s", [("tooth_fault", {"tooth": 40, "depth": 0.12})],
                    {"effects.tooth_fault.window": "rectangular", "effects.tooth_fault.width_mesh_periods": 1.0})
    d = diagnose(path, effects=["tooth_fault", "mesh_stiffness"])
    _strict(d)
    assert d.verdict == "tooth_fault", d.explain()
    p = d.causes[0]["parameters"]
    assert p["tooth"] == 40, p
    area, centre = _fault_moments(p, {}, truth_model()[0])
    assert p["tooth"] + centre == pytest.approx(40.5, abs=0.1), p
    assert area == pytest.approx(0.12 * 1.0, rel=0.10), p
    assert p["width"] == pytest.approx(1.0, rel=0.10) and p["taper"] < 0.2, p
    assert d.causes[0]["heldout_gain"] > 0.9, p


def test_two_causes_tooth_fault_and_stiffness(tmp_path):
    """A fault whose stiffness loss is triangular (the fit's window is sin^2) and a mean mesh
    stiffness 7 % low, through the rig chain: both causes, the tooth exact, the scale within 5 %,
    the loss's area within 10 %, no third cause for the window's mismatch, and not complete."""
    path = make_set(tmp_path / "s", [("tooth_fault", {"tooth": 40, "depth": 0.15}), ("mesh_stiffness", {"scale": 0.93})],
                    {"effects.tooth_fault.window": "triangular"})
    d = diagnose(path, effects=["tooth_fault", "mesh_stiffness", "damping"])
    _strict(d)
    found = {c["effect"]: c["parameters"] for c in d.causes}
    assert set(found) == {"tooth_fault", "mesh_stiffness"}, d.explain()
    fault = found["tooth_fault"]
    assert fault["tooth"] == 40
    eps = float(truth_model()[0].geometry["contact_ratio"])
    area, _ = _fault_moments(fault, {}, truth_model()[0])   # of the fitted window's shape
    assert area == pytest.approx(0.15 * eps * window_shape("triangular", U).mean(), rel=0.10)
    assert found["mesh_stiffness"]["scale"] == pytest.approx(0.93, rel=0.05)
    assert not d.complete and d.level["extended"] > 3, d.explain()
    assert all(c["heldout_gain"] > 0.2 for c in d.causes)
    figs = [d.plot_residuals(tmp_path / "r.png"), d.plot_contributions(tmp_path / "c.png"), d.plot_speed()]
    assert len(figs[0].axes) >= 2 and (tmp_path / "r.png").stat().st_size > 10000


def test_torque_ripple_off_any_grid(tmp_path):
    """A 47.3 Hz ripple whose amplitude grows with the speed (a drive's PWM ripple, as rpm^0.2: 3.4 %
    of the torque at 700 rpm, 4.4 % at 2500), where the fitted ripple has one: named at its frequency
    and its amplitude among the truth's, and the verdict says that something is left. A ripple fixed
    in Hz has no phase of its own against the rotation: its phase is a nuisance of each record
    (docs/decision-rule.md), so none is judged."""
    law = OperatingPointLaw("effects.torque_ripple.amplitude", speed_exponent=0.2, reference_rpm=1600.0)
    path = make_set(tmp_path / "s", truth_causes=[
        Cause("torque_ripple", {"frequency_hz": 47.3, "amplitude": 0.04, "phase": 0.3}, point_keys=law)])
    d = diagnose(path, effects=["torque_ripple", "runout"])
    _strict(d)
    assert d.verdict == "torque_ripple", d.explain()
    p = d.causes[0]["parameters"]
    assert p["frequency_hz"] == pytest.approx(47.3, rel=0.01)
    assert 0.04 * (SPEEDS[0] / 1600.0) ** 0.2 <= p["amplitude"] <= 0.04 * (SPEEDS[-1] / 1600.0) ** 0.2
    assert not d.complete and d.level["extended"] < 0.2 * d.level["nominal"]


def test_runout_told_from_an_encoder_error(tmp_path):
    """A runout of order 3 against an encoder's angle error of the same order: the mesh dynamics
    filter the runout a little (these speeds reach a tenth of the mesh resonance), and for a runout
    of one sinusoid the held-out records tell them apart. The truth's runout is not one sinusoid: the gear's static TE
    has a fifth of it again at order 6 (its table te.gear_orders_rad; with z1 = z2 a gear order is
    the pinion's). The model holds one runout: the order-6 part is named as its lookalike, an encoder
    error (4.0e-6), and the verdict is not complete, for the line that only a runout makes: the
    order-6 sideband of the second mesh harmonic (order 116). Under that unexplained part an encoder
    error fits the order-3 line almost as well as the runout; the held-out records still tell them
    apart by more than the rule's threshold, and the runout is named."""
    h, ph = [0.0] * 6, [0.0] * 6
    h[5], ph[5] = 4e-6, -0.5
    path = make_set(tmp_path / "s", [("runout", {"order": 3, "amplitude": 2e-5, "phase": 0.7})],
                    {"te.gear_orders_rad": h, "te.gear_phases_rad": ph}, speeds=(700.0, 1000.0, 1300.0))
    d = diagnose(path, effects=["runout", "encoder_eccentricity"])
    doc = _strict(d)
    assert d.verdict == "runout", d.explain()
    second = d.causes[1]["parameters"]
    assert second["order"] == 6 and second["amplitude"] == pytest.approx(4e-6, rel=0.1)
    assert not d.complete and doc["details"]["remaining_line"]["pinion_order"] == pytest.approx(2 * 61 - 6, abs=0.6)
    p = d.causes[0]["parameters"]
    assert p["order"] == 3 and p.get("shaft", "pinion") == "pinion"
    assert p["amplitude"] == pytest.approx(2e-5, rel=0.1)
    assert abs(math.remainder(p["phase"] - 0.7, 2 * math.pi)) < 0.2
    ranks = {r["effect"]: r["heldout_gain"] for r in doc["ranking"]}
    assert ranks["encoder_eccentricity"] > 0.95 * ranks["runout"]
    assert ["runout", "encoder_eccentricity"] not in d.indistinguishable


def test_calibration_damping(tmp_path):
    """Through the rig chain (speed off and drifting, coloured noise), at speeds near the resonance.
    The truth's mesh damping grows with the speed (an oil film's, as rpm^0.3 about 2350 rpm: 0.0845
    at 1900 rpm, 0.0949 at 2800), the fitted one is one ratio: it is named among the truth's values
    (0.0845 measured: the record nearest the resonance weighs most) and the verdict is not complete."""
    law = OperatingPointLaw("mesh.damping_ratio", speed_exponent=0.3, reference_rpm=2350.0)
    speeds = (1900.0, 2200.0, 2500.0, 2800.0)
    path = make_set(tmp_path / "s", speeds=speeds, truth_causes=[Cause("damping", {"xi": 0.09}, point_keys=law)])
    d = diagnose(path, effects=["damping", "contact_exponent"])
    _strict(d)
    assert d.verdict == "damping", d.explain()
    assert [c["effect"] for c in d.causes] == ["damping"]
    xi = d.causes[0]["parameters"]["xi"]
    # (among the per-point values, widened by xi's 5 % as the suite's judge reads a law)
    assert 0.95 * 0.09 * (speeds[0] / 2350.0) ** 0.3 <= xi <= 1.05 * 0.09 * (speeds[-1] / 2350.0) ** 0.3
    assert not d.complete


def test_shaft_compliance(tmp_path):
    """The truth's shaft is damped hysteretically (a loss factor 0.04, frequency-independent: its
    viscous equivalent at each record's mesh frequency runs from 2.5 % at 700 rpm to 0.7 % at
    2500 rpm), through the rig chain; the fitted model has one viscous damping for every record.
    The mode is named, its open frequency read within the issue's 1 % (measured: 893 Hz, 0.8 % low:
    the one damping the fit has pulls it, the more the larger the loss factor: 1.0 % at 0.06,
    1.6 % at 0.1) and the inertia ratio within 10 % (1.85); the fitted damping lies among the
    truth's per-record values."""
    shaft = {"frequency_hz": 900.0, "inertia_ratio": 2.0}
    truth = Cause("shaft_compliance", shaft, point_keys=hysteretic_shaft_damping(0.04))
    path = make_set(tmp_path / "s", truth_causes=[truth])
    d = diagnose(path, effects=["shaft_compliance"])
    _strict(d)
    assert d.verdict == "shaft_compliance", d.explain()
    p = d.causes[0]["parameters"]
    assert p["frequency_hz"] == pytest.approx(900.0, rel=0.01)
    assert p["inertia_ratio"] == pytest.approx(2.0, rel=0.1)
    nominal = truth_model([("shaft_compliance", shaft)])[1]
    per_point = [hysteretic_shaft_damping(0.04)(nominal, rpm, 5000.0)["effects.shaft_compliance.damping_ratio"]
                 for rpm in SPEEDS]
    assert min(per_point) <= p["damping_ratio"] <= max(per_point)
    assert d.level["extended"] < 0.05 * d.level["nominal"]


def test_backlash_without_back_flank_contact_cannot_be_seen(tmp_path):
    path = make_set(tmp_path / "s", [("backlash", {"scale": 1.05})], speeds=(700.0, 1000.0, 1300.0))
    d = diagnose(path)
    doc = _strict(d)
    assert d.verdict == "none" and d.complete
    assert "cannot be seen" in doc["not_identifiable"]["backlash"]
    assert "backlash" in d.explain()


def test_cause_outside_the_catalogue_is_not_complete(tmp_path):
    """The first mesh-order static TE 60 % larger than the model's: no catalogue effect is that."""
    path = make_set(tmp_path / "s", keys={"te.mesh_orders_rad": [1.27e-5, 1.9474e-6, 1.5414e-6]},
                    speeds=(700.0, 1000.0, 1300.0))
    d = diagnose(path, effects=["mesh_stiffness", "runout"])
    doc = _strict(d)
    assert not d.complete
    assert d.level["extended"] > 1.5
    assert "complete: false" in d.explain() or d.verdict == "unexplained"
    line = doc["details"]["remaining_line"]  # what is left, said where it is: the first mesh harmonic
    assert line["mesh_harmonic"] == 1 and line["power_over_noise"] > 100
    assert "mesh harmonic 1" in d.explain()


def test_one_operating_point_held_out_on_revolutions(tmp_path):
    """One speed, held out on its revolutions; the fault window is triangular where the fitted one
    is sin^2: the tooth is named, and the verdict is not complete."""
    path = make_set(tmp_path / "s", [("tooth_fault", {"tooth": 12, "depth": 0.15})],
                    {"effects.tooth_fault.window": "triangular"}, speeds=(1300.0,), revolutions=4)
    d = diagnose(path, effects=["tooth_fault", "mesh_stiffness"])
    _strict(d)
    assert d.verdict == "tooth_fault" and d.causes[0]["parameters"]["tooth"] == 12, d.explain()
    assert not d.complete
    assert any("revolutions" in w for w in d.warnings)
    assert d.causes[0]["heldout_gain"] > 0.8
    # points sharing one speed do not crash
    same = make_set(tmp_path / "same", speeds=(1300.0,), torques=(5000.0, 5000.0, 5000.0), revolutions=2)
    assert diagnose(same, effects=["mesh_stiffness"]).verdict == "none"
