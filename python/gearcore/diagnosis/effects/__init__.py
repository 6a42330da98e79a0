"""The effects of the catalogue, one module each (``SPEC = EffectSpec(...)``; see
:mod:`gearcore.diagnosis.registry`), and the translation of an effect into model keys."""
from __future__ import annotations

from typing import Any, Mapping

from ...model import Model
from ..registry import catalogue, registry, spec

__all__ = ["CATALOGUE", "effect_overrides", "with_effect", "parse_effect", "catalogue", "registry", "spec"]


def __getattr__(name: str) -> Any:
    if name == "CATALOGUE":  # computed on first use: the registry imports this package
        return catalogue()
    raise AttributeError(name)


def effect_overrides(model: Model, name: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted-key overrides that add effect ``name`` with ``params`` (docs/data-format.md names;
    TOML-style names such as ``amplitude_rad`` accepted) to the nominal ``model``. A
    measurement-side effect (``encoder_eccentricity``) sets no model key: {}."""
    return spec(name).model_overrides(model, params)


def with_effect(model: Model, name: str | None, params: Mapping[str, Any] | None = None) -> Model:
    """The model with one catalogue effect added (``name`` None or "none": the model itself)."""
    if name in (None, "none"):
        return model
    return model.with_overrides(effect_overrides(model, name, params or {}))


def parse_effect(text: str) -> tuple[str, dict[str, Any]]:
    """``name:key=value,key=value`` as on the command line, e.g. ``tooth_fault:tooth=17,depth=0.1``."""
    name, _, rest = text.partition(":")
    name = name.strip()
    s = spec(name)
    params: dict[str, Any] = {}
    for item in filter(None, (x.strip() for x in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"--effect {text!r}: expected key=value, got {item!r}")
        k, v = k.strip(), v.strip()
        try:
            params[k] = float(v) if any(c in v for c in ".eEn") and v not in ("pinion", "gear") else int(v)
        except ValueError:
            params[k] = v  # a choice such as shaft=gear; checked by the spec
    try:
        return name, s.normalise(params)
    except ValueError as e:
        raise ValueError(f"--effect {text!r}: {e}") from None
