"""The Python face of the core: shapes, units, accuracy invariants, threads, bad input."""
import ast
import math
import pickle
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import gearcore
from gearcore import _core
from gearcore.simulate import make_options


def test_shapes_and_units(preset):
    r = gearcore.simulate(preset, 1500.0, 5000.0, revolutions=2, samples_per_mesh=16)
    z1 = 61
    n = 2 * z1 * 16
    for name in ("t", "x", "dx_dtau", "dte", "dte_m", "dmf", "contact"):
        assert getattr(r, name).shape == (n,), name
    geo = preset.geometry
    rb1, B = geo["base_radius_m"][0], preset["mesh.half_backlash_m"]
    np.testing.assert_allclose(r.dte_m, r.x * B, rtol=1e-15)
    np.testing.assert_allclose(r.dte, r.x * B / rb1, rtol=1e-15)
    fm = z1 * 1500.0 / 60.0
    np.testing.assert_allclose(np.diff(r.t), 1.0 / (fm * 16), rtol=1e-9)
    assert r.t[0] == 0.0
    assert r.smf == pytest.approx(5000.0 / rb1, rel=1e-14)
    assert r.mesh_frequency_hz == pytest.approx(fm)
    # force is compressive on the drive flank, zero out of contact
    assert np.all(r.dmf[r.contact == gearcore.CONTACT_DRIVE] >= 0)
    assert np.all(r.dmf[r.contact == gearcore.CONTACT_NONE] == 0)
    # the sampled force never exceeds the located maximum
    assert np.max(np.abs(r.dmf)) <= r.max_dmf * (1 + 1e-12)
    assert r.df == pytest.approx(r.max_dmf / r.smf, rel=1e-14)
    assert r.dte.flags["C_CONTIGUOUS"] and r.dte.dtype == np.float64


def test_df_independent_of_sample_rate(preset):
    # the located maximum of the continuous force does not depend on the output samples (README: 1e-10)
    dfs = [gearcore.simulate(preset, 600.0, 5000.0, samples_per_mesh=s).df for s in (4, 8, 64, 128)]
    for d in dfs[1:]:
        assert abs(d / dfs[0] - 1) < 1e-10
    # while the sampled maximum at 32 samples per mesh underestimates it (docs/model.md §9)
    r = gearcore.simulate(preset, 600.0, 5000.0, samples_per_mesh=32)
    assert np.max(r.dmf) / r.smf < r.df


def test_df_converged_in_tolerance(preset):
    for rpm, torque in ((600.0, 5000.0), (2500.0, 5000.0)):
        a = gearcore.simulate(preset, rpm, torque).df
        b = gearcore.simulate(preset, rpm, torque, rtol=1e-11, atol=1e-13).df
        assert abs(a / b - 1) < 1e-6, (rpm, a, b)


def test_transient_long_enough(preset):
    """Doubling the transient changes DF by less than 1e-5 relative."""
    for model, rpm, torque in ((preset, 1000.0, 5000.0),
                               (preset.with_overrides({"mesh.exponent": 1.0}), 800.0, 500.0)):
        a = gearcore.simulate(model, rpm, torque)
        b = gearcore.simulate(model, rpm, torque, transient_time_constants=40.0, min_transient_mesh_periods=4)
        assert b.transient_s > 1.9 * a.transient_s
        assert abs(a.df / b.df - 1) < 1e-5
        assert a.periodic


