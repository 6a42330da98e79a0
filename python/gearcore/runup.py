"""Run-ups and coast-downs: the gear pair along a prescribed pinion speed (the core's ramp path,
docs/runup.md), its order tracks, waterfall and Campbell diagram, and the run-up's files.

The rig's speed controller drives the train with the load torque plus its inertia torque, so the
train follows the profile and the mesh (and shaft) modes stay as free as at a steady point; the
mesh phase, the static TE, a tooth fault and an order ripple follow the integrated pinion angle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from . import _core
from .io_atomic import atomic_path
from .model import Model
from .signal.order_tracking import OrderTracks, Waterfall, track_orders, waterfall

#: run-up solver settings beyond the named arguments (names, meanings: ``gearcore._core.RunupOptions``)
RUNUP_OPTIONS = tuple(_core.runup_option_names())


@dataclass(frozen=True, eq=False)
class SpeedRamp:
    """A pinion speed profile: knots ``time_s`` (s, from 0, increasing) and ``rpm`` (rev/min),
    piecewise linear between them (constant before and after)."""

    time_s: np.ndarray
    rpm: np.ndarray

    @classmethod
    def linear(cls, rpm_start: float, rpm_end: float, seconds: float) -> "SpeedRamp":
        """From ``rpm_start`` to ``rpm_end`` (rev/min) in ``seconds`` (s) at constant acceleration."""
        for name, v in (("rpm_start", rpm_start), ("rpm_end", rpm_end)):
            if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r}: expected a pinion speed > 0 rev/min")
        if not (isinstance(seconds, (int, float, np.floating, np.integer)) and math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"seconds = {seconds!r}: expected a ramp duration > 0 s")
        return cls(np.array([0.0, float(seconds)]), np.array([float(rpm_start), float(rpm_end)]))

    @classmethod
    def table(cls, time_s: ArrayLike, rpm: ArrayLike) -> "SpeedRamp":
        """A table of times (s, the first 0) and pinion speeds (rev/min)."""
        t = np.asarray(time_s, dtype=float).ravel()
        r = np.asarray(rpm, dtype=float).ravel()
        if t.size != r.size or t.size < 2:
            raise ValueError(f"speed table: expected as many speeds as times, at least two; got {t.size} times "
                             f"and {r.size} speeds")
        return cls(t, r)

    @property
    def duration_s(self) -> float:
        """Length of the profile, s."""
        return float(self.time_s[-1])

    def rpm_at(self, t_s: ArrayLike) -> np.ndarray:
        """Pinion speed at times ``t_s`` (s), rev/min."""
        return np.interp(np.asarray(t_s, dtype=float), self.time_s, self.rpm)


@dataclass(frozen=True, eq=False)
class Runup:
    """The record along a speed profile: every field of the core's result (``t``, ``pinion_angle``,
    ``speed_rpm``, ``dte``, ``dmf``, ``contact``, ``events``, ...; see ``gearcore._core.RunupResult``),
    read through ``result``, with the model, the torque (N·m) and the profile."""

    model: Model
    torque: float
    profile: SpeedRamp
    result: _core.RunupResult = field(repr=False)

    def __getattr__(self, name: str) -> Any:
        result = self.__dict__.get("result")
        if result is None or name.startswith("__"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(result, name)

    @property
    def teeth(self) -> tuple[int, int]:
        """(z1, z2)."""
        z = self.model["gear.teeth"]
        return int(z[0]), int(z[1])

    def default_orders(self) -> np.ndarray:
        """Shaft orders 1, 2, 3 and mesh orders 1, 2, 3 (pinion orders z1, 2 z1, 3 z1)."""
        z1 = self.teeth[0]
        return np.array([1.0, 2.0, 3.0, z1, 2.0 * z1, 3.0 * z1])

    def order_tracks(self, orders: ArrayLike | None = None, window_revs: int = 4,
                     samples_per_rev: int = 1024) -> OrderTracks:
        """DTE (rad) order tracks on the computed pinion angle (see :func:`gearcore.signal.order_tracking.track_orders`);
        ``orders`` in pinion orders (default :meth:`default_orders`), ``window_revs`` pinion
        revolutions per window, ``samples_per_rev`` angle samples per revolution."""
        k = self.default_orders() if orders is None else orders
        return track_orders(self.t, self.dte, self.pinion_angle, k, window_revs, None, samples_per_rev)

    def waterfall(self, window_revs: int = 4, samples_per_rev: int = 1024,
                  max_order: float | None = None) -> Waterfall:
        """The DTE (rad) order spectrum of each window against speed: windows of ``window_revs``
        pinion revolutions, ``samples_per_rev`` angle samples per revolution, lines up to
        ``max_order`` (a pinion order; default 3.5 mesh orders)."""
        top = 3.5 * self.teeth[0] if max_order is None else max_order
        return waterfall(self.t, self.dte, self.pinion_angle, window_revs, None, samples_per_rev, top)


def _options(options: dict[str, Any]) -> _core.RunupOptions:
    return _core.RunupOptions(**options)


def simulate_runup(model: Model, ramp: SpeedRamp, torque: float, **options: Any) -> Runup:
    """Simulate ``model`` along the pinion speed profile ``ramp`` (:class:`SpeedRamp`) with pinion
    torque ``torque`` (N·m, > 0) as the load. The integration settles at the first speed, then
    records the whole profile, ``samples_per_mesh`` (default 16) samples per mesh period of the top
    speed (or every ``sample_interval_s`` s). Further settings: ``RUNUP_OPTIONS``. Raises ValueError
    for bad input and ``gearcore.SolverError`` if CVODE fails. The GIL is released meanwhile."""
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
    if not isinstance(ramp, SpeedRamp):
        raise ValueError(f"ramp: expected a gearcore.runup.SpeedRamp, got {type(ramp).__name__}")
    if not (isinstance(torque, (int, float, np.floating, np.integer)) and not isinstance(torque, bool)
            and math.isfinite(torque) and torque > 0):
        raise ValueError(f"torque = {torque!r}: expected a pinion torque > 0 N*m")
    result = _core.simulate_runup(model.config, ramp.time_s.tolist(), ramp.rpm.tolist(), float(torque),
                                  _options(options))
    return Runup(model=model, torque=float(torque), profile=ramp, result=result)


def order_label(order: float, z1: int) -> str:
    """"shaft 2" or "mesh 1" for a pinion ``order`` (dimensionless) of a pinion with ``z1`` teeth."""
    if order > 0 and abs(order / z1 - round(order / z1)) < 1e-9:
        return f"mesh {round(order / z1)}"
    return f"shaft {order:g}"


def window_df(run: Runup, tracks: OrderTracks) -> np.ndarray:
    """The dynamic factor of each tracking window: the largest sampled |DMF| over the window's
    time span, over the static mesh force (dimensionless; from the samples, so at 16 samples a mesh
    period a few per cent below the continuous force's maximum)."""
    t = np.asarray(run.t)
    dmf = np.asarray(run.dmf)
    half = 0.5 * tracks.window_revolutions * 60.0 / tracks.speed_rpm  # half a window, s
    lo = np.searchsorted(t, tracks.time_s - half, side="left")
    hi = np.maximum(np.searchsorted(t, tracks.time_s + half, side="right"), lo + 1)
    return np.array([dmf[a:b].max() for a, b in zip(lo, hi)]) / float(run.smf)


def to_dataset(run: Runup, tracks: OrderTracks, wf: Waterfall) -> xr.Dataset:
    """The run-up as an xarray Dataset: the record on ``time``, the tracks on (``window``,
    ``order``), the waterfall on (``window``, ``line``)."""
    z1 = run.teeth[0]
    labels = [order_label(o, z1) for o in tracks.orders]
    ds = xr.Dataset(
        {
            "pinion_angle": ("time", np.array(run.pinion_angle), {"units": "rad", "long_name": "pinion angle from the marker"}),
            "speed": ("time", np.array(run.speed_rpm), {"units": "rpm", "long_name": "pinion speed"}),
            "dte": ("time", np.array(run.dte), {"units": "rad", "long_name": "dynamic transmission error on the pinion"}),
            "dmf": ("time", np.array(run.dmf), {"units": "N", "long_name": "dynamic mesh force |DMF|"}),
            "contact": ("time", np.array(run.contact), {"long_name": "0 no contact, 1 drive flank, 2 back flank"}),
            "track_speed": ("window", tracks.speed_rpm, {"units": "rpm", "long_name": "mean pinion speed of the window"}),
            "track_time": ("window", tracks.time_s, {"units": "s", "long_name": "centre time of the window"}),
            "track_df": ("window", window_df(run, tracks),
                         {"long_name": "largest sampled |DMF| of the window over the static mesh force"}),
            "track_amplitude": (("window", "order"), tracks.amplitude, {"units": "rad", "long_name": "DTE order amplitude"}),
            "track_phase": (("window", "order"), tracks.phase_rad,
                            {"units": "rad", "long_name": "phase: DTE ~ A sin(order theta + phase)"}),
            "waterfall": (("window", "line"), wf.amplitude, {"units": "rad", "long_name": "DTE order spectrum"}),
        },
        coords={"time": ("time", np.array(run.t), {"units": "s"}),
                "order": ("order", tracks.orders, {"long_name": "pinion order"}),
                "order_label": ("order", np.array(labels)),
                "line": ("line", wf.orders, {"long_name": "pinion order of the waterfall line"})},
    )
    ds.attrs.update({"model": run.model.to_toml(), "model_name": run.model.name, "torque_Nm": run.torque,
                     "profile_time_s": run.profile.time_s, "profile_rpm": run.profile.rpm,
                     "sample_interval_s": float(run.sample_interval_s), "window_revolutions": tracks.window_revolutions,
                     "natural_frequency_hz": float(run.natural_frequency_hz), "teeth": z1,
                     "separations": int(run.separations), "back_impacts": int(run.back_impacts),
                     "max_dmf_N": float(run.max_dmf), "smf_N": float(run.smf)})
    return ds


def write_netcdf(ds: xr.Dataset, path: str | Path) -> None:
    """The dataset as NetCDF-4 (the long record compressed), whole or not at all."""
    enc = {v: {"zlib": True, "complevel": 1} for v in ("pinion_angle", "speed", "dte", "dmf", "contact", "time")}
    with atomic_path(path) as tmp:
        ds.to_netcdf(str(tmp), engine="netcdf4", encoding=enc)


def write_tracks_csv(tracks: OrderTracks, z1: int, path: str | Path, df: np.ndarray | None = None) -> None:
    """One row per window: time (s), speed (rpm), the window's dynamic factor ``df``
    (dimensionless, when given: :func:`window_df`), and the amplitude (rad) and phase (rad) of
    every order; ``z1`` (pinion teeth) names the mesh orders."""
    cols = [tracks.time_s, tracks.speed_rpm]
    header = ["time_s", "speed_rpm"]
    if df is not None:
        cols.append(np.asarray(df, float))
        header.append("df")
    for j, o in enumerate(tracks.orders):
        lab = order_label(o, z1).replace(" ", "")
        cols += [tracks.amplitude[:, j], tracks.phase_rad[:, j]]
        header += [f"amp_{lab}_rad", f"phase_{lab}_rad"]
    data = np.column_stack(cols)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(header), comments="", fmt="%.10g")


__all__ = ["RUNUP_OPTIONS", "Runup", "SpeedRamp", "order_label", "simulate_runup", "to_dataset", "window_df",
           "write_netcdf", "write_tracks_csv"]
