"""Measurement sets (docs/data-format.md §§1–5): round trip, every bad-input case, whole-or-nothing I/O, order tracking."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import gearcore
from gearcore.data import measurement as ms
from gearcore.data.measurement import MeasurementPoint, read_measurement, write_measurement
from gearcore.signal import nonsynchronous_residual, order_spectrum_of, resample_to_angle, synchronous_average
from gearcore.signal import order_amplitudes, order_phases

RB1 = 61 * 4e-3 * math.cos(math.radians(20.0)) / 2.0
Z = 61


def make_point(rpm=600.0, torque=5000.0, spr=512, revs=3, t0=0.0, seed=0) -> MeasurementPoint:
    """Synchronously sampled DTE (rad): a mean, shaft orders 1, 2 and mesh orders 1, 2, a little noise."""
    rng = np.random.default_rng(seed)
    f1 = rpm / 60.0
    n = spr * revs
    t = t0 + np.arange(n) / (spr * f1)
    th = 2 * np.pi * f1 * t
    dte = (3e-5 + 2e-6 * np.sin(th + 0.3) + 5e-7 * np.sin(2 * th) + 1e-6 * np.sin(Z * th - 1.0)
           + 2e-7 * np.sin(2 * Z * th) + 1e-9 * rng.standard_normal(n))
    return MeasurementPoint(file="", rpm=rpm, torque=torque, t=t, dte=dte)


@pytest.fixture
def good_set(tmp_path) -> Path:
    pts = [make_point(600.0, 5000.0, seed=1), make_point(900.0, 500.0, seed=2), make_point(1200.0, 0.0, seed=3)]
    return write_measurement(tmp_path / "set", pts, description="synthetic rig")


# --------------------------------------------------------------------------------------------
# round trip
# --------------------------------------------------------------------------------------------


def test_round_trip_rad_is_exact(tmp_path):
    pts = [make_point(600.0, 5000.0, seed=1), make_point(900.0, 500.0, revs=2, seed=2)]
    path = write_measurement(tmp_path / "s", pts, description="two points")
    assert sorted(p.name for p in path.iterdir()) == ["measurement.toml", "p000.csv", "p001.csv"]
    s = read_measurement(path)
    assert (s.model, s.description, s.quantity, s.unit, s.reference) == \
        ("chen2014", "two points", "dte", "rad", "once-per-rev")
    assert s.operating_points == [(600.0, 5000.0), (900.0, 500.0)]
    assert [p.file for p in s] == ["p000.csv", "p001.csv"]
    for a, b in zip(pts, s.points):
        np.testing.assert_array_equal(a.t, b.t)        # repr numbers: exact
        np.testing.assert_array_equal(a.dte, b.dte)
    np.testing.assert_allclose(s.sample_rates_hz, [512 * 10.0, 512 * 15.0], rtol=1e-12)
    assert s.points[0].revolutions == pytest.approx(3.0, rel=1e-12)
    assert s.base_radius_m == pytest.approx(RB1, rel=1e-12)
    # the manifest itself is also accepted
    assert len(read_measurement(path / "measurement.toml")) == 2


def test_round_trip_metres(tmp_path):
    p = make_point()
    path = write_measurement(tmp_path / "m", [p], unit="m")
    t, v = ms.read_record_csv(path / "p000.csv")
    np.testing.assert_allclose(v, p.dte * RB1, rtol=1e-15)   # on disk: metres along the line of action
    s = read_measurement(path)
    assert s.unit == "m"
    np.testing.assert_allclose(s.points[0].dte, p.dte, rtol=1e-12)
    np.testing.assert_allclose(s.to_rad(v), p.dte, rtol=1e-12)
    np.testing.assert_allclose(s.from_rad(p.dte), v, rtol=1e-12)
    assert ms.to_rad(1.0, "m", RB1) == pytest.approx(1.0 / RB1)


def test_model_as_object_and_as_relative_path(tmp_path):
    model = gearcore.load_model("chen2014", {"mesh.exponent": 1.0})
    a = write_measurement(tmp_path / "a", [make_point()], model=model)
    s = read_measurement(a)
    assert s.model == "model.toml" and s.load_model()["mesh.exponent"] == 1.0
    model_file = tmp_path / "models" / "m.toml"
    model.to_toml(model_file)
    b = write_measurement(tmp_path / "sets" / "b", [make_point()], model=model_file)
    s = read_measurement(b)
    assert not Path(s.model).is_absolute()           # recorded relative to the set folder
    assert s.load_model() == model


def test_refuses_to_overwrite_unless_asked(tmp_path, good_set):
    with pytest.raises(ValueError, match=r"not empty.*overwrite=True"):
        write_measurement(good_set, [make_point(700.0)])
    assert len(read_measurement(good_set)) == 3
    write_measurement(good_set, [make_point(700.0)], overwrite=True)
    s = read_measurement(good_set)
    assert s.operating_points == [(700.0, 5000.0)]
    assert sorted(p.name for p in good_set.iterdir()) == ["measurement.toml", "p000.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]        # nothing left aside
    empty = tmp_path / "empty"
    empty.mkdir()
    write_measurement(empty, [make_point()])                              # an empty folder is fine
    assert len(read_measurement(empty)) == 1


def test_interrupted_write_leaves_nothing(tmp_path, good_set, monkeypatch):
    real = ms._csv_text
    calls = {"n": 0}

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(ms, "_csv_text", flaky)
    with pytest.raises(KeyboardInterrupt):
        write_measurement(tmp_path / "new", [make_point(), make_point(900.0)])
    assert not (tmp_path / "new").exists()
    calls["n"] = 0
    with pytest.raises(KeyboardInterrupt):
        write_measurement(good_set, [make_point(), make_point(900.0)], overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]       # no temporary folders left
    assert len(read_measurement(good_set)) == 3                       # the old set is intact


def test_writer_validates_points_before_writing(tmp_path):
    bad = make_point()
    bad.dte[5] = np.nan
    with pytest.raises(ValueError, match=r"point 1 .*sample 5: dte is nan; expected a finite number"):
        write_measurement(tmp_path / "x", [make_point(), bad])
    short = make_point(revs=1)
    short = MeasurementPoint("", 600.0, 1.0, short.t[:100], short.dte[:100])
    with pytest.raises(ValueError, match=r"point 0 .*revolution"):
        write_measurement(tmp_path / "x", [short])
    with pytest.raises(ValueError, match=r"torque"):
        write_measurement(tmp_path / "x", [MeasurementPoint("", 600.0, -1.0, bad.t, bad.dte)])
    with pytest.raises(ValueError, match=r"unit 'mm'"):
        write_measurement(tmp_path / "x", [make_point()], unit="mm")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# bad input: each case of docs/data-format.md §5 names the file, the line, and what was expected
# --------------------------------------------------------------------------------------------

MANIFEST = """\
format = "gearcore-measurement/1"
model = "chen2014"
description = "rig"

