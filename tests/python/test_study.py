"""The seed's study: analysis (eq 35, eqs 29-32, harmonic ratios), order spectra, the comparison with
the paper on hand-made data, and the ``gearcore reproduce`` / ``gearcore sweep`` commands."""
from __future__ import annotations

import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import gearcore
from gearcore import analysis, cli, study
from gearcore.cli._args import parse_range
from gearcore.signal import order_amplitudes, order_phases, order_spectrum

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _is_png(path: Path, min_bytes: int = 5000) -> bool:
    data = path.read_bytes()
    return data[:8] == PNG_SIGNATURE and len(data) > min_bytes


# ------------------------------------------------------------------------------------------------
# analysis: speed ratio and regions (eq 35)
# ------------------------------------------------------------------------------------------------


def _fn_hz_by_hand() -> float:
    return math.sqrt(9.9455e8 / 4.1167) / (2 * math.pi)


def test_natural_frequency_and_speed_ratio(preset):
    fn = _fn_hz_by_hand()
    assert fn == pytest.approx(2473.8, abs=0.05)
    assert preset.geometry["natural_frequency_hz"] == pytest.approx(fn, rel=1e-12)
    rpm = np.array([600.0, 2000.0, 2433.0, 3000.0])
    np.testing.assert_allclose(analysis.speed_ratio(preset, rpm), 61 * rpm / 60 / fn, rtol=1e-12)
    assert analysis.speed_ratio(preset, 60.0 * fn / 61.0) == pytest.approx(1.0, rel=1e-12)


def test_region_bounds_rpm(preset):
    lo, hi, top = analysis.region_bounds_rpm(preset)
    fn = _fn_hz_by_hand()
    assert lo == pytest.approx(0.85 * fn * 60 / 61, rel=1e-12)
    assert hi == pytest.approx(1.15 * fn * 60 / 61, rel=1e-12)
    assert top == pytest.approx(1.5 * fn * 60 / 61, rel=1e-12)
    assert round(lo, 1) == 2068.2 and round(hi, 1) == 2798.2  # as the paper states
    assert top == pytest.approx(3649.8, abs=0.1)


def test_speed_region_edges_belong_to_the_lower_region():
    N = [0.1, 0.85, 0.8500001, 1.0, 1.15, 1.1500001, 1.5, 1.5000001, 3.0]
    assert analysis.speed_region(N).tolist() == [0, 0, 1, 1, 1, 2, 2, 3, 3]
    assert analysis.REGIONS[analysis.speed_region(0.9)] == "resonance"


# ------------------------------------------------------------------------------------------------
# ISO dynamic factor (eqs 29-32), by hand
# ------------------------------------------------------------------------------------------------


def _kv_by_hand(v, C):
    Bq = 0.25 * (C - 5.0) ** 0.667
    A = 50.0 + 56.0 * (1.0 - Bq)
    kv = (A / (A + np.sqrt(200.0 * np.asarray(v, float)))) ** (-Bq)
    vmax = (A + (14.0 - C)) ** 2 / 200.0
    return kv, vmax


def _class_by_hand(z, m, fpt):
    return -0.5048 * math.log(z) - 1.144 * math.log(m) + 2.852 * math.log(fpt) + 3.32


def test_accuracy_class_of_the_seed_gear():
    acc = analysis.accuracy_class(61, 4.0, 17.9)
    assert acc.C == pytest.approx(_class_by_hand(61, 4.0, 17.9), rel=1e-12)
    assert round(acc.C, 3) == 7.886 and acc.grade == 8 and acc.valid


@pytest.mark.parametrize("z, m, fpt, valid", [
    (20, 2.0, 10.0, True),
    (5, 4.0, 17.9, False),       # z < 6
    (61, 1.0, 17.9, False),      # m < 1.25
    (61, 60.0, 17.9, False),     # m > 50
    (61, 4.0, 2.0, False),       # C < 6
    (61, 4.0, 200.0, False),     # C > 12
])
def test_accuracy_class_formula_and_validity(z, m, fpt, valid):
    acc = analysis.accuracy_class(z, m, fpt)
    C = _class_by_hand(z, m, fpt)
    assert acc.C == pytest.approx(C, rel=1e-12)
    assert acc.grade == round(C)
    assert acc.valid is valid


