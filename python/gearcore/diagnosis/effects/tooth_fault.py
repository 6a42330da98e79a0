"""A local mesh-stiffness loss while one tooth meshes (a crack or a spall)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..registry import AMPLITUDE, EXACT, EffectSpec, Parameter, Tolerance
from ._common import shaft_parameter

_K = "effects.tooth_fault."
LOW_BAND_FRACTION = 0.25   # the depth is refitted on the lines below this fraction of the mesh frequency ...
LOW_BAND_CYCLES = 0.3      # ... and below this many cycles across the fitted window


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
    """Windows centred where the residual's synchronous average peaks, one mesh period wide, then
    as wide as the contact ratio, then twice that (up to 3, centred on the middle of the average's
    deviation: a wide loss may peak at an edge), then half a mesh period: the width trades off with
    the depth along a valley that a start on the wrong side of it does not leave."""
    out = []
    shafts = ("pinion", "gear") if sig.supports(_K + "shaft") else ("pinion",)
    eps = float(min(max(sig.contact_ratio, 0.3), 3.0))
    offsets = sig.supports(_K + "offset_mesh_periods")
    for shaft in shafts:
        z = sig.teeth(shaft)
        theta, score = sig.tsa_peak(shaft)
        middle = sig.tsa_centroid(shaft)
        for k, width in enumerate((1.0, eps, 2.0 * eps, 0.5)):
            width = float(min(max(width, 0.3), 3.0))
            centre = middle if width > eps else theta   # a wide window centred on the loss's middle, not its peak
            start = centre * z / (2 * math.pi) - width / 2.0   # the window's start, in teeth from tooth 0
            tooth = int(math.floor(start + 0.5)) if offsets else int(round(start))
            s = {"tooth": tooth % z, "depth": 0.1, "width": width, "_score": (-k, score)}  # widths first, shafts by score
            if offsets:
                s["offset"] = float(start - tooth)
            if shaft != "pinion":
                s["shaft"] = shaft
            out.append(s)
    out.sort(key=lambda s: s["_score"], reverse=True)
    for s in out:
        del s["_score"]
    return out


def _low_band_fraction(p: Mapping[str, Any]) -> float:
    """The fraction of the mesh frequency below which the depth is refitted: where a line has at
    most LOW_BAND_CYCLES cycles across the fitted window, the loss's spectrum is its area (and
    centroid) whatever its shape. Relative to its area, a loss of width w and variance s^2 (in mesh
    periods) has 1 - 2 pi^2 nu^2 s^2 at nu cycles a mesh period: a rectangle 3 wide (s^2 = 0.75)
    and the sin^2 of the same width (0.29) differ by 9 nu^2, 19 % on average over nu < 0.25 (the
    area fitted 23 % low), 3 % below 0.3 / 3 (fitted 0.4 / 3: 10 % low, beside a pitch error)."""
    width = float(p.get("width", 1.0))
    return min(LOW_BAND_FRACTION, LOW_BAND_CYCLES / max(width, 1e-6))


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
        # its range: a start one tooth off walks to the window (reported in [-0.5, 0.5))
        Parameter("offset", "mesh periods", -1.5, 1.5, "position of the window after the tooth's entry",
                  tolerance=Tolerance("abs", 0.1), optional=True, step=0.02, relative_step=False),
        shaft_parameter("whose tooth is faulty"),
    ),
    model_keys=(_K + "tooth", _K + "depth", _K + "width_mesh_periods", _K + "offset_mesh_periods", _K + "shaft"),
    overrides=_overrides,
    starts=_starts,
    rank=10,
    canonical=_canonical,
    linear_scale="depth",
    max_starts=6,
    low_band=(("depth",), _low_band_fraction),
    lookalikes={"runout": "more revolutions per record (a fault repeats once per revolution with many orders)"},
)
