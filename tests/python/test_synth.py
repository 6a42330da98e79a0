"""The synthetic rig (gearcore.synth): deterministic for a seed, sensor settings that do what they say,
measurement sets that read back whole and hide the effect, and the ``gearcore synth`` command."""
from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import gearcore
from gearcore import cli
from gearcore.data.measurement import read_measurement
from gearcore.synth import SensorChain, sense, synth, write_synth

RPM, TORQUE, Z1 = 1500.0, 5000.0, 61
FS = 51200.0
EFFECT, PARAMS = "tooth_fault", {"tooth": 17, "depth": 0.1}
BASE = SensorChain(fs_hz=FS, noise_rad=2e-7)


def _synth(model, sensor=BASE, seed=1, revolutions=2, effect=EFFECT, params=PARAMS):
    points, truth = synth(model, [RPM], [TORQUE], effect, params, sensor, revolutions=revolutions, seed=seed,
                          workers=1)
    assert len(points) == 1
    return points[0], truth


@pytest.fixture(scope="module")
def base(preset):
    return _synth(preset)


# ------------------------------------------------------------------------------------------------
# determinism
# ------------------------------------------------------------------------------------------------


def test_same_seed_same_arrays_other_seed_other_noise(preset, base):
    p, truth = base
    again, _ = _synth(preset)
    assert np.array_equal(p.t, again.t) and np.array_equal(p.dte, again.dte)
    assert np.array_equal(p.truth_dte, again.truth_dte)
    other, _ = _synth(preset, seed=2)
    assert np.array_equal(other.truth_dte, p.truth_dte)  # the same truth ...
    assert not np.array_equal(other.dte, p.dte)  # ... other noise and encoder zero
    d = (other.dte - other.truth_dte) - (p.dte - p.truth_dte)
    assert np.std(d) == pytest.approx(math.sqrt(2) * 2e-7, rel=0.05)  # independent noise
    assert truth["effects.tooth_fault.tooth"] == 17 and truth["effects.tooth_fault.depth"] == 0.1
    assert p.file == "p000.csv" and p.rpm == RPM and p.torque == TORQUE


def test_synth_shows_the_effect(preset, base):
    p, _ = base
    nominal = gearcore.simulate(preset, RPM, TORQUE, revolutions=2, samples_per_mesh=64, rtol=1e-10, atol=1e-12)
    # the truth is the effect's DTE: a sideband at z1 + 2 far above the nominal one
    t_rev = 60.0 / RPM
    n = p.t.size
    assert n * (1 / FS) == pytest.approx(2 * t_rev, rel=1e-12)
    sb = gearcore.order_amplitudes(p.truth_dte, 2, [Z1 + 2])[0]
    sb0 = nominal.order_amplitudes([Z1 + 2])[0]
    assert sb > 10 * sb0, (sb, sb0)


# ------------------------------------------------------------------------------------------------
# the sensor chain
# ------------------------------------------------------------------------------------------------


def test_white_noise_level_and_encoder_zero(base):
    p, _ = base
    resid = p.dte - p.truth_dte
    offset = float(np.mean(resid))
    assert abs(offset) <= 1e-3 and abs(offset) > 1e-6  # drawn uniformly in +-1e-3 rad
    assert np.std(resid - offset) == pytest.approx(2e-7, rel=0.05)
    # white: no correlation between neighbouring samples
    r = resid - offset
    assert abs(np.corrcoef(r[:-1], r[1:])[0, 1]) < 0.1


def test_coloured_noise_rms_and_colour(preset):
    sensor = SensorChain(fs_hz=FS, noise_rad=0.0, coloured_noise_rad=5e-7, dc_offset_rad=0.0)
    p, _ = _synth(preset, sensor=sensor)
    resid = p.dte - p.truth_dte
    assert np.std(resid) == pytest.approx(5e-7, rel=1e-6)
    # 1st-order low-pass at 20 Hz sampled at 51.2 kHz: neighbouring samples almost equal
    assert np.corrcoef(resid[:-1], resid[1:])[0, 1] > 0.99
    spec = np.abs(np.fft.rfft(resid - resid.mean())) ** 2
    f = np.fft.rfftfreq(resid.size, 1 / FS)
    # a 1st-order spectrum falls as 1/f^2 above 20 Hz: over this 0.08 s record about 3/4 of the power lies
    # below 200 Hz, where white noise would put 0.8 %
    assert spec[f < 200.0].sum() > 0.5 * spec.sum()