@pytest.mark.parametrize("C", [6.0, 8.0, 12.0])
def test_iso_kv_against_eqs_29_30(C):
    v = np.array([0.0, 1.0, 5.0, 10.0, 20.0, 40.0, 80.0])
    kv, valid, vmax = analysis.iso_kv(v, C)
    want, want_vmax = _kv_by_hand(v, C)
    np.testing.assert_allclose(kv, want, rtol=1e-12)
    assert kv[0] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(kv) > 0)  # Kv grows with speed
    assert vmax == pytest.approx(want_vmax, rel=1e-12)
    np.testing.assert_array_equal(valid, v <= want_vmax)
    assert valid[0] and not valid[-1]  # v_max is 50.0 / 34.3 / 16.1 m/s for C = 6 / 8 / 12


def test_iso_kv_numbers():
    # C = 8: Bq = 0.25 * 3^0.667 = 0.5202, A = 76.868; Kv(20 m/s) = (76.868 / (76.868 + 63.246))^-0.5202 = 1.3666
    kv, valid, vmax = analysis.iso_kv([20.0], 8.0)
    Bq = 0.25 * 3.0 ** 0.667
    A = 50 + 56 * (1 - Bq)
    assert Bq == pytest.approx(0.52021, abs=1e-5) and A == pytest.approx(76.868, abs=1e-3)
    assert kv[0] == pytest.approx((A / (A + math.sqrt(4000.0))) ** -Bq, rel=1e-12)
    assert kv[0] == pytest.approx(1.3666, abs=1e-4)
    assert vmax == pytest.approx((A + 6.0) ** 2 / 200, rel=1e-12) and valid[0]
    assert vmax == pytest.approx(34.336, abs=1e-3)


def test_pitch_line_velocity(preset):
    # r = m z / 2 = 0.122 m: 3000 rpm -> 38.33 m/s
    assert analysis.pitch_line_velocity(preset, 3000.0) == pytest.approx(2 * math.pi * 50 * 0.122, rel=1e-12)


def test_harmonic_ratio():
    r = analysis.harmonic_ratio([2.0, 6.0, 1.0], [1.0, 2.0, 0.0])
    assert r[0] == 2.0 and r[1] == 3.0 and np.isnan(r[2])


# ------------------------------------------------------------------------------------------------
# order spectra, exact on synthetic signals
# ------------------------------------------------------------------------------------------------


def _synthetic(revs: int, n_per_rev: int, parts, dc: float = 0.0):
    theta = 2 * np.pi * revs * np.arange(revs * n_per_rev) / (revs * n_per_rev)
    x = dc + sum(a * np.sin(k * theta + p) for k, a, p in parts)
    return x


PARTS = [(1.0, 8.5e-4, 0.3), (2.0, 2.6e-5, -1.2), (61.0, 7.9e-6, 2.0), (122.0, 1.9e-6, -2.9), (2.5, 4e-6, 0.7)]


def test_order_amplitudes_and_phases_exact():
    x = _synthetic(2, 1024, PARTS, dc=-2.9e-4)
    orders = [k for k, _, _ in PARTS]
    np.testing.assert_allclose(order_amplitudes(x, 2, orders), [a for _, a, _ in PARTS], rtol=1e-10)
    dphi = order_phases(x, 2, orders) - np.array([p for _, _, p in PARTS])
    np.testing.assert_allclose(np.angle(np.exp(1j * dphi)), 0.0, atol=1e-9)  # equal modulo 2 pi
    assert order_amplitudes(x, 2, [0.0])[0] == pytest.approx(2.9e-4, rel=1e-12)  # order 0 is |mean|
    assert order_amplitudes(x, 2, [3.0, 60.0, 62.0]).max() < 1e-18  # nothing elsewhere
    # the Response method is the same function
    assert gearcore.order_amplitudes is order_amplitudes


