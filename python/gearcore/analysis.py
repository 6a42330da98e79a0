"""Post-processing of the seed's study: speed ratio and regions (eq 35), the ISO dynamic factor
(eqs 29-32), harmonic ratios between loads (Figs 10, 15). The ISO formulas are evaluated in C++."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .model import Model

REGIONS = ("sub_critical", "resonance", "transitional", "super_critical")
REGION_EDGES = (0.85, 1.15, 1.5)


def speed_ratio(model: Model, rpm: ArrayLike) -> np.ndarray:
    """Speed ratio N = fm / fn (dimensionless) at pinion speeds ``rpm`` (rev/min), with fm = z1 rpm / 60
    and fn = sqrt(k0/me) / 2 pi (eq 35)."""
    z1 = model["gear.teeth"][0]
    return z1 * np.asarray(rpm, dtype=float) / 60.0 / model.geometry["natural_frequency_hz"]


def speed_region(N: ArrayLike) -> np.ndarray:
    """Region index per speed ratio ``N`` (dimensionless): 0 sub-critical N <= 0.85, 1 resonance
    <= 1.15, 2 transitional <= 1.5, 3 super-critical."""
    return np.searchsorted(np.asarray(REGION_EDGES), np.asarray(N, dtype=float), side="left")


def region_bounds_rpm(model: Model) -> tuple[float, float, float]:
    """Pinion speeds (rpm) at N = 0.85, 1.15, 1.5."""
    z1 = model["gear.teeth"][0]
    fn = model.geometry["natural_frequency_hz"]
    return tuple(float(N * fn * 60.0 / z1) for N in REGION_EDGES)  # type: ignore[return-value]


@dataclass(frozen=True)
class AccuracyClass:
    C: float          #: the accuracy class of eq 31 (dimensionless)
    grade: int        #: round(C), the ISO grade (dimensionless)
    valid: bool       #: eq 32 limits and 6 <= C <= 12


def accuracy_class(teeth: int, module_mm: float, single_pitch_deviation_um: float) -> AccuracyClass:
    """ISO accuracy class from teeth, module (mm) and single pitch deviation f_pt (um), eq 31."""
    C = _core.iso_accuracy_class(int(teeth), float(module_mm), float(single_pitch_deviation_um))
    return AccuracyClass(C, int(round(C)), bool(_core.iso_class_formula_valid(int(teeth), float(module_mm))
                                                and 6.0 <= C <= 12.0))


def iso_kv(pitch_line_velocity_m_per_s: ArrayLike, accuracy_class_C: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(Kv, valid mask, v_max in m/s) of eqs 29-30 at pitch-line velocities in m/s, for the accuracy
    class ``accuracy_class_C`` (dimensionless, eq 31)."""
    v = np.atleast_1d(np.asarray(pitch_line_velocity_m_per_s, dtype=float))
    out = [_core.iso_dynamic_factor(float(x), float(accuracy_class_C)) for x in v]
    kv = np.array([o[0] for o in out])
    valid = np.array([o[2] for o in out], dtype=bool)
    vmax = out[0][1] if out else float("nan")
    return kv, valid, vmax


def pitch_line_velocity(model: Model, rpm: ArrayLike) -> np.ndarray:
    """Pitch-line velocity of the pinion (m/s) at pinion speeds ``rpm`` (rev/min)."""
    r = model.geometry["pitch_radius_m"][0]
    return 2.0 * np.pi * np.asarray(rpm, dtype=float) / 60.0 * r


def harmonic_ratio(amplitude_high_load: ArrayLike, amplitude_low_load: ArrayLike) -> np.ndarray:
    """Ratio of order amplitudes between two loads (Figs 10, 15): high / low, dimensionless.

    ``amplitude_high_load`` and ``amplitude_low_load``: the order amplitudes at the two loads, in
    one unit (rad for a DTE)."""
    a, b = np.asarray(amplitude_high_load, float), np.asarray(amplitude_low_load, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, a / b, np.nan)


def linear_modes_hz(model: Model, torque: float, rpm: float = 1000.0) -> list[float]:
    """Natural frequencies (Hz) of the model linearised about static equilibrium at ``torque`` (N m):
    the mesh mode, or with shaft compliance the two modes of the coupled motor-pinion-gear system
    (the true modes, not the shaft's frequency_hz with the mesh open). ``rpm`` (rev/min) is the
    operating point's speed, which the linearisation does not depend on unless the model's excitation
    does."""
    return list(_core.linear_modes_hz(model.config, float(rpm), float(torque)))
