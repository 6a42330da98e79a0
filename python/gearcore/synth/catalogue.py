"""The truth side's own reading of the catalogue of effects: how a hidden catalogue cause becomes
model input, written from the documents, not from the diagnosis.

The diagnosis turns a candidate into model keys with its own code (``gearcore.diagnosis.effects``);
the synthetic rig must not share it, or a mistake there would be in the truth and in the fit alike
and cancel out. Here every catalogue effect (docs/data-format.md §7: names and parameters) is
described by what it is physically, and written as the model's documented TOML keys (docs/model.md
§11 and §13.3) directly. The encoder error, which has no model key, is the rig's own angle error,
formed here from the DTE's definition θ1 − (z2/z1) θ2.

Nothing in ``gearcore.synth`` imports ``gearcore.diagnosis`` (tests/python/test_synth_truth_apart.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from ..model import Model

SHAFTS = ("pinion", "gear")
LOCATIONS = ("pinion", "motor")


@dataclass(frozen=True)
class EffectTruth:
    """One catalogue effect as the truth side knows it: its parameters (data-format.md §7 names),
    which are required, their kinds ("int", "float", or a tuple of the allowed words), and how it
    enters: ``keys(model, params)`` the model keys (docs/model.md §13.3), or ``angle_error(model,
    theta1_rad, params)`` the rig's angle error in rad of DTE (an effect in the measurement only)."""

    name: str
    parameters: Mapping[str, Any]
    required: tuple[str, ...]
    keys: Callable[[Model, Mapping[str, Any]], dict[str, Any]] | None = None
    angle_error: Callable[[Model, np.ndarray, Mapping[str, Any]], np.ndarray] | None = None


