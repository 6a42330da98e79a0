"""The synthetic rig's truth-side variants do what they say, by closed forms: fault windows of other
shapes (quasi-static linear pair), coloured noise spectra, records that start after the marker,
speed error and drift in the mesh line, torque ripple at the motor behind a shaft (the shaft's
transfer function), outside causes, and the hidden-case judge on fixed documents."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

import gearcore
from gearcore.synth import Cause, SensorChain, coloured_noise, parse_cause, synth, truth_model
from gearcore.synth.truth import pitch_error_series

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.hard_cases import HARD_CASES, hard_case  # noqa: E402
from support.hidden_effects import Case, as_v2, draw_case, judge  # noqa: E402

QUIET = SensorChain(fs_hz=4096.0, noise_rad=0.0, dc_offset_rad=0.0)


def _one(model, rpm, torque, causes=(), sensor=QUIET, revolutions=1, truth_keys=None, truth_rtol=1e-10):
    pts, truth = synth(model, [rpm], [torque], sensor=sensor, revolutions=revolutions, workers=1, causes=causes,
                       truth_keys=truth_keys, truth_rtol=truth_rtol)
    return pts[0], truth


# ------------------------------------------------------------------------------------------------
# fault windows: a linear pair (n = 1, constant stiffness, no TE) at 200 rpm is nearly quasi-static,
# where the deflection under the fault is delta0 / (1 - d w(u))
# ------------------------------------------------------------------------------------------------

LINEAR = {"mesh.exponent": 1.0, "mesh.stiffness_harmonics": 0, "te.shaft_orders_rad": [0.0, 0.0, 0.0, 0.0],
          "te.mesh_orders_rad": [0.0, 0.0, 0.0]}
SLOW_RPM, PER_REV = 200.0, 61 * 32  # 32 samples per mesh period
SLOW = SensorChain(fs_hz=PER_REV * SLOW_RPM / 60.0, noise_rad=0.0, dc_offset_rad=0.0)


@pytest.fixture(scope="module")
def windows():
    """The three fault records, each minus its own level far from the window: the nominal linear pair
    with constant stiffness and no TE has a constant DTE, so that is the fault's effect alone."""
    model = gearcore.load_model("chen2014", LINEAR)
    out = {}
    for name, keys in (("sin2", {}), ("rectangular", {"effects.tooth_fault.window": "rectangular"}),
                       ("sin2_offset", {"effects.tooth_fault.offset_mesh_periods": 0.5})):
        cause = Cause("tooth_fault", {"tooth": 17, "depth": 0.1, "width": 1.0}, keys)
        p = _one(model, SLOW_RPM, 5000.0, (cause,), sensor=SLOW, truth_rtol=1e-8)[0]  # checked to 1 %
        u = 61 * p.t * SLOW_RPM / 60.0 - 17  # mesh periods after tooth 17 enters
        far = (u < -0.5) | (u > 2.5)
        assert np.ptp(p.truth_dte[far]) < 1e-3 * 0.1 * 3.8e-4  # flat away from the fault
        out[name] = (u, p.truth_dte - np.mean(p.truth_dte[far]))
    return model, out


def test_rectangular_and_sin2_fault_windows_differ_as_the_closed_form_says(windows):
    model, w = windows
    rb1, k0 = model.geometry["base_radius_m"][0], model["mesh.stiffness_N_per_m"]
    delta0 = 5000.0 / (rb1 ** 2 * k0)  # static deflection, rad on the pinion
    d, z1 = 0.1, 61
    u, rect = w["rectangular"]
    sin2 = w["sin2"][1]
    # the peak: delta0 d / (1 - d) for both; the rectangle's plateau holds it across the window's middle
    assert sin2.max() == pytest.approx(delta0 * d / (1 - d), rel=0.02)
    np.testing.assert_allclose(rect[(u > 0.3) & (u < 0.7)], delta0 * d / (1 - d), rtol=0.02)
    # integrated over the window: d / (1 - d) for the rectangle, 1 / sqrt(1 - d) - 1 for sin^2 (ratio 2.054)
    area = {k: np.sum(v) / (PER_REV / z1) / delta0 for k, v in (("rectangular", rect), ("sin2", sin2))}
    assert area["rectangular"] == pytest.approx(d / (1 - d), rel=0.01)
    assert area["sin2"] == pytest.approx(1 / math.sqrt(1 - d) - 1, rel=0.01)
    assert area["rectangular"] / area["sin2"] == pytest.approx(2.054, rel=0.01)