def test_no_noise_and_fixed_offset_gives_the_truth(preset, base):
    sensor = SensorChain(fs_hz=FS, noise_rad=0.0, dc_offset_rad=3e-4)
    p, _ = _synth(preset, sensor=sensor)
    np.testing.assert_allclose(p.dte - p.truth_dte, 3e-4, rtol=0, atol=1e-18)
    assert np.array_equal(p.truth_dte, base[0].truth_dte)


def test_line_count_quantises_to_multiples_of_the_line_angle(preset, base):
    lines = 2 ** 17
    q = 2 * math.pi / lines
    p, _ = _synth(preset, sensor=replace(BASE, line_count=lines))
    k = p.dte / q
    assert np.max(np.abs(k - np.round(k))) < 1e-6
    assert np.unique(np.round(k)).size > 3
    # the same seed draws the same noise and offset: quantisation moves each value by at most q/2
    assert np.max(np.abs(p.dte - base[0].dte)) <= q / 2 * (1 + 1e-9)


def test_anti_alias_filter_removes_content_above_0_45_fs():
    fs, fine, dur = 1000.0, 8000.0, 1.0
    t = np.arange(int(dur * fine)) / fine
    A = 1e-5
    x = A * (np.sin(2 * np.pi * 200 * t) + np.sin(2 * np.pi * 450 * t) + np.sin(2 * np.pi * 470 * t)
             + np.sin(2 * np.pi * 700 * t))
    sensor = SensorChain(fs_hz=fs, noise_rad=0.0, dc_offset_rad=0.0)
    ts, y, clean = sense(t, x, True, sensor, dur, np.random.default_rng(0))
    assert ts.size == 1000 and ts[1] - ts[0] == pytest.approx(1 / fs, rel=1e-12)
    assert np.array_equal(y, clean)
    a = 2 * np.abs(np.fft.rfft(y)) / y.size  # 1 Hz bins
    assert a[200] == pytest.approx(A, rel=1e-3)  # pass band (0.2 fs) untouched
    assert a[450] < 0.15 * A  # 8th-order Butterworth at 0.4 fs, zero-phase: gain 0.13 at 0.45 fs
    assert a[470] < 0.1 * A
    assert a[300] < 1e-3 * A  # 700 Hz, above Nyquist, would alias to 300 Hz
    others = np.delete(a, [200, 450, 470])
    assert others.max() < 1e-3 * A


def test_speed_error_shifts_the_mesh_line_and_the_record(preset):
    err = 0.02
    fs, revs = 20000.0, 3
    sensor = SensorChain(fs_hz=fs, noise_rad=0.0, speed_error=err)
    p, _ = _synth(preset, sensor=sensor, revolutions=revs, effect=None, params=None)
    rpm_true = RPM * (1 + err)
    assert p.rpm == RPM  # the rig reports the nominal speed
    assert p.t.size == math.floor(revs * 60 / rpm_true * fs + 1e-9) == 2352
    # the mesh line: zero-padded, windowed spectrum around the nominal mesh frequency
    y = p.dte - p.dte.mean()
    nfft = 64 * y.size
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size), nfft))
    f = np.fft.rfftfreq(nfft, 1 / fs)
    fm_nom, fm_true = Z1 * RPM / 60, Z1 * rpm_true / 60  # 1525 and 1555.5 Hz
    band = (f > 0.95 * fm_nom) & (f < 1.05 * fm_nom)
    f_peak = f[band][np.argmax(spec[band])]
    assert abs(f_peak - fm_true) < 0.002 * fm_true, f"mesh line at {f_peak:.1f} Hz, expected {fm_true:.1f} Hz"
    assert abs(f_peak - fm_nom) > 0.015 * fm_nom


def test_revolutions_and_fs_give_the_sample_count(base):
    p, _ = base
    assert p.t.size == int(2 * 60 / RPM * FS) == 4096
    assert p.t[0] == 0.0 and np.allclose(np.diff(p.t), 1 / FS, rtol=1e-9)
    assert p.t[-1] + 1 / FS == pytest.approx(2 * 60 / RPM, rel=1e-12)