[signal]
quantity = "dte"
unit = "rad"
reference = "once-per-rev"

[[point]]
file = "p000.csv"
rpm = 600.0
torque = 5000.0

[[point]]
file = "p001.csv"
rpm = 900.0
torque = 500.0
"""
# line numbers in MANIFEST
L_FORMAT, L_MODEL, L_UNIT, L_RPM2, L_TORQUE2 = 1, 2, 7, 17, 18


def _edit_csv(path: Path, line: int, text: str | None) -> None:
    lines = path.read_text().splitlines()
    if text is None:
        del lines[line - 1]
    else:
        lines[line - 1] = text
    path.write_text("\n".join(lines) + "\n")


def _csv_line(path: Path, line: int) -> tuple[str, str]:
    return tuple(path.read_text().splitlines()[line - 1].split(","))


def _make_raw_set(folder: Path, manifest: str = MANIFEST) -> Path:
    folder.mkdir()
    for i, rpm in enumerate((600.0, 900.0)):
        p = make_point(rpm, seed=i)
        (folder / f"p{i:03d}.csv").write_text(ms._csv_text(p.t, p.dte, "t,dte"))
    (folder / "measurement.toml").write_text(manifest)
    return folder


def test_raw_set_is_good(tmp_path):
    s = read_measurement(_make_raw_set(tmp_path / "s"))
    assert s.operating_points == [(600.0, 5000.0), (900.0, 500.0)]


CSV_CASES = {
    "missing column": (12, lambda t, v: t, r"p001\.csv, line 12: missing column.*expected two columns 't,dte'"),
    "extra column": (12, lambda t, v: f"{t},{v},1.0", r"p001\.csv, line 12: extra column.*expected two columns"),
    "empty line": (12, lambda t, v: "", r"p001\.csv, line 12: empty line"),
    "not a number": (12, lambda t, v: f"{t},1.2.3", r"p001\.csv, line 12: dte = '1\.2\.3' is not a number"),
    "NaN": (12, lambda t, v: f"{t},nan", r"p001\.csv, line 12: dte is nan; expected a finite number"),
    "inf": (12, lambda t, v: f"{t},-inf", r"p001\.csv, line 12: dte is -inf; expected a finite number"),
    "inf in t": (12, lambda t, v: f"inf,{v}", r"p001\.csv, line 12: t is inf; expected a finite number"),
    "non-increasing time": (12, lambda t, v: f"{float(t) - 1e-3!r},{v}",
                            r"p001\.csv, line 12: t = .* is not greater than the previous t = .*"
                            r"expected strictly increasing time"),
    "non-uniform time": (12, lambda t, v: f"{float(t) + 1e-6!r},{v}",
                         r"p001\.csv, line 12: time step .* differs from the record's step .*expected uniform sampling"),
    "header": (1, lambda t, v: "time,dte", r"p001\.csv, line 1: header 'time,dte'; expected exactly 't,dte'"),
}


@pytest.mark.parametrize("case", list(CSV_CASES))
def test_bad_csv(tmp_path, case):
    line, edit, pattern = CSV_CASES[case]
    folder = _make_raw_set(tmp_path / "s")
    f = folder / "p001.csv"
    _edit_csv(f, line, edit(*_csv_line(f, line)))
    with pytest.raises(ValueError, match=pattern):
        read_measurement(folder)


def test_bad_csv_found_by_the_slow_pass_after_an_earlier_good_region(tmp_path):
    folder = _make_raw_set(tmp_path / "s")
    f = folder / "p000.csv"
    _edit_csv(f, 1000, "0.5;1e-5")
    with pytest.raises(ValueError, match=r"p000\.csv, line 1000: missing column"):
        read_measurement(folder)


def test_missing_file(tmp_path):
    folder = _make_raw_set(tmp_path / "s")
    (folder / "p001.csv").unlink()
    with pytest.raises(ValueError, match=r"p001\.csv: file not found"):
        read_measurement(folder)


def test_record_shorter_than_a_revolution(tmp_path):
    folder = _make_raw_set(tmp_path / "s")
    f = folder / "p001.csv"
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:400]) + "\n")   # 399 samples of 512 per revolution
    with pytest.raises(ValueError, match=r"p001\.csv: the record lasts 0\.0519531 s \(399 samples at 7680 Hz\), 0\.7793 of a pinion revolution; "
                                         r"at 900 rpm one revolution takes 0\.0666667 s: expected at least"):
        read_measurement(folder)


MANIFEST_CASES = {
    "unknown unit": (('unit = "rad"', 'unit = "mm"'),
                     rf"measurement\.toml, line {L_UNIT}: signal\.unit = 'mm'; expected 'rad' or 'm' \(rad on the pinion"),
    "unknown preset": (('model = "chen2014"', 'model = "chen2015"'),
                       rf"measurement\.toml, line {L_MODEL}: model 'chen2015' is not a preset \(chen2014\)"),
    "negative speed": (("rpm = 900.0", "rpm = -900.0"),
                       rf"measurement\.toml, line {L_RPM2}: point 2 \(p001\.csv\): rpm = -900\.0; expected a pinion speed > 0"),
    "zero speed": (("rpm = 900.0", "rpm = 0"), rf"line {L_RPM2}: point 2 .*rpm = 0; expected"),
    "speed as text": (("rpm = 900.0", 'rpm = "fast"'), rf"line {L_RPM2}: point 2 .*rpm = 'fast'"),
    "negative torque": (("torque = 500.0", "torque = -500.0"),
                        rf"measurement\.toml, line {L_TORQUE2}: point 2 \(p001\.csv\): torque = -500\.0; expected a pinion torque >= 0"),
    "unknown manifest key": (('description = "rig"', 'descriptoin = "rig"'),
                             r"measurement\.toml, line 3: unknown key 'descriptoin'; expected only format, model"),
    "unknown point key": (("torque = 500.0", "torque = 500.0\nspeed = 3"),
                          r"measurement\.toml, line 19: point 2: unknown key 'speed'; expected only file, rpm, torque"),
    "unknown signal key": (('reference = "once-per-rev"', 'reference = "once-per-rev"\nscale = 2'),
                           r"measurement\.toml, line 9: unknown key signal\.scale"),
    "wrong format string": (("gearcore-measurement/1", "gearcore-measurement/2"),
                            rf"measurement\.toml, line {L_FORMAT}: format = 'gearcore-measurement/2'; expected 'gearcore-measurement/1'"),
    "wrong quantity": (('quantity = "dte"', 'quantity = "te"'), r"line 6: signal\.quantity = 'te'; expected 'dte'"),
    "wrong reference": (('reference = "once-per-rev"', 'reference = "none"'), r"line 8: signal\.reference = 'none'"),
    "missing torque": (("torque = 500.0", ""), r"measurement\.toml, line 15: point 2: missing key 'torque'"),
    "duplicate file": (('file = "p001.csv"', 'file = "p000.csv"'), r"point 2: file 'p000\.csv' is listed twice"),
    "not TOML": (("rpm = 900.0", "rpm = = 900"), r"measurement\.toml: not valid TOML"),
    "missing model file": (('model = "chen2014"', 'model = "models/pair.toml"'),
                           r"line 2: model 'models/pair\.toml' is not a preset .*no model file .*models/pair\.toml"),
}


@pytest.mark.parametrize("case", list(MANIFEST_CASES))
def test_bad_manifest(tmp_path, case):
    (old, new), pattern = MANIFEST_CASES[case]
    assert old in MANIFEST
    assert MANIFEST.count(old) == 1
    folder = _make_raw_set(tmp_path / "s", MANIFEST.replace(old, new))
    with pytest.raises(ValueError, match=pattern):
        read_measurement(folder)


def test_bad_model_file_names_the_manifest_and_the_model(tmp_path):
    folder = _make_raw_set(tmp_path / "s", MANIFEST.replace('model = "chen2014"', 'model = "pair.toml"'))
    text = gearcore.load_model().to_toml().replace("exponent = 1.5", "exponent = 1.5\nexpnent = 2.0")
    (folder / "pair.toml").write_text(text)
    with pytest.raises(ValueError, match=r"measurement\.toml, line 2: model 'pair\.toml': .*pair\.toml.*expnent"):
        read_measurement(folder)
    (folder / "pair.toml").write_text(gearcore.load_model().to_toml())
    assert read_measurement(folder).load_model() == gearcore.load_model()


def test_no_set_at_all(tmp_path):
    with pytest.raises(ValueError, match=r"nowhere: no such measurement set"):
        read_measurement(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"empty/measurement\.toml: file not found"):
        read_measurement(tmp_path / "empty")


def test_nothing_half_read(tmp_path):
    """A bad last point fails the whole set, though the first points were good."""
    folder = _make_raw_set(tmp_path / "s")
    _edit_csv(folder / "p001.csv", 700, "0.1,nan")
    with pytest.raises(ValueError, match=r"p001\.csv, line 700"):
        read_measurement(folder)


def test_large_file_reads_whole(tmp_path):
    rpm, spr, revs = 600.0, 1000, 100
    p = make_point(rpm, spr=spr, revs=revs)
    assert p.t.size == 100_000
    folder = write_measurement(tmp_path / "big", [p])
    s = read_measurement(folder)
    np.testing.assert_array_equal(s.points[0].dte, p.dte)
    # an error at the very end of a large file is still located
    _edit_csv(folder / "p000.csv", 99_999, "1,2,3")
    with pytest.raises(ValueError, match=r"p000\.csv, line 99999: extra column"):
        read_measurement(folder)


# --------------------------------------------------------------------------------------------
# order tracking
# --------------------------------------------------------------------------------------------

ORDERS = np.array([1.0, 3.0, 61.0, 122.0])
AMPS = np.array([2e-6, 4e-7, 1e-6, 3e-7])
PHASES = np.array([0.4, -1.2, 2.0, -0.3])


def _signal(theta: np.ndarray) -> np.ndarray:
    return 1e-5 + sum(a * np.sin(k * theta + p) for k, a, p in zip(ORDERS, AMPS, PHASES))


def test_synchronous_sampling_is_exact():
    rpm, spr, revs = 600.0, 1024, 4
    f1 = rpm / 60
    t = np.arange(spr * revs) / (spr * f1)
    x = _signal(2 * np.pi * f1 * t)
    ang, vals = resample_to_angle(t, x, rpm, spr)
    np.testing.assert_allclose(ang, 2 * np.pi * f1 * t, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(vals, x, rtol=0, atol=1e-18)
    avg = synchronous_average(t, x, rpm, spr)
    assert avg.revolutions == revs
    np.testing.assert_allclose(avg.average, x[:spr], rtol=0, atol=1e-18)
    assert avg.scatter_rms < 1e-18
    np.testing.assert_allclose(order_amplitudes(avg.average, 1, ORDERS), AMPS, rtol=1e-10)
    np.testing.assert_allclose(order_phases(avg.average, 1, ORDERS), PHASES, atol=1e-9)
    orders, amp = order_spectrum_of(MeasurementPoint("", rpm, 0.0, t, x), max_order=200)
    assert orders[1] == pytest.approx(1 / revs) and orders[-1] == 200
    np.testing.assert_allclose(amp[(ORDERS * revs).astype(int)], AMPS, rtol=1e-10)
    assert amp[0] == pytest.approx(1e-5, rel=1e-10)
    others = np.setdiff1d(np.arange(amp.size), np.r_[0, (ORDERS * revs).astype(int)])
    assert amp[others].max() < 1e-18


def test_asynchronous_sampling_and_offset_start():
    """Sample rate unrelated to the speed, record starting between markers: the spline resampling
    still gives amplitudes and marker-referred phases."""
    rpm, fs = 600.0, 13_777.0
    f1 = rpm / 60
    t = 0.01234 + np.arange(int(5.6 * fs / f1)) / fs
    x = _signal(2 * np.pi * f1 * t)
    ang, vals = resample_to_angle(t, x, rpm, 1024)
    assert vals.size % 1024 == 0 and vals.size // 1024 == 5
    assert ang[0] >= 2 * np.pi * f1 * t[0] and ang[-1] <= 2 * np.pi * f1 * (t[-1] + 1 / fs)
    np.testing.assert_allclose(vals, _signal(ang), rtol=0, atol=3e-10)  # spline: 3e-4 of the mesh amplitude at worst (ends)
    avg = synchronous_average(t, x, rpm, 1024)
    assert avg.revolutions == 5
    np.testing.assert_allclose(avg.average, _signal(avg.angle_rad), rtol=0, atol=1e-10)
    # spline attenuation ~ (2 pi f h)^4 / 384 = 2.5e-4 at order 122 (11.3 samples per period)
    np.testing.assert_allclose(order_amplitudes(avg.average, 1, ORDERS), AMPS, rtol=3e-4)
    np.testing.assert_allclose(order_phases(avg.average, 1, ORDERS), PHASES, atol=3e-4)
    orders, amp = order_spectrum_of(MeasurementPoint("", rpm, 0.0, t, x), samples_per_rev=1024)
    np.testing.assert_allclose(amp[(ORDERS * 5).astype(int)], AMPS, rtol=3e-4)


def test_speed_profile():
    """A speed ramp 600 -> 618 rpm: with the profile the orders are sharp again."""
    rpm0, ramp, fs = 600.0, 30.0, 20_000.0        # rpm(t) = 600 + 30 t/s
    t = np.arange(int(0.6 * fs)) / fs              # 6 nominal revolutions, 6.09 real ones
    theta = 2 * np.pi * (rpm0 * t + 0.5 * ramp * t**2) / 60
    x = _signal(theta)
    profile = lambda tt: rpm0 + ramp * tt          # noqa: E731
    avg = synchronous_average(t, x, rpm0, 1024, speed_profile=profile)
    assert avg.revolutions == 6
    np.testing.assert_allclose(order_amplitudes(avg.average, 1, ORDERS), AMPS, rtol=1e-4)
    nominal = synchronous_average(t, x, rpm0, 1024)
    assert order_amplitudes(nominal.average, 1, [61.0])[0] < 0.5 * AMPS[2]   # smeared without it
    res = nonsynchronous_residual(t, x, rpm0, 1024, speed_profile=profile)
    assert res.rms < 1e-10


def test_noise_floor_from_scatter():
    rng = np.random.default_rng(7)
    rpm, spr, revs, sigma = 900.0, 256, 60, 3e-7
    f1 = rpm / 60
    t = np.arange(spr * revs) / (spr * f1)
    clean = _signal(2 * np.pi * f1 * t)
    x = clean + sigma * rng.standard_normal(t.size)
    avg = synchronous_average(t, x, rpm, spr)
    assert avg.scatter_rms == pytest.approx(sigma, rel=0.1)
    assert avg.noise_floor_rms == pytest.approx(sigma / math.sqrt(revs), rel=0.1)
    assert np.sqrt(np.mean((avg.average - clean[:spr]) ** 2)) == pytest.approx(avg.noise_floor_rms, rel=0.15)
    orders, amp = order_spectrum_of(MeasurementPoint("", rpm, 0.0, t, x))
    noise_bins = np.ones(amp.size, bool)
    noise_bins[[0, *(ORDERS * revs).astype(int)]] = False
    noise_bins[-1] = False
    assert np.sqrt(np.mean(amp[noise_bins] ** 2)) == pytest.approx(avg.order_noise_floor, rel=0.1)
    res = nonsynchronous_residual(t, x, rpm, spr)
    assert res.rms == pytest.approx(sigma, rel=0.1)
    assert res.rms == pytest.approx(avg.scatter_rms * math.sqrt((revs - 1) / revs), rel=1e-9)
    assert res.residual.size == t.size


def test_nonsynchronous_content():
    """A component at a non-integer order is left in the residual, not in the average."""
    rpm, spr, revs, a = 600.0, 256, 40, 1e-6
    f1 = rpm / 60
    t = np.arange(spr * revs) / (spr * f1)
    th = 2 * np.pi * f1 * t
    x = _signal(th) + a * np.sin(7.37 * th)
    res = nonsynchronous_residual(t, x, rpm, spr)
    assert res.rms == pytest.approx(a / math.sqrt(2), rel=0.05)
    avg = synchronous_average(t, x, rpm, spr)
    np.testing.assert_allclose(avg.average, _signal(avg.angle_rad), atol=0.05 * a)


def test_order_tracking_bad_input():
    t = np.arange(100) / 1000.0
    with pytest.raises(ValueError, match=r"revolution"):
        resample_to_angle(t, np.zeros(100), 60.0, 64)         # 0.1 s of a 1 s revolution
    with pytest.raises(ValueError, match=r"rpm"):
        synchronous_average(t, np.zeros(100), -60.0, 64)
    with pytest.raises(ValueError, match=r"samples_per_rev"):
        synchronous_average(t, np.zeros(100), 600.0, 1.5)
    with pytest.raises(ValueError, match=r"sample 3: signal is nan"):
        synchronous_average(t, np.r_[0, 0, 0, np.nan, np.zeros(96)], 600.0, 64)
    one = synchronous_average(t, np.ones(100), 600.0, 64)
    assert one.revolutions == 1 and math.isnan(one.scatter_rms)


def test_a_repeated_operating_point_is_read_with_a_warning(tmp_path):
    a, b = make_point(600.0), make_point(600.0)
    s = read_measurement(write_measurement(tmp_path / "rep", [a, b]))
    assert len(s.points) == 2
    assert any("the same operating point as p000.csv (600 rpm" in w for w in s.warnings), s.warnings


# --------------------------------------------------------------------------------------------
# what real rigs write: rounded time stamps, records that start anywhere, quantised values
# --------------------------------------------------------------------------------------------

from gearcore.data.records import printed_resolution, uniform_time  # noqa: E402


def _write_angles(folder: Path, t_text: list[str], pinion: np.ndarray, gear: np.ndarray, cpr: str = "[16777216, 16777216]",
                  reference: str = "index") -> Path:
    folder.mkdir()
    rows = "\n".join(f"{a},{int(b)},{int(c)}" for a, b, c in zip(t_text, pinion, gear))
    (folder / "run.csv").write_text("t,pinion,gear\n" + rows + "\n")
    (folder / "measurement.toml").write_text(
        'format = "gearcore-measurement/1"\nmodel = "chen2014"\n\n[signal]\nquantity = "angles"\nunit = "counts"\n'
        f'counts_per_rev = {cpr}\nreference = "{reference}"\n\n[[point]]\nfile = "run.csv"\ntorque = 500.0\n')
    return folder


def _counts(t: np.ndarray, rpm: float, cpr: int = 2 ** 24) -> tuple[np.ndarray, np.ndarray]:
    theta = 2 * np.pi * rpm / 60.0 * t
    return np.floor(theta / (2 * np.pi / cpr)), np.floor(theta / (2 * np.pi / cpr))


def test_angles_at_25k6_with_nine_decimals_are_read_as_uniform(tmp_path):
    """The issue's file: 25.6 kHz time stamps printed with 9 decimals differ from a uniform step by
    up to 1e-9 s (2.56e-5 of a step); that is the file's rounding, not non-uniform sampling."""
    fs, n, t0 = 25600.0, 2 * 1097, 0.0123      # two revolutions at 1400 rpm, starting 12.3 ms in
    t = t0 + np.arange(n) / fs
    text = [f"{v:.9f}" for v in t]
    p, g = _counts(t, 1400.0)
    s = read_measurement(_write_angles(tmp_path / "a", text, p, g))
    pt = s[0]
    assert pt.time_resolution_s == pytest.approx(1e-9)
    # the fitted grid is the true one to far better than the printed 1e-9 s
    assert np.max(np.abs(pt.t - t)) < 2e-10
    assert pt.step_s == pytest.approx(1 / fs, rel=1e-8)
    assert pt.t[0] == pytest.approx(t0, abs=1e-9)             # the record starts where it says
    assert pt.angle_resolution_rad == pytest.approx((2 * np.pi / 2 ** 24,) * 2, rel=1e-12)
    # z1 = z2: the DTE's quantisation is that of two encoders of 2^24 counts
    assert pt.quantisation_noise_rad == pytest.approx(math.hypot(1, 1) * 2 * np.pi / 2 ** 24 / math.sqrt(12), rel=1e-12)


