"""A synthetic encoder rig: two shaft encoders latched at a fixed rate, made from the angles (not
from a DTE), with the faults of a real measurement chain.

From a simulated DTE (:func:`gearcore.simulate` at the mean speed, as a function of the pinion
angle) and a drifting speed profile, the true shaft angles are θ1(t) = ∫ω dt and
θ2 = (z1/z2)·(θ1 − DTE), plus a gear-side once-per-rev (a geometric error on the gear, added to
the DTE at pinion order z1/z2) and, if asked, its higher gear orders (an oval wheel). Each encoder
then adds its own angle error (eccentricity: a once-per-rev of its shaft, and any further orders
of a disc out of round; measurement only) and its scale error (its true counts per revolution
differ from the datasheet's that the manifest states), counts are floored to whole counts and
latched at ``latch_hz``. The result is written as an angles measurement set (docs/data-format.md).

At a quasi-static speed (the default 84 rpm: mesh 21 Hz against a 2.5 kHz mesh mode) the DTE as a
function of the pinion angle does not depend on the speed, so one simulation at the mean speed
serves the whole drifting record.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from ..data.measurement import AngleRecord, write_angle_set
from ..model import Model, load_model
from ..signal.angle import pair_revolutions
from ..simulate import simulate

#: the encoder-rig pair: z 15/30 on the chen2014 material and mesh, a larger mesh-order TE
RIG_OVERRIDES: dict[str, Any] = {
    "gear.teeth": [15, 30],
    "te.mesh_orders_rad": [3.0e-4, 1.0e-4, 5.0e-5],
}


def rig_model(overrides: Mapping[str, Any] | None = None) -> Model:
    """The model of the encoder rig: chen2014 with :data:`RIG_OVERRIDES` (and ``overrides``)."""
    return load_model("chen2014", {**RIG_OVERRIDES, **(overrides or {})})


@dataclass(frozen=True)
class Encoder:
    """One encoder of the rig."""

    counts_per_rev: int = 4000         #: the datasheet's x4 counts per revolution (what the manifest says)
    scale_error: float = 0.0           #: true counts per revolution = counts_per_rev·(1 + scale_error)
    eccentricity_rad: float = 0.0      #: once-per-rev angle error of the encoder (mounting), rad
    eccentricity_phase_rad: float = 0.0
    #: further angle errors of the disc, (order of its shaft, amplitude rad, phase rad) each: a disc
    #: out of round as well as off centre (a real encoder's error is not one sinusoid)
    harmonics: tuple[tuple[int, float, float], ...] = ()
    sign: int = 1                      #: +1 counts up with the rotation, −1 down

    @property
    def true_counts_per_rev(self) -> float:
        return self.counts_per_rev * (1.0 + self.scale_error)


#: the rig's encoders: the pinion's 3 % off in scale (3880 counts/rev, datasheet 4000) and 1 mrad
#: eccentric; the gear's right, counting down
RIG_PINION = Encoder(scale_error=-0.03, eccentricity_rad=1.0e-3, eccentricity_phase_rad=0.4)
RIG_GEAR = Encoder(sign=-1)
#: a gear oval as well as eccentric, for ``gear_side_harmonics``: 6 mrad in the DTE at gear order 2
#: (a fifth of the rig's once-per-rev), phase 1.3 rad
OVAL_GEAR: tuple[tuple[int, float, float], ...] = ((2, 0.006, 1.3),)


@dataclass(eq=False)
class EncoderRigSet:
    """What :func:`encoder_rig_set` wrote, with the truth behind it."""

    path: Path
    model: Model
    rpm: float                          #: mean pinion speed of the first point, rev/min
    counts_per_rev: tuple[float, float]  #: as the manifest states them
    true_counts_per_rev: tuple[float, float]
    gear_once_per_rev_rad: float        #: DTE amplitude at pinion order z1/z2 (the gear's once-per-rev)
    t: np.ndarray = field(repr=False)             #: latch times of the first point, s
    true_dte_rad: np.ndarray = field(repr=False)  #: the true DTE at those times, rad on the pinion
    records: list["RigRecord"] = field(default_factory=list, repr=False)  #: every point's counts and truth


def _pinion_angle(t: np.ndarray, t0: float, rpm: float, drift: float, period_s: float, phase: float) -> np.ndarray:
    """θ1(t) − θ1(t0) for ω = 2π·rpm/60·(1 + drift·sin(2π(t − t0)/period + phase))."""
    w0 = 2.0 * np.pi * rpm / 60.0
    a = 2.0 * np.pi / period_s
    s = t - t0
    return w0 * (s + drift / a * (np.cos(phase) - np.cos(a * s + phase)))


@dataclass(eq=False)
class RigRecord:
    """The rig's latched counts and the truth behind them."""

    t: np.ndarray
    pinion_counts: np.ndarray
    gear_counts: np.ndarray
    true_dte_rad: np.ndarray
    model: Model


