"""gearcore: nonlinear torsional dynamics of a gear pair with backlash, Hunt–Crossley impact
damping, time-varying mesh stiffness and experimental static transmission error.

``gearcore.sweep`` and ``gearcore.diagnose`` are the functions of the modules of the same names
(``from gearcore.sweep import to_netcdf`` still reaches the module).
"""
from . import _core, analysis, effects, measurement, te
from .model import Model, load_model, parse_override
from .simulate import CONTACT_BACK, CONTACT_DRIVE, CONTACT_NONE, Response, SolverError, simulate
from .spectrum import order_amplitudes, order_spectrum
from .measurement import MeasurementSet, read_measurement, write_measurement
from .sweep import SweepInterrupted, sweep
from .diagnose import diagnose

__version__ = "0.1.0"
__all__ = [
    "Model", "load_model", "parse_override", "simulate", "Response", "SolverError",
    "CONTACT_NONE", "CONTACT_DRIVE", "CONTACT_BACK", "order_amplitudes", "order_spectrum",
    "MeasurementSet", "read_measurement", "write_measurement", "sweep", "SweepInterrupted", "diagnose",
    "analysis", "effects", "measurement", "te",
]