def test_order_amplitudes_fft_path_equals_the_projection():
    # orders on DFT bins take one FFT; off-bin orders, or bins past Nyquist, the dense projection
    x = np.random.default_rng(7).normal(size=1952)
    theta = 2.0 * np.pi * 2 * np.arange(x.size) / x.size
    for orders in (np.arange(0.0, 194.0), [0.5, 1.0, 30.5], [0.0, 500.0]):
        k = np.asarray(orders, float)
        proj = np.exp(-1j * np.outer(k, theta)) @ x / x.size
        direct = np.where(k == 0, 1.0, 2.0) * np.abs(proj)
        np.testing.assert_allclose(order_amplitudes(x, 2, orders), direct, rtol=1e-11, atol=1e-13)


def test_order_spectrum_grid_and_amplitudes():
    x = _synthetic(2, 1024, PARTS, dc=1e-5)
    o, a = order_spectrum(x, 2)
    assert o[1] - o[0] == 0.5 and o.size == 2 * 1024 // 2 + 1 and o[-1] == 512.0
    lines = {k: amp for k, amp, _ in PARTS}
    for k, amp in lines.items():
        assert a[int(2 * k)] == pytest.approx(amp, rel=1e-10)
    others = np.delete(a, [0] + [int(2 * k) for k in lines])
    assert others.max() < 1e-17
    assert a[0] == pytest.approx(1e-5, rel=1e-10)
    o2, a2 = order_spectrum(x, 2, max_order=130)
    assert o2[-1] == 130.0 and np.array_equal(a2, a[: o2.size])


def test_order_spectrum_nyquist_bin():
    n = 64
    x = np.cos(np.pi * np.arange(n))  # alternating, at the Nyquist bin: amplitude 1, not 2
    o, a = order_spectrum(x, 1)
    assert o[-1] == 32.0 and a[-1] == pytest.approx(1.0, rel=1e-12)


def test_harmonic_ratios_on_synthetic_records():
    hi = _synthetic(1, 2048, [(1, 8.46e-4, 0.0), (61, 8.0e-5, 0.0), (122, 2.0e-5, 0.5)])
    lo = _synthetic(1, 2048, [(1, 8.46e-4, 0.2), (61, 1.0e-5, 1.0), (122, 4.0e-6, 0.0)])
    orders = [1, 61, 122]
    r = analysis.harmonic_ratio(order_amplitudes(hi, 1, orders), order_amplitudes(lo, 1, orders))
    np.testing.assert_allclose(r, [1.0, 8.0, 5.0], rtol=1e-10)


# ------------------------------------------------------------------------------------------------
# compare_with_paper on a hand-made dataset whose verdicts are known
# ------------------------------------------------------------------------------------------------


def _study_like(model, peaks=(490.0, 790.0, 1110.0), loss_n1=(700.0, 900.0), loss_n15=None, slope=2e-4,
                low_load_mesh_scale=1 / 8.0) -> xr.Dataset:
    """DF curves with a resonance bump at 2400 rpm (n = 1.5) and extra peaks (n = 1.0), contact-loss
    flags in speed windows, order amplitudes with known trends."""
    rpm = np.arange(50.0, 3001.0, 10.0)
    torques = np.array([500.0, 5000.0])
    exps = np.array([1.5, 1.0])
    orders = np.array([1, 2, 3, 61, 122, 183], float)
    labels = np.array(["shaft 1", "shaft 2", "shaft 3", "mesh 1", "mesh 2", "mesh 3"])
    base = 1.5 + slope * rpm + 0.4 * np.exp(-0.5 * ((rpm - 2400.0) / 150.0) ** 2)
    df = np.empty((2, 2, rpm.size))
    cc = np.zeros((2, 2, rpm.size), np.int8)
    amp = np.empty((2, 2, rpm.size, 6))
    mesh = np.linspace(2e-4, 5e-5, rpm.size)[:, None] * np.array([1.0, 0.3, 0.1])
    for ti, t in enumerate(torques):
        df[ti, 0] = base
        df[ti, 1] = 1.2 * base + sum(0.5 * np.exp(-0.5 * ((rpm - p) / 20.0) ** 2) for p in peaks)
        for ei in range(2):
            amp[ti, ei, :, :3] = [8.4644e-4, 2.553e-5, 1.511e-5]
            amp[ti, ei, :, 3:] = mesh * (1.0 if t == 5000.0 else low_load_mesh_scale)
        if loss_n1:
            cc[ti, 1] = (rpm >= loss_n1[0]) & (rpm <= loss_n1[1])
        if loss_n15:
            cc[ti, 0] = (rpm >= loss_n15[0]) & (rpm <= loss_n15[1])
    dims = ("torque", "mesh.exponent", "rpm")
    return xr.Dataset(
        {"df": (dims, df), "contact_class": (dims, cc), "order_amplitude": (dims + ("order",), amp)},
        coords={"torque": torques, "mesh.exponent": exps, "rpm": rpm, "order": orders,
                "order_label": ("order", labels)},
        attrs={"natural_frequency_hz": model.geometry["natural_frequency_hz"]})


