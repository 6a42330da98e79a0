"""Pseudo-arclength continuation of periodic orbits (frequency-response curves) with their bifurcations.

Unknowns u = (Y / w, p / p_scale) with Y the states (x, dx/dtau) at the starts of the m shooting
segments (:mod:`gearcore.dynamics.flow_map`), p the parameter (speed, torque or a numeric model key),
p_scale the width of its range and w = F0 sqrt(m), F0 the static mesh deflection in backlash units
(the marker state moves by a few F0 between coexisting orbits; sqrt(m) makes the state part of a
step an RMS over the segments). Each step predicts along the branch tangent, then corrects on the
hyperplane orthogonal to it on the continuity conditions P_i(y_i; p) - y_(i+1) = 0: a first chord
step with the last points' extended Jacobian extrapolated along the branch, integrated at looser
tolerances, then Newton with a Jacobian evaluated by forward differences at the first iterate
integrated at the set tolerances (Broyden-updated). That Jacobian is kept as the new point's where
the rest of the correction was small (IterateJacobian.holds_at); otherwise the point's segment
Jacobians and dP_i/dp are evaluated at it: by forward differences from the corrector's last
evaluation, or by central ones (twice the integrations) near a bifurcation, at the start and at
the points that locate one. The step grows after easy corrections, is held to a
tangent turn of TURN_TARGET ``max_turn_deg``, and halves after a failed correction or a tangent
turning by more than ``max_turn_deg``.

Bifurcations between consecutive points: a fold where the tangent's parameter component changes
sign or det(M - I) does (a multiplier through +1; M the monodromy matrix, the product of the segment
Jacobians), period doubling where det(M + I) changes sign (a multiplier through -1), Neimark-Sacker
where the number of complex multipliers outside the unit circle changes, grazing where the number
of contact events per revolution changes (then only the tangent marks a fold: the multipliers of
a non-smooth map jump). Each but grazing is then located by regula falsi on its
test function along the arclength; grazing is marked at the first point past it (where each mesh
period of a revolution loses contact in turn, grazings come in cascades of dozens).
"""
from __future__ import annotations

import sys
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import xarray as xr

from ..model import Model
from ..simulate import SolverError
from .flow_map import DEFAULT_SEGMENTS, FlowMap, check_parameter, residual, shooting_matrix, state_scale
from .periodic_orbit import NOISE_FACTOR, PeriodicOrbit, ShootingError, Solution, initial_states, newton, orbit_at

BIFURCATIONS = ("", "fold", "period_doubling", "neimark_sacker", "grazing")
#: the corrector integrates at tolerances this many times looser while its residual exceeds
#: COARSE_RESIDUAL tol (one segment at rtol 1e-8 costs 57 % of one at 1e-10 on the issue's case)
COARSE_TOLERANCE_FACTOR = 100.0
COARSE_RESIDUAL = 1e3
#: the step after an accepted point aims at a tangent turn of this fraction of ``max_turn_deg``
TURN_TARGET = 0.8


@dataclass
class BranchPoint:
    orbit: PeriodicOrbit
    u: np.ndarray          # scaled unknowns (segment states / w, p / p_scale)
    tangent: np.ndarray    # unit tangent in the scaled unknowns
    jac: np.ndarray        # [d(residual)/dY, d(residual)/dp * p_scale / w]: the scaled extended Jacobian
    corrector_iterations: int
    label: str = ""
    central: bool = True   # jac by central differences (False: forward differences, see _Branch.advance)


#: the Jacobians at a corrector iterate stand for those at the converged point when the rest of the
#: correction moved each state by at most START_STATE_REACH of its range and the parameter by at
#: most START_PARAM_REACH of its range: on the issue's case (n = 1, 1300-1700 rpm) they then differ
#: from central differences at the point by 2-6e-3 (relative), as forward differences there do;
#: 5e-3 and 1.5e-3 away by 2-6e-2
START_STATE_REACH, START_PARAM_REACH = 1e-3, 1e-4


@dataclass
class IterateJacobian:
    """The segment Jacobians dP_i/dy_i (m x n x n) and dP_i/dp (m x n) that the corrector evaluated
    at an iterate (segment states ``states``, parameter ``value``), with each segment's contact
    events there."""

    states: np.ndarray
    value: float
    events: list[int]
    blocks: np.ndarray
    dparam: np.ndarray

    def holds_at(self, states: np.ndarray, value: float, values: list[Any], scale: np.ndarray,
                 p_scale: float) -> bool:
        """They stand for the Jacobians at (``states``, ``value``), whose segments' map values are
        ``values`` and state range ``scale`` (dimensionless): every segment has the same contact
        events there, and no state moved by more than START_STATE_REACH of its range nor the
        parameter by more than START_PARAM_REACH of ``p_scale`` (the parameter's unit)."""
        if [len(v.response.events) for v in values] != self.events:
            return False
        dy = np.max(np.abs(np.asarray(states) - self.states) / np.asarray(scale)[None, :])
        return bool(dy <= START_STATE_REACH and abs(value - self.value) <= START_PARAM_REACH * p_scale)


