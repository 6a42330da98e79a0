"""A ramp set read as a steady measurement set: quasi-steady windows of whole pinion revolutions
(docs/runup.md, "Diagnosis from run-ups").

Each window is N whole revolutions of a measured ramp (from one pass of the pinion's marker to the
N-th after it) around a chosen speed, made a :class:`~gearcore.data.measurement.MeasurementPoint`
at its own measured mean speed, with the measured pinion angle, so that whatever reads a steady set
(the diagnosis) compares it with the steady response at that speed on the angle.

**Quasi-steady.** Read on the angle at the mean speed, the window's harmonic h of the mesh frequency
is a line whose response changes across the window by about span_h · |d ln H/dω|, span_h = h·Δf_mesh
the change of its frequency over the window and H the mesh mode's linear response, for which
|d ln H/dω| ≈ 1 / |f − f_n + i ξ f_n| (in Hz): one over the distance from the natural frequency,
floored at the half-power half-bandwidth ξ f_n. A window is quasi-steady when, for every mesh
harmonic the model's stiffness wave holds (at least the first three: the static TE's) and every
linear mode of the nominal model,

    h·Δf_mesh / √((h·f_mesh − f_n)² + (ξ f_n)²) ≤ κ   (``max_response_change``, default 0.1),

which bounds the residual that reading it as steady leaves at κ/√12 (3 % for κ = 0.1) of that line:
the response varies linearly across the window, by ±κ/2 about its middle. The second condition of a
swept resonance, the sweep rate r_h = 2π h·df_mesh/dt ≤ κ (2π ξ f_n)², follows from the first where
the window lasts longer than the decay time 1/(2π ξ f_n) (every window of a rig's run-up does, and
both are checked).

**Contact.** The criterion is that of the linear modes. Where the nominal model loses contact at
the window's speed and torque (its steady response separates or hits the back flank), the response
moves with speed and history faster than any linear mode says (a run-up there is on the branch it
jumped to), so such a window is refused too (``contact_loss = "refuse"``, one steady simulation a
window) unless asked to keep it. Windows that break a condition are refused, each with its figure,
never passed on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..analysis import linear_modes_hz
from ..model import Model
from ..simulate import simulate
from .measurement import MeasurementPoint, MeasurementSet
from .ramp_set import RampRecord, RampSet

#: the largest relative change of a mesh harmonic's linear response across a window (dimensionless)
MAX_RESPONSE_CHANGE = 0.1
#: the fewest mesh harmonics the criterion looks at (1..this; more where the stiffness wave has more)
MESH_HARMONICS = 3
#: pinion revolutions per window
WINDOW_REVS = 2


@dataclass(frozen=True)
class RampWindow:
    """One window of a ramp: where it lies, its speed, and the quasi-steady figures."""

    ramp: str                  #: the ramp's file
    name: str                  #: the window's record name in the steady set
    start: int                 #: first sample in the ramp record
    stop: int                  #: one past the last sample
    target_rpm: float          #: the speed asked for, rev/min
    rpm: float                 #: measured mean speed over the window, rev/min
    rpm_change: float          #: measured speed at the end minus at the start, rev/min
    response_change: float     #: the largest h·Δf_mesh / √((h f_mesh − f_n)² + (ξ f_n)²) (dimensionless)
    sweep_rate_ratio: float    #: the largest r_h / (2π ξ f_n)² (dimensionless)
    accepted: bool
    reason: str = ""           #: why refused ("" when accepted)


@dataclass(eq=False)
class RampWindows:
    """The steady set made of a ramp set's quasi-steady windows, and every window looked at."""

    measurement: MeasurementSet
    windows: list[RampWindow] = field(default_factory=list)

    @property
    def refused(self) -> list[RampWindow]:
        """The windows that broke the quasi-steady criterion."""
        return [w for w in self.windows if not w.accepted]


