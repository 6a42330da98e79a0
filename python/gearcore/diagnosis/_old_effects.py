"""The catalogue of model extensions (DATA.md): names, parameters, and how each maps onto the
model's dotted keys. The physics of every effect lives in the C++ core; this is the translation."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ..model import Model

CATALOGUE = ("tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness", "damping",
             "contact_exponent")


@dataclass(frozen=True)
class EffectInfo:
    name: str
    parameters: tuple[str, ...]   # DATA.md names
    optional: tuple[str, ...]
    description: str


INFO = {
    "tooth_fault": EffectInfo("tooth_fault", ("tooth", "depth"), ("width_mesh_periods",),
                              "local mesh-stiffness loss while one pinion tooth meshes (crack, spall)"),
    "runout": EffectInfo("runout", ("order", "amplitude"), ("phase",),
                         "a shaft-order static-TE component missing from the measured static TE (eccentricity)"),
    "torque_ripple": EffectInfo("torque_ripple", ("amplitude",), ("frequency_hz", "order", "phase"),
                                "drive-torque fluctuation fixed in Hz or at a shaft order"),
    "shaft_compliance": EffectInfo("shaft_compliance", ("frequency_hz", "inertia_ratio"), ("damping_ratio",),
                                   "a torsionally flexible drive shaft and motor inertia: a second mode"),
    "mesh_stiffness": EffectInfo("mesh_stiffness", ("scale",), (), "the mean mesh stiffness k0 is off"),
    "damping": EffectInfo("damping", ("xi",), (), "the damping ratio xi is off"),
    "contact_exponent": EffectInfo("contact_exponent", ("n",), (), "the contact force exponent n is off"),
}

# DATA.md parameter name -> model TOML key, per effect
_KEYS = {
    "tooth_fault": {"tooth": "effects.tooth_fault.tooth", "depth": "effects.tooth_fault.depth",
                    "width_mesh_periods": "effects.tooth_fault.width_mesh_periods"},
    "runout": {"order": "effects.runout.order", "amplitude": "effects.runout.amplitude_rad",
               "phase": "effects.runout.phase_rad"},
    "torque_ripple": {"frequency_hz": "effects.torque_ripple.frequency_hz", "order": "effects.torque_ripple.order",
                      "amplitude": "effects.torque_ripple.amplitude", "phase": "effects.torque_ripple.phase_rad"},
    "shaft_compliance": {"frequency_hz": "effects.shaft_compliance.frequency_hz",
                         "inertia_ratio": "effects.shaft_compliance.inertia_ratio",
                         "damping_ratio": "effects.shaft_compliance.damping_ratio"},
}
_INTEGER = {("tooth_fault", "tooth"), ("runout", "order")}


def effect_overrides(model: Model, name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted-key overrides that add effect ``name`` with ``params`` (DATA.md names; the TOML key
    names such as ``amplitude_rad`` are accepted too) to the nominal ``model``."""
    if name not in INFO:
        raise ValueError(f"effect {name!r}: unknown; the catalogue has {', '.join(CATALOGUE)}")
    info = INFO[name]
    allowed = set(info.parameters) | set(info.optional)
    p = dict(params)
    for k in list(p):  # accept TOML-style names too
        for short in allowed:
            if k in (f"{short}_rad", f"{short}_hz") and short not in p:
                p[short] = p.pop(k)
    unknown = set(p) - allowed
    if unknown:
        raise ValueError(f"effect {name}: unknown parameter(s) {', '.join(sorted(unknown))}; "
                         f"expected {', '.join(info.parameters + info.optional)}")
    missing = [k for k in info.parameters if k not in p]
    if missing:
        raise ValueError(f"effect {name}: missing parameter(s) {', '.join(missing)}")
    if name == "mesh_stiffness":
        return {"mesh.stiffness_N_per_m": float(model["mesh.stiffness_N_per_m"]) * float(p["scale"])}
    if name == "damping":
        return {"mesh.damping_ratio": float(p["xi"])}
    if name == "contact_exponent":
        return {"mesh.exponent": float(p["n"])}
    out: dict[str, Any] = {}
    for k, v in p.items():
        if (name, k) in _INTEGER:
            if float(v) != int(float(v)):
                raise ValueError(f"effect {name}: {k} must be an integer, got {v!r}")
            v = int(float(v))
        else:
            v = float(v)
        out[_KEYS[name][k]] = v
    return out


def with_effect(model: Model, name: str | None, params: Mapping[str, Any] | None = None) -> Model:
    """The model with one catalogue effect added (``name`` None or "none": the model itself)."""
    if name in (None, "none"):
        return model
    return model.with_overrides(effect_overrides(model, name, params or {}))


def parse_effect(text: str) -> tuple[str, dict[str, Any]]:
    """``name:key=value,key=value`` as on the command line, e.g. ``tooth_fault:tooth=17,depth=0.1``."""
    name, _, rest = text.partition(":")
    name = name.strip()
    if name not in INFO:
        raise ValueError(f"--effect {text!r}: unknown effect {name!r}; the catalogue has {', '.join(CATALOGUE)}")
    params: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"--effect {text!r}: expected key=value, got {item!r}")
        try:
            params[k.strip()] = float(v) if any(c in v for c in ".eE") else int(v)
        except ValueError:
            raise ValueError(f"--effect {text!r}: {k.strip()} = {v!r} is not a number") from None
    effect_overrides_check = INFO[name]
    missing = [k for k in effect_overrides_check.parameters if k not in params]
    if missing:
        raise ValueError(f"--effect {text!r}: missing parameter(s) {', '.join(missing)}")
    return name, params
