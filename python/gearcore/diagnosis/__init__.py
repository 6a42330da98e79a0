"""Diagnosis of measured data: compare with the nominal model, name the causes from the catalogue
of effects, fit them, score them on data the fit did not see (docs/data-format.md)."""
from .diagnose import diagnose, explain, public

__all__ = ["diagnose", "explain", "public"]