def quasi_steady_figures(model: Model, torque_Nm: float, rpm: float, rpm_change: float, duration_s: float
                         ) -> tuple[float, float]:
    """(response change, sweep-rate ratio) of a window at mean speed ``rpm`` (rev/min) whose speed
    changes by ``rpm_change`` (rev/min) over ``duration_s`` (s), at pinion torque ``torque_Nm``
    (N·m): the largest h·Δf_mesh / √((h f_mesh − f_n)² + (ξ f_n)²) and r_h / (2π ξ f_n)² over the
    mesh harmonics of the model's stiffness wave (at least MESH_HARMONICS) and its linear modes
    (module docstring)."""
    z1 = int(model["gear.teeth"][0])
    xi = float(model["mesh.damping_ratio"])
    modes = linear_modes_hz(model, torque_Nm, rpm)
    f_mesh = z1 * rpm / 60.0
    df_mesh = z1 * abs(rpm_change) / 60.0
    change, sweep = 0.0, 0.0
    harmonics = max(MESH_HARMONICS, int(model["mesh.stiffness_harmonics"]))
    for fn in modes:
        half_band = max(xi, 1e-6) * fn
        for h in range(1, harmonics + 1):
            change = max(change, h * df_mesh / math.hypot(h * f_mesh - fn, half_band))
            rate = 2.0 * math.pi * h * df_mesh / duration_s
            sweep = max(sweep, rate / (2.0 * math.pi * half_band) ** 2)
    return change, sweep


def _window_at(ramp: RampRecord, target_rpm: float, revs: int) -> tuple[int, int] | None:
    """Sample range of the ``revs`` whole revolutions, marker to marker, whose middle is nearest
    where the measured speed passes ``target_rpm``; None when the ramp does not reach it."""
    speed = np.asarray(ramp.speed_rpm, float)
    theta = np.asarray(ramp.pinion_angle_rad, float)
    side = np.sign(speed - target_rpm)
    cross = np.flatnonzero(side[:-1] * side[1:] <= 0)
    if cross.size == 0:
        return None
    i = int(cross[0])
    k_mid = theta[i] / (2.0 * np.pi)
    k0 = int(math.floor(k_mid - 0.5 * revs + 0.5))
    a0, a1 = 2.0 * np.pi * k0, 2.0 * np.pi * (k0 + revs)
    if a0 < theta[0] or a1 > theta[-1]:
        return None
    start = int(np.searchsorted(theta, a0, side="left"))
    stop = int(np.searchsorted(theta, a1, side="left"))
    return start, stop


