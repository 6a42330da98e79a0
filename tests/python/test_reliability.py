"""Reliability (issue 7): failing points and Ctrl-C in sweeps, whole-or-nothing outputs, grazing and
chattering under a time bound, determinism across workers and point order, thread safety.

Every test here can fail; none is a performance assertion (time bounds only guard against hangs).
A summary of the grazing outcomes and runtimes is printed at the end of the run.
"""
from __future__ import annotations

import _thread
import json
import math
import os
import queue
import random
import re
import signal
import stat
import subprocess
import sys
import threading
import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np
import pytest
import xarray as xr

import gearcore
from gearcore import SolverError, simulate
from gearcore.io_atomic import atomic_path, write_text_atomic
from gearcore.model import model_from_toml_text
from support.summary import section
from gearcore.sweep import STATUS_FAILED, STATUS_NOT_RUN, STATUS_OK, SweepInterrupted, sweep, to_csv, to_netcdf

Z1 = 61
SUMMARY = section("gearcore reliability summary")


def _bits(a) -> np.ndarray:
    """The raw bytes of an array, for bit-for-bit comparisons (NaN == NaN, 0.0 != -0.0)."""
    a = np.ascontiguousarray(np.asarray(a))
    return a.view(np.uint8)


def assert_bit_identical(a, b, what: str) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{what}: shapes differ {a.shape} vs {b.shape}"
    assert a.dtype == b.dtype, f"{what}: dtypes differ {a.dtype} vs {b.dtype}"
    if not np.array_equal(_bits(a), _bits(b)):
        diff = np.flatnonzero(np.asarray(a != b).ravel()) if a.dtype.kind in "fiub" else []
        first = int(diff[0]) if len(diff) else None
        detail = f" (first difference at flat index {first}: {a.ravel()[first]!r} vs {b.ravel()[first]!r})" \
            if first is not None else ""
        pytest.fail(f"{what}: not bit-identical{detail}")


def _rpm_named(message: str, rpm: float) -> bool:
    """True when the message names the operating point's speed (``rpm 1000`` or ``1000 rpm``)."""
    nums = re.findall(r"rpm\s*[=:]?\s*([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)", message)
    nums += re.findall(r"([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*rpm", message)
    return any(math.isclose(float(n), rpm, rel_tol=1e-6) for n in nums)


# --------------------------------------------------------------------------------------------
# 2. failing points do not sink a sweep; Ctrl-C keeps the finished points
# --------------------------------------------------------------------------------------------

# max_steps = 60000: 1000 and 3000 rpm need ~40k internal steps, 50 and 300 rpm need > 120k
FAIL_RPMS = [50.0, 300.0, 1000.0, 3000.0]
FAILING = {50.0, 300.0}
MAX_STEPS = 60000


def test_failing_points_do_not_sink_a_sweep(preset, capsys):
    ds = sweep(preset, FAIL_RPMS, 5000.0, workers=2, max_steps=MAX_STEPS)
    err = capsys.readouterr().err
    st = ds["status"].sel(torque=5000.0)
    for rpm in FAIL_RPMS:
        status = int(st.sel(rpm=rpm))
        msg = str(ds["error"].sel(torque=5000.0, rpm=rpm).item())
        if rpm in FAILING:
            assert status == STATUS_FAILED, f"{rpm} rpm with max_steps={MAX_STEPS}: expected status 1, got {status}"
            assert msg.strip(), f"{rpm} rpm failed without an error message"
            assert "SolverError" in msg and "max_steps" in msg, f"{rpm} rpm: unexpected error text {msg!r}"
            assert np.isnan(float(ds["df"].sel(torque=5000.0, rpm=rpm))), f"{rpm} rpm: a failed point carries a DF"
            assert np.isnan(ds["order_amplitude"].sel(torque=5000.0, rpm=rpm).values).all()
        else:
            assert status == STATUS_OK, f"{rpm} rpm: expected status 0, got {status} ({msg!r})"
            assert msg == "", f"{rpm} rpm succeeded but has error text {msg!r}"
            df = float(ds["df"].sel(torque=5000.0, rpm=rpm))
            assert math.isfinite(df) and df >= 1.0, f"{rpm} rpm: DF {df}"
            assert np.isfinite(ds["order_amplitude"].sel(torque=5000.0, rpm=rpm).values).all()
            # the sweep's numbers are those of a direct simulation (same options)
            direct = simulate(preset, rpm, 5000.0, max_steps=MAX_STEPS)
            assert_bit_identical(df, direct.df, f"sweep vs simulate DF at {rpm} rpm")
    assert "2 of 4 points failed" in err, f"expected a one-line notice of the failed points on stderr, got {err!r}"
    assert ds.attrs["interrupted"] == 0