def test_fault_window_offset_moves_the_dip(windows):
    _, w = windows
    a, b = w["sin2"][1], w["sin2_offset"][1]
    lag = int(round(0.5 / 61 * PER_REV))  # half a mesh period in samples
    np.testing.assert_allclose(b[lag:], a[:-lag], atol=0.02 * np.max(np.abs(a)))
    assert np.argmax(b) - np.argmax(a) == lag


# ------------------------------------------------------------------------------------------------
# coloured noise
# ------------------------------------------------------------------------------------------------


def test_pink_noise_falls_as_one_over_f():
    fs = 25600.0
    x = coloured_noise(2 ** 17, fs, 3e-7, "pink", np.random.default_rng(1))
    assert np.std(x) == pytest.approx(3e-7, rel=1e-9)
    f, p = welch(x, fs, nperseg=8192)
    sel = (f > 20) & (f < 5000)
    slope = np.polyfit(np.log(f[sel]), np.log(p[sel]), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.1)


def test_band_noise_stays_in_its_band_and_lowpass_has_its_corner():
    fs = 25600.0
    x = coloured_noise(2 ** 17, fs, 1e-7, "band", np.random.default_rng(2), band_hz=(300.0, 900.0))
    f, p = welch(x, fs, nperseg=4096)
    inside = (f >= 300) & (f <= 900)
    assert p[inside].sum() > 0.97 * p.sum()
    y = coloured_noise(2 ** 17, fs, 1e-7, "lowpass", np.random.default_rng(3), corner_hz=200.0)
    f, p = welch(y, fs, nperseg=8192)
    plateau = np.mean(p[(f > 10) & (f < 40)])
    at_corner = np.mean(p[(f > 190) & (f < 210)])
    assert at_corner / plateau == pytest.approx(0.5, rel=0.2)  # 1 / (1 + (f/fc)^2) at f = fc
    assert np.mean(p[(f > 1900) & (f < 2100)]) / plateau == pytest.approx(1 / 101, rel=0.3)


def test_coloured_noise_through_the_sensor_chain(preset):
    sensor = SensorChain(fs_hz=25600.0, noise_rad=0.0, coloured_noise_rad=2e-7, coloured_noise_kind="pink",
                         dc_offset_rad=0.0)
    p, _ = _one(preset, 1500.0, 5000.0, sensor=sensor, revolutions=2)
    assert np.std(p.dte - p.truth_dte) == pytest.approx(2e-7, rel=1e-6)
    with pytest.raises(ValueError, match="coloured_noise_kind"):
        SensorChain(coloured_noise_rad=1e-7, coloured_noise_kind="brown").validate()
    with pytest.raises(ValueError, match="coloured_band_hz"):
        SensorChain(coloured_noise_rad=1e-7, coloured_noise_kind="band", coloured_band_hz=(900.0, 300.0)).validate()


# ------------------------------------------------------------------------------------------------
# time and speed
# ------------------------------------------------------------------------------------------------


def test_late_start_is_in_the_t_column_and_the_truth_is_the_later_part(preset):
    fs = 10000.0
    early, _ = _one(preset, 1500.0, 5000.0, (Cause("tooth_fault", {"tooth": 17, "depth": 0.1}),),
                    sensor=SensorChain(fs_hz=fs, noise_rad=0.0, dc_offset_rad=0.0), revolutions=2)
    late, _ = _one(preset, 1500.0, 5000.0, (Cause("tooth_fault", {"tooth": 17, "depth": 0.1}),),
                   sensor=SensorChain(fs_hz=fs, noise_rad=0.0, dc_offset_rad=0.0, start_time_s=0.0123), revolutions=2)
    assert late.t[0] == pytest.approx(0.0123, abs=1e-15) and late.t.size == early.t.size
    assert np.allclose(np.diff(late.t), 1 / fs, rtol=1e-9)
    k = 123  # 12.3 ms at 10 kHz
    # the late record ran one revolution more: the solver (rtol 1e-10) agrees to ~1e-12 rad
    np.testing.assert_allclose(late.truth_dte[:-k], early.truth_dte[k:], rtol=0, atol=1e-10)
    assert np.max(np.abs(late.truth_dte[:-k] - early.truth_dte[:-k])) > 1e-5  # it is not the same record


