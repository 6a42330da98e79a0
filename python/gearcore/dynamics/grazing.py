"""Grazing: where a periodic orbit first touches the drive-flank boundary, as a root of its least
penetration, and the curve of such points over speed and torque.

The drive flank is in contact while the penetration delta(t) = x(t) - s(t) - b(t) > 0 (x = S/B, b the
gap and s the shift of the TE, both in backlash units: docs/model.md §4-5; ``gearcore._core.excitation``
gives b and s, so the contact condition is the core's, not a copy). The orbit's least penetration
g = min_t delta(t) over its period is positive on an orbit that never loses contact, negative on
one that separates in some mesh period, and zero where the orbit grazes: drive-flank separation
begins or ends there in one more mesh period. g is a continuous function of speed and torque along a
branch, so grazing is located as its root (secant in speed at fixed torque) and continued over
torque by predicting each point from the last two.
"""
from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _core
from ..model import Model
from ..simulate import SolverError
from .flow_map import DEFAULT_SEGMENTS, shooting_matrix, variational_parameter
from .periodic_orbit import PeriodicOrbit, ShootingError, initial_states, newton, orbit_at, periodic_orbit
from .torque_march import CHORD_RPM, LONG_STEP_FACTOR, extrapolation_weight, march_in_torque


#: |least penetration| accepted as a root without a sign change seen (dimensionless)
ROOT_PENETRATION = 1e-7
#: a DF change larger than this (relative) between neighbouring root iterates: another branch
JUMP_DF = 0.1
#: an unbracketed secant step whose orbit fails is halved toward the last iterate at most this often
#: (each failure is a Newton run to its iteration limit)
HALVINGS = 3
#: along a grazing curve the probes come as near the predicted root as a quarter of ``probe_rpm``
PROBE_FLOOR = 0.25


def least_penetration(model: Model, orbit: PeriodicOrbit) -> float:
    """The orbit's least drive-flank penetration min_t (x - s - b) over its period (dimensionless,
    backlash units; < 0: the drive flank separates). The sampled minimum is refined by the
    parabola through it and its two neighbours (the samples are ``samples_per_mesh`` per mesh period)."""
    fm = float(orbit.segments[0].mesh_frequency_hz)
    t, x = [], []
    for start, r in zip(orbit.boundaries[:-1], orbit.segments):
        t.append(np.asarray(r.t, float) + float(start) / fm)  # each segment's record starts at its own t = 0
        x.append(np.asarray(r.x, float))
    t_s, x_all = np.concatenate(t), np.concatenate(x)
    ex = _core.excitation(model.config, float(orbit.rpm), float(orbit.torque), t_s.tolist())
    delta = x_all - np.asarray(ex["shift"]) - np.asarray(ex["gap"])
    k = int(np.argmin(delta))
    a, b, c = delta[k - 1], delta[k], delta[(k + 1) % delta.size]  # the record is periodic: wrap round
    curvature = a - 2.0 * b + c
    if curvature <= 0.0:
        return float(b)
    offset = 0.5 * (a - c) / curvature  # vertex of the parabola, in samples from k (|offset| <= 1/2)
    return float(b - 0.25 * (a - c) * offset)


def orbit(model: Model, rpm: float, torque: float, guess: Any, *, forcing_period_map: bool = False,
          segments: int = DEFAULT_SEGMENTS, tol: float = 1e-8, max_iterations: int = 12,
          executor: Executor | None = None, **options: Any) -> PeriodicOrbit:
    """The periodic orbit at ``rpm`` (rev/min) and ``torque`` (N m) near ``guess``: on the
    revolution map (:func:`periodic_orbit`), or with ``forcing_period_map`` over one forcing period
    (a mesh period for a model forced at mesh orders only: z1 times cheaper), with ``segments``
    shooting segments (a count), Newton tolerance ``tol`` (dimensionless state) and at most
    ``max_iterations`` (a count) Newton iterations; ``options`` as for :func:`periodic_orbit`.
    The orbit carries dP_i/drpm (``segment_dparam``) where the variational equations give it with
    Newton's own evaluations (:func:`speed_sensitivity` then predicts the orbit at another speed);
    a guess whose residual and Newton step are within ``tol`` is the orbit (``accept_start``)."""
    with_param = variational_parameter(model, "rpm", options.get("jacobian_method", "auto"))
    if not forcing_period_map:
        return periodic_orbit(model, rpm, torque, guess=guess, segments=segments, tol=tol, max_iterations=max_iterations,
                              with_param=with_param, accept_start=True, executor=executor, **options)
    from .period_doubling import PeriodMap

    with PeriodMap(model, rpm, torque, "rpm", periods=1, segments=segments, executor=executor, **options) as fmap:
        sol = newton(fmap, float(rpm), initial_states(fmap, float(rpm), guess), tol, max_iterations, accept_start=True)
        return orbit_at(fmap, float(rpm), sol, with_param=with_param and fmap.variational_param)


