"""The diagnosis of an angles set (issue 12, item 7): the synthetic encoder rig — z 15/30, two
4000-count encoders latched at 10 kHz, the pinion's 3 % off in scale and 1 mrad eccentric, a gear
once-per-rev of 30 mrad, the speed drifting ±2 %, three revolutions at 84 rpm, one point. The gear
is oval as well as eccentric (6 mrad again at gear order 2, the rig's ``OVAL_GEAR``): no
cause of the catalogue is a once-per-rev with a second harmonic."""
from __future__ import annotations

import json

import pytest

from gearcore.data.measurement import read_measurement
from gearcore.diagnosis import diagnose
from gearcore.synth.angles import OVAL_GEAR as OVAL, encoder_rig_set


@pytest.fixture(scope="module")
def rig_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("rig")
    bad = encoder_rig_set(root / "scale_error", gear_side_harmonics=OVAL)
    good = encoder_rig_set(root / "corrected", corrected=True, gear_side_harmonics=OVAL)
    return bad, good


def _strict(d):
    return json.loads(json.dumps(d.to_dict(), allow_nan=False))


def test_scale_error_is_named_not_diagnosed(rig_sets):
    bad, _ = rig_sets
    d = diagnose(bad.path)
    doc = _strict(d)
    assert doc["verdict"] == "unexplained" and doc["complete"] is False
    assert d.simulations == 0
    (f,) = doc["measurement_chain"]
    assert f["encoder"] == "pinion"
    assert f["measured_ratio"] == pytest.approx(1.94, abs=2e-3)
    assert 3870 <= f["counts_per_rev_fix"][0] <= 3890 and f["counts_per_rev_fix"][1] == pytest.approx(4000, rel=1e-3)
    assert any("pinion encoder" in w and "3880" in w for w in doc["warnings"])


@pytest.mark.slow
def test_fixed_scale_gives_gear_once_per_rev(rig_sets):
    """The scale fix of the ratio check applied, or the corrected set: the gear-side once-per-rev
    named (runout on the gear or the gear encoder's eccentricity, lookalikes at 84 rpm; the rule
    does not list them as indistinguishable on this set),
    30 mrad within 10 %, and the oval part's line (pinion order 1, where the pinion encoder's
    eccentricity adds to it) named second.

    Held out on revolutions, each revolution is compared from its second order up: the gear's
    once-per-rev and the pinion's order 1 are seen through their leakage, whose shapes overlap.
    The blocks are whole pair periods (two pinion revolutions, one of the gear) for training and
    the revolution after for held-out scoring, so the gear's once-per-rev is a line of the training
    blocks; both lines are named by the decision rule and refitted jointly."""
    bad, good = rig_sets
    check = read_measurement(bad.path, ratio="report").ratio_checks[0]
    fixed = read_measurement(bad.path, scale=check.scale_fix)
    assert fixed.consistent
    d = diagnose(good.path)
    doc = _strict(d)
    first = doc["causes"][0]
    assert first["effect"] in ("runout", "encoder_eccentricity")
    p = first["parameters"]
    assert p["shaft"] == "gear" and p["order"] == 1
    dte_amplitude = p["amplitude"] * (1.0 if first["effect"] == "runout" else 30 / 15)
    assert dte_amplitude == pytest.approx(0.030, rel=0.10)
    # the pinion-order-1 line: the oval part (6 mrad) and the pinion encoder's (1 mrad) on one line
    (second,) = doc["causes"][1:]
    q = second["parameters"]
    gear_side = q.get("shaft", "pinion") == "gear"
    assert q["order"] * (15 / 30 if gear_side else 1) == 1
    line = q["amplitude"] * (30 / 15 if gear_side and second["effect"] == "encoder_eccentricity" else 1.0)
    assert 0.006 <= line <= 0.007
    assert doc["gain"]["heldout"] > 0.5
    sp = doc["speed"]["p000.csv"]
    assert sp["measured_rpm"] == pytest.approx(84.0, rel=1e-3)
    assert sp["drift"] == pytest.approx(0.02, rel=0.15)
    # left: 1.13 x the noise, a line near 1054 Hz (the one-sinusoid truth leaves one at 2111 Hz)
    assert doc["complete"] is False and doc["details"]["level_over_noise"]["extended"] > 1.0


@pytest.mark.slow
def test_two_speeds_tooth_fault_and_gear_runout(tmp_path):
    """Issue 12's "done when": an angles set of a two-speed record (300 and 450 rpm, 250 N m,
    counts latched at 50 kHz, three revolutions each) with a pinion tooth fault (tooth 4, depth 0.5)
    and the gear-side once-per-rev of 30 mrad gives both causes (the rig's 1 mrad pinion-encoder
    eccentricity is found too). The fault's window is triangular, where the fitted one is sin²: its
    loss (depth x width x the window's mean) comes out within 10 %."""
    from gearcore.synth.angles import rig_model
    from support.hidden_effects import _loss_moments

    truth = rig_model({"effects.tooth_fault.tooth": 4, "effects.tooth_fault.depth": 0.5,
                       "effects.tooth_fault.window": "triangular"})
    s = encoder_rig_set(tmp_path / "two", corrected=True, rpm=[300.0, 450.0], model=truth, nominal_model=rig_model(),
                        torque=250.0, latch_hz=50_000.0)
    # the candidates that could make these lines (the whole catalogue's competition runs in the
    # rig-chain tests; at 300 rpm each simulation is slow, and CI's time is bounded)
    doc = _strict(diagnose(s.path, effects=["tooth_fault", "runout", "encoder_eccentricity", "mesh_stiffness"]))
    found = {c["effect"]: c["parameters"] for c in doc["causes"]}
    gear_side = found.get("runout") if found.get("runout", {}).get("shaft") == "gear" else None
    if gear_side is None:
        gear_side = dict(found["encoder_eccentricity"], amplitude=2 * found["encoder_eccentricity"]["amplitude"])
    assert gear_side["order"] == 1 and gear_side["amplitude"] == pytest.approx(0.030, rel=0.10)
    fault = found["tooth_fault"]
    assert fault["tooth"] == 4 and fault.get("shaft", "pinion") == "pinion"
    eps = float(rig_model().geometry["contact_ratio"])
    area = _loss_moments(fault["depth"], fault.get("width", eps), fault.get("offset", 0.0), "sin2", 0.2)[0]
    assert area == pytest.approx(_loss_moments(0.5, eps, 0.0, "triangular", 0.2)[0], rel=0.10)