def test_failed_point_restarts_a_continuation_chain(preset):
    ind = sweep(preset, [300.0, 1000.0], 5000.0, workers=1, progress=False, max_steps=MAX_STEPS)
    up = sweep(preset, [1000.0, 300.0], 5000.0, mode="up", workers=1, progress=False, max_steps=MAX_STEPS)
    assert int(up["status"].sel(torque=5000.0, rpm=300.0)) == STATUS_FAILED
    assert int(up["status"].sel(torque=5000.0, rpm=1000.0)) == STATUS_OK, \
        "a failed point sank the rest of its continuation chain"
    # after a failure the chain restarts from static equilibrium: same as an independent point
    assert_bit_identical(up["df"].sel(torque=5000.0, rpm=1000.0).values,
                         ind["df"].sel(torque=5000.0, rpm=1000.0).values, "DF after a failed chain point")


class _BrokenExecutor(Executor):
    """Every task fails at the executor level (a lost worker, an unpicklable argument...)."""

    def submit(self, fn, /, *args, **kwargs):
        f: Future = Future()
        f.set_exception(RuntimeError("worker lost"))
        return f


def test_executor_level_failures_become_failed_points(preset):
    ds = sweep(preset, [1000.0, 2000.0], [500.0, 5000.0], executor=_BrokenExecutor(), progress=False)
    assert (ds["status"].values == STATUS_FAILED).all()
    assert all("RuntimeError: worker lost" in e for e in ds["error"].values.ravel())


class _InterruptingExecutor(Executor):
    """Runs tasks one at a time, in order, on one worker thread. After ``after`` tasks have finished
    it raises KeyboardInterrupt in the main thread (as Ctrl-C would) and starts nothing more until
    the sweep cancels a future (or 30 s pass)."""

    def __init__(self, after: int):
        self.after = after
        self.finished = 0
        self.interrupts = 0
        self._q: queue.Queue = queue.Queue()
        self._hold = threading.Event()
        self._thread = threading.Thread(target=self._work, daemon=True)
        self._thread.start()

    def submit(self, fn, /, *args, **kwargs):
        f: Future = Future()
        f.add_done_callback(lambda fut: self._hold.set() if fut.cancelled() else None)
        self._q.put((f, fn, args, kwargs))
        return f

    def _work(self):
        while True:
            item = self._q.get()
            if item is None:
                return
            f, fn, args, kwargs = item
            if self.finished >= self.after:
                self._hold.wait(30.0)
            if not f.set_running_or_notify_cancel():
                continue
            try:
                f.set_result(fn(*args, **kwargs))
            except BaseException as e:  # noqa: BLE001 - hand everything to the future
                f.set_exception(e)
            self.finished += 1
            if self.finished == self.after:
                self.interrupts += 1
                _thread.interrupt_main()

    def shutdown(self, wait=True, *, cancel_futures=False):
        self._q.put(None)
        if wait:
            self._thread.join(30.0)