def speed_sensitivity(o: PeriodicOrbit) -> np.ndarray | None:
    """dY/drpm (m x n, per rev/min; dimensionless states) of the segment states Y of the orbit
    ``o`` along its family at fixed torque: from the shooting equations A dY + dP/drpm drpm = 0 (A
    the shooting matrix at the orbit), or None where ``o`` carries no dP_i/drpm or A is singular."""
    if o.segment_dparam is None or o.param != "rpm":
        return None
    try:
        d = -np.linalg.solve(shooting_matrix(o.segment_jacobians), np.asarray(o.segment_dparam, float).reshape(-1))
    except np.linalg.LinAlgError:
        return None
    return d.reshape(o.segment_states.shape)


def states_at(o: PeriodicOrbit, rpm: float) -> np.ndarray:
    """The segment states of the orbit ``o`` moved to ``rpm`` (rev/min) to first order along its
    family (:func:`speed_sensitivity`; unmoved where it has none): a Newton start whose error is of
    second order in the move (on the issue's case 1-2 Newton iterations fewer a root iterate)."""
    d = speed_sensitivity(o)
    return o.segment_states if d is None else o.segment_states + d * (float(rpm) - o.rpm)


@dataclass(frozen=True)
class GrazingPoint:
    """A grazing orbit: speed (rev/min), torque (N m), DF and the orbit (least penetration ~ 0);
    ``df`` is the dynamic factor (dimensionless)."""

    rpm: float
    torque: float
    df: float
    least_penetration: float   #: dimensionless, backlash units (the root's residual)
    orbit: PeriodicOrbit = field(repr=False)
    slope: float = 0.0         #: d(least penetration)/d(rpm) at the root, per rev/min (> 0: contact held above)


@dataclass
class GrazingCurve:
    """Grazing points over torque (increasing) and why the tracking stopped at each end."""

    points: list[GrazingPoint]
    stop_low: str = ""
    stop_high: str = ""


