"""Sweeps over speed, torque and any grid of model overrides, in parallel, as an xarray Dataset.

Each point runs the GIL-free C++ core on a thread pool by default (one CVODE integration per
thread); ``executor=`` takes any :class:`concurrent.futures.Executor` instead, e.g. a
``dask.distributed`` client's ``get_executor()``, to spread a large sweep over a cluster.
"""
from __future__ import annotations

import itertools
import os
import sys
from concurrent.futures import Executor, Future, ThreadPoolExecutor, wait, FIRST_COMPLETED
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from . import analysis
from .io_atomic import atomic_path
from .model import Model
from .simulate import SolverError, make_options, simulate

MODES = ("independent", "up", "down")
STATUS_OK, STATUS_FAILED, STATUS_NOT_RUN = 0, 1, 2
CONTACT_CLASSES = ("no_loss", "drive_separation", "double_sided")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; ``.dataset`` holds every point finished before it."""

    def __init__(self, dataset: xr.Dataset):
        super().__init__("sweep interrupted")
        self.dataset = dataset


def default_orders(model: Model) -> list[float]:
    """Shaft orders 1-3 and mesh orders 1-3 (shaft orders z1, 2 z1, 3 z1)."""
    z1 = model["gear.teeth"][0]
    return [1.0, 2.0, 3.0, float(z1), 2.0 * z1, 3.0 * z1]


def _summarise(r, orders: Sequence[float], spectrum_orders: np.ndarray) -> dict[str, Any]:
    return {
        "ok": True,
        "df": r.df,
        "max_dmf": r.max_dmf,
        "smf": r.smf,
        "dte_ppv": r.dte_ppv,
        "dte_rms": r.dte_rms,
        "order_amplitude": r.order_amplitudes(orders),
        "spectrum": r.order_amplitudes(spectrum_orders),
        "separations": r.separations,
        "back_impacts": r.back_impacts,
        "contact_class": CONTACT_CLASSES.index(r.contact_class),
        "periodic": r.periodic,
        "final_state": np.array(r.final_state),  # a copy: a view would keep the whole result alive
    }


def run_point(model: Model, rpm: float, torque: float, overrides: Mapping[str, Any], sim: Mapping[str, Any],
              orders: Sequence[float], spectrum_orders: np.ndarray,
              initial_state: Sequence[float] | None = None) -> dict[str, Any]:
    """One sweep point, summarised; a solver failure is returned, not raised (picklable for executors).

    ``rpm`` (rev/min) and ``torque`` (N m) as for :func:`gearcore.simulate`; ``orders`` (pinion
    shaft orders) whose DTE amplitudes are kept, ``spectrum_orders`` (integer pinion orders) of the
    kept spectrum; ``initial_state`` (the core's state: dimensionless x and x') to start from
    instead of static equilibrium."""
    try:
        m = model.with_overrides(dict(overrides)) if overrides else model
        kw = dict(sim)
        if initial_state is not None:
            kw["initial_state"] = list(initial_state)
        return _summarise(simulate(m, rpm, torque, **kw), orders, spectrum_orders)
    except (SolverError, ValueError) as e:
        return {"ok": False, "error": f"{type(e).__name__}: {e}"}


def run_chain(model: Model, rpms: Sequence[float], torque: float, overrides: Mapping[str, Any],
              sim: Mapping[str, Any], orders: Sequence[float], spectrum_orders: np.ndarray) -> list[dict[str, Any]]:
    """A continuation sweep: each speed starts from the last state of the previous one (a failed
    point restarts the chain from static equilibrium). ``rpms`` (rev/min) in the order run,
    ``torque`` (N m); ``orders`` and ``spectrum_orders`` (pinion orders) as for :func:`run_point`."""
    out, state = [], None
    for rpm in rpms:
        res = run_point(model, rpm, torque, overrides, sim, orders, spectrum_orders, state)
        state = res["final_state"] if res["ok"] else None
        out.append(res)
    return out


def _progress(total: int, enabled: bool | None, desc: str):
    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, disable=not enabled, desc=desc, unit="pt", leave=False)


def sweep(model: Model, rpm: Sequence[float] | float, torque: Sequence[float] | float,
          overrides_grid: Mapping[str, Sequence[Any]] | None = None, mode: str = "independent",
          workers: int | None = None, executor: Executor | None = None, *, revolutions: int = 1,
          samples_per_mesh: int = 32, rtol: float = 1e-8, atol: float = 1e-10, orders: Sequence[float] | None = None,
          max_spectrum_order: int | None = None, progress: bool | None = None, **solver: Any) -> xr.Dataset:
    """Simulate every operating point of the grid rpm x torque x overrides_grid.

    ``rpm`` in rev/min, ``torque`` in N m; ``overrides_grid`` maps dotted model keys to lists of
    values, each a dimension of the result. ``mode``: ``"independent"`` starts each point from
    static equilibrium; ``"up"``/``"down"`` continue along increasing/decreasing speed from the last
    state of the previous speed, so coexisting solutions and jumps show up. ``workers`` threads
    (default: all cores) unless ``executor`` is given. A point whose solver fails is marked
    ``status = 1`` with its ``error``; the others are kept. Ctrl-C raises :class:`SweepInterrupted`
    carrying the finished points.

    ``revolutions`` (the number of revolutions recorded), ``samples_per_mesh`` (the number of
    samples per mesh period), ``rtol`` and ``atol`` (dimensionless) and ``solver`` as for
    :func:`gearcore.simulate`. ``orders``: the pinion orders whose DTE amplitudes are kept (default
    shaft orders 1-3 and mesh orders 1-3); ``max_spectrum_order``: the highest integer pinion order of
    the kept spectrum (default 3 z1 + 10).
    """
    rpms, torques, grid = _validated_grid(model, rpm, torque, overrides_grid, mode, workers)
    orders = list(orders) if orders is not None else default_orders(model)
    z1 = model["gear.teeth"][0]
    max_spectrum_order = int(max_spectrum_order if max_spectrum_order is not None else 3 * z1 + 10)
    spectrum_orders = np.arange(max_spectrum_order + 1, dtype=float)
    sim = dict(revolutions=revolutions, samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol, **solver)
    make_options(**sim)  # the solver options are validated before any work is spread out

    okeys = list(grid)
    shape = (torques.size, *[len(grid[k]) for k in okeys], rpms.size)
    tasks = _tasks(model, rpms, torques, grid, mode, sim, orders, spectrum_orders)
    bar = _progress(int(np.prod(shape)), progress, f"sweep ({mode})")
    results, interrupted = _run_tasks(tasks, executor, workers, bar)

    ds = _dataset(model, rpms, torques, grid, okeys, orders, spectrum_orders, shape, results, mode, sim)
    ds.attrs["interrupted"] = int(interrupted)
    if interrupted:
        raise SweepInterrupted(ds)
    failed = int((ds["status"] == STATUS_FAILED).sum())
    if failed and progress is not False:
        print(f"gearcore sweep: {failed} of {ds['status'].size} points failed (see the dataset's 'error')",
              file=sys.stderr)
    return ds


def _validated_grid(model: Model, rpm: Sequence[float] | float, torque: Sequence[float] | float,
                    overrides_grid: Mapping[str, Sequence[Any]] | None, mode: str,
                    workers: int | None) -> tuple[np.ndarray, np.ndarray, dict[str, list[Any]]]:
    """The sweep's axes, every value checked before any work starts."""
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model, got {type(model).__name__}")
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    rpms = _as_axis("rpm", rpm)
    torques = _as_axis("torque", torque)
    if np.any(rpms <= 0):
        raise ValueError(f"rpm: expected speeds > 0 rpm, got {rpms[rpms <= 0][0]:g}")
    if np.any(torques <= 0):  # DF = max DMF / SMF is undefined at zero load
        raise ValueError(f"torque: expected torques > 0 N*m, got {torques[torques <= 0][0]:g}")
    if len(set(rpms.tolist())) != rpms.size or len(set(torques.tolist())) != torques.size:
        raise ValueError("rpm/torque: values must be distinct")
    grid = {k: list(v) for k, v in (overrides_grid or {}).items()}
    for k, v in grid.items():
        if not v:
            raise ValueError(f"overrides_grid[{k!r}]: expected a non-empty list of values")
        for value in v:
            model.with_overrides({k: value})
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")
    return rpms, torques, grid


