"""A calibration effect: one model number is off by a factor or has another value."""
from __future__ import annotations

from typing import Any, Callable

from ..registry import CALIBRATION, EffectSpec, Parameter


def calibration_spec(name: str, description: str, param: str, key: str, low: float, high: float,
                     value: Callable[[Any, float], float], start: Callable[[Any], float], rank: int,
                     lookalikes: dict[str, str] | None = None) -> EffectSpec:
    """``key`` set to ``value(model, p[param])``; the fit starts from ``start(model)``."""
    return EffectSpec(
        name=name, description=description,
        parameters=(Parameter(param, "", low, high, description, tolerance=CALIBRATION, step=2e-3),),
        model_keys=(key,),
        overrides=lambda model, p: {key: value(model, p[param])},
        starts=lambda sig: [{param: start(sig.model)}],
        rank=rank, lookalikes=lookalikes or {},
    )