def _verdicts(rows) -> dict[str, bool]:
    out: dict[str, bool] = {}
    for r in rows:
        assert isinstance(r, study.Comparison) and r.statement and r.paper and r.gearcore
        out[r.statement] = bool(r.agrees)
    return out


def _row(verdicts: dict[str, bool], *words: str) -> list[bool]:
    found = [v for s, v in verdicts.items() if all(w in s for w in words)]
    assert found, f"no comparison row with {words} in {list(verdicts)}"
    return found


def test_compare_with_paper_all_agree_on_paper_like_data(preset):
    rows = study.compare_with_paper(_study_like(preset), preset)
    v = _verdicts(rows)
    assert len(rows) == 19
    assert _row(v, "Speed-region bounds") == [True]
    assert _row(v, "Accuracy class") == [True]
    assert _row(v, "resonance peaks near 490, 790, 1110") == [True, True]  # both loads
    assert _row(v, "loss of contact exists") == [True]
    assert _row(v, "loss of contact does not occur") == [True]
    assert _row(v, "DF increases with speed") == [True]
    assert _row(v, "maximum DF in the resonance region") == [True, True]
    assert _row(v, "above the ISO class curve") == [True]
    assert _row(v, "Smaller n gives larger DF") == [True]
    assert _row(v, "mesh-order amplitudes decrease obviously") == [True]
    assert _row(v, "linear increase of load") == [True]
    assert _row(v, "contact-loss area") == [True]
    assert all(v.values()), [s for s, ok in v.items() if not ok]
    peaks = [r for r in rows if "resonance peaks" in r.statement][0]
    assert "490 / 790 / 1110" in peaks.gearcore


def test_compare_with_paper_differs_where_the_data_differ(preset):
    ds = _study_like(preset, peaks=(600.0, 900.0, 1300.0), loss_n1=None, loss_n15=(1000.0, 1100.0),
                     slope=-2e-4, low_load_mesh_scale=1.0)
    rows = study.compare_with_paper(ds, preset)
    v = _verdicts(rows)
    assert _row(v, "Speed-region bounds") == [True] and _row(v, "Accuracy class") == [True]  # the model's
    assert _row(v, "resonance peaks near 490, 790, 1110") == [False, False]  # 600/900/1300 are > 6 % off
    assert _row(v, "loss of contact exists") == [False]
    assert _row(v, "loss of contact does not occur") == [False]
    assert _row(v, "DF increases with speed") == [False]
    assert _row(v, "maximum DF in the resonance region") == [False, False]  # max at 50 rpm
    assert _row(v, "mesh-order amplitudes decrease obviously") == [False]  # same amplitudes at both loads
    assert _row(v, "linear increase of load") == [False]
    assert not any("contact-loss area" in s for s in v)  # no contact loss at n = 1: the row is left out
    table = study.comparison_table(rows)
    assert table.splitlines()[0].startswith("| # | what the paper states |")
    assert table.count("**differs**") == sum(not ok for ok in v.values())
    assert len(table.splitlines()) == len(rows) + 2


