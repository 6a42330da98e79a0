"""Static TE harmonics (seed eq 24/25), the eq 25 bias, the backlash estimate and ``gearcore te``."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import gearcore
from gearcore.data import static_te as te
from gearcore.data.static_te import (backlash_from_extremes, half_backlash_from_side_to_side, harmonics_from_record,
                                    to_te_table, write_model_with_te)
from gearcore.cli.te import run as te_command

Z = 61
RB1 = Z * 4e-3 * math.cos(math.radians(20.0)) / 2.0
# Table 1 (signed, phases 0), as in the chen2014 preset
H = np.array([-2.9003e-4, -8.4644e-4, 0.2553e-4, 0.1511e-4, 7.9473e-6, 1.9474e-6, 1.5414e-6])
ORDERS = np.array([1, 2, 3, Z, 2 * Z, 3 * Z], dtype=float)
RPM = 6.0          # slow roll
SPR = 2048         # samples per revolution


def slow_roll(revs: float, h=H, phases=np.zeros(6), t0: float = 0.0, spr: int = SPR, rpm: float = RPM):
    f1 = rpm / 60.0
    n = int(round(revs * spr))
    t = t0 + np.arange(n) / (spr * f1)
    th = 2 * np.pi * f1 * t
    x = h[0] + sum(h[i + 1] * np.sin(ORDERS[i] * th + phases[i]) for i in range(6))
    return t, x


def rel_bias(r: te.TEHarmonics) -> np.ndarray:
    """Relative error of |h1|..|h6|."""
    return r.amplitudes / np.abs(H[1:]) - 1.0


# --------------------------------------------------------------------------------------------
# eq 25 and least squares
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["eq25", "lstsq"])
def test_table1_recovered_on_whole_revolutions(method):
    t, x = slow_roll(12)
    r = harmonics_from_record(t, x, RPM, Z, method=method)
    assert r.method == method and r.teeth == Z and r.revolutions == pytest.approx(12.0)
    np.testing.assert_allclose(r.shaft_orders_rad[0], H[0], rtol=1e-10)
    np.testing.assert_allclose(r.amplitudes, np.abs(H[1:]), rtol=1e-9)
    # h1 < 0 with phase 0 is |h1| with phase pi; the signed form gives Table 1 back
    assert abs(abs(r.shaft_phases_rad[0]) - math.pi) < 1e-9
    s = r.signed()
    np.testing.assert_allclose(s.h, H, rtol=1e-9)
    np.testing.assert_allclose(s.phases, 0.0, atol=1e-9)
    np.testing.assert_allclose(r.evaluate(t), x, rtol=0, atol=1e-14)
    assert r.residual_rms_rad < 1e-14
    table = to_te_table(r, signed=True)
    preset = gearcore.load_model()
    for key in ("te.shaft_orders_rad", "te.mesh_orders_rad"):
        np.testing.assert_allclose(table[key], preset[key], rtol=1e-9)


@pytest.mark.parametrize("method", ["eq25", "lstsq"])
def test_phases_referred_to_the_marker(method):
    """Arbitrary phases, record starting 3.3 revolutions after the marker, non-integer length."""
    phases = np.array([0.7, -2.0, 1.1, -0.4, 2.9, -1.7])
    f1 = RPM / 60
    t, x = slow_roll(12.0 if method == "eq25" else 7.37, phases=phases, t0=3.3 / f1)
    r = harmonics_from_record(t, x, RPM, Z, method=method, window="hann")
    d = np.angle(np.exp(1j * (r.phases - (phases + np.pi * (H[1:] < 0)))))
    np.testing.assert_allclose(d, 0.0, atol=1e-6)
    np.testing.assert_allclose(r.amplitudes, np.abs(H[1:]), rtol=1e-6)


def test_lstsq_exact_on_short_and_nonuniform_records():
    t, x = slow_roll(1.3)
    r = harmonics_from_record(t, x, RPM, Z, method="lstsq")
    np.testing.assert_allclose(r.h[1:], np.abs(H[1:]), rtol=1e-8)
    assert r.h[0] == pytest.approx(H[0], rel=1e-9)
    rng = np.random.default_rng(3)
    keep = np.sort(rng.choice(t.size, t.size // 2, replace=False))
    r = harmonics_from_record(t[keep], x[keep], RPM, Z, method="lstsq")   # lstsq needs no uniform step
    np.testing.assert_allclose(r.amplitudes, np.abs(H[1:]), rtol=1e-8)
    with pytest.raises(ValueError, match=r"revolutions; eq 25 sums ±5 lines .*method='lstsq'"):
        harmonics_from_record(t, x, RPM, Z, method="eq25")
    with pytest.raises(ValueError, match=r"record, sample \d+: time step .*expected uniform sampling"):
        harmonics_from_record(t[keep], x[keep], RPM, Z, method="eq25")


def test_eq25_bias_on_non_integer_records():
    """The measured bias of eq 25 (figures quoted in the docstring of harmonics_from_record)."""
    t, x = slow_roll(12.5)
    rect = rel_bias(harmonics_from_record(t, x, RPM, Z, method="eq25"))
    # own leakage outside the band, half a line off: sqrt(sum_{|d|<=4.5} 1/(pi d)^2) - 1 = -2.0 %
    d = np.arange(-4.5, 5.0, 1.0)
    own = math.sqrt(np.sum(1.0 / (np.pi * d) ** 2)) - 1.0
    assert own == pytest.approx(-0.0205, abs=5e-4)
    assert rect[3] == pytest.approx(own, abs=1e-3) and rect[5] == pytest.approx(own, abs=1e-3)   # h4, h6
    assert abs(rect[4]) < 1e-5                         # h5: 122 x 12.5 is a whole line
    assert -0.025 < rect[0] < -0.01                    # h1 -1.8 %
    assert rect[1] == pytest.approx(1.46, abs=0.05)    # h2 +146 %: buried in h1's leakage
    assert rect[2] == pytest.approx(0.58, abs=0.05)    # h3 +58 %
    hann = rel_bias(harmonics_from_record(t, x, RPM, Z, method="eq25", window="hann"))
    assert np.max(np.abs(hann)) < 5e-4                 # within 0.05 %
    lstsq = rel_bias(harmonics_from_record(t, x, RPM, Z, method="lstsq"))
    assert np.max(np.abs(lstsq)) < 1e-9
    t, x = slow_roll(12.25)
    rect = rel_bias(harmonics_from_record(t, x, RPM, Z, method="eq25"))
    assert rect[1] == pytest.approx(1.46, abs=0.05) and rect[2] == pytest.approx(1.17, abs=0.05)
    assert np.all((rect[3:] > 0.02) & (rect[3:] < 0.05))
    hann = rel_bias(harmonics_from_record(t, x, RPM, Z, method="eq25", window="hann"))
    assert np.max(np.abs(hann)) < 5e-4


def test_hann_without_enbw_correction_reads_sqrt_1p5():
    t, x = slow_roll(12)
    fs = SPR * RPM / 60
    raw_power = te.eq25_amplitudes(x, fs, ORDERS * RPM / 60, window="hann") ** 2 * 1.5
    np.testing.assert_allclose(np.sqrt(raw_power), math.sqrt(1.5) * np.abs(H[1:]), rtol=1e-9)


def test_eq25_noise_bias():
    """White noise adds (2*5 + 1) * 4 sigma^2 / N to h^2, for either window; lstsq does not."""
    rng = np.random.default_rng(11)
    revs, sigma = 12, 2e-6
    t, _ = slow_roll(revs)
    n = t.size
    expected = 11 * 4 * sigma**2 / n
    for window in ("rect", "hann"):
        h2 = [harmonics_from_record(t, sigma * rng.standard_normal(n), RPM, Z, window=window).amplitudes ** 2
              for _ in range(10)]
        assert np.mean(h2) == pytest.approx(expected, rel=0.15)
    t, x = slow_roll(revs)
    fits = [harmonics_from_record(t, x + sigma * rng.standard_normal(n), RPM, Z, method="lstsq").signed().h
            for _ in range(10)]
    np.testing.assert_allclose(np.mean(fits, axis=0), H, atol=4 * sigma * math.sqrt(2 / n))


def test_bad_arguments():
    t, x = slow_roll(12)
    with pytest.raises(ValueError, match=r"method 'fft'"):
        harmonics_from_record(t, x, RPM, Z, method="fft")
    with pytest.raises(ValueError, match=r"rpm = -6"):
        harmonics_from_record(t, x, -6.0, Z)
    with pytest.raises(ValueError, match=r"sample rate .* too low for mesh order 3"):
        harmonics_from_record(t, x, RPM, 700)
    with pytest.raises(ValueError, match=r"rec\.csv: the record lasts .*expected at least"):
        harmonics_from_record(t[:1000], x[:1000], RPM, Z, where="rec.csv")
    with pytest.raises(ValueError, match=r"record, sample 7: te is nan"):
        harmonics_from_record(t, np.where(np.arange(t.size) == 7, np.nan, x), RPM, Z)


def test_write_model_with_te(tmp_path):
    phases = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    t, x = slow_roll(12, h=H * 0.5, phases=phases)
    r = harmonics_from_record(t, x, RPM, Z, method="lstsq")
    table = to_te_table(r)
    assert sorted(table) == ["te.mesh_orders_rad", "te.mesh_phases_rad", "te.shaft_orders_rad", "te.shaft_phases_rad"]
    assert [len(table[k]) for k in sorted(table)] == [3, 3, 4, 3]
    out = tmp_path / "with_te.toml"
    m = write_model_with_te("chen2014", r, out)
    back = gearcore.load_model(out)
    assert back == m
    np.testing.assert_allclose(back["te.mesh_orders_rad"], np.abs(H[4:]) * 0.5, rtol=1e-9)
    np.testing.assert_allclose(back["te.mesh_phases_rad"], phases[3:], atol=1e-9)
    assert back["mesh.exponent"] == gearcore.load_model()["mesh.exponent"]   # the rest untouched
    paper = to_te_table(r, zero_phases=True)                  # the paper's phi_i = 0
    assert paper["te.shaft_phases_rad"] == [0.0] * 3 and paper["te.shaft_orders_rad"][1] < 0
    wrong = harmonics_from_record(*slow_roll(12), RPM, 40, method="lstsq")
    with pytest.raises(ValueError, match=r"z1 = 61 .* z1 = 40"):
        write_model_with_te("chen2014", wrong, tmp_path / "no.toml")
    assert not (tmp_path / "no.toml").exists()


# --------------------------------------------------------------------------------------------
# backlash
# --------------------------------------------------------------------------------------------


def rocking_record(half_backlash_m: float, cycles: int = 7, noise: float = 2e-6, seed: int = 0):
    """Gear held (with shaft wobble), pinion rocked flank to flank; encoder angles in rad."""
    rng = np.random.default_rng(seed)
    full_rad = 2 * half_backlash_m / RB1
    fs, period = 2000.0, 1.0
    t = np.arange(int((cycles + 0.3) * period * fs)) / fs
    phase = (t / period + 0.1) % 1.0
    tri = 4 * np.abs(phase - 0.5) - 1                           # -1..1 triangle
    push = np.clip(1.6 * tri, -1.0, 1.0)                        # dwells on each flank
    rel = 0.5 * full_rad * push + 1e-5                          # encoder zero offset
    wobble = 4e-5 * np.sin(2 * np.pi * 0.37 * t) + 1e-5 * np.sin(2 * np.pi * 11 * t)
    gear = 0.2 + wobble
    pinion = 1.3 + gear + rel + noise * rng.standard_normal(t.size)
    return pinion, gear


def test_backlash_from_a_rocking_record():
    b = gearcore.load_model()["mesh.half_backlash_m"]
    pinion, gear = rocking_record(b)
    est = half_backlash_from_side_to_side(pinion, gear, RB1)
    assert est.b_i_rad.size == 13                          # 14 reversals, like the paper's 13 readings
    assert est.half_backlash_m == pytest.approx(b, rel=2e-3)
    assert est.full_backlash_rad == pytest.approx(2 * b / RB1, rel=2e-3)
    assert est.full_backlash_rad == pytest.approx(0.0064, rel=2e-3)   # the paper's mean B_i
    assert np.all(np.sign(np.diff(est.extremes_rad))[1:] == -np.sign(np.diff(est.extremes_rad))[:-1])
    smooth = half_backlash_from_side_to_side(pinion, gear, (RB1, RB1), smooth=9)
    assert abs(smooth.half_backlash_m - b) < abs(est.half_backlash_m - b)   # smoothing removes the noise peak bias
    assert smooth.half_backlash_m == pytest.approx(b, rel=1e-3)


def test_backlash_from_extremes():
    est = backlash_from_extremes([0.0032, -0.0032, 0.0032, -0.0032], RB1)
    np.testing.assert_allclose(est.b_i_rad, 0.0064)
    assert est.half_backlash_m == pytest.approx(0.7337e-3 / 2, rel=1e-3)   # the paper's B
    assert est.full_backlash_m == pytest.approx(2 * est.half_backlash_m)
    with pytest.raises(ValueError, match=r"alternating maxima and minima"):
        backlash_from_extremes([0.0, 1.0, 2.0], RB1)
    with pytest.raises(ValueError, match=r"at least 2"):
        backlash_from_extremes([0.0], RB1)
    with pytest.raises(ValueError, match=r"reversal"):
        half_backlash_from_side_to_side(np.linspace(0, 1, 100), np.zeros(100), RB1)


# --------------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------------


def _write_record(path: Path, t: np.ndarray, x: np.ndarray, header: str = "t,te") -> Path:
    path.write_text(header + "\n" + "\n".join(f"{a!r},{b!r}" for a, b in zip(t.tolist(), x.tolist())) + "\n")
    return path


@pytest.mark.parametrize("method", ["eq25", "lstsq"])
def test_cli_te(tmp_path, capsys, method):
    rec = _write_record(tmp_path / "slow.csv", *slow_roll(12))
    out = tmp_path / "out.toml"
    assert te_command([str(rec), "--rpm", "6", "--teeth", "61", "--method", method, "--write", str(out)]) == 0
    text = capsys.readouterr().out
    assert "slow.csv" in text and method in text and "h6" in text and f"wrote {out}" in text
    assert "8.464400e-04" in text
    m = gearcore.load_model(out)
    np.testing.assert_allclose(m["te.mesh_orders_rad"], H[4:], rtol=1e-8)
    np.testing.assert_allclose(np.abs(m["te.shaft_orders_rad"][1:]), np.abs(H[1:4]), rtol=1e-8)


def test_cli_te_through_main(tmp_path, capsys):
    from gearcore import cli
    rec = _write_record(tmp_path / "slow.csv", *slow_roll(12))
    out = tmp_path / "o.toml"
    assert cli.main(["te", str(rec), "--rpm", "6", "--zero-phases", "--write", str(out)]) == 0
    m = gearcore.load_model(out)
    np.testing.assert_allclose(m["te.shaft_orders_rad"], H[:4], rtol=1e-8)   # signed, phases 0: Table 1
    assert m["te.shaft_phases_rad"] == [0.0, 0.0, 0.0]
    assert "h0" in capsys.readouterr().out


def test_cli_te_bad_input(tmp_path):
    t, x = slow_roll(12)
    x[3] = np.nan
    rec = _write_record(tmp_path / "nan.csv", t, x)
    with pytest.raises(ValueError, match=r"nan\.csv, line 5: te is nan; expected a finite number"):
        te_command([str(rec), "--rpm", "6"])
    rec = _write_record(tmp_path / "hdr.csv", *slow_roll(12), header="t,x")
    with pytest.raises(ValueError, match=r"hdr\.csv, line 1: header 't,x'; expected exactly 't,te' or 't,dte'"):
        te_command(["te", str(rec), "--rpm", "6"])
    with pytest.raises(ValueError, match=r"missing\.csv: file not found"):
        te_command([str(tmp_path / "missing.csv"), "--rpm", "6"])
    with pytest.raises(ValueError, match=r"--rpm"):
        te_command([str(rec), "--rpm", "-6"])
    with pytest.raises(ValueError, match=r"--teeth 60 differs from the model's z1 = 61"):
        te_command([str(rec), "--rpm", "6", "--teeth", "60", "--write", str(tmp_path / "x.toml")])
    rec = _write_record(tmp_path / "short.csv", *slow_roll(12))
    with pytest.raises(ValueError, match=r"short\.csv: the record lasts 120 s .*at 0\.4 rpm one revolution takes 150 s"):
        te_command([str(rec), "--rpm", "0.4"])   # 12 revolutions at 6 rpm, 0.8 at 0.4 rpm


def test_cli_te_reads_a_sets_dte_file_and_short_records_fall_back_to_lstsq(tmp_path, capsys):
    phases = np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    t, x = slow_roll(3.2, phases=phases, t0=0.0123)            # 3.2 revolutions, starting after the marker
    rec = _write_record(tmp_path / "p000.csv", t, x, header="t,dte")
    assert te_command([str(rec), "--rpm", "6"]) == 0
    out = capsys.readouterr().out
    assert "lstsq" in out and "note: 3.2 revolutions: eq 25 needs more than 5" in out
    r = harmonics_from_record(t, x, RPM, Z)                     # the library's default: the same choice
    assert r.method == "lstsq" and "least squares instead" in r.note
    np.testing.assert_allclose(r.h, np.abs(H) * np.where(np.arange(7) == 0, np.sign(H), 1), rtol=1e-8, atol=1e-15)
    wrapped = np.angle(np.exp(1j * (r.phases - phases - np.pi * (H[1:] < 0))))
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-8)  # phases at the marker: the start time counts
    assert harmonics_from_record(*slow_roll(12.5), RPM, Z).note.startswith("12.5 revolutions: eq 25 needs whole")
    assert harmonics_from_record(*slow_roll(12), RPM, Z).method == "eq25"


MODEL_WITH_COMMENTS = """# my rig's pair: measured 2026-12-01
name = "rig"

