"""Fold curves over speed and torque: each fold of the frequency response followed in torque.

A fold of the branch at one torque is where the branch turns in speed: the speed component of its
tangent changes sign, and the fold's speed is the extreme speed of the branch there. A fold curve is
followed along a ladder of torques: at each, the branch is continued in speed (the continuation's
own pseudo-arclength march, :mod:`gearcore.dynamics.continuation`) from an orbit a few rev/min
before the predicted fold, through the turn, and the fold located on it (regula falsi on the
tangent's speed component, then the extreme speed of all points computed); the next torque starts
from the orbit before the fold, shifted by the fold's predicted move.

Why not the augmented (Moore-Spence) system, or corrections on hyperplanes across the fold's null
direction: the folds of this model lie in cascades of grazings (the branch turns within 0.1 rpm
while one mesh period after another loses contact), where the map is only piecewise smooth, its
Jacobian jumps across each contact event and the fold is a corner: a Newton system posed at the
fold (singular Jacobian, null vector) is ill-posed there, and so is a chord Newton across the
corner (on the issue's case it stalled at residuals ~4e-4 against 1e-7). The march along the
branch needs only regular points, so it passes corners as ``gearcore frc`` does, and the extreme
speed it finds is the fold's to within the spacing of its points at the turn.

A fold curve ends where the branch at the next torque passes the predicted fold without turning:
at a cusp (the fold meets one of the other kind and both vanish), or, where the last fold was a
corner, at grazing (the fold is made by the contact loss and ends with it).
"""
from __future__ import annotations

from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..model import Model
from ..simulate import SolverError
from .continuation import BranchPoint, _Branch, _march, _progress, static_deflection
from .flow_map import DEFAULT_SEGMENTS, FlowMap
from .periodic_orbit import NOISE_FACTOR, PeriodicOrbit, ShootingError, newton, orbit_at
from .torque_march import CHORD_RPM, LONG_STEP_FACTOR, extrapolation_weight, march_in_torque

#: a fold whose DF differs from the last one's by more than this (relative): another fold
JUMP_DF = 0.25


@dataclass(frozen=True)
class FoldPoint:
    """A fold of the branch at one torque: speed (rev/min), torque (N m), ``df``: the orbit's
    dynamic factor (dimensionless), and ``curvature``: the change of the tangent's speed component per unit arclength across the turn
    (scaled unknowns, dimensionless; < 0: the fold is a speed maximum, its two orbits exist below
    its speed). ``orbit``: the branch orbit of the extreme speed; ``approach``: the orbit before the
    fold where the next torque's march starts; ``corner``: the contact events change across the
    turn (the fold lies at grazing)."""

    rpm: float
    torque: float
    df: float
    curvature: float
    orbit: PeriodicOrbit | None = field(default=None, repr=False)
    approach: PeriodicOrbit | None = field(default=None, repr=False)
    corner: bool = False
    #: d(segment states)/d(torque) of the approach orbit on its branch, per N m (dimensionless states)
    approach_dstates_dtorque: np.ndarray | None = field(default=None, repr=False)
    #: d(segment states)/d(rpm) of the approach orbit on its branch, per rev/min (dimensionless states)
    approach_dstates_drpm: np.ndarray | None = field(default=None, repr=False)
    #: the extended Jacobian of the approach orbit (scaled unknowns, dimensionless)
    approach_jac: np.ndarray | None = field(default=None, repr=False)


@dataclass
class FoldCurve:
    """Fold points over torque (increasing) and why the tracking stopped at each end."""

    points: list[FoldPoint]
    stop_low: str = ""
    stop_high: str = ""


@dataclass
class FoldSettings:
    """Numerics of the fold tracking: ``rpm_range`` (rev/min) scales the speed in the unknowns as in
    :func:`continuation` and bounds the folds; ``y_scale`` (dimensionless, F0) the states."""

    rpm_range: tuple[float, float]
    y_scale: float
    segments: int = DEFAULT_SEGMENTS    #: number of shooting segments per revolution
    tol: float = 1e-8                   #: Newton tolerance on the continuity residual (dimensionless state)
    rtol: float = 1e-10                 #: CVODE's relative tolerance (dimensionless)
    atol: float = 1e-12                 #: CVODE's absolute tolerance on the state (dimensionless)
    samples_per_mesh: int = 32          #: recorded samples per mesh period
    fd_step: float = 1e-4               #: finite-difference step relative to the state range (dimensionless)
    max_corrector_iterations: int = 6   #: number of Newton corrector iterations per point at most
    start_iterations: int = 12          #: number of Newton iterations at most for the march's first orbit
    ds: float = 0.02                    #: first arclength step of the march (scaled unknowns, dimensionless)
    ds_min: float = 1e-3                #: smallest step (dimensionless)
    ds_max: float = 0.06                #: largest step (dimensionless)
    max_turn_deg: float = 20.0          #: largest turn of the tangent per step, degrees
    max_points: int = 40                #: number of march points per torque at most
    locate_iterations: int = 5          #: number of regula falsi steps on the turn
    approach_rpm: float = 4.0           #: how far before the fold the march starts, rev/min
    window_rpm: float = 30.0            #: how far from its start the march looks for the turn, rev/min
    forcing_period_map: bool = False   #: shoot over one forcing period (a mesh period if mesh-forced), not a revolution


