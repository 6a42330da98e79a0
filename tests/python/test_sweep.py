"""Sweeps (gearcore.sweep): a sweep point is the same simulate() call, parallel = serial = any executor,
continuation up/down and coexisting solutions, bad input, NetCDF/CSV output, failed points kept apart.

CPU budget: every sweep here is a handful of points at 1 revolution, rtol 1e-7, 1500-3000 rpm.
"""
from __future__ import annotations

import math
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import gearcore
from gearcore import simulate
from gearcore.sweep import STATUS_FAILED, STATUS_OK, default_orders, sweep, to_csv, to_netcdf

RTOL = 1e-7
RPM = [1500.0, 2000.0, 2500.0, 3000.0]
TORQUE = [500.0, 5000.0]
DATA_VARS = ("df", "max_dmf", "smf", "dte_ppv", "dte_rms", "order_amplitude", "spectrum", "separations",
             "back_impacts", "contact_class", "periodic", "status", "error")


def _sweep(model, **kw):
    kw.setdefault("rtol", RTOL)
    kw.setdefault("progress", False)
    return sweep(model, RPM, TORQUE, **kw)


@pytest.fixture(scope="module")
def serial(preset):
    return _sweep(preset, workers=1)


def _assert_same_data(a: xr.Dataset, b: xr.Dataset, what: str) -> None:
    for v in DATA_VARS:
        xa, xb = a[v].values, b[v].values
        same = np.array_equal(xa, xb, equal_nan=xa.dtype.kind == "f")
        assert same, f"{what}: data variable {v!r} differs: {xa!r} vs {xb!r}"
    xr.testing.assert_identical(a[list(DATA_VARS)], b[list(DATA_VARS)])


# ------------------------------------------------------------------------------------------------
# a point of a sweep is the simulate() call
# ------------------------------------------------------------------------------------------------


def test_sweep_point_is_bit_identical_to_simulate(preset, serial):
    assert serial["df"].dims == ("torque", "rpm") and serial["df"].shape == (2, 4)
    assert (serial["status"] == STATUS_OK).all()
    orders = default_orders(preset)
    assert orders == [1.0, 2.0, 3.0, 61.0, 122.0, 183.0]
    r = simulate(preset, 2500.0, 5000.0, rtol=RTOL)
    p = serial.sel(rpm=2500.0, torque=5000.0)
    assert float(p["df"]) == r.df  # bit-identical
    assert float(p["max_dmf"]) == r.max_dmf and float(p["smf"]) == r.smf
    assert float(p["dte_ppv"]) == r.dte_ppv and float(p["dte_rms"]) == r.dte_rms
    np.testing.assert_array_equal(p["order_amplitude"].values, r.order_amplitudes(orders))
    np.testing.assert_array_equal(p["spectrum"].values, r.order_amplitudes(np.arange(3 * 61 + 11)))
    assert int(p["separations"]) == r.separations and int(p["back_impacts"]) == r.back_impacts
    assert ("no_loss", "drive_separation", "double_sided")[int(p["contact_class"])] == r.contact_class
    # speed ratio and regions on the rpm axis (N = z1 rpm / 60 / fn)
    N = 61 * np.asarray(RPM) / 60.0 / preset.geometry["natural_frequency_hz"]
    np.testing.assert_allclose(serial["speed_ratio"].values, N, rtol=1e-14)
    # N = 0.617, 0.822, 1.028, 1.233: sub-critical, sub-critical, resonance, transitional
    assert serial["speed_region"].values.tolist() == [0, 0, 1, 2]


def test_sweep_point_with_override_is_simulate_of_overridden_model(preset):
    ds = sweep(preset, [2000.0], [500.0], {"mesh.exponent": [1.0, 1.5]}, rtol=RTOL, workers=2, progress=False)
    assert ds["df"].dims == ("torque", "mesh.exponent", "rpm")
    for n in (1.0, 1.5):
        r = simulate(preset.with_overrides({"mesh.exponent": n}), 2000.0, 500.0, rtol=RTOL)
        assert float(ds["df"].sel(torque=500.0, rpm=2000.0, **{"mesh.exponent": n})) == r.df, f"n = {n}"
        np.testing.assert_array_equal(
            ds["order_amplitude"].sel(torque=500.0, rpm=2000.0, **{"mesh.exponent": n}).values,
            r.order_amplitudes(default_orders(preset)))


# ------------------------------------------------------------------------------------------------
# parallel, serial and executors give the same dataset
# ------------------------------------------------------------------------------------------------


def test_parallel_equals_serial(preset, serial):
    par = _sweep(preset, workers=2)
    _assert_same_data(par, serial, "workers=2 vs workers=1")


