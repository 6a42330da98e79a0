"""Periodic orbits by shooting on the once-per-revolution map, with Floquet multipliers.

Newton on G(y) = P(y) - y, where P is the map over one pinion revolution of the event-located flow
(:mod:`gearcore.dynamics.flow_map`); its Jacobian dP/dy (the monodromy matrix) comes from central
differences of the flow with steps relative to the orbit's state range. The eigenvalues of the
monodromy matrix are the Floquet multipliers: the orbit is stable when all lie inside the unit circle.

The map is always the revolution map. With shaft-order excitation that is the forcing period; for a
model forced only at mesh orders (no shaft-order TE, no effects) the forcing period is the mesh
period and the revolution map is its z1-th iterate: an orbit of period one mesh period is a fixed
point too and its multipliers are the mesh-period multipliers to the power z1 (the same stability;
for odd z1 a multiplier -1 stays -1). ``simulate`` records whole revolutions from a marker, so a
mesh-period map is not offered.
"""
from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import Model
from ..simulate import Response, SolverError
from .flow_map import FlowMap, is_revolution_forced, state_scale


class ShootingError(SolverError):
    """Newton on the revolution map did not converge; ``residual`` is max|P(y) - y| at the best state."""

    def __init__(self, message: str, residual: float = float("nan"), state: np.ndarray | None = None):
        super().__init__(message)
        self.residual = residual
        self.state = state


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit of period one pinion revolution.

    ``state`` is (x, dx/dtau) at the once-per-revolution marker (dimensionless, x = S/B, tau = wn t);
    ``monodromy`` is dP/dy there, ``multipliers`` its eigenvalues by decreasing modulus;
    ``response`` is ``simulate`` over one revolution of the orbit.
    """

    rpm: float                   #: pinion speed, rev/min
    torque: float                #: pinion torque, N m
    param: str                   #: the parameter of ``dstate_dparam``: "rpm", "torque" or a model key
    value: float                 #: its value
    state: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    response: Response = field(repr=False)
    residual: float              #: max |P(y) - y| at ``state`` (dimensionless)
    iterations: int              #: Newton iterations
    dstate_dparam: np.ndarray | None = field(repr=False)   #: dP/dp at ``state`` per unit of ``param`` (or None)
    scale: np.ndarray = field(repr=False)           #: state range over the orbit (FD step scale)
    revolution_forced: bool = True   #: False: forced at mesh orders only (see the module notes)

    @property
    def stable(self) -> bool:
        """All Floquet multipliers strictly inside the unit circle."""
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    @property
    def df(self) -> float:
        """Dynamic factor of the orbit (eq 37)."""
        return self.response.df

    @property
    def dte_ppv(self) -> float:
        """Peak-to-peak DTE of the orbit, rad."""
        return self.response.dte_ppv

    @property
    def contact_events(self) -> int:
        """Contact entries and exits per revolution."""
        return len(self.response.events)

    @property
    def period_s(self) -> float:
        """The orbit's period: one pinion revolution, s."""
        return 1.0 / self.response.shaft_frequency_hz