def test_two_threads_run_concurrently(preset):
    """The GIL is released while C++ integrates: the main thread keeps running Python code during
    the whole call. A call that held the GIL would leave no main-thread tick inside its span, and
    the largest gap between ticks would be the whole call."""
    results, spans = {}, {}

    def work(key, rpm):
        t0 = time.perf_counter()
        results[key] = gearcore.simulate(preset, rpm, 5000.0, revolutions=3).df
        spans[key] = (t0, time.perf_counter())

    threads = [threading.Thread(target=work, args=(i, rpm)) for i, rpm in enumerate((700.0, 1300.0))]
    ticks = []
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks.append(time.perf_counter())
        sum(range(200))  # pure-Python work needs the GIL
    for t in threads:
        t.join()
    ticks = np.array(ticks)
    for key, (a, b) in spans.items():
        inside = ticks[(ticks > a) & (ticks < b)]
        assert inside.size > 10, f"thread {key}: {inside.size} main-thread ticks in its {b - a:.3f} s call"
        gaps = np.diff(np.r_[a, inside, b])
        assert gaps.max() < 0.5 * (b - a), f"thread {key}: the main thread stalled {gaps.max():.3f} s of {b - a:.3f} s"
    serial = [gearcore.simulate(preset, rpm, 5000.0, revolutions=3).df for rpm in (700.0, 1300.0)]
    assert [results[0], results[1]] == serial  # bit-identical to serial runs


def test_order_amplitudes_match_fft(preset):
    r = gearcore.simulate(preset, 2000.0, 5000.0, revolutions=2)
    orders, amp = r.order_spectrum()
    for k in (1, 2, 3, 61, 122):
        assert r.order_amplitudes([k])[0] == pytest.approx(amp[np.argmin(abs(orders - k))], rel=1e-9)


def test_preset_file_equals_core_defaults(preset):
    core = dict(_core.Config().entries())
    assert preset.entries == core


def test_to_toml_round_trip(tmp_path, preset):
    m = preset.with_overrides({"mesh.exponent": 1.0, "effects.runout.order": 2,
                               "effects.runout.amplitude_rad": 1e-5})
    path = tmp_path / "m.toml"
    m.to_toml(path)
    back = gearcore.load_model(path)
    assert back == m
    assert back["effects.runout.order"] == 2


def test_derived_equivalent_mass_option(preset):
    m = preset.with_overrides(remove=["mesh.equivalent_mass_kg"])
    assert m.geometry["equivalent_mass_kg"] == pytest.approx(4.1130, abs=5e-5)
    assert "mesh.equivalent_mass_kg" not in m.entries


BAD = [
    ({"mesh.exponnt": 1.0}, "mesh.exponnt"),
    ({"mesh.exponent": "high"}, "mesh.exponent"),
    ({"mesh.exponent": True}, "mesh.exponent"),
    ({"mesh.half_backlash_m": 0.0}, "mesh.half_backlash_m"),
    ({"mesh.half_backlash_m": -1e-4}, "mesh.half_backlash_m"),
    ({"mesh.equivalent_mass_kg": -1.0}, "mesh.equivalent_mass_kg"),
    ({"mesh.stiffness_N_per_m": 0.0}, "mesh.stiffness_N_per_m"),
    ({"gear.inertia_kgm2": [0.1, 0.0]}, "gear.inertia_kgm2"),
    ({"mesh.exponent": 0.0}, "mesh.exponent"),
    ({"mesh.exponent": -1.5}, "mesh.exponent"),
    ({"mesh.damping_ratio": -0.01}, "mesh.damping_ratio"),
    ({"gear.teeth": [5, 61]}, "gear.teeth"),
    ({"gear.teeth": [61.0, 61.0]}, "gear.teeth"),
    ({"gear.addendum_coefficient": 0.1}, "contact ratio"),
    ({"mesh.exponent": float("nan")}, "mesh.exponent"),
    ({"mesh.stiffness_N_per_m": float("inf")}, "mesh.stiffness_N_per_m"),
    ({"mesh.viscous": "sometimes"}, "mesh.viscous"),
    ({"contact.law": "hertz"}, "contact.law"),
    ({"contact.damping_velocity": "fast"}, "contact.damping_velocity"),
    ({"te.combine": "add"}, "te.combine"),
    ({"te.mesh_orders_rad": [1e-6, 2e-6]}, "te.mesh_orders_rad"),
    ({"effects.tooth_fault.tooth": 61, "effects.tooth_fault.depth": 0.1}, "effects.tooth_fault.tooth"),
    ({"effects.runout.order": 1}, "effects.runout.amplitude_rad"),
    ({"effects.torque_ripple.amplitude": 0.1}, "effects.torque_ripple"),
    ({"effects.nonsense.x": 1}, "effects.nonsense.x"),
]


