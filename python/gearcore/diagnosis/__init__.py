"""Diagnosis of measured data: compare with the nominal model, name the causes from the catalogue
of effects, fit them, score them on data the fit did not see (docs/data-format.md).

The catalogue is a registry (:mod:`gearcore.diagnosis.registry`) of one spec per effect in
:mod:`gearcore.diagnosis.effects`; :func:`diagnose` returns a :class:`Diagnosis`."""
from __future__ import annotations

from typing import Any

__all__ = ["diagnose", "Diagnosis", "registry", "catalogue", "spec", "effect_overrides", "with_effect"]

_LAZY = {"diagnose": ".pipeline", "Diagnosis": ".result", "registry": ".registry", "catalogue": ".registry",
         "spec": ".registry", "effect_overrides": ".effects", "with_effect": ".effects"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