def _tooth_fault(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # docs/model.md §11.1: k -> k (1 - d W(u)) over a window of w mesh periods from tooth j's entry (+ o)
    k = "effects.tooth_fault."
    out: dict[str, Any] = {k + "tooth": int(p["tooth"]), k + "depth": float(p["depth"])}
    if "width" in p:
        out[k + "width_mesh_periods"] = float(p["width"])
    if float(p.get("offset", 0.0)) != 0.0:
        out[k + "offset_mesh_periods"] = float(p["offset"])
    if p.get("shaft", "pinion") == "gear":
        out[k + "shaft"] = "gear"
    return out


def _runout(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # docs/model.md §11.2: static TE + A sin(k theta + phi), A in rad on the pinion
    k = "effects.runout."
    out: dict[str, Any] = {k + "order": int(p["order"]), k + "amplitude_rad": float(p["amplitude"]),
                           k + "phase_rad": float(p.get("phase", 0.0))}
    if p.get("shaft", "pinion") == "gear":
        out[k + "shaft"] = "gear"
    # An eccentric shaft moves the tooth pair, both flanks alike: where its amplitude along the line
    # of action is a sizeable part of the gap, the paper's "gap" combination (the TE closing one side
    # of the backlash) would be a different physics; the geometric one is the shift (docs/model.md §5).
    base_radius_m = float(model.geometry["base_radius_m"][0])
    if abs(float(p["amplitude"])) * base_radius_m > 0.5 * float(model["mesh.half_backlash_m"]):
        out["te.combine"] = "shift"
    return out


def _torque_ripple(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # docs/model.md §11.3: T1 (1 + a sin(Omega t + phi)), Omega fixed in Hz or at a pinion order
    if ("frequency_hz" in p) == ("order" in p):
        raise ValueError("effect torque_ripple: give exactly one of frequency_hz and order")
    k = "effects.torque_ripple."
    out: dict[str, Any] = {k + "amplitude": float(p["amplitude"]), k + "phase_rad": float(p.get("phase", 0.0))}
    if "frequency_hz" in p:
        out[k + "frequency_hz"] = float(p["frequency_hz"])
    else:
        out[k + "order"] = float(p["order"])
    # the catalogue's ripple is an external torque on the pinion; a drive's ripple behind a shaft is a
    # form of its own (Cause.keys: effects.torque_ripple.location = "motor")
    out[k + "location"] = str(p.get("location", "pinion"))
    return out


def _shaft_compliance(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # docs/model.md §11.4: f_s = sqrt(ks (1/I0 + 1/I1)) / 2 pi with the mesh open, r = I0 / I1
    k = "effects.shaft_compliance."
    out = {k + "frequency_hz": float(p["frequency_hz"]), k + "inertia_ratio": float(p["inertia_ratio"])}
    if "damping_ratio" in p:
        out[k + "damping_ratio"] = float(p["damping_ratio"])
    return out


def _mesh_stiffness(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # the mean mesh stiffness k0 times scale; the damping ratio stays (xi is relative to k0 and me)
    return {"mesh.stiffness_N_per_m": float(model["mesh.stiffness_N_per_m"]) * float(p["scale"])}


def _damping(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    return {"mesh.damping_ratio": float(p["xi"])}


def _contact_exponent(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    return {"mesh.exponent": float(p["n"])}


def _backlash(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # The gap b -> s b with the contact law unchanged. The elastic force is k0 B (delta/B)^n
    # (docs/model.md §6.2, B the half backlash), i.e. k0 B^(1-n) delta^n: the same force law at the new
    # gap needs k0' = k0 s^(n-1). The viscous coefficient c = 2 xi sqrt(k0 me) kept: xi' = xi s^-(n-1)/2.
    s = float(p["scale"])
    n = float(model["mesh.exponent"])
    return {"mesh.half_backlash_m": float(model["mesh.half_backlash_m"]) * s,
            "mesh.stiffness_N_per_m": float(model["mesh.stiffness_N_per_m"]) * s ** (n - 1.0),
            "mesh.damping_ratio": float(model["mesh.damping_ratio"]) * s ** (-(n - 1.0) / 2.0)}


def _encoder_angle_error(model: Model, theta1_rad: np.ndarray, p: Mapping[str, Any]) -> np.ndarray:
    """An encoder's angle error e = A sin(k theta + phi) of its own shaft; in the DTE
    theta1 - (z2/z1) theta2 the pinion's adds +e1, the gear's -(z2/z1) e2 (theta2 = (z1/z2) theta1 from
    the gear's zero at the marker)."""
    z1, z2 = (int(z) for z in model["gear.teeth"])
    order, amplitude, phase = int(p["order"]), float(p["amplitude"]), float(p.get("phase", 0.0))
    if p.get("shaft", "pinion") == "pinion":
        return amplitude * np.sin(order * theta1_rad + phase)
    theta2 = theta1_rad * z1 / z2
    return -(z2 / z1) * amplitude * np.sin(order * theta2 + phase)


_HARMONIC = {"order": "int", "amplitude": "float", "phase": "float", "shaft": SHAFTS}

EFFECTS: dict[str, EffectTruth] = {e.name: e for e in (
    EffectTruth("tooth_fault", {"tooth": "int", "depth": "float", "width": "float", "offset": "float", "shaft": SHAFTS},
                ("tooth", "depth"), keys=_tooth_fault),
    EffectTruth("runout", _HARMONIC, ("order", "amplitude"), keys=_runout),
    EffectTruth("encoder_eccentricity", _HARMONIC, ("order", "amplitude"), angle_error=_encoder_angle_error),
    EffectTruth("torque_ripple", {"frequency_hz": "float", "order": "float", "amplitude": "float", "phase": "float",
                                  "location": LOCATIONS}, ("amplitude",), keys=_torque_ripple),
    EffectTruth("shaft_compliance", {"frequency_hz": "float", "inertia_ratio": "float", "damping_ratio": "float"},
                ("frequency_hz", "inertia_ratio"), keys=_shaft_compliance),
    EffectTruth("mesh_stiffness", {"scale": "float"}, ("scale",), keys=_mesh_stiffness),
    EffectTruth("damping", {"xi": "float"}, ("xi",), keys=_damping),
    EffectTruth("contact_exponent", {"n": "float"}, ("n",), keys=_contact_exponent),
    EffectTruth("backlash", {"scale": "float"}, ("scale",), keys=_backlash),
)}
#: the catalogue's effect names (docs/data-format.md §7)
CATALOGUE_NAMES = tuple(EFFECTS)


def check_names(what: str, given: Mapping[str, Any], allowed: Any, required: Any) -> None:
    """ValueError naming ``what``'s unknown or missing parameters."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ValueError(f"{what}: unknown parameter(s) {', '.join(unknown)}; expected {', '.join(allowed)}")
    missing = [k for k in required if k not in given]
    if missing:
        raise ValueError(f"{what}: missing parameter(s) {', '.join(missing)}")


def effect(name: str) -> EffectTruth:
    """The truth-side description of catalogue effect ``name``; ValueError for another name."""
    if name not in EFFECTS:
        raise ValueError(f"unknown effect {name!r}; expected one of {', '.join(EFFECTS)}")
    return EFFECTS[name]


def normalise(name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Checked parameters of effect ``name`` (data-format.md §7 names; the model file's
    ``*_rad`` / ``*_hz`` / ``*_mesh_periods`` spellings accepted), each of its kind."""
    e = effect(name)
    p = dict(params)
    for k in list(p):
        for short in e.parameters:
            if k in (f"{short}_rad", f"{short}_hz", f"{short}_mesh_periods") and short not in p:
                p[short] = p.pop(k)
    check_names(f"effect {name}", p, list(e.parameters), e.required)
    out: dict[str, Any] = {}
    for k, v in p.items():
        kind = e.parameters[k]
        where = f"effect {name}: {k}"
        if isinstance(kind, tuple):
            if v not in kind:
                raise ValueError(f"{where} = {v!r}: expected one of {', '.join(kind)}")
            out[k] = v
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"{where} = {v!r} is not a number")
        x = float(v)
        if not math.isfinite(x):
            raise ValueError(f"{where} = {v!r}: expected a finite number")
        if kind == "int":
            if x != int(x):
                raise ValueError(f"{where} must be an integer, got {v!r}")
            out[k] = int(x)
        else:
            out[k] = x
    return out


def model_keys(model: Model, name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """The model keys (docs/model.md §13.3 and §2) that put catalogue effect ``name`` with
    ``params`` into the nominal ``model``; {} for an effect in the measurement only."""
    e = effect(name)
    p = normalise(name, params)
    return {} if e.keys is None else e.keys(model, p)


def angle_error(model: Model, name: str, params: Mapping[str, Any]) -> Callable[[np.ndarray], np.ndarray] | None:
    """For an effect in the measurement only (an encoder's error): pinion angle (rad) -> its DTE
    term (rad); None for an effect that acts through the dynamics."""
    e = effect(name)
    if e.angle_error is None:
        return None
    p = normalise(name, params)
    fn = e.angle_error
    return lambda theta1: fn(model, theta1, p)


def parse(text: str) -> tuple[str, dict[str, Any]]:
    """``name:key=value,...`` (as ``gearcore synth --effect``), e.g. ``tooth_fault:tooth=17,depth=0.1``."""
    name, _, rest = text.partition(":")
    name = name.strip()
    try:
        effect(name)
    except ValueError as e:
        raise ValueError(f"--effect {text!r}: {e}") from None
    params: dict[str, Any] = {}
    for item in filter(None, (x.strip() for x in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"--effect {text!r}: expected key=value, got {item!r}")
        k, v = k.strip(), v.strip()
        try:
            params[k] = float(v) if any(c in v for c in ".eEn") and v not in SHAFTS + LOCATIONS else int(v)
        except ValueError:
            params[k] = v   # a word such as shaft=gear; checked below
    try:
        return name, normalise(name, params)
    except ValueError as e:
        raise ValueError(f"--effect {text!r}: {e}") from None
