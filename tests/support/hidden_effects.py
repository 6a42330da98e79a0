"""Hidden-cause cases for testing the diagnosis: draw causes (none, one, two, or one outside the
catalogue) and a rig's sensor chain from *physical* ranges — not from the ranges the diagnosis
searches — synthesize a rig set, and judge a diagnosis (JSON version 2, or version 1 through
``as_v2``) against the truth. Used by ``tests/python/test_diagnose.py`` and
``bench/diagnosis_suite.py``; the issue's fixed hard cases are in ``support.hard_cases``.

Every drawn case goes through a rig chain the fitted model does not have: the speed is a little
off the manifest and drifts, the noise is partly coloured, records may start after the marker or
be quantised by two encoders. That is no form difference of the causes: by default only fault
windows (other shapes, widths and positions) and a ripple on the pinion behind a shaft differ in
form from what the diagnosis fits. ``draw_case(forms=True)`` (the suite's ``--forms``) draws every
catalogue cause in another form (``_other_form``). Draws of the calibration effects
keep a margin from the nominal model (|scale - 1| >= 0.05, |xi - xi0| >= 0.015, |n - n0| >= 0.1):
closer than that the data are, within the noise, the nominal model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from gearcore.model import Model, load_model
from gearcore.synth import OUTSIDE, Cause, OperatingPointLaw, SensorChain, hysteretic_shaft_damping, synth, write_synth

# `backlash` is not drawn: the gap is seen only where the back flank is reached, which the preset never
# does at the suite's loads (nor down to 2 N m up to 4000 rpm: drive-side separation only)
CATALOGUE_DRAWN = ("tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness", "damping",
                   "contact_exponent", "encoder_eccentricity")
EFFECTS_AND_NONE = ("none",) + CATALOGUE_DRAWN
OUTSIDE_DRAWN = ("half_backlash", "pitch_error", "mesh_te", "smoothed_wave")
SPEEDS_RPM = tuple(np.linspace(400.0, 2800.0, 9))
TORQUES_NM = (500.0, 5000.0)
WINDOWS = ("sin2", "rectangular", "triangular", "asymmetric")
# acceptance: relative tolerances per parameter (docs/data-format.md §7 names); phases in rad
REL_TOL = {"frequency_hz": 0.01, "order": 0.01, "scale": 0.05, "xi": 0.05, "n": 0.05, "amplitude": 0.10,
           "inertia_ratio": 0.10, "width": 0.10}
AREA_TOL = 0.10
#: the band a diagnosis compares, as a fraction of fs (below a rig's anti-alias corner, where its
#: filter is flat): a truth that shows only above it cannot be measured
COMPARED_BAND_FRACTION = 0.25
#: the parameter a law of the operating point (synth.OperatingPointLaw) acts on, by the law's model key
LAW_PARAMETERS = {"effects.torque_ripple.amplitude": ("torque_ripple", "amplitude"), "mesh.damping_ratio": ("damping", "xi")}


@dataclass
class Case:
    """A hidden case: the causes, the rig's sensor chain, the operating points. ``Case(effect,
    params, seed)`` (one catalogue effect, the default sensor) is the older short form."""

    effect: str = "none"
    params: dict[str, Any] = field(default_factory=dict)
    seed: int = 1
    label: str = ""
    causes: tuple[Cause, ...] = ()
    sensor: SensorChain = SensorChain()
    speeds_rpm: tuple[float, ...] = SPEEDS_RPM
    torques_Nm: tuple[float, ...] = TORQUES_NM
    revolutions: int = 2
    history: str = "rest"   #: how the rig reaches each point (synth's history: rest, run-up, run-down)
    #: the rest of a cause of another form, in the data but not judged as a cause of its own (an
    #: encoder error's second harmonic): what the diagnosis may name for it is FORM_LOOKALIKES'
    form_parts: tuple[Cause, ...] = ()
    contact_classes: list[str] = field(default_factory=list)  #: filled by make_set: the truth's, per point

    def __post_init__(self) -> None:
        if not self.causes and self.effect != "none":
            self.causes = (Cause(self.effect, dict(self.params)),)
        elif self.causes:
            self.effect, self.params = self.causes[0].effect, dict(self.causes[0].params)

    @property
    def catalogue_causes(self) -> list[Cause]:
        return [c for c in self.causes if c.in_catalogue]

    @property
    def outside_causes(self) -> list[Cause]:
        return [c for c in self.causes if not c.in_catalogue]

    def truth_label(self) -> str:
        """The true cause set as the confusion matrix writes it."""
        names = sorted(c.effect for c in self.catalogue_causes)
        names += [f"outside:{c.effect}" for c in self.outside_causes]
        return "+".join(names) or "none"

    def describe(self) -> str:
        s = self.sensor
        rig = [f"speed {100 * s.speed_error:+.3f} %"]
        if s.speed_drift:
            rig.append(f"drift {100 * s.speed_drift:+.3f} %")
        if s.start_time_s:
            rig.append(f"t0 {1e3 * s.start_time_s:.2f} ms")
        if s.coloured_noise_rad:
            rig.append(f"{s.coloured_noise_kind} noise {s.coloured_noise_rad:.2g}")
        if s.counts_per_rev:
            rig.append(f"{s.counts_per_rev[0]} counts")
        for c in self.causes:
            if isinstance(c.point_keys, OperatingPointLaw):
                law = c.point_keys
                rig.append(f"{law.key.rsplit('.', 1)[-1]} as rpm^{law.speed_exponent:.2f}")
            elif c.point_keys is not None:
                rig.append("hysteretic shaft")
        rig += [f"encoder harmonic {c.params['order']} of {c.params['amplitude']:.2g}" for c in self.form_parts]
        if self.history != "rest":
            rig.append(self.history)
        causes = " + ".join(c.describe() for c in self.causes) or "none"
        return f"{self.label + ': ' if self.label else ''}{causes} [{', '.join(rig)}] seed={self.seed}"


# ------------------------------------------------------------------------------------------------
# drawing
# ------------------------------------------------------------------------------------------------


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _away(rng: np.random.Generator, lo: float, hi: float, centre: float, margin: float) -> float:
    while True:
        x = float(rng.uniform(lo, hi))
        if abs(x - centre) >= margin:
            return x


def band_limit_hz(sensor: SensorChain) -> float:
    """The highest frequency a record holds: the anti-alias filter's corner."""
    return sensor.anti_alias_fraction * sensor.fs_hz


