"""Fold curves over speed and torque: each fold of the frequency response followed in torque.

At a fold (saddle-node) of the branch at fixed torque the shooting matrix A = d(residual)/dY is
singular; its null vector v (in the scaled segment states of :mod:`gearcore.dynamics.continuation`)
is the direction in which the branch turns. The state coordinate c = v . u is a regular
parameter of the branch through the fold: the orbit on the hyperplane v . (u - u0) = c exists on
both sides of the fold and its speed rpm(c) is smooth with an extremum at the fold. So the fold at a
torque is located without a second derivative of the flow: three corrections of the branch (the
continuation's bordered chord Newton, one per hyperplane c = -h, 0, +h), the vertex of the parabola
through their speeds, and a fourth correction there; the fold curve is followed by stepping the
torque and predicting the fold's states and speed from the last two.

Where the fold is a corner rather than a smooth turn (the branch turns through a cascade of grazings
within 0.1 rpm: README, frequency response, Limits) the parabola's vertex still lies within the
corner's width. A cusp (two folds meeting and vanishing) shows as the parabola's curvature
falling towards zero; the tracking stops there and says so.
"""
from __future__ import annotations

from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import Model
from ..simulate import SolverError
from .continuation import _Branch, static_deflection
from .flow_map import DEFAULT_SEGMENTS, FlowMap
from .periodic_orbit import PeriodicOrbit, ShootingError

#: the curvature of rpm(c) below this fraction of the curve's largest: a cusp (the fold vanishes)
CUSP_FRACTION = 0.05


@dataclass(frozen=True)
class FoldPoint:
    """A fold of the branch at one torque: speed (rev/min), torque (N m), DF, the orbit there, the
    null direction (unit, scaled segment states) and the curvature d2(rpm)/dc2 of the speed along
    it (rev/min per unit c squared; < 0: the two orbits exist below the fold's speed). ``df``: the
    orbit's dynamic factor (dimensionless); ``jac``: the extended Jacobian of the shooting equations
    in the scaled unknowns (dimensionless)."""

    rpm: float
    torque: float
    df: float
    curvature: float
    orbit: PeriodicOrbit = field(repr=False)
    null: np.ndarray = field(repr=False)
    jac: np.ndarray = field(repr=False)


@dataclass
class FoldCurve:
    """Fold points over torque (increasing) and why the tracking stopped at each end."""

    points: list[FoldPoint]
    stop_low: str = ""
    stop_high: str = ""


@dataclass
class FoldSettings:
    """Numerics of the fold tracking: ``rpm_range`` (rev/min) scales the speed in the unknowns as in
    :func:`continuation`; ``y_scale`` (dimensionless, F0) the states; ``h`` the half-width of the
    three hyperplanes (scaled units, adapted so that the speed drops ``drop_rpm`` rev/min there)."""

    rpm_range: tuple[float, float]
    y_scale: float
    segments: int = DEFAULT_SEGMENTS    #: number of shooting segments per revolution
    tol: float = 1e-8                   #: Newton tolerance on the continuity residual (dimensionless state)
    rtol: float = 1e-10                 #: CVODE's relative tolerance (dimensionless)
    atol: float = 1e-12                 #: CVODE's absolute tolerance on the state (dimensionless)
    samples_per_mesh: int = 32          #: recorded samples per mesh period
    fd_step: float = 1e-4               #: finite-difference step relative to the state range (dimensionless)
    max_corrector_iterations: int = 6   #: number of Newton corrector iterations per point at most
    h: float = 0.02
    drop_rpm: float = 0.5
    max_fits: int = 8                   #: number of three-hyperplane fits at most
    forcing_period_map: bool = False   #: shoot over one forcing period (a mesh period if mesh-forced), not a revolution


def _branch(model: Model, torque: float, rpm: float, size: int, s: FoldSettings, executor: Executor) -> _Branch:
    options = dict(samples_per_mesh=s.samples_per_mesh, rtol=s.rtol, atol=s.atol, fd_step=s.fd_step, executor=executor)
    if s.forcing_period_map:
        from .period_doubling import PeriodMap

        fmap: FlowMap = PeriodMap(model, rpm, torque, "rpm", periods=1, segments=s.segments, **options)
    else:
        fmap = FlowMap(model, rpm, torque, "rpm", segments=s.segments, **options)
    fmap.size = size
    lo, hi = s.rpm_range
    return _Branch(fmap, lo, hi, s.tol, s.max_corrector_iterations, s.y_scale)