def test_a_jitter_beyond_the_printed_resolution_is_still_refused(tmp_path):
    fs, n = 25600.0, 2 * 1097
    t = np.arange(n) / fs
    text = [f"{v:.9f}" for v in t]
    text[300] = f"{t[300] + 3e-9:.9f}"                     # 3 of the file's 1e-9 s
    p, g = _counts(t, 1400.0)
    with pytest.raises(ValueError, match=r"run\.csv, line 302: time step .*within the rounding of the time stamps "
                                         r"as printed \(resolution 1e-09 s"):
        read_measurement(_write_angles(tmp_path / "a", text, p, g))


def test_a_wandering_clock_is_refused_though_each_step_is_within_rounding():
    n = 5120
    t = np.arange(n) / 25600.0 + np.cumsum(np.random.default_rng(1).uniform(-4e-10, 4e-10, n))
    text = [f"{v:.9f}" for v in t]
    vals = np.array([float(x) for x in text])
    with pytest.raises(ValueError, match="uniform grid fitted to the record"):
        uniform_time(vals, printed_resolution(text, vals), "rec")


def test_dte_set_rounded_and_starting_late(tmp_path):
    """A DTE record starting 4.3 ms after the marker, t with 7 decimals and dte with "%.4e": read,
    its start kept, the printed resolution of each column exposed."""
    folder = tmp_path / "s"
    folder.mkdir()
    rpm, fs = 1000.0, 25600.0
    t = 0.0043 + np.arange(int(1.2 * fs * 60 / rpm)) / fs
    dte = 4.4e-3 + 2e-6 * np.sin(2 * np.pi * rpm / 60 * 61 * t)
    (folder / "p000.csv").write_text("t,dte\n" + "\n".join(f"{a:.7f},{b:.4e}" for a, b in zip(t, dte)) + "\n")
    (folder / "measurement.toml").write_text(MANIFEST.split("[[point]]")[0]
                                             + '[[point]]\nfile = "p000.csv"\nrpm = 1000.0\ntorque = 500.0\n')
    pt = read_measurement(folder)[0]
    assert pt.t[0] == pytest.approx(0.0043, abs=1e-7)
    assert pt.time_resolution_s == pytest.approx(1e-7)
    assert np.max(np.abs(pt.t - t)) < 1e-7
    assert pt.dte_resolution_rad == pytest.approx(1e-7)     # 4.4000e-03: the last digit is 1e-7 rad
    assert pt.quantisation_noise_rad == pytest.approx(1e-7 / math.sqrt(12))


def test_printed_resolution_of_the_common_formats():
    v = np.array([0.0, 3.90625e-05, 0.5, 12.25])
    assert printed_resolution([f"{x:.9f}" for x in v], v) == pytest.approx([1e-9] * 4)
    # "%.10e": relative, 11 significant digits
    assert printed_resolution([f"{x:.10e}" for x in v], v) == pytest.approx([1e-15, 1e-15, 1e-11, 1e-9])
    # "%.9g" drops trailing zeros: "0.05" is as precise as the column's 9 significant digits
    t = np.arange(2000) / 25600.0
    g = printed_resolution([f"{x:.9g}" for x in t], t)
    assert f"{t[1280]:.9g}" == "0.05" and g[1280] == pytest.approx(1e-10)
    # 0.078 with 9 digits; 0.0039 (exact in 6) no finer than the finest last place the column shows
    assert g[-1] == pytest.approx(1e-10) and g[100] == pytest.approx(1e-10)
    # whole counts
    c = np.array([-528.0, 280.0, 16777216.0])
    assert printed_resolution(["-528", "280", "16777216"], c) == pytest.approx([1, 1, 1])


def test_points_made_in_memory_have_no_resolution():
    assert make_point().quantisation_noise_rad is None
