"""A torsionally flexible drive shaft and a motor inertia: a second mode."""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from scipy.optimize import brentq

from ..registry import FREQUENCY, EffectSpec, FitSpace, Parameter, Tolerance

_K = "effects.shaft_compliance."
START_DAMPING = 0.02      # the model's default shaft damping (docs/model.md §13)


def _overrides(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    out = {_K + "frequency_hz": p["frequency_hz"], _K + "inertia_ratio": p["inertia_ratio"]}
    if "damping_ratio" in p:
        out[_K + "damping_ratio"] = p["damping_ratio"]
    return out


def _starts(sig: Any) -> list[dict[str, Any]]:
    """A log grid of mode frequencies from 20 Hz to the band limit (steps of 1.6x) at inertia
    ratios 0.7 and 3, the ones nearest where the residual's energy concentrates in Hz (a
    resonance the model lacks) first."""
    hi = sig.band_limit_hz
    grid = np.geomspace(20.0, hi, max(2, int(math.log(hi / 20.0) / math.log(1.6)) + 1))
    peak = sig.resonance_hz(20.0, hi) or math.sqrt(20.0 * hi)
    grid = sorted(grid, key=lambda f: abs(math.log(f / peak)))
    return [{"frequency_hz": float(f), "inertia_ratio": r, "damping_ratio": START_DAMPING} for f in grid for r in (0.7, 3.0)]


def _lower_mode_hz(model: Any, f_open_hz: float, ratio: float) -> float:
    """The lower coupled mode (Hz) of motor, pinion and gear on the shaft and the mean mesh
    stiffness: the mode a record shows, where the open frequency and the ratio trade off."""
    i1, i2 = (float(v) for v in model["gear.inertia_kgm2"])
    rb1, rb2 = (float(v) for v in model.geometry["base_radius_m"])
    k0 = float(model["mesh.stiffness_N_per_m"])
    i0 = ratio * i1
    ks = (2 * math.pi * f_open_hz) ** 2 / (1.0 / i0 + 1.0 / i1)
    K = np.array([[ks, -ks, 0.0], [-ks, ks + k0 * rb1 ** 2, -k0 * rb1 * rb2], [0.0, -k0 * rb1 * rb2, k0 * rb2 ** 2]])
    m = 1.0 / np.sqrt([i0, i1, i2])
    w2 = np.sort(np.linalg.eigvalsh(K * np.outer(m, m)))
    return math.sqrt(max(float(w2[1]), 0.0)) / (2 * math.pi)


def _to_fit(model: Any, p: Mapping[str, Any]) -> dict[str, float]:
    return {"coupled_hz": _lower_mode_hz(model, float(p["frequency_hz"]), float(p["inertia_ratio"]))}


def _from_fit(model: Any, p: Mapping[str, Any]) -> dict[str, Any]:
    """The open frequency whose lower coupled mode is ``coupled_hz`` at this ratio (the lower mode
    rises with the shaft's stiffness; above what a rigid shaft gives it is the highest open frequency)."""
    q = {k: v for k, v in p.items() if k != "coupled_hz"}
    target, ratio = float(p["coupled_hz"]), float(p["inertia_ratio"])
    hi_hz = _PARAMS[0].high

    def gap(log_f: float) -> float:
        return math.log(_lower_mode_hz(model, math.exp(log_f), ratio) / target)
    lo, hi = math.log(max(target, _PARAMS[0].low)), math.log(max(target, _PARAMS[0].low))
    while gap(hi) < 0 and hi < math.log(hi_hz):
        hi = min(hi + math.log(2.0), math.log(hi_hz))
    if gap(hi) < 0:
        q["frequency_hz"] = hi_hz
        return q
    q["frequency_hz"] = float(math.exp(brentq(gap, lo, hi, xtol=1e-12))) if gap(lo) < 0 else float(math.exp(lo))
    return q


_PARAMS = (
    Parameter("frequency_hz", "Hz", 20.0, 1e5, "motor-pinion mode with the mesh open, sqrt(ks (1/I0 + 1/I1)) / 2 pi",
              tolerance=FREQUENCY, step=2e-3),
    Parameter("inertia_ratio", "", 0.05, 50.0, "motor inertia / pinion inertia", tolerance=Tolerance("rel", 0.1),
              step=1e-2),
    # fitted: a rig's shaft (couplings, bearings) is rarely damped as the model's default, and a
    # fixed wrong damping pulls the mode frequency off to fit the resonance's width
    Parameter("damping_ratio", "", 0.0, 10.0, "damping ratio of the shaft mode (the model's default when absent)",
              optional=True, step=1e-2),
)

#: fitted as (lower coupled mode, ratio): along the valley of (open frequency, ratio) the lower mode
#: the data show stays put, so the two coordinates are nearly independent
_SPACE = FitSpace(
    parameters=(Parameter("coupled_hz", "Hz", 5.0, 1e5, "lower coupled mode with the mean mesh stiffness",
                          tolerance=FREQUENCY, step=2e-3),),
    replaces=("frequency_hz",), to_fit=_to_fit, from_fit=_from_fit)


SPEC = EffectSpec(
    name="shaft_compliance",
    description="a torsionally flexible drive shaft and motor inertia: a second mode",
    parameters=_PARAMS,
    model_keys=(_K + "frequency_hz", _K + "inertia_ratio", _K + "damping_ratio"),
    overrides=_overrides,
    starts=_starts,
    rank=40,
    max_starts=6,
    fit_space=_SPACE,
    lookalikes={"mesh_stiffness": "a speed that puts a mesh harmonic on the second mode"},
)
