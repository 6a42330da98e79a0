"""A shaft-order static-TE component missing from the measured static TE (an eccentricity)."""
from __future__ import annotations

from typing import Any, Mapping

from ..registry import EXACT, EffectSpec, Parameter
from ._common import amplitude_parameter, harmonic_starts, phase_parameter, shaft_parameter

#: what tells a runout from an encoder error of the same order (they look alike at low speed)
SEPARATED_FROM_AN_ENCODER_ERROR = ("at a quasi-static speed the response to a static-TE runout equals the measured "
                                   "angle error; a speed near the mesh resonance separates them (runout is "
                                   "filtered by the dynamics, an encoder error is not)")

_K = "effects.runout."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "order": p["order"], _K + "amplitude_rad": p["amplitude"]}
    if "phase" in p:
        out[_K + "phase_rad"] = p["phase"]
    if p.get("shaft", "pinion") != "pinion":
        out[_K + "shaft"] = p["shaft"]
    # a runout of more than half the gap (tens of mrad of a gear's once-per-rev) moves both flanks:
    # with the paper's "gap" combination it would close the backlash, which a geometric error does
    # not; where the teeth stay on one flank the two combinations give the same response
    rb1 = float(model.geometry["base_radius_m"][0])
    if abs(float(p["amplitude"])) * rb1 > 0.5 * float(model["mesh.half_backlash_m"]):
        out["te.combine"] = "shift"
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    shafts = {"pinion": sig.teeth("pinion") // 2}
    if sig.supports(_K + "shaft"):
        shafts["gear"] = sig.teeth("gear") // 2
    return harmonic_starts(sig, {s: min(k, 64) for s, k in shafts.items()})


def _canonical(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    """With z1 = z2 (and the gear's zero at the marker) a gear runout is the pinion's: said so."""
    z1, z2 = (int(z) for z in model["gear.teeth"])
    if p.get("shaft") == "gear" and z1 == z2 and float(model.entries.get("te.gear_angle_at_marker_rad", 0.0)) == 0.0:
        return {k: v for k, v in p.items() if k != "shaft"}
    return dict(p)


SPEC = EffectSpec(
    name="runout",
    description="a shaft-order static-TE component missing from the measured static TE (eccentricity)",
    parameters=(
        Parameter("order", "", 1, 64, "order of the shaft's revolution (1 .. z/2 of that shaft)", kind="int",
                  tolerance=EXACT, fitted=False),
        amplitude_parameter("rad", 1e-1, "amplitude of the static-TE component, on the pinion (rigs show "
                                                  "30 mrad of a gear's once-per-rev)"),
        phase_parameter(),
        shaft_parameter("whose order it is"),
    ),
    model_keys=(_K + "order", _K + "amplitude_rad", _K + "phase_rad", _K + "shaft"),
    overrides=_overrides,
    starts=_starts,
    harmonic=("amplitude", "phase"),
    linear_scale="amplitude",
    rank=20,
    canonical=_canonical,
    lookalikes={"encoder_eccentricity": SEPARATED_FROM_AN_ENCODER_ERROR,
                "torque_ripple": "another load (a torque ripple scales with the load, a runout does not)"},
)
