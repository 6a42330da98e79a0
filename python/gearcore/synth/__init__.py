"""A synthetic test rig: measurement sets with hidden causes, made the way a rig makes them.

The truth is solved at a tighter tolerance (rtol 1e-10) and a finer sampling (at least four samples
per output sample) than any diagnosis uses, then passed through a sensor chain (``synth.sensor``):
the rig's true speed a little off the manifest and drifting, a record that starts after the marker,
an anti-alias filter and sampling at ``fs``, white and coloured noise (``synth.noise``), the
encoder zero, quantisation. The causes (``synth.truth``) may lie outside the diagnosis catalogue or
differ in form from what it fits. Fitting data made by the very discretisation and the very model
form that fits them (the "inverse crime") would prove nothing.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..data.measurement import AngleRecord, write_angle_set, write_measurement
from ..model import PRESETS, Model, load_model
from ..simulate import simulate
from .noise import NOISE_KINDS, coloured_noise
from .sensor import SensorChain, sense
from .truth import (OUTSIDE, Cause, OperatingPointLaw, as_causes, hysteretic_shaft_damping, measurement_terms,
                    parse_cause, parse_point_law, phase_per_record, truth_at, truth_model)

__all__ = ["Cause", "NOISE_KINDS", "OUTSIDE", "OperatingPointLaw", "SensorChain", "SynthPoint", "coloured_noise",
           "hysteretic_shaft_damping", "parse_cause", "parse_point_law", "phase_per_record", "sense", "synth",
           "truth_at", "truth_model", "write_synth", "write_synth_angles"]


@dataclass
class SynthPoint:
    """One synthetic record: what the rig writes (``t``, ``dte``, nominal ``rpm``) and the truth."""

    file: str
    rpm: float                 #: the manifest's (nominal) pinion speed, rpm
    torque: float              #: pinion torque, N m
    t: np.ndarray              #: the t column, s after the marker
    dte: np.ndarray            #: the measured DTE, rad
    truth_dte: np.ndarray = field(repr=False)  #: the noiseless, band-limited DTE at the same instants, rad
    true_rpm: float = 0.0      #: the rig's true speed at the record's middle, rpm
    contact_class: str = ""    #: the truth's contact class ("no_loss", "drive_separation", "double_sided")
    #: the true pinion angle at the samples, rad from the marker (the drifting rig's; None if not kept)
    true_pinion_angle_rad: np.ndarray | None = field(default=None, repr=False)


#: how the rig reaches each operating point (synth's ``history``)
HISTORIES = ("rest", "run-up", "run-down")


def _check_operating_points(rpm: Sequence[float], torque: Sequence[float]) -> list[tuple[float, float]]:
    ops = [(float(r), float(t)) for t in torque for r in rpm]
    for r, t in ops:  # checked before any work starts
        if not (math.isfinite(r) and 0 < r <= 1e6):
            raise ValueError(f"rpm: expected pinion speeds in (0, 1e6] rpm, got {r!r}")
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"torque: expected torques >= 0 N*m, got {t!r}")
    if not ops:
        raise ValueError("rpm/torque: expected at least one operating point")
    return ops


def synth(model: Model, rpm: Sequence[float], torque: Sequence[float], effect: str | None = None,
          params: Mapping[str, Any] | None = None, sensor: SensorChain = SensorChain(), revolutions: int = 2,
          seed: int = 1, workers: int | None = None, truth_rtol: float = 1e-10, causes: Sequence[Cause] = (),
          truth_keys: Mapping[str, Any] | None = None, history: str = "rest",
          measurement_term: Callable[[np.ndarray], np.ndarray] | None = None,
          point_laws: Sequence[OperatingPointLaw] = ()) -> tuple[list[SynthPoint], Model]:
    """Rig-like records of ``model`` with hidden causes, at every (rpm, torque): ``effect`` with
    ``params`` (one catalogue effect) and/or ``causes`` (catalogue or outside causes, each with its
    form variants), plus ``truth_keys`` (model keys of the truth only). ``revolutions`` whole pinion
    revolutions at the true speed are recorded. ``history`` is how the rig reached each point:
    ``"rest"`` (from the static equilibrium), ``"run-up"`` / ``"run-down"`` (at each torque, the
    speeds in rising / falling order, each started from the state the previous one ended in): where
    the model has several periodic responses the history chooses the one recorded.
    ``measurement_term(theta1)``: a sensor-side DTE term (rad) of the true pinion angle (rad), of any
    form (an encoder's calibration curve), added to the catalogue causes' terms and read, as they
    are, at the angle the drifting rig stands at. ``point_laws``: numbers of the truth that follow
    the operating point (OperatingPointLaw: an oil film's damping, a drive's ripple amplitude as
    rpm^a), which the fitted model, one value for every point, cannot have. Returns the points and
    the true model. Deterministic for a seed.

    ``rpm``: the nominal pinion speeds (the manifest's), rev/min; ``torque``: the pinion torques,
    N m (every speed at every torque); ``truth_rtol``: the relative tolerance of the truth's
    solve, dimensionless (its absolute tolerance is truth_rtol·1e-2)."""
    sensor.validate()
    if revolutions < 1:
        raise ValueError(f"revolutions: expected an integer >= 1, got {revolutions!r}")
    if history not in HISTORIES:
        raise ValueError(f"history: expected one of {', '.join(HISTORIES)}, got {history!r}")
    all_causes = as_causes(effect, params, causes)
    truth = truth_model(model, all_causes, truth_keys)
    encoder_error = measurement_terms(model, all_causes)
    if measurement_term is not None:
        catalogue_terms = encoder_error
        encoder_error = measurement_term if catalogue_terms is None else (
            lambda theta1: catalogue_terms(theta1) + measurement_term(theta1))
    ops = _check_operating_points(rpm, torque)
    for r_nom, tq in ops:   # an unknown or non-numeric key: an error before anything is simulated
        truth_at(truth, all_causes, r_nom, tq, point_laws)
    z1, z2 = truth["gear.teeth"]
    seeds = np.random.SeedSequence(seed).spawn(len(ops))

    def one(i: int, start: Sequence[float] | None = None) -> tuple[SynthPoint, Any]:
        r_nom, tq = ops[i]
        r_true = r_nom * (1.0 + sensor.speed_error)
        t_rev = 60.0 / r_true
        duration = revolutions * t_rev
        # whole revolutions covering what the record reads (more than `revolutions` only when the record
        # starts late or the speed drifts)
        n_sim = max(revolutions, math.ceil(sensor.time_needed_s(duration) / t_rev - 1e-9))
        spm = max(64, int(math.ceil(4.0 * sensor.fs_hz / (z1 * r_true / 60.0))))
        extra = {} if start is None else {"initial_state": [float(v) for v in start]}
        res = simulate(truth_at(truth, all_causes, r_true, tq, point_laws), r_true, tq, revolutions=n_sim,
                       samples_per_mesh=spm, rtol=truth_rtol, atol=truth_rtol * 1e-2, **extra)
        t, y, clean = sense(res.t, res.dte, res.periodic, sensor, duration, np.random.default_rng(seeds[i]),
                            rpm=r_true, gear_ratio=z2 / z1, measurement=encoder_error)
        theta1 = 2.0 * math.pi * r_true / 60.0 * sensor.simulation_time(t, duration)
        return (SynthPoint(f"p{i:03d}.csv", r_nom, tq, t, y, clean, r_true, res.contact_class, theta1),
                res.final_state)

    def chain(order: Sequence[int]) -> list[tuple[int, SynthPoint]]:
        out, state = [], None
        for i in order:   # the rig goes on from where the last point left it
            point, end = one(i, state)
            out.append((i, point))
            state = end
        return out

    if history == "rest":
        chains = [[i] for i in range(len(ops))]
    else:
        chains = [sorted((i for i, op in enumerate(ops) if op[1] == tq), key=lambda i: ops[i][0],
                         reverse=history == "run-down") for tq in dict.fromkeys(op[1] for op in ops)]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        made = dict(kv for c in pool.map(chain, chains) for kv in c)
    return [made[i] for i in range(len(ops))], truth


def write_synth(out: Path, model: Model, points: Sequence[SynthPoint], description: str = "",
                overwrite: bool = False) -> Path:
    """Write the points as a measurement set (docs/data-format.md §2) whose manifest names the nominal model."""
    # name the preset only when the model is exactly it; otherwise the set carries its own model.toml
    preset = model.source in PRESETS and model == load_model(model.source)
    return write_measurement(out, points, model=model.source if preset else model,
                             unit="rad", description=description, overwrite=overwrite)


def write_synth_angles(out: Path, model: Model, points: Sequence[SynthPoint], counts_per_rev: tuple[int, int],
                       reference: str = "index", seed: int = 1, description: str = "", overwrite: bool = False) -> Path:
    """Write the points as an angles set (docs/data-format.md, ``quantity = "angles"``): what two
    encoders of ``counts_per_rev`` (pinion, gear; counts per revolution) count, latched at the
    records' samples. The true pinion angle is the drifting rig's (``SynthPoint.true_pinion_angle_rad``),
    the gear's follows from the measured DTE (noise included; make the points with a sensor
    without ``counts_per_rev`` or ``line_count``, and ``dc_offset_rad = 0`` for an index):
    θ2 = (z1/z2)(θ1 − DTE). A counter truncates. ``reference = "index"``: both counts are 0 at
    their shaft's angle 0 (the pinion's at the marker); ``"none"``: each encoder starts at an
    arbitrary count (drawn from ``seed``), as without an index channel."""
    z1, z2 = (int(z) for z in model["gear.teeth"])
    q1, q2 = 2.0 * math.pi / counts_per_rev[0], 2.0 * math.pi / counts_per_rev[1]
    rng = np.random.default_rng(seed)
    records = []
    for p in points:
        if p.true_pinion_angle_rad is None:
            raise ValueError(f"{p.file}: the point has no true pinion angle (made by synth)")
        theta1 = np.asarray(p.true_pinion_angle_rad, float)
        theta2 = (z1 / z2) * (theta1 - np.asarray(p.dte, float))
        if reference == "none":
            theta1 = theta1 + rng.uniform(0.0, 2.0 * math.pi)
            theta2 = theta2 + rng.uniform(0.0, 2.0 * math.pi)
        records.append(AngleRecord(t=p.t, pinion=np.floor(theta1 / q1), gear=np.floor(theta2 / q2),
                                   torque=p.torque, rpm=p.rpm))
    preset = model.source in PRESETS and model == load_model(model.source)
    return write_angle_set(out, records, model=model.source if preset else model, unit="counts",
                           counts_per_rev=list(counts_per_rev), reference=reference, description=description,
                           overwrite=overwrite)
