"""Periodic orbits by multiple shooting on the once-per-revolution map, with Floquet multipliers.

Newton on the continuity conditions P_i(y_i) - y_(i+1) = 0 of m shooting segments of the revolution
(:mod:`gearcore.dynamics.flow_map`; m = 1 is single shooting on P(y) - y), with the segments'
Jacobians from central differences of the flow with steps relative to the orbit's state range. Their
product is the monodromy matrix, whose eigenvalues are the Floquet multipliers: the orbit is stable
when all lie inside the unit circle. The orbit's record (DF, DTE, contact events) is the union of
the segments' records, each integrated from its own state, so an unstable orbit's record does not
drift off it as one revolution integrated from the marker state would.

The map is always the revolution map. With shaft-order excitation that is the forcing period; for a
model forced only at mesh orders (no shaft-order TE, no effects) the forcing period is the mesh
period and the revolution map is its z1-th iterate: an orbit of period one mesh period is a fixed
point too and its multipliers are the mesh-period multipliers to the power z1 (the same stability;
for odd z1 a multiplier -1 stays -1).
"""
from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import Model
from ..simulate import Response, SolverError
from .flow_map import (DEFAULT_SEGMENTS, FlowMap, MapValue, is_revolution_forced, monodromy, residual,
                       shooting_matrix, state_scale)


class ShootingError(SolverError):
    """Newton on the revolution map did not converge; ``residual`` is max|P(y) - y| at the best
    state (dimensionless), ``state`` that best state (dimensionless, x = S/B and dx/dtau)."""

    def __init__(self, message: str, residual: float = float("nan"), state: np.ndarray | None = None):
        super().__init__(message)
        self.residual = residual
        self.state = state


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit of period one pinion revolution.

    ``state`` is (x, dx/dtau) at the once-per-revolution marker (dimensionless, x = S/B, tau = wn t;
    four values with shaft compliance); ``segment_states`` the states at the starts of the shooting
    segments (the first is ``state``); ``monodromy`` is dP/dy at the marker (dimensionless);
    ``multipliers`` its eigenvalues by decreasing modulus (dimensionless); ``segments`` the simulations of the shooting segments, whose
    records together are the orbit over one revolution.
    """

    rpm: float                   #: pinion speed, rev/min
    torque: float                #: pinion torque, N m
    param: str                   #: the parameter of ``dstate_dparam``: "rpm", "torque" or a model key
    value: float                 #: its value
    state: np.ndarray
    monodromy: np.ndarray
    multipliers: np.ndarray
    segments: tuple[Response, ...] = field(repr=False)
    residual: float              #: max |P_i(y_i) - y_(i+1)| over the segments (dimensionless)
    iterations: int              #: Newton iterations
    segment_states: np.ndarray = field(repr=False)      #: m x n states at the segment starts
    segment_jacobians: np.ndarray = field(repr=False)   #: m x n x n: dP_i/dy_i
    segment_dparam: np.ndarray | None = field(repr=False)   #: m x n: dP_i/dp per unit of ``param`` (or None)
    boundaries: np.ndarray = field(repr=False)          #: segment starts and end, in mesh periods
    scale: np.ndarray = field(repr=False)               #: state range over the orbit (FD step scale)
    revolution_forced: bool = True   #: False: forced at mesh orders only (see the module notes)

    @property
    def stable(self) -> bool:
        """All Floquet multipliers strictly inside the unit circle."""
        return bool(np.max(np.abs(self.multipliers)) < 1.0)

    @property
    def df(self) -> float:
        """Dynamic factor of the orbit (eq 37): the largest of the segments'."""
        return max(float(r.df) for r in self.segments)

    @property
    def dte(self) -> np.ndarray:
        """DTE over the revolution (the segments' samples in order), rad."""
        return np.concatenate([r.dte for r in self.segments])

    @property
    def dte_ppv(self) -> float:
        """Peak-to-peak DTE of the orbit, rad."""
        return float(np.ptp(self.dte))

    @property
    def dte_rms(self) -> float:
        """RMS of the DTE about its mean, rad."""
        return float(np.std(self.dte))

    @property
    def contact_events(self) -> int:
        """Contact entries and exits per revolution."""
        return sum(len(r.events) for r in self.segments)

    @property
    def separations(self) -> int:
        """Drive-flank exits per revolution."""
        return sum(int(r.separations) for r in self.segments)

    @property
    def back_impacts(self) -> int:
        """Back-flank entries per revolution."""
        return sum(int(r.back_impacts) for r in self.segments)

    @property
    def contact_class(self) -> str:
        """The worst of the segments' contact classes ("no_loss", "drive_separation", "double_sided")."""
        classes = {r.contact_class for r in self.segments}
        return next(c for c in ("double_sided", "drive_separation", "no_loss") if c in classes)

    @property
    def period_s(self) -> float:
        """The orbit's period: one pinion revolution, s."""
        return 1.0 / self.segments[0].shaft_frequency_hz

    @property
    def dstate_dparam(self) -> np.ndarray | None:
        """dP/dp of the revolution map at the marker (chained through the segments), or None."""
        if self.segment_dparam is None:
            return None
        d = np.zeros(self.state.size)
        for jac, dp in zip(self.segment_jacobians, self.segment_dparam):
            d = jac @ d + dp
        return d


