"""The model keys of profile shift, gear-side static TE and effects, tooth-fault window shapes, the
smoothed stiffness wave and the ripple location, reached through ``load_model`` overrides and model
files (the keys live in the C++ key table; no binding of their own)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import gearcore
from gearcore import _core
from gearcore.model import model_from_toml_text

NEW_KEYS = [
    "gear.profile_shift", "mesh.stiffness_wave", "mesh.transition_mesh_periods", "te.gear_orders_rad",
    "te.gear_phases_rad", "te.gear_angle_at_marker_rad", "effects.tooth_fault.shaft", "effects.tooth_fault.window",
    "effects.tooth_fault.offset_mesh_periods", "effects.tooth_fault.peak_fraction", "effects.runout.shaft",
    "effects.torque_ripple.location",
]


def test_the_new_keys_are_in_the_key_table_with_docs():
    keys = {k["key"]: k for k in _core.config_keys()}
    for key in NEW_KEYS:
        assert key in keys, key
        assert keys[key]["doc"] and keys[key]["type"], key
        assert not keys[key]["required"], key


def test_the_preset_is_unchanged_by_the_new_keys(preset):
    assert not set(NEW_KEYS) & set(preset.entries)
    zero = gearcore.load_model("chen2014", {"gear.profile_shift": [0.0, 0.0], "te.gear_orders_rad": []})
    assert zero == preset
    assert zero.geometry["contact_ratio"] == preset.geometry["contact_ratio"]


def _contact_ratio(z1: int, z2: int, m: float, x1: float, x2: float, alpha_deg: float = 20.0) -> float:
    """eps of a profile-shifted pair, written out with scipy's root finder for alpha_w."""
    alpha = math.radians(alpha_deg)
    inv = lambda a: math.tan(a) - a  # noqa: E731
    target = inv(alpha) + 2.0 * math.tan(alpha) * (x1 + x2) / (z1 + z2)
    alpha_w = brentq(lambda a: inv(a) - target, 1e-6, 1.5, xtol=1e-15)
    a_w = m * (z1 + z2) / 2.0 * math.cos(alpha) / math.cos(alpha_w)
    r1, r2 = m * z1 / 2.0, m * z2 / 2.0
    rb1, rb2 = r1 * math.cos(alpha), r2 * math.cos(alpha)
    ra1, ra2 = r1 + m * (1.0 + x1), r2 + m * (1.0 + x2)
    path = math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - a_w * math.sin(alpha_w)
    return path / (math.pi * m * math.cos(alpha))


@pytest.mark.parametrize("x", [(0.123, -0.123), (0.5, 0.2), (0.0, 0.0)])
def test_profile_shift_through_overrides(x):
    model = gearcore.load_model("chen2014", {"gear.teeth": [15, 30], "gear.module_mm": 1.0, "gear.profile_shift": list(x)})
    expected = _contact_ratio(15, 30, 1e-3, *x)
    assert model.geometry["contact_ratio"] == pytest.approx(expected, rel=1e-11)
    assert model.geometry["tip_radius_m"][0] == pytest.approx(7.5e-3 + 1e-3 * (1.0 + x[0]), rel=1e-14)
    # the record's pair: x1 + x2 = 0 lowers eps from 1.5675 to 1.5516
    if x == (0.123, -0.123):
        assert model.geometry["contact_ratio"] == pytest.approx(1.5516014, abs=1e-7)


def test_bad_values_name_the_key():
    with pytest.raises(ValueError, match=r"gear\.profile_shift\[0\]"):
        gearcore.load_model("chen2014", {"gear.profile_shift": [2.0, 0.0]})
    with pytest.raises(ValueError, match=r"te\.gear_phases_rad: expected 2 phases"):
        gearcore.load_model("chen2014", {"te.gear_orders_rad": [1e-6, 1e-6], "te.gear_phases_rad": [0.0]})
    with pytest.raises(ValueError, match=r"effects\.tooth_fault\.window"):
        gearcore.load_model("chen2014", {"effects.tooth_fault.tooth": 3, "effects.tooth_fault.depth": 0.1,
                                         "effects.tooth_fault.window": "cosine"})
    with pytest.raises(ValueError, match=r"mesh\.transition_mesh_periods: required"):
        gearcore.load_model("chen2014", {"mesh.stiffness_wave": "smoothed"})
    with pytest.raises(ValueError, match=r"effects\.torque_ripple\.location"):
        gearcore.load_model("chen2014", {"effects.torque_ripple.order": 2.0, "effects.torque_ripple.amplitude": 0.01,
                                         "effects.torque_ripple.location": "motor"})


