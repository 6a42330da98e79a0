"""An angle error of one encoder (mounting or coupling): in the measurement only, no dynamics.

The measured DTE is theta1 - (z2/z1) theta2: an error e1 = A sin(k theta1 + phase) of the pinion
encoder adds e1; an error of the gear encoder e2 = A sin(k theta2 + phase) adds -(z2/z1) e2, with
theta2 = (z1/z2) theta1 (the gear's zero at the marker, fitted freely when unknown)."""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..registry import EXACT, EffectSpec, Parameter
from ._common import amplitude_parameter, harmonic_starts, phase_parameter, shaft_parameter
from .runout import SEPARATED_FROM_AN_ENCODER_ERROR


def _term(model: Any, theta1: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    z1, z2 = (int(z) for z in model["gear.teeth"])
    k, a, ph = int(p["order"]), float(p["amplitude"]), float(p.get("phase", 0.0))
    if p.get("shaft", "pinion") == "pinion":
        return a * np.sin(k * theta1 + ph)
    return -(z2 / z1) * a * np.sin(k * theta1 * z1 / z2 + ph)


def _starts(sig: Any) -> list[dict[str, Any]]:
    starts = harmonic_starts(sig, {"pinion": sig.teeth("pinion") // 2, "gear": sig.teeth("gear") // 2})
    ratio = sig.teeth("gear") / sig.teeth("pinion")
    for s in starts:  # the gear encoder's own angle: its error reaches the DTE times z2/z1
        if s.get("shaft") == "gear":
            s["amplitude"] /= ratio
    return starts


def _canonical(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    """With z1 = z2 a gear encoder's error is a pinion encoder's with the opposite sign: one name."""
    z1, z2 = (int(z) for z in model["gear.teeth"])
    if p.get("shaft") == "gear" and z1 == z2:
        q = {k: v for k, v in p.items() if k != "shaft"}
        q["phase"] = math.remainder(float(p.get("phase", 0.0)) + math.pi, 2 * math.pi)
        return q
    return dict(p)


SPEC = EffectSpec(
    name="encoder_eccentricity",
    description="an angle error of one encoder (mounting, coupling): in the measurement only, no dynamic response",
    parameters=(
        Parameter("order", "", 1, 1000, "order of that encoder's shaft", kind="int", tolerance=EXACT, fitted=False),
        amplitude_parameter("rad", 1e-1, "angle error of that encoder, rad of its shaft"),
        phase_parameter(),
        shaft_parameter("whose encoder it is"),
    ),
    model_keys=(),
    overrides=None,
    measurement=_term,
    starts=_starts,
    harmonic=("amplitude", "phase"),
    linear_scale="amplitude",
    rank=25,
    canonical=_canonical,
    lookalikes={"runout": SEPARATED_FROM_AN_ENCODER_ERROR},
)
