"""A torsionally flexible drive shaft and a motor inertia: a second mode."""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..registry import FREQUENCY, EffectSpec, Parameter, Tolerance

_K = "effects.shaft_compliance."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "frequency_hz": p["frequency_hz"], _K + "inertia_ratio": p["inertia_ratio"]}
    if "damping_ratio" in p:
        out[_K + "damping_ratio"] = p["damping_ratio"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """A log grid of mode frequencies from 20 Hz to the band limit (steps of 1.6x) at inertia
    ratios 0.7 and 3, the ones nearest where the residual's energy concentrates in Hz (a
    resonance the model lacks) first."""
    hi = sig.band_limit_hz
    grid = np.geomspace(20.0, hi, max(2, int(math.log(hi / 20.0) / math.log(1.6)) + 1))
    peak = sig.resonance_hz(20.0, hi) or math.sqrt(20.0 * hi)
    grid = sorted(grid, key=lambda f: abs(math.log(f / peak)))
    return [{"frequency_hz": float(f), "inertia_ratio": r} for f in grid for r in (0.7, 3.0)]


SPEC = EffectSpec(
    name="shaft_compliance",
    description="a torsionally flexible drive shaft and motor inertia: a second mode",
    parameters=(
        Parameter("frequency_hz", "Hz", 20.0, 1e5, "motor-pinion mode with the mesh open, sqrt(ks (1/I0 + 1/I1)) / 2 pi",
                  tolerance=FREQUENCY, step=2e-3),
        Parameter("inertia_ratio", "", 0.05, 50.0, "motor inertia / pinion inertia", tolerance=Tolerance("rel", 0.1),
                  step=1e-2),
        Parameter("damping_ratio", "", 0.0, 10.0, "damping ratio of the shaft mode (the model's default when absent)",
                  optional=True, fitted=False),
    ),
    model_keys=(_K + "frequency_hz", _K + "inertia_ratio", _K + "damping_ratio"),
    overrides=_overrides,
    starts=_starts,
    rank=40,
    max_starts=6,
    lookalikes={"mesh_stiffness": "a speed that puts a mesh harmonic on the second mode"},
)