class _Branch:
    """The state of one continuation run (the map, the scales, the settings)."""

    def __init__(self, fmap: FlowMap, lo: float, hi: float, tol: float, max_corrector_iterations: int,
                 y_scale: float):
        self.fmap, self.lo, self.hi, self.tol = fmap, lo, hi, tol
        self.p_scale, self.y_scale = hi - lo, y_scale
        self.w = y_scale * np.sqrt(fmap.segments)  # the unit of the segment states in u
        self.max_corrector_iterations = max_corrector_iterations
        self.known: list[xr.Dataset] = []  # branches computed before: the march stops where it joins one
        #: a point where the tangent's parameter component falls below half the last one's gets its own
        #: Jacobian (a fold ahead, for the located fold's multipliers); False: only where a test changes
        #: or a multiplier lies near the unit circle (the march of :func:`locate_fold`, which needs the
        #: turn only: in a grazing cascade the component halves at every second point, and the Jacobian at
        #: the point gave it to three digits as the iterate's did)
        self.refresh_before_turn = True
        self.shape = (fmap.segments, fmap.size)
        self.n = fmap.segments * fmap.size  # unknowns besides the parameter

    def joined(self, b: BranchPoint) -> str:
        """Where ``b`` lies on a branch computed before (``known``): why the march stops, else ""."""
        from .branch import crossings

        for k, other in enumerate(self.known):
            for c in crossings(other, b.orbit.value):
                if np.shape(c["state"]) == b.orbit.segment_states.shape and \
                        np.max(np.abs(c["state"] - b.orbit.segment_states)) < 0.2 * self.y_scale:
                    return f"joined branch {k} at {self.fmap.param} = {b.orbit.value:g}"
        return ""

    def unscale(self, u: np.ndarray) -> tuple[np.ndarray, float]:
        return np.array(u[: self.n], float).reshape(self.shape) * self.w, float(u[self.n] * self.p_scale)

    def point(self, orbit: PeriodicOrbit, iterations: int, previous_tangent: np.ndarray) -> BranchPoint:
        jac = self.extend(orbit.segment_jacobians, orbit.segment_dparam)
        u = np.append(orbit.segment_states.reshape(-1) / self.w, orbit.value / self.p_scale)
        return BranchPoint(orbit, u, tangent(jac, previous_tangent), jac, iterations)

    def extended_jacobian(self, states: np.ndarray, value: float, values: list[Any],
                          forward: bool = False) -> np.ndarray:
        """[d(residual)/dY, d(residual)/dp * p_scale / w] at (states, value) by central differences,
        or with ``forward`` by forward differences from ``values`` (the segments' values there)."""
        return self.extend(*self.fmap.jacobian(states, value, state_scale([v.response for v in values], self.fmap.size),
                                               base=values if forward else None))

    def extend(self, blocks: np.ndarray, dparam: np.ndarray) -> np.ndarray:
        """The scaled extended Jacobian of segment Jacobians ``blocks`` and dP_i/dp ``dparam``."""
        return np.column_stack([shooting_matrix(blocks), dparam.reshape(-1) * self.p_scale / self.w])

    def scaled(self, states: np.ndarray, value: float) -> np.ndarray:
        """The unknowns u of segment states and a parameter value."""
        return np.append(np.asarray(states, float).reshape(-1) / self.w, value / self.p_scale)

    def advance(self, a: BranchPoint, y: np.ndarray, p: float, values: list[Any], iterations: int,
                at_iterate: IterateJacobian | None = None) -> BranchPoint:
        """The point after ``a`` at the corrected (y, p). Its Jacobians: those the corrector
        evaluated at an iterate (``at_iterate``) where they stand for the point's (see
        :meth:`IterateJacobian.holds_at`), else by forward differences from the corrector's last
        evaluation (half the evaluations of central ones); or, where that point is near a
        bifurcation, by central differences: where a test other than grazing changes between ``a``
        and it, a multiplier lies within a factor 2 of the unit circle, or the tangent's parameter
        component is less than half ``a``'s (a fold ahead)."""
        scale = state_scale([v.response for v in values], self.fmap.size)
        if at_iterate is not None and at_iterate.holds_at(y, p, values, scale, self.p_scale):
            blocks, dp = at_iterate.blocks, at_iterate.dparam
        else:
            blocks, dp = self.fmap.jacobian(y, p, scale, base=values)
        b = self.point(orbit_at(self.fmap, p, Solution(y, values, iterations, blocks, dp)), iterations, a.tangent)
        mu = np.abs(b.orbit.multipliers)
        if (not [n for n in detect(a, b) if n != "grazing"] and not np.any((mu > 0.5) & (mu < 2.0))
                and (abs(b.tangent[-1]) >= 0.5 * abs(a.tangent[-1]) or not self.refresh_before_turn)):
            b.central = False
            return b
        return self.point(orbit_at(self.fmap, p, Solution(y, values, iterations, None)), iterations, a.tangent)

    def correct(self, u_pred: np.ndarray, normal: np.ndarray, jac: np.ndarray,
                orient: np.ndarray | None = None) -> BranchPoint:
        """Chord Newton from ``u_pred`` on the hyperplane normal . (u - u_pred) = 0 (see
        :meth:`solve`), then the new point's Jacobians; its tangent is oriented along ``orient``
        (default: the normal)."""
        y, p, values, it, _ = self.solve(u_pred, normal, jac)
        orbit = orbit_at(self.fmap, p, Solution(y, values, it, None))
        return self.point(orbit, it, normal if orient is None else orient)

    def solve(self, u_pred: np.ndarray, normal: np.ndarray, jac: np.ndarray, early_jacobian: bool = False
              ) -> tuple[np.ndarray, float, list[Any], int, IterateJacobian | None]:
        """Chord Newton from ``u_pred`` on the hyperplane normal . (u - u_pred) = 0; where it
        stalls, once, a fresh extended Jacobian at the current point and another
        ``max_corrector_iterations``. If it still stalls, the best iterate is taken when its
        residual is within ``NOISE_FACTOR`` tol (the noise floor of segments that expand
        perturbations by hundreds). The iterations whose last residual exceeded
        ``COARSE_RESIDUAL`` tol (the first, at the prediction, always) integrate at CVODE
        tolerances ``COARSE_TOLERANCE_FACTOR`` times looser: their error (~1e-7) is far below the
        residual they correct, and only an iterate integrated at the set tolerances converges.
        With ``early_jacobian``, the first iterate integrated at the set tolerances that has not converged
        gets a fresh Jacobian by forward differences (Newton thereafter): the segment Jacobians
        change by 8-55 % between the points of the issue's case, and even the extrapolated chord
        contracts the residual by only 0.01-0.4 per iteration at steps up to 0.1 and diverges at
        steps of 0.15-0.2. That Jacobian (or the last fresh one) is
        returned as an :class:`IterateJacobian`, which may stand for the point's.
        Returns the segment states, the parameter, the segments' map values, the iterations and
        the last fresh Jacobians (or None)."""
        u, jac = np.array(u_pred, float), np.array(jac, float)
        previous: tuple[np.ndarray, np.ndarray] | None = None
        norm, budget, refreshed, it, coarse = np.inf, self.max_corrector_iterations, False, 0, True
        best: tuple[float, np.ndarray, float, list[Any]] | None = None
        fresh: IterateJacobian | None = None
        while it < budget:
            it += 1
            y, p = self.unscale(u)
            if not self.lo - 0.5 * self.p_scale < p < self.hi + 0.5 * self.p_scale or p <= 0 and self.fmap.param == "rpm":
                raise ShootingError(f"corrector left the parameter range ({self.fmap.param} = {p:g})", norm, y[0])
            # the first iterate at the set tolerances gets a Jacobian (here or as the point's): with it
            values = self.fmap.evaluate(y, p, COARSE_TOLERANCE_FACTOR if coarse else 1.0,
                                        with_jacobian=early_jacobian and fresh is None and not coarse)
            g = residual(y, values).reshape(-1) / self.w
            if previous is not None:  # Broyden's update of the chord Jacobian
                du, dg = u - previous[0], g - previous[1]
                jac = jac + np.outer(dg - jac @ du, du) / float(du @ du)
            new_residual = float(np.max(np.abs(g))) * self.w
            if not coarse and (best is None or new_residual < best[0]):
                best = (new_residual, y, p, values)
            last_step = np.inf if previous is None else float(np.max(np.abs(u - previous[0])[: self.n])) * self.w
            # converged, or at the map's noise floor: a residual near tol that steps of tol no longer reduce
            if not coarse and (new_residual <= self.tol or
                               (new_residual <= NOISE_FACTOR * self.tol and last_step <= self.tol)):
                return y, p, values, it, fresh
            stalled = it > 2 and new_residual > 0.5 * norm or it == budget
            if stalled and refreshed or not np.isfinite(new_residual):
                break  # a shorter step will do better
            if stalled or early_jacobian and fresh is None and not coarse:
                # the chord Jacobian is too stale, or asked for early: a fresh one (after a stall only once)
                blocks, dp = self.fmap.jacobian(y, p, state_scale([v.response for v in values], self.fmap.size),
                                                base=None if coarse else values)
                fresh = IterateJacobian(np.array(y), p, [len(v.response.events) for v in values], blocks, dp)
                jac = self.extend(blocks, dp)
                if stalled:
                    refreshed, budget = True, it + self.max_corrector_iterations
            coarse = new_residual > COARSE_RESIDUAL * self.tol
            norm = min(norm, new_residual)
            previous = (u.copy(), g)
            step = np.linalg.solve(np.vstack([jac, normal]), -np.append(g, normal @ (u - u_pred)))
            u = u + step
        if best is not None and best[0] <= NOISE_FACTOR * self.tol:
            return best[1], best[2], best[3], it, fresh
        raise ShootingError(f"corrector: no convergence at {self.fmap.param} ~ {self.unscale(u)[1]:g}, "
                            f"residual {norm:.3e}", norm, self.unscale(u)[0][0])


