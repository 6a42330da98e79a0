"""gearcore: nonlinear torsional dynamics of a gear pair with backlash, Hunt–Crossley impact
damping, time-varying mesh stiffness and experimental static transmission error."""
from . import _core
from .model import Model, load_model, parse_override
from .simulate import CONTACT_BACK, CONTACT_DRIVE, CONTACT_NONE, Response, SolverError, simulate
from .spectrum import order_amplitudes, order_spectrum

__version__ = "0.1.0"
__all__ = [
    "Model", "load_model", "parse_override", "simulate", "Response", "SolverError",
    "CONTACT_NONE", "CONTACT_DRIVE", "CONTACT_BACK", "order_amplitudes", "order_spectrum",
]