def test_thread_pool_executor_equals_serial(preset, serial):
    with ThreadPoolExecutor(max_workers=2) as pool:
        ds = _sweep(preset, executor=pool)
        # the sweep must not shut down an executor it was given
        assert pool.submit(lambda: 41 + 1).result() == 42
    _assert_same_data(ds, serial, "ThreadPoolExecutor vs workers=1")


def test_model_pickles_as_toml_text(preset):
    m = preset.with_overrides({"mesh.exponent": 1.0, "effects.runout.order": 2, "effects.runout.amplitude_rad": 1e-6})
    back = pickle.loads(pickle.dumps(m))
    assert back == m and back.entries == m.entries and back.to_toml() == m.to_toml()
    assert back["effects.runout.order"] == 2 and back["mesh.exponent"] == 1.0


def test_dask_executor_equals_serial(preset, serial):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as client:
        ds = _sweep(preset, executor=client.get_executor())
    _assert_same_data(ds, serial, "dask.distributed executor vs workers=1")


# ------------------------------------------------------------------------------------------------
# continuation: up and down sweeps, coexisting solutions
# ------------------------------------------------------------------------------------------------

# Found by exploratory up/down sweeps (not run here): n = 1.0, 500 N m, damping ratio 0.03 (the preset's
# 0.07 damps every jump away: at 0.07, 1050-1300 and 1900-3000 rpm up and down agree to < 3e-6).
# Below the primary resonance (2433 rpm) the softening backlash resonance bends to low speed: sweeping
# down the response stays on the large-amplitude branch with drive-flank separations (DF 3.54 at
# 2000 rpm) while sweeping up stays on the small one without contact loss (DF 1.85).
HYST_OVERRIDES = {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03}
HYST_RPM = np.arange(2000.0, 2601.0, 60.0)  # 11 speeds


@pytest.fixture(scope="module")
def up_down(preset):
    m = preset.with_overrides(HYST_OVERRIDES)
    up = sweep(m, HYST_RPM, 500.0, mode="up", rtol=RTOL, progress=False)
    down = sweep(m, HYST_RPM, 500.0, mode="down", rtol=RTOL, progress=False)
    return up, down


def test_up_and_down_sweeps_jump_apart_near_resonance(up_down):
    up, down = up_down
    assert up.attrs["mode"] == "up" and down.attrs["mode"] == "down"
    assert (up["status"] == STATUS_OK).all() and (down["status"] == STATUS_OK).all()
    df_up = float(up["df"].sel(rpm=2000.0, torque=500.0))
    df_dn = float(down["df"].sel(rpm=2000.0, torque=500.0))
    assert df_dn - df_up > 1.0, f"at 2000 rpm: DF up {df_up:.4f}, down {df_dn:.4f}; expected two branches"
    # the large branch loses contact, the small one does not
    assert int(up["contact_class"].sel(rpm=2000.0, torque=500.0)) == 0
    assert int(down["contact_class"].sel(rpm=2000.0, torque=500.0)) == 1


def test_up_and_down_sweeps_agree_away_from_the_jump(up_down):
    up, down = up_down
    for rpm in (2540.0, 2600.0):  # the branches merge above 2360 rpm
        a = float(up["df"].sel(rpm=rpm, torque=500.0))
        b = float(down["df"].sel(rpm=rpm, torque=500.0))
        assert abs(a - b) < 1e-6 * b, f"at {rpm:g} rpm: DF up {a!r}, down {b!r}"


def test_continuation_starts_the_chain_from_equilibrium(preset):
    """The first point of an up sweep starts from static equilibrium like an independent point."""
    m = preset.with_overrides(HYST_OVERRIDES)
    up = sweep(m, [2000.0, 2100.0], 500.0, mode="up", rtol=RTOL, progress=False)
    r = simulate(m, 2000.0, 500.0, rtol=RTOL)
    assert float(up["df"].sel(rpm=2000.0, torque=500.0)) == r.df