def floquet_multipliers(monodromy: np.ndarray) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, complex, by decreasing modulus."""
    mu = np.linalg.eigvals(np.asarray(monodromy, float)).astype(complex)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def initial_guess(fmap: FlowMap, value: float, guess: Any) -> np.ndarray:
    """The starting state: a given state or orbit, or the end of a simulation from static equilibrium."""
    if guess is None:
        r = fmap.simulate(value, None)
        fmap.check_state_size(r)
        return np.asarray(r.final_state, float)
    if isinstance(guess, PeriodicOrbit):
        return np.asarray(guess.state, float)
    try:
        y = np.asarray(guess, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"guess: expected a state (x, dx/dtau), a PeriodicOrbit or None, got {guess!r}") from None
    if y.size != fmap.size or not np.all(np.isfinite(y)):
        raise ValueError(f"guess: expected {fmap.size} finite values (x, dx/dtau), got {y.tolist()}")
    return y


#: a residual up to this many times tol is accepted once Newton steps fall below tol (integration noise)
NOISE_FACTOR = 20.0
#: a Newton step this small (dimensionless state) leaves the last monodromy valid at the new state
REUSE_MONODROMY_STEP = 1e-7


def newton(fmap: FlowMap, value: float, y: np.ndarray, tol: float,
           max_iterations: int) -> tuple[np.ndarray, Any, int, np.ndarray | None]:
    """Newton on P(y) - y with a fresh central-difference monodromy each iteration and step halving
    when the residual grows. Returns (state, last MapValue at it, iterations, the last monodromy
    if the last step was below ``REUSE_MONODROMY_STEP``, else None)."""
    current = fmap.evaluate(y, value)
    fmap.check_state_size(current.response)
    residual = float(np.max(np.abs(current.image - y)))
    for it in range(1, max_iterations + 1):
        scale = state_scale(current.response)
        monodromy, _ = fmap.jacobian(y, value, scale, with_param=False)
        step = np.linalg.solve(monodromy - np.eye(fmap.size), -(current.image - y))
        for _halving in range(6):
            trial_y = y + step
            trial = fmap.evaluate(trial_y, value)
            trial_residual = float(np.max(np.abs(trial.image - trial_y)))
            if trial_residual < max(residual, 10 * tol) or _halving == 5:
                break
            step = 0.5 * step
        y, current, residual = trial_y, trial, trial_residual
        small_step = float(np.max(np.abs(step))) <= tol
        if residual <= tol and float(np.max(np.abs(step))) <= 100 * tol or residual <= NOISE_FACTOR * tol and small_step:
            return y, current, it, monodromy if float(np.max(np.abs(step))) <= REUSE_MONODROMY_STEP else None
    raise ShootingError(f"periodic_orbit: no convergence in {max_iterations} Newton iterations at "
                        f"{fmap.param} = {value:g}: residual max|P(y) - y| = {residual:.3e} (tolerance {tol:g}) "
                        f"at y = {y.tolist()}", residual, y)


def periodic_orbit(model: Model, rpm: float, torque: float, guess: Any = None, *, tol: float = 1e-8,
                   max_iterations: int = 12, fd_step: float = 1e-3, rtol: float = 1e-10, atol: float = 1e-12,
                   samples_per_mesh: int = 32, param: str = "rpm", with_param: bool = False,
                   workers: int | None = None,
                   executor: Executor | None = None, **solver: Any) -> PeriodicOrbit:
    """The periodic orbit of ``model`` at ``rpm`` (rev/min) and ``torque`` (N m) near ``guess``.

    ``guess``: (x, dx/dtau) at the once-per-revolution marker, a :class:`PeriodicOrbit`, or None
    (the state reached by ``simulate`` from static equilibrium). Newton on the revolution map stops
    when max|P(y) - y| <= ``tol`` (dimensionless state) and the last step is below 100 ``tol``;
    otherwise :class:`ShootingError` gives the residual. ``fd_step`` is the central-difference step
    relative to the orbit's state range; ``rtol``/``atol`` are CVODE's tolerances (keep them well
    below ``tol`` and ``fd_step``). With ``with_param``, dP/dp in ``param`` ("rpm", "torque" or a
    model key) is evaluated too (for continuation). Independent evaluations run on ``workers`` threads or ``executor``.
    Raises ValueError for bad input, ``SolverError`` if the integration fails.
    """
    for name, v, lo in (("tol", tol, 0.0), ("rtol", rtol, 0.0), ("atol", atol, 0.0)):
        if isinstance(v, bool) or not isinstance(v, float | int) or not v > lo:
            raise ValueError(f"{name}: expected a number > 0, got {v!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    with FlowMap(model, rpm, torque, param, samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol,
                 fd_step=fd_step, workers=workers, executor=executor, **solver) as fmap:
        value = fmap.start_value
        y = initial_guess(fmap, value, guess)
        y, current, iterations, monodromy = newton(fmap, value, y, tol, max_iterations)
        return orbit_at(fmap, value, y, current, iterations, with_param=with_param, monodromy=monodromy)


def orbit_at(fmap: FlowMap, value: float, y: np.ndarray, current: Any, iterations: int, with_param: bool = True,
             monodromy: np.ndarray | None = None) -> PeriodicOrbit:
    """The orbit record at a converged state: monodromy (unless given), dP/dp (``with_param``) and
    the multipliers there."""
    scale = state_scale(current.response)
    dp = None
    if monodromy is None or with_param:
        monodromy, dp = fmap.jacobian(y, value, scale, with_param=with_param)
    model, rpm, torque = fmap.point(value)
    return PeriodicOrbit(rpm=rpm, torque=torque, param=fmap.param, value=float(value), state=np.array(y, float),
                         monodromy=monodromy, multipliers=floquet_multipliers(monodromy),
                         response=current.response, residual=float(np.max(np.abs(current.image - y))),
                         iterations=iterations, dstate_dparam=dp, scale=scale,
                         revolution_forced=is_revolution_forced(model))
