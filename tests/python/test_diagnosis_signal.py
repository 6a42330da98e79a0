"""The signal pieces of the diagnosis against closed forms: the noise floor under white and
coloured noise, the fractional shift, the speed measured from a record, the registry's translations
(no simulation here except where said)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.signal import lfilter

import gearcore
from gearcore.diagnosis.compare import Evaluator, Record, measure_speed, measure_speeds, mesh_line_speed
from gearcore.diagnosis.effects import effect_overrides, parse_effect, with_effect
from gearcore.diagnosis.registry import catalogue, registry, spec
from gearcore.diagnosis.result import clean
from gearcore.signal import fractional_shift, noise_floor

FS, RPM = 25600.0, 1200.0


def _lines(t: np.ndarray, rpm: float) -> np.ndarray:
    th = 2 * np.pi * rpm / 60.0 * t
    return 8e-4 * np.sin(th) + 3e-5 * np.sin(2 * th + 1) + 3e-6 * np.sin(61 * th) + 1e-6 * np.sin(122 * th + 2)


def test_noise_floor_white_and_coloured():
    rng = np.random.default_rng(0)
    n = int(3 * 60 / RPM * FS)
    t = np.arange(n) / FS
    white = rng.normal(0, 2e-7, n)
    nf = noise_floor(_lines(t, RPM) + white, FS, 60 / RPM, FS / 4, 10.0)
    assert nf.method == "revolution_difference"
    # synchronous lines cancel; a white noise of sigma has the level sigma^2 at every frequency
    assert np.sqrt(nf.at(np.array([1000.0, 3000.0, 5000.0]))) == pytest.approx(2e-7, rel=0.1)
    assert np.sqrt(nf.at(np.array([50.0, 100.0]))) == pytest.approx(2e-7, rel=0.35)  # the low end: a fitted line
    # a first-order low-pass noise (corner 50 Hz) on top: the floor follows its density
    a = math.exp(-2 * math.pi * 50.0 / FS)
    c = lfilter([1 - a], [1, -a], rng.normal(0, 1, n + 4096))[4096:]
    c *= 2e-7 / c.std()
    nf2 = noise_floor(_lines(t, RPM) + white + c, FS, 60 / RPM, FS / 4, 10.0)
    f = np.array([40.0, 5000.0])
    # white-equivalent level of the low-pass: sigma_c^2 * (fs/2) / (pi fc / 2 ... ) -> the ratio to white
    psd_c = (1 - a) ** 2 / np.abs(1 - a * np.exp(-2j * np.pi * f / FS)) ** 2
    level_c = 4e-14 * psd_c / np.mean((1 - a) ** 2 / np.abs(1 - a * np.exp(-2j * np.pi * np.linspace(0, 0.5, 20001))) ** 2)
    expected = 4e-14 + level_c
    assert nf2.at(f)[1] == pytest.approx(expected[1], rel=0.3)
    assert nf2.at(f)[0] == pytest.approx(expected[0], rel=0.5)
    assert nf2.at(f)[0] > 5 * nf2.at(f)[1]  # coloured: not one white level


def test_fractional_shift_is_band_limited_interpolation():
    x = np.sin(2 * np.pi * 0.21 * np.arange(3000) + 0.3)
    y, valid = fractional_shift(x, 812.37)
    ref = np.sin(2 * np.pi * 0.21 * (np.arange(3000) + 812.37) + 0.3)
    assert valid.stop - valid.start > 2000
    assert np.abs(y[valid] - ref[valid]).max() < 1e-5


@pytest.mark.parametrize("error", [5e-4, -3e-3])
def test_speed_measured_from_the_record(error):
    """A record whose true speed is off the manifest's, with a synchronous pulse that no model has
    (a fault), white noise, and a start 12.3 ms after the marker: the speed to 1e-6."""
    rng = np.random.default_rng(1)
    true_rpm = RPM * (1 + error)
    t = 0.0123 + np.arange(int(2.2 * 60 / RPM * FS)) / FS
    th = 2 * np.pi * true_rpm / 60.0 * t
    pulse = 2e-6 * np.exp(-((np.mod(th, 2 * np.pi) - 2.0) / 0.05) ** 2)
    y = _lines(t, true_rpm) + pulse + rng.normal(0, 2e-7, t.size)
    rec = Record("r.csv", RPM, RPM, 1.0, t, y - y.mean(), FS, (10.0, FS / 4))
    rpm = measure_speed(rec, np.zeros(4), np.zeros(4), teeth=61)
    assert rpm / true_rpm - 1 == pytest.approx(0.0, abs=1e-6)


def _record(error: float, seed: int = 1) -> tuple[Record, float]:
    rng = np.random.default_rng(seed)
    true_rpm = RPM * (1 + error)
    t = np.arange(int(2.2 * 60 / true_rpm * FS)) / FS
    th = 2 * np.pi * true_rpm / 60.0 * t
    pulse = 2e-6 * np.exp(-((np.mod(th, 2 * np.pi) - 2.0) / 0.05) ** 2)
    y = _lines(t, true_rpm) + pulse + rng.normal(0, 2e-7, t.size)
    return Record("r.csv", RPM, RPM, 1.0, t, y - y.mean(), FS, (10.0, FS / 4)), true_rpm


@pytest.mark.parametrize("error", [2e-2, -4.5e-2, 8e-2, 9e-3])
def test_speed_far_off_the_manifest_found_from_the_mesh_lines(error):
    """A speed beyond the periodicity's reach (half a mesh period, 0.82 % on 61 teeth: a motor's
    slip, a set point in the manifest): the mesh lines (61 teeth, 3e-6 rad beside a 1x line of 8e-4)
    find it to 1.5e-4, the periodicity refines it to 5e-6 (this record's noise allows 0.5-3e-6 at
    any error, 5e-4 included). Refined about the manifest's speed instead, the search misses it."""
    rec, true_rpm = _record(error)
    assert mesh_line_speed(rec, 61) / true_rpm - 1 == pytest.approx(0.0, abs=1.5e-4)
    assert measure_speed(rec, np.zeros(4), np.zeros(4), teeth=61) / true_rpm - 1 == pytest.approx(0.0, abs=5e-6)
    if abs(error) > 0.011:
        from gearcore.diagnosis.compare import _scan, refinement_span
        from gearcore.signal.orders import fractional_shift

        def cost(rpm: float) -> float:
            shifted, valid = fractional_shift(rec.y, 60.0 / rpm * rec.fs)
            return float(np.mean((shifted[valid] - rec.y[valid]) ** 2))

        about_manifest = _scan(cost, RPM, refinement_span(61) * RPM, RPM / 1e4)
        assert abs(about_manifest / true_rpm - 1) > 1e-3