def _null_direction(jac: np.ndarray, n: int, previous: np.ndarray | None) -> np.ndarray:
    """Unit right singular vector of the smallest singular value of the shooting matrix (the state
    part of the extended Jacobian), as a vector in the unknowns (no parameter part), oriented along
    ``previous``."""
    v = np.linalg.svd(jac[:, :n])[2][-1]
    out = np.append(v / np.linalg.norm(v), 0.0)
    if previous is not None and out @ previous < 0:
        out = -out
    return out


def locate_fold(model: Model, torque: float, segment_states: np.ndarray, rpm: float, settings: FoldSettings,
                executor: Executor, null: np.ndarray | None = None, jac: np.ndarray | None = None,
                h: float | None = None) -> FoldPoint:
    """The fold near (``segment_states``, ``rpm`` rev/min) at ``torque`` (N m): see the module notes.
    ``null`` (dimensionless) and ``jac`` (dimensionless): the null direction and extended Jacobian,
    in the scaled unknowns, of a fold nearby (default: from the Jacobian at the guess); ``h``: the first
    half-width of the hyperplanes (scaled units, as the
    continuation's steps; default ``settings.h``). Raises ShootingError where no fold is found near."""
    y = np.asarray(segment_states, float)
    br = _branch(model, torque, rpm, y.shape[1], settings, executor)
    values = br.fmap.evaluate(y, rpm)
    if jac is None or null is None:
        jac = br.extended_jacobian(y, rpm, values)
    null = _null_direction(jac, br.n, null)
    h = settings.h if h is None else float(h)
    u0 = np.append(y.reshape(-1) / br.w, rpm / br.p_scale)
    best: tuple[float, float] | None = None  # (rpm, c) of the most extreme speed seen: the fold is rpm(c)'s extremum
    for _ in range(settings.max_fits):
        # the speeds on the three hyperplanes (no Jacobians needed there: only the fold's own)
        cs = np.array([-h, 0.0, h])
        r = np.array([br.solve(u0 + c * null, null, jac)[1] for c in cs])
        c1, c2 = (r[2] - r[0]) / (2 * h), (r[2] - 2 * r[1] + r[0]) / (2 * h * h)
        if c2 == 0.0:
            raise ShootingError(f"fold at torque {torque:g} N m: the speed is linear along the null direction "
                                f"near {r[1]:.2f} rpm (no fold)")
        sign = -1.0 if c2 < 0 else 1.0  # -1: a maximum of rpm(c)
        k = int(np.argmin(sign * r))
        offset = float(null @ (u0 - np.append(y.reshape(-1) / br.w, rpm / br.p_scale)))
        if best is None or sign * r[k] < sign * best[0]:
            best = (float(r[k]), offset + float(cs[k]))
        vertex = -c1 / (2 * c2)
        if abs(vertex) <= 0.5 * h and abs(c2) * h * h <= 2.0 * settings.drop_rpm:
            break
        # move to the vertex (at most 3 h) and narrow the three planes to a drop of about drop_rpm
        u0 = u0 + float(np.clip(vertex, -3 * h, 3 * h)) * null
        h = float(np.clip(np.sqrt(settings.drop_rpm / abs(c2)), 0.25 * h, 2.0 * h))
    else:
        raise ShootingError(f"fold at torque {torque:g} N m: the parabola's vertex did not settle within "
                            f"{settings.max_fits} fits (last speeds {r.round(3).tolist()} rpm)")
    origin = np.append(y.reshape(-1) / br.w, rpm / br.p_scale)
    vertex_c = offset + vertex
    fold = br.correct(origin + vertex_c * null, null, jac)
    if sign * best[0] < sign * fold.orbit.value:  # a corner (grazing) sharper than the parabola: the extreme point
        fold = br.correct(origin + best[1] * null, null, jac)
    new_null = _null_direction(fold.jac, br.n, null)
    return FoldPoint(rpm=fold.orbit.value, torque=float(torque), df=fold.orbit.df, curvature=float(c2), orbit=fold.orbit,
                     null=new_null, jac=fold.jac)