def _map(model: Model, torque: float, rpm: float, size: int, s: FoldSettings, executor: Executor,
         param: str = "rpm") -> FlowMap:
    options = dict(samples_per_mesh=s.samples_per_mesh, rtol=s.rtol, atol=s.atol, fd_step=s.fd_step, executor=executor)
    if s.forcing_period_map:
        from .period_doubling import PeriodMap

        fmap: FlowMap = PeriodMap(model, rpm, torque, param, periods=1, segments=s.segments, **options)
    else:
        fmap = FlowMap(model, rpm, torque, param, segments=s.segments, **options)
    fmap.size = size
    return fmap


def _branch(model: Model, torque: float, rpm: float, size: int, s: FoldSettings, executor: Executor) -> _Branch:
    lo, hi = s.rpm_range
    return _Branch(_map(model, torque, rpm, size, s, executor), lo, hi, s.tol, s.max_corrector_iterations, s.y_scale)


def _state_sensitivities(model: Model, torque: float, point: BranchPoint, br: _Branch, s: FoldSettings,
                         executor: Executor) -> tuple[np.ndarray, np.ndarray]:
    """(dY/dT per N m, dY/drpm per rev/min) of the segment states Y of the orbit of ``point`` on
    its branch, from the shooting equations A dY + dP/dT dT + dP/drpm drpm = 0 (A the shooting
    matrix at the point; dP/dT by central differences, 2 revolutions)."""
    orbit = point.orbit
    tmap = _map(model, torque, orbit.value, orbit.segment_states.shape[1], s, executor, param="torque")
    h = 1e-4 * max(abs(torque), 1.0)
    plus, minus = (np.array([v.image for v in tmap.evaluate(orbit.segment_states, torque + d)]) for d in (h, -h))
    a = point.jac[:, : br.n]
    d_torque = -np.linalg.solve(a, ((plus - minus) / (2 * h)).reshape(-1))
    d_rpm = -np.linalg.solve(a, orbit.segment_dparam.reshape(-1))
    return d_torque.reshape(orbit.segment_states.shape), d_rpm.reshape(orbit.segment_states.shape)


class NoFold(ShootingError):
    """The branch passed the window without turning: no fold there."""


class MarchTooLong(ShootingError):
    """The march used its ``max_points`` within the window without turning: it crawls through a
    grazing cascade, and a start a few rev/min away on the same branch crawls the same way (on the
    issue's case, all five times the other starts at that torque were tried, they failed too, at
    13-14 s CPU each)."""


