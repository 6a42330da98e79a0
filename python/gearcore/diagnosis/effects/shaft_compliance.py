"""A torsionally flexible drive shaft and a motor inertia: a second mode."""
from __future__ import annotations

from typing import Any, Mapping

from ..registry import FREQUENCY, EffectSpec, Parameter, Tolerance

_K = "effects.shaft_compliance."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "frequency_hz": p["frequency_hz"], _K + "inertia_ratio": p["inertia_ratio"]}
    if "damping_ratio" in p:
        out[_K + "damping_ratio"] = p["damping_ratio"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """Frequencies around where the residual's energy concentrates in Hz (a resonance the model
    lacks), from 20 Hz to the band limit, at an inertia ratio of 2."""
    peak = sig.resonance_hz(20.0, sig.band_limit_hz)
    if peak is None:
        return []
    return [{"frequency_hz": f, "inertia_ratio": 2.0} for f in (peak, peak / 1.4, peak * 1.4, peak / 2.0, peak * 2.0)
            if 20.0 <= f <= sig.band_limit_hz]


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
    lookalikes={"mesh_stiffness": "a speed that puts a mesh harmonic on the second mode"},
)