@pytest.mark.parametrize("sensor, match", [
    (SensorChain(fs_hz=0.0), "fs"),
    (SensorChain(noise_rad=-1e-7), "noise_rad"),
    (SensorChain(coloured_noise_rad=float("nan")), "coloured_noise_rad"),
    (SensorChain(line_count=0), "line_count"),
    (SensorChain(speed_error=0.2), "speed_error"),
    (SensorChain(anti_alias_fraction=0.6), "anti_alias_fraction"),
])
def test_bad_sensor_settings(preset, sensor, match):
    with pytest.raises(ValueError, match=match):
        synth(preset, [RPM], [TORQUE], sensor=sensor)


def test_bad_revolutions_and_effect(preset):
    with pytest.raises(ValueError, match="revolutions"):
        synth(preset, [RPM], [TORQUE], revolutions=0)
    with pytest.raises(ValueError, match="crack"):
        synth(preset, [RPM], [TORQUE], effect="crack", params={})


# ------------------------------------------------------------------------------------------------
# measurement sets
# ------------------------------------------------------------------------------------------------

def test_write_synth_round_trip_and_the_manifest_hides_the_effect(preset, base, tmp_path):
    p, truth = base
    out = write_synth(tmp_path / "set", preset, [p], description="rig run 7")
    ms = read_measurement(out)
    assert len(ms) == 1 and ms.unit == "rad" and ms.model == "chen2014" and ms.description == "rig run 7"
    q = ms[0]
    assert q.rpm == RPM and q.torque == TORQUE and q.file == "p000.csv"
    assert np.array_equal(q.t, p.t) and np.array_equal(q.dte, p.dte)  # repr: exact round trip
    assert ms.load_model() == preset and ms.load_model() != truth
    names = sorted(f.name for f in out.iterdir())
    assert names == ["measurement.toml", "p000.csv"]
    manifest = (out / "measurement.toml").read_text()
    for secret in ("tooth", "fault", "effect", "depth", "17", "0.1"):
        assert secret not in manifest, f"the manifest reveals {secret!r}:\n{manifest}"


def test_write_synth_keeps_a_nominal_model_with_overrides(preset, base, tmp_path):
    """A nominal model made from the preset with overrides is not the preset: the set must name (or
    copy) that model, not "chen2014"."""
    p, _ = base
    nominal = gearcore.load_model("chen2014", {"mesh.exponent": 1.0})
    out = write_synth(tmp_path / "set", nominal, [p])
    ms = read_measurement(out)
    assert ms.load_model()["mesh.exponent"] == 1.0, (
        f"write_synth wrote model = {ms.model!r} for a chen2014 model with mesh.exponent = 1.0: the "
        "overrides are lost (gearcore/synth.py write_synth() picks the preset name when model.source is "
        "'chen2014', which with_overrides() keeps)")


# ------------------------------------------------------------------------------------------------
# gearcore synth
# ------------------------------------------------------------------------------------------------


def test_synth_cli_writes_the_set_and_the_truth(base, tmp_path, capsys):
    p, _ = base
    out, truth = tmp_path / "set", tmp_path / "truth.json"
    code = cli.main(["synth", "--rpm", "1500", "--torque", "5000", "--effect", "tooth_fault:tooth=17,depth=0.1",
                     "--fs", "51200", "--revolutions", "2", "--seed", "1", "--workers", "1",
                     "--truth", str(truth), "--out", str(out)])
    assert code == 0
    assert "1 records at 51200 Hz" in capsys.readouterr().out
    ms = read_measurement(out)
    assert len(ms) == 1 and ms.model == "chen2014"
    assert np.array_equal(ms[0].dte, p.dte)  # the CLI is synth() with the same seed
    t = json.loads(truth.read_text())
    assert t["effect"] == "tooth_fault" and t["parameters"] == {"tooth": 17, "depth": 0.1} and t["seed"] == 1
    assert t["sensor"]["fs_hz"] == 51200.0 and t["sensor"]["noise_rad"] == 2e-7
    assert "tooth_fault" not in (out / "measurement.toml").read_text()


@pytest.mark.parametrize("effect", ["crack:depth=0.1", "tooth_fault:tooth=17", "tooth_fault:tooth=x,depth=0.1"])
def test_synth_cli_bad_effect_exits_2_with_one_line(tmp_path, capsys, effect):
    out = tmp_path / "set"
    code = cli.main(["synth", "--rpm", "1500", "--torque", "5000", "--effect", effect, "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.count("\n") == 1 and captured.err.startswith("gearcore: error:") and "--effect" in captured.err
    assert not out.exists()