def locate_fold(model: Model, torque: float, segment_states: np.ndarray, rpm: float, settings: FoldSettings,
                executor: Executor, *, direction: int, jac: np.ndarray | None = None) -> FoldPoint:
    """The first fold of the branch at ``torque`` (N m) met from the orbit near ``segment_states``
    (dimensionless; m x n, or a state at the marker) at ``rpm`` (rev/min), marching up in speed
    (``direction`` (dimensionless) +1: a fold that is a speed maximum) or down (-1): see the module
    notes.
    ``jac``: the extended Jacobian (scaled unknowns, dimensionless) of an orbit near the start, for
    a chord Newton there (default: Newton with fresh Jacobians). Raises :class:`NoFold` where the
    branch leaves ``settings.window_rpm`` of the start without turning, :class:`MarchTooLong` where it
    uses ``settings.max_points`` without turning, ShootingError where the march fails."""
    if direction not in (1, -1):
        raise ValueError(f"direction: expected +1 (up in speed) or -1 (down), got {direction!r}")
    y = np.asarray(segment_states, float)
    s = settings
    br = _branch(model, torque, rpm, y.shape[-1], s, executor)
    br.refresh_before_turn = False  # the march needs the turn, not the multipliers at it
    if y.ndim == 1:  # a state at the marker: the segment states of the revolution from it
        y = br.fmap.chain(y, rpm)[0]
    e_p = np.append(np.zeros(br.n), float(direction))
    start = None
    if jac is not None:  # the start at the speed given: chord Newton on the Jacobian of an orbit nearby
        try:
            start = br.correct(np.append(y.reshape(-1) / br.w, rpm / br.p_scale), e_p, jac)
        except (ShootingError, SolverError):
            start = None
    if start is None:  # Newton with fresh Jacobians, to the noise floor of these strongly unstable orbits
        sol = newton(br.fmap, float(rpm), y, NOISE_FACTOR * s.tol, s.start_iterations)
        start = br.point(orbit_at(br.fmap, float(rpm), sol), sol.iterations, e_p)
    br.lo, br.hi = max(s.rpm_range[0], rpm - s.window_rpm), min(s.rpm_range[1], rpm + s.window_rpm)

    def turned(points: list[BranchPoint]) -> str:
        return "turned" if points[-1].tangent[-1] * direction < 0 else ""

    points = [start]
    bar = _progress(False, "rpm", br.lo, br.hi)
    reason = _march(br, points, s.ds, s.ds_min, s.ds_max, s.max_points, s.max_turn_deg, True, s.locate_iterations,
                    bar, until=turned)
    if reason != "turned":
        where = f"at torque {torque:g} N m from {rpm:.2f} rpm"
        if reason.startswith(("reached", "left the range")):
            raise NoFold(f"no fold {where}: the branch passes {br.lo:.1f}..{br.hi:.1f} rpm without turning")
        raise (MarchTooLong if reason.startswith("max_points") else ShootingError)(f"fold {where}: {reason}")
    speeds = np.array([p.orbit.value for p in points])
    k = int(np.argmax(direction * speeds))
    first_back = next(i for i, p in enumerate(points) if p.tangent[-1] * direction < 0)
    a, b = points[first_back - 1], points[first_back]
    curvature = float((b.tangent[-1] - a.tangent[-1]) / max(np.linalg.norm(b.u - a.u), 1e-12))
    corner = len({p.orbit.contact_events for p in points[max(first_back - 1, 0): first_back + 1] + [points[k]]}) > 1
    # the start of the next torque's march: the last point at least approach_rpm / 4 before the fold
    before = [p for p in points[:first_back] if direction * (speeds[k] - p.orbit.value) >= 0.25 * s.approach_rpm]
    approach = min(before or points[:1], key=lambda p: abs(abs(speeds[k] - p.orbit.value) - s.approach_rpm))
    fold = points[k].orbit
    d_torque, d_rpm = _state_sensitivities(model, torque, approach, br, s, executor)
    return FoldPoint(rpm=float(speeds[k]), torque=float(torque), df=fold.df, curvature=curvature, orbit=fold,
                     approach=approach.orbit, corner=corner, approach_dstates_dtorque=d_torque,
                     approach_dstates_drpm=d_rpm, approach_jac=approach.jac)


