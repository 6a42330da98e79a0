"""The encoder toolbox (gearcore.data.encoders): x4 decoding, illegal transitions, the
elapsed-time method and its timer-resolution bound, against closed forms."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from gearcore.data import encoders as enc

CPR = 4000
Q = 2 * math.pi / CPR
GRAY = np.array([0b00, 0b10, 0b11, 0b01])  # (A, B) for count mod 4, A leading B = forward


def trajectory(t, w=8.8, a=0.02, big_w=3.0):
    """θ(t) = w t + a sin(W t): monotone (a W < w), speed varies by ±a W / w = ±0.7 %."""
    return w * t + a * np.sin(big_w * t)


def channels(counts):
    s = GRAY[np.mod(counts, 4)]
    return s >> 1, s & 1


def test_decode_recovers_the_angle_to_one_count():
    fs = 50_000.0
    t = np.arange(int(2.0 * fs)) / fs
    theta = trajectory(t)
    true_counts = np.floor(theta / Q).astype(np.int64)
    a, b = channels(true_counts)
    dec = enc.decode_quadrature(a, b)
    assert dec.illegal_transitions == 0 and dec.lost_counts == 0
    np.testing.assert_array_equal(dec.counts, true_counts - true_counts[0])      # exact, every sample
    offset = true_counts[0] * Q
    stair = enc.counts_to_angle(dec.counts, CPR) + offset
    interp = enc.angle_from_counts(t, dec.counts, CPR).angle_rad + offset
    err_stair, err_interp = stair - theta, interp - theta
    assert np.max(np.abs(err_interp)) <= Q                 # the angle back to ±1 count
    assert -Q < err_stair.min() and err_stair.max() <= 0   # the staircase: floor, within one count
    # the elapsed-time interpolation is far closer than the staircase (bias q/2, rms q/sqrt(12) about it)
    assert np.sqrt(np.mean(err_interp**2)) < 0.1 * np.sqrt(np.mean(err_stair**2))


def test_decode_backward_and_analog_levels():
    counts = -np.arange(40)                       # turning backward, one count per sample
    a, b = channels(counts)
    assert enc.decode_quadrature(a, b).counts[-1] == -39
    rng = np.random.default_rng(3)
    counts = np.arange(0, 60)
    a, b = channels(counts)
    va = 5.0 * a + rng.normal(0, 0.3, a.size)     # analog samples of 0/5 V channels
    vb = 5.0 * b + rng.normal(0, 0.3, b.size)
    np.testing.assert_array_equal(enc.decode_quadrature(va, vb, threshold=2.5).counts, counts)


def test_illegal_transitions_are_counted_as_lost_counts():
    n = 400
    counts = np.arange(n)                         # one count per sample
    drop = np.array([50, 120, 121 + 3, 300, 377])  # a sample lost: both channels change at once
    kept = np.delete(counts, drop)
    a, b = channels(kept)
    dec = enc.decode_quadrature(a, b)
    assert dec.illegal_transitions == drop.size
    assert dec.lost_counts == 2 * drop.size
    assert dec.counts[-1] == (n - 1) - 2 * drop.size
    np.testing.assert_array_equal(dec.illegal_indices, drop - np.arange(drop.size))


def test_bad_channels_are_named():
    with pytest.raises(ValueError, match=r"A, sample 2: value 2\.0; expected logic levels 0 or 1"):
        enc.decode_quadrature([0, 1, 2], [0, 0, 1])
    with pytest.raises(ValueError, match=r"equal length, got 3 and 2"):
        enc.decode_quadrature([0, 1, 1], [0, 0])
    with pytest.raises(ValueError, match=r"B, sample 1: value nan"):
        enc.decode_quadrature([0.0, 1.0], [0.0, math.nan], threshold=0.5)
    with pytest.raises(ValueError, match=r"counts_per_rev = 0"):
        enc.counts_to_angle([1, 2], 0)
    with pytest.raises(ValueError, match=r"edge 2: time .* not after"):
        enc.edges_to_angle([0.0, 0.2, 0.1], [0.05], CPR)


def _edge_times(levels, lo, hi):
    return np.array([brentq(lambda s: trajectory(s) - k * Q, lo, hi, xtol=1e-15) for k in levels])


def test_elapsed_time_method_meets_its_timer_resolution_bound():
    levels = np.arange(1, 1400)                   # edges at angles k q: about 2.2 rad, 0.25 s
    exact = _edge_times(levels, 0.0, 1.0)
    t = np.linspace(exact[0], exact[-1], 3001)
    theta = trajectory(t)
    # exact edge times: only the curvature error remains, |θ''| Δt² / 8 at most (closed form)
    res0 = enc.edges_to_angle(exact, t, CPR, levels=levels)
    curv = 0.02 * 3.0**2 * np.max(np.diff(exact)) ** 2 / 8.0
    assert np.max(np.abs(res0.angle_rad - theta)) <= curv * 1.001
    for resolution in (1e-6, 4e-6):
        ticks = np.floor(exact / resolution)      # a timer latching its counter at each edge
        times = enc.ticks_to_times(ticks, resolution)
        out = enc.edges_to_angle(times, t, CPR, levels=levels, time_error_s=resolution / 2)
        err = np.max(np.abs(out.angle_rad - theta))
        w_max = 8.8 + 0.02 * 3.0
        dt_min = np.min(np.diff(exact))
        assert out.error_bound_rad == pytest.approx(Q * (resolution / 2) / (dt_min - resolution), rel=0.05)
        assert out.error_bound_rad == pytest.approx(w_max * resolution / 2, rel=0.3)
        assert err <= out.error_bound_rad + curv   # the bound holds ...
        assert err >= 0.3 * out.error_bound_rad    # ... and is not loose


def test_edges_from_counts_spread_edges_and_monotone_tracking():
    t = np.arange(6) * 1e-3
    times, levels = enc.edges_from_counts(t, [0, 1, 0, 1, 4, 4])
    np.testing.assert_allclose(times * 1e3, [0.5, 1.5, 2.5, 3 + 1 / 6, 3.5, 3 + 5 / 6], atol=1e-12)
    np.testing.assert_array_equal(levels, [1, 1, 1, 2, 3, 4])   # up to 1, back across 1, up across 1..4
    both = enc.edges_to_angle(times, t, CPR, levels=levels)
    mono = enc.edges_to_angle(times, t, CPR, levels=levels, monotone=True)
    assert mono.edges == 4 and both.edges == 6
    assert np.all(np.diff(mono.angle_rad) >= 0)


# --------------------------------------------------------------------------------------------
# gearcore ingest: raw files to an angles set
# --------------------------------------------------------------------------------------------

from gearcore import cli  # noqa: E402
from gearcore.data.measurement import read_measurement  # noqa: E402
from gearcore.synth.angles import quadrature_levels, rig_model  # noqa: E402

RPM, FS = 84.0, 20_000.0


def _rig_angles(revs=1.2, gear_amp=0.02):
    """Closed-form angles of a z 15/30 pair: θ1 = ωt (+ a slow wobble), θ2 = (θ1 − d)/2 with a gear
    once-per-rev d = gear_amp·sin(θ1/2)."""
    t = 0.25 + np.arange(int(revs * 60 / RPM * FS)) / FS
    th1 = 2 * np.pi * RPM / 60 * (t - 0.25) + 0.01 * np.sin(2.0 * t)
    d = gear_amp * np.sin(0.5 * th1 + 0.3)
    return t, th1, 0.5 * (th1 - d), d


def _ab_file(path, t, th1, th2, cpr=4000, jumps=()):
    c1 = np.floor(th1 * cpr / (2 * np.pi)).astype(np.int64)
    c2 = -np.floor(th2 * cpr / (2 * np.pi)).astype(np.int64)        # the gear's encoder counts down
    for i in jumps:              # the pinion jumps 2 counts within a sample (where it would not have moved:
        while c1[i] != c1[i - 1]:  # 3 counts would look like one back)
            i += 1
        c1[i:] += 2
    cols = [*quadrature_levels(c1), *quadrature_levels(c2)]
    rows = "\n".join(f"{float(t[i])!r},{cols[0][i]},{cols[1][i]},{cols[2][i]},{cols[3][i]}" for i in range(t.size))
    path.write_text("t,pinion_a,pinion_b,gear_a,gear_b\n" + rows + "\n")
    return path


def test_ingest_ab_samples_writes_a_set_that_gives_the_dte(tmp_path, capsys):
    model = tmp_path / "pair.toml"
    rig_model().to_toml(model)
    t, th1, th2, d = _rig_angles()
    ab = _ab_file(tmp_path / "run.csv", t, th1, th2)
    assert cli.main(["ingest", str(tmp_path / "set"), "--ab", str(ab), "--counts-per-rev", "4000", "4000",
                     "--torque", "20", "--model", str(model), "--fs", "10000"]) == 0
    out = capsys.readouterr().out
    assert "pinion 0 illegal transition(s) (0 counts lost)" in out and "ratio check: " in out
    s = read_measurement(tmp_path / "set")
    assert (s.quantity, s.unit, s.counts_per_rev, s.model) == ("angles", "counts", (4000.0, 4000.0), "../pair.toml")
    pt = s[0]
    assert pt.sample_rate_hz == pytest.approx(10_000.0) and pt.rpm == pytest.approx(RPM, rel=1e-3)
    truth = np.interp(pt.t, t, d)
    err = pt.dte - (truth - truth.mean())
    assert np.max(np.abs(err - err.mean())) < 3 * Q   # θ1 − 2θ2 from two encoders, each within a count


def test_ingest_reports_lost_counts_and_bad_files(tmp_path, capsys):
    t, th1, th2, _ = _rig_angles()
    ab = _ab_file(tmp_path / "lossy.csv", t, th1, th2, jumps=(3000, 9000))
    assert cli.main(["ingest", str(tmp_path / "s"), "--ab", str(ab), "--counts-per-rev", "4000", "4000",
                     "--torque", "2", "--set", "gear.teeth=[15,30]"]) == 0
    out = capsys.readouterr().out
    assert "pinion 2 illegal transition(s) (4 counts lost), gear 0 illegal transition(s)" in out
    bad = tmp_path / "bad.csv"
    text = ab.read_text().splitlines()
    text[6] = text[6].split(",", 1)[0] + ",2,0,1,1"
    bad.write_text("\n".join(text) + "\n")
    assert cli.main(["ingest", str(tmp_path / "b"), "--ab", str(bad), "--counts-per-rev", "4000", "4000",
                     "--torque", "2"]) == 2
    assert "bad.csv, line 7: pinion_a = 2.0; expected logic levels 0 or 1" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
    assert cli.main(["ingest", str(tmp_path / "e"), "--edges", str(bad), str(bad), "--counts-per-rev", "4000",
                     "4000", "--torque", "2"]) == 2
    assert "--edges: expected --fs" in capsys.readouterr().err


def test_ingest_edge_timestamps_with_a_timer_resolution(tmp_path):
    from scipy.optimize import brentq
    cpr, res = 4000, 1e-6
    t, th1, th2, d = _rig_angles(revs=1.1, gear_amp=0.0)
    files = []
    for name, th in (("p", th1), ("g", th2)):
        levels = np.arange(int(np.ceil(th[0] * cpr / (2 * np.pi))), int(th[-1] * cpr / (2 * np.pi)))
        f = lambda s, k: np.interp(s, t, th) - k * 2 * np.pi / cpr  # noqa: E731
        times = np.array([brentq(f, t[0], t[-1], args=(k,), xtol=1e-12) for k in levels])
        path = tmp_path / f"{name}.csv"
        path.write_text("tick\n" + "\n".join(str(int(v)) for v in np.floor(times / res)) + "\n")
        files.append(str(path))
    model = tmp_path / "pair.toml"
    rig_model().to_toml(model)
    assert cli.main(["ingest", str(tmp_path / "set"), "--edges", *files, "--counts-per-rev", "4000", "4000",
                     "--torque", "1", "--fs", "5000", "--timer-resolution", "1e-6", "--model", str(model)]) == 0
    pt = read_measurement(tmp_path / "set")[0]
    assert pt.ratio.consistent and pt.rpm == pytest.approx(RPM, rel=1e-3)
    # the edge levels start at 1 (the first edge), so the DTE holds a constant offset only: it is flat
    assert np.ptp(pt.dte) < 4 * (RPM / 60 * 2 * np.pi) * res + 1e-9
    with pytest.raises(ValueError, match=r"p\.csv, line 1: timestamps in timer ticks; expected the timer resolution"):
        from gearcore.data.ingest import read_edge_files
        read_edge_files(files[0], files[1], (4000, 4000), 5000.0)


def test_orders_command_marks_gear_orders(tmp_path, capsys):
    model = tmp_path / "pair.toml"
    rig_model().to_toml(model)
    t, th1, th2, d = _rig_angles(revs=2.1)
    ab = _ab_file(tmp_path / "run.csv", t, th1, th2)
    cli.main(["ingest", str(tmp_path / "set"), "--ab", str(ab), "--counts-per-rev", "4000", "4000", "--torque", "20",
              "--model", str(model), "--fs", "10000"])
    capsys.readouterr()
    assert cli.main(["orders", str(tmp_path / "set"), "--lines", "2"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if "gear order 1" in x)
    assert float(line.split()[0]) == 0.5 and float(line.split()[1]) == pytest.approx(0.02, rel=0.02)


def test_a_fine_encoder_is_taken_count_by_count():
    """2^24 counts a revolution at 1400 rpm: some 15 000 counts each 25.6 kHz sample. The angle is
    the middle of each truncated count (within half a count of the truth), without spreading tens of
    millions of edges over the record."""
    cpr, rpm, fs = 2 ** 24, 1400.0, 25600.0
    t = np.arange(2 * 1097) / fs
    true = 2 * np.pi * rpm / 60 * t + 1e-4 * np.sin(61 * 2 * np.pi * rpm / 60 * t)
    q = 2 * np.pi / cpr
    got = enc.angle_from_counts(t, np.floor(true / q), cpr)
    assert got.error_bound_rad == pytest.approx(q / 2)
    assert np.max(np.abs(got.angle_rad - true)) <= q / 2 * (1 + 1e-9)
    assert got.edges == int(np.floor(true[-1] / q))
