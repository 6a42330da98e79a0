"""The once-per-revolution map of the event-located flow, cut into shooting segments, and the
Jacobians of the segments.

The revolution (z1 mesh periods) is cut at whole mesh periods b_0 = 0 < b_1 < ... < b_m = z1 into
m shooting segments. Segment i maps the state y_i at mesh period b_i to its state P_i(y_i; p) at
b_(i+1), at parameter value p (speed, torque or a numeric model key). Each is one call of the public
:func:`gearcore.simulate`: ``initial_state`` y_i, ``start_mesh_period`` b_i, ``record_mesh_periods``
b_(i+1) - b_i and no transient (``record_from_initial_state``), so the record is the segment and its
``final_state`` is P_i(y_i). The revolution map is P = P_(m-1) o ... o P_0 and its Jacobian (the
monodromy matrix) is the product of the segments' Jacobians.

Multiple shooting (m > 1) solves P_i(y_i) - y_(i+1) = 0 (y_m = y_0) for all segment states at once:
a saddle that expands perturbations by 1e10 per revolution expands them by only 1e10^(1/m) per
segment, so the Newton system stays well conditioned where single shooting (m = 1) cannot hold the
orbit. The work per Jacobian is the same for every m.

The segment Jacobians dP_i/dy come from the variational equations integrated in the core
(``simulate``'s ``state_jacobian``: one evaluation of each segment, at 1.2-2.4 times the CPU
time of a plain one, which is also the segment's value), dP_i/dp by a difference in the parameter;
or, with ``jacobian_method="differences"``, all columns by finite differences (2 n evaluations of
every segment by central differences; n by forward differences from the segments' values).
"""
from __future__ import annotations

import os
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _core
from ..model import Model
from ..simulate import SOLVER_OPTIONS, Response, simulate

#: solver settings the map fixes (a segment from a given state, nothing re-recorded)
MAP_SOLVER_SETTINGS: dict[str, Any] = dict(record_from_initial_state=True, max_extra_revolutions=0)
#: options the map sets per segment
SEGMENT_SETTINGS = ("initial_state", "start_mesh_period", "record_mesh_periods", "revolutions")
OPERATING_PARAMETERS = ("rpm", "torque")
#: default number of shooting segments per revolution
DEFAULT_SEGMENTS = 16
#: forward differences' steps relative to central differences' (see FlowMap.steps)
FORWARD_STEP_RATIO = 0.1
#: how the segment Jacobians' state columns are evaluated ("auto": variational where the model's
#: flow has a state Jacobian, see ``gearcore._core.state_jacobian_obstacle``, else differences)
JACOBIAN_METHODS = ("auto", "variational", "differences")
#: the variational equations' tolerance (``state_jacobian_rtol``) in units of the segments' rtol:
#: measured on the issue's case (n = 1, 800-1800 rpm, 4 mesh periods, rtol 1e-10), 100 gives
#: errors of 1e-5 to 1.2e-4 (relative, against rtol 1e-13) at 1.4-1.5 times a plain segment's CPU
#: time; 10: 5e-6 to 2e-5 at 1.6-1.7 times; outside the error test 5e-4 to 4e-3 (docs/folds.md)
VARIATIONAL_RTOL_FACTOR = 100.0
#: a shooting segment's CVODE step budget per second of simulated time (unless ``max_steps`` is
#: given): the orbits of the issue's frequency response take 4e5 (median) to 1.2e6 steps per second
#: with the variational equations (500-1430 per mesh period at 800-1400 rpm); a segment that
#: chatters at a backlash boundary would otherwise run to the simulation's own budget (2e7 steps,
#: ~30 s of CPU) before it fails
SEGMENT_MAX_STEPS_PER_SECOND = 2e7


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