_Task = tuple[Callable[..., Any], tuple, list[tuple[int, ...]]]


def _tasks(model: Model, rpms: np.ndarray, torques: np.ndarray, grid: dict[str, list[Any]], mode: str,
           sim: dict[str, Any], orders: list[float], spectrum_orders: np.ndarray) -> list[_Task]:
    """One task per point (independent) or one per speed line (continuation along speed)."""
    okeys = list(grid)
    combos = list(itertools.product(*[range(len(grid[k])) for k in okeys]))
    order_idx = sorted(range(rpms.size), key=lambda i: rpms[i])
    if mode == "down":
        order_idx = order_idx[::-1]
    tasks: list[_Task] = []
    for ti, tq in enumerate(torques):
        for combo in combos:
            ov = dict((k, grid[k][ci]) for k, ci in zip(okeys, combo))
            if mode == "independent":
                tasks += [(run_point, (model, float(rpms[ri]), float(tq), ov, sim, orders, spectrum_orders),
                           [(ti, *combo, ri)]) for ri in range(rpms.size)]
            else:
                tasks.append((run_chain, (model, [float(rpms[ri]) for ri in order_idx], float(tq), ov, sim,
                                          orders, spectrum_orders), [(ti, *combo, ri) for ri in order_idx]))
    return tasks


