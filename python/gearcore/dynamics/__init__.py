"""Nonlinear dynamics of the gear pair beyond single simulations: periodic orbits by shooting with
Floquet multipliers, pseudo-arclength continuation of frequency-response curves with their
bifurcations, and Poincaré bifurcation diagrams over speed."""
from __future__ import annotations

from .continuation import BIFURCATIONS, continuation
from .periodic_orbit import PeriodicOrbit, ShootingError, floquet_multipliers, periodic_orbit

__all__ = ["BIFURCATIONS", "PeriodicOrbit", "ShootingError", "continuation", "floquet_multipliers", "periodic_orbit"]
