"""Nonlinear dynamics of the gear pair beyond single simulations: periodic orbits by shooting with
Floquet multipliers, pseudo-arclength continuation of frequency-response curves with their
bifurcations, Poincaré bifurcation diagrams over speed, and the two-parameter map of folds,
grazing and period doubling over speed and torque."""
from __future__ import annotations

from .continuation import BIFURCATIONS, continuation
from .fold_curves import FoldCurve, FoldPoint, FoldSettings, fold_curve, locate_fold
from .fold_map import fold_map
from .grazing import GrazingCurve, GrazingPoint, grazing_at_torque, grazing_curve, least_penetration
from .period_doubling import period_doubled_branch, period_one_branch
from .periodic_orbit import PeriodicOrbit, ShootingError, floquet_multipliers, periodic_orbit

__all__ = ["BIFURCATIONS", "FoldCurve", "FoldPoint", "FoldSettings", "GrazingCurve", "GrazingPoint", "PeriodicOrbit",
           "ShootingError", "continuation", "floquet_multipliers", "fold_curve", "fold_map", "grazing_at_torque",
           "grazing_curve", "least_penetration", "locate_fold", "period_doubled_branch", "period_one_branch",
           "periodic_orbit"]