def _run_tasks(tasks: list[_Task], executor: Executor | None, workers: int | None,
               bar: Any) -> tuple[dict[tuple[int, ...], dict[str, Any]], bool]:
    """Run the tasks on the executor (default: a thread pool); on Ctrl-C keep what finished."""
    results: dict[tuple[int, ...], dict[str, Any]] = {}
    own = executor is None
    pool = executor or ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    futures: dict[Future, list[tuple[int, ...]]] = {}
    interrupted = False
    try:
        for fn, args, idxs in tasks:
            futures[pool.submit(fn, *args)] = idxs
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in done:
                _collect(f, futures[f], results)
                bar.update(len(futures[f]))
    except KeyboardInterrupt:
        interrupted = True
        for f in futures:
            f.cancel()
        for f in futures:  # running points finish (C++ cannot be interrupted mid-integration)
            if not f.cancelled():
                try:
                    f.result()
                    _collect(f, futures[f], results)
                except BaseException:
                    pass
    finally:
        bar.close()
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return results, interrupted


def _collect(f: Future, idxs: list[tuple[int, ...]], results: dict) -> None:
    try:
        out = f.result()
    except Exception as e:  # an executor-level failure: every point of the task failed
        out = [{"ok": False, "error": f"{type(e).__name__}: {e}"}] * len(idxs)
    if isinstance(out, dict):
        out = [out]
    for idx, res in zip(idxs, out):
        results[idx] = res