def rig_record(*, model: Model | None = None, rpm: float = 84.0, torque: float = 20.0, revolutions: float = 3.0,
               sample_hz: float = 10_000.0,
               pinion: Encoder | None = None, gear: Encoder | None = None, gear_once_per_rev_rad: float = 0.030,
               gear_once_per_rev_phase_rad: float = 0.7,
               gear_side_harmonics: Sequence[tuple[int, float, float]] = (),
               drift: float = 0.02, seed: int = 1) -> RigRecord:
    """Counts of both encoders sampled at ``sample_hz`` (see the module docstring and
    :func:`encoder_rig_set` for the defaults). ``gear_side_harmonics``: further geometric errors of
    the gear beside its once-per-rev, (gear order, amplitude rad on the pinion, phase rad) each (an
    oval wheel: order 2), added to the DTE as the once-per-rev is. Deterministic for a seed."""
    m = rig_model() if model is None else model
    pinion = RIG_PINION if pinion is None else pinion
    gear = RIG_GEAR if gear is None else gear
    z1, z2 = (int(z) for z in m["gear.teeth"])
    rng = np.random.default_rng(seed)
    pair = pair_revolutions((z1, z2))
    res = simulate(m, rpm, torque, revolutions=pair, samples_per_mesh=64)
    theta_sim = 2.0 * np.pi * rpm / 60.0 * res.t
    period = 2.0 * np.pi * pair
    dte_of_angle = CubicSpline(np.append(theta_sim, theta_sim[0] + period), np.append(res.dte, res.dte[0]),
                               bc_type="periodic")
    duration = revolutions * 60.0 / rpm
    t0 = float(rng.uniform(0.0, 5.0))                       # any start
    t = t0 + np.arange(int(math.floor(duration * sample_hz + 1e-9))) / sample_hz
    start, drift_phase = float(rng.uniform(0.0, 2.0 * np.pi)), float(rng.uniform(0.0, 2.0 * np.pi))
    theta1 = start + _pinion_angle(t, t0, rpm, drift, duration, drift_phase)
    dte = (dte_of_angle(np.mod(theta1, period))
           + gear_once_per_rev_rad * np.sin(z1 / z2 * theta1 + gear_once_per_rev_phase_rad))
    for order, amplitude, phase in gear_side_harmonics:
        dte = dte + amplitude * np.sin(order * z1 / z2 * theta1 + phase)
    theta2 = (z1 / z2) * (theta1 - dte)
    gear_offset = int(rng.integers(-10**6, 10**6))           # reference "none": the gear's zero is arbitrary
    counts = []
    for enc, th, offset in ((pinion, theta1, 0), (gear, theta2, gear_offset)):
        measured = th + enc.eccentricity_rad * np.sin(th + enc.eccentricity_phase_rad)
        for order, amplitude, phase in enc.harmonics:
            measured = measured + amplitude * np.sin(order * th + phase)
        counts.append(enc.sign * np.floor(measured * enc.true_counts_per_rev / (2.0 * np.pi)) + offset)
    return RigRecord(t=t, pinion_counts=counts[0], gear_counts=counts[1], true_dte_rad=dte, model=m)


