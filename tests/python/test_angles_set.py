"""Angles measurement sets (quantity = "angles"): the DTE derived from two encoders, order tracking
on the measured pinion angle, the ratio check, the record's own start, bad input; and the issue-12
encoder-rig test set."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.data.static_te import harmonics_from_record
from gearcore.data.measurement import (AngleRecord, MeasurementPoint, read_measurement, write_angle_set,
                                      write_measurement)
from gearcore.signal import dte_order_spectrum, gear_orders, order_spectrum_of, pair_revolutions, synchronous_average
from gearcore.synth.angles import encoder_rig_set, rig_model

Z1, Z2 = 15, 30
MODEL = rig_model()          # z 15/30


def angles(rpm=84.0, revs=3.0, fs=10_000.0, t0=0.37, drift=0.0, dte=None, cpr=None, signs=(1, 1),
           gear_scale=1.0, start=(0.3, 1.1)):
    """Closed-form shaft angles: θ1 with a sinusoidal speed drift (one cycle over the record),
    θ2 = (z1/z2)(θ1 − dte(θ1)); in counts (floored) when cpr is given."""
    n = int(round(revs * 60.0 / rpm * fs))
    t = t0 + np.arange(n) / fs
    w0, period = 2 * math.pi * rpm / 60.0, revs * 60.0 / rpm
    a = 2 * math.pi / period
    th1 = start[0] + w0 * ((t - t0) + drift / a * (1.0 - np.cos(a * (t - t0))))
    d = np.zeros_like(th1) if dte is None else dte(th1)
    th2 = start[1] + (Z1 / Z2) * (th1 - d) * gear_scale
    if cpr is None:
        return t, signs[0] * th1, signs[1] * th2, th1, d
    c1 = np.floor(th1 * cpr[0] / (2 * math.pi))
    c2 = np.floor(th2 * cpr[1] / (2 * math.pi))
    return t, signs[0] * c1, signs[1] * c2, th1, d


def write(path, t, p, g, unit="rad", cpr=None, reference="none", torque=20.0, rpm=None):
    return write_angle_set(path, [AngleRecord(t=t, pinion=p, gear=g, torque=torque, rpm=rpm)], model=MODEL,
                           unit=unit, counts_per_rev=cpr, reference=reference)


def test_rad_angles_give_the_dte_exactly(tmp_path):
    dte = lambda th: 2e-4 * np.sin(3 * th + 0.2) + 5e-5 * np.sin(Z1 * th)  # noqa: E731
    t, p, g, th1, d = angles(dte=dte, signs=(1, -1))            # the gear counts the other way
    s = read_measurement(write(tmp_path / "a", t, p, g, rpm=84.0))
    assert (s.quantity, s.unit, s.reference, s.teeth, s.counts_per_rev) == ("angles", "rad", "none", (15, 30), None)
    pt = s[0]
    np.testing.assert_allclose(pt.dte, d - d.mean(), atol=1e-12)
    np.testing.assert_allclose(pt.pinion_angle_rad, th1, atol=1e-12)
    assert pt.t[0] == 0.37                                      # any start, kept as recorded
    assert pt.rpm == pytest.approx(84.0, rel=1e-4) and pt.nominal_rpm == 84.0
    assert s.speeds == {"p000.csv": {"nominal_rpm": 84.0, "measured_rpm": pt.rpm}}
    assert pt.ratio.consistent and s.consistent and pt.gear_angle_rad is None


def test_counts_are_interpolated_and_the_rpm_is_optional(tmp_path):
    dte = lambda th: 3e-3 * np.sin(th * Z1 / Z2 + 0.7)  # noqa: E731  a gear once-per-rev
    t, p, g, th1, d = angles(dte=dte, cpr=(4000, 4000), signs=(-1, 1))
    s = read_measurement(write(tmp_path / "c", t, p, g, unit="counts", cpr=[4000, 4000]))
    pt = s[0]
    assert pt.nominal_rpm is None and pt.rpm == pytest.approx(84.0, rel=3e-4)
    q = 2 * math.pi / 4000
    err = pt.dte - (d - d.mean())
    # θ1 − 2θ2, each within a count of the truth (edge interpolation): far inside 3 counts, rms far less
    assert np.max(np.abs(err - err.mean())) < 3 * q
    assert np.sqrt(np.mean((err - err.mean()) ** 2)) < 0.5 * q
    assert np.all(np.diff(pt.pinion_angle_rad) >= 0)


def test_order_tracking_follows_the_measured_angle_through_a_speed_drift(tmp_path):
    amp = 1e-3
    dte = lambda th: amp * np.sin(Z1 * th + 0.5)  # noqa: E731  the mesh order
    t, p, g, th1, d = angles(dte=dte, drift=0.02, revs=4.0)
    pt = read_measurement(write(tmp_path / "d", t, p, g))[0]
    orders, a = order_spectrum_of(pt)
    assert a[np.argmin(np.abs(orders - Z1))] == pytest.approx(amp, rel=1e-4)
    # at the mean speed instead of the measured angle, the line smears (the angle walks by
    # ±0.02·4 rad, the phase at order 15 by ±1.2 rad: J0(1.2) = 0.67): what the measured angle is for
    nominal = MeasurementPoint(file="", rpm=pt.rpm, torque=20.0, t=pt.t, dte=pt.dte)
    o2, a2 = order_spectrum_of(nominal)
    assert a2[np.argmin(np.abs(o2 - Z1))] < 0.75 * amp
    avg = synchronous_average(pt.t, pt.dte, None, 256, angle_rad=pt.pinion_angle_rad)
    np.testing.assert_allclose(avg.average, amp * np.sin(Z1 * avg.angle_rad + 0.5), atol=2e-6)


def test_gear_orders_are_marked_and_resolved_over_a_pair_period(tmp_path):
    assert pair_revolutions((15, 30)) == 2 and pair_revolutions((15, 31)) == 31
    np.testing.assert_allclose(gear_orders((15, 30), 3.0), [0.5, 1.5, 2.5])
    dte = lambda th: 3e-2 * np.sin(th * Z1 / Z2 + 0.7) + 1e-3 * np.sin(th)  # noqa: E731
    t, p, g, *_ = angles(dte=dte, revs=3.0)
    pt = read_measurement(write(tmp_path / "g", t, p, g))[0]
    sp = dte_order_spectrum(pt, (Z1, Z2), max_order=20)
    assert sp.revolutions == 2                                 # 3 revolutions hold one pair period
    assert sp.at(0.5) == pytest.approx(3e-2, rel=1e-4) and sp.at(1.0) == pytest.approx(1e-3, rel=1e-3)
    assert sp.gear_line[np.argmin(np.abs(sp.orders - 0.5))] and not sp.gear_line[np.argmin(np.abs(sp.orders - 1))]
    assert "gear order 1" in sp.table(3, (Z1, Z2))


def test_index_reference_gives_the_gear_angle_at_the_marker(tmp_path):
    t, p, g, th1, _ = angles(start=(2.0, 0.9))
    pt = read_measurement(write(tmp_path / "i", t, p, g, reference="index"))[0]
    # at the start the pinion stood at 2.0 and the gear at 0.9 + (z1/z2)·2.0: at the pinion's marker
    # (angle 0) the gear stood at 0.9
    assert pt.gear_angle_rad == pytest.approx(0.9, abs=1e-9)


@pytest.mark.parametrize("wrong, scale", [("gear", 1.015), ("pinion", 0.98)])
def test_ratio_check_names_the_encoder_and_the_counts_that_fix_it(tmp_path, wrong, scale):
    mesh = lambda th: 2e-4 * np.sin(Z1 * th)  # noqa: E731  a clear mesh line
    cpr_true = [4000 * scale, 4000] if wrong == "pinion" else [4000, 4000 * scale]
    t, p, g, *_ = angles(dte=mesh, revs=6.0, cpr=cpr_true)
    folder = write(tmp_path / "r", t, p, g, unit="counts", cpr=[4000, 4000])
    ratio = 2.0 * (scale if wrong == "pinion" else 1.0 / scale)
    fix = [round(c) for c in cpr_true]
    with pytest.raises(ValueError, match=rf"p000\.csv: the mean angle ratio pinion/gear is {ratio:.5g}, expected "
                                         rf"z2/z1 = 30/15 = 2 .*the {wrong} encoder's scale is off .*"
                                         rf"counts_per_rev = \[{fix[0]}, {fix[1]}\]"):
        read_measurement(folder)
    s = read_measurement(folder, ratio="report")
    check = s[0].ratio
    assert not s.consistent and check.faulty_encoder == wrong and s.warnings == [check.message]
    assert check.counts_per_rev_fix == pytest.approx(cpr_true, rel=2e-4)
    assert check.mesh_order_pinion == pytest.approx(15 / (scale if wrong == "pinion" else 1.0), rel=1e-3)
    # written with the counts that fix it, the set is consistent
    fixed = write(tmp_path / "f", t, p, g, unit="counts", cpr=fix)
    assert read_measurement(fixed)[0].ratio.consistent


def test_ratio_within_tolerance_passes_and_too_close_to_tell_says_so(tmp_path):
    t, p, g, *_ = angles(gear_scale=1.0015)                    # 0.15 %: within 0.2 %
    assert read_measurement(write(tmp_path / "ok", t, p, g))[0].ratio.consistent
    # 1 % off on 3 revolutions: the candidate mesh orders 15 and 15.15 are 0.45 of a line apart,
    # yet a clean mesh line tells them apart (joint least squares)
    t, p, g, *_ = angles(gear_scale=1.01, dte=lambda th: 2e-4 * np.sin(Z1 * th), cpr=(4000, 4000))
    s = read_measurement(write(tmp_path / "near", t, p, g, unit="counts", cpr=[4000, 4000]), ratio="report")
    assert s[0].ratio.faulty_encoder == "gear"
    # no mesh line at all: the check says it cannot tell, and what either fix would be
    t, p, g, *_ = angles(gear_scale=1.01, cpr=(4000, 4000))
    with pytest.raises(ValueError, match=r"Which encoder is off cannot be told: the mesh line is not above the noise "
                                         r"at pinion order 15 or 15\.15; either pinion angles × 1\.01 or gear "
                                         r"angles × 0\.9901\d* make"):
        read_measurement(write(tmp_path / "none", t, p, g, unit="counts", cpr=[4000, 4000]))


def test_a_dte_record_starting_after_the_marker_keeps_its_phase(tmp_path):
    rpm, amp, phase = 600.0, 1e-5, 0.4
    f1 = rpm / 60.0
    t = 0.0123 + np.arange(1024 * 3) / (1024 * f1)            # starts 0.0123 s after the marker
    dte = amp * np.sin(2 * np.pi * f1 * t + phase)
    s = read_measurement(write_measurement(tmp_path / "s", [MeasurementPoint("", rpm, 0.0, t, dte,
                                                                             gear_angle_rad=1.25)]))
    pt = s[0]
    assert pt.t[0] == 0.0123 and pt.gear_angle_rad == 1.25
    assert pt.pinion_angle()[0] == pytest.approx(2 * np.pi * f1 * 0.0123, rel=1e-12)   # not t − t[0]
    avg = synchronous_average(pt.t, pt.dte, rpm, 512)
    assert avg.average[0] == pytest.approx(amp * math.sin(phase), rel=1e-6)           # phase at the marker
    h = harmonics_from_record(pt.t, pt.dte, rpm, 61, method="lstsq")
    assert h.shaft_phases_rad[0] == pytest.approx(phase, abs=1e-9)


def test_one_point_and_one_revolution_are_enough(tmp_path):
    t, p, g, *_ = angles(revs=1.0)
    s = read_measurement(write(tmp_path / "one", t, p, g))
    assert len(s) == 1 and s[0].revolutions == pytest.approx(1.0, rel=1e-3)
    t, p, g, *_ = angles(revs=0.9)
    with pytest.raises(ValueError, match=r"short/p000\.csv \(measured 84 rpm\): the record lasts .* 0\.9001 of a "
                                         r"pinion revolution"):
        write(tmp_path / "short", t, p, g)
    assert not (tmp_path / "short").exists()                   # nothing half-written


ANGLES_MANIFEST = """format = "gearcore-measurement/1"
model = "model.toml"