[gear]
teeth = [61, 61]   # pinion, gear
module_mm = 4.0

[te]   # to be measured
shaft_orders_rad = [0.0, 0.0, 0.0, 0.0]   # replaced by gearcore te
"""


def test_cli_te_write_keeps_the_model_files_comments(tmp_path, capsys):
    base = gearcore.load_model().to_toml()
    model_file = tmp_path / "rig.toml"
    # a complete model whose [gear] and [te] sections carry the user's comments
    text = base.replace('[gear]\n', '# my rig\'s pair: measured 2026-12-01\n[gear]   # pinion, gear\n', 1)
    text = text.replace("[te]\n", "[te]   # to be measured\n", 1)
    model_file.write_text(text)
    rec = _write_record(tmp_path / "slow.csv", *slow_roll(12))
    out = tmp_path / "rig-te.toml"
    assert te_command([str(rec), "--rpm", "6", "--model", str(model_file), "--set", "mesh.exponent=1.2",
                       "--write", str(out)]) == 0
    assert "comments kept" in capsys.readouterr().out
    written = out.read_text()
    assert "# my rig's pair: measured 2026-12-01" in written and "[te]   # to be measured" in written
    m = gearcore.load_model(out)
    assert m["mesh.exponent"] == 1.2                            # the --set override is written too
    np.testing.assert_allclose(m["te.mesh_orders_rad"], H[4:], rtol=1e-8)
    # in place: the model file itself
    assert te_command([str(rec), "--rpm", "6", "--model", str(model_file), "--write", str(model_file)]) == 0
    assert "# my rig's pair" in model_file.read_text()
    np.testing.assert_allclose(gearcore.load_model(model_file)["te.mesh_orders_rad"], H[4:], rtol=1e-8)
    # the preset's own comments are kept as well
    assert te_command([str(rec), "--rpm", "6", "--write", str(tmp_path / "p.toml")]) == 0
    assert "# static transmission error on the pinion (Table 1)" in (tmp_path / "p.toml").read_text()