def ramp_windows(ramps: RampSet, speeds_rpm: Sequence[float] | None = None, window_revs: int = WINDOW_REVS,
                 max_response_change: float = MAX_RESPONSE_CHANGE, windows_per_ramp: int = 9,
                 model: Model | None = None, contact_loss: str = "refuse") -> RampWindows:
    """The steady measurement set of ``ramps``' quasi-steady windows (module docstring).

    ``speeds_rpm``: the pinion speeds (rev/min) to take a window at, on every ramp (default:
    ``windows_per_ramp``, a count, evenly spaced over each ramp's measured range, a window's speed
    change inside its ends); ``window_revs``: pinion revolutions per window (a count, >= 1);
    ``max_response_change``: κ of the criterion (dimensionless, > 0); ``model``: the nominal model
    whose linear modes and damping ratio the criterion uses (default: the set's); ``contact_loss``:
    "refuse" a window where the nominal model's steady response loses contact, or "keep" it. A window is a
    record at its measured mean speed; the set's quantity is the ramp set's, its points carry the
    measured pinion angle from the window's first marker. ValueError when no window passes."""
    if not (isinstance(window_revs, int) and window_revs >= 1):
        raise ValueError(f"window_revs = {window_revs!r}: expected a whole number of pinion revolutions >= 1")
    if not (math.isfinite(max_response_change) and max_response_change > 0):
        raise ValueError(f"max_response_change = {max_response_change!r}: expected a number > 0 (dimensionless)")
    if speeds_rpm is None and not (isinstance(windows_per_ramp, int) and windows_per_ramp >= 1):
        raise ValueError(f"windows_per_ramp = {windows_per_ramp!r}: expected a count >= 1")
    if speeds_rpm is not None:
        bad = [s for s in speeds_rpm if not (math.isfinite(float(s)) and float(s) > 0)]
        if bad or not len(speeds_rpm):
            raise ValueError(f"speeds_rpm = {list(speeds_rpm)!r}: expected pinion speeds > 0 rev/min")
    if contact_loss not in ("refuse", "keep"):
        raise ValueError(f"contact_loss = {contact_loss!r}: expected 'refuse' or 'keep'")
    nominal = ramps.load_model() if model is None else model
    points: list[MeasurementPoint] = []
    windows: list[RampWindow] = []
    for ramp in ramps.ramps:
        speed = np.asarray(ramp.speed_rpm, float)
        lo, hi = float(speed.min()), float(speed.max())
        if speeds_rpm is None:
            inset = 0.02 * (hi - lo)
            targets = list(np.linspace(lo + inset, hi - inset, windows_per_ramp)) if windows_per_ramp > 1 else \
                [0.5 * (lo + hi)]
        else:
            targets = [float(s) for s in speeds_rpm]
        stem = ramp.file.rsplit(".", 1)[0]
        for j, target in enumerate(targets):
            span = _window_at(ramp, target, window_revs)
            name = f"{stem}_w{j:02d}.csv"
            if span is None:
                windows.append(RampWindow(ramp.file, name, 0, 0, target, math.nan, math.nan, math.nan, math.nan, False,
                                          f"the ramp does not hold {window_revs} whole revolutions around "
                                          f"{target:.5g} rpm (measured {lo:.5g} .. {hi:.5g} rpm)"))
                continue
            start, stop = span
            t = np.asarray(ramp.t[start:stop], float)
            theta = np.asarray(ramp.pinion_angle_rad[start:stop], float)
            k0 = math.floor(theta[0] / (2.0 * np.pi) + 1e-9)
            theta = theta - 2.0 * np.pi * k0
            step = float(np.median(np.diff(t)))
            duration = t.size * step
            rpm = float((theta[-1] - theta[0]) / (t[-1] - t[0]) * 60.0 / (2.0 * np.pi))
            rpm_change = float(speed[stop - 1] - speed[start])
            change, sweep = quasi_steady_figures(nominal, ramp.torque, rpm, rpm_change, duration)
            ok = change <= max_response_change and sweep <= max_response_change
            reason = "" if ok else (f"not quasi-steady: the speed changes by {rpm_change:+.4g} rpm across the window, "
                                    f"a mesh harmonic's response by {change:.3g} (at most {max_response_change:g}); "
                                    f"sweep rate {sweep:.3g} of (2 pi xi fn)^2")
            if ok and contact_loss == "refuse":
                steady = simulate(nominal, rpm, float(ramp.torque))
                if steady.separations or steady.back_impacts:
                    ok = False
                    reason = (f"the nominal model loses contact at {rpm:.5g} rpm and {float(ramp.torque):g} N*m "
                              f"({steady.separations} separations, {steady.back_impacts} back-flank impacts in its steady "
                              f"record): the ramp's response there is not a steady one")
            windows.append(RampWindow(ramp.file, name, start, stop, target, rpm, rpm_change, change, sweep, ok, reason))
            if ok:
                dte = np.asarray(ramp.dte[start:stop], float)
                points.append(MeasurementPoint(file=name, rpm=rpm, torque=float(ramp.torque), t=t - t[0], dte=dte,
                                               nominal_rpm=rpm, pinion_angle_rad=theta, ratio=ramp.ratio))
    if not points:
        reasons = "; ".join(f"{w.ramp} at {w.target_rpm:.5g} rpm: {w.reason}" for w in windows[:3])
        raise ValueError(f"{ramps.path}: no quasi-steady window of {window_revs} revolutions; {reasons}")
    refused = [w for w in windows if not w.accepted]
    warnings = list(ramps.warnings) + [f"{w.ramp}: window at {w.target_rpm:.5g} rpm refused: {w.reason}"
                                       for w in refused]
    rb1 = float(nominal.geometry["base_radius_m"][0])
    ms = MeasurementSet(path=ramps.path, model=ramps.model, description=f"quasi-steady windows of {ramps.description}",
                        quantity=ramps.quantity, unit="rad", reference=ramps.reference, points=points,
                        base_radius_m=rb1, counts_per_rev=ramps.counts_per_rev, teeth=ramps.teeth, warnings=warnings)
    return RampWindows(ms, windows)


__all__ = ["MAX_RESPONSE_CHANGE", "MESH_HARMONICS", "RampWindow", "RampWindows", "WINDOW_REVS", "quasi_steady_figures",
           "ramp_windows"]
