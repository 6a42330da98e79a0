"""An external drive-torque fluctuation at a frequency fixed in Hz or at a shaft order."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..registry import FREQUENCY, EffectSpec, Parameter
from ._common import amplitude_parameter, phase_parameter

_K = "effects.torque_ripple."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    if ("frequency_hz" in p) == ("order" in p):
        raise ValueError("effect torque_ripple: give exactly one of frequency_hz and order")
    out = {_K + "amplitude": p["amplitude"], _K + "phase_rad": p.get("phase", 0.0)}
    out.update({_K + "frequency_hz": p["frequency_hz"]} if "frequency_hz" in p else {_K + "order": p["order"]})
    if p.get("location", "pinion") != "pinion":
        out[_K + "location"] = p["location"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """The strongest line of the residual at each training point (0.5 Hz to the band limit): a
    ripple fixed in Hz when the lines agree in Hz, at an order when they agree in order."""
    lines = sig.strongest_lines(0.5, sig.band_limit_hz)
    if not lines:
        return []
    hz = [f for f, _, _ in lines]
    orders = [f / f1 for f, f1, _ in lines]
    w = [a for _, _, a in lines]
    mean_hz = sum(a * f for a, f in zip(w, hz)) / sum(w)
    mean_order = sum(a * k for a, k in zip(w, orders)) / sum(w)
    spread_hz = math.sqrt(sum(a * (f / mean_hz - 1) ** 2 for a, f in zip(w, hz)) / sum(w))
    spread_order = math.sqrt(sum(a * (k / mean_order - 1) ** 2 for a, k in zip(w, orders)) / sum(w))
    amp = 0.02
    by_hz = {"frequency_hz": mean_hz, "amplitude": amp, "phase": 0.0}
    by_order = {"order": mean_order, "amplitude": amp, "phase": 0.0}
    out = [by_hz, by_order] if spread_hz <= spread_order else [by_order, by_hz]
    if abs(mean_order - round(mean_order)) < 0.02 and round(mean_order) >= 1:
        out.insert(1 if spread_hz <= spread_order else 0, {"order": float(round(mean_order)), "amplitude": amp,
                                                           "phase": 0.0})
    return out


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
                  choices=("pinion", "motor"), fitted=False, optional=True),
    ),
    model_keys=(_K + "frequency_hz", _K + "order", _K + "amplitude", _K + "phase_rad", _K + "location"),
    overrides=_overrides,
    starts=_starts,
    harmonic=("amplitude", "phase"),
    rank=30,
    lookalikes={"runout": "another load (a torque ripple scales with the load, a runout does not)"},
)