def draw_sensor(rng: np.random.Generator, fs_hz: float = 25600.0, noise_rad: float = 2e-7) -> SensorChain:
    """A rig's sensor chain: speed up to 0.1 % off the manifest and drifting up to 0.05 % within
    the record, coloured noise of up to the white noise's level, half the records starting up to
    20 ms after the marker, a third quantised by two encoders of 2^24 counts."""
    kind = str(rng.choice(("lowpass", "pink", "band")))
    lo = _log_uniform(rng, 20.0, 2000.0)
    return SensorChain(
        fs_hz=fs_hz, noise_rad=noise_rad, coloured_noise_rad=float(rng.uniform(0.2, 1.0)) * noise_rad,
        coloured_noise_kind=kind, coloured_corner_hz=_log_uniform(rng, 5.0, 200.0),
        coloured_band_hz=(lo, min(lo * _log_uniform(rng, 1.5, 5.0), fs_hz / 2)),
        speed_error=float(rng.uniform(-1e-3, 1e-3)), speed_drift=float(rng.uniform(-5e-4, 5e-4)),
        start_time_s=float(rng.uniform(0.0, 0.02)) if rng.uniform() < 0.5 else 0.0,
        counts_per_rev=(2 ** 24, 2 ** 24) if rng.uniform() < 1 / 3 else None)


def _other_shaft(rng: np.random.Generator, prefix: str) -> dict[str, Any]:
    return {f"effects.{prefix}.shaft": "gear"} if rng.uniform() < 0.5 else {}


