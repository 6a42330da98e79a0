"""The catalogue of effects as one registry: each effect is an :class:`EffectSpec` in its own
module ``gearcore.diagnosis.effects.<name>``, found here by discovery, so that adding an effect is
adding one file. The catalogue, :func:`diagnose`, the synthetic rig, the report and the tests
iterate over :data:`REGISTRY` (docs/data-format.md, "The catalogue of effects").

A spec says: its parameters with their physical ranges and acceptance tolerances, how starting
values are read from the residual's signature (``starts``), which parameters are fitted
continuously, and which model keys it sets (``overrides``) — or, for a measurement-side effect,
the term it adds to the measured DTE (``measurement``).
"""
from __future__ import annotations

import importlib
import math
import pkgutil
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:
    from ..model import Model
    from .signature import Signature


@dataclass(frozen=True)
class Tolerance:
    """How close a fitted value must be to the truth to be accepted: ``exact`` (integers and
    choices), ``rel`` (|got/truth − 1| <= value), ``abs`` (|got − truth| <= value) or ``angle``
    (a phase, compared modulo 2π, in rad)."""

    kind: str
    value: float = 0.0

    def accepts(self, got: Any, truth: Any) -> bool:
        if got is None:
            return False
        if self.kind == "exact" or isinstance(got, str) or isinstance(truth, str):
            return got == truth  # a choice (a shaft, a location) is right or wrong
        g, t = float(got), float(truth)
        if self.kind == "rel":
            return abs(g / t - 1.0) <= self.value if t != 0 else abs(g) <= self.value
        if self.kind == "angle":
            return abs(math.remainder(g - t, 2 * math.pi)) <= self.value
        return abs(g - t) <= self.value

    def error(self, got: Any, truth: Any) -> float | None:
        """The error in the tolerance's own measure (None when not comparable)."""
        if got is None:
            return None
        if self.kind == "exact" or isinstance(got, str) or isinstance(truth, str):
            return 0.0 if got == truth else 1.0
        g, t = float(got), float(truth)
        if self.kind == "rel":
            return abs(g / t - 1.0) if t != 0 else abs(g)
        if self.kind == "angle":
            return abs(math.remainder(g - t, 2 * math.pi))
        return abs(g - t)


#: the search's one budget: every ranked list of hypotheses it draws from (the candidates a step
#: fits, a remaining line's frequencies given as starts, a shaft's starts read from amplified lines
#: and from the frequency grid) is cut at its best BREADTH. It bounds the work, not a verdict: a
#: hypothesis left out is never named, one tried is named only by the rule
BREADTH = 3

EXACT = Tolerance("exact")
FREQUENCY = Tolerance("rel", 0.01)       # frequencies and fractional orders: 1 %
CALIBRATION = Tolerance("rel", 0.05)     # scale, xi, n: 5 %
AMPLITUDE = Tolerance("rel", 0.10)       # amplitudes: 10 %
PHASE = Tolerance("angle", 0.2)          # phases: 0.2 rad


@dataclass(frozen=True)
class Parameter:
    """One parameter of an effect.

    ``low``/``high`` are the physical range searched (not a generator's); ``kind`` is ``float``,
    ``int`` or ``choice``; ``fitted`` parameters are refined by least squares, the others are
    discrete and chosen from the residual's signature; ``step`` is the finite-difference step in the
    parameter's unit (relative to its value when ``relative_step``).
    """

    name: str
    unit: str
    low: float
    high: float
    description: str
    kind: str = "float"
    choices: tuple[str, ...] = ()
    tolerance: Tolerance = AMPLITUDE
    fitted: bool = True
    optional: bool = False
    step: float = 1e-3
    relative_step: bool = True

    def check(self, effect: str, value: Any) -> Any:
        """The value converted to its kind, or ValueError naming effect, parameter and range."""
        where = f"effect {effect}: {self.name}"
        if self.kind == "choice":
            if value not in self.choices:
                raise ValueError(f"{where} = {value!r}: expected one of {', '.join(self.choices)}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"{where} = {value!r} is not a number")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{where} = {value!r}: expected a finite number")
        if self.kind == "int":
            if v != int(v):
                raise ValueError(f"{where} must be an integer, got {value!r}")
            return int(v)
        return v


