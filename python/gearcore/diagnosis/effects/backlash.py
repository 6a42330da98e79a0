"""The gap differs; the tooth contact law does not.

In the model's dimensionless form (docs/model.md) the contact force is k0 B (S/B)^n, that is
k0 B^(1-n) S^n in the physical penetration S: a backlash B' = s B with the same contact law needs
k0' = k0 s^(n-1). The viscous mesh damping 2 xi sqrt(k0 me) is kept too (xi' = xi s^(-(n-1)/2)), so
that only the gap changes (the response is then the same to 1e-10 rad wherever the back flank is
not reached). Where the teeth never reach the back flank the gap never shows: not identifiable.
"""
from __future__ import annotations

from typing import Any, Mapping

from ..registry import CALIBRATION, EffectSpec, Parameter
from ._calibration import SCAN_STEPS


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    s = float(p["scale"])
    n = float(model["mesh.exponent"])
    return {"mesh.half_backlash_m": float(model["mesh.half_backlash_m"]) * s,
            "mesh.stiffness_N_per_m": float(model["mesh.stiffness_N_per_m"]) * s ** (n - 1.0),
            "mesh.damping_ratio": float(model["mesh.damping_ratio"]) * s ** (-(n - 1.0) / 2.0)}


def _identifiable(sig: Any) -> str | None:
    if sig.back_flank_contact:
        return None
    return ("the backlash cannot be seen in these data: at no operating point do the teeth cross the gap to the "
            "back flank, so the gap never enters the response (a speed and load with back-flank impacts would "
            "show it)")


# the gap sets the free flight between impacts: 10 % in B is a clear change of their timing
SCAN_STEPS["backlash"] = ("log", 0.1)

SPEC = EffectSpec(
    name="backlash",
    description="the backlash (gap) differs; the contact law k0 B^(1-n), n and the damping do not",
    parameters=(Parameter("scale", "", 0.2, 5.0, "backlash / nominal backlash", tolerance=CALIBRATION, step=5e-3),),
    model_keys=("mesh.half_backlash_m", "mesh.stiffness_N_per_m", "mesh.damping_ratio"),
    overrides=_overrides,
    starts=lambda sig: [{"scale": 1.0}] if sig.back_flank_contact else [],
    rank=80,
    identifiable=_identifiable,
    lookalikes={"damping": "a speed where the teeth separate, at another load"},
)