def test_compare_with_paper_model_rows(preset):
    ds = _study_like(preset)
    stiff = preset.with_overrides({"mesh.stiffness_N_per_m": 1.2e9})  # fn up 10 %: bounds 2271.8 / 3073.7
    rows = {r.statement: r for r in study.compare_with_paper(ds, stiff)}
    bounds = [r for s, r in rows.items() if "Speed-region bounds" in s][0]
    assert not bounds.agrees and "2271.8 / 3073.7" in bounds.gearcore
    coarse = preset.with_overrides({"gear.module_mm": 10.0})  # C = 6.838: class 7
    rows = {r.statement: r for r in study.compare_with_paper(ds, coarse)}
    cls = [r for s, r in rows.items() if "Accuracy class" in s][0]
    assert not cls.agrees and "C = 6.838, class 7" in cls.gearcore


def test_parse_range():
    np.testing.assert_array_equal(parse_range("100:300:3"), [100.0, 200.0, 300.0])
    np.testing.assert_array_equal(parse_range("500,5000"), [500.0, 5000.0])
    for bad in ("1:2", "a,b", "1:2:0", "1:2:x"):
        with pytest.raises(ValueError, match="START:STOP:COUNT"):
            parse_range(bad)


# ------------------------------------------------------------------------------------------------
# gearcore reproduce: every promised file
# ------------------------------------------------------------------------------------------------

REPRODUCE_FIGURES = (
    "fig04_kv_curves.png",
    "fig06_df_n1.5_5000Nm.png", "fig07_df_n1.5_500Nm.png", "fig11_df_n1_5000Nm.png", "fig12_df_n1_500Nm.png",
    "fig08_orders_n1.5_5000Nm.png", "fig09_orders_n1.5_500Nm.png", "fig13_orders_n1_5000Nm.png",
    "fig14_orders_n1_500Nm.png",
    "map_orders_n1.5_5000Nm.png", "map_orders_n1.5_500Nm.png", "map_orders_n1_5000Nm.png", "map_orders_n1_500Nm.png",
    "df_both_n_5000Nm.png", "df_both_n_500Nm.png", "fig10_ratios_n1.5.png", "fig15_ratios_n1.0.png",
    "traces.png", "updown_n1.0_500Nm.png",
)
REPRODUCE_POINTS = 8


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """``gearcore reproduce --points 8`` through the CLI; the continuation sweeps shortened to 5 speeds
    (41 by default, ~15 s of CPU) to keep the suite fast."""
    out = tmp_path_factory.mktemp("reproduce")
    mp = pytest.MonkeyPatch()
    mp.setattr(study, "reproduce", functools.partial(study.reproduce, hysteresis_points=5))
    exc = None
    code = None
    try:
        code = cli.main(["reproduce", "--out", str(out), "--points", str(REPRODUCE_POINTS), "--workers", "2"])
    except Exception as e:  # noqa: BLE001 - reported by test_reproduce_exits_cleanly
        exc = e
    finally:
        mp.undo()
    return out, code, exc


def test_reproduce_exits_cleanly_and_writes_summary(reproduced):
    out, code, exc = reproduced
    if exc is not None:
        pytest.fail(f"gearcore reproduce raised {type(exc).__name__}: {exc} (after writing report.md: "
                    f"summary.json exists = {(out / 'summary.json').exists()}). In gearcore/study.py reproduce(), "
                    "summary['agree'] = sum(r.agrees for r in rows) is a numpy.int64 because some "
                    "Comparison.agrees are numpy.bool_, and json.dumps cannot write it.")
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["points"] == 4 * REPRODUCE_POINTS and summary["failed"] == 0
    assert summary["checks"] >= 10 and 0 <= summary["agree"] <= summary["checks"]
    assert set(REPRODUCE_FIGURES) <= set(summary["files"])


def test_reproduce_figures_are_png(reproduced):
    out, _, _ = reproduced
    missing = [f for f in REPRODUCE_FIGURES if not (out / f).is_file()]
    assert not missing, f"figures not written: {missing}"
    small = [f for f in REPRODUCE_FIGURES if not _is_png(out / f)]
    assert not small, f"not a PNG of more than 5 kB: {small}"
    assert not [p.name for p in out.iterdir() if p.name.startswith(".") or p.suffix in (".tmp", ".part")]