def resolve_jacobian_method(model: Model, jacobian_method: str) -> str:
    """"variational" or "differences" for ``jacobian_method`` (one of ``JACOBIAN_METHODS``) on
    ``model``: "auto" is variational where the model's flow has a state Jacobian; ValueError for an
    unknown method or "variational" where it has none (naming the model key why)."""
    if jacobian_method not in JACOBIAN_METHODS:
        raise ValueError(f"jacobian_method: expected one of {', '.join(JACOBIAN_METHODS)}, got {jacobian_method!r}")
    obstacle = _core.state_jacobian_obstacle(model.config) if jacobian_method != "differences" else ""
    if obstacle and jacobian_method == "variational":
        raise ValueError(f"jacobian_method 'variational': not available for model {model.name!r}: {obstacle}")
    return "differences" if obstacle or jacobian_method == "differences" else "variational"


def variational_parameter(model: Model, param: str, jacobian_method: str = "auto") -> bool:
    """True when the shooting map of ``model`` with ``jacobian_method`` gives dP_i/d``param`` from
    the variational equations, with no evaluation of its own: the state columns are variational,
    the parameter is the speed or the torque and the model's damping is not reset at impacts (the
    core carries no parameter sensitivity through the entry velocities)."""
    return _parameter_in_core(model, param, resolve_jacobian_method(model, jacobian_method))


def _parameter_in_core(model: Model, param: str, resolved_method: str) -> bool:
    return (resolved_method == "variational" and param in OPERATING_PARAMETERS
            and model.entries.get("contact.damping_velocity", "continuous") != "impact")


def is_revolution_forced(model: Model) -> bool:
    """True when the excitation repeats only once per revolution (shaft-order TE or an effect),
    False when it repeats every mesh period."""
    entries = model.entries
    if any(abs(float(h)) > 0 for h in entries.get("te.shaft_orders_rad", [0.0])[1:]):
        return True
    return any(k.startswith("effects.") and not k.startswith("effects.shaft_compliance.") for k in entries)


def segment_boundaries(pinion_teeth: int, segments: int) -> np.ndarray:
    """Mesh periods b_0 = 0 < ... < b_m = z1 cutting the revolution into ``segments`` nearly equal parts."""
    if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or not 1 <= segments <= pinion_teeth:
        raise ValueError(f"segments: expected an integer in 1..{pinion_teeth} (the pinion's teeth: mesh periods "
                         f"per revolution), got {segments!r}")
    return np.round(np.linspace(0, pinion_teeth, int(segments) + 1)).astype(int)


@dataclass(frozen=True)
class MapValue:
    """One evaluation of a segment: its end state P_i(y) (dimensionless) and the simulation whose
    record is the segment."""

    image: np.ndarray
    response: Response
    state_jacobian: np.ndarray | None = None  #: dP_i/dy (n x n) where evaluated with it
    param_derivative: np.ndarray | None = None  #: dP_i/dp (n; per unit of p) where the core gave it