def test_speed_off_the_manifest_is_said():
    """measure_speeds names a record whose speed is further off its manifest's than half a mesh
    period (0.82 % on 61 teeth; here 3 %), and not one 0.3 % off (no simulation: both records hold more than 1.2 revolutions)."""
    model = gearcore.load_model("chen2014")
    far, _ = _record(3e-2)
    near, _ = _record(3e-3, seed=2)
    near.file = "near.csv"
    warnings: list[str] = []
    ev = Evaluator([far, near], 1)
    try:
        measure_speeds([far, near], model, ev, warnings.append)
    finally:
        ev.close()
    assert ev.calls == 0
    assert len(warnings) == 1 and warnings[0].startswith("r.csv: the record runs at 1236 rpm, +3.00 % off")


def test_registry_is_the_catalogue():
    assert set(catalogue()) == {"tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness",
                                "damping", "contact_exponent", "encoder_eccentricity", "backlash"}
    for name, s in registry().items():
        assert s.name == name and s.description
        for p in s.parameters:
            assert p.kind in ("float", "int", "choice")
            if p.kind != "choice":
                assert p.low < p.high, (name, p.name)
        assert (s.side == "measurement") == (name == "encoder_eccentricity")
    # physical ranges, not a generator's
    assert spec("torque_ripple").parameter("frequency_hz").low == 0.5
    assert spec("shaft_compliance").parameter("frequency_hz").low == 20.0
    w = spec("tooth_fault").parameter("width")
    assert (w.low, w.high) == (0.3, 3.0)