@pytest.mark.parametrize("overrides,names", BAD)
def test_bad_model_input(preset, overrides, names):
    with pytest.raises(ValueError) as e:
        gearcore.load_model("chen2014", overrides)
    assert names in str(e.value)


@pytest.mark.parametrize("rpm,torque,key", [(0.0, 5000.0, "rpm"), (-10.0, 5000.0, "rpm"), (math.nan, 1.0, "rpm"),
                                            (math.inf, 1.0, "rpm"), (1000.0, -1.0, "torque"),
                                            (1000.0, math.nan, "torque"), ("fast", 1.0, "rpm"),
                                            ("1e3", 5000.0, "rpm"), (1000.0, "5000", "torque"), (True, 5000.0, "rpm"),
                                            (1000.0, None, "torque"), (1e308, 5000.0, r"rpm.*\(0, 1e\+06\]"),
                                            (1.000001e6, 5000.0, "rpm"), (1000.0, 1e308, r"torque.*\[0, 1e\+08\]"),
                                            (1000.0, 0.0, "torque.*zero load"), (1000.0, 0, "torque.*zero load"),
                                            (1000.0, np.float64(0.0), "torque.*zero load")])
def test_bad_operating_point(preset, rpm, torque, key):
    with pytest.raises(ValueError, match=key):
        gearcore.simulate(preset, rpm, torque)


@pytest.mark.parametrize("kw,key", [({"revolutions": 0}, "revolutions"), ({"samples_per_mesh": 0}, "samples_per_mesh"),
                                    ({"rtol": -1.0}, "rtol"), ({"method": "rk4"}, "method"),
                                    ({"nonlinear": "picard"}, "nonlinear"), ({"bogus": 1}, "unknown solver option 'bogus'"),
                                    ({"kink_roots": 1}, "kink_roots: expected True or False"),
                                    ({"revolutions": True}, "revolutions: expected an integer"),
                                    ({"max_steps": 10.0}, "max_steps: expected an integer"),
                                    ({"revolutions": 2**40}, "revolutions: expected an integer in"),
                                    ({"rtol": "1e-6"}, "rtol: expected a number"), ({"method": 1}, "method"),
                                    ({"initial_state": "ab"}, "initial_state: expected a sequence"),
                                    ({"initial_state": [0.0, "x"]}, r"initial_state\[1\]: expected a number")])
def test_bad_solver_options(preset, kw, key):
    with pytest.raises(ValueError, match=key):
        gearcore.simulate(preset, 1000.0, 5000.0, **kw)