def test_reproduce_study_nc_and_csv(reproduced):
    out, _, _ = reproduced
    with xr.open_dataset(out / "study.nc") as ds:
        ds = ds.load()
    assert ds["df"].dims == ("torque", "mesh.exponent", "rpm")
    assert ds["df"].shape == (2, 2, REPRODUCE_POINTS)
    assert ds["rpm"].values[0] == 50.0 and ds["rpm"].values[-1] == 3000.0
    assert sorted(ds["torque"].values.tolist()) == [500.0, 5000.0]
    assert sorted(ds["mesh.exponent"].values.tolist()) == [1.0, 1.5]
    assert (ds["status"] == 0).all() and np.all(np.isfinite(ds["df"].values)) and np.all(ds["df"].values >= 1.0)
    csv = pd.read_csv(out / "study.csv")
    assert len(csv) == 4 * REPRODUCE_POINTS
    np.testing.assert_array_equal(np.sort(csv["df"].values), np.sort(ds["df"].values.ravel()))


def test_reproduce_report_holds_the_comparison_table(reproduced):
    out, _, _ = reproduced
    text = (out / "report.md").read_text()
    assert "| # | what the paper states" in text
    rows = [ln for ln in text.splitlines() if re.match(r"\| \d+ \|", ln)]
    verdicts = [ln for ln in rows if "| agrees |" in ln or "| **differs** |" in ln]
    assert len(verdicts) >= 10 and len(verdicts) == len(rows)
    assert "| 1 | Speed-region bounds" in text and "2068.2 / 2798.2 rpm | agrees" in text
    assert "C = 7.886, class 8 | agrees" in text
    m = re.search(r"Comparison with the paper \((\d+) of (\d+) agree\)", text)
    assert m and int(m[2]) == len(rows) and int(m[1]) == sum("| agrees |" in ln for ln in rows)
    linked = re.findall(r"\]\(([^)]+\.png)\)", text)
    assert set(REPRODUCE_FIGURES) <= set(linked)
    assert all((out / f).is_file() for f in linked)
    assert "Continuation sweeps" in text


# ------------------------------------------------------------------------------------------------
# gearcore sweep
# ------------------------------------------------------------------------------------------------


def test_sweep_cli_writes_dataset_csv_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["sweep", "chen2014", "--rpm", "2500,3000", "--torque", "500,5000", "--grid",
                     "mesh.exponent=1.0", "--workers", "2", "--rtol", "1e-7", "--fpt", "17.9", "--out", str(out)])
    assert code == 0
    assert "4 points, 0 failed" in capsys.readouterr().out
    with xr.open_dataset(out / "sweep.nc") as ds:
        ds = ds.load()
    assert ds["df"].dims == ("torque", "mesh.exponent", "rpm") and ds["df"].shape == (2, 1, 2)
    assert ds.attrs["rtol"] == 1e-7 and (ds["status"] == 0).all()
    r = gearcore.simulate(gearcore.load_model(overrides={"mesh.exponent": 1.0}), 3000.0, 500.0, rtol=1e-7)
    assert float(ds["df"].sel(torque=500.0, rpm=3000.0, **{"mesh.exponent": 1.0})) == r.df
    assert len(pd.read_csv(out / "sweep.csv")) == 4
    figs = ["df_500Nm.png", "df_5000Nm.png", "orders_n1_500Nm.png", "orders_n1_5000Nm.png",
            "order_map_n1_500Nm.png", "order_map_n1_5000Nm.png", "harmonic_ratios.png"]
    missing = [f for f in figs if not (out / f).is_file()]
    assert not missing, f"figures not written: {missing}; folder has {sorted(p.name for p in out.iterdir())}"
    assert all(_is_png(out / f) for f in figs)


def test_sweep_cli_bad_input_exits_2_with_one_line(tmp_path, capsys):
    code = cli.main(["sweep", "--rpm", "1000:2000", "--torque", "500", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "START:STOP:COUNT" in err
    code = cli.main(["sweep", "--rpm", "1000", "--torque", "500", "--grid", "mesh.nonsense=[1.0]",
                     "--out", str(tmp_path / "y")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "mesh.nonsense" in err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