def fold_curve(model: Model, seed: FoldPoint, torque_range: tuple[float, float], settings: FoldSettings, *,
               dtorque: float = 100.0, min_dtorque: float = 12.5, max_dtorque: float | None = None,
               max_move_rpm: float = 60.0, chord_rpm: float | None = CHORD_RPM, executor: Executor | None = None
               ) -> FoldCurve:
    """The fold curve through ``seed`` over ``torque_range`` (N m), along a ladder of torques in
    steps of ``dtorque`` (N m; halved to ``min_dtorque`` where a step fails, grown back to
    ``max_dtorque``, default ``dtorque``, and to the step over which the fold's speed moves
    ``max_move_rpm`` (rev/min) at the last step's slope: the curve is drawn straight between its
    points, and where it moves fast it bends most: on the issue's case a chord of 100 N m was 2.4 rpm
    off a fold moving 1.1 rpm per N m, one of 55 N m about 0.9); where the curve is nearly straight
    a point of the ladder of ``dtorque`` steps is followed by a step of ``LONG_STEP_FACTOR`` times
    ``dtorque``, where its chord lies within ``chord_rpm`` (rev/min; None: never) of the parabola
    through the last three points (:func:`march_in_torque`). At each
    torque :func:`locate_fold` marches toward the fold from the last two folds' approach orbits
    extrapolated, or (at the first step, and where that fails) from the last fold's approach orbit
    moved in speed by the fold's move predicted from the last two (at the first step from the
    approach orbit's state sensitivities, where that move exceeds ``settings.approach_rpm``); a march
    from one start that crawls out of its points (:class:`MarchTooLong`) fails the step without
    trying the others. Stops at the ends of
    ``torque_range``, where the speed leaves ``settings.rpm_range``, where the branch no longer turns
    (a cusp, or grazing where the last fold was a corner: see the module notes), or where no step
    of ``min_dtorque`` converges; ``stop_low`` / ``stop_high`` say which."""
    own = executor is None
    pool = executor or ThreadPoolExecutor(max_workers=2)
    direction = -1 if seed.curvature > 0 else 1

    def step(torque: float, pts: list[FoldPoint]) -> FoldPoint:
        last = pts[-1]
        w = extrapolation_weight(pts, torque)
        shift = w * (last.rpm - pts[-2].rpm) if w else 0.0  # the fold's move, predicted from the last two

        def start(back_rpm: float, move: float = shift) -> tuple[np.ndarray, float]:
            """The approach orbit, to first order, ``back_rpm`` before the fold moved by ``move`` (rev/min)."""
            rpm = last.rpm + move - direction * back_rpm
            states = (last.approach.segment_states + last.approach_dstates_dtorque * (torque - last.torque)
                      + last.approach_dstates_drpm * (rpm - last.approach.value))
            return states, rpm

        def jumped(p: FoldPoint) -> bool:
            return abs(p.df - last.df) > JUMP_DF * last.df

        # the prediction's error grows with the fold's move (unknown at the first step)
        back = settings.approach_rpm * (1.0 if w else 2.0) + 0.5 * abs(shift)
        p: FoldPoint | None = None
        a, b = last.approach, pts[-2].approach if w else None
        # first from the last two approach orbits, extrapolated, where they lay as far before their folds
        # and the start lies well before the predicted fold: where the fold moves fast (tens of rpm a step)
        # the first-order move of one of them is far off (its dY/drpm grows without bound at the fold)
        if b is not None and abs((last.rpm - a.value) - (pts[-2].rpm - b.value)) <= 0.25 * settings.approach_rpm \
                and direction * (last.rpm + shift - (a.value + w * (a.value - b.value))) >= 0.5 * settings.approach_rpm:
            try:
                p = locate_fold(model, torque, a.segment_states + w * (a.segment_states - b.segment_states),
                                a.value + w * (a.value - b.value), settings, pool, direction=direction,
                                jac=last.approach_jac)
            except MarchTooLong:
                raise
            except (ShootingError, SolverError):  # NoFold included: that start may lie past the fold
                p = None
            p = None if p is None or jumped(p) else p
        if not w:  # the first step: the fold's move from the approach orbit's state sensitivities. Near the fold
            # both dY/dT and dY/drpm point along the branch's null direction, dY/dT ~ -(drpm_fold/dT) dY/drpm
            dy_dt, dy_dr = last.approach_dstates_dtorque.reshape(-1), last.approach_dstates_drpm.reshape(-1)
            move = -float(dy_dt @ dy_dr) / float(dy_dr @ dy_dr) * (torque - last.torque)
            if abs(move) > settings.approach_rpm:  # beyond the margin the unmoved start allows for
                try:
                    p = locate_fold(model, torque, *start(back, move), settings, pool,
                                    direction=direction, jac=last.approach_jac)
                except MarchTooLong:
                    raise
                except (ShootingError, SolverError):
                    p = None
                p = None if p is None or jumped(p) else p
        if p is None:
            try:
                p = locate_fold(model, torque, *start(back), settings, pool, direction=direction, jac=last.approach_jac)
            except (NoFold, MarchTooLong):
                raise
            except (ShootingError, SolverError):  # the start lay past the fold, or too far from the orbit: once more
                p = locate_fold(model, torque, *start(2 * back), settings, pool, direction=direction,
                                jac=last.approach_jac)
        if jumped(p):
            raise ShootingError(f"fold at torque {torque:g} N m: the march reached another fold at {p.rpm:.2f} rpm "
                                f"(DF {p.df:.4g}, {last.df:.4g} at {last.torque:g} N m)")
        return p

    def failure(e: Exception, last: FoldPoint, torque: float) -> str:
        if isinstance(e, NoFold):
            kind = "grazing (the last fold is a corner)" if last.corner else "a cusp"
            return f"ends at {kind} between torque {last.torque:g} and {torque:g} N m near {last.rpm:.1f} rpm: {e}"
        return f"lost at torque {torque:g} N m near {last.rpm:.1f} rpm: {e}"

    try:
        run = march_in_torque(seed, torque_range, settings.rpm_range, step, dtorque=dtorque, min_dtorque=min_dtorque,
                              max_dtorque=max_dtorque, max_move_rpm=max_move_rpm, chord_rpm=chord_rpm,
                              long_dtorque=LONG_STEP_FACTOR * dtorque, failure=failure)
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return FoldCurve(points=run.points, stop_low=run.stop_low, stop_high=run.stop_high)


def y_scale_of(model: Model, orbit: PeriodicOrbit) -> float:
    """The state unit of the scaled unknowns: F0, the static mesh deflection (backlash units)."""
    return static_deflection(model, orbit.segments[0])