def _mesh_line_hz(y, fs, f_guess):
    nfft = 64 * y.size
    spec = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(y.size), nfft))
    f = np.fft.rfftfreq(nfft, 1 / fs)
    band = (f > 0.9 * f_guess) & (f < 1.1 * f_guess)
    return f[band][np.argmax(spec[band])]


def test_speed_drift_shows_in_the_mesh_line_at_the_start_and_the_end(preset):
    fs, rpm, drift, err = 20000.0, 1500.0, 0.03, 0.01
    p, _ = _one(preset, rpm, 5000.0, sensor=SensorChain(fs_hz=fs, noise_rad=0.0, speed_error=err, speed_drift=drift),
                revolutions=6)
    n = p.t.size // 4
    fm = 61 * rpm * (1 + err) / 60
    first, last = _mesh_line_hz(p.dte[:n], fs, fm), _mesh_line_hz(p.dte[-n:], fs, fm)
    # the speed goes linearly from (1 - drift/2) to (1 + drift/2) times the true one; the quarters' means
    # are at -3/8 and +3/8 of the drift
    assert first == pytest.approx(fm * (1 - 3 / 8 * drift), rel=2e-3)
    assert last == pytest.approx(fm * (1 + 3 / 8 * drift), rel=2e-3)
    assert p.true_rpm == pytest.approx(rpm * (1 + err)) and p.rpm == rpm


# ------------------------------------------------------------------------------------------------
# torque ripple at the motor behind the shaft vs at the pinion
# ------------------------------------------------------------------------------------------------


def _line(y, t, f):
    a = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    s, c, _ = np.linalg.lstsq(a, y, rcond=None)[0]
    return complex(s, c)


SHAFT = Cause("shaft_compliance", {"frequency_hz": 300.0, "inertia_ratio": 2.0, "damping_ratio": 0.05})
RIPPLE_SENSOR = SensorChain(fs_hz=10000.0, noise_rad=0.0, dc_offset_rad=0.0)


def _ripple_run(model, causes):
    # rtol 1e-8 here: the ratio is checked to 5 %, and the transient of the shaft mode is long
    pts, _ = synth(model, [1500.0], [5000.0], sensor=RIPPLE_SENSOR, revolutions=3, workers=1, causes=causes,
                   truth_rtol=1e-8)
    return pts[0]


@pytest.fixture(scope="module")
def shaft_base(preset):
    return _ripple_run(preset, (SHAFT,))


@pytest.mark.parametrize("f_hz", [60.0, 400.0])
def test_motor_ripple_reaches_the_mesh_through_the_shaft(preset, shaft_base, f_hz):
    """Below the mesh mode the pinion and gear move as one body; the motor's ripple then reaches them
    scaled by (1 + 2 i zeta w/ws) / (1 + 2 i zeta w/ws - w^2/wa^2) relative to the same ripple on the
    pinion, with wa = ws / sqrt(1 + r) the motor on the shaft with the pinion held."""
    fs_shaft, r, zeta = (SHAFT.params[k] for k in ("frequency_hz", "inertia_ratio", "damping_ratio"))
    lines = {}
    for where in ("pinion", "motor"):
        ripple = Cause("torque_ripple", {"frequency_hz": f_hz, "amplitude": 0.01, "phase": 0.0},
                       {"effects.torque_ripple.location": where})
        p = _ripple_run(preset, (SHAFT, ripple))
        lines[where] = _line(p.truth_dte - shaft_base.truth_dte, p.t, f_hz)
    w_ws, w_wa = f_hz / fs_shaft, f_hz / (fs_shaft / math.sqrt(1 + r))
    expected = (1 + 2j * zeta * w_ws) / (1 + 2j * zeta * w_ws - w_wa ** 2)
    ratio = lines["motor"] / lines["pinion"]
    assert abs(ratio) == pytest.approx(abs(expected), rel=0.05), (ratio, expected)
    assert abs(np.angle(ratio / expected)) < 0.05


# ------------------------------------------------------------------------------------------------
# outside causes and the truth model
# ------------------------------------------------------------------------------------------------


def test_pitch_error_series_rebuilds_the_bump():
    h, phi = pitch_error_series(61, 20, 1e-5, 1.5)
    th = np.linspace(0, 2 * np.pi, 4096, endpoint=False)
    y = sum(hk * np.sin((k + 1) * th + pk) for k, (hk, pk) in enumerate(zip(h, phi)))
    u = np.mod(th / (2 * np.pi) * 61 - 20, 61)
    bump = np.where(u < 1.5, 1e-5 * np.sin(np.pi * u / 1.5) ** 2, 0.0)
    np.testing.assert_allclose(y, bump - bump.mean(), atol=5e-7)  # 64 orders: within 5 % of the bump