def test_backlash_keeps_the_contact_law(preset):
    """k0 B^(1-n) and the viscous damping stay: without back-flank contact the response is the
    nominal's to 1e-9 rad, while the raw gap key alone changes it by ~2e-5 rad."""
    ov = effect_overrides(preset, "backlash", {"scale": 1.05})
    n = preset["mesh.exponent"]
    k0, b0 = preset["mesh.stiffness_N_per_m"], preset["mesh.half_backlash_m"]
    assert ov["mesh.half_backlash_m"] == pytest.approx(1.05 * b0)
    assert ov["mesh.stiffness_N_per_m"] * ov["mesh.half_backlash_m"] ** (1 - n) == pytest.approx(k0 * b0 ** (1 - n))
    a = gearcore.simulate(preset, 1000.0, 5000.0, rtol=1e-9, atol=1e-11)
    b = gearcore.simulate(with_effect(preset, "backlash", {"scale": 1.05}), 1000.0, 5000.0, rtol=1e-9, atol=1e-11)
    c = gearcore.simulate(preset.with_overrides({"mesh.half_backlash_m": 1.05 * b0}), 1000.0, 5000.0, rtol=1e-9,
                          atol=1e-11)
    assert a.back_impacts == 0
    assert np.abs((a.dte - a.dte.mean()) - (b.dte - b.dte.mean())).max() < 1e-9
    assert np.abs((a.dte - a.dte.mean()) - (c.dte - c.dte.mean())).max() > 1e-6


def test_encoder_eccentricity_is_a_measurement_term(preset):
    s = spec("encoder_eccentricity")
    assert effect_overrides(preset, "encoder_eccentricity", {"order": 1, "amplitude": 1e-5, "shaft": "gear"}) == {}
    th = np.linspace(0, 2 * np.pi, 9)
    # a gear encoder's error reaches the DTE times -z2/z1 (z1 = z2 = 61 here)
    term = s.measurement(preset, th, {"order": 1, "amplitude": 1e-5, "phase": 0.0, "shaft": "gear"})
    np.testing.assert_allclose(term, -1e-5 * np.sin(th))


def test_the_pinion_angle_of_a_drifting_record_is_the_integral_of_its_speed():
    """A record whose speed drifts by 0.5 % from its first sample to its last: its pinion angle is
    the integral of the drifting speed (trapezoids, independent of the closed form), so that an
    encoder's error of order 15 on it is the one the shaft turns through (within 1e-6 of its
    amplitude; at the mean speed's angle it would be off by 0.2 of its amplitude)."""
    from scipy.integrate import cumulative_trapezoid

    rpm, drift, n = 1200.0, 0.005, 2560
    t = 0.003 + np.arange(n) / FS
    rec = Record("x", rpm, rpm, 500.0, t, np.zeros(n), FS, (10.0, 0.25 * FS), drift=drift)
    duration = n / FS
    speed = 2 * np.pi * rpm / 60.0 * (1.0 + drift * (t - (t[0] + 0.5 * duration)) / duration)
    theta0 = 2 * np.pi * rpm / 60.0 * float(rec.sim_t[0])
    truth = theta0 + cumulative_trapezoid(speed, t, initial=0.0)
    assert np.max(np.abs(rec.theta - truth)) < 1e-9
    k, a = 15, 1e-5
    assert np.max(np.abs(a * np.sin(k * rec.theta) - a * np.sin(k * truth))) < 1e-6 * a
    assert np.max(np.abs(a * np.sin(k * 2 * np.pi * rpm / 60.0 * t) - a * np.sin(k * truth))) > 0.1 * a


def test_parse_and_bad_parameters(preset):
    assert parse_effect("tooth_fault:tooth=17,depth=0.1,shaft=gear") == ("tooth_fault", {"tooth": 17, "depth": 0.1,
                                                                                         "shaft": "gear"})
    with pytest.raises(ValueError, match="unknown parameter"):
        effect_overrides(preset, "runout", {"order": 1, "amplitude": 1e-5, "wobble": 1})
    with pytest.raises(ValueError, match="must be an integer"):
        effect_overrides(preset, "runout", {"order": 1.5, "amplitude": 1e-5})
    with pytest.raises(ValueError, match="shaft.*pinion, gear"):
        effect_overrides(preset, "runout", {"order": 1, "amplitude": 1e-5, "shaft": "motor"})
    with pytest.raises(ValueError, match="unknown effect.*the catalogue has"):
        spec("gremlins")


