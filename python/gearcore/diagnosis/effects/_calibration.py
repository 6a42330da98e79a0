"""A calibration effect: one model number is off by a factor or has another value."""
from __future__ import annotations

from typing import Any, Callable

from ..registry import CALIBRATION, EffectSpec, Parameter

#: effect name -> (grid spacing "log"/"lin", step) of the scan over its range that gives its start
#: (gearcore.diagnosis.calibrate): finer than the width of the chi2 valley around the truth
SCAN_STEPS: dict[str, tuple[str, float]] = {}


def calibration_spec(name: str, description: str, param: str, key: str, low: float, high: float,
                     value: Callable[[Any, float], float], start: Callable[[Any], float], rank: int,
                     scan: tuple[str, float], lookalikes: dict[str, str] | None = None) -> EffectSpec:
    """``key`` set to ``value(model, p[param])``; the fit starts from the best of a scan over
    [low, high] with ``scan`` = (spacing, step), or from ``start(model)``."""
    SCAN_STEPS[name] = scan
    return EffectSpec(
        name=name, description=description,
        parameters=(Parameter(param, "", low, high, description, tolerance=CALIBRATION, step=2e-3),),
        model_keys=(key,),
        overrides=lambda model, p: {key: value(model, p[param])},
        starts=lambda sig: [{param: start(sig.model)}],
        rank=rank, lookalikes=lookalikes or {},
    )
