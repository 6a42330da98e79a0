"""A local mesh-stiffness loss while one tooth meshes (a crack or a spall)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..registry import AMPLITUDE, EXACT, EffectSpec, Parameter, Tolerance
from ._common import shaft_parameter

_K = "effects.tooth_fault."


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "tooth": p["tooth"], _K + "depth": p["depth"]}
    if "width" in p:
        out[_K + "width_mesh_periods"] = p["width"]
    if p.get("offset", 0.0) != 0.0:
        out[_K + "offset_mesh_periods"] = p["offset"]
    if p.get("shaft", "pinion") != "pinion":
        out[_K + "shaft"] = p["shaft"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """The tooth whose pass lines up with the peak of the residual's synchronous average, and its
    neighbours; the window starts as wide as the contact ratio."""
    out = []
    shafts = ("pinion", "gear") if sig.supports(_K + "shaft") else ("pinion",)
    width0 = float(min(max(sig.contact_ratio, 0.3), 3.0))
    for shaft in shafts:
        z = sig.teeth(shaft)
        theta, score = sig.tsa_peak(shaft)
        j0 = int(round(theta * z / (2 * math.pi) - width0 / 2.0)) % z
        for dj in (0, -1, 1):
            s = {"tooth": (j0 + dj) % z, "depth": 0.1, "width": width0, "_score": score - 1e-3 * abs(dj)}
            if sig.supports(_K + "offset_mesh_periods"):
                s["offset"] = 0.0
            if shaft != "pinion":
                s["shaft"] = shaft
            out.append(s)
    out.sort(key=lambda s: -s.pop("_score"))
    return out


def _canonical(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    """A window start of tooth + offset is reported as the nearest tooth and an offset in [-0.5, 0.5)."""
    if "offset" not in p:
        return dict(p)
    z = int(model["gear.teeth"][0 if p.get("shaft", "pinion") == "pinion" else 1])
    start = p["tooth"] + p["offset"]
    tooth = int(math.floor(start + 0.5))
    return {**p, "tooth": tooth % z, "offset": float(start - tooth)}


SPEC = EffectSpec(
    name="tooth_fault",
    description="local mesh-stiffness loss while one tooth meshes (crack, spall)",
    parameters=(
        Parameter("tooth", "", 0, 1000, "index of the faulty tooth on its gear (docs/data-format.md convention)",
                  kind="int", tolerance=EXACT, fitted=False),
        Parameter("depth", "", 0.0, 0.9, "fraction of the mesh stiffness lost at the window's peak", tolerance=AMPLITUDE),
        Parameter("width", "mesh periods", 0.3, 3.0, "width of the stiffness window", tolerance=Tolerance("rel", 0.15),
                  optional=True, step=0.02, relative_step=False),
        Parameter("offset", "mesh periods", -0.5, 0.5, "position of the window after the tooth's entry",
                  tolerance=Tolerance("abs", 0.1), optional=True, step=0.02, relative_step=False),
        shaft_parameter("whose tooth is faulty"),
    ),
    model_keys=(_K + "tooth", _K + "depth", _K + "width_mesh_periods", _K + "offset_mesh_periods", _K + "shaft"),
    overrides=_overrides,
    starts=_starts,
    rank=10,
    canonical=_canonical,
    lookalikes={"runout": "more revolutions per record (a fault repeats once per revolution with many orders)"},
)
