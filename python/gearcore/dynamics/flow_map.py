"""The once-per-revolution map of the event-located flow and its finite-difference Jacobian.

The map P(y; p) takes the state y at a once-per-revolution marker to the state one pinion revolution
later, at parameter value p (speed, torque or a numeric model key). It is evaluated through the
public :func:`gearcore.simulate` only: ``initial_state`` is the state at a marker and the transient is
skipped (``record_from_initial_state``), so the record starts at the given state and its ``final_state``, one revolution later, is
P(y); at a fixed point the record is the periodic orbit itself.
"""
from __future__ import annotations

import os
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model import Model
from ..simulate import SOLVER_OPTIONS, Response, simulate

#: solver settings the map fixes (a map over exactly one transient revolution, nothing re-recorded)
MAP_SOLVER_SETTINGS: dict[str, Any] = dict(revolutions=1, record_from_initial_state=True, max_extra_revolutions=0)
OPERATING_PARAMETERS = ("rpm", "torque")


def check_parameter(model: Model, param: str) -> None:
    """``param`` must be "rpm", "torque" or a numeric scalar model key."""
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
    if not isinstance(param, str) or not param:
        raise ValueError(f"param: expected 'rpm', 'torque' or a dotted model key, got {param!r}")
    if param in OPERATING_PARAMETERS:
        return
    entries = model.entries
    if param not in entries:
        raise ValueError(f"param {param!r}: not set in model {model.name!r}; continuation needs a numeric key "
                         "that the model sets (e.g. mesh.damping_ratio), or 'rpm' / 'torque'")
    value = entries[param]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"param {param!r}: expected a key with a single numeric value, "
                         f"the model has {value!r}")


def is_revolution_forced(model: Model) -> bool:
    """True when the excitation repeats only once per revolution (shaft-order TE or an effect),
    False when it repeats every mesh period."""
    entries = model.entries
    if any(abs(float(h)) > 0 for h in entries.get("te.shaft_orders_rad", [0.0])[1:]):
        return True
    return any(k.startswith("effects.") and not k.startswith("effects.shaft_compliance.") for k in entries)


@dataclass(frozen=True)
class MapValue:
    """One evaluation of the map: P(y) (dimensionless state), and the simulation whose record is
    the revolution after it."""

    image: np.ndarray
    response: Response