def encoder_rig_set(out: str | Path, *, latch_hz: float = 10_000.0, corrected: bool = False,
                    rpm: float | Sequence[float] = 84.0, nominal_model: Model | None = None,
                    overwrite: bool = False, **rig: Any) -> EncoderRigSet:
    """Write the encoder-rig test set of issue 12 (defaults): z 15/30, two encoders of 4000
    counts/rev latched at 10 kHz, the pinion encoder 3 % off in scale (it has 3880 counts/rev) and
    1 mrad eccentric, a gear-side once-per-rev of 30 mrad in the DTE, the speed drifting ±2 %
    (one sinusoidal cycle over the record) around 84 rpm, three revolutions, one operating point,
    reference "none" (arbitrary start angles; the gear counts down). ``rig``: the keywords of
    :func:`rig_record` (``model`` is the truth, e.g. with a tooth fault).

    ``rpm``: one speed, or several (one point each, seeds ``seed``, ``seed + 1``, …).
    ``nominal_model``: the model the manifest names (default: the truth's).
    ``corrected``: the manifest states the true counts per revolution (the set is consistent).
    Returns the path and the truth. Deterministic for a seed.
    """
    speeds = [float(rpm)] if isinstance(rpm, (int, float)) else [float(v) for v in rpm]
    seed = int(rig.pop("seed", 1))
    records = [rig_record(sample_hz=latch_hz, rpm=v, seed=seed + i, **rig) for i, v in enumerate(speeds)]
    r = records[0]
    pinion, gear = rig.get("pinion") or RIG_PINION, rig.get("gear") or RIG_GEAR
    revolutions, torque = rig.get("revolutions", 3.0), rig.get("torque", 20.0)
    z1, z2 = (int(z) for z in r.model["gear.teeth"])
    stated = (float(pinion.counts_per_rev), float(gear.counts_per_rev))
    true_cpr = (pinion.true_counts_per_rev, gear.true_counts_per_rev)
    cpr = true_cpr if corrected else stated
    desc = (f"synthetic encoder rig: z {z1}/{z2}, {revolutions:g} revolutions at "
            f"{', '.join(f'{v:g}' for v in speeds)} rpm ±{rig.get('drift', 0.02):.0%}, counts latched at "
            f"{latch_hz:g} Hz")
    angle_records = [AngleRecord(t=x.t, pinion=x.pinion_counts, gear=x.gear_counts, torque=torque, rpm=v)
                     for x, v in zip(records, speeds)]
    path = write_angle_set(out, angle_records, model=nominal_model or r.model, unit="counts", counts_per_rev=cpr,
                           reference="none", description=desc, overwrite=overwrite)
    return EncoderRigSet(path=path, model=r.model, rpm=speeds[0], counts_per_rev=cpr, true_counts_per_rev=true_cpr,
                         gear_once_per_rev_rad=rig.get("gear_once_per_rev_rad", 0.030), t=r.t,
                         true_dte_rad=r.true_dte_rad, records=records)


#: (A, B) levels for count mod 4, A leading B when counting up
_GRAY = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])


def quadrature_levels(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The A and B logic levels (0/1) of an x4 encoder at the given counts."""
    ab = _GRAY[np.mod(np.asarray(counts, dtype=np.int64), 4)]
    return ab[:, 0], ab[:, 1]


def write_rig_ab_file(path: str | Path, *, sample_hz: float = 50_000.0, **rig: Any) -> RigRecord:
    """The rig's two encoders as raw sampled A/B channels (header ``t,pinion_a,pinion_b,gear_a,gear_b``),
    what ``gearcore ingest --ab`` reads: by default two 1000-line encoders (4000 counts/rev)
    sampled at 50 kHz, as in issue 12. ``rig``: the keywords of :func:`rig_record`. Written whole."""
    from ..io_atomic import write_text_atomic

    r = rig_record(sample_hz=sample_hz, **rig)
    pa, pb = quadrature_levels(r.pinion_counts)
    ga, gb = quadrature_levels(r.gear_counts)
    ts = [repr(v) for v in r.t.tolist()]
    body = "\n".join(f"{t},{a},{b},{c},{d}" for t, a, b, c, d in zip(ts, pa, pb, ga, gb))
    write_text_atomic(Path(path), "t,pinion_a,pinion_b,gear_a,gear_b\n" + body + "\n")
    return r


__all__ = ["Encoder", "EncoderRigSet", "RIG_GEAR", "RIG_OVERRIDES", "RIG_PINION", "RigRecord", "encoder_rig_set",
           "quadrature_levels", "rig_model", "rig_record", "write_rig_ab_file"]