[signal]
quantity = "angles"
unit = "counts"
counts_per_rev = [4000, 4000]
reference = "none"

[[point]]
file = "p000.csv"
torque = 20.0
"""


def _raw(tmp_path, manifest=ANGLES_MANIFEST, rows=None):
    folder = tmp_path / "raw"
    folder.mkdir()
    (folder / "model.toml").write_text(MODEL.to_toml())
    if rows is None:
        t, p, g, *_ = angles(cpr=(4000, 4000))
        rows = [f"{float(a)!r},{b:.0f},{c:.0f}" for a, b, c in zip(t, p, g)]
    (folder / "p000.csv").write_text("t,pinion,gear\n" + "\n".join(rows) + "\n")
    (folder / "measurement.toml").write_text(manifest)
    return folder, rows


def test_raw_angles_set_is_good(tmp_path):
    folder, _ = _raw(tmp_path)
    assert read_measurement(folder)[0].rpm == pytest.approx(84.0, rel=1e-3)


BAD_MANIFEST = {
    "unit deg": (('unit = "counts"', 'unit = "deg"'), r"line 6: signal\.unit = 'deg'; expected 'counts' or 'rad'"),
    "no counts_per_rev": (("counts_per_rev = [4000, 4000]\n", ""), r"missing key signal\.counts_per_rev"),
    "one counts_per_rev": (("[4000, 4000]", "[4000]"), r"line 7: signal\.counts_per_rev = \[4000\]; expected two"),
    "counts_per_rev with rad": (('unit = "counts"', 'unit = "rad"'), r"counts_per_rev is used only with"),
    "reference once-per-rev": (('reference = "none"', 'reference = "once-per-rev"'),
                               r"line 8: signal\.reference = 'once-per-rev'; expected 'index' or 'none'"),
    "gear_angle_rad in angles": (("torque = 20.0", "torque = 20.0\ngear_angle_rad = 1.0"),
                                 r"line 13: point 1 \(p000\.csv\): gear_angle_rad is for DTE sets"),
    "negative rpm": (("torque = 20.0", "torque = 20.0\nrpm = -84.0"), r"line 13: point 1 \(p000\.csv\): rpm = -84\.0"),
}


@pytest.mark.parametrize("case", list(BAD_MANIFEST))
def test_bad_angles_manifest(tmp_path, case):
    (old, new), pattern = BAD_MANIFEST[case]
    folder, _ = _raw(tmp_path, ANGLES_MANIFEST.replace(old, new))
    with pytest.raises(ValueError, match=pattern):
        read_measurement(folder)


def test_bad_angle_records_name_file_and_line(tmp_path):
    folder, rows = _raw(tmp_path)
    csv = folder / "p000.csv"
    cases = [
        ("t,pinion\n" + "\n".join(r.rsplit(",", 1)[0] for r in rows), r"p000\.csv, line 1: header 't,pinion'; "
                                                                       r"expected exactly 't,pinion,gear'"),
        ("t,pinion,gear\n" + "\n".join(rows[:9] + [rows[9] + ",1"] + rows[10:]), r"p000\.csv, line 11: extra column"),
        ("t,pinion,gear\n" + "\n".join(rows[:99] + ["0.5,nan,3"] + rows[100:]), r"p000\.csv, line 101: pinion is nan"),
        ("t,pinion,gear\n" + "\n".join(rows[:49] + rows[50:]), r"p000\.csv, line 51: time step .* expected uniform"),
        ("t,pinion,gear\n" + "\n".join(r.rsplit(",", 1)[0] + ",7" for r in rows), r"the gear angle does not move"),
    ]
    t, p, g, *_ = angles(cpr=(4000, 4000))
    p = p.copy()
    p[5000:] -= 40                                              # the pinion jumps back 40 counts
    cases.append(("t,pinion,gear\n" + "\n".join(f"{float(a)!r},{b:.0f},{c:.0f}" for a, b, c in zip(t, p, g)),
                  r"p000\.csv, line \d+: the pinion angle goes back by"))
    for text, pattern in cases:
        csv.write_text(text + "\n")
        with pytest.raises(ValueError, match=pattern):
            read_measurement(folder)


# --------------------------------------------------------------------------------------------
# the issue-12 test set: the encoder rig
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    base = tmp_path_factory.mktemp("rig")
    return encoder_rig_set(base / "as-recorded"), encoder_rig_set(base / "corrected", corrected=True)


def test_rig_set_names_the_scale_problem(rig):
    bad, _ = rig
    with pytest.raises(ValueError, match=r"mean angle ratio pinion/gear is 1\.94, expected z2/z1 = 30/15 = 2 "
                                         r"\(-3\.00%.*mesh line sits at order 15\.46 of the pinion encoder and 30 "
                                         r"of the gear encoder.*the pinion encoder's scale is off by -3\.00%; with "
                                         r"counts_per_rev = \[3880, 4000\] the set is consistent"):
        read_measurement(bad.path)
    s = read_measurement(bad.path, ratio="report")
    check = s[0].ratio
    assert check.faulty_encoder == "pinion" and check.counts_per_rev_fix == pytest.approx((3880, 4000), rel=1e-4)
    # the fix applied on reading: the same as the corrected manifest to the fix's precision
    fixed = read_measurement(bad.path, scale=check.scale_fix)
    assert fixed.consistent and fixed.counts_per_rev == pytest.approx((3880, 4000), rel=1e-4)
    good = read_measurement(rig[1].path)
    assert np.max(np.abs(fixed[0].dte - good[0].dte)) < 2 * math.pi / 4000


def test_rig_set_corrected_shows_the_gear_once_per_rev(rig):
    _, good = rig
    s = read_measurement(good.path)
    pt = s[0]
    assert (len(s), s.reference, s.counts_per_rev) == (1, "none", (3880.0, 4000.0))
    assert pt.rpm == pytest.approx(84.0, rel=1e-3) and pt.revolutions == pytest.approx(3.0, rel=1e-3)
    speed = pt.speed_rpm()
    assert 1.015 < speed.max() / 84.0 < 1.025 and 0.975 < speed.min() / 84.0 < 0.985   # the ±2 % drift, measured
    sp = dte_order_spectrum(pt, s.teeth, max_order=50)
    assert sp.at(0.5) == pytest.approx(0.030, rel=0.10)
    assert sp.at(0.5) == pytest.approx(0.030, rel=0.01)        # in fact within 1 %
    assert sp.gear_line[np.argmin(np.abs(sp.orders - 0.5))]
    # the DTE itself: against the truth, to the encoders' resolution
    err = pt.dte - (good.true_dte_rad - good.true_dte_rad.mean())
    assert np.sqrt(np.mean((err - err.mean()) ** 2)) < 2 * math.pi / 4000


def test_an_angles_point_is_not_written_as_a_dte_point(tmp_path):
    t, p, g, *_ = angles()
    pt = read_measurement(write(tmp_path / "a", t, p, g))[0]
    with pytest.raises(ValueError, match=r"point 0: comes from an angles set .*write_angle_set"):
        write_measurement(tmp_path / "d", [pt])


def test_rig_builder_makes_a_two_speed_set_with_a_nominal_model(tmp_path):
    from gearcore.diagnosis.effects import with_effect
    truth = with_effect(rig_model(), "tooth_fault", {"tooth": 4, "depth": 0.3})
    r = encoder_rig_set(tmp_path / "two", rpm=[84.0, 126.0], model=truth, nominal_model=rig_model(),
                        corrected=True, revolutions=2.0)
    s = read_measurement(r.path)
    assert [round(p.rpm) for p in s] == [84, 126] and s.consistent
    assert s.load_model() == rig_model() and r.model == truth and len(r.records) == 2


@pytest.mark.parametrize("revs", [2.0, 2.6])
def test_a_gear_once_per_rev_does_not_tilt_the_ratio_over_whole_gear_revolutions(tmp_path, revs):
    once = lambda th: 0.03 * np.sin(th * Z1 / Z2 + 0.7) + 2e-4 * np.sin(Z1 * th)  # noqa: E731
    t, p, g, *_ = angles(revs=revs, dte=once, drift=0.02, cpr=(4000, 4000))
    check = read_measurement(write(tmp_path / "a", t, p, g, unit="counts", cpr=[4000, 4000]))[0].ratio
    assert abs(check.deviation) < 2e-5 and check.tolerance == 2e-3
    t, p, g, *_ = angles(revs=revs, dte=once, drift=0.02, cpr=(4000, 4000), gear_scale=1.03)
    s = read_measurement(write(tmp_path / "b", t, p, g, unit="counts", cpr=[4000, 4000]), ratio="report")
    assert s[0].ratio.faulty_encoder == "gear" and s[0].ratio.deviation == pytest.approx(1 / 1.03 - 1, abs=5e-4)
