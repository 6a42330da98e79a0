"""A local mesh-stiffness loss while one tooth meshes (a crack or a spall)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..registry import AMPLITUDE, EXACT, EffectSpec, Parameter, Tolerance
from ._common import shaft_parameter

_K = "effects.tooth_fault."
LOW_BAND_FRACTION = 0.25   # the depth is refitted on the lines below this fraction of the mesh frequency ...
LOW_BAND_CYCLES = 0.3      # ... and below this many cycles across the fitted window
#: the asymmetric window that is the sin2 window: peaking at half its width, tapered over all of it
SIN2_SHAPE = {"peak": 0.5, "taper": 1.0}
# the window's shape (docs/model.md §11.1, the asymmetric window): the catalogue's sin2 at (1/2, 1);
# the range of the peak keeps each side of it at least a twentieth of the width
_PEAK = Parameter("peak", "", 0.05, 0.95, "fraction of the width at which the loss peaks",
                  tolerance=Tolerance("abs", 0.1), optional=True, step=0.02, relative_step=False)
#: the skewed starts' peaks: the middles of the outer thirds of the peak's range (the middle
#: third's is sin2's 1/2)
SKEWED_PEAKS = tuple(_PEAK.low + (_PEAK.high - _PEAK.low) * (j + 0.5) / 3.0 for j in (0, 2))


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "tooth": p["tooth"], _K + "depth": p["depth"]}
    if "width" in p:
        out[_K + "width_mesh_periods"] = p["width"]
    if p.get("offset", 0.0) != 0.0:
        out[_K + "offset_mesh_periods"] = p["offset"]
    if p.get("shaft", "pinion") != "pinion":
        out[_K + "shaft"] = p["shaft"]
    peak, taper = float(p.get("peak", SIN2_SHAPE["peak"])), float(p.get("taper", SIN2_SHAPE["taper"]))
    if (peak, taper) != (SIN2_SHAPE["peak"], SIN2_SHAPE["taper"]):   # else the sin2 window itself
        out[_K + "window"] = "asymmetric"
        out[_K + "peak_fraction"] = peak
        out[_K + "taper_fraction"] = taper
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """Windows centred where the residual's synchronous average peaks, one mesh period wide, then
    as wide as the contact ratio, then twice that (up to 3, centred on the middle of the average's
    deviation: a wide loss may peak at an edge), then half a mesh period: the width trades off with
    the depth along a valley that a start on the wrong side of it does not leave. Where the core has
    the tapered window the shape is fitted too, from sin2 (peak 1/2, taper 1); after those, the same
    widths skewed (SKEWED_PEAKS), their peak at the average's: a loss peaking near one end (a slow
    rise and an abrupt end) lies across a ridge of the shape's fit from sin2. A taper walks from 1
    to a rectangle's 0 without one."""
    first, skewed = [], []
    shafts = ("pinion", "gear") if sig.supports(_K + "shaft") else ("pinion",)
    eps = float(min(max(sig.contact_ratio, 0.3), 3.0))
    offsets = sig.supports(_K + "offset_mesh_periods")
    shapes = sig.supports(_K + "taper_fraction")
    for shaft in shafts:
        z = sig.teeth(shaft)
        theta, score = sig.tsa_peak(shaft)
        middle = sig.tsa_centroid(shaft)
        for k, width in enumerate((1.0, eps, 2.0 * eps, 0.5)):
            width = float(min(max(width, 0.3), 3.0))
            centre = middle if width > eps else theta   # a wide window centred on the loss's middle, not its peak
            # (the window's start, in teeth from tooth 0; its shape, None for the catalogue's sin2)
            shaped = [(centre * z / (2 * math.pi) - width / 2.0, SIN2_SHAPE if shapes else None)]
            shaped += [(theta * z / (2 * math.pi) - peak * width, {"peak": peak, "taper": 1.0})
                       for peak in (SKEWED_PEAKS if shapes else ())]
            for j, (start, shape) in enumerate(shaped):
                tooth = int(math.floor(start + 0.5)) if offsets else int(round(start))
                s = {"tooth": tooth % z, "depth": 0.1, "width": width, "_score": (-k, score)}  # widths first, shafts by score
                if offsets:
                    s["offset"] = float(start - tooth)
                if shape:
                    s.update(shape)
                if shaft != "pinion":
                    s["shaft"] = shaft
                (first if j == 0 else skewed).append(s)
    out = []
    for group in (first, skewed):
        group.sort(key=lambda s: s["_score"], reverse=True)
        out += group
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
        _PEAK,
        Parameter("taper", "", 0.0, 1.0, "share of each side of the peak over which the loss rises and falls "
                  "(0: a rectangle)", tolerance=Tolerance("abs", 0.1), optional=True, step=0.02, relative_step=False),
        shaft_parameter("whose tooth is faulty"),
    ),
    model_keys=(_K + "tooth", _K + "depth", _K + "width_mesh_periods", _K + "offset_mesh_periods", _K + "shaft",
                _K + "window", _K + "peak_fraction", _K + "taper_fraction"),
    overrides=_overrides,
    starts=_starts,
    rank=10,
    canonical=_canonical,
    linear_scale="depth",
    max_starts=18,   # every sin2 start (8 with both shafts), then the skewed ones of the first widths
    low_band=(("depth",), _low_band_fraction),
    later=("peak", "taper"),
    lookalikes={"runout": "more revolutions per record (a fault repeats once per revolution with many orders)"},
)