def tangent(jac: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Unit null vector of the n x (n+1) extended Jacobian, oriented along ``previous``."""
    try:
        t = np.linalg.solve(np.vstack([jac, previous]), np.append(np.zeros(jac.shape[0]), 1.0))
    except np.linalg.LinAlgError:
        t = np.linalg.svd(jac)[2][-1]
    t = t / np.linalg.norm(t)
    return t if t @ previous >= 0 else -t


def _complex_outside(orbit: PeriodicOrbit) -> int:
    mu = orbit.multipliers
    return int(np.sum((np.abs(mu.imag) > 1e-9 * np.abs(mu)) & (np.abs(mu) > 1.0)))


#: test functions: a sign change (or, for the integer ones, a change of value) between points
TESTS: dict[str, Callable[[BranchPoint], float]] = {
    "fold": lambda b: float(b.tangent[-1]),
    "period_doubling": lambda b: float(np.real(np.prod(b.orbit.multipliers + 1.0))),
    "neimark_sacker": lambda b: float(_complex_outside(b.orbit)),
    "grazing": lambda b: float(b.orbit.contact_events),
}
DISCRETE = ("neimark_sacker", "grazing")


def _fold_by_multiplier(a: BranchPoint, b: BranchPoint) -> bool:
    da = np.real(np.prod(a.orbit.multipliers - 1.0))
    db = np.real(np.prod(b.orbit.multipliers - 1.0))
    return bool(np.sign(da) != np.sign(db))


def detect(a: BranchPoint, b: BranchPoint) -> list[str]:
    """Bifurcations between two consecutive points, by priority. Where the contact events change
    between them (grazing) the map is not smooth and its multipliers jump: a multiplier jumping
    across +1 or -1 there is not a smooth fold or period doubling, so only the tangent's turning
    marks a fold."""
    found = []
    grazed = a.orbit.contact_events != b.orbit.contact_events
    for name, f in TESTS.items():
        if grazed and name in ("period_doubling", "neimark_sacker"):
            continue
        fa, fb = f(a), f(b)
        changed = fa != fb if name in DISCRETE else np.sign(fa) != np.sign(fb)
        if name == "fold" and not grazed:
            changed = changed or _fold_by_multiplier(a, b)
        if changed:
            found.append(name)
    return found


def locate(branch: _Branch, a: BranchPoint, b: BranchPoint, name: str, iterations: int,
           tol_param: float) -> list[BranchPoint]:
    """Points between ``a`` and ``b`` closing in on the bifurcation ``name``; the best is labelled.
    For a fold where the tangent's parameter component changes sign that is the point of the most
    extreme parameter (the turn), not the last one past the sign change: the parameter is
    quadratic in the arclength there, so the bracket's end can lie 0.2 rpm from the turn that a
    point on the near side has reached within 0.001."""
    f = TESTS[name]
    by_turn = name == "fold" and np.sign(f(a)) != np.sign(f(b))
    if not by_turn and name == "fold":  # found by det(M - I) alone
        f = lambda p: float(np.real(np.prod(p.orbit.multipliers - 1.0)))  # noqa: E731
    sa, sb = 0.0, float(np.linalg.norm(b.u - a.u))
    fa, fb = f(a), f(b)
    found: list[BranchPoint] = []
    best, failed_at = b, None
    for _ in range(iterations):
        if failed_at is not None:  # the last trial did not converge: one nearer the known point a
            s = 0.5 * (sa + failed_at)
        elif name in DISCRETE or fa == fb:
            s = 0.5 * (sa + sb)
        else:
            s = sa + (sb - sa) * fa / (fa - fb)
            s = min(max(s, sa + 0.1 * (sb - sa)), sb - 0.1 * (sb - sa))  # keep the bracket shrinking
        try:
            c = branch.correct(a.u + s * a.tangent, a.tangent, a.jac)
        except (ShootingError, SolverError):
            failed_at = s
            continue
        failed_at = None
        fc = f(c)
        found.append(c)
        same_as_a = (fc == fa) if name in DISCRETE else (np.sign(fc) == np.sign(fa))
        if same_as_a:
            sa, fa = s, fc
        else:
            sb, fb, best = s, fc, c
        pa, pb = branch.unscale(a.u + sa * a.tangent)[1], branch.unscale(a.u + sb * a.tangent)[1]
        if abs(pb - pa) < tol_param:
            break
    found.sort(key=lambda c: float(np.linalg.norm(c.u - a.u)))
    if by_turn:
        turn = 1.0 if a.tangent[-1] > 0 else -1.0  # towards a maximum or a minimum of the parameter
        best = max([*found, b], key=lambda c: turn * c.orbit.value)
    best.label = name
    return found


class _Rejected(Exception):
    pass


def _parameter_range(param: str, rpm: Any, torque: Any, bounds: Any) -> tuple[float, float, float, float]:
    """(lo, hi, rpm, torque): the range of ``param`` and the fixed operating point."""
    def pair(name: str, v: Any) -> tuple[float, float]:
        try:
            lo, hi = (float(x) for x in v)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a range (lo, hi) for param={param!r}, got {v!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(f"{name}: expected finite lo < hi, got ({lo:g}, {hi:g})")
        return lo, hi

    def scalar(name: str, v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
            raise ValueError(f"{name}: expected a number (only {param!r} takes a range), got {v!r}")
        return float(v)

    if param == "rpm":
        lo, hi = pair("rpm", rpm)
        if lo <= 0:
            raise ValueError(f"rpm: expected speeds > 0 rpm, got {lo:g}")
        return lo, hi, lo, scalar("torque", torque)
    if param == "torque":
        lo, hi = pair("torque", torque)
        if lo < 0:
            raise ValueError(f"torque: expected torques >= 0 N*m, got {lo:g}")
        return lo, hi, scalar("rpm", rpm), lo
    if bounds is None:
        raise ValueError(f"bounds: give the range (lo, hi) of {param!r}")
    lo, hi = pair("bounds", bounds)
    return lo, hi, scalar("rpm", rpm), scalar("torque", torque)


def continuation(model: Model, rpm: Any, torque: Any, *, param: str = "rpm", bounds: Sequence[float] | None = None,
                 ds: float = 0.02, ds_min: float = 2e-4, ds_max: float = 0.06, max_points: int = 400,
                 max_turn_deg: float = 20.0, tol: float = 1e-8, max_corrector_iterations: int = 6,
                 locate_bifurcations: bool = True, locate_iterations: int = 4, guess: Any = None,
                 start: float | None = None, direction: str = "up", segments: int = DEFAULT_SEGMENTS,
                 fd_step: float = 1e-4, rtol: float = 1e-10, atol: float = 1e-12, samples_per_mesh: int = 32,
                 workers: int | None = None, executor: Executor | None = None, progress: bool | None = None,
                 join: Sequence[xr.Dataset] = (), **solver: Any) -> xr.Dataset:
    """The branch of periodic orbits of ``model`` over a parameter range, by pseudo-arclength continuation.

    ``param="rpm"``: ``rpm=(lo, hi)`` in rev/min at fixed ``torque`` (N m); ``param="torque"``:
    ``torque=(lo, hi)`` at fixed ``rpm``; any numeric model key (e.g. ``"mesh.damping_ratio"``)
    with ``bounds=(lo, hi)``. The branch starts at ``start`` (default: ``lo`` going up, ``hi`` going
    down) from ``guess`` (a state, a :class:`PeriodicOrbit`, or None: simulate from static
    equilibrium), heads in ``direction`` ("up" or "down" in the parameter) and ends where it leaves the
    range, after ``max_points`` points, where the step falls below ``ds_min``, or where it reaches
    one of the branches ``join`` computed before (a point whose segment states are within 0.2 F0 of
    a crossing of that branch); ``attrs["stop_reason"]`` says why. Steps ``ds``, ``ds_min``, ``ds_max`` are arclengths in the
    unknowns (segment states / (F0 sqrt(segments)), p / (hi - lo)) with F0 the static mesh deflection in
    backlash units (so dimensionless). ``bounds``: (lo, hi) of a model key, in that key's unit (e.g.
    dimensionless for ``"mesh.damping_ratio"``); ``start``: in the parameter's unit (rev/min for
    "rpm", N m for "torque"). ``segments`` (shooting segments per revolution), ``tol``, ``fd_step``,
    ``rtol``, ``atol``: as in :func:`periodic_orbit`; ``tol``: the Newton tolerance on the continuity residual (dimensionless state); ``rtol``: CVODE's relative tolerance (dimensionless); ``atol``: its absolute tolerance on the state (dimensionless); ``samples_per_mesh``: the recorded samples per mesh period; ``fd_step``: the finite-difference step relative to the state range (dimensionless).
    ``max_corrector_iterations``: the number of corrector iterations per step at most;
    ``locate_iterations``: the number of iterations that close in on each bifurcation.

    Returns an ``xarray.Dataset`` along ``point`` (in branch order): ``rpm``, ``torque``, ``value``
    (the parameter), ``df``, ``dte_ppv``, ``stable``, ``multipliers`` (complex, dimension ``k``),
    ``bifurcation`` (one of ``BIFURCATIONS``), ``state`` (x, dx/dtau at the marker),
    ``segment_states`` (at the starts of the shooting segments), the contact summary and the solver
    figures per point.
    """
    check_parameter(model, param)
    lo, hi, rpm0, torque0 = _parameter_range(param, rpm, torque, bounds)
    _check_steps(ds, ds_min, ds_max, max_points, max_turn_deg)
    if direction not in ("up", "down"):
        raise ValueError(f"direction: expected 'up' or 'down', got {direction!r}")
    p0 = (lo if direction == "up" else hi) if start is None else float(start)
    if not lo <= p0 <= hi:
        raise ValueError(f"start: expected a value in [{lo:g}, {hi:g}], got {p0:g}")
    with FlowMap(model, rpm0, torque0, param, segments=segments, samples_per_mesh=samples_per_mesh, rtol=rtol,
                 atol=atol, fd_step=fd_step, workers=workers, executor=executor, **solver) as fmap:
        sol = newton(fmap, p0, initial_states(fmap, p0, guess), tol, 12)
        f0 = static_deflection(fmap.point(p0)[0], sol.values[0].response)
        branch = _Branch(fmap, lo, hi, tol, max_corrector_iterations, f0)
        branch.known = list(join)
        e_p = np.append(np.zeros(branch.n), 1.0 if direction == "up" else -1.0)
        points = [branch.point(orbit_at(fmap, p0, sol), sol.iterations, e_p)]
        bar = _progress(progress, param, lo, hi)
        try:
            stop_reason = _march(branch, points, ds, ds_min, ds_max, max_points, max_turn_deg,
                                 locate_bifurcations, locate_iterations, bar)
        finally:
            bar.close()
    return branch_dataset(model, points, param, lo, hi, stop_reason,
                          dict(y_scale=branch.y_scale, shooting_segments=fmap.segments, rtol=rtol, atol=atol, tol=tol, fd_step=fd_step, samples_per_mesh=samples_per_mesh))


def _check_steps(ds: float, ds_min: float, ds_max: float, max_points: int, max_turn_deg: float) -> None:
    for name, v in (("ds", ds), ("ds_min", ds_min), ("ds_max", ds_max), ("max_turn_deg", max_turn_deg)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < np.inf:
            raise ValueError(f"{name}: expected a number > 0, got {v!r}")
    if not ds_min <= ds <= ds_max:
        raise ValueError(f"ds: expected ds_min <= ds <= ds_max, got {ds_min:g}, {ds:g}, {ds_max:g}")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        raise ValueError(f"max_points: expected an integer >= 2, got {max_points!r}")


def predict(points: list[BranchPoint], h: float) -> np.ndarray:
    """The predicted next point, a step ``h`` (arclength in the scaled unknowns, dimensionless)
    along the last point's tangent, plus the quadratic term of the parabola through the point
    before it where the branch is smooth there (the tangent turned by less than 10 degrees, the
    points at least h / 4 apart, the term at most h / 4): a prediction error of third order in h
    instead of second saves the corrector iterations."""
    a = points[-1]
    u_pred = a.u + h * a.tangent
    if len(points) < 2:
        return u_pred
    d = points[-2].u - a.u
    s0 = float(np.linalg.norm(d))
    if s0 < 0.25 * h or points[-2].tangent @ a.tangent < np.cos(np.radians(10.0)):
        return u_pred
    curvature = (d + s0 * a.tangent) / s0**2
    term = h**2 * curvature
    return u_pred + term if np.linalg.norm(term) <= 0.25 * h else u_pred


def predicted_jacobian(points: list[BranchPoint], h: float) -> np.ndarray:
    """The chord Jacobian for a step ``h`` (arclength in the scaled unknowns, dimensionless) from
    the last point: its extended Jacobian extrapolated linearly in arclength from the point before,
    where the branch is smooth there (the same contact events at both, the tangent turned by less
    than 10 degrees, a step at most twice the last), else the last point's own. On the issue's
    case (1300-1500 rpm, steps up to 0.1) the segment Jacobians change by 8-28 % between points
    (their phases turn with the speed): a chord step from the last point's contracts the residual
    by 0.08-0.57, from the extrapolated one by 0.01-0.38."""
    a = points[-1]
    if len(points) < 2:
        return a.jac
    b = points[-2]
    s0 = float(np.linalg.norm(a.u - b.u))
    if (b.orbit.contact_events != a.orbit.contact_events or b.tangent @ a.tangent < np.cos(np.radians(10.0))
            or not 0 < h <= 2.0 * s0):
        return a.jac
    return a.jac + (h / s0) * (a.jac - b.jac)


def _march(branch: _Branch, points: list[BranchPoint], h: float, ds_min: float, ds_max: float, max_points: int,
           max_turn_deg: float, locate_on: bool, locate_iterations: int, bar: Any,
           until: Callable[[list[BranchPoint]], str] | None = None) -> str:
    """Step along the branch until it leaves the range, or until ``until(points)`` gives a reason;
    returns why it stopped."""
    e_p = np.append(np.zeros(branch.n), 1.0)
    cos_turn = np.cos(np.radians(max_turn_deg))
    while len(points) < max_points:
        a = points[-1]
        try:
            u_pred = predict(points, h)
            y, p, values, iterations, fresh = branch.solve(u_pred, a.tangent, predicted_jacobian(points, h),
                                                           early_jacobian=True)
            correction = float(np.linalg.norm(branch.scaled(y, p) - u_pred))
            if correction > h and h > 2 * ds_min:  # the corrector went to another branch?
                raise _Rejected(f"correction {correction:.3g} longer than the step {h:.3g}")
            b = branch.advance(a, y, p, values, iterations, fresh)
            if b.tangent @ a.tangent < cos_turn and h > 2 * ds_min:
                raise _Rejected(f"tangent turned by {np.degrees(np.arccos(min(1.0, b.tangent @ a.tangent))):.0f} deg")
        except (ShootingError, SolverError, _Rejected) as e:
            h *= 0.5
            if h < ds_min:
                return _stuck(points, branch, ds_min, e)
            continue
        finished = not branch.lo <= b.orbit.value <= branch.hi
        if finished:  # land on the end of the range
            bound = branch.hi if b.orbit.value > branch.hi else branch.lo
            w = (bound - a.orbit.value) / (b.orbit.value - a.orbit.value)
            u_pred = a.u + w * (b.u - a.u)
            u_pred[-1] = bound / branch.p_scale
            try:
                b = branch.correct(u_pred, e_p, a.jac, orient=a.tangent)
            except (ShootingError, SolverError):
                return f"left the range at {branch.fmap.param} = {b.orbit.value:g}"
        names = detect(a, b)
        if names and locate_on and names[0] != "grazing":  # grazing: marked where seen (it comes in cascades)
            points.extend(locate(branch, a, b, names[0], locate_iterations, 1e-4 * branch.p_scale))
            names = names[1:]
        if names and not b.label:
            b.label = names[0]
        points.append(b)
        joined = branch.joined(b) or (until(points) if until is not None else "")
        if joined:
            return joined
        bar.update(abs(b.orbit.value - a.orbit.value))
        bar.set_postfix_str(f"{len(points)} points, {branch.fmap.param} = {b.orbit.value:.6g}", refresh=False)
        if finished:
            return f"reached {branch.fmap.param} = {b.orbit.value:g}"
        # corrector iterations (one revolution each) are cheap next to a point's Jacobians (2 n + 2 revolutions)
        step = h
        h = min(1.3 * h, ds_max) if b.corrector_iterations <= 5 else (0.7 * h if b.corrector_iterations >= 7 else h)
        # the tangent turns about in proportion to the step: aim the next turn at TURN_TARGET of the largest,
        # rather than growing into a rejection (each costs a correction and a point's Jacobians)
        turn = float(np.degrees(np.arccos(np.clip(b.tangent @ a.tangent, -1.0, 1.0))))
        if turn > 0:
            h = min(h, step * TURN_TARGET * max_turn_deg / turn)
        h = max(h, ds_min)
    return f"max_points = {max_points} reached"


def static_deflection(model: Model, response: Any, floor: float = 1e-3) -> float:
    """F0 = SMF / (k0 B), the static mesh deflection in backlash units (at least ``floor``)."""
    return max(response.smf / (model["mesh.stiffness_N_per_m"] * model["mesh.half_backlash_m"]), floor)


def _stuck(points: list[BranchPoint], branch: _Branch, ds_min: float, error: Exception) -> str:
    """Why the march ended below ``ds_min``; the last point is labelled a fold when the branch was
    turning there (the tangent's parameter component fell below a tenth of its largest value)."""
    a = points[-1]
    tp = np.array([abs(p.tangent[-1]) for p in points])
    turning = tp.size > 2 and tp[-1] < 0.1 * tp.max() and not any(p.label == "fold" for p in points[-3:])
    if turning and not a.label:
        a.label = "fold"
    where = f"{branch.fmap.param} = {a.orbit.value:g}"
    return (f"step below ds_min = {ds_min:g} at {where}" + (" where the branch turns (fold)" if turning else "")
            + f": {error}")


def _progress(enabled: bool | None, param: str, lo: float, hi: float) -> Any:
    from tqdm.auto import tqdm

    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=None, disable=not enabled, desc=f"continuation in {param}", unit=param, leave=False)