def test_outside_causes_make_valid_models_and_conflicts_are_refused(preset):
    for text in ("half_backlash:scale=1.05", "pitch_error:tooth=3,amplitude=1e-5", "mesh_te:scale=1.5",
                 "smoothed_wave:transition=0.15", "contact_law:law=flores"):
        m = truth_model(preset, [parse_cause(text)])
        assert m != preset
    assert truth_model(preset, [parse_cause("half_backlash:scale=1.05")])["mesh.half_backlash_m"] == pytest.approx(
        1.05 * preset["mesh.half_backlash_m"])
    with pytest.raises(ValueError, match="both set model key"):
        truth_model(preset, [Cause("mesh_stiffness", {"scale": 0.9}), Cause("mesh_stiffness", {"scale": 1.1})])
    with pytest.raises(ValueError, match="unknown cause"):
        parse_cause("gremlins:x=1")


# ------------------------------------------------------------------------------------------------
# the hidden-case judge on fixed documents, and the hard cases build
# ------------------------------------------------------------------------------------------------


def _doc(causes, complete=True, verdict=None):
    return {"format": "gearcore-diagnosis/2", "verdict": verdict or (causes[0]["effect"] if causes else "none"),
            "causes": causes, "complete": complete, "indistinguishable": []}


def test_judge_accepts_the_truth_and_names_what_is_wrong():
    case = Case(causes=(Cause("tooth_fault", {"tooth": 40, "depth": 0.15}), Cause("mesh_stiffness", {"scale": 0.93})))
    right = [{"effect": "tooth_fault", "parameters": {"tooth": 40, "depth": 0.152}},
             {"effect": "mesh_stiffness", "parameters": {"scale": 0.931}}]
    assert judge(case, _doc(right)).ok
    j = judge(case, _doc(right[1:]))
    assert not j.ok and any("tooth_fault not found" in f for f in j.failures)
    wrong_tooth = [{"effect": "tooth_fault", "parameters": {"tooth": 41, "depth": 0.15}}] + right[1:]
    assert any("tooth 41" in f for f in judge(case, _doc(wrong_tooth)).failures)
    # a rectangular window of width 1 is judged by its loss's area and centroid: a sin^2 fit of width 2, the
    # same depth and centred on the rectangle matches; one of width 1 has half the area, one not moved back
    # is centred half a mesh period late
    rect = Case(causes=(Cause("tooth_fault", {"tooth": 5, "depth": 0.1, "width": 1.0},
                              {"effects.tooth_fault.window": "rectangular"}),))
    fit = {"tooth": 5, "depth": 0.1, "width": 2.0, "offset": -0.5}
    assert judge(rect, _doc([{"effect": "tooth_fault", "parameters": fit}])).ok
    half = judge(rect, _doc([{"effect": "tooth_fault", "parameters": {**fit, "width": 1.0, "offset": 0.0}}]))
    assert any("loss area" in f for f in half.failures)
    late = judge(rect, _doc([{"effect": "tooth_fault", "parameters": {**fit, "offset": 0.0}}]))
    assert [f for f in late.failures if "centred" in f] and not [f for f in late.failures if "area" in f]


def test_judge_null_outside_and_v1():
    null = Case()
    assert judge(null, _doc([])).ok
    assert not judge(null, _doc([{"effect": "damping", "parameters": {"xi": 0.071}}])).ok
    assert not judge(null, _doc([], complete=False, verdict="unexplained")).ok
    outside = Case(causes=(Cause("mesh_te", {"scale": 1.5}),))
    assert not judge(outside, _doc([], complete=True)).ok  # visible, outside the catalogue: not complete
    assert judge(outside, _doc([], complete=False, verdict="unexplained")).ok
    v1 = {"verdict": "runout", "parameters": {"order": 3, "amplitude": 1.05e-5, "phase": 0.52}, "gain": {"heldout": 0.9}}
    assert as_v2(v1)["causes"][0]["effect"] == "runout"
    assert judge(Case("runout", {"order": 3, "amplitude": 1e-5, "phase": 0.5}), v1).ok
    assert not judge(Case("runout", {"order": 3, "amplitude": 1.2e-5, "phase": 0.5}), v1).ok  # amplitude 12.5 % off


