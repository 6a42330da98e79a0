"""Encoder-angle records (``quantity = "angles"``, docs/data-format.md): the two shaft angles as a
rig records them, turned into what the rest of gearcore uses.

From a point file ``t,pinion,gear`` (counts or rad, either sign, any start) this module makes:

- the shaft angles in rad, each turned so that its direction of rotation counts as positive.
  Latched integer counts are interpolated by the elapsed-time method
  (:func:`gearcore.data.encoders.angle_from_counts`), which is much closer to the true angle than
  the counts' staircase;
- the DTE on the pinion, θ1 − (z2/z1)·θ2 (rad, the model's S/Rb1; mean removed: it is arbitrary);
- the tracking angle: the measured pinion angle, never decreasing, zero = the marker, so that
  order tracking follows the real speed (which drifts within a record);
- the measured speed, and the ratio check: a meshing pair turns at exactly z2/z1, so a mean angle
  ratio off by more than :data:`RATIO_TOLERANCE` is an error of the measurement chain. The mesh
  line tells which encoder is wrong: it sits at order z1 of a correct pinion encoder and at order
  z2 of a correct gear encoder.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .encoders import angle_from_counts

#: relative deviation of the mean angle ratio from z2/z1 beyond which a set is inconsistent
RATIO_TOLERANCE = 2e-3
#: fraction of a cycle from which the ratio fit models a shaft's once/twice-per-rev
GEAR_CYCLE_MIN = 0.5


@dataclass(eq=False)
class ShaftAngles:
    """The two measured shaft angles of one record, rad, each increasing with the rotation."""

    pinion_rad: np.ndarray     #: pinion angle at the samples (zero = the pinion's marker)
    gear_rad: np.ndarray       #: gear angle at the samples
    tracking_rad: np.ndarray   #: pinion angle for order tracking: never decreasing
    pinion_sign: int           #: +1, or −1 where the file counted the other way
    gear_sign: int


def shaft_angles(t: np.ndarray, pinion: np.ndarray, gear: np.ndarray, unit: str,
                 counts_per_rev: tuple[float, float] | None, where: str) -> ShaftAngles:
    """The columns of an angles record as :class:`ShaftAngles` (see the module docstring)."""
    out = []
    for name, col, cpr in (("pinion", pinion, counts_per_rev[0] if counts_per_rev else None),
                           ("gear", gear, counts_per_rev[1] if counts_per_rev else None)):
        travel = float(col[-1] - col[0])
        if travel == 0.0:
            raise ValueError(f"{where}: the {name} angle does not move (first and last value {col[0]!r}); "
                             f"expected a record of turning shafts")
        sign = 1 if travel > 0 else -1
        v = sign * col
        if unit == "counts":
            assert cpr is not None
            if np.all(v == np.rint(v)):  # latched counts: interpolate between the edges
                rad = angle_from_counts(t, v, cpr).angle_rad
                track = angle_from_counts(t, v, cpr, monotone=True).angle_rad if name == "pinion" else rad
            else:                         # already interpolated counts
                rad = track = 2.0 * np.pi * v / cpr
        else:
            rad = track = v.astype(float)
        out.append((rad, track, sign))
    # a shaft may dither back across an edge (two counts allowed), not turn back
    rad = out[0][0]
    allowed = 2.5 * 2.0 * np.pi / counts_per_rev[0] if unit == "counts" and counts_per_rev else 0.0
    back = np.maximum.accumulate(rad) - rad
    bad = np.flatnonzero(back > allowed)
    if bad.size:
        r = int(bad[0])
        raise ValueError(f"{where}, line {r + 2}: the pinion angle goes back by {float(back[r]):.4g} rad from its "
                         f"highest value so far; expected a shaft turning one way")
    track = out[0][1]
    return ShaftAngles(pinion_rad=out[0][0], gear_rad=out[1][0], tracking_rad=track,
                       pinion_sign=out[0][2], gear_sign=out[1][2])


def dte_from_angles(pinion_rad: np.ndarray, gear_rad: np.ndarray, teeth: tuple[int, int]) -> np.ndarray:
    """DTE on the pinion, θ1 − (z2/z1)·θ2 (rad), mean removed."""
    z1, z2 = teeth
    d = np.asarray(pinion_rad, float) - (z2 / z1) * np.asarray(gear_rad, float)
    return d - d.mean()


def mean_speed_rpm(t: np.ndarray, angle_rad: np.ndarray) -> float:
    """Mean speed over the record, rev/min: angle travelled / time taken, first to last sample
    (a least-squares slope would weigh a speed drift unevenly)."""
    return float((angle_rad[-1] - angle_rad[0]) / (t[-1] - t[0]) * 60.0 / (2.0 * np.pi))


def speed_profile_rpm(t: np.ndarray, angle_rad: np.ndarray, window_s: float) -> np.ndarray:
    """Speed at each sample, rev/min: the angle's slope over a centred window of ``window_s``
    (clipped at the ends), which averages the mesh-rate wobble and the encoder steps."""
    step = float(np.median(np.diff(t)))
    half = max(1, int(round(0.5 * window_s / step)))
    i = np.arange(t.size)
    lo, hi = np.clip(i - half, 0, t.size - 1), np.clip(i + half, 0, t.size - 1)
    return (angle_rad[hi] - angle_rad[lo]) / (t[hi] - t[lo]) * 60.0 / (2.0 * np.pi)


@dataclass(eq=False)
class RatioCheck:
    """The mean angle ratio of a record against z2/z1, and what a deviation says."""

    file: str
    measured_ratio: float        #: mean pinion/gear angle ratio
    expected_ratio: float        #: z2/z1
    deviation: float             #: measured/expected − 1
    faulty_encoder: str | None   #: "pinion", "gear", or None (consistent, or undecided)
    mesh_order_pinion: float | None  #: the mesh line's order on the pinion encoder's scale
    mesh_order_gear: float | None    #: ... on the gear encoder's scale
    counts_per_rev_fix: tuple[float, float] | None  #: counts_per_rev that makes the set consistent
    scale_fix: tuple[float, float]   #: factors on (pinion, gear) angles that make it consistent
    message: str
    tolerance: float = RATIO_TOLERANCE  #: the deviation allowed: 0.2 %, more on < 1 gear revolution

    @property
    def consistent(self) -> bool:
        """True when the ratio is within ``tolerance`` of z2/z1."""
        return abs(self.deviation) <= self.tolerance


def _ratio_fit(pinion: np.ndarray, gear: np.ndarray, pinion_revs: float,
               gear_revs: float) -> tuple[float, np.ndarray, float]:
    """Least-squares θ1 = c + R·θ2 + once- and twice-per-rev terms of either shaft whose cycle the
    record covers at least half of (they would tilt the slope of a short record). On records of
    less than one gear revolution a gear once-per-rev is still not fully told from a scale error:
    30 mrad of it on 1.2 pinion revolutions of a z 15/30 pair tilts R by up to 0.7 % (measured);
    from one gear revolution on, R comes from the same fit over whole gear revolutions
    (:func:`_whole_gear_revolutions`).
    Returns (R, the residual of the whole fit, the fitted gear once-per-rev amplitude in pinion rad). Returns (R, the residual
    of the whole fit, which holds the mesh lines)."""
    cols = [np.ones_like(gear), gear - gear.mean()]
    for k in (1, 2):  # over 3/4 of a cycle a sinusoid and a ramp are still told apart
        if k * gear_revs >= GEAR_CYCLE_MIN:
            cols += [np.sin(k * gear), np.cos(k * gear)]
        if k * pinion_revs >= GEAR_CYCLE_MIN:
            cols += [np.sin(k * pinion), np.cos(k * pinion)]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, pinion, rcond=None)
    gear_once = float(np.hypot(coef[2], coef[3])) if gear_revs >= GEAR_CYCLE_MIN else 0.0
    return float(coef[1]), pinion - a @ coef, gear_once


def _whole_gear_revolutions(gear: np.ndarray) -> np.ndarray:
    """Mask of the samples within the whole gear revolutions from the first sample: over them a
    gear once-per-rev is a whole number of cycles, which the ratio fit separates exactly from the
    ramp (and a least-squares slope keeps the precision of every sample, not of two endpoints)."""
    span = (gear[-1] - gear[0]) * gear.size / (gear.size - 1)  # the last sample's step included
    turns = max(1, math.floor(span / (2.0 * np.pi) + 1e-9))
    return gear - gear[0] <= 2.0 * np.pi * turns


def _line_amplitudes(residual: np.ndarray, phase: np.ndarray, orders: list[float]) -> tuple[np.ndarray, float]:
    """Amplitudes of sinusoids at ``orders`` of ``phase`` fitted jointly (with a mean and a ramp),
    and the amplitude a line of noise alone would have: rms(fit residual)·sqrt(2/N)."""
    cols = [np.ones_like(phase), phase - phase.mean()]
    for k in orders:
        cols += [np.sin(k * phase), np.cos(k * phase)]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, residual, rcond=None)
    rest = residual - a @ coef
    noise = float(np.sqrt(np.mean(rest**2)) * math.sqrt(2.0 / residual.size))
    return np.hypot(coef[2::2], coef[3::2]), max(noise, 1e-12 * float(np.max(np.abs(residual))))


def check_ratio(file: str, t: np.ndarray, angles: ShaftAngles, teeth: tuple[int, int],
                counts_per_rev: tuple[float, float] | None, where: str | None = None) -> RatioCheck:
    """The ratio check of one record (see the module docstring); never raises for a deviation.
    ``where`` names the record in the message (default ``file``)."""
    where = file if where is None else where
    z1, z2 = teeth
    expected = z2 / z1
    p, g = angles.pinion_rad, angles.gear_rad
    # revolutions covered, the last sample's step included (n samples cover n steps)
    p_revs = float(p[-1] - p[0]) / (2 * np.pi) * p.size / (p.size - 1)
    g_revs = float(g[-1] - g[0]) / (2 * np.pi) * g.size / (g.size - 1)
    ratio, residual, gear_once = _ratio_fit(p, g, p_revs, g_revs)
    tolerance = RATIO_TOLERANCE
    if g_revs >= 1.0:
        whole = _whole_gear_revolutions(g)
        revs_in = (float(g[whole][-1] - g[0]) / (2 * np.pi), float(p[whole][-1] - p[0]) / (2 * np.pi))
        ratio = _ratio_fit(p[whole], g[whole], revs_in[1], revs_in[0])[0]
    else:  # what a gear once-per-rev of the fitted size can tilt on less than one gear revolution
        tolerance += 3.0 * gear_once / ratio / (2.0 * np.pi * g_revs)
    dev = ratio / expected - 1.0
    scale = (1.0, 1.0)
    if abs(dev) <= tolerance:
        return RatioCheck(file, ratio, expected, dev, None, None, None, None, scale,
                          f"{where}: mean angle ratio {ratio:.6g} = z2/z1 {dev:+.3%}", tolerance)
    # two hypotheses: the pinion encoder is right (mesh line at pinion order z1) or the gear's
    # (mesh line at gear order z2, i.e. pinion-encoder order z2/R); harmonics 1..3 where sampled
    fs = 1.0 / float(np.median(np.diff(t)))
    nyquist_order = 0.5 * fs / (p_revs / float(t[-1] - t[0]))
    cand = {"gear": float(z1), "pinion": z2 / ratio}   # key: the encoder that would be wrong
    harmonics = [m for m in (1, 2, 3) if m * max(cand.values()) < 0.8 * nyquist_order]
    amps, noise = _line_amplitudes(residual, p, [m * cand["gear"] for m in harmonics] +
                                   [m * cand["pinion"] for m in harmonics])
    power = {"gear": float(np.sum(amps[:len(harmonics)] ** 2)), "pinion": float(np.sum(amps[len(harmonics):] ** 2))}
    ranked = sorted(power, key=power.get, reverse=True)
    # the stronger candidate must stand well above the fit's noise per line, and dominate
    visible = math.sqrt(power[ranked[0]]) > 5.0 * noise * math.sqrt(len(harmonics))
    decided = visible and power[ranked[0]] > 4.0 * power[ranked[1]]
    wrong = ranked[0] if decided else None
    if wrong == "pinion":
        scale = (expected / ratio, 1.0)
    elif wrong == "gear":
        scale = (1.0, ratio / expected)
    fix = None
    if wrong and counts_per_rev:
        fix = (counts_per_rev[0] / scale[0], counts_per_rev[1] / scale[1])
    order_p = cand[wrong] if wrong else None
    order_g = order_p * ratio if order_p is not None else None
    allowed = (f"a meshing pair cannot slip more than {RATIO_TOLERANCE:.1%}" if tolerance == RATIO_TOLERANCE else
               f"more than the {tolerance:.2%} that slip and this record's gear once-per-rev over "
               f"{g_revs:.3g} gear revolution(s) can explain")
    head = (f"{where}: the mean angle ratio pinion/gear is {ratio:.5g}, expected z2/z1 = {z2}/{z1} = {expected:.5g} "
            f"({dev:+.2%}; {allowed}): a scale error of the measurement chain, most often a wrong counts_per_rev")
    if wrong is None:
        sep = abs(z1 - z2 / ratio)
        if not visible:
            why = f"the mesh line is not above the noise at pinion order {z1} or {z2 / ratio:.4g}"
        elif sep * p_revs < 1.0:
            why = (f"pinion orders {z1} and {z2 / ratio:.4g} are closer than the record's resolution of "
                   f"1/{p_revs:.3g} orders (it would take {1.0 / sep:.3g} revolutions)")
        else:
            why = f"lines stand at both pinion orders {z1} and {z2 / ratio:.4g}"
        msg = (f"{head}. Which encoder is off cannot be told: {why}; either pinion angles × {expected / ratio:.6g} "
               f"or gear angles × {ratio / expected:.6g} make the set consistent")
    else:
        right = "gear" if wrong == "pinion" else "pinion"
        what = (f"counts_per_rev = [{_fmt(fix[0])}, {_fmt(fix[1])}]" if fix else
                f"{wrong} angles × {1.0 / (scale[0] if wrong == 'pinion' else scale[1]):.6g}")
        msg = (f"{head}. The mesh line sits at order {order_p:.4g} of the pinion encoder and {order_g:.4g} of the "
               f"gear encoder (z1 = {z1}, z2 = {z2}): the {right} encoder is right, the {wrong} encoder's scale "
               f"is off by {(1.0 / (scale[0] * scale[1]) - 1.0):+.2%}; with {what} the set is consistent")
    return RatioCheck(file, ratio, expected, dev, wrong, order_p, order_g, fix, scale, msg, tolerance)


def _fmt(x: float) -> str:
    """Counts per revolution as a user would write them: the integer when it is within 0.02 %."""
    return f"{round(x)}" if abs(x - round(x)) <= 2e-4 * abs(x) else f"{x:.2f}"


__all__ = ["RATIO_TOLERANCE", "RatioCheck", "ShaftAngles", "check_ratio", "dte_from_angles", "mean_speed_rpm",
           "shaft_angles", "speed_profile_rpm"]
