"""The truth side of the synthetic rig: the causes hidden in a synthetic set, and the true model.

A cause is either an effect of the diagnosis catalogue (docs/data-format.md §7 names and parameters) or a cause
the catalogue does not hold (``OUTSIDE``: a plain half-backlash change, a gear tooth's pitch
error, wrong mesh-order static TE, smoothed stiffness transitions, another impact law). Either may
carry ``keys``: model keys that change the cause's *form* away from what the diagnosis fits — a
fault window of another shape, width or position, the ripple at the motor rather than the pinion,
the side of a runout. Testing the diagnosis on such truths is what keeps it from the inverse crime
(fitting data made by the very model, in the very form, that fits them).

A catalogue cause becomes model input through ``synth.catalogue``, the truth side's own reading of
the documented model keys: nothing here comes from the diagnosis, so a mistake in how the
diagnosis writes an effect cannot be repeated in the truth it is tested on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..model import Model
from .catalogue import CATALOGUE_NAMES, angle_error, check_names, model_keys, parse


@dataclass(frozen=True)
class OutsideCause:
    """A cause the diagnosis catalogue does not hold, as the model keys that make it."""

    name: str
    parameters: tuple[str, ...]
    description: str
    overrides: Callable[[Model, Mapping[str, Any]], dict[str, Any]]
    #: catalogue effects a diagnosis may name for this cause without being wrong (what it resembles)
    may_appear_as: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()

    def check(self, params: Mapping[str, Any]) -> None:
        """ValueError naming unknown or missing parameters."""
        check_names(f"cause {self.name}", params, self.parameters + self.optional, self.parameters)


def _half_backlash(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # The gap alone, k0 kept: the contact force k0 B (S/B)^n changes by scale^(1-n) too, which the
    # catalogue's `backlash` (k0 B^(1-n) kept) does not do.
    return {"mesh.half_backlash_m": float(model["mesh.half_backlash_m"]) * float(p["scale"])}


def pitch_error_series(teeth: int, tooth: int, amplitude_rad: float, width_teeth: float,
                       orders: int = 64) -> tuple[list[float], list[float]]:
    """A sin² bump of ``amplitude_rad`` and ``width_teeth`` tooth pitches starting where gear tooth
    ``tooth`` enters the mesh, as static TE h_k sin(k theta2 + phi_k) at gear orders 1..``orders``
    (its mean dropped: the DTE's level is arbitrary). Returns (h_k, phi_k)."""
    n = 8192
    u = np.arange(n) / n * teeth - tooth  # tooth pitches after the tooth's entry
    u = np.mod(u, teeth)
    bump = np.where(u < width_teeth, amplitude_rad * np.sin(np.pi * u / width_teeth) ** 2, 0.0)
    c = np.fft.rfft(bump) / n
    a_k, b_k = 2 * c.real[1:orders + 1], -2 * c.imag[1:orders + 1]  # a cos(k th) + b sin(k th)
    return list(np.hypot(a_k, b_k)), list(np.arctan2(a_k, b_k))


def _pitch_error(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    z2 = int(model["gear.teeth"][1])
    tooth = int(p["tooth"])
    if not 0 <= tooth < z2:
        raise ValueError(f"pitch_error: tooth expected 0..{z2 - 1} (gear teeth), got {tooth}")
    h, phi = pitch_error_series(z2, tooth, float(p["amplitude"]), float(p.get("width", 1.5)))
    old_h = list(model.entries.get("te.gear_orders_rad", []))
    old_phi = list(model.entries.get("te.gear_phases_rad", []))
    if old_h:  # add to what the model has, as vectors
        old_phi += [0.0] * (len(old_h) - len(old_phi))
        z = np.zeros(len(h), complex)
        z[:len(old_h)] = np.array(old_h) * np.exp(1j * np.array(old_phi))
        z += np.array(h) * np.exp(1j * np.array(phi))
        h, phi = list(np.abs(z)), list(np.angle(z))
    return {"te.gear_orders_rad": [float(v) for v in h], "te.gear_phases_rad": [float(v) for v in phi]}


def _mesh_te(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    # the measured static TE's first mesh harmonic is wrong by a factor and a phase
    h = list(model["te.mesh_orders_rad"])
    ph = list(model["te.mesh_phases_rad"])
    h[0] *= float(p["scale"])
    ph[0] += float(p.get("phase", 0.0))
    return {"te.mesh_orders_rad": h, "te.mesh_phases_rad": ph}


def _smoothed_wave(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    return {"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": float(p["transition"])}


_LAWS = ("kelvin_voigt", "lankarani_nikravesh", "flores", "gonthier")


def _contact_law(model: Model, p: Mapping[str, Any]) -> dict[str, Any]:
    law = p["law"]
    if law not in _LAWS:
        raise ValueError(f"contact_law: law expected one of {', '.join(_LAWS)}, got {law!r}")
    return {"contact.law": law}


OUTSIDE: dict[str, OutsideCause] = {c.name: c for c in (
    OutsideCause("half_backlash", ("scale",), "the half backlash alone times scale (k0 kept)", _half_backlash,
                 ("backlash", "mesh_stiffness", "damping")),
    OutsideCause("pitch_error", ("tooth", "amplitude"),
                 "a sin² static-TE bump (rad) over `width` tooth pitches (default 1.5) while one gear tooth "
                 "meshes: its pitch error", _pitch_error, ("runout", "tooth_fault", "encoder_eccentricity"),
                 optional=("width",)),
    OutsideCause("mesh_te", ("scale",), "the first mesh-order static TE times scale, `phase` (rad) added",
                 _mesh_te, ("mesh_stiffness", "tooth_fault", "damping", "contact_exponent"), optional=("phase",)),
    OutsideCause("smoothed_wave", ("transition",),
                 "stiffness steps smoothed into ramps of `transition` mesh periods", _smoothed_wave,
                 ("mesh_stiffness", "damping", "contact_exponent")),
    OutsideCause("contact_law", ("law",), "another impact damping law than Hunt-Crossley", _contact_law,
                 ("damping", "backlash")),
)}


@dataclass(frozen=True)
class Cause:
    """One hidden cause: ``effect`` (a catalogue name or a name of ``OUTSIDE``), its parameters
    (docs/data-format.md §7 names), and ``keys``: model keys that change the cause's form in the truth only."""

    effect: str
    params: Mapping[str, Any] = field(default_factory=dict)
    keys: Mapping[str, Any] = field(default_factory=dict)
    #: (true model, rpm, torque N m) -> model keys of this cause at one operating point: a form the
    #: fitted model, one set of parameters for every point, cannot have (see hysteretic_shaft_damping)
    point_keys: Callable[[Model, float, float], Mapping[str, Any]] | None = None

    @property
    def in_catalogue(self) -> bool:
        return self.effect in CATALOGUE_NAMES

    def overrides(self, model: Model) -> dict[str, Any]:
        """The model keys that put this cause into ``model``."""
        if self.effect in OUTSIDE:
            outside = OUTSIDE[self.effect]
            outside.check(self.params)
            out = outside.overrides(model, self.params)
        elif self.effect in CATALOGUE_NAMES:
            out = model_keys(model, self.effect, self.params)
        else:
            raise ValueError(f"cause {self.effect!r}: neither in the catalogue ({', '.join(CATALOGUE_NAMES)}) nor "
                             f"a known outside cause ({', '.join(OUTSIDE)})")
        out.update(self.keys)
        return out

    def measurement(self, model: Model) -> Callable[[np.ndarray], np.ndarray] | None:
        """For a measurement-side catalogue effect (an encoder error): pinion angle (rad) -> its DTE
        term (rad). None for a cause that acts through the dynamics."""
        if self.effect not in CATALOGUE_NAMES:
            return None
        return angle_error(model, self.effect, self.params)

    def describe(self) -> str:
        items = list(self.params.items()) + [(k.rsplit(".", 1)[-1], v) for k, v in self.keys.items()]

        def text(v: Any) -> str:
            if isinstance(v, float):
                return f"{v:.4g}"
            if isinstance(v, (list, tuple)):   # a table of orders: its nonzero entries, order: value
                return "{" + ", ".join(f"{i + 1}: {x:.3g}" for i, x in enumerate(v) if x) + "}"
            return str(v)
        p = ", ".join(f"{k}={text(v)}" for k, v in items)
        return f"{self.effect}({p})"


def truth_model(model: Model, causes: Sequence[Cause], keys: Mapping[str, Any] | None = None) -> Model:
    """``model`` with every cause in it, and ``keys`` (truth-only model keys) on top. Two causes
    that set the same key are an error: the second would silently replace the first."""
    merged: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for c in causes:
        for k, v in c.overrides(model).items():
            if k in merged:
                raise ValueError(f"causes {owner[k]} and {c.effect} both set model key {k}")
            merged[k], owner[k] = v, c.effect
    merged.update(keys or {})
    return model.with_overrides(merged) if merged else model


def truth_at(truth: Model, causes: Sequence[Cause], rpm: float, torque: float,
             laws: Sequence[OperatingPointLaw] = ()) -> Model:
    """The true model at one operating point: ``truth`` with the causes' per-point keys, and those of
    ``laws`` (numbers of the truth that follow the operating point, whatever cause set them).
    ``rpm``: the pinion speed, rev/min; ``torque``: the pinion torque, N m."""
    keys: dict[str, Any] = {}
    for c in causes:
        if c.point_keys is not None:
            keys.update(c.point_keys(truth, rpm, torque))
    for law in laws:
        if law.key in keys:
            raise ValueError(f"point law on {law.key}: a cause's per-point keys set it already")
        try:
            value = float(truth[law.key])
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"point law on {law.key}: expected a numeric model key ({e})") from None
        keys[law.key] = value * law.factor(rpm, torque)
    return truth.with_overrides(keys) if keys else truth


def hysteretic_shaft_damping(loss_factor: float) -> Callable[[Model, float, float], dict[str, Any]]:
    """Per-point keys of a shaft whose damping is hysteretic (structural: a loss factor η that does
    not depend on frequency, as in a rubber coupling or a bolted joint) rather than viscous. Its
    viscous equivalent c = η ks / ω depends on the frequency ω of the twist; each record twists the
    shaft mostly at its mesh frequency fm, so the truth takes there the damping ratio
    ζ = (η / 2) f_s / fm (f_s the shaft's open frequency; ζ = η/2 where fm = f_s). The fitted model
    has one viscous ζ for every point: the mode's width differs from record to record.
    ``loss_factor``: η, dimensionless, in (0, 2]."""
    if not (0 < loss_factor <= 2 and math.isfinite(loss_factor)):
        raise ValueError(f"hysteretic_shaft_damping: loss_factor expected in (0, 2], got {loss_factor!r}")

    def keys(model: Model, rpm: float, torque: float) -> dict[str, Any]:
        f_s = float(model["effects.shaft_compliance.frequency_hz"])
        f_mesh = int(model["gear.teeth"][0]) * rpm / 60.0
        return {"effects.shaft_compliance.damping_ratio": float(np.clip(0.5 * loss_factor * f_s / f_mesh, 1e-3, 1.0))}
    return keys


def phase_per_record(key: str, seed: int) -> Callable[[Model, float, float], dict[str, Any]]:
    """Per-point keys of an excitation fixed in Hz that runs on the rig's own clock, not on the
    record's: its phase (model key ``key``, rad, e.g. ``effects.torque_ripple.phase_rad``) at each
    record's marker is its own, drawn uniformly in [-pi, pi) from ``seed`` and the operating point
    (rpm, torque N m): deterministic, different from record to record, as on a real rig."""
    def keys(model: Model, rpm: float, torque: float) -> dict[str, Any]:
        words = [int(seed) & 0xFFFFFFFF, int(round(rpm * 1e6)) & 0xFFFFFFFF, int(round(torque * 1e3)) & 0xFFFFFFFF]
        rng = np.random.default_rng(words)
        return {key: float(rng.uniform(-math.pi, math.pi))}
    return keys


@dataclass(frozen=True)
class OperatingPointLaw:
    """Per-point keys (a Cause's ``point_keys``) of a cause whose number ``key`` follows the
    operating point, as real ones do and the fitted model (one value for every point) cannot: the
    truth model's value times (rpm / ``reference_rpm``)^``speed_exponent`` (torque /
    ``reference_torque_Nm``)^``torque_exponent``. Examples: a motor's cogging torque, constant in
    N m, is a ripple fraction of torque_exponent -1; an oil film's mesh damping ratio grows with the
    speed (speed_exponent ~ 0.3); a drive's PWM ripple with it too."""

    key: str
    reference_rpm: float
    speed_exponent: float = 0.0   #: exponent a of (rpm / reference_rpm), dimensionless
    torque_exponent: float = 0.0  #: exponent b of (torque / reference_torque_Nm), dimensionless
    reference_torque_Nm: float = 5000.0

    def __post_init__(self) -> None:
        for name in ("reference_rpm", "reference_torque_Nm"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"OperatingPointLaw: {name} expected a finite number > 0, got {v!r}")
        for name in ("speed_exponent", "torque_exponent"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"OperatingPointLaw: {name} expected a finite number, got {v!r}")

    def factor(self, rpm: float, torque_Nm: float) -> float:
        """The law's factor (dimensionless) on the truth's value at one operating point: ``rpm`` the
        pinion speed, rev/min, ``torque_Nm`` the pinion torque."""
        if (rpm <= 0 and self.speed_exponent < 0) or (torque_Nm <= 0 and self.torque_exponent < 0):
            raise ValueError(f"point law on {self.key}: a negative exponent at {rpm:g} rpm / {torque_Nm:g} N m "
                             f"(the law has no value at zero)")
        speed = (rpm / self.reference_rpm) ** self.speed_exponent
        return speed * (torque_Nm / self.reference_torque_Nm) ** self.torque_exponent

    def __call__(self, model: Model, rpm: float, torque: float) -> dict[str, Any]:
        return {self.key: float(model[self.key]) * self.factor(rpm, torque)}


def parse_point_law(text: str) -> OperatingPointLaw:
    """``KEY:reference_rpm=R[,speed_exponent=A][,torque_exponent=B][,reference_torque=T]`` (the
    ``--point-law`` of ``gearcore synth``), e.g. ``mesh.damping_ratio:reference_rpm=1500,speed_exponent=0.3``."""
    key, sep, rest = text.partition(":")
    names = {"reference_rpm": "reference_rpm", "speed_exponent": "speed_exponent",
             "torque_exponent": "torque_exponent", "reference_torque": "reference_torque_Nm"}
    if not key.strip() or not sep:
        raise ValueError(f"--point-law {text!r}: expected KEY:reference_rpm=R,speed_exponent=A,... "
                         f"(fields {', '.join(names)})")
    fields: dict[str, float] = {}
    for item in filter(None, (s.strip() for s in rest.split(","))):
        k, eq, v = item.partition("=")
        if not eq or k.strip() not in names:
            raise ValueError(f"--point-law {text!r}: expected name=value with a name among {', '.join(names)}, got {item!r}")
        try:
            fields[names[k.strip()]] = float(v)
        except ValueError:
            raise ValueError(f"--point-law {text!r}: {k.strip()} expected a number, got {v.strip()!r}") from None
    if "reference_rpm" not in fields:
        raise ValueError(f"--point-law {text!r}: reference_rpm is required")
    try:
        return OperatingPointLaw(key.strip(), **fields)
    except ValueError as e:
        raise ValueError(f"--point-law {text!r}: {e}") from None


def parse_cause(text: str) -> Cause:
    """``name:key=value,...`` (a catalogue effect, as ``--effect``, or an outside cause; string
    values such as ``law=flores`` are kept as text)."""
    name = text.partition(":")[0].strip()
    if name in CATALOGUE_NAMES:
        return Cause(*parse(text))
    if name not in OUTSIDE:
        raise ValueError(f"--cause {text!r}: unknown cause {name!r}; expected a catalogue effect "
                         f"({', '.join(CATALOGUE_NAMES)}) or one of {', '.join(OUTSIDE)}")
    params: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in text.partition(":")[2].split(","))):
        k, eq, v = item.partition("=")
        if not eq:
            raise ValueError(f"--cause {text!r}: expected key=value, got {item!r}")
        try:
            params[k.strip()] = int(v) if v.strip().lstrip("-").isdigit() else float(v)
        except ValueError:
            params[k.strip()] = v.strip()
    try:
        OUTSIDE[name].check(params)
    except ValueError as e:
        raise ValueError(f"--cause {text!r}: {e}") from None
    return Cause(name, params)


def measurement_terms(model: Model, causes: Sequence[Cause]) -> Callable[[np.ndarray], np.ndarray] | None:
    """The sum of the measurement-side terms of ``causes`` (None when there is none)."""
    terms = [f for f in (c.measurement(model) for c in causes) if f is not None]
    if not terms:
        return None
    return lambda theta1: sum(f(theta1) for f in terms)


def as_causes(effect: str | None, params: Mapping[str, Any] | None, causes: Sequence[Cause]) -> list[Cause]:
    """The causes of a ``synth`` call: the single ``effect`` of the older interface, then ``causes``."""
    out = [] if effect in (None, "none") else [Cause(effect, dict(params or {}))]
    return out + list(causes)
