"""An external drive-torque fluctuation at a frequency fixed in Hz or at a shaft order."""
from __future__ import annotations

from typing import Any, Mapping

from ..registry import EXACT, FREQUENCY, EffectSpec, Parameter
from ._common import amplitude_parameter, phase_parameter

_K = "effects.torque_ripple."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    if ("frequency_hz" in p) == ("order" in p):
        raise ValueError("effect torque_ripple: give exactly one of frequency_hz and order")
    out = {_K + "amplitude": p["amplitude"]}
    if "phase" in p:
        out[_K + "phase_rad"] = p["phase"]
    out.update({_K + "frequency_hz": p["frequency_hz"]} if "frequency_hz" in p else {_K + "order": p["order"]})
    # always written: the model's own default is the motor once a shaft is in the model, so a ripple
    # found before a shaft_compliance (on the pinion) would move behind the shaft when one is added
    out[_K + "location"] = p.get("location", "pinion")
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """The line common to the training records, from 0.5 Hz to the band limit: fixed in Hz or at a
    pinion order, whichever axis lines the records' peaks up better (the other kept second)."""
    hz = sig.common_line(0.5, sig.band_limit_hz, orders=False)
    order = sig.common_line(0.5, sig.band_limit_hz, orders=True)
    cands = []
    if hz:
        cands.append((hz[1], {"frequency_hz": hz[0], "amplitude": 0.02, "phase": 0.0}))
    if order:
        cands.append((order[1], {"order": order[0], "amplitude": 0.02, "phase": 0.0}))
        if abs(order[0] - round(order[0])) < 0.02 and round(order[0]) >= 1:
            cands.append((order[1] * 0.999, {"order": float(round(order[0])), "amplitude": 0.02, "phase": 0.0}))
    cands.sort(key=lambda c: -c[0])
    # on the pinion, said: the report must not read as the model's default (the motor, with a shaft)
    return [{**c, "location": "pinion"} for _, c in cands]


SPEC = EffectSpec(
    name="torque_ripple",
    description="drive-torque fluctuation fixed in Hz or at a shaft order",
    parameters=(
        Parameter("frequency_hz", "Hz", 0.5, 1e5, "ripple frequency fixed in Hz (0.5 Hz to the record's band limit)",
                  tolerance=FREQUENCY, optional=True, step=1e-4),
        Parameter("order", "", 0.05, 1000.0, "ripple at this (fractional) pinion order", tolerance=FREQUENCY,
                  optional=True, step=1e-4),
        amplitude_parameter("", 0.9, "amplitude as a fraction of the drive torque"),
        phase_parameter(),
        Parameter("location", "", 0, 0, "where the ripple acts (default pinion)", kind="choice",
                  choices=("pinion", "motor"), tolerance=EXACT, fitted=False, optional=True),
    ),
    model_keys=(_K + "frequency_hz", _K + "order", _K + "amplitude", _K + "phase_rad", _K + "location"),
    overrides=_overrides,
    starts=_starts,
    harmonic=("amplitude", "phase"),
    linear_scale="amplitude",
    phase_per_record="frequency_hz",
    # a ripple whose fit cannot bound its amplitude makes no line of its own: a stand-in
    determined=("amplitude",),
    rank=30,
    lookalikes={"runout": "another load (a torque ripple scales with the load, a runout does not)"},
)