def test_strict_json_cleaning():
    doc = clean({"a": float("nan"), "b": [1.0, float("inf"), np.float64(2.5)], "c": np.int64(3), "d": np.bool_(True)})
    assert json.dumps(doc, allow_nan=False) == '{"a": null, "b": [1.0, null, 2.5], "c": 3, "d": true}'


def _noise_records(seed: int, kind: str, line_rad: float = 0.0) -> list:
    """Four 2-revolution records of white (2e-7) + coloured (1e-7) noise only, as the comparison
    blocks them, with the pooled floor; ``line_rad``: a non-synchronous sine at 333.3 Hz in the first."""
    from gearcore.diagnosis.compare import _block
    from gearcore.signal.noise import pooled_noise_floor
    from gearcore.synth.noise import coloured_noise

    rng = np.random.default_rng(seed)
    recs = []
    for rpm in (700.0, 1300.0, 1900.0, 2500.0):
        n = int(2 * 60 / rpm * FS)
        t = np.arange(n) / FS
        y = rng.normal(0, 2e-7, n) + coloured_noise(n, FS, 1e-7, kind, rng, 5.0, (60.0, 200.0))
        if line_rad and not recs:
            y = y + line_rad * np.sin(2 * np.pi * 333.3 * t)
        recs.append(Record("x", rpm, rpm, 5000.0, t, y - y.mean(), FS, (2 * FS / n, 0.25 * FS)))
    floor = pooled_noise_floor([(r.y, FS, 60 / r.rpm) for r in recs], 0.25 * FS, min(r.band_hz[0] for r in recs))
    for r in recs:
        r.noise = floor
    return recs, [_block(recs, i, 0, r.t.size, False) for i, r in enumerate(recs)]


def test_noise_of_a_sharp_band_alone_is_white_against_its_own_floor_at_the_stated_rate():
    """Noise alone, of a band with sharp edges beside white noise, is called white against the
    floor measured from it at the rule's rate: the floor follows the band's edges (a median over a
    fixed quarter of the frequency, as before, averaged each edge away, and 11 of 30 such sets of
    noise alone were called not white)."""
    from gearcore.diagnosis.compare import whiteness
    from gearcore.diagnosis.rule import FAMILY_ALPHA, white_limit
    from noise_sets import noise_set

    draws = 12
    above = 0
    for seed in range(draws):
        recs, blocks = noise_set(500 + seed, "band")
        above += whiteness({i: r.y for i, r in enumerate(recs)}, blocks, recs, (61, 61)) >= white_limit()
    assert above <= draws * FAMILY_ALPHA + 3 * math.sqrt(draws * FAMILY_ALPHA)


def test_whiteness_null_distribution_and_power():
    """Coloured noise alone stays white against the floor measured from it (the statistic is -ln of
    a Bonferroni p-value that allows for the floor's own error: the old one reached 343 on these
    sets), and a sine of half the white noise's standard deviation is found, where it is."""
    from gearcore.diagnosis.compare import fitness, strongest_line, whiteness

    worst = 0.0
    for seed in range(12):
        for kind in ("lowpass", "band"):
            recs, blocks = _noise_records(seed, kind)
            res = {i: r.y for i, r in enumerate(recs)}
            worst = max(worst, whiteness(res, blocks))
            assert fitness(res, blocks).level == pytest.approx(1.0, abs=0.12)
    assert worst < 10.0
    recs, blocks = _noise_records(0, "lowpass", line_rad=1e-7)
    res = {i: r.y for i, r in enumerate(recs)}
    assert whiteness(res, blocks) > 14.0
    line = strongest_line(res, blocks, recs, 61)
    assert line["file"] == "x" and line["frequency_hz"] == pytest.approx(333.3, abs=6.0)
    assert line["mesh_harmonic"] is None
