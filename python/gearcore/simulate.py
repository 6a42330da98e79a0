"""One operating point: :func:`simulate` and its :class:`Response`."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .model import Model
from .signal.orders import order_amplitudes as _order_amplitudes
from .signal.orders import order_spectrum as _order_spectrum

CONTACT_NONE, CONTACT_DRIVE, CONTACT_BACK = 0, 1, 2
SolverError = _core.SolverError

#: Solver settings accepted by :func:`simulate` beyond its named arguments (see README, "Solver").
SOLVER_OPTIONS = (
    "method", "nonlinear", "velocity_atol_factor", "sample_interval_s", "kink_roots", "restart_at_events", "max_step_mesh_periods",
    "transient_time_constants", "min_transient_mesh_periods", "max_transient_revolutions",
    "max_extra_revolutions", "periodicity_tolerance", "max_steps", "max_events_per_mesh_period",
    "initial_state",
)


@dataclass(frozen=True)
class Events:
    """Contact events in the record: time (s), flank (1 drive, 2 back), entry (True) or exit,
    penetration rate (m/s) at the event."""

    time_s: np.ndarray
    flank: np.ndarray
    entry: np.ndarray
    rate_m_per_s: np.ndarray

    def __len__(self) -> int:
        return int(self.time_s.size)


@dataclass(frozen=True)
class Response:
    """The steady-state response at one operating point.

    Arrays are sampled over ``revolutions`` whole pinion revolutions, ``samples_per_mesh`` per
    mesh period, t = 0 at a once-per-revolution marker.
    """

    rpm: float
    torque: float
    t: np.ndarray            #: time, s
    x: np.ndarray            #: S/B, dimensionless
    dx_dtau: np.ndarray      #: dx/dtau, dimensionless
    dte: np.ndarray          #: dynamic transmission error on the pinion, rad
    dte_m: np.ndarray        #: dynamic transmission error along the line of action, m
    dmf: np.ndarray          #: dynamic mesh force (contact force; negative on the back flank), N
    contact: np.ndarray      #: 0 no contact, 1 drive flank, 2 back flank
    events: Events
    df: float                #: dynamic factor max|DMF|/SMF of the continuous force (eq 37)
    max_dmf: float           #: N
    max_dmf_time_s: float
    smf: float               #: static mesh force T1/Rb1, N
    separations: int         #: drive-flank separations in the record
    back_impacts: int        #: back-flank impacts in the record
    revolutions: int
    samples_per_mesh: int
    mesh_frequency_hz: float
    shaft_frequency_hz: float
    natural_frequency_hz: float
    transient_s: float
    periodic: bool
    periodicity_residual: float
    extra_revolutions: int
    final_state: np.ndarray
    stats: dict[str, int] = field(repr=False)

    @property
    def contact_class(self) -> str:
        """"no_loss" (contact never lost), "drive_separation" or "double_sided" (back-flank impacts)."""
        if self.back_impacts > 0:
            return "double_sided"
        if self.separations > 0 or np.any(self.contact == CONTACT_NONE):
            return "drive_separation"
        return "no_loss"

    @property
    def dte_ppv(self) -> float:
        """Peak-to-peak DTE, rad (DTEppv)."""
        return float(np.ptp(self.dte))

    @property
    def dte_rms(self) -> float:
        """RMS of the DTE about its mean, rad (DTErms)."""
        return float(np.std(self.dte))

    def order_amplitudes(self, orders: Any) -> np.ndarray:
        """Single-sided DTE amplitudes (rad) at shaft orders (mesh order r is shaft order r*z1)."""
        return _order_amplitudes(self.dte, self.revolutions, orders)

    def order_spectrum(self, max_order: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(shaft orders, DTE amplitudes in rad) on the FFT grid."""
        return _order_spectrum(self.dte, self.revolutions, max_order)


def make_options(revolutions: int = 1, samples_per_mesh: int = 32, rtol: float = 1e-8, atol: float = 1e-10,
                 **solver: Any) -> _core.SimulationOptions:
    """Solver options for the core; unknown names raise ValueError."""
    opts = _core.SimulationOptions()
    for name in solver:
        if name not in SOLVER_OPTIONS:
            raise ValueError(f"unknown solver option {name!r}; known: {', '.join(SOLVER_OPTIONS)}")
    values = dict(revolutions=revolutions, samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol, **solver)
    for name, value in values.items():
        if isinstance(value, bool) and name not in ("kink_roots", "restart_at_events"):
            raise ValueError(f"{name}: expected a number, got {value!r}")
        try:
            setattr(opts, name, list(value) if name == "initial_state" else value)
        except (TypeError, ValueError, OverflowError) as e:
            raise ValueError(f"{name}: unusable value {value!r} ({type(value).__name__}): "
                             f"{str(e).splitlines()[0][:120]}") from None
    opts.validate()
    return opts


def response_from_dict(rpm: float, torque: float, d: dict[str, Any]) -> Response:
    events = Events(d.pop("event_time_s"), d.pop("event_flank"), d.pop("event_entry").astype(bool),
                    d.pop("event_rate_m_per_s"))
    return Response(rpm=float(rpm), torque=float(torque), events=events, **d)


def simulate(model: Model, rpm: float, torque: float, revolutions: int = 1, samples_per_mesh: int = 32,
             rtol: float = 1e-8, atol: float = 1e-10, **solver: Any) -> Response:
    """Simulate ``model`` at pinion speed ``rpm`` (rev/min) and pinion torque ``torque`` (N m).

    Integrates through the transient, then records ``revolutions`` pinion revolutions at
    ``samples_per_mesh`` samples per mesh period. ``rtol``/``atol`` are CVODE's tolerances on the
    dimensionless state. Further solver settings: see ``SOLVER_OPTIONS``. The GIL is released while
    the core integrates. Raises ValueError for bad input and ``SolverError`` if CVODE fails.
    """
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
    opts = make_options(revolutions, samples_per_mesh, rtol, atol, **solver)
    rpm_f, torque_f = _as_float("rpm", rpm), _as_float("torque", torque)
    return response_from_dict(rpm_f, torque_f, _core.simulate(model.config, rpm_f, torque_f, opts))


def _as_float(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