def floquet_multipliers(monodromy_matrix: np.ndarray, segment_jacobians: np.ndarray | None = None) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, complex, by decreasing modulus.

    ``monodromy_matrix``: dP/dy of the map over the period (dimensionless, on the dimensionless
    state); ``segment_jacobians``: the m x n x n Jacobians dP_i/dy_i of its shooting segments
    (dimensionless), or None.

    With the segment Jacobians of a two-state orbit, a pair of real multipliers is (mu1, det / mu1)
    with det the product of the segments' determinants: the product matrix of a saddle that expands
    1e19 per revolution holds its small multiplier only as rounding noise."""
    mu = np.linalg.eigvals(np.asarray(monodromy_matrix, float)).astype(complex)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    if segment_jacobians is not None and mu.size == 2 and np.all(mu.imag == 0) and mu[0] != 0:
        det = float(np.prod([np.linalg.det(j) for j in segment_jacobians]))
        mu[1] = det / mu[0].real
    return mu


def initial_states(fmap: FlowMap, value: float, guess: Any) -> np.ndarray:
    """The starting segment states (m x n): a given orbit or m x n states, or the segments of the
    revolution from a given marker state or from the end of a simulation from static equilibrium."""
    if isinstance(guess, PeriodicOrbit):
        guess = guess.segment_states
    if guess is None:
        y = np.asarray(fmap.settle(value).final_state, float)
    else:
        try:
            y = np.asarray(guess, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"guess: expected a state (x, dx/dtau), segment states, a PeriodicOrbit or None, "
                             f"got {guess!r}") from None
        if not np.all(np.isfinite(y)) or y.ndim not in (1, 2):
            raise ValueError(f"guess: expected finite values (x, dx/dtau) or m x n segment states, got {y.tolist()}")
        if y.ndim == 2:
            if y.shape[0] != fmap.segments:
                raise ValueError(f"guess: {y.shape[0]} segment states for {fmap.segments} shooting segments")
            fmap.size = y.shape[1]
            return y
    return fmap.chain(y, value)[0]


#: a residual up to this many times tol is accepted once Newton steps fall below tol (integration noise)
NOISE_FACTOR = 20.0
#: a Newton step this small (dimensionless state) leaves the last Jacobians valid at the new states
REUSE_JACOBIAN_STEP = 1e-7


@dataclass
class Solution:
    """Newton's result: the segment states, their map values, the iterations, and the last
    segment Jacobians (and dP_i/dp) when still valid at the states (else None)."""

    states: np.ndarray
    values: list[MapValue]
    iterations: int
    blocks: np.ndarray | None
    dparam: np.ndarray | None = None


def newton(fmap: FlowMap, value: float, states: np.ndarray, tol: float, max_iterations: int, *,
           accept_start: bool = False) -> Solution:
    """Newton on the continuity conditions with fresh segment Jacobians each iteration (variational
    from the evaluations themselves, or by central differences) and step halving when the
    residual grows. With ``accept_start`` the start itself is the orbit where its residual and the
    Newton step from it are both within ``tol`` (dimensionless state): it then lies within about
    ``tol`` of the orbit, and the step's evaluation is saved (a start predicted to first order
    from a neighbouring orbit a few hundredths of a rev/min away)."""
    current = fmap.evaluate(states, value, with_jacobian=True)
    r = residual(states, current)
    norm = float(np.max(np.abs(r)))
    m, n = states.shape
    for it in range(1, max_iterations + 1):
        blocks, _ = fmap.jacobian(states, value, state_scale([v.response for v in current], n), with_param=False,
                                  base=current, central=True)
        try:
            step = np.linalg.solve(shooting_matrix(blocks), -r.reshape(-1)).reshape(m, n)
        except np.linalg.LinAlgError:  # a multiplier exactly 1 (e.g. in free flight throughout): no isolated orbit
            raise ShootingError(f"periodic_orbit: singular shooting matrix at {fmap.param} = {value:g} (residual "
                                f"{norm:.3e}) at y = {states[0].tolist()}", norm, states[0]) from None
        if accept_start and it == 1 and norm <= tol and float(np.max(np.abs(step))) <= tol:
            return Solution(states, current, 0, blocks)
        for halving in range(6):
            trial_states = states + step
            trial = fmap.evaluate(trial_states, value, with_jacobian=True)
            trial_r = residual(trial_states, trial)
            trial_norm = float(np.max(np.abs(trial_r)))
            if trial_norm < max(norm, 10 * tol) or halving == 5:
                break
            step = 0.5 * step
        states, current, r, norm = trial_states, trial, trial_r, trial_norm
        step_size = float(np.max(np.abs(step)))
        if norm <= tol and step_size <= 100 * tol or norm <= NOISE_FACTOR * tol and step_size <= tol:
            return Solution(states, current, it, blocks if step_size <= REUSE_JACOBIAN_STEP else None)
    raise ShootingError(f"periodic_orbit: no convergence in {max_iterations} Newton iterations at "
                        f"{fmap.param} = {value:g}: residual max|P_i(y_i) - y_(i+1)| = {norm:.3e} (tolerance {tol:g}) "
                        f"at y = {states[0].tolist()}", norm, states[0])


def periodic_orbit(model: Model, rpm: float, torque: float, guess: Any = None, *, tol: float = 1e-8,
                   max_iterations: int = 12, segments: int = DEFAULT_SEGMENTS, fd_step: float = 1e-4,
                   rtol: float = 1e-10, atol: float = 1e-12, samples_per_mesh: int = 32, param: str = "rpm",
                   with_param: bool = False, accept_start: bool = False, workers: int | None = None,
                   executor: Executor | None = None, **solver: Any) -> PeriodicOrbit:
    """The periodic orbit of ``model`` at ``rpm`` (rev/min) and ``torque`` (N m) near ``guess``.

    ``guess``: (x, dx/dtau) at the once-per-revolution marker, the states at the starts of the
    ``segments`` shooting segments (m x n), a :class:`PeriodicOrbit`, or None (the state reached by
    ``simulate`` from static equilibrium). ``segments``: shooting segments per revolution, cut at
    whole mesh periods (1: single shooting; more for strongly unstable orbits, at the same cost per
    Newton iteration). ``max_iterations``: the number of Newton iterations at most;
    ``samples_per_mesh``: the recorded samples per mesh period. Newton stops when the continuity residual max|P_i(y_i) - y_(i+1)| <= ``tol``
    (dimensionless state) and the last step is below 100 ``tol``; otherwise :class:`ShootingError`
    gives the residual. ``fd_step`` is the central-difference step relative to the orbit's state
    range; ``rtol``/``atol`` are CVODE's tolerances (keep them well below ``tol`` and ``fd_step``).
    With ``with_param``, dP_i/dp in ``param`` ("rpm", "torque" or a model key) is evaluated too (for
    continuation). ``accept_start``: the guess itself is the orbit where its residual and the
    Newton step from it are within ``tol`` (:func:`newton`). Independent evaluations run on
    ``workers`` threads or ``executor``.
    Raises ValueError for bad input, ``SolverError`` if the integration fails.
    """
    for name, v, lo in (("tol", tol, 0.0), ("rtol", rtol, 0.0), ("atol", atol, 0.0)):
        if isinstance(v, bool) or not isinstance(v, float | int) or not v > lo:
            raise ValueError(f"{name}: expected a number > 0, got {v!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    with FlowMap(model, rpm, torque, param, segments=segments, samples_per_mesh=samples_per_mesh, rtol=rtol,
                 atol=atol, fd_step=fd_step, workers=workers, executor=executor, **solver) as fmap:
        value = fmap.start_value
        sol = newton(fmap, value, initial_states(fmap, value, guess), tol, max_iterations, accept_start=accept_start)
        return orbit_at(fmap, value, sol, with_param=with_param)


def orbit_at(fmap: FlowMap, value: float, sol: Solution, with_param: bool = True) -> PeriodicOrbit:
    """The orbit record at converged segment states: the segment Jacobians (variational from
    ``sol``'s values where they hold them) and, with ``with_param``, dP_i/dp (by central
    differences unless ``sol`` holds them), and the multipliers."""
    responses = [v.response for v in sol.values]
    scale = state_scale(responses, fmap.size)
    blocks, dp = sol.blocks, sol.dparam if with_param else None
    if blocks is None or with_param and dp is None:
        blocks, dp = fmap.jacobian(sol.states, value, scale, with_param=with_param, base=sol.values, central=True)
    model, rpm, torque = fmap.point(value)
    mono = monodromy(blocks)
    return PeriodicOrbit(rpm=rpm, torque=torque, param=fmap.param, value=float(value), state=np.array(sol.states[0]),
                         monodromy=mono, multipliers=floquet_multipliers(mono, blocks), segments=tuple(responses),
                         residual=float(np.max(np.abs(residual(sol.states, sol.values)))),
                         iterations=sol.iterations, segment_states=np.array(sol.states), segment_jacobians=blocks,
                         segment_dparam=dp, boundaries=fmap.boundaries.copy(), scale=scale,
                         revolution_forced=is_revolution_forced(model))
