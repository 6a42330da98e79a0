"""Synthetic run-ups with a hidden cause: the rig's ramp set, made apart from any fit.

The truth (the nominal model with the causes in it, :mod:`gearcore.synth.truth`) is integrated along
the speed ramp at the steady path's tolerances with its kink roots (rtol 1e-8 by default, tighter
than the ramp path's own default), sampled at the DAQ's instants, and read by two encoders that
floor their shafts' angles to whole counts, zero at each shaft's index mark (reference "index"),
written in rad (a count of 2^24 a revolution changes by thousands between samples: its latched value
is the angle at the sample, not an edge to interpolate). The quantisation is the rig's sensor noise,
about 1.5e-7 rad RMS of DTE.
One ramp set holds one ramp per torque, so a pair of run-ups (500 and 5000 N·m by default) stands
for the steady points of a measurement set.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..data.ramp_set import RampAngles, measured_style_angles, write_ramp_angle_set
from ..model import Model
from ..runup import SpeedRamp, simulate_runup
from .truth import Cause, as_causes, measurement_terms, truth_model

#: counts per revolution of the rig's encoders (pinion, gear)
RIG_COUNTS_PER_REV = (1 << 24, 1 << 24)


def synth_ramp_set(out: str | Path, model: Model, effect: str | None = None, params: Mapping[str, Any] | None = None,
                   causes: Sequence[Cause] = (), torques: Sequence[float] = (500.0, 5000.0),
                   rpm_start: float = 350.0, rpm_end: float = 2850.0, seconds: float = 30.0,
                   sample_rate_hz: float = 25600.0, truth_rtol: float = 1e-8,
                   counts_per_rev: tuple[int, int] = RIG_COUNTS_PER_REV, seed: int = 1,
                   preset: str = "chen2014") -> tuple[Path, Model]:
    """Write a ramp set into ``out``: one linear ramp of ``model`` with the hidden ``effect`` /
    ``params`` and ``causes`` from ``rpm_start`` to ``rpm_end`` (rev/min) in ``seconds`` (s) at each
    of ``torques`` (pinion torques, N·m), sampled at ``sample_rate_hz`` (Hz) and read by encoders of
    ``counts_per_rev`` (counts per revolution, pinion and gear). ``truth_rtol``: the truth's relative
    tolerance, dimensionless (its absolute tolerance truth_rtol·1e-2). ``preset``: the nominal
    model the manifest names (``model`` must be it or a variant the diagnosis is to find). Returns
    (the set's folder, the true model). Causes with per-point laws or sensor-side terms are refused:
    a ramp has no operating point of its own, and the encoders here are exact."""
    all_causes = as_causes(effect, params, causes)
    for c in all_causes:
        if c.point_keys is not None:
            raise ValueError(f"cause {c.effect}: its numbers follow the operating point; a ramp cannot hold them")
    if measurement_terms(model, all_causes) is not None:
        raise ValueError("causes: a sensor-side term (an encoder error) is not made by the ramp rig")
    truth = truth_model(model, all_causes)
    ramp = SpeedRamp.linear(rpm_start, rpm_end, seconds)
    records = []
    for k, torque in enumerate(torques):
        run = simulate_runup(truth, ramp, float(torque), rtol=truth_rtol, atol=truth_rtol * 1e-2, kink_roots=True,
                             sample_interval_s=1.0 / sample_rate_hz)
        t, pinion, gear = measured_style_angles(run, counts_per_rev, None, seed + k, random_zero=False)
        records.append(RampAngles(t, pinion * (2.0 * np.pi / counts_per_rev[0]), gear * (2.0 * np.pi / counts_per_rev[1]),
                                  float(torque), float(rpm_start), float(rpm_end)))
        del run
    text = "+".join(c.effect for c in all_causes) or "none"
    folder = write_ramp_angle_set(out, records, model=preset, unit="rad", counts_per_rev=None, reference="index",
                                  description=f"synthetic run-ups, hidden: {text}")
    return folder, truth


__all__ = ["RIG_COUNTS_PER_REV", "synth_ramp_set"]