def test_bad_model_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[gear]\nteeth = [61, 61\n")
    with pytest.raises(ValueError, match="bad.toml"):
        gearcore.load_model(p)
    p.write_text("name = 'x'\n[gear]\nteeth = [61, 61]\n")
    with pytest.raises(ValueError, match="missing key 'gear.module_mm'"):
        gearcore.load_model(p)
    with pytest.raises(ValueError, match="no such file"):
        gearcore.load_model(tmp_path / "absent")
    with pytest.raises(ValueError, match="not found"):
        gearcore.load_model(tmp_path / "absent.toml")


def test_solver_failure_is_an_exception(preset):
    with pytest.raises(gearcore.SolverError, match=r"max_steps|CVode"):
        gearcore.simulate(preset, 1000.0, 5000.0, max_steps=100)


def test_cli_simulate_and_errors(tmp_path, capsys):
    from gearcore.cli import main

    out = tmp_path / "s.json"
    assert main(["simulate", "--set", "mesh.exponent=1.0", "--rpm", "800", "--torque", "500", "--json", str(out)]) == 0
    import json

    d = json.loads(out.read_text())
    assert d["df"] > 1 and d["contact_class"] in ("no_loss", "drive_separation", "double_sided")
    for argv in (["simulate", "--rpm", "0", "--torque", "1"], ["simulate", "--rpm", "1"],
                 ["simulate", "--set", "mesh.exponent", "--rpm", "1", "--torque", "1"],
                 ["simulate", "--model", str(tmp_path / "none.toml"), "--rpm", "1", "--torque", "1"], ["nonsense"]):
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("gearcore: error:") and "Traceback" not in err and err.count("\n") == 1


# --- the field lists defined once (cpp/include/gearcore/simulation_*_fields.hpp) ----------------

def _non_default_options() -> dict:
    """A value different from the default for every option, of the option's type."""
    out = {}
    for f in _core.simulation_option_fields():
        d = f["default"]
        out[f["name"]] = {"bool": lambda: not d, "int": lambda: d + 3, "float": lambda: d * 0.5 + 0.125,
                          "str": lambda: next(c for c in f["choices"] if c != d),
                          "list[float]": lambda: [0.25, -0.5]}[f["type"]]()
    return out


def test_options_round_trip_through_the_one_table():
    fields = _core.simulation_option_fields()
    assert [f["name"] for f in fields] == _core.simulation_option_names()
    assert _core.SimulationOptions().to_dict() == {f["name"]: f["default"] for f in fields}
    values = _non_default_options()
    opts = _core.SimulationOptions(**values)
    assert opts.to_dict() == values
    assert {n: getattr(opts, n) for n in values} == values
    back = _core.SimulationOptions()
    for name, value in values.items():
        setattr(back, name, value)
    assert back == opts
    assert pickle.loads(pickle.dumps(opts)) == opts
    assert make_options(**values).to_dict() == values  # the Python layer adds nothing
    # the enum names come from C++ and nowhere else
    assert {f["name"]: f["choices"] for f in fields if f["type"] == "str"} == {
        "method": ["auto", "adams", "bdf"], "nonlinear": ["fixed_point", "newton"],
        "parameter_sensitivity": ["none", "rpm", "torque"]}


def test_solver_options_list_is_the_core_table():
    from gearcore.simulate import SOLVER_OPTIONS

    assert set(SOLVER_OPTIONS) | {"revolutions", "samples_per_mesh", "rtol", "atol"} == \
        set(_core.simulation_option_names())


def test_attribute_set_is_checked_and_names_the_option():
    opts = _core.SimulationOptions()
    with pytest.raises(ValueError, match="samples_per_mesh: expected an integer"):
        opts.samples_per_mesh = 2.5
    with pytest.raises(ValueError, match='method: expected one of "auto", "adams", "bdf", got "rk4"'):
        opts.method = "rk4"
    assert opts.samples_per_mesh == 32 and opts.method == "auto"
    opts.rtol = np.float64(1e-7)  # numpy scalars are numbers
    opts.revolutions = np.int64(3)
    opts.atol = np.float32(0.5)
    assert (opts.rtol, opts.revolutions, opts.atol) == (1e-7, 3, 0.5)
    with pytest.raises(ValueError, match=r"atol: expected a real number.*\(complex\)"):
        opts.atol = 1j


def test_result_is_one_bound_type_viewed_without_copies(preset):
    r = gearcore.simulate(preset.with_overrides({"mesh.exponent": 1.0}), 800.0, 500.0, samples_per_mesh=8)
    assert isinstance(r.result, _core.SimulationResult)
    names = _core.simulation_result_names()
    for name in names:  # every field of the core's result is an attribute of the Response
        getattr(r, name)
    assert set(names) <= set(dir(r))
    for name in ("t", "x", "dx_dtau", "dte", "dte_m", "dmf", "contact", "final_state"):
        a, b = getattr(r, name), getattr(r.result, name)
        assert not a.flags["OWNDATA"] and np.shares_memory(a, b), name
    ev = r.events
    assert len(ev) > 0 and not ev.flags["OWNDATA"]
    assert ev.entry.dtype == np.bool_ and set(np.unique(ev.flank)) <= {1, 2}
    assert np.all(np.diff(ev.time_s) >= 0) and np.all(np.isfinite(ev.rate_m_per_s))
    # drive-flank exits in the event list are the separations the core counts
    assert int(np.sum((ev.flank == gearcore.CONTACT_DRIVE) & ~ev.entry)) == r.separations
    assert r.contact_class == "drive_separation"
    assert (gearcore.CONTACT_NONE, gearcore.CONTACT_DRIVE, gearcore.CONTACT_BACK) == (0, 1, 2)
    assert set(np.unique(r.contact)) == {gearcore.CONTACT_NONE, gearcore.CONTACT_DRIVE}


def test_response_pickles(preset):
    r = gearcore.simulate(preset.with_overrides({"mesh.exponent": 1.0}), 800.0, 500.0, samples_per_mesh=8)
    back = pickle.loads(pickle.dumps(r))
    assert (back.rpm, back.torque) == (800.0, 500.0)
    for name in _core.simulation_result_names():
        a, b = getattr(r, name), getattr(back, name)
        if name == "events":
            for f in ("time_s", "flank", "entry", "rate_m_per_s"):
                np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        elif isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype, name
        else:
            assert a == b, name


def test_simulate_many_returns_the_bound_results(preset):
    opts = make_options(samples_per_mesh=8)
    out = _core.simulate_many([preset.config] * 2, [900.0, 0.0], [5000.0, 5000.0], opts, 2)
    assert isinstance(out[0], _core.SimulationResult) and out[1].startswith("rpm:")
    assert out[0].df == gearcore.simulate(preset, 900.0, 5000.0, samples_per_mesh=8).df
    with pytest.raises(ValueError, match=r"rpm\[0\]: expected a number"):
        _core.simulate_many([preset.config], ["900"], [5000.0], opts)


# --- version and typed interface --------------------------------------------------------------

def test_version_is_the_pyproject_version():
    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    version = tomllib.loads(pyproject.read_text())["project"]["version"]
    assert _core.__version__ == version
    assert gearcore.__version__ == _core.__version__


def _stub_names(body) -> set[str]:
    out = set()
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            out.add(node.target.id)
        elif isinstance(node, ast.Assign):
            out.update(t.id for t in node.targets)
    return out


def test_stub_covers_every_public_name():
    stub = Path(_core.__file__).with_name("_core.pyi")
    assert stub.is_file() and stub.with_name("py.typed").is_file(), "the wheel ships _core.pyi and py.typed"
    tree = ast.parse(stub.read_text())
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    public = {n for n in _stub_names(tree.body) if not n.startswith("_")} | {"__version__"}
    runtime = {n for n in dir(_core) if not n.startswith("_")} | {"__version__"}
    assert public == runtime
    assert _stub_names(classes["SimulationOptions"].body) - {"__init__"} == \
        set(_core.simulation_option_names()) | {"to_dict", "validate"}
    assert _stub_names(classes["SimulationResult"].body) == set(_core.simulation_result_names())
    assert _stub_names(classes["Config"].body) - {"__init__"} == {n for n in dir(_core.Config) if not n.startswith("_")}


def test_core_integrates_zero_load_the_python_api_refuses_it(preset):
    """Free flight at zero load is the core's closed-form check (GoogleTest); DF = DMF/SMF is +inf
    there, so gearcore.simulate refuses zero load while _core.simulate integrates it."""
    r = _core.simulate(preset.config, 1000.0, 0.0, make_options(samples_per_mesh=4))
    assert r.smf == 0.0 and r.df == math.inf
    with pytest.raises(ValueError, match="torque.*zero load"):
        gearcore.simulate(preset, 1000.0, 0.0)


def test_sample_interval_longer_than_the_record(preset):
    # 1 revolution at 1000 rpm lasts 0.06 s
    with pytest.raises(ValueError, match=r"sample_interval_s: expected less than the record's length 0.06 s"):
        gearcore.simulate(preset, 1000.0, 5000.0, sample_interval_s=0.1)
