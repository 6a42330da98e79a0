"""A shaft-order static-TE component missing from the measured static TE (an eccentricity)."""
from __future__ import annotations

from typing import Any, Mapping

from ..registry import EXACT, EffectSpec, Parameter
from ._common import amplitude_parameter, harmonic_starts, phase_parameter, shaft_parameter

_K = "effects.runout."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "order": p["order"], _K + "amplitude_rad": p["amplitude"], _K + "phase_rad": p.get("phase", 0.0)}
    if p.get("shaft", "pinion") != "pinion":
        out[_K + "shaft"] = p["shaft"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    shafts = {"pinion": sig.teeth("pinion") // 2}
    if sig.supports(_K + "shaft"):
        shafts["gear"] = sig.teeth("gear") // 2
    return harmonic_starts(sig, {s: min(k, 64) for s, k in shafts.items()})


SPEC = EffectSpec(
    name="runout",
    description="a shaft-order static-TE component missing from the measured static TE (eccentricity)",
    parameters=(
        Parameter("order", "", 1, 64, "order of the shaft's revolution (1 .. z/2 of that shaft)", kind="int",
                  tolerance=EXACT, fitted=False),
        amplitude_parameter("rad", 1e-2, "amplitude of the static-TE component, on the pinion"),
        phase_parameter(),
        shaft_parameter("whose order it is"),
    ),
    model_keys=(_K + "order", _K + "amplitude_rad", _K + "phase_rad", _K + "shaft"),
    overrides=_overrides,
    starts=_starts,
    harmonic=("amplitude", "phase"),
    rank=20,
    lookalikes={"encoder_eccentricity": "a speed near the mesh resonance (runout is filtered by the dynamics, an "
                                        "encoder error is not)",
                "torque_ripple": "another load (a torque ripple scales with the load, a runout does not)"},
)
