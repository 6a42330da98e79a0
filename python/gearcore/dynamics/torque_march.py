"""Following a point of a frequency response (a fold, a grazing) over the torque: steps up and down
from a seed, each point predicted linearly from the last two, the step halved where one fails and
grown back after a success. Shared by :func:`fold_curve` and :func:`grazing_curve`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generic, Protocol, Sequence, TypeVar

import numpy as np

from ..simulate import SolverError

#: the curves step LONG_STEP_FACTOR times ``dtorque`` from a point of their ladder where that step's
#: chord lies at most this far (rev/min) off the parabola through the last three points: on the
#: issue's case the curves flatten above ~1200 N m (fold speeds within 1-25 rpm over 1200-2000 N m)
CHORD_RPM = 0.25
LONG_STEP_FACTOR = 2.0


class _OnCurve(Protocol):
    @property
    def rpm(self) -> float: ...

    @property
    def torque(self) -> float: ...


P = TypeVar("P", bound=_OnCurve)


@dataclass
class TorqueMarch(Generic[P]):
    """The points over torque (increasing) and why the march stopped at each end."""

    points: list[P]
    stop_low: str
    stop_high: str


def extrapolation_weight(points: Sequence[_OnCurve], torque: float) -> float:
    """w such that q(torque) ~ q_last + w (q_last - q_prev) predicts any quantity q linearly from
    the last two points (0 with one point); ``torque`` in N m, w dimensionless."""
    if len(points) < 2:
        return 0.0
    last, prev = points[-1], points[-2]
    return (float(torque) - last.torque) / (last.torque - prev.torque)


def march_in_torque(seed: P, torque_range: tuple[float, float], rpm_range: tuple[float, float],
                    step: Callable[[float, list[P]], P], *, dtorque: float = 100.0, min_dtorque: float = 12.5,
                    max_dtorque: float | None = None, max_move_rpm: float | None = None,
                    chord_rpm: float | None = None, long_dtorque: float | None = None,
                    failure: Callable[[Exception, P, float], str] | None = None,
                    after: Callable[[list[P]], str] | None = None) -> TorqueMarch[P]:
    """From ``seed`` up to ``torque_range[1]`` and down to ``torque_range[0]`` (N m): ``step(torque,
    points)`` gives the point at ``torque`` from the points so far (in march order, the last
    nearest) or raises ``SolverError`` (a ``ShootingError`` included); steps of ``dtorque`` (N m),
    halved down to ``min_dtorque`` (N m) where one fails, grown 1.5-fold after a success up to
    ``max_dtorque`` (N m, default ``dtorque``) and, with ``max_move_rpm`` (rev/min), to the step in
    which the speed would move that much at the last step's slope (the curve is drawn straight
    between its points: where it moves fast it also bends most). With ``chord_rpm`` (rev/min) and
    ``long_dtorque`` (N m, a multiple of ``dtorque``) a point on the ladder of ``dtorque`` steps from
    the seed is followed by a step of ``long_dtorque`` where the curve is nearly straight: where the
    chord of that step lies at most ``chord_rpm`` off the parabola through the last three points
    (|rpm''| h^2 / 8); the points stay on the ladder, a subset of the plain march's where no step
    fails. Each direction stops at the end of the torque range,
    where the point's speed leaves ``rpm_range`` (rev/min), where ``after(points)`` (called on each
    accepted point) returns a reason, or where no step of ``min_dtorque`` succeeds: the reason is
    then ``failure(error, last point, torque)`` (default "lost at torque ...")."""
    lo_t, hi_t = torque_range
    lo_r, hi_r = rpm_range
    max_dtorque = float(dtorque) if max_dtorque is None else float(max_dtorque)
    runs: dict[int, tuple[list[P], str]] = {}
    for direction in (1, -1):
        pts, h, reason = [seed], float(dtorque), ""
        while True:
            last = pts[-1]
            if (direction > 0 and last.torque >= hi_t) or (direction < 0 and last.torque <= lo_t):
                reason = f"reached torque {last.torque:g} N m"
                break
            torque = float(np.clip(last.torque + direction * h, lo_t, hi_t))
            try:
                p = step(torque, pts)
            except SolverError as e:
                h *= 0.5
                if h < min_dtorque:
                    reason = (failure(e, last, torque) if failure is not None else
                              f"lost at torque {torque:g} N m near {last.rpm:.1f} rpm: {e}")
                    break
                continue
            if not lo_r <= p.rpm <= hi_r:
                reason = f"left the speed range at torque {torque:g} N m ({p.rpm:.1f} rpm)"
                break
            pts.append(p)
            reason = after(pts) if after is not None else ""
            if reason:
                break
            h = min(1.5 * h, max_dtorque)
            rung = (p.torque - seed.torque) / float(dtorque)
            if (long_dtorque is not None and h >= max_dtorque and abs(rung - round(rung)) < 1e-9
                    and _straight_step(pts, chord_rpm, long_dtorque) >= long_dtorque):
                h = float(long_dtorque)
            slope = abs(p.rpm - last.rpm) / abs(p.torque - last.torque)
            if max_move_rpm is not None and slope > 0:
                h = max(min(h, max_move_rpm / slope), float(min_dtorque))
        runs[direction] = (pts, reason)
    low, high = runs[-1], runs[1]
    return TorqueMarch(points=low[0][::-1] + high[0][1:], stop_low=low[1], stop_high=high[1])


def _straight_step(points: Sequence[_OnCurve], chord_rpm: float | None, long_dtorque: float | None) -> float:
    """The torque step (N m) over which a chord lies ``chord_rpm`` (rev/min) off the parabola through
    the last three points, at most ``long_dtorque`` (N m); 0 without both or three points."""
    if chord_rpm is None or long_dtorque is None or len(points) < 3:
        return 0.0
    (t0, r0), (t1, r1), (t2, r2) = ((q.torque, q.rpm) for q in points[-3:])
    second = 2.0 * ((r2 - r1) / (t2 - t1) - (r1 - r0) / (t1 - t0)) / (t2 - t0)  # d2(rpm)/dT2, rpm / (N m)^2
    if second == 0.0:
        return float(long_dtorque)
    return float(min(np.sqrt(8.0 * chord_rpm / abs(second)), long_dtorque))