@dataclass(frozen=True)
class FitSpace:
    """Coordinates an effect is fitted in when its own parameters trade off along a curved valley
    (a shaft mode's open frequency and inertia ratio): ``parameters`` replace those named in
    ``replaces``; ``to_fit(model, params)`` gives their values, ``from_fit(model, params)`` (params
    holding the coordinates) the spec's parameters again, coordinates removed."""

    parameters: tuple["Parameter", ...]
    replaces: tuple[str, ...]
    to_fit: Callable[["Model", Mapping[str, Any]], dict[str, float]]
    from_fit: Callable[["Model", Mapping[str, Any]], dict[str, Any]]


@dataclass(frozen=True)
class EffectSpec:
    """One effect of the catalogue (see the module docstring)."""

    name: str
    description: str
    parameters: tuple[Parameter, ...]
    #: model keys it sets (empty for a measurement-side effect)
    model_keys: tuple[str, ...]
    #: (nominal model, params) -> dotted-key overrides; None for a measurement-side effect
    overrides: Callable[["Model", Mapping[str, Any]], dict[str, Any]] | None
    #: (signature of the residual) -> starting parameter sets, best first
    starts: Callable[["Signature"], list[dict[str, Any]]]
    #: (nominal model, pinion angle rad, params) -> DTE term added to the measurement, rad
    measurement: Callable[["Model", np.ndarray, Mapping[str, Any]], np.ndarray] | None = None
    #: the two parameters of a harmonic term, fitted in quadrature (A cos φ, A sin φ)
    harmonic: tuple[str, str] | None = None
    #: the parameter whose presence makes the effect's phase a nuisance of each record (an excitation
    #: fixed in Hz is not locked to the rotation: its phase against the marker differs from record to
    #: record); its response is then profiled per record, linearly in (A cos phi_r, A sin phi_r), from
    #: two simulations a quarter period apart, and its ``harmonic`` pair is not fitted
    phase_per_record: str | None = None
    #: catalogue order (the default order of the search)
    rank: int = 100
    #: how many of its starts are screened (each costs one simulation per screened record; None:
    #: every start the effect proposes)
    max_starts: int | None = 4
    #: effects that can look the same, and the measurement that separates them
    lookalikes: Mapping[str, str] = field(default_factory=dict)
    #: (signature) -> None, or why the effect cannot be seen in these data (not identifiable)
    identifiable: Callable[["Signature"], str | None] | None = None
    #: (nominal model, params) -> the same effect in its canonical parameters (e.g. a fault window's
    #: offset folded into the tooth index)
    canonical: Callable[["Model", Mapping[str, Any]], dict[str, Any]] | None = None
    #: the parameter the response is nearly proportional to (a depth, an amplitude): screening
    #: scales a start's value of it by the factor that fits best
    linear_scale: str | None = None
    #: (parameters, fraction of the mesh frequency): after the full fit those parameters are fitted
    #: again on the lines below that fraction of each record's mesh frequency, where the effect's
    #: form does not show (a fault window's shape), so that what it changes there (the loss area) is
    #: read right whatever the truth's form; the fraction may be a function of the fitted parameters
    low_band: tuple[tuple[str, ...], float | Callable[[Mapping[str, Any]], float]] | None = None
    #: other coordinates to fit in (see FitSpace); the spec's parameters are what is reported
    fit_space: FitSpace | None = None
    #: Levenberg–Marquardt iterations of its fit from a screened start (a fit stops early once no
    #: step gains beyond the uncertainty, so more only cost where the start is far off)
    fit_iterations: int = 8
    #: parameters of a form's detail (a fault window's shape): each start is fitted with them free,
    #: and again from the fit with them held at the start's values (the plain form's optimum), the
    #: fit of the least training chi2 kept. Freed at once, a fit may not reach the plain form's
    #: optimum within its iterations; from that optimum it may not leave its basin
    later: tuple[str, ...] = ()
    #: how many of its best screened starts are fitted (the fit of the least training chi2 is kept):
    #: where the screening's best start and the truth lie in different basins of a nonlinear fit
    fit_starts: int = 1
    #: parameters a fit must determine (rule.determined_sigmas() of their 1-sigma from zero) for the
    #: cause to be named: a fit that cannot bound them explains something else (a stand-in)
    determined: tuple[str, ...] = ()
    #: (nominal model, fitted params, band limit Hz, loads N m) -> {parameter: why} of the fitted
    #: parameters the data cannot determine (said as not identifiable; the values stay)
    undetermined: Callable[["Model", Mapping[str, Any], float, Sequence[float]], dict[str, str]] | None = None
    #: (fit.Problem, the causes before it, the fitted cause) -> whether the data show it where only
    #: this effect can act; a fit that does not is a stand-in and is not named (None: always)
    shows: Callable[[Any, Sequence[Any], Any], bool] | None = None
    #: (fit.Problem, start params) -> whether a start's fit is one ``shows`` may refuse; where such a
    #: start takes one of the ``fit_starts`` slots, the best screened start that is not one is fitted
    #: as well, and a refused fit gives way to the next best fit (None: no such starts)
    gated_start: Callable[[Any, Mapping[str, Any]], bool] | None = None

    @property
    def side(self) -> str:
        """"model" (changes the dynamics) or "measurement" (the sensor chain only)."""
        return "measurement" if self.overrides is None else "model"

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def required(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters if not p.optional)

    def normalise(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """Checked parameters (docs/data-format.md §7 names; ``*_rad``/``*_hz`` TOML-style names accepted)."""
        names = {p.name for p in self.parameters}
        p = dict(params)
        for k in list(p):
            for short in names:
                if k in (f"{short}_rad", f"{short}_hz", f"{short}_mesh_periods") and short not in p:
                    p[short] = p.pop(k)
        check_parameter_names(f"effect {self.name}", p, [q.name for q in self.parameters], self.required)
        return {k: self.parameter(k).check(self.name, v) for k, v in p.items()}

    def model_overrides(self, model: "Model", params: Mapping[str, Any]) -> dict[str, Any]:
        """Dotted-key overrides that add this effect to ``model`` (empty for measurement-side)."""
        return {} if self.overrides is None else self.overrides(model, self.normalise(params))

    def fitted_names(self, params: Mapping[str, Any]) -> list[str]:
        """The continuous parameters fitted for a start ``params`` (those present and fitted)."""
        return [p.name for p in self.parameters if p.fitted and p.kind == "float" and p.name in params]


@lru_cache(maxsize=1)
def _discover() -> dict[str, EffectSpec]:
    from . import effects as pkg

    found: dict[str, EffectSpec] = {}
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_"):
            continue
        spec = getattr(importlib.import_module(f"{pkg.__name__}.{info.name}"), "SPEC", None)
        if not isinstance(spec, EffectSpec):
            raise ImportError(f"gearcore.diagnosis.effects.{info.name}: expected a module-level SPEC = EffectSpec(...)")
        if spec.name != info.name:
            raise ImportError(f"gearcore.diagnosis.effects.{info.name}: SPEC.name is {spec.name!r}, expected the file's name")
        found[spec.name] = spec
    return dict(sorted(found.items(), key=lambda kv: (kv[1].rank, kv[0])))


def registry() -> dict[str, EffectSpec]:
    """{name: spec} of every effect of the catalogue, in catalogue order."""
    return _discover()


def catalogue() -> tuple[str, ...]:
    """The catalogue's effect names, in order."""
    return tuple(_discover())


def spec(name: str) -> EffectSpec:
    """The spec of a catalogue effect, or ValueError naming the catalogue."""
    reg = _discover()
    if name not in reg:
        raise ValueError(f"unknown effect {name!r}; the catalogue has {', '.join(reg)}")
    return reg[name]


def harmonic(amplitude: float, phase: float, angle: np.ndarray) -> np.ndarray:
    """A sin(angle + phase): the phase convention of the model's static TE and runout."""
    return amplitude * np.sin(angle + phase)


def check_parameter_names(what: str, given: Mapping[str, Any], allowed: Sequence[str],
                          required: Sequence[str]) -> None:
    """ValueError naming ``what``'s unknown or missing parameters."""
    unknown = set(given) - set(allowed)
    if unknown:
        raise ValueError(f"{what}: unknown parameter(s) {', '.join(sorted(unknown))}; expected {', '.join(allowed)}")
    missing = [k for k in required if k not in given]
    if missing:
        raise ValueError(f"{what}: missing parameter(s) {', '.join(missing)}")


def choose_names(names: Sequence[str] | str | None) -> list[str]:
    """A list of catalogue names (a comma-separated string is split), checked."""
    if names is None:
        return list(catalogue())
    if isinstance(names, str):
        names = [s.strip() for s in names.split(",") if s.strip()]
    if not names:
        raise ValueError(f"effects: expected at least one catalogue name ({', '.join(catalogue())})")
    out = []
    for n in names:
        spec(n)
        out.append(n)
    return out