class FlowMap:
    """P(y; p) at fixed other settings, with a central-difference Jacobian evaluated in parallel.

    ``rpm`` (rev/min) and ``torque`` (N m) are the operating point; the value of ``param`` given
    to :meth:`evaluate` replaces the one they (or the model) hold. ``rtol``/``atol`` are CVODE's
    tolerances on the dimensionless state. ``fd_step`` is the finite-difference step relative to
    the state scale (and to the parameter's magnitude).
    """

    def __init__(self, model: Model, rpm: float, torque: float, param: str = "rpm", *,
                 samples_per_mesh: int = 32, rtol: float = 1e-10, atol: float = 1e-12, fd_step: float = 1e-3,
                 workers: int | None = None, executor: Executor | None = None, **solver: Any):
        if not isinstance(model, Model):
            raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
        check_parameter(model, param)
        for name in solver:
            if name in MAP_SOLVER_SETTINGS or name == "initial_state":
                raise ValueError(f"{name}: set by the shooting map itself, not a free option here")
            if name not in SOLVER_OPTIONS:
                raise ValueError(f"unknown solver option {name!r}; known: {', '.join(SOLVER_OPTIONS)}")
        if not (isinstance(fd_step, float | int) and 0 < fd_step < 0.1):
            raise ValueError(f"fd_step: expected a relative step in (0, 0.1), got {fd_step!r}")
        self.model, self.rpm, self.torque, self.param = model, float(rpm), float(torque), param
        self.fd_step = float(fd_step)
        self.sim: dict[str, Any] = dict(samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol, **solver,
                                        **MAP_SOLVER_SETTINGS)
        self.size = 2
        self._own_pool = executor is None
        self.pool = executor or ThreadPoolExecutor(max_workers=workers or min(os.cpu_count() or 1, 8))

    def close(self) -> None:
        if self._own_pool:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "FlowMap":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def start_value(self) -> float:
        """The parameter's value at the operating point given to the constructor."""
        if self.param == "rpm":
            return self.rpm
        if self.param == "torque":
            return self.torque
        return float(self.model[self.param])

    def point(self, value: float) -> tuple[Model, float, float]:
        """(model, rpm, torque) with the parameter at ``value``."""
        if self.param == "rpm":
            return self.model, float(value), self.torque
        if self.param == "torque":
            return self.model, self.rpm, float(value)
        return self.model.with_overrides({self.param: float(value)}), self.rpm, self.torque

    def simulate(self, value: float, state: np.ndarray | None = None, **overrides: Any) -> Response:
        """``simulate`` at parameter ``value``: from ``state`` at a marker with the map's settings,
        or (state None) from static equilibrium with the core's own transient and ``overrides``."""
        model, rpm, torque = self.point(value)
        if state is None:
            kw = {k: v for k, v in self.sim.items() if k not in MAP_SOLVER_SETTINGS}
            kw.update(overrides)
            return simulate(model, rpm, torque, **kw)
        return simulate(model, rpm, torque, initial_state=[float(v) for v in state], **self.sim)

    def evaluate(self, state: np.ndarray, value: float) -> MapValue:
        """P(state) at parameter ``value``."""
        r = self.simulate(value, state)
        if np.isnan(r.periodicity_residual):
            raise ValueError(f"model {self.model.name!r} is not periodic over a pinion revolution (a torque ripple "
                             "fixed in Hz?): it has no periodic orbit to shoot for")
        return MapValue(np.asarray(r.final_state, float)[:self.size].copy(), r)

    def check_state_size(self, response: Response) -> None:
        if np.asarray(response.final_state).size != self.size:
            raise ValueError(
                f"model {self.model.name!r} has {np.asarray(response.final_state).size} state variables "
                "(shaft compliance); the shooting map needs the full state one revolution after a given one, "
                "which simulate gives only for the two mesh states (x, dx/dtau) of the record's first sample")

    def steps(self, state: np.ndarray, value: float, scale: np.ndarray) -> tuple[np.ndarray, float]:
        """Finite-difference steps: ``fd_step`` times the state scale; 1e-4 |p| for the parameter
        (a parameter step as large as the state's would straddle the steep ends of branches)."""
        return self.fd_step * np.asarray(scale, float), 1e-4 * max(abs(value), 1e-6)

    def jacobian(self, state: np.ndarray, value: float, scale: np.ndarray,
                 with_param: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """(dP/dy, dP/dp) at (state, value) by central differences, the 2 n (+ 2) evaluations in
        parallel; dP/dp is None unless ``with_param``."""
        hy, hp = self.steps(state, value, scale)
        jobs = []
        for i in range(self.size):
            for sign in (1.0, -1.0):
                y = np.array(state, float)
                y[i] += sign * hy[i]
                jobs.append(self.pool.submit(self.evaluate, y, value))
        if with_param:
            for sign in (1.0, -1.0):
                jobs.append(self.pool.submit(self.evaluate, np.array(state, float), value + sign * hp))
        images = [j.result().image for j in jobs]
        dy = np.column_stack([(images[2 * i] - images[2 * i + 1]) / (2.0 * hy[i]) for i in range(self.size)])
        dp = (images[-2] - images[-1]) / (2.0 * hp) if with_param else None
        return dy, dp


def state_scale(response: Response, floor: float = 1e-2) -> np.ndarray:
    """The scale of each mesh state over a record: its range, at least ``floor`` (dimensionless)."""
    return np.array([max(float(np.ptp(response.x)), floor), max(float(np.ptp(response.dx_dtau)), floor)])