def test_a_model_file_with_the_new_keys_round_trips():
    overrides = {
        "gear.profile_shift": [0.1, -0.05], "mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": 0.1,
        "te.gear_orders_rad": [2e-5, 0.0, 1e-6], "te.gear_phases_rad": [0.3, 0.0, -1.0],
        "te.gear_angle_at_marker_rad": 1.25, "effects.tooth_fault.tooth": 4, "effects.tooth_fault.depth": 0.1,
        "effects.tooth_fault.shaft": "gear", "effects.tooth_fault.window": "asymmetric",
        "effects.tooth_fault.peak_fraction": 0.15, "effects.tooth_fault.offset_mesh_periods": 0.4,
        "effects.runout.order": 2, "effects.runout.amplitude_rad": 1e-5, "effects.runout.shaft": "gear",
    }
    model = gearcore.load_model("chen2014", overrides)
    text = model.to_toml()
    assert 'window = "asymmetric"' in text and 'stiffness_wave = "smoothed"' in text
    back = model_from_toml_text(text)
    assert back == model
    for key, value in overrides.items():
        assert back.entries[key] == value, key


def _dte(model, rpm=1500.0, torque=5000.0, **options):
    return gearcore.simulate(model, rpm, torque, revolutions=1, samples_per_mesh=8, **options).dte


def test_gear_runout_of_an_equal_pair_is_pinion_runout_with_the_phase_moved(preset):
    """z1 = z2: runout of order k on the gear, gear angle a at the marker, phase p = on the pinion, p + k a."""
    a, p = 0.8, 0.3
    gear = preset.with_overrides({"te.gear_angle_at_marker_rad": a, "effects.runout.order": 2,
                                  "effects.runout.amplitude_rad": 2e-5, "effects.runout.phase_rad": p,
                                  "effects.runout.shaft": "gear"})
    pinion = preset.with_overrides({"effects.runout.order": 2, "effects.runout.amplitude_rad": 2e-5,
                                    "effects.runout.phase_rad": p + 2 * a})
    # the two formulations agree to the solver's accuracy: at rtol 1e-8 that is ~3e-8 of the DTE,
    # 2e-6 of the runout's effect, so the comparison runs at rtol 1e-10
    tight = {"rtol": 1e-10, "atol": 1e-12}
    d_gear, d_pinion, d_none = _dte(gear, **tight), _dte(pinion, **tight), _dte(preset, **tight)
    scale = np.ptp(d_gear - d_none)
    assert scale > 1e-6  # the runout is visible
    np.testing.assert_allclose(d_gear, d_pinion, rtol=0, atol=1e-6 * scale)


def test_ripple_on_the_motor_is_todays_and_is_filtered_by_the_shaft(preset):
    """Below the shaft mode (900 Hz) the shaft passes a motor ripple on: pinion and motor give the same
    response; well above it the motor's inertia and the shaft filter it out."""
    base = preset.with_overrides({"effects.shaft_compliance.frequency_hz": 900.0,
                                  "effects.shaft_compliance.inertia_ratio": 2.0})
    none = _dte(base)

    def response(frequency_hz, location=None):
        ripple = {"effects.torque_ripple.frequency_hz": frequency_hz, "effects.torque_ripple.amplitude": 0.05}
        if location:
            ripple["effects.torque_ripple.location"] = location
        return _dte(base.with_overrides(ripple)) - none

    low_motor, low_pinion = np.ptp(response(75.0)), np.ptp(response(75.0, "pinion"))
    assert 0.9 < low_motor / low_pinion < 1.15  # measured 1.02
    high_today, high_motor, high_pinion = response(2500.0), response(2500.0, "motor"), response(2500.0, "pinion")
    np.testing.assert_array_equal(high_motor, high_today)  # no location with a shaft: the motor, as before
    assert np.ptp(high_motor) < 0.2 * np.ptp(high_pinion)  # measured 0.046