class FlowMap:
    """The segment maps P_i(y; p) at fixed other settings, with their Jacobians, evaluated in
    parallel.

    ``rpm`` (rev/min) and ``torque`` (N m) are the operating point; the value of ``param`` given
    to :meth:`evaluate` replaces the one they (or the model) hold. ``segments`` shooting segments
    per revolution (1: single shooting). ``rtol``/``atol`` are CVODE's tolerances on the
    dimensionless state. ``fd_step`` is the finite-difference step relative to the state scale:
    small, because near grazing the map is not smooth on the scale of 1e-3 of the orbit's range (at
    1069.8 rpm on the issue's case, n = 1, a step of 6e-4 in x changes the contact events and
    dP/dx by a factor 150; steps of 6e-5 and 6e-6 agree within 4 %), and large against the map's
    noise (~5e-10 at rtol 1e-10: 1e-5 gives errors of 1e-3 per column where dx/dtau spans 0.01).
    ``jacobian_method``: "variational" (dP_i/dy from the variational equations; ``fd_step`` then
    only matters for finite differences), "differences" (finite differences) or "auto" (the
    default: variational where the model's vector field allows them, else differences).
    """

    def __init__(self, model: Model, rpm: float, torque: float, param: str = "rpm", *,
                 segments: int = DEFAULT_SEGMENTS, samples_per_mesh: int = 32, rtol: float = 1e-10,
                 atol: float = 1e-12, fd_step: float = 1e-4, workers: int | None = None,
                 executor: Executor | None = None, jacobian_method: str = "auto", **solver: Any):
        if not isinstance(model, Model):
            raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
        check_parameter(model, param)
        for name in solver:
            if name in MAP_SOLVER_SETTINGS or name in SEGMENT_SETTINGS:
                raise ValueError(f"{name}: set by the shooting map itself, not a free option here")
            if name not in SOLVER_OPTIONS:
                raise ValueError(f"unknown solver option {name!r}; known: {', '.join(SOLVER_OPTIONS)}")
        if not (isinstance(fd_step, float | int) and 0 < fd_step < 0.1):
            raise ValueError(f"fd_step: expected a relative step in (0, 0.1), got {fd_step!r}")
        self.jacobian_method = resolve_jacobian_method(model, jacobian_method)
        self.model, self.rpm, self.torque, self.param = model, float(rpm), float(torque), param
        self.fd_step = float(fd_step)
        self.boundaries = segment_boundaries(int(model["gear.teeth"][0]), segments)
        self.segments = self.boundaries.size - 1
        self.sim: dict[str, Any] = dict(samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol, **solver,
                                        **MAP_SOLVER_SETTINGS)
        self.size = 0  # states per segment: set from the first simulation (2, or 4 with shaft compliance)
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

    def settle(self, value: float, **overrides: Any) -> Response:
        """``simulate`` at parameter ``value`` from static equilibrium with the core's own transient;
        sets the state size."""
        model, rpm, torque = self.point(value)
        kw = {k: v for k, v in self.sim.items() if k not in MAP_SOLVER_SETTINGS}
        kw.update(overrides)
        r = simulate(model, rpm, torque, **kw)
        self.size = np.asarray(r.final_state).size
        return r

    def settings(self, tolerance_factor: float = 1.0) -> dict[str, Any]:
        """The segments' solver settings, CVODE's tolerances times ``tolerance_factor`` (dimensionless)."""
        return dict(self.sim, rtol=self.sim["rtol"] * tolerance_factor, atol=self.sim["atol"] * tolerance_factor)

    @property
    def variational(self) -> bool:
        """True when the state columns of the Jacobians come from the variational equations."""
        return self.jacobian_method == "variational"

    @property
    def variational_param(self) -> bool:
        """True when dP_i/dp comes from the variational equations too (:func:`variational_parameter`)."""
        return _parameter_in_core(self.model, self.param, self.jacobian_method)

    def start_mesh_period(self, i: int) -> int:
        """The mesh period (from the marker) at which segment i starts."""
        return int(self.boundaries[i])

    def evaluate_segment(self, i: int, state: np.ndarray, value: float, tolerance_factor: float = 1.0,
                         with_jacobian: bool = False) -> MapValue:
        """P_i(state) at parameter ``value``, CVODE's tolerances times ``tolerance_factor`` (dimensionless);
        ``with_jacobian``: with dP_i/dy from the variational equations."""
        model, rpm, torque = self.point(value)
        b = self.boundaries
        settings = self.settings(tolerance_factor)
        duration_s = int(b[i + 1] - b[i]) * 60.0 / (rpm * int(model["gear.teeth"][0]))
        settings.setdefault("max_steps", max(int(SEGMENT_MAX_STEPS_PER_SECOND * duration_s), 10000))
        if with_jacobian:
            settings.update(state_jacobian=True, state_jacobian_rtol=VARIATIONAL_RTOL_FACTOR * settings["rtol"])
            if self.variational_param:
                settings.update(parameter_sensitivity=self.param)
        r = simulate(model, rpm, torque, initial_state=[float(v) for v in state],
                     start_mesh_period=self.start_mesh_period(i), record_mesh_periods=int(b[i + 1] - b[i]), **settings)
        if np.isnan(r.periodicity_residual):
            raise ValueError(f"model {self.model.name!r} is not periodic over a pinion revolution (a torque ripple "
                             "fixed in Hz?): it has no periodic orbit to shoot for")
        image = np.asarray(r.final_state, float).copy()
        phi = np.array(r.final_state_jacobian, float).reshape(image.size, image.size) if with_jacobian else None
        dp = np.array(r.final_state_parameter_derivative, float) if with_jacobian and self.variational_param else None
        return MapValue(image, r, phi, dp)

    def evaluate(self, states: np.ndarray, value: float, tolerance_factor: float = 1.0,
                 with_jacobian: bool = False) -> list[MapValue]:
        """Every segment from its state (``states``: m x n), in parallel; ``tolerance_factor``
        (dimensionless) and ``with_jacobian``: as in :meth:`evaluate_segment` (``with_jacobian``
        only where the map's Jacobians are variational)."""
        jac = with_jacobian and self.variational
        jobs = [self.pool.submit(self.evaluate_segment, i, states[i], value, tolerance_factor, jac)
                for i in range(self.segments)]
        return [j.result() for j in jobs]

    def chain(self, state: np.ndarray, value: float) -> tuple[np.ndarray, list[MapValue]]:
        """The segment states of the trajectory from ``state`` at the marker (one revolution,
        segment after segment) and the segments' values; the last image is P(state)."""
        states, values = [np.asarray(state, float)], []
        for i in range(self.segments):
            values.append(self.evaluate_segment(i, states[-1], value))
            states.append(values[-1].image)
        self.size = states[0].size
        return np.array(states[:-1]), values

    def steps(self, value: float, scale: np.ndarray, forward: bool = False) -> tuple[np.ndarray, float]:
        """The finite-difference steps at parameter ``value`` (its unit): ``fd_step`` times the
        state scale ``scale`` (dimensionless) for the states; 1e-4 |p| for the parameter (a parameter
        step as large as the state's would straddle the steep ends of branches); with ``forward`` a
        tenth of each, for forward differences, whose error is first order in the step (on the
        issue's saddles: 1.5-5e-2 relative at the central steps, 1.6-6e-3 at a tenth, below which
        the map's noise takes over)."""
        f = FORWARD_STEP_RATIO if forward else 1.0
        return f * self.fd_step * np.asarray(scale, float), f * 1e-4 * max(abs(value), 1e-6)

    def shifted_images(self, states: np.ndarray, value: float, signs: tuple[float, ...], state_steps: np.ndarray,
                       param_step: float, with_param: bool = True) -> np.ndarray:
        """P_i with segment i's state moved by each sign times ``state_steps`` in each state in turn
        (dimensionless), then (``with_param``) with the parameter moved by ``param_step`` (its unit):
        len(signs) x m x (n [+ 1]) x n images, all the evaluations in parallel."""
        m, n = self.segments, self.size
        jobs = []
        for sign in signs:
            for i in range(m):
                for j in range(n):
                    y = np.array(states[i], float)
                    y[j] += sign * state_steps[j]
                    jobs.append(self.pool.submit(self.evaluate_segment, i, y, value))
                if with_param:
                    jobs.append(self.pool.submit(self.evaluate_segment, i, np.array(states[i], float),
                                                 value + sign * param_step))
        return np.array([j.result().image for j in jobs]).reshape(len(signs), m, n + int(with_param), n)

    def jacobian(self, states: np.ndarray, value: float, scale: np.ndarray, with_param: bool = True,
                 base: list[MapValue] | None = None, central: bool | None = None
                 ) -> tuple[np.ndarray, np.ndarray | None]:
        """(dP_i/dy, dP_i/dp) of every segment at its state (m x n x n and m x n); dP_i/dp is None
        unless ``with_param``. ``base``: the segments' values at ``states`` (or None); ``central``
        (default: without ``base``): differences central, else forward from ``base``, with the
        steps of :meth:`steps`. ``scale``: the state scale (dimensionless).

        Variational (the map's default): dP_i/dy from ``base`` where it holds them, else from one
        evaluation of every segment with the variational equations; dP_i/dp with them where the
        parameter is the speed or the torque (:attr:`variational_param`), else by a difference (m
        evaluations forward, 2 m central). By differences: 2 m n (+ 2 m) evaluations central,
        m n (+ m) forward. All in parallel."""
        forward = base is not None if central is None else not central
        if forward and base is None:
            raise ValueError("jacobian: forward differences need the segments' values at the states (base)")
        if self.variational:
            return self._variational_jacobian(states, value, scale, with_param, base, forward)
        hy, hp = self.steps(value, scale, forward)
        n = self.size
        h = np.append(hy, hp)[: n + int(with_param)][None, :, None]
        images = self.shifted_images(states, value, (1.0,) if forward else (1.0, -1.0), hy, hp, with_param)
        if forward:
            diff = (images[0] - np.array([v.image for v in base])[:, None, :]) / h
        else:
            diff = (images[0] - images[1]) / (2.0 * h)
        dy = diff[:, :n, :].transpose(0, 2, 1)  # dy[i, :, j]: the change of the image per unit of y_j
        return np.ascontiguousarray(dy), (np.ascontiguousarray(diff[:, n, :]) if with_param else None)

    def _variational_jacobian(self, states: np.ndarray, value: float, scale: np.ndarray, with_param: bool,
                              base: list[MapValue] | None, forward: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`jacobian` with dP_i/dy from the variational equations."""
        in_core = with_param and self.variational_param
        held = base is not None and all(v.state_jacobian is not None and (v.param_derivative is not None or not in_core)
                                        for v in base)
        _, hp = self.steps(value, scale, forward)
        jobs = []
        if not held:
            jobs.append(("phi", [self.pool.submit(self.evaluate_segment, i, states[i], value, 1.0, True)
                                 for i in range(self.segments)]))
        if with_param and not in_core:
            for name, sign in (("plus", 1.0),) + ((("minus", -1.0),) if not forward else ()):
                jobs.append((name, [self.pool.submit(self.evaluate_segment, i, states[i], value + sign * hp)
                                    for i in range(self.segments)]))
        done = {name: [j.result() for j in js] for name, js in jobs}
        with_phi = base if held else done["phi"]
        n = self.size
        dy = np.array([v.state_jacobian for v in with_phi]).reshape(self.segments, n, n)
        if not with_param:
            return dy, None
        if in_core:
            return dy, np.array([v.param_derivative for v in with_phi])
        plus = np.array([v.image for v in done["plus"]])
        if forward:
            minus, h = np.array([v.image for v in base]), hp
        else:
            minus, h = np.array([v.image for v in done["minus"]]), 2.0 * hp
        return dy, np.ascontiguousarray((plus - minus) / h)


def residual(states: np.ndarray, values: list[MapValue]) -> np.ndarray:
    """The continuity conditions P_i(y_i) - y_(i+1) (y_m = y_0), m x n."""
    return np.array([v.image for v in values]) - np.roll(states, -1, axis=0)


def shooting_matrix(blocks: np.ndarray) -> np.ndarray:
    """d(residual)/d(states) (m n x m n): the segment Jacobians on the block diagonal and -I on the
    block super-diagonal (wrapping round: the last segment ends at the first state)."""
    m, n, _ = blocks.shape
    a = np.zeros((m * n, m * n))
    for i in range(m):
        a[i * n:(i + 1) * n, i * n:(i + 1) * n] += blocks[i]
        k = (i + 1) % m
        a[i * n:(i + 1) * n, k * n:(k + 1) * n] -= np.eye(n)
    return a


def monodromy(blocks: np.ndarray) -> np.ndarray:
    """The revolution map's Jacobian: the product of the segments' Jacobians, last segment first."""
    out = np.eye(blocks.shape[1])
    for b in blocks:
        out = b @ out
    return out


def state_scale(responses: list[Response], size: int, floor: float = 1e-2) -> np.ndarray:
    """The scale of each state over the orbit's segments: the range of x and dx/dtau, at least
    ``floor`` (dimensionless); further states (the shaft twist and its rate, which the record does
    not sample) get the range of their values at the segment ends, at least ``floor``."""
    x = np.concatenate([r.x for r in responses])
    v = np.concatenate([r.dx_dtau for r in responses])
    scale = [max(float(np.ptp(x)), floor), max(float(np.ptp(v)), floor)]
    if size > 2:
        ends = np.array([np.asarray(r.final_state, float) for r in responses])
        scale += [max(float(np.ptp(ends[:, j])), floor) for j in range(2, size)]
    return np.array(scale)
