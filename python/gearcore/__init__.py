"""gearcore: nonlinear torsional dynamics of a gear pair with backlash, Hunt–Crossley impact
damping, time-varying mesh stiffness and experimental static transmission error.

The public names below are imported on first use, so ``import gearcore`` stays fast.
Subpackages: ``signal`` (order spectra, order tracking), ``data`` (measurement sets, static TE),
``diagnosis``, ``synth`` (the synthetic rig), ``study`` (the paper's study), ``cli``.
"""
from __future__ import annotations

import importlib
import sys
import types
from typing import Any

from ._core import __version__  # from pyproject.toml, through CMake

# public name -> module that defines it
_EXPORTS = {
    "Model": "model", "load_model": "model", "parse_override": "model",
    "simulate": "simulate", "Response": "simulate", "SolverError": "simulate",
    "CONTACT_NONE": "simulate", "CONTACT_DRIVE": "simulate", "CONTACT_BACK": "simulate",
    "order_amplitudes": "signal", "order_spectrum": "signal",
    "MeasurementSet": "data.measurement", "read_measurement": "data.measurement",
    "write_measurement": "data.measurement",
    "sweep": "sweep", "SweepInterrupted": "sweep",
    "diagnose": "diagnosis", "Diagnosis": "diagnosis",
    "write_angle_set": "data.measurement",
}
# short names of subpackage modules: gearcore.encoders is gearcore.data.encoders
_MODULE_ALIASES = {"encoders": "data.encoders"}
_SUBPACKAGES = ("analysis", "signal", "data", "diagnosis", "synth", "study", "cli", "model", "simulate", "io_atomic")

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"{__name__}.{name}")
    elif name in _MODULE_ALIASES:
        value = importlib.import_module(f"{__name__}.{_MODULE_ALIASES[name]}")
    else:
        raise AttributeError(f"module 'gearcore' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_SUBPACKAGES) | set(_MODULE_ALIASES))


class _Package(types.ModuleType):
    """``gearcore.simulate`` and ``gearcore.sweep`` are the functions, though modules of the same
    names exist: importing such a submodule must not rebind the package attribute to the module
    (``from gearcore.sweep import to_netcdf`` still reaches the module through sys.modules)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _EXPORTS.get(name) == name:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