def grazing_at_torque(model: Model, torque: float, rpm_a: float, rpm_b: float, guess: Any = None, *,
                      tol_rpm: float = 0.01, max_iterations: int = 20, orbit_options: dict[str, Any] | None = None,
                      executor: Executor | None = None) -> GrazingPoint:
    """The speed (rev/min) near ``rpm_a``..``rpm_b`` where the orbit continued from ``guess`` (at
    ``torque``, N m) grazes the drive flank: the secant root of :func:`least_penetration` in speed,
    bracketed (regula falsi, Illinois) once the two signs are seen; ``tol_rpm`` (rev/min) ends it.
    ``orbit_options`` go to :func:`orbit`; at most ``max_iterations`` (a count) secant steps.
    Raises ShootingError where an orbit cannot be held or no root is reached."""
    opts = dict(orbit_options or {})

    def g(rpm: float, start: Any, near: PeriodicOrbit | None = None) -> tuple[float, PeriodicOrbit]:
        if isinstance(start, PeriodicOrbit):  # a neighbouring iterate: its orbit moved to this speed
            start = states_at(start, rpm)
        o = orbit(model, rpm, torque, start, executor=executor, **opts)
        if near is not None and abs(o.df - near.df) > JUMP_DF * near.df:
            raise ShootingError(f"grazing at torque {torque:g} N m: at {rpm:g} rpm Newton went to another branch "
                                f"(DF {o.df:.4g}, {near.df:.4g} at {near.rpm:g} rpm)")
        return least_penetration(model, o), o

    ga, oa = g(rpm_a, guess.segment_states if isinstance(guess, PeriodicOrbit) else guess)  # the caller's start as given
    gb, ob = g(rpm_b, oa, oa)
    bracket = ga * gb < 0
    first_step = abs(rpm_b - rpm_a)
    beyond: float | None = None  # the nearest speed past the last iterate where no orbit was found (a fold lies between)
    for _ in range(max_iterations):
        if gb == ga:
            raise ShootingError(f"grazing at torque {torque:g} N m: least penetration flat between {rpm_a:g} and "
                                f"{rpm_b:g} rpm")
        rpm_c = rpm_b - gb * (rpm_b - rpm_a) / (gb - ga)
        if not bracket:  # secant: at most twice the last step and the first (the root lies near; past a fold
            # beside the grazing there is no orbit, and each Newton run that finds none costs tens of evaluations)
            step = 2.0 * min(abs(rpm_b - rpm_a), first_step)
            rpm_c = float(np.clip(rpm_c, rpm_b - step, rpm_b + step))
            if beyond is not None and (rpm_c - rpm_b) * (beyond - rpm_b) > 0:  # at most halfway to the failure
                if abs(beyond - rpm_b) < tol_rpm:
                    raise ShootingError(f"grazing at torque {torque:g} N m: no root before {beyond:g} rpm, where the "
                                        f"branch ends (least penetration {gb:.3e} at {rpm_b:g} rpm)")
                rpm_c = rpm_b + float(np.clip(rpm_c - rpm_b, -0.5 * abs(beyond - rpm_b), 0.5 * abs(beyond - rpm_b)))
        for _halving in range(HALVINGS + 1):  # past a fold next to the grazing there is no orbit on this branch: step back
            near = ob if abs(rpm_c - rpm_b) <= abs(rpm_c - rpm_a) else oa
            try:
                if rpm_c <= 0:
                    raise ShootingError(f"grazing at torque {torque:g} N m: the secant left the speeds > 0")
                gc, oc = g(rpm_c, near, near)
                break
            except (ShootingError, SolverError):
                if bracket or _halving == HALVINGS:
                    raise
                beyond = rpm_c
                rpm_c = 0.5 * (rpm_c + rpm_b)
        if gc == 0.0 or abs(rpm_c - rpm_b) < tol_rpm and (bracket or gc * gb < 0 or abs(gc) <= ROOT_PENETRATION):
            return GrazingPoint(rpm_c, float(torque), oc.df, gc, oc, slope=float((gc - gb) / (rpm_c - rpm_b)))
        if not bracket or gc * gb < 0:  # secant, or the root lies between b and c
            rpm_a, ga, oa = rpm_b, gb, ob
        else:  # Illinois: the end kept twice has its value halved so that it moves too
            ga *= 0.5
        rpm_b, gb, ob = rpm_c, gc, oc
        bracket = bracket or ga * gb < 0
    raise ShootingError(f"grazing at torque {torque:g} N m: no root within {tol_rpm:g} rpm in {max_iterations} "
                        f"secant steps (last {rpm_b:g} rpm, least penetration {gb:.3e})")


