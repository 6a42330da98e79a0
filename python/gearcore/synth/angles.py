"""A synthetic encoder rig: two shaft encoders latched at a fixed rate, made from the angles (not
from a DTE), with the faults of a real measurement chain.

From a simulated DTE (:func:`gearcore.simulate` at the mean speed, as a function of the pinion
angle) and a drifting speed profile, the true shaft angles are θ1(t) = ∫ω dt and
θ2 = (z1/z2)·(θ1 − DTE), plus a gear-side once-per-rev (a geometric error on the gear, added to
the DTE at pinion order z1/z2). Each encoder then adds its own angle error (eccentricity: a
once-per-rev of its shaft, measurement only) and its scale error (its true counts per revolution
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
    sign: int = 1                      #: +1 counts up with the rotation, −1 down

    @property
    def true_counts_per_rev(self) -> float:
        return self.counts_per_rev * (1.0 + self.scale_error)


@dataclass(eq=False)
class EncoderRigSet:
    """What :func:`encoder_rig_set` wrote, with the truth behind it."""

    path: Path
    model: Model
    rpm: float                          #: mean pinion speed, rev/min
    counts_per_rev: tuple[float, float]  #: as the manifest states them
    true_counts_per_rev: tuple[float, float]
    gear_once_per_rev_rad: float        #: DTE amplitude at pinion order z1/z2 (the gear's once-per-rev)
    t: np.ndarray = field(repr=False)
    true_dte_rad: np.ndarray = field(repr=False)  #: the true DTE at the latch times, rad on the pinion


def _pinion_angle(t: np.ndarray, t0: float, rpm: float, drift: float, period_s: float, phase: float) -> np.ndarray:
    """θ1(t) − θ1(t0) for ω = 2π·rpm/60·(1 + drift·sin(2π(t − t0)/period + phase))."""
    w0 = 2.0 * np.pi * rpm / 60.0
    a = 2.0 * np.pi / period_s
    s = t - t0
    return w0 * (s + drift / a * (np.cos(phase) - np.cos(a * s + phase)))


def encoder_rig_set(out: str | Path, *, model: Model | None = None, rpm: float = 84.0, torque: float = 20.0,
                    revolutions: float = 3.0, latch_hz: float = 10_000.0,
                    pinion: Encoder = Encoder(scale_error=-0.03, eccentricity_rad=1.0e-3, eccentricity_phase_rad=0.4),
                    gear: Encoder = Encoder(sign=-1),
                    gear_once_per_rev_rad: float = 0.030, gear_once_per_rev_phase_rad: float = 0.7,
                    drift: float = 0.02, corrected: bool = False, seed: int = 1,
                    overwrite: bool = False) -> EncoderRigSet:
    """Write the encoder-rig test set of issue 12 (defaults): z 15/30, two encoders of 4000
    counts/rev latched at 10 kHz, the pinion encoder 3 % off in scale (it has 3880 counts/rev) and
    1 mrad eccentric, a gear-side once-per-rev of 30 mrad in the DTE, the speed drifting ±2 %
    (one sinusoidal cycle over the record) around 84 rpm, three revolutions, one operating point,
    reference "none" (arbitrary start angles; the gear counts down).

    ``corrected``: the manifest states the true counts per revolution (the set is consistent).
    Returns the path and the truth. Deterministic for a seed.
    """
    m = rig_model() if model is None else model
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
    n = int(math.floor(duration * latch_hz + 1e-9))
    t = t0 + np.arange(n) / latch_hz
    theta1 = float(rng.uniform(0.0, 2.0 * np.pi)) + _pinion_angle(t, t0, rpm, drift, duration, float(rng.uniform(0, 6.28)))
    dte = dte_of_angle(np.mod(theta1, period)) + gear_once_per_rev_rad * np.sin(z1 / z2 * theta1 + gear_once_per_rev_phase_rad)
    theta2 = (z1 / z2) * (theta1 - dte)
    rec = []
    for enc, th in ((pinion, theta1), (gear, theta2)):
        measured = th + enc.eccentricity_rad * np.sin(th + enc.eccentricity_phase_rad)
        counts = np.floor(measured * enc.true_counts_per_rev / (2.0 * np.pi))
        rec.append(enc.sign * counts + int(rng.integers(-10**6, 10**6)) * (enc is gear))
    stated = (pinion.counts_per_rev, gear.counts_per_rev)
    true_cpr = (pinion.true_counts_per_rev, gear.true_counts_per_rev)
    cpr = true_cpr if corrected else stated
    desc = (f"synthetic encoder rig: z {z1}/{z2}, {revolutions:g} revolutions at {rpm:g} rpm ±{drift:.0%}, "
            f"counts latched at {latch_hz:g} Hz")
    path = write_angle_set(out, [AngleRecord(t=t, pinion=rec[0], gear=rec[1], torque=torque, rpm=rpm)], model=m,
                           unit="counts", counts_per_rev=cpr, reference="none", description=desc, overwrite=overwrite)
    return EncoderRigSet(path=path, model=m, rpm=rpm, counts_per_rev=cpr, true_counts_per_rev=true_cpr,
                         gear_once_per_rev_rad=gear_once_per_rev_rad, t=t, true_dte_rad=dte)


__all__ = ["Encoder", "EncoderRigSet", "RIG_OVERRIDES", "encoder_rig_set", "rig_model"]
