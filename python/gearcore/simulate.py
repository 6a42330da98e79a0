"""One operating point: :func:`simulate` and its :class:`Response`."""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .model import Model
from .signal.orders import order_amplitudes as _order_amplitudes
from .signal.orders import order_spectrum as _order_spectrum

#: codes of ``Response.contact`` and ``Response.events.flank`` (the C++ enum Flank)
CONTACT_NONE, CONTACT_DRIVE, CONTACT_BACK = _core.CONTACT_NONE, _core.CONTACT_DRIVE, _core.CONTACT_BACK
SolverError = _core.SolverError

#: Solver settings accepted by :func:`simulate` beyond its named arguments (docs/model.md §14);
#: names, types, defaults and meanings: ``gearcore._core.simulation_option_fields()``.
SOLVER_OPTIONS = tuple(n for n in _core.simulation_option_names()
                       if n not in ("revolutions", "samples_per_mesh", "rtol", "atol"))


@dataclass(frozen=True, eq=False)
class Response:
    """The steady-state response at one operating point: ``rpm`` (rev/min) and ``torque`` (N m)
    as asked for, and every field of the core's result (``t``, ``x``, ``dte``, ``dmf``,
    ``contact``, ``events``, ``df``, ..., ``final_state``, ``stats``: see
    ``gearcore._core.SimulationResult`` for names, units and meanings) read through ``result``.

    Arrays are sampled over ``revolutions`` whole pinion revolutions, ``samples_per_mesh`` per
    mesh period, t = 0 at a once-per-revolution marker; they view the core's memory (no copies).
    """

    rpm: float
    torque: float
    result: _core.SimulationResult = field(repr=False)

    def __getattr__(self, name: str) -> Any:
        # only reached for names that are not Response's own: the core's result fields
        result = self.__dict__.get("result")
        if result is None or name.startswith("__"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return getattr(result, name)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *_core.simulation_result_names()})

    @property
    def final_state_jacobian(self) -> np.ndarray | None:
        """d final_state / d initial_state (n x n, dimensionless) where simulated with
        ``state_jacobian=True``, else None."""
        flat = np.asarray(self.result.final_state_jacobian)
        n = np.asarray(self.result.final_state).size
        return flat.reshape(n, n) if flat.size else None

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
        """(shaft orders, DTE amplitudes in rad) on the FFT grid, up to ``max_order`` (pinion orders;
        default: the Nyquist order)."""
        return _order_spectrum(self.dte, self.revolutions, max_order)


def make_options(revolutions: int = 1, samples_per_mesh: int = 32, rtol: float = 1e-8, atol: float = 1e-10,
                 **solver: Any) -> _core.SimulationOptions:
    """Validated solver options for the core; an unknown name or a wrong type raises ValueError
    naming the option.

    ``revolutions``: the number of pinion revolutions recorded; ``samples_per_mesh``: the number of
    output samples per mesh period; ``rtol`` and ``atol`` (dimensionless): CVODE's relative and
    absolute tolerances on the dimensionless state. ``solver``: the options of ``SOLVER_OPTIONS``."""
    return _core.SimulationOptions(revolutions=revolutions, samples_per_mesh=samples_per_mesh, rtol=rtol, atol=atol,
                                   **solver)


def simulate(model: Model, rpm: float, torque: float, revolutions: int = 1, samples_per_mesh: int = 32,
             rtol: float = 1e-8, atol: float = 1e-10, **solver: Any) -> Response:
    """Simulate ``model`` at pinion speed ``rpm`` (rev/min) and pinion torque ``torque`` (N m, > 0).

    Integrates through the transient, then records ``revolutions`` pinion revolutions at
    ``samples_per_mesh`` samples per mesh period. ``rtol`` and ``atol`` (dimensionless) are CVODE's
    relative and absolute tolerances on the dimensionless state. Further solver settings: see ``SOLVER_OPTIONS``. The GIL is released while
    the core integrates. Raises ValueError for bad input (a speed or torque that is not a number or
    out of range, zero load included) and ``SolverError`` if CVODE fails.
    """
    if not isinstance(model, Model):
        raise ValueError(f"model: expected a gearcore.Model (from load_model), got {type(model).__name__}")
    opts = make_options(revolutions, samples_per_mesh, rtol, atol, **solver)
    if isinstance(torque, numbers.Real) and not isinstance(torque, bool) and torque == 0:
        # the core integrates zero load (free flight), but this API's headline, DF, is undefined there
        raise ValueError("torque: expected a pinion torque > 0 N*m; the dynamic factor DMF/SMF is undefined at "
                         "zero load")
    result = _core.simulate(model.config, rpm, torque, opts)  # checks the types and ranges of rpm and torque
    return Response(rpm=float(rpm), torque=float(torque), result=result)