def test_ctrl_c_raises_sweep_interrupted_with_finished_points(preset):
    rpms = [2500.0, 2600.0, 2700.0, 2800.0, 2900.0, 3000.0]
    ex = _InterruptingExecutor(after=2)
    caught = None
    # interrupt_main does nothing where SIGINT is ignored, as it is for a process started in the
    # background by a non-interactive shell (`make test &`): Python's own handler, for this test
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        sweep(preset, rpms, 5000.0, executor=ex, progress=False)
    except SweepInterrupted as e:
        caught = e
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C during a sweep escaped as a bare KeyboardInterrupt, not SweepInterrupted")
    finally:
        ex.shutdown()
        signal.signal(signal.SIGINT, previous)
    assert ex.interrupts == 1
    assert caught is not None, "the sweep finished without noticing the interrupt"
    ds = caught.dataset
    assert isinstance(ds, xr.Dataset)
    assert ds.attrs["interrupted"] == 1
    status = ds["status"].sel(torque=5000.0).values.tolist()
    assert status == [STATUS_OK] * 2 + [STATUS_NOT_RUN] * 4, f"status after Ctrl-C: {status}"
    df = ds["df"].sel(torque=5000.0).values
    assert np.isfinite(df[:2]).all() and np.isnan(df[2:]).all()
    assert all(e == "" for e in ds["error"].values.ravel()), "points not run must not carry an error"
    direct = simulate(preset, rpms[1], 5000.0)
    assert_bit_identical(df[1], direct.df, "DF of a point finished before Ctrl-C")


# --------------------------------------------------------------------------------------------
# 3. atomic outputs
# --------------------------------------------------------------------------------------------