def fold_curve(model: Model, seed: FoldPoint, torque_range: tuple[float, float], settings: FoldSettings, *,
               dtorque: float = 100.0, min_dtorque: float = 12.5, max_dtorque: float | None = None,
               executor: Executor | None = None) -> FoldCurve:
    """The fold curve through ``seed`` over ``torque_range`` (N m), tracked in torque steps of
    ``dtorque`` (N m; halved to ``min_dtorque`` where a step fails, grown back to ``max_dtorque``,
    default ``dtorque``: the curve is drawn straight between its points),
    each fold located by :func:`locate_fold` from the prediction of the last two. Stops at the ends
    of ``torque_range``, where the speed leaves ``settings.rpm_range``, at a cusp (the curvature of
    the speed along the null direction falls below ``CUSP_FRACTION`` of the curve's largest or
    changes sign), or where no step of ``min_dtorque`` converges; ``stop_low`` / ``stop_high`` say which."""
    max_dtorque = float(dtorque) if max_dtorque is None else float(max_dtorque)
    own = executor is None
    pool = executor or ThreadPoolExecutor(max_workers=2)
    lo_t, hi_t = torque_range
    lo_r, hi_r = settings.rpm_range
    runs: dict[int, tuple[list[FoldPoint], str]] = {}
    try:
        for direction in (1, -1):
            pts, step, reason = [seed], float(dtorque), ""
            while True:
                last = pts[-1]
                if (direction > 0 and last.torque >= hi_t) or (direction < 0 and last.torque <= lo_t):
                    reason = f"reached torque {last.torque:g} N m"
                    break
                torque = float(np.clip(last.torque + direction * step, lo_t, hi_t))
                if len(pts) >= 2:
                    prev = pts[-2]
                    w = (torque - last.torque) / (last.torque - prev.torque)
                    rpm = last.rpm + w * (last.rpm - prev.rpm)
                    states = last.orbit.segment_states + w * (last.orbit.segment_states - prev.orbit.segment_states)
                else:
                    rpm, states = last.rpm, last.orbit.segment_states
                try:
                    try:  # the last fold's Jacobian as the chord (Broyden-updated); a fresh one if that fails
                        p = locate_fold(model, torque, states, rpm, settings, pool, null=last.null, jac=last.jac)
                    except (ShootingError, SolverError):
                        p = locate_fold(model, torque, states, rpm, settings, pool, null=last.null)
                    if np.sign(p.curvature) != np.sign(seed.curvature):
                        raise _Cusp(f"the fold's curvature changed sign at torque {torque:g} N m ({p.rpm:.1f} rpm)")
                except (ShootingError, SolverError, _Cusp) as e:
                    step *= 0.5
                    if step < min_dtorque:
                        reason = (f"cusp near torque {last.torque:g}..{torque:g} N m, {last.rpm:.1f} rpm: {e}"
                                  if isinstance(e, _Cusp) else
                                  f"lost at torque {torque:g} N m near {rpm:.1f} rpm: {e}")
                        break
                    continue
                if not lo_r <= p.rpm <= hi_r:
                    reason = f"left the speed range at torque {torque:g} N m ({p.rpm:.1f} rpm)"
                    break
                pts.append(p)
                largest = max(abs(q.curvature) for q in pts)
                if abs(p.curvature) < CUSP_FRACTION * largest:
                    reason = (f"cusp near torque {torque:g} N m, {p.rpm:.1f} rpm (curvature {p.curvature:.3g} rpm, "
                              f"{abs(p.curvature) / largest:.2f} of the curve's largest)")
                    break
                step = min(1.5 * step, max_dtorque)
            runs[direction] = (pts, reason)
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    low, high = runs[-1], runs[1]
    return FoldCurve(points=low[0][::-1] + high[0][1:], stop_low=low[1], stop_high=high[1])


class _Cusp(Exception):
    pass


def y_scale_of(model: Model, orbit: PeriodicOrbit) -> float:
    """The state unit of the scaled unknowns: F0, the static mesh deflection (backlash units)."""
    return static_deflection(model, orbit.segments[0])