def _as_axis(name: str, v: Sequence[float] | float) -> np.ndarray:
    try:
        a = np.atleast_1d(np.asarray(v, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers, got {v!r}") from None
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a non-empty list of finite numbers, got {v!r}")
    return a


def _dataset(model: Model, rpms, torques, grid, okeys, orders, spectrum_orders, shape, results, mode, sim) -> xr.Dataset:
    dims = ("torque", *okeys, "rpm")
    nan = lambda: np.full(shape, np.nan)  # noqa: E731
    scal = {k: nan() for k in ("df", "max_dmf", "smf", "dte_ppv", "dte_rms")}
    ints = {k: np.full(shape, -1, dtype=np.int32) for k in ("separations", "back_impacts", "contact_class")}
    periodic = np.zeros(shape, dtype=np.int8)
    status = np.full(shape, STATUS_NOT_RUN, dtype=np.int8)
    errors = np.full(shape, "", dtype=object)
    amp = np.full(shape + (len(orders),), np.nan)
    spec = np.full(shape + (spectrum_orders.size,), np.nan)
    for idx, res in results.items():
        if res["ok"]:
            status[idx] = STATUS_OK
            for k in scal:
                scal[k][idx] = res[k]
            for k in ints:
                ints[k][idx] = res[k]
            periodic[idx] = int(res["periodic"])
            amp[idx] = res["order_amplitude"]
            spec[idx] = res["spectrum"]
        else:
            status[idx] = STATUS_FAILED
            errors[idx] = res["error"]
    z1 = model["gear.teeth"][0]
    labels = [f"mesh {o / z1:g}" if o >= z1 and float(o / z1).is_integer() else f"shaft {o:g}" for o in orders]
    N = analysis.speed_ratio(model, rpms)
    coords = {"rpm": ("rpm", rpms, {"units": "rev/min", "long_name": "pinion speed"}),
              "torque": ("torque", torques, {"units": "N m", "long_name": "pinion torque"}),
              "order": ("order", np.asarray(orders, float), {"long_name": "shaft order"}),
              "order_label": ("order", np.asarray(labels, dtype=str)),
              "spectrum_order": ("spectrum_order", spectrum_orders, {"long_name": "shaft order"}),
              "speed_ratio": ("rpm", N, {"long_name": "speed ratio N = fm / fn (eq 35)"}),
              "speed_region": ("rpm", analysis.speed_region(N).astype(np.int8),
                               {"flag_values": "0 1 2 3", "flag_meanings": " ".join(analysis.REGIONS)})}
    for k in okeys:
        coords[k] = (k, np.asarray(grid[k]))
    data = {
        "df": (dims, scal["df"], {"long_name": "dynamic factor max|DMF|/SMF (eq 37)"}),
        "max_dmf": (dims, scal["max_dmf"], {"units": "N"}),
        "smf": (dims, scal["smf"], {"units": "N", "long_name": "static mesh force"}),
        "dte_ppv": (dims, scal["dte_ppv"], {"units": "rad", "long_name": "DTEppv"}),
        "dte_rms": (dims, scal["dte_rms"], {"units": "rad", "long_name": "DTErms"}),
        "order_amplitude": (dims + ("order",), amp, {"units": "rad", "long_name": "DTE order amplitude"}),
        "spectrum": (dims + ("spectrum_order",), spec, {"units": "rad", "long_name": "DTE amplitude at integer orders"}),
        "separations": (dims, ints["separations"], {"long_name": "drive-flank separations per record"}),
        "back_impacts": (dims, ints["back_impacts"], {"long_name": "back-flank impacts per record"}),
        "contact_class": (dims, ints["contact_class"].astype(np.int8),
                          {"flag_values": "0 1 2", "flag_meanings": " ".join(CONTACT_CLASSES)}),
        "periodic": (dims, periodic),
        "status": (dims, status, {"flag_values": "0 1 2", "flag_meanings": "ok failed not_run"}),
        "error": (dims, errors.astype(str)),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({"model": model.to_toml(), "model_name": model.name, "mode": mode,
                     "revolutions": int(sim["revolutions"]), "samples_per_mesh": int(sim["samples_per_mesh"]),
                     "rtol": float(sim["rtol"]), "atol": float(sim["atol"]),
                     "natural_frequency_hz": float(model.geometry["natural_frequency_hz"]), "teeth": int(z1)})
    return ds


def to_netcdf(ds: xr.Dataset, path) -> None:
    """Write the dataset as NetCDF-4, whole or not at all."""

    with atomic_path(path) as tmp:
        ds.to_netcdf(str(tmp), engine="netcdf4")


def to_csv(ds: xr.Dataset, path) -> None:
    """One row per operating point: the scalar variables and the named order amplitudes."""

    scalar = [v for v in ("df", "max_dmf", "smf", "dte_ppv", "dte_rms", "separations", "back_impacts",
                          "contact_class", "periodic", "status") if v in ds]
    df = ds[scalar].to_dataframe()
    amp = ds["order_amplitude"]
    for i, label in enumerate(ds["order_label"].values):
        df[f"amp_{label.replace(' ', '')}_rad"] = amp.isel(order=i).to_dataframe(name="a")["a"].values
    with atomic_path(path) as tmp:
        df.to_csv(tmp)