def test_drawn_cases_are_not_the_search_ranges():
    cases = [draw_case(1000 + i) for i in range(200)]
    ripple_hz = [c.params["frequency_hz"] for c in cases if c.effect == "torque_ripple" and "frequency_hz" in c.params]
    runout_orders = {c.params["order"] for c in cases if c.effect == "runout"}
    assert min(ripple_hz) < 2.0 or max(ripple_hz) > 600.0
    assert max(runout_orders) > 6
    assert all(c.sensor.speed_error != 0.0 for c in cases)  # every draw is off the manifest's speed
    assert draw_case(5).describe() == draw_case(5).describe()  # deterministic for a seed


def test_hard_cases_are_listed_and_small():
    assert len(HARD_CASES) >= 8
    for name in HARD_CASES:
        c = hard_case(name)
        assert len(c.speeds_rpm) * len(c.torques_Nm) <= 6 and c.revolutions == 2
    assert hard_case("late_start").sensor.start_time_s == 0.0123
    with pytest.raises(ValueError, match="hard case"):
        hard_case("nope")


# ------------------------------------------------------------------------------------------------
# gearcore synth with causes, truth keys and the rig's variants (the synth command alone: its parser)
# ------------------------------------------------------------------------------------------------


def _synth_cli(argv):
    from gearcore.cli import synth as synth_cli
    from gearcore.cli._args import Parser

    parser = Parser(prog="gearcore")
    synth_cli.register(parser.add_subparsers(dest="command", parser_class=Parser))
    args = parser.parse_args(["synth", "--rpm", "1500", "--torque", "5000", "--workers", "1"] + argv)
    return args.func(args)