# ------------------------------------------------------------------------------------------------
# bad input
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, match", [
    (dict(mode="sideways"), r"mode.*sideways"),
    (dict(rpm=[1000.0, -100.0]), r"rpm.*-100"),
    (dict(rpm=[0.0]), r"rpm"),
    (dict(rpm=[]), r"rpm"),
    (dict(rpm=[1000.0, 1000.0]), r"rpm"),
    (dict(rpm=[float("nan")]), r"rpm"),
    (dict(torque=-5.0), r"torque.*-5"),
    (dict(overrides_grid={"mesh.exponent": []}), r"overrides_grid\['mesh\.exponent'\]"),
    (dict(overrides_grid={"mesh.nonsense": [1.0]}), r"mesh\.nonsense"),
    (dict(workers=0), r"workers"),
    (dict(max_stepz=10), r"max_stepz"),
])
def test_bad_input_is_a_value_error_naming_it(preset, kwargs, match):
    args = dict(rpm=[1000.0], torque=500.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        sweep(preset, progress=False, **args)


def test_bad_model_argument(preset):
    with pytest.raises(ValueError, match="model"):
        sweep("chen2014", [1000.0], 500.0)


def test_out_of_range_override_value_anywhere_in_the_grid_is_an_error(preset):
    """docs/model.md §13: out-of-range values are errors that name the key. sweep() checks only the first
    value of each overrides_grid list, so a bad later value becomes failed points instead."""
    try:
        ds = sweep(preset, [3000.0], 5000.0, {"mesh.exponent": [1.5, -1.0]}, rtol=RTOL, progress=False)
    except ValueError as e:
        assert "mesh.exponent" in str(e)
        return
    status = ds["status"].values.ravel().tolist()
    err = [e for e in ds["error"].values.ravel() if e]
    pytest.fail("sweep() accepted overrides_grid {'mesh.exponent': [1.5, -1.0]} without ValueError: "
                f"status per point {status}, error {err}; only the first value of each list is validated "
                "up front (gearcore/sweep.py, sweep(): model.with_overrides({k: v[0]}))")


# ------------------------------------------------------------------------------------------------
# output files
# ------------------------------------------------------------------------------------------------


def test_netcdf_round_trip(serial, tmp_path):
    path = tmp_path / "sweep.nc"
    to_netcdf(serial, path)
    assert path.is_file() and path.stat().st_size > 1000
    assert not [p.name for p in tmp_path.iterdir() if p.name != "sweep.nc"], "temporary files left behind"
    with xr.open_dataset(path) as back:
        back = back.load()
    xr.testing.assert_equal(back, serial)
    for v in ("df", "order_amplitude", "spectrum"):
        np.testing.assert_array_equal(back[v].values, serial[v].values)
    assert back.attrs["model"] == serial.attrs["model"]
    assert gearcore.model.model_from_toml_text(back.attrs["model"]) == gearcore.load_model("chen2014")
    assert list(back["order_label"].values) == ["shaft 1", "shaft 2", "shaft 3", "mesh 1", "mesh 2", "mesh 3"]


def test_csv_has_one_row_per_point(serial, tmp_path):
    path = tmp_path / "sweep.csv"
    to_csv(serial, path)
    df = pd.read_csv(path)
    assert len(df) == serial["status"].size == 8
    assert {"torque", "rpm", "df", "status", "contact_class", "amp_shaft1_rad", "amp_mesh1_rad",
            "amp_mesh3_rad"} <= set(df.columns)
    for _, row in df.iterrows():
        p = serial.sel(torque=row["torque"], rpm=row["rpm"])
        assert row["df"] == float(p["df"])  # repr-exact
        assert row["amp_mesh1_rad"] == float(p["order_amplitude"].sel(order=61.0))
        assert row["amp_shaft1_rad"] == float(p["order_amplitude"].sel(order=1.0))


# ------------------------------------------------------------------------------------------------
# a failed point does not sink the sweep
# ------------------------------------------------------------------------------------------------


def test_solver_failure_at_one_point_keeps_the_others(preset, capsys):
    lo, hi = 300.0, [2000.0, 3000.0]
    ref = {r: simulate(preset, r, 5000.0, rtol=RTOL) for r in [lo, *hi]}
    steps = {r: x.stats["steps"] for r, x in ref.items()}
    assert steps[lo] > 2 * max(steps[r] for r in hi), steps  # low speeds need many more steps
    max_steps = int(math.sqrt(steps[lo] * max(steps[r] for r in hi)))
    ds = sweep(preset, [lo, *hi], 5000.0, rtol=RTOL, max_steps=max_steps, workers=2, progress=None)
    assert "1 of 3 points failed" in capsys.readouterr().err
    bad = ds.sel(rpm=lo, torque=5000.0)
    assert int(bad["status"]) == STATUS_FAILED
    assert "SolverError" in str(bad["error"].values) and "max_steps" in str(bad["error"].values)
    assert np.isnan(float(bad["df"])) and np.isnan(bad["order_amplitude"].values).all()
    assert int(bad["contact_class"]) == -1
    for r in hi:
        ok = ds.sel(rpm=r, torque=5000.0)
        assert int(ok["status"]) == STATUS_OK and str(ok["error"].values) == ""
        assert float(ok["df"]) == ref[r].df, f"{r:g} rpm"
    # a continuation chain restarts from equilibrium after the failure: the next point equals the
    # independent one
    up = sweep(preset, [lo, hi[0]], 5000.0, mode="up", rtol=RTOL, max_steps=max_steps, progress=False)
    assert up["status"].values.ravel().tolist() == [STATUS_FAILED, STATUS_OK]
    assert float(up["df"].sel(rpm=hi[0], torque=5000.0)) == ref[hi[0]].df