def grazing_curve(model: Model, seed: GrazingPoint, torque_range: tuple[float, float], *,
                  rpm_range: tuple[float, float], dtorque: float = 100.0, min_dtorque: float = 12.5,
                  max_dtorque: float | None = None, chord_rpm: float | None = CHORD_RPM, probe_rpm: float = 2.0,
                  tol_rpm: float = 0.01,
                  orbit_options: dict[str, Any] | None = None, executor: Executor | None = None) -> GrazingCurve:
    """The grazing curve through ``seed`` over ``torque_range`` (N m), tracked in torque steps
    ``dtorque`` (N m, halved to ``min_dtorque`` (N m) where a step fails, grown back to
    ``max_dtorque`` (N m), default ``dtorque``; from a point of the ladder of ``dtorque`` steps,
    ``LONG_STEP_FACTOR`` times ``dtorque`` where that step's chord lies within ``chord_rpm``
    (rev/min; None: never) of the parabola through the last three points, :func:`march_in_torque`): each
    point starts from the prediction of the last two (orbit states linear in torque, moved to the
    probe's speed by :func:`speed_sensitivity`; the speed from the parabola through the last three
    where there are three) and probes ``probe_rpm`` and half that (rev/min) to the side where
    contact is held, nearer (down to ``PROBE_FLOOR`` of it) as the parabola and the line agree:
    four times their distance. Each root to ``tol_rpm`` (rev/min). Stops at the ends of ``torque_range`` and where the
    speed leaves ``rpm_range`` (rev/min), or where no step of ``min_dtorque`` converges; says which."""
    opts = dict(orbit_options or {})
    # at the seed (found once, for the first step each way): d(rpm)/d(torque) of the grazing and
    # dY/dT of the seed orbit's segment states at fixed speed (per N m)
    rate: list[tuple[float, np.ndarray | None]] = []

    def seed_rate() -> tuple[float, np.ndarray | None]:
        """-(dg/dT) / (dg/drpm) at the seed and dY/dT, from the orbit at the seed's speed and a torque
        a tenth of ``dtorque`` away."""
        if not rate:
            h = (0.1 if seed.torque + 0.1 * dtorque <= torque_range[1] else -0.1) * dtorque
            try:
                o = orbit(model, seed.rpm, seed.torque + h, seed.orbit.segment_states, executor=executor, **opts)
                g_t = (least_penetration(model, o) - seed.least_penetration) / h
                same = abs(o.df - seed.df) <= JUMP_DF * seed.df
                rate.append((-g_t / seed.slope if seed.slope and same else 0.0,
                             (o.segment_states - seed.orbit.segment_states) / h if same else None))
            except (ShootingError, SolverError):
                rate.append((0.0, None))
        return rate[0]

    def step(torque: float, pts: list[GrazingPoint]) -> GrazingPoint:
        last = pts[-1]
        w = extrapolation_weight(pts, torque)
        probe = probe_rpm
        if w:  # speed and orbit states linear in torque from the last two points
            rpm_line = last.rpm + w * (last.rpm - pts[-2].rpm)
            rpm_guess, states = rpm_line, last.orbit.segment_states + w * (last.orbit.segment_states
                                                                           - pts[-2].orbit.segment_states)
            if len(pts) >= 3:  # the parabola through the last three: nearer, and its distance from the line
                # bounds the prediction's error; the probes come nearer with it (the secant's unbracketed
                # steps are held to twice its first: they must still reach a root a few times that away)
                t3 = np.array([q.torque for q in pts[-3:]])
                rpm_guess = float(np.polyval(np.polyfit(t3, [q.rpm for q in pts[-3:]], 2), torque))
                probe = float(np.clip(4.0 * abs(rpm_guess - rpm_line), PROBE_FLOOR * probe_rpm, probe_rpm))
        else:  # the first step from the seed's own slope in torque: the grazing of the case moves by
            # up to 6 rpm per 100 N m, and a secant started where the seed was can run into a fold beside it
            slope, d_states = seed_rate()
            rpm_line = last.rpm
            rpm_guess = last.rpm + slope * (torque - last.torque)
            states = last.orbit.segment_states + (0.0 if d_states is None else d_states * (torque - last.torque))
        # both probes on the side where contact is held (a fold may lie just past the grazing)
        side = 1.0 if last.slope >= 0 else -1.0
        rpm_a = rpm_guess + side * probe
        d_rpm = speed_sensitivity(last.orbit)  # the states moved from the speed they stand for to the probe's
        start = states if d_rpm is None else states + d_rpm * (rpm_a - rpm_line)
        return grazing_at_torque(model, torque, rpm_a, rpm_guess + 0.5 * side * probe,
                                 start, tol_rpm=tol_rpm, orbit_options=orbit_options, executor=executor)

    run = march_in_torque(seed, torque_range, rpm_range, step, dtorque=dtorque, min_dtorque=min_dtorque,
                          max_dtorque=max_dtorque, chord_rpm=chord_rpm, long_dtorque=LONG_STEP_FACTOR * dtorque)
    return GrazingCurve(points=run.points, stop_low=run.stop_low, stop_high=run.stop_high)