def test_synth_cli_causes_truth_keys_and_rig_variants(tmp_path):
    import json

    from gearcore.data.measurement import read_measurement

    out, truth = tmp_path / "set", tmp_path / "truth.json"
    assert _synth_cli(["--effect", "tooth_fault:tooth=17,depth=0.1", "--cause", "mesh_te:scale=1.5",
                       "--truth-key", "effects.tooth_fault.window=rectangular", "--start-time", "0.0123",
                       "--coloured-noise", "1e-7", "--coloured-kind", "band", "--coloured-band", "200:900",
                       "--speed-drift", "0.001", "--truth", str(truth), "--out", str(out)]) == 0
    q = read_measurement(out)[0]
    assert q.t[0] == pytest.approx(0.0123, abs=1e-15)
    doc = json.loads(truth.read_text())
    assert [c["effect"] for c in doc["causes"]] == ["tooth_fault", "mesh_te"]
    assert [c["in_catalogue"] for c in doc["causes"]] == [True, False]
    assert doc["truth_keys"] == {"effects.tooth_fault.window": "rectangular"}
    assert doc["sensor"]["start_time_s"] == 0.0123 and doc["sensor"]["coloured_band_hz"] == [200.0, 900.0]
    manifest = (out / "measurement.toml").read_text()
    for secret in ("tooth", "mesh_te", "rectangular", "window"):
        assert secret not in manifest
    with pytest.raises(ValueError, match="--effect .*not in the catalogue"):
        _synth_cli(["--effect", "half_backlash:scale=1.1", "--out", str(tmp_path / "x")])
    with pytest.raises(ValueError, match="--cause .*unknown cause"):
        _synth_cli(["--cause", "gremlin:x=1", "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


def test_synth_cli_point_law(tmp_path):
    """--point-law: the truth's damping as rpm^0.3; the record at the reference speed is the one of
    the plain damping, the other differs; the law is in the truth file; bad laws are one-line errors."""
    import json

    from gearcore.data.measurement import read_measurement

    base = ["--rpm", "1200,2400", "--torque", "5000", "--effect", "damping:xi=0.05", "--noise", "0"]
    law = ["--point-law", "mesh.damping_ratio:reference_rpm=1200,speed_exponent=0.3"]
    assert _synth_cli(base + law + ["--truth", str(tmp_path / "t.json"), "--out", str(tmp_path / "a")]) == 0
    assert _synth_cli(base + ["--out", str(tmp_path / "b")]) == 0
    a, b = read_measurement(tmp_path / "a"), read_measurement(tmp_path / "b")
    assert np.max(np.abs(a[0].dte - b[0].dte)) < 1e-12 < np.max(np.abs(a[1].dte - b[1].dte))
    doc = json.loads((tmp_path / "t.json").read_text())
    assert doc["point_laws"] == [{"key": "mesh.damping_ratio", "reference_rpm": 1200.0, "speed_exponent": 0.3,
                                  "torque_exponent": 0.0, "reference_torque_Nm": 5000.0}]
    for bad, match in ((["--point-law", "mesh.nothing:reference_rpm=1"], "mesh.nothing"),
                       (["--point-law", "mesh.damping_ratio:speed_exponent=1"], "reference_rpm is required"),
                       (["--point-law", "mesh.damping_ratio:reference_rpm=0"], "reference_rpm expected a finite number > 0"),
                       (["--point-law", "mesh.damping_ratio:reference_rpm=9,slope=2"], "name=value")):
        with pytest.raises(ValueError, match=match):
            _synth_cli(base + bad + ["--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


# ------------------------------------------------------------------------------------------------
# the acquisition: two encoders' quantisation, a causal anti-alias filter
# ------------------------------------------------------------------------------------------------


def _tone(f_hz, fine_hz=80000.0, dur=0.5, amp=1e-5):
    t = np.arange(int(dur * fine_hz)) / fine_hz
    return t, amp * np.sin(2 * np.pi * f_hz * t)


def test_two_encoders_quantise_each_shaft_angle():
    from gearcore.synth import sense

    t, x = _tone(100.0)
    counts = (2 ** 16, 2 ** 15)
    ratio = 2.0  # z2 / z1
    sensor = SensorChain(fs_hz=10000.0, noise_rad=0.0, dc_offset_rad=0.0, counts_per_rev=counts)
    ts, y, clean = sense(t, x, True, sensor, 0.5, np.random.default_rng(4), rpm=600.0, gear_ratio=ratio)
    q1, q2 = 2 * np.pi / counts[0], 2 * np.pi / counts[1]
    err = y - clean
    # each counter truncates: the pinion's error spans q1, the gear's term ratio q2 (plus a constant: the
    # encoders' zeros)
    assert np.ptp(err) <= q1 + ratio * q2 + 1e-12
    # both errors uniform and independent: variance (q1^2 + ratio^2 q2^2) / 12
    assert np.std(err) == pytest.approx(math.sqrt((q1 ** 2 + (ratio * q2) ** 2) / 12), rel=0.1)


def test_causal_anti_alias_filter_lags_and_zero_phase_does_not():
    from scipy.signal import butter, sosfreqz

    from gearcore.synth import sense

    f, fine = 1000.0, 80000.0
    t, x = _tone(f, fine)
    out = {}
    for kind in ("zero_phase", "causal"):
        sensor = SensorChain(fs_hz=10000.0, noise_rad=0.0, dc_offset_rad=0.0, anti_alias=kind)
        ts, y, _ = sense(t, x, True, sensor, 0.5, np.random.default_rng(5))
        out[kind] = _line(y, ts, f) / 1e-5  # sin coefficient + i cos coefficient
    assert abs(np.angle(out["zero_phase"])) < 1e-3
    # the causal filter delays by the Butterworth's phase at 1 kHz (an 8th-order corner at 4 kHz)
    h = sosfreqz(butter(8, 4000.0, fs=fine, output="sos"), worN=[f], fs=fine)[1][0]
    lag = -np.angle(h)
    assert lag > 0.3
    # a delayed sine sin(w t - lag) = cos(lag) sin - sin(lag) cos: the phase of (s + i c) is -lag
    assert np.angle(out["causal"]) == pytest.approx(-lag, abs=1e-3)
    assert abs(out["causal"]) == pytest.approx(abs(h), rel=1e-3)


def test_encoder_eccentricity_is_in_the_measurement_only(preset):
    sensor = SensorChain(fs_hz=10000.0, noise_rad=0.0, dc_offset_rad=0.0, speed_error=1e-3)
    base, _ = _one(preset, 1500.0, 5000.0, sensor=sensor, revolutions=2)
    ecc = Cause("encoder_eccentricity", {"order": 3, "amplitude": 1e-5, "phase": 0.4, "shaft": "pinion"})
    p, truth = _one(preset, 1500.0, 5000.0, (ecc,), sensor=sensor, revolutions=2)
    assert truth == preset  # no model key: no dynamics
    theta1 = 2 * np.pi * p.true_rpm / 60.0 * p.t  # the pinion's true angle (the speed is 0.1 % off)
    np.testing.assert_allclose(p.truth_dte - base.truth_dte, 1e-5 * np.sin(3 * theta1 + 0.4), atol=1e-12)


def test_judge_gear_encoder_error_read_as_the_pinion_one_when_z1_equals_z2():
    case = Case(causes=(Cause("encoder_eccentricity", {"order": 2, "amplitude": 1e-5, "phase": 0.3, "shaft": "gear"}),))
    as_pinion = {"order": 2, "amplitude": 1e-5, "phase": 0.3 + math.pi - 2 * math.pi, "shaft": "pinion"}
    assert judge(case, _doc([{"effect": "encoder_eccentricity", "parameters": as_pinion}])).ok
    assert not judge(case, _doc([{"effect": "encoder_eccentricity", "parameters": {**as_pinion, "phase": 0.3}}])).ok


# ------------------------------------------------------------------------------------------------
# a hysteretically damped shaft: one loss factor, a viscous equivalent per operating point
# ------------------------------------------------------------------------------------------------


def test_hysteretic_shaft_damping_is_the_viscous_equivalent_at_each_mesh_frequency():
    """ζ = (η/2) f_s / fm: η/2 where the mesh frequency is the shaft's open frequency, half that at
    twice the speed; and synth's record at a point is the model with that point's damping."""
    from gearcore.synth import hysteretic_shaft_damping, truth_at
    nominal = gearcore.load_model("chen2014")
    shaft = Cause("shaft_compliance", {"frequency_hz": 610.0, "inertia_ratio": 2.0},
                  point_keys=hysteretic_shaft_damping(0.08))
    truth = truth_model(nominal, [shaft])
    key = "effects.shaft_compliance.damping_ratio"
    rpm_at_fs = 610.0 * 60.0 / 61
    assert shaft.point_keys(truth, rpm_at_fs, 500.0)[key] == pytest.approx(0.04, rel=1e-12)
    assert shaft.point_keys(truth, 2 * rpm_at_fs, 500.0)[key] == pytest.approx(0.02, rel=1e-12)
    assert truth_at(truth, [shaft], 2 * rpm_at_fs, 500.0)[key] == pytest.approx(0.02, rel=1e-12)
    with pytest.raises(ValueError, match="loss_factor"):
        hysteretic_shaft_damping(0.0)
    p, _ = _one(nominal, 1200.0, 500.0, causes=[shaft])
    viscous = Cause("shaft_compliance", {"frequency_hz": 610.0, "inertia_ratio": 2.0,
                                         "damping_ratio": 0.04 * rpm_at_fs / 1200.0})
    q, _ = _one(nominal, 1200.0, 500.0, causes=[viscous])
    other = Cause("shaft_compliance", {"frequency_hz": 610.0, "inertia_ratio": 2.0, "damping_ratio": 0.04})
    r, _ = _one(nominal, 1200.0, 500.0, causes=[other])
    assert np.max(np.abs(p.dte - q.dte)) < 1e-12
    assert np.max(np.abs(p.dte - r.dte)) > 1e-9   # the damping the point has matters at all


# ------------------------------------------------------------------------------------------------
# a number that follows the operating point (a cogging ripple constant in N m, an oil film's damping)
# ------------------------------------------------------------------------------------------------


def test_operating_point_law_scales_the_truths_number_per_point():
    """value(rpm, T) = value (rpm / rpm_ref)^a (T / T_ref)^b: a ripple fraction of exponent -1 in
    the torque is a constant ripple in N m; synth's record at a point has that point's value."""
    from gearcore.synth import OperatingPointLaw, truth_at
    nominal = gearcore.load_model("chen2014")
    cogging = Cause("torque_ripple", {"order": 3.0, "amplitude": 0.02, "phase": 0.1},
                    point_keys=OperatingPointLaw("effects.torque_ripple.amplitude", torque_exponent=-1.0,
                                                   reference_rpm=1000.0, reference_torque_Nm=5000.0))
    truth = truth_model(nominal, [cogging])
    key = "effects.torque_ripple.amplitude"
    assert truth_at(truth, [cogging], 700.0, 5000.0)[key] == pytest.approx(0.02, rel=1e-12)
    assert truth_at(truth, [cogging], 700.0, 500.0)[key] * 500.0 == pytest.approx(0.02 * 5000.0, rel=1e-12)
    film = OperatingPointLaw("mesh.damping_ratio", speed_exponent=0.3, reference_rpm=2000.0)
    assert film(nominal, 4000.0, 123.0)["mesh.damping_ratio"] == pytest.approx(
        float(nominal["mesh.damping_ratio"]) * 2.0 ** 0.3, rel=1e-12)
    for bad in ({"reference_rpm": 0.0}, {"reference_rpm": 1e3, "reference_torque_Nm": -1.0},
                {"reference_rpm": 1e3, "speed_exponent": float("nan")}):
        with pytest.raises(ValueError, match="OperatingPointLaw"):
            OperatingPointLaw("mesh.damping_ratio", **bad)
    p, _ = _one(nominal, 1200.0, 500.0, causes=[cogging])
    fixed = Cause("torque_ripple", {"order": 3.0, "amplitude": 0.2, "phase": 0.1})
    q, _ = _one(nominal, 1200.0, 500.0, causes=[fixed])
    assert np.max(np.abs(p.dte - q.dte)) < 1e-12


def test_a_measurement_term_of_any_form_is_read_at_the_drifting_rigs_angle():
    """synth's measurement_term (an encoder's calibration curve, here of two orders) is added as the
    catalogue's encoder terms are: through the same time warp of a drifting speed."""
    from gearcore.synth import SensorChain, synth
    nominal = gearcore.load_model("chen2014")
    chain = SensorChain(noise_rad=0.0, speed_error=3e-4, speed_drift=2e-3)
    enc = Cause("encoder_eccentricity", {"order": 2, "amplitude": 1e-5, "phase": -1.0})
    (a,), _ = synth(nominal, [900.0], [5000.0], sensor=chain, causes=[enc], seed=2)
    (b,), _ = synth(nominal, [900.0], [5000.0], sensor=chain, seed=2,
                    measurement_term=lambda th: 1e-5 * np.sin(2 * th - 1.0))
    (c,), _ = synth(nominal, [900.0], [5000.0], sensor=chain, seed=2)
    assert np.max(np.abs(a.dte - c.dte)) > 5e-6
    assert np.max(np.abs(a.dte - b.dte)) < 1e-12


# ------------------------------------------------------------------------------------------------
# the suite's cases of other forms (draw_case(forms=True), bench/diagnosis_suite.py --forms)
# ------------------------------------------------------------------------------------------------


def test_forms_change_only_the_causes_form_and_a_law_is_judged_by_its_range():
    from gearcore.synth import OperatingPointLaw
    plain = draw_case(77, ("torque_ripple", "encoder_eccentricity"))
    other = draw_case(77, ("torque_ripple", "encoder_eccentricity"), forms=True)
    assert other.sensor == plain.sensor
    assert [dict(c.params) for c in other.causes] == [dict(c.params) for c in plain.causes]
    ripple, enc = other.causes
    assert isinstance(ripple.point_keys, OperatingPointLaw) and plain.causes[0].point_keys is None
    (part,) = other.form_parts   # the encoder's second harmonic, synthesized, not judged on its own
    assert part.params["order"] == 2 * enc.params["order"] and part.params["amplitude"] < 0.3 * enc.params["amplitude"]
    law = ripple.point_keys
    values = [ripple.params["amplitude"] * law.factor(r, t) for r in other.speeds_rpm for t in other.torques_Nm]
    found = {"effect": "torque_ripple", "parameters": dict(ripple.params)}
    enc_found = [{"effect": "encoder_eccentricity", "parameters": dict(part.params)},   # both orders named
                 {"effect": "encoder_eccentricity", "parameters": dict(enc.params)}]
    inside = {**found, "parameters": {**found["parameters"], "amplitude": max(values)}}
    outside = {**found, "parameters": {**found["parameters"], "amplitude": 1.2 * max(values)}}
    assert judge(other, _doc([inside] + enc_found)).ok
    bad = judge(other, _doc([outside] + enc_found))
    assert not bad.ok and any("over the points" in f for f in bad.failures)
    # a sin^2 window is drawn anew as another shape; a runout gets its second harmonic in the gear's table
    fault = draw_case(3, ("tooth_fault",), forms=True).causes[0]
    assert fault.keys["effects.tooth_fault.window"] != "sin2"
    runout = draw_case(5, ("runout",), forms=True).causes[0]
    h = runout.keys["te.gear_orders_rad"]
    assert len(h) == 2 * runout.params["order"] and 0.1 * runout.params["amplitude"] <= h[-1] <= 0.3 * runout.params["amplitude"]