def branch_dataset(model: Model, points: list[BranchPoint], param: str, lo: float, hi: float, stop_reason: str,
                   settings: dict[str, Any]) -> xr.Dataset:
    """The branch as a Dataset along ``point``."""
    orbits = [p.orbit for p in points]
    us = np.array([p.u for p in points])
    arclength = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(us, axis=0), axis=1))])
    mult = np.array([o.multipliers for o in orbits])
    data = {
        "rpm": ("point", [o.rpm for o in orbits], {"units": "rev/min", "long_name": "pinion speed"}),
        "torque": ("point", [o.torque for o in orbits], {"units": "N m", "long_name": "pinion torque"}),
        "value": ("point", [o.value for o in orbits], {"long_name": f"continuation parameter {param}"}),
        "df": ("point", [o.df for o in orbits], {"long_name": "dynamic factor max|DMF|/SMF (eq 37)"}),
        "dte_ppv": ("point", [o.dte_ppv for o in orbits], {"units": "rad", "long_name": "DTEppv"}),
        "dte_rms": ("point", [o.dte_rms for o in orbits], {"units": "rad", "long_name": "DTErms"}),
        "stable": ("point", np.array([o.stable for o in orbits], dtype=bool)),
        "multipliers": (("point", "k"), mult, {"long_name": "Floquet multipliers of the revolution map"}),
        "max_multiplier_modulus": ("point", np.abs(mult).max(axis=1)),
        "bifurcation": ("point", np.array([p.label for p in points], dtype=str),
                        {"flag_meanings": " ".join(b for b in BIFURCATIONS if b)}),
        "state": (("point", "state_component"), np.array([o.state for o in orbits]),
                  {"long_name": "state at the once-per-revolution marker (x = S/B, dx/dtau)"}),
        "segment_states": (("point", "shooting_segment", "state_component"), np.array([o.segment_states for o in orbits]),
                           {"long_name": "states at the starts of the shooting segments"}),
        "contact_events": ("point", np.array([o.contact_events for o in orbits], dtype=np.int32),
                           {"long_name": "contact entries and exits per revolution"}),
        "separations": ("point", np.array([o.separations for o in orbits], dtype=np.int32)),
        "back_impacts": ("point", np.array([o.back_impacts for o in orbits], dtype=np.int32)),
        "contact_class": ("point", np.array([o.contact_class for o in orbits], dtype=str)),
        "arclength": ("point", arclength, {"long_name": "pseudo-arclength in segment states / (F0 sqrt(m)) and p / (hi - lo)"}),
        "tangent_param": ("point", np.array([p.tangent[-1] for p in points]),
                          {"long_name": "parameter component of the unit branch tangent"}),
        "residual": ("point", [o.residual for o in orbits],
                     {"long_name": "max|P_i(y_i) - y_(i+1)| over the shooting segments (dimensionless)"}),
        "corrector_iterations": ("point", np.array([p.corrector_iterations for p in points], dtype=np.int32)),
        "central_differences": ("point", np.array([p.central for p in points], dtype=bool),
                                {"long_name": "segment Jacobians (multipliers, tangent) by central differences; "
                                              "else by forward differences"}),
    }
    n = orbits[0].state.size
    names = ["x", "dx_dtau", "y", "dy_dtau"][:n]  # y: the shaft twist (docs/model.md §11.4)
    coords = {"point": np.arange(len(points)), "k": np.arange(mult.shape[1]), "state_component": np.array(names),
              "shooting_segment": np.arange(orbits[0].segment_states.shape[0]),
              "segment_start_mesh_period": ("shooting_segment", orbits[0].boundaries[:-1])}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({"model": model.to_toml(), "model_name": model.name, "param": param, "lo": lo, "hi": hi,
                     "map": "one pinion revolution", "stop_reason": stop_reason,
                     "revolution_forced": int(orbits[0].revolution_forced),
                     **{k: v for k, v in settings.items()}})
    return ds