def draw_cause(rng: np.random.Generator, effect: str, model: Model, sensor: SensorChain,
               with_shaft: bool = False, hysteretic_shaft: bool = False) -> Cause:
    """One cause with parameters from physical ranges (and form variants in ``keys``);
    ``hysteretic_shaft``: a shaft mode damped by a loss factor instead of viscously."""
    z1, z2 = model["gear.teeth"]
    if effect == "tooth_fault":
        window = str(rng.choice(WINDOWS))
        keys: dict[str, Any] = {"effects.tooth_fault.window": window}
        if window == "asymmetric":
            keys["effects.tooth_fault.peak_fraction"] = float(rng.uniform(0.1, 0.4))
        return Cause(effect, {"tooth": int(rng.integers(0, z1)), "depth": float(rng.uniform(0.05, 0.3)),
                              "width": _log_uniform(rng, 0.3, 3.0), "offset": float(rng.uniform(-0.3, 0.3))}, keys)
    if effect == "runout":
        return Cause(effect, {"order": int(rng.integers(1, z1 // 2 + 1)), "amplitude": _log_uniform(rng, 2e-6, 1e-4),
                              "phase": float(rng.uniform(-math.pi, math.pi))}, _other_shaft(rng, "runout"))
    if effect == "encoder_eccentricity":
        shaft = str(rng.choice(("pinion", "gear")))
        return Cause(effect, {"order": int(rng.integers(1, (z1 if shaft == "pinion" else z2) // 2 + 1)),
                              "amplitude": _log_uniform(rng, 2e-6, 5e-5), "phase": float(rng.uniform(-math.pi, math.pi)),
                              "shaft": shaft})
    if effect == "torque_ripple":
        p: dict[str, Any] = {"amplitude": float(rng.uniform(0.01, 0.1)), "phase": float(rng.uniform(-math.pi, math.pi))}
        if rng.uniform() < 0.5:
            p["frequency_hz"] = _log_uniform(rng, 0.5, band_limit_hz(sensor))
        else:
            p["order"] = float(rng.integers(1, z1 // 2 + 1)) if rng.uniform() < 0.3 else float(rng.uniform(0.5, z1 / 2))
        keys = {"effects.torque_ripple.location": str(rng.choice(("pinion", "motor")))} if with_shaft else {}
        return Cause(effect, p, keys)
    if effect == "shaft_compliance":
        p = {"frequency_hz": _log_uniform(rng, 20.0, band_limit_hz(sensor)), "inertia_ratio": _log_uniform(rng, 0.3, 10.0),
             "damping_ratio": float(rng.uniform(0.01, 0.1))}
        # hysteretic: one loss factor, so the truth's viscous equivalent differs from record to record
        # (the fit has one viscous ratio); `damping_ratio` is then the truth's where the mesh frequency
        # equals the shaft's open frequency (synth.hysteretic_shaft_damping)
        return Cause(effect, p, point_keys=hysteretic_shaft_damping(2.0 * p["damping_ratio"]) if hysteretic_shaft else None)
    if effect == "mesh_stiffness":
        return Cause(effect, {"scale": _away(rng, 0.7, 1.3, 1.0, 0.05)})
    if effect == "damping":
        return Cause(effect, {"xi": _away(rng, 0.01, 0.2, float(model["mesh.damping_ratio"]), 0.015)})
    if effect == "contact_exponent":
        return Cause(effect, {"n": _away(rng, 1.0, 2.0, float(model["mesh.exponent"]), 0.1)})
    if effect == "half_backlash":
        return Cause(effect, {"scale": _away(rng, 0.9, 1.1, 1.0, 0.03)})
    if effect == "pitch_error":
        return Cause(effect, {"tooth": int(rng.integers(0, z2)), "amplitude": _log_uniform(rng, 5e-6, 3e-5),
                              "width": float(rng.uniform(1.0, 2.0))})
    if effect == "mesh_te":
        scale = float(rng.uniform(1.4, 2.0)) if rng.uniform() < 0.5 else float(rng.uniform(0.0, 0.6))
        return Cause(effect, {"scale": scale, "phase": float(rng.uniform(-0.5, 0.5))})
    if effect == "smoothed_wave":
        eps = float(model.geometry["contact_ratio"])
        return Cause(effect, {"transition": float(rng.uniform(0.4, 1.0)) * min(eps - 1.0, 2.0 - eps)})
    raise ValueError(f"effect {effect!r}: expected one of {', '.join(EFFECTS_AND_NONE + OUTSIDE_DRAWN)}")


#: in a case of other forms, what a cause's other part may be named as besides the cause itself
#: (a runout's second harmonic: the model holds one runout, so it is its lookalike, an encoder error)
FORM_LOOKALIKES = {"runout": ("encoder_eccentricity",)}


def _other_form(rng: np.random.Generator, cause: Cause, speeds: Sequence[float],
                taken: set[str]) -> tuple[Cause, tuple[Cause, ...]]:
    """``cause`` in a form the fitted effect does not have, from physical ranges, and its other
    parts (causes synthesized with it, not judged on their own). ``taken``: model keys set already.
    - tooth fault: a window other than the fitted sin² (drawn anew when it was sin²);
    - runout: a second harmonic of 10-30 % at twice its order (an eccentric and oval wheel);
    - encoder error: the same (a disc off centre and out of round);
    - torque ripple: its amplitude as rpm^a, |a| 0.1-0.25, about the case's middle speed (a drive's PWM ripple);
    - mesh damping: as rpm^a, a 0.1-0.3 (an oil film's);
    - mesh stiffness, contact exponent: the stiffness steps as ramps of 0.02-0.06 mesh period;
    - shaft mode: damped by a loss factor (hysteretic) instead of viscously."""
    e, p, keys = cause.effect, dict(cause.params), dict(cause.keys)
    middle = float(math.sqrt(min(speeds) * max(speeds)))
    if e == "tooth_fault" and keys.get("effects.tooth_fault.window", "sin2") == "sin2":
        window = str(rng.choice([w for w in WINDOWS if w != "sin2"]))
        keys["effects.tooth_fault.window"] = window
        if window == "asymmetric":
            keys["effects.tooth_fault.peak_fraction"] = float(rng.uniform(0.1, 0.4))
    elif e == "runout" and 2 * int(p["order"]) <= 64 and "te.gear_orders_rad" not in taken:
        k = 2 * int(p["order"])
        h, ph = [0.0] * k, [0.0] * k
        h[k - 1], ph[k - 1] = float(rng.uniform(0.1, 0.3)) * float(p["amplitude"]), float(rng.uniform(-math.pi, math.pi))
        keys.update({"te.gear_orders_rad": h, "te.gear_phases_rad": ph})
    elif e == "encoder_eccentricity":
        part = Cause(e, {"order": 2 * int(p["order"]), "amplitude": float(rng.uniform(0.1, 0.3)) * float(p["amplitude"]),
                         "phase": float(rng.uniform(-math.pi, math.pi)), "shaft": p.get("shaft", "pinion")})
        return cause, (part,)
    elif e == "torque_ripple":
        a = float(rng.uniform(0.1, 0.25)) * float(rng.choice((-1.0, 1.0)))
        return Cause(e, p, keys, point_keys=OperatingPointLaw("effects.torque_ripple.amplitude", middle, a)), ()
    elif e == "damping":
        return Cause(e, p, keys, point_keys=OperatingPointLaw("mesh.damping_ratio", middle, float(rng.uniform(0.1, 0.3)))), ()
    elif e in ("mesh_stiffness", "contact_exponent") and "mesh.stiffness_wave" not in taken:
        keys.update({"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": float(rng.uniform(0.02, 0.06))})
    elif e == "shaft_compliance" and cause.point_keys is None:
        return Cause(e, p, keys, point_keys=hysteretic_shaft_damping(2.0 * p["damping_ratio"])), ()
    return Cause(e, p, keys, point_keys=cause.point_keys), ()


def draw_case(seed: int, effect: str | Sequence[str] | None = None, model: Model | None = None,
              variants: bool = True, hysteretic_shaft: bool = False, forms: bool = False) -> Case:
    """A random case from physical ranges. ``effect``: one name, a sequence of names (several
    causes at once; names of ``OUTSIDE`` too), or None (drawn: none or one catalogue effect).
    ``variants``: the sensor chain is drawn too (else the default white-noise chain).
    ``hysteretic_shaft``: a drawn shaft mode is damped hysteretically (the same draws otherwise).
    ``forms``: every catalogue cause in a form the fitted one does not have (_other_form; drawn from
    a generator of their own, so the rest of the case is the same draws)."""
    rng = np.random.default_rng(seed)
    model = model or load_model("chen2014")
    if effect is None:
        effect = str(rng.choice(EFFECTS_AND_NONE))
    names = [effect] if isinstance(effect, str) else list(effect)
    names = [n for n in names if n != "none"]
    if len(set(names)) != len(names):
        raise ValueError(f"effects {names}: each cause at most once")
    sensor = draw_sensor(rng) if variants else SensorChain()
    causes = tuple(draw_cause(rng, n, model, sensor, with_shaft="shaft_compliance" in names,
                              hysteretic_shaft=hysteretic_shaft) for n in names)
    parts: tuple[Cause, ...] = ()
    if forms:
        form_rng, out = np.random.default_rng([seed, 2]), []
        taken = {k for c in causes if c.effect in OUTSIDE for k in c.overrides(model)}
        for c in causes:
            if c.effect in OUTSIDE:
                out.append(c)
                continue
            c, more = _other_form(form_rng, c, SPEEDS_RPM, taken)
            taken |= set(c.keys)
            out.append(c)
            parts += more
        causes = tuple(out)
    return Case(seed=seed, causes=causes, sensor=sensor, effect=causes[0].effect if causes else "none", form_parts=parts)


def make_set(case: Case, out: Path, model: Model | None = None, workers: int | None = None) -> Path:
    """The rig set of a case (its speeds, torques, revolutions and sensor chain). Records the truth's
    contact class per point in ``case.contact_classes``."""
    model = model or load_model("chen2014")
    pts, _ = synth(model, case.speeds_rpm, case.torques_Nm, sensor=case.sensor, revolutions=case.revolutions,
                   seed=case.seed, workers=workers, causes=case.causes + case.form_parts, history=case.history)
    case.contact_classes = [p.contact_class for p in pts]
    return write_synth(out, model, pts, description="hidden-cause case", overwrite=True)


# ------------------------------------------------------------------------------------------------
# judging
# ------------------------------------------------------------------------------------------------


def as_v2(doc: dict[str, Any]) -> dict[str, Any]:
    """A diagnosis JSON of version 1 (``verdict``, ``parameters``) read as version 2: the verdict
    as the only cause; version 1 makes no claim about completeness beyond naming a cause."""
    if "causes" in doc:
        return doc
    verdict = doc["verdict"]
    named = verdict not in ("none", "unexplained")
    causes = [{"effect": verdict, "parameters": doc.get("parameters", {}), "uncertainty": {},
               "heldout_gain": doc.get("gain", {}).get("heldout")}] if named else []
    return {**doc, "causes": causes, "complete": verdict != "unexplained", "indistinguishable": []}


@dataclass
class Judgement:
    ok: bool
    verdict_ok: bool
    found: str = ""                 #: the found cause set, as the confusion matrix writes it
    complete: bool | None = None
    parameter_errors: dict[str, float] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)


def window_shape(window: str, u: np.ndarray, peak_fraction: float = 0.2, taper_fraction: float = 1.0) -> np.ndarray:
    """The fault window w(u), u = 0..1 across its width (docs/model.md; the model's definitions)."""
    if window == "sin2":
        return np.sin(np.pi * u) ** 2
    if window == "rectangular":
        return np.ones_like(u)
    if window == "triangular":
        return 1.0 - np.abs(2.0 * u - 1.0)
    p, r = peak_fraction, taper_fraction
    rise, fall = r * p, r * (1.0 - p)
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(u < rise, np.sin(0.5 * np.pi * u / rise), 1.0)
        down = np.where(u > 1.0 - fall, np.cos(0.5 * np.pi * (u - (1.0 - fall)) / fall), 1.0)
    return np.where(u < p, up, down) ** 2


def _loss_moments(depth: float, width: float, offset: float, window: str, peak_fraction: float,
                  taper_fraction: float = 1.0) -> tuple[float, float]:
    """(area, centroid) of the stiffness loss in mesh periods after the tooth's entry."""
    u = (np.arange(4000) + 0.5) / 4000
    w = window_shape(window, u, peak_fraction, taper_fraction)
    return depth * width * float(w.mean()), offset + width * float((u * w).sum() / w.sum())


def _fault_moments(p: dict[str, Any], keys: dict[str, Any], model: Model) -> tuple[float, float]:
    """A fault's (area, centroid): of a truth's window keys, or of a fit's shape (peak, taper)."""
    if "peak" in p or "taper" in p:
        window, peak, taper = "asymmetric", float(p.get("peak", 0.5)), float(p.get("taper", 1.0))
    else:
        window = keys.get("effects.tooth_fault.window", p.get("window", "sin2"))
        peak = float(keys.get("effects.tooth_fault.peak_fraction", 0.2))
        taper = float(keys.get("effects.tooth_fault.taper_fraction", 1.0))
    return _loss_moments(float(p["depth"]), float(p.get("width", model.geometry["contact_ratio"])),
                         float(p.get("offset", keys.get("effects.tooth_fault.offset_mesh_periods", 0.0))),
                         window, peak, taper)


def _check_tooth_fault(cause: Cause, got: dict[str, Any], model: Model, j: Judgement) -> None:
    """Tooth exact; the loss's area (depth x width x mean window) within 10 % and its centroid within
    0.1 mesh period, which compare a fitted window with a truth of any shape; depth, width and
    offset themselves when the truth's window is sin², where every fit starts."""
    if got.get("tooth") != cause.params["tooth"]:
        j.failures.append(f"tooth_fault: tooth {got.get('tooth')} != {cause.params['tooth']}")
    if got.get("depth") is None:
        j.failures.append("tooth_fault: depth not reported")
        return
    area, centre = _fault_moments(got, {}, model)
    area0, centre0 = _fault_moments(dict(cause.params), dict(cause.keys), model)
    err = abs(area / area0 - 1.0)
    j.parameter_errors["tooth_fault.loss_area"] = err
    if err > AREA_TOL:
        j.failures.append(f"tooth_fault: loss area (depth x width x mean window) {area:.4g}, truth {area0:.4g} "
                          f"({100 * err:.1f} % > {100 * AREA_TOL:g} %)")
    # where the loss sits, in mesh periods from tooth 0's entry (a fit may name the neighbouring tooth with
    # an offset of about one mesh period: that is the tooth's failure, not the position's)
    z = int(model["gear.teeth"][0])
    shift = float(np.remainder(got.get("tooth", 0) + centre - cause.params["tooth"] - centre0 + z / 2, z) - z / 2)
    j.parameter_errors["tooth_fault.centroid_mesh_periods"] = abs(shift)
    if abs(shift) > 0.1:
        j.failures.append(f"tooth_fault: loss centred {shift:+.3f} mesh periods from the truth's")
    if cause.keys.get("effects.tooth_fault.window", "sin2") == "sin2":
        truth = {"depth": cause.params["depth"], "width": cause.params.get("width", model.geometry["contact_ratio"])}
        for k, v in truth.items():
            _compare("tooth_fault", k, got.get(k, model.geometry["contact_ratio"] if k == "width" else None), v, j)


@dataclass(frozen=True)
class Tolerance:
    """How close a found value must be to the truth: ``exact`` (integers and choices), ``rel``
    (|got/truth - 1| <= value), ``abs`` (|got - truth| <= value) or ``angle`` (a phase in rad,
    modulo 2 pi). The judge's own: the fitting side's numbers are not used to judge it."""

    kind: str
    value: float = 0.0

    def accepts(self, got: Any, truth: Any) -> bool:
        if got is None:
            return False
        if self.kind == "exact" or isinstance(got, str) or isinstance(truth, str):
            return got == truth
        err = self.error(got, truth)
        return err is not None and err <= self.value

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


_EXACT, _FREQUENCY, _CALIBRATION, _AMPLITUDE, _PHASE = (Tolerance("exact"), Tolerance("rel", 0.01), Tolerance("rel", 0.05),
                                                       Tolerance("rel", 0.10), Tolerance("angle", 0.2))
_HARMONIC_TOL = {"order": _EXACT, "amplitude": _AMPLITUDE, "phase": _PHASE, "shaft": _EXACT}
#: acceptance of each parameter (docs/data-format.md §7 names): integers and choices exact,
#: frequencies 1 %, calibrations 5 %, amplitudes 10 %, phases 0.2 rad
TOLERANCES: dict[str, dict[str, Tolerance]] = {
    "tooth_fault": {"tooth": _EXACT, "depth": _AMPLITUDE, "width": Tolerance("rel", 0.15), "offset": Tolerance("abs", 0.1),
                    "shaft": _EXACT},
    "runout": _HARMONIC_TOL, "encoder_eccentricity": _HARMONIC_TOL,
    "torque_ripple": {"frequency_hz": _FREQUENCY, "order": _FREQUENCY, "amplitude": _AMPLITUDE, "phase": _PHASE,
                      "location": _EXACT},
    "shaft_compliance": {"frequency_hz": _FREQUENCY, "inertia_ratio": Tolerance("rel", 0.1),
                         "damping_ratio": Tolerance("rel", 0.1)},
    "mesh_stiffness": {"scale": _CALIBRATION}, "damping": {"xi": _CALIBRATION}, "contact_exponent": {"n": _CALIBRATION},
    "backlash": {"scale": _CALIBRATION},
}


def _tolerance(effect: str, name: str) -> Any:
    """The acceptance tolerance of a parameter (TOLERANCES, else REL_TOL by its name)."""
    if name in TOLERANCES.get(effect, {}):
        return TOLERANCES[effect][name]
    return Tolerance("rel", REL_TOL[name]) if name in REL_TOL else None


def _compare(effect: str, name: str, got: Any, truth: Any, j: Judgement) -> None:
    tol = _tolerance(effect, name)
    if tol is None:
        return
    if got is None:
        j.failures.append(f"{effect}: {name} missing")
        return
    err = tol.error(got, truth)
    j.parameter_errors[f"{effect}.{name}"] = err
    if not tol.accepts(got, truth):
        j.failures.append(f"{effect}: {name} = {_fmt(got)}, truth {_fmt(truth)} ({tol.kind} error {err:.3g} > {tol.value:g})")


def _fmt(v: Any) -> str:
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def _default_location(case: Case) -> str:
    """Where the model puts a ripple without a location: at the motor when there is a shaft."""
    return "motor" if any(c.effect == "shaft_compliance" for c in case.causes) else "pinion"


def _ripple_at_fitted_location(cause: Cause, got: dict[str, Any], case: Case) -> bool:
    loc = cause.keys.get("effects.torque_ripple.location", cause.params.get("location", _default_location(case)))
    return got.get("location", _default_location(case)) == loc


def _may_be_unidentifiable(cause: Cause, key: str, case: Case) -> bool:
    if cause.effect == "torque_ripple" and key == "frequency_hz":
        longest_s = case.revolutions * 60.0 / min(case.speeds_rpm)
        return float(cause.params[key]) * longest_s < 1.0  # less than one period in the longest record
    if cause.effect == "shaft_compliance" and key in ("frequency_hz", "inertia_ratio"):
        # the truth's upper coupled mode (linearised at each of the case's loads) above the band the
        # diagnosis compares (below BAND_FRACTION fs, where a rig's anti-alias filter is flat): the
        # band shows only the lower mode, which a stiffer shaft with a larger motor inertia and a mesh
        # law within 1 % give as well (8630 Hz / ratio 6.14 and a rigid shaft / ratio 8.43 make the
        # same lower modes at 500 and 5000 N m), so neither number can be measured; elsewhere the
        # numbers are judged whatever the diagnosis says
        from gearcore.analysis import linear_modes_hz

        truth = load_model("chen2014").with_overrides({f"effects.shaft_compliance.{k}": float(v)
                                                       for k, v in cause.params.items()})
        upper = min(linear_modes_hz(truth, float(t))[-1] for t in case.torques_Nm)
        return upper > COMPARED_BAND_FRACTION * case.sensor.fs_hz
    return False


def _check_parameters(cause: Cause, got: dict[str, Any], case: Case, model: Model, j: Judgement,
                      not_identifiable: frozenset[str] = frozenset()) -> None:
    e = cause.effect
    if e == "tooth_fault":
        _check_tooth_fault(cause, got, model, j)
        return
    z1, z2 = model["gear.teeth"]
    truth = dict(cause.params)
    for k in ("shaft", "location"):
        if f"effects.{e}.{k}" in cause.keys:
            truth[k] = cause.keys[f"effects.{e}.{k}"]
    if "shaft" in truth and z1 == z2:
        # with z1 = z2 (and the gear's zero at the marker) the shafts cannot be told apart; a gear encoder's
        # error reaches the DTE times -z2/z1 = -1: the pinion's with the phase turned by pi
        if e == "encoder_eccentricity" and got.get("shaft", "pinion") != truth["shaft"] and "phase" in truth:
            truth["phase"] = float(truth["phase"]) + math.pi
        truth.pop("shaft")
    if e == "torque_ripple" and "frequency_hz" in truth:
        # fixed in Hz, its phase against each record is the record's own (docs/decision-rule.md: a
        # nuisance of every record, profiled, reported as 0), as on a real rig: not scored, as the
        # rig cases' rules do not score it
        truth.pop("phase", None)
    if e == "torque_ripple" and not _ripple_at_fitted_location(cause, got, case):
        truth.pop("amplitude", None)  # the ripple's transfer differs: its size elsewhere is not the truth's
        truth.pop("phase", None)
    law = cause.point_keys if isinstance(cause.point_keys, OperatingPointLaw) else None
    law_param = LAW_PARAMETERS.get(law.key) if law is not None else None
    if law_param is not None and law_param[0] == e and law_param[1] in truth:
        # one fitted value for a number that follows the operating point: judged against the range of
        # the truth's values over the case's points, widened by the parameter's tolerance
        name = law_param[1]
        base = float(truth.pop(name))
        values = [base * law.factor(r, t) for r in case.speeds_rpm for t in case.torques_Nm]
        got_v, tol = got.get(name), _tolerance(e, name)
        lo, hi = min(values) * (1.0 - tol.value), max(values) * (1.0 + tol.value)
        if got_v is None:
            j.failures.append(f"{e}: {name} missing")
        else:
            err = max(lo - got_v, got_v - hi, 0.0) / (0.5 * (min(values) + max(values)))
            j.parameter_errors[f"{e}.{name}"] = err
            if err > 0:
                j.failures.append(f"{e}: {name} = {_fmt(got_v)}, outside the truth's {_fmt(min(values))}..{_fmt(max(values))} "
                                  f"over the points (+- {tol.value:g})")
    for k, v in truth.items():
        if k == "damping_ratio":
            continue  # the shaft mode's damping: drawn, not judged
        said_unidentifiable = (k in got and got[k] is None) or {e, f"{e}.{k}"} & not_identifiable
        if said_unidentifiable and _may_be_unidentifiable(cause, k, case):
            continue  # reported as not identifiable, and rightly
        if k in ("shaft", "location") and k not in got:
            got = {**got, k: "pinion" if k == "shaft" else _default_location(case)}
        _compare(e, k, got.get(k), v, j)


def _not_identifiable(doc: dict[str, Any]) -> frozenset[str]:
    """What the diagnosis says it cannot determine: effects (the document's ``not_identifiable``) and
    ``effect.parameter`` (a cause's own ``not_identifiable`` list)."""
    out = set(doc.get("not_identifiable") or {})
    for c in doc["causes"]:
        out |= {f"{c['effect']}.{k}" for k in c.get("not_identifiable") or []}
    return frozenset(out)


def _same_group(a: str, b: str, doc: dict[str, Any]) -> bool:
    return any(a in g and b in g for g in doc.get("indistinguishable") or [])


def _check_half_backlash(case: Case, found: dict[str, dict[str, Any]], doc: dict[str, Any], model: Model,
                         j: Judgement) -> None:
    """The gap is seen only where the back flank is reached: with the drive flank in contact or
    separating (free flight that never crosses the gap) a wider gap only shifts the DTE's level,
    which the encoders' arbitrary zero hides. Elsewhere the diagnosis must say plainly that the
    backlash cannot be seen, and what the truth's k0 kept does to the drive flank — its contact force
    k0 B (delta/B)^n times scale^(1-n) — is the catalogue's mesh stiffness at that scale."""
    back = any(c == "double_sided" for c in case.contact_classes)
    named = "backlash" in found and found["backlash"].get("scale") is not None
    if back and not named:
        j.failures.append("half backlash changed and the back flank is reached: `backlash` not named")
    if back:
        return
    if named:
        j.failures.append("backlash named with a number although the back flank is never reached (not identifiable)")
    elif "backlash" not in _not_identifiable(doc):
        j.failures.append("half backlash changed, back flank never reached: not said that `backlash` cannot be seen")
    truth_names = {c.effect for c in case.catalogue_causes}
    if "mesh_stiffness" in found and not truth_names & {"mesh_stiffness", "contact_exponent"}:
        scale = next(float(c.params["scale"]) for c in case.outside_causes if c.effect == "half_backlash")
        expected = scale ** (1.0 - float(model["mesh.exponent"]))
        _compare("mesh_stiffness", "scale", found["mesh_stiffness"].get("scale"), expected, j)


def judge(case: Case, doc: dict[str, Any], model: Model | None = None) -> Judgement:
    """The acceptance criteria of issue 11: the right set of causes; each parameter within its
    tolerance (TOLERANCES) (tooth and orders exact, frequencies 1 %, scale, xi and n 5 %, amplitudes 10 %,
    phases 0.2 rad); a tooth fault's loss area within 10 % and centroid within 0.1 mesh
    period; ``complete`` false when a cause outside the catalogue is visible; nothing named on a
    null case."""
    model = model or load_model("chen2014")
    doc = as_v2(doc)
    found = {c["effect"]: dict(c.get("parameters") or {}) for c in doc["causes"]}
    j = Judgement(ok=True, verdict_ok=True, found="+".join(sorted(found)) or doc["verdict"],
                  complete=doc.get("complete"))
    truth = {c.effect: c for c in case.catalogue_causes}
    allowed = set(truth) | {c.effect for c in case.form_parts}
    for c in case.outside_causes:
        allowed |= set(OUTSIDE[c.effect].may_appear_as)
    for c in case.catalogue_causes:
        if c.keys.get("te.gear_orders_rad"):
            allowed |= set(FORM_LOOKALIKES.get(c.effect, ()))
    for name, cause in truth.items():
        match = name if name in found else next((f for f in found if _same_group(name, f, doc)), None)
        if match is None:
            j.failures.append(f"{name} not found (found {j.found})")
        elif match == name:
            # an effect named more than once (an encoder's error at two orders): the one of the truth's order
            same = [dict(c.get("parameters") or {}) for c in doc["causes"] if c["effect"] == name]
            got = next((g for g in same if "order" in cause.params and g.get("order") == cause.params["order"]), same[0])
            _check_parameters(cause, got, case, model, j, _not_identifiable(doc))
    for name in found:
        if name not in allowed and not any(_same_group(name, t, doc) for t in truth):
            j.failures.append(f"{name} named, not in the truth ({case.truth_label()})")
    if not case.causes and doc["verdict"] != "none":
        j.failures.append(f"null case: verdict {doc['verdict']} (expected none)")
    for c in case.outside_causes:
        if c.effect == "half_backlash":
            _check_half_backlash(case, found, doc, model, j)
        elif c.effect == "contact_law" and all(k == "no_loss" for k in case.contact_classes):
            pass  # an impact law acts only while contact is lost: invisible here
        elif doc.get("complete"):
            j.failures.append(f"complete = true with {c.effect} (outside the catalogue) in the data")
    j.verdict_ok = not any("not found" in f or "named" in f or "null case" in f for f in j.failures)
    j.ok = not j.failures
    return j


def quick(case: Case, speeds_rpm: Sequence[float] = (600.0, 1400.0, 2200.0), torques_Nm: Sequence[float] = (5000.0,),
          revolutions: int = 2) -> Case:
    """The same case on a small set (few speeds, short records) for tests."""
    return replace(case, speeds_rpm=tuple(speeds_rpm), torques_Nm=tuple(torques_Nm), revolutions=revolutions,
                   contact_classes=[])
