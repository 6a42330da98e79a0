"""Pieces shared by several effect specs (not an effect: modules starting with _ are skipped)."""
from __future__ import annotations

import math
from typing import Any

from ..registry import AMPLITUDE, EXACT, PHASE, Parameter

SHAFTS = ("pinion", "gear")


def shaft_parameter(what: str) -> Parameter:
    return Parameter("shaft", "", 0, 0, f"the shaft {what} (default pinion)", kind="choice", choices=SHAFTS,
                     tolerance=EXACT, fitted=False, optional=True)


def phase_parameter() -> Parameter:
    return Parameter("phase", "rad", -math.pi, math.pi, "phase of A sin(k theta + phase), theta from the marker",
                     tolerance=PHASE, optional=True, step=0.01, relative_step=False)


def amplitude_parameter(unit: str, high: float, description: str) -> Parameter:
    return Parameter("amplitude", unit, 0.0, high, description, tolerance=AMPLITUDE)


def harmonic_starts(sig: Any, max_orders: dict[str, int], count: int = 2) -> list[dict[str, Any]]:
    """Starts at the strongest integer orders of the residual on each shaft the model supports."""
    starts = []
    for shaft, kmax in max_orders.items():
        for order, amp in sig.strongest_orders(shaft, kmax, count):
            starts.append({"order": int(order), "amplitude": float(amp), "phase": 0.0,
                           **({"shaft": shaft} if shaft != "pinion" else {}), "_score": float(amp)})
    starts.sort(key=lambda s: -s.pop("_score") if "_score" in s else 0)
    return starts