def _leftovers(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part") or p.name.startswith("."))


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_atomic_path_exception_leaves_no_file(tmp_path, exc):
    target = tmp_path / "out.txt"
    with pytest.raises(exc):
        with atomic_path(target) as tmp:
            assert tmp.parent == tmp_path and tmp != target
            tmp.write_text("half a file")
            raise exc("boom")
    assert not target.exists(), "a failed write left the target file"
    assert list(tmp_path.iterdir()) == [], f"a failed write left files behind: {_leftovers(tmp_path)}"


def test_failed_write_leaves_existing_file_untouched(tmp_path):
    target = tmp_path / "model.toml"
    target.write_text("old contents\n")
    before = os.stat(target)
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new but incomplete")
            raise RuntimeError("disk full")
    with pytest.raises(TypeError):
        write_text_atomic(target, 12345)  # type: ignore[arg-type]  (fails inside the write)
    assert target.read_text() == "old contents\n"
    after = os.stat(target)
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.toml"], _leftovers(tmp_path)


def test_write_onto_a_folder_fails_cleanly(tmp_path):
    (tmp_path / "taken").mkdir()
    with pytest.raises(OSError):
        write_text_atomic(tmp_path / "taken", "x")
    assert (tmp_path / "taken").is_dir() and list((tmp_path / "taken").iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"], _leftovers(tmp_path)


def test_model_to_toml_writes_a_whole_file(tmp_path, preset):
    target = tmp_path / "m.toml"
    target.write_text("# an older, much longer file\n" * 500)
    m = preset.with_overrides({"mesh.exponent": 1.0, "name": "reliability"})
    text = m.to_toml(target)
    assert target.read_text() == text, "the file differs from the returned TOML (partial or stale write)"
    assert model_from_toml_text(target.read_text(), str(target)) == m
    assert gearcore.load_model(target) == m
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.toml"], _leftovers(tmp_path)


def test_atomic_writes_keep_ordinary_file_permissions(tmp_path, preset):
    """An atomically written file gets the permissions a plain open() would give it (umask), and
    overwriting keeps the existing file's mode: a results or model file must stay readable by the
    group/others that could read it before."""
    umask = os.umask(0)
    os.umask(umask)
    new = tmp_path / "new.toml"
    preset.to_toml(new)
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    expected = stat.S_IMODE(os.stat(plain).st_mode)
    got = stat.S_IMODE(os.stat(new).st_mode)
    assert got == expected, (f"gearcore.io_atomic.atomic_path: a new file written by Model.to_toml has mode "
                             f"{got:o}, a plain open() gives {expected:o} (umask {umask:03o}); mkstemp's 0600 leaks "
                             f"into the output")
    old = tmp_path / "shared.toml"
    old.write_text("old")
    os.chmod(old, 0o644)
    preset.to_toml(old)
    got = stat.S_IMODE(os.stat(old).st_mode)
    assert got == 0o644, f"gearcore.io_atomic.atomic_path: overwriting a 644 file left mode {got:o}"


@pytest.fixture(scope="module")
def small_sweep(preset_module):
    return sweep(preset_module, [3000.0], [5000.0], workers=1, progress=False)


@pytest.fixture(scope="module")
def preset_module():
    return gearcore.load_model("chen2014")


def test_to_netcdf_writes_a_whole_file(tmp_path, small_sweep):
    target = tmp_path / "sweep.nc"
    target.write_bytes(b"stale" * 10000)
    to_netcdf(small_sweep, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.nc"], _leftovers(tmp_path)
    with xr.open_dataset(target, engine="netcdf4") as back:
        back.load()
    for v in ("df", "max_dmf", "order_amplitude", "spectrum", "status"):
        np.testing.assert_array_equal(back[v].values, small_sweep[v].values, err_msg=v)
    assert back.attrs["model"] == small_sweep.attrs["model"]
    # a dataset NetCDF cannot hold: the error comes out, the previous file stays, no temp file is left
    bad = small_sweep.copy()
    bad.attrs["unstorable"] = {"a": 1}
    before = target.read_bytes()
    with pytest.raises(Exception):
        to_netcdf(bad, target)
    assert target.read_bytes() == before, "a failed to_netcdf changed the existing file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.nc"], _leftovers(tmp_path)


def test_to_csv_writes_a_whole_file(tmp_path, small_sweep):
    target = tmp_path / "sweep.csv"
    to_csv(small_sweep, target)
    lines = target.read_text().splitlines()
    assert len(lines) == 2 and lines[0].startswith("torque,rpm,df"), lines[:2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.csv"], _leftovers(tmp_path)


# --------------------------------------------------------------------------------------------
# 4. grazing and chattering, each case in a subprocess under a hard time bound
# --------------------------------------------------------------------------------------------

# a hang guard, not a speed claim: each case is bounded by its step and event budgets, which the
# assertions check; the subprocess is only killed if those budgets failed to stop it
GRAZE_TIMEOUT_S = 600.0
_GRAZE_CODE = r"""
import json, sys, time
import numpy as np
import gearcore
spec = json.loads(sys.argv[1])
model = gearcore.load_model("chen2014", spec["overrides"])
t0 = time.perf_counter()
try:
    r = gearcore.simulate(model, spec["rpm"], spec["torque"], revolutions=spec["revolutions"], **spec["solver"])
    out = {"outcome": "finished", "df": r.df, "max_dmf": r.max_dmf, "smf": r.smf, "events": len(r.events),
           "separations": r.separations, "back_impacts": r.back_impacts, "periodic": bool(r.periodic),
           "arrays_finite": bool(all(np.isfinite(a).all() for a in (r.t, r.x, r.dte, r.dmf, r.final_state))),
           "steps": int(r.stats["steps"])}
except gearcore.SolverError as e:
    out = {"outcome": "SolverError", "message": str(e)}
out["seconds"] = time.perf_counter() - t0
print("RESULT " + json.dumps(out))
"""

# (name, overrides, rpm, torque N m, extra solver options)
GRAZING = [
    # n = 1.0 at 5 N m right at the onset of contact loss (found by bisection: 171.2634-171.2640 rpm)
    ("light_load_n1_grazing", {"mesh.exponent": 1.0}, 171.2637, 5.0, {}),
    ("light_load_n1_N0.85", {"mesh.exponent": 1.0}, 2068.2, 5.0, {}),
    # B = 1e-7 m: the seed's static TE (gap reading) would close the backlash, so the TE shifts both flanks
    ("tiny_backlash", {"mesh.half_backlash_m": 1e-7, "te.combine": "shift"}, 1000.0, 5000.0, {}),
    ("zero_damping", {"mesh.damping_ratio": 0.0, "contact.restitution_velocity_coefficient": 0.0}, 1000.0, 5000.0, {}),
    ("high_speed_20000rpm", {}, 20000.0, 5000.0, {}),
    # zero load is refused (DF = DMF/SMF is undefined there; test_core_bindings checks the error): 0.01 N m
    ("near_zero_torque_static_start", {}, 1000.0, 0.01, {}),
    # nearly free rattling: almost no load, undamped flight, started with a relative velocity
    ("near_zero_torque_rattling", {"mesh.viscous": "mesh_only"}, 1000.0, 0.01, {"initial_state": [0.0, 0.5]}),
    # a stiff contact law: the default explicit solver (Adams + fixed point) needs > 20 million steps
    # here (~35 s, then SolverError); BDF + Newton solves it in ~300k steps. The step budget is cut to
    # 2 million to keep CI short; the outcome is the same.
    ("stiff_law_flores", {"contact.law": "flores"}, 3000.0, 5000.0, {"max_steps": 2_000_000}),
]


@pytest.mark.parametrize("name, overrides, rpm, torque, solver", GRAZING, ids=[g[0] for g in GRAZING])
def test_grazing_and_chattering_finish_or_fail_cleanly(name, overrides, rpm, torque, solver):
    revolutions = 1
    spec = {"overrides": overrides, "rpm": rpm, "torque": torque, "revolutions": revolutions, "solver": solver}
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", _GRAZE_CODE, json.dumps(spec)], capture_output=True, text=True,
                              timeout=GRAZE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        SUMMARY.append(f"grazing {name}: HUNG (> {GRAZE_TIMEOUT_S:.0f} s)")
        pytest.fail(f"{name} ({rpm} rpm, {torque} N m, {overrides}): did not finish within {GRAZE_TIMEOUT_S:.0f} s")
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        SUMMARY.append(f"grazing {name}: CRASHED (exit {proc.returncode})")
        pytest.fail(f"{name}: the simulation process exited with {proc.returncode} (crash or unexpected exception):\n"
                    f"{proc.stderr[-3000:]}")
    out = json.loads(lines[-1][len("RESULT "):])
    limit = gearcore._core.SimulationOptions().max_events_per_mesh_period * Z1 * revolutions
    if out["outcome"] == "finished":
        SUMMARY.append(f"grazing {name}: finished in {out['seconds']:.2f} s (wall {wall:.2f} s): DF = {out['df']:.6g}, "
                       f"{out['events']} events (limit {limit}), {out['separations']} separations, "
                       f"{out['back_impacts']} back impacts, periodic={out['periodic']}, {out['steps']} steps")
        df, max_dmf = out["df"], out["max_dmf"]
        assert not math.isnan(df), f"{name}: DF is NaN"
        assert math.isfinite(max_dmf), f"{name}: max DMF {max_dmf}"
        assert math.isfinite(df), f"{name}: DF {df} with SMF {out['smf']} N"
        assert out["arrays_finite"], f"{name}: non-finite samples in the response"
        assert out["events"] <= limit, f"{name}: {out['events']} contact events > {limit} (flood guard bypassed)"
    else:
        msg = out["message"]
        SUMMARY.append(f"grazing {name}: SolverError after {out['seconds']:.2f} s: {msg}")
        assert _rpm_named(msg, rpm), f"{name}: the SolverError does not name the operating point ({rpm} rpm): {msg!r}"


@pytest.mark.parametrize("label, solver", [("chatter guard", {"max_events_per_mesh_period": 2}),
                                           ("step limit", {"max_steps": 1000})])
def test_solver_errors_name_the_operating_point(preset, label, solver):
    """Whatever stops the integrator, the SolverError says at which operating point (a sweep of
    thousands of points, or a user's script, needs to know which one failed)."""
    model = preset.with_overrides({"mesh.exponent": 1.0})
    with pytest.raises(SolverError) as ei:
        simulate(model, 1000.0, 5.0, **solver)
    msg = str(ei.value)
    assert _rpm_named(msg, 1000.0), (f"{label} ({solver}): SolverError does not name the operating point "
                                     f"(1000 rpm, 5 N m): {msg!r}")


# --------------------------------------------------------------------------------------------
# 5. determinism: workers and point order do not change a single bit
# --------------------------------------------------------------------------------------------

COMPARED = ("df", "max_dmf", "smf", "dte_ppv", "dte_rms", "order_amplitude", "spectrum", "separations",
            "back_impacts", "contact_class", "periodic", "status")


def _assert_same_sweep(a: xr.Dataset, b: xr.Dataset, what: str) -> None:
    for c in ("rpm", "torque", "order", "spectrum_order"):
        assert_bit_identical(a[c].values, b[c].values, f"{what}: coordinate {c}")
    for v in COMPARED:
        assert_bit_identical(a[v].transpose(*a[v].dims).values, b[v].transpose(*a[v].dims).values, f"{what}: {v}")
    assert (a["status"].values == STATUS_OK).all(), f"{what}: some points failed: {a['error'].values}"


def test_sweep_bit_identical_across_workers_and_point_order(preset):
    rpms = [700.0, 1100.0, 3000.0]
    shuffled = [3000.0, 700.0, 1100.0]
    grid = {"mesh.exponent": [1.5, 1.0]}
    a = sweep(preset, rpms, [500.0, 5000.0], grid, workers=1, progress=False)
    b = sweep(preset, shuffled, [5000.0, 500.0], grid, workers=2, progress=False)
    b_sorted = b.sortby("rpm").sortby("torque")
    _assert_same_sweep(a, b_sorted, "independent sweep, 1 worker sorted vs 2 workers shuffled")
    assert int((a["contact_class"] > 0).sum()) > 0, "the grid should include points with contact loss"


def test_continuation_sweep_bit_identical_across_workers_and_order(preset):
    m = preset.with_overrides({"mesh.exponent": 1.0})
    a = sweep(m, [900.0, 1100.0, 1300.0], [500.0, 5000.0], mode="up", workers=1, progress=False)
    b = sweep(m, [1300.0, 900.0, 1100.0], [5000.0, 500.0], mode="up", workers=2, progress=False)
    _assert_same_sweep(a, b.sortby("rpm").sortby("torque"), "up sweep, 1 worker sorted vs 2 workers shuffled")


# --------------------------------------------------------------------------------------------
# 6. thread safety: different models at once give the numbers of serial runs
# --------------------------------------------------------------------------------------------

THREAD_CASES = [
    ({"mesh.exponent": 1.0}, 1100.0, 5000.0),   # drive-flank separations
    ({"mesh.exponent": 1.5}, 1000.0, 5000.0),   # drive-flank separations
    ({"mesh.exponent": 2.0}, 3000.0, 5000.0),
    ({"contact.law": "kelvin_voigt", "mesh.exponent": 1.2}, 1500.0, 500.0),
    ({"effects.tooth_fault.tooth": 17, "effects.tooth_fault.depth": 0.1}, 2000.0, 5000.0),
    ({"effects.runout.order": 1, "effects.runout.amplitude_rad": 2e-5}, 2600.0, 5000.0),
    ({"effects.torque_ripple.order": 2.0, "effects.torque_ripple.amplitude": 0.1}, 1200.0, 5000.0),
    ({"effects.shaft_compliance.frequency_hz": 400.0, "effects.shaft_compliance.inertia_ratio": 2.0}, 2800.0, 500.0),
]


def _run_case(i: int):
    ov, rpm, tq = THREAD_CASES[i]
    model = gearcore.load_model("chen2014", ov)  # model building in the thread too
    return simulate(model, rpm, tq)


def _assert_same_response(a, b, what: str) -> None:
    for f in ("t", "x", "dx_dtau", "dte", "dmf", "contact", "final_state"):
        assert_bit_identical(getattr(a, f), getattr(b, f), f"{what}: {f}")
    for f in ("time_s", "flank", "entry", "rate_m_per_s"):
        assert_bit_identical(getattr(a.events, f), getattr(b.events, f), f"{what}: events.{f}")
    for f in ("df", "max_dmf", "max_dmf_time_s", "transient_s", "periodicity_residual"):
        assert_bit_identical(getattr(a, f), getattr(b, f), f"{what}: {f}")
    assert (a.separations, a.back_impacts, a.periodic, a.stats) == (b.separations, b.back_impacts, b.periodic, b.stats)


def test_threads_simulating_different_models_match_serial_runs():
    serial = [_run_case(i) for i in range(len(THREAD_CASES))]
    assert any(len(r.events) for r in serial), "the cases should include contact events"
    order = list(range(len(THREAD_CASES)))
    for rnd in range(2):
        random.Random(rnd).shuffle(order)
        with ThreadPoolExecutor(max_workers=8) as pool:
            futs = {i: pool.submit(_run_case, i) for i in order}
            par = {i: f.result(timeout=120) for i, f in futs.items()}
        for i in range(len(THREAD_CASES)):
            _assert_same_response(serial[i], par[i], f"round {rnd}, case {THREAD_CASES[i]} in 8 threads vs serial")
