"""Hidden-cause cases for testing the diagnosis: draw causes (none, one, two, or one outside the
catalogue) and a rig's sensor chain from *physical* ranges — not from the ranges the diagnosis
searches — synthesize a rig set, and judge a diagnosis (JSON version 2, or version 1 through
``as_v2``) against the truth. Used by ``tests/python/test_diagnose.py`` and
``bench/diagnosis_suite.py``; the issue's fixed hard cases are in ``support.hard_cases``.

Every drawn case differs in form from the model the diagnosis fits: the speed is a little off the
manifest and drifts, the noise is partly coloured, records may start after the marker or be
quantised by two encoders, fault windows have other shapes, widths and positions, shaft modes have
their own damping, ripple may act on the pinion behind a shaft. Draws of the calibration effects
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
from gearcore.synth import OUTSIDE, Cause, SensorChain, synth, write_synth

CATALOGUE_DRAWN = ("tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness", "damping",
                   "contact_exponent")
EFFECTS_AND_NONE = ("none",) + CATALOGUE_DRAWN
OUTSIDE_DRAWN = ("half_backlash", "pitch_error", "mesh_te", "smoothed_wave")
SPEEDS_RPM = tuple(np.linspace(400.0, 2800.0, 9))
TORQUES_NM = (500.0, 5000.0)
WINDOWS = ("sin2", "rectangular", "triangular", "asymmetric")
WINDOW_MEAN = {"sin2": 0.5, "rectangular": 1.0, "triangular": 0.5, "asymmetric": 0.5}  # mean of w(u), u in 0..1
# acceptance: relative tolerances per parameter (DATA.md names); phases in rad
REL_TOL = {"frequency_hz": 0.01, "order": 0.01, "scale": 0.05, "xi": 0.05, "n": 0.05, "amplitude": 0.10,
           "inertia_ratio": 0.10, "width": 0.10, "width_mesh_periods": 0.10}
PHASE_TOL_RAD = 0.1
AREA_TOL = 0.10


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


def _other_shaft(rng: np.random.Generator, model: Model, prefix: str) -> dict[str, Any]:
    return {f"effects.{prefix}.shaft": "gear"} if rng.uniform() < 0.5 else {}


def draw_cause(rng: np.random.Generator, effect: str, model: Model, sensor: SensorChain,
               with_shaft: bool = False) -> Cause:
    """One cause with parameters from physical ranges (and form variants in ``keys``)."""
    z1, z2 = model["gear.teeth"]
    if effect == "tooth_fault":
        window = str(rng.choice(WINDOWS))
        keys: dict[str, Any] = {"effects.tooth_fault.window": window,
                                "effects.tooth_fault.offset_mesh_periods": float(rng.uniform(-0.3, 0.3))}
        if window == "asymmetric":
            keys["effects.tooth_fault.peak_fraction"] = float(rng.uniform(0.1, 0.4))
        return Cause(effect, {"tooth": int(rng.integers(0, z1)), "depth": float(rng.uniform(0.05, 0.3)),
                              "width_mesh_periods": _log_uniform(rng, 0.3, 3.0)}, keys)
    if effect == "runout":
        return Cause(effect, {"order": int(rng.integers(1, z1 // 2 + 1)), "amplitude": _log_uniform(rng, 2e-6, 1e-4),
                              "phase": float(rng.uniform(-math.pi, math.pi))}, _other_shaft(rng, model, "runout"))
    if effect == "torque_ripple":
        p: dict[str, Any] = {"amplitude": float(rng.uniform(0.01, 0.1)), "phase": float(rng.uniform(-math.pi, math.pi))}
        if rng.uniform() < 0.5:
            p["frequency_hz"] = _log_uniform(rng, 0.5, band_limit_hz(sensor))
        else:
            p["order"] = float(rng.integers(1, z1 // 2 + 1)) if rng.uniform() < 0.3 else float(rng.uniform(0.5, z1 / 2))
        keys = {"effects.torque_ripple.location": str(rng.choice(("pinion", "motor")))} if with_shaft else {}
        return Cause(effect, p, keys)
    if effect == "shaft_compliance":
        return Cause(effect, {"frequency_hz": _log_uniform(rng, 20.0, band_limit_hz(sensor)),
                              "inertia_ratio": _log_uniform(rng, 0.3, 10.0),
                              "damping_ratio": float(rng.uniform(0.01, 0.1))})
    if effect == "mesh_stiffness":
        return Cause(effect, {"scale": _away(rng, 0.7, 1.3, 1.0, 0.05)})
    if effect == "damping":
        return Cause(effect, {"xi": _away(rng, 0.01, 0.2, float(model["mesh.damping_ratio"]), 0.015)})
    if effect == "contact_exponent":
        return Cause(effect, {"n": _away(rng, 1.0, 2.0, float(model["mesh.exponent"]), 0.1)})
    if effect == "half_backlash":
        return Cause(effect, {"scale": _away(rng, 0.9, 1.1, 1.0, 0.03)})
    if effect == "pitch_error":
        return Cause(effect, {"tooth": int(rng.integers(0, z2)), "amplitude": _log_uniform(rng, 3e-6, 3e-5),
                              "width": float(rng.uniform(1.0, 2.0))})
    if effect == "mesh_te":
        scale = float(rng.uniform(1.4, 2.0)) if rng.uniform() < 0.5 else float(rng.uniform(0.0, 0.6))
        return Cause(effect, {"scale": scale, "phase": float(rng.uniform(-0.5, 0.5))})
    if effect == "smoothed_wave":
        eps = float(model.geometry["contact_ratio"])
        return Cause(effect, {"transition": float(rng.uniform(0.4, 1.0)) * min(eps - 1.0, 2.0 - eps)})
    raise ValueError(f"effect {effect!r}: expected one of {', '.join(EFFECTS_AND_NONE + OUTSIDE_DRAWN)}")


def draw_case(seed: int, effect: str | Sequence[str] | None = None, model: Model | None = None,
              variants: bool = True) -> Case:
    """A random case from physical ranges. ``effect``: one name, a sequence of names (several
    causes at once; names of ``OUTSIDE`` too), or None (drawn: none or one catalogue effect).
    ``variants``: the sensor chain is drawn too (else the default white-noise chain)."""
    rng = np.random.default_rng(seed)
    model = model or load_model("chen2014")
    if effect is None:
        effect = str(rng.choice(EFFECTS_AND_NONE))
    names = [effect] if isinstance(effect, str) else list(effect)
    names = [n for n in names if n != "none"]
    if len(set(names)) != len(names):
        raise ValueError(f"effects {names}: each cause at most once")
    sensor = draw_sensor(rng) if variants else SensorChain()
    causes = tuple(draw_cause(rng, n, model, sensor, with_shaft="shaft_compliance" in names) for n in names)
    return Case(seed=seed, causes=causes, sensor=sensor, effect=causes[0].effect if causes else "none")


def make_set(case: Case, out: Path, model: Model | None = None, workers: int | None = None) -> Path:
    """The rig set of a case (its speeds, torques, revolutions and sensor chain). Records the truth's
    contact class per point in ``case.contact_classes``."""
    model = model or load_model("chen2014")
    pts, _ = synth(model, case.speeds_rpm, case.torques_Nm, sensor=case.sensor, revolutions=case.revolutions,
                   seed=case.seed, workers=workers, causes=case.causes)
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


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _truth_area(cause: Cause, model: Model) -> float:
    """Stiffness loss integrated over the window, in mesh periods (depth x width x mean of w)."""
    width = float(cause.params.get("width_mesh_periods", model.geometry["contact_ratio"]))
    window = cause.keys.get("effects.tooth_fault.window", "sin2")
    return float(cause.params["depth"]) * width * WINDOW_MEAN[window]


def _check_tooth_fault(cause: Cause, got: dict[str, Any], model: Model, j: Judgement) -> None:
    if got.get("tooth") != cause.params["tooth"]:
        j.failures.append(f"tooth_fault: tooth {got.get('tooth')} != {cause.params['tooth']}")
    width = got.get("width", got.get("width_mesh_periods", model.geometry["contact_ratio"]))
    window = got.get("window", "sin2")
    if got.get("depth") is None or width is None:
        j.failures.append("tooth_fault: depth or width not reported")
        return
    area = float(got["depth"]) * float(width) * WINDOW_MEAN.get(window, 0.5)
    err = abs(area / _truth_area(cause, model) - 1.0)
    j.parameter_errors["tooth_fault.loss_area"] = err
    if err > AREA_TOL:
        j.failures.append(f"tooth_fault: loss area (depth x width x mean window) {area:.4g}, truth "
                          f"{_truth_area(cause, model):.4g} ({100 * err:.1f} % > {100 * AREA_TOL:g} %)")
    if cause.keys.get("effects.tooth_fault.window", "sin2") == "sin2":  # same form: depth and width themselves
        for k_truth, v_got in (("depth", got["depth"]), ("width_mesh_periods", width)):
            v = float(cause.params.get(k_truth, model.geometry["contact_ratio"]))
            err = abs(float(v_got) / v - 1.0)
            j.parameter_errors[f"tooth_fault.{k_truth}"] = err
            if err > REL_TOL["amplitude"]:
                j.failures.append(f"tooth_fault: {k_truth} {float(v_got):.4g}, truth {v:.4g} ({100 * err:.1f} %)")


def _ripple_at_fitted_location(cause: Cause, case: Case) -> bool:
    default = "motor" if any(c.effect == "shaft_compliance" for c in case.causes) else "pinion"
    return cause.keys.get("effects.torque_ripple.location", default) == default


def _may_be_unidentifiable(cause: Cause, key: str, case: Case) -> bool:
    if cause.effect == "torque_ripple" and key == "frequency_hz":
        longest_s = case.revolutions * 60.0 / min(case.speeds_rpm)
        return float(cause.params[key]) * longest_s < 1.0  # less than one period in the longest record
    return False


def _check_parameters(cause: Cause, got: dict[str, Any], case: Case, model: Model, j: Judgement) -> None:
    e = cause.effect
    if e == "tooth_fault":
        _check_tooth_fault(cause, got, model, j)
        return
    z1, z2 = model["gear.teeth"]
    if e == "runout":
        if got.get("order") != cause.params["order"]:
            j.failures.append(f"runout: order {got.get('order')} != {cause.params['order']}")
        shaft = cause.keys.get("effects.runout.shaft", "pinion")
        if z1 != z2 and got.get("shaft", "pinion") != shaft:  # with z1 = z2 the shafts are indistinguishable
            j.failures.append(f"runout: shaft {got.get('shaft', 'pinion')} != {shaft}")
    compare = [k for k in cause.params if k in REL_TOL and not (e == "runout" and k == "order")]
    if e == "torque_ripple" and not _ripple_at_fitted_location(cause, case):
        compare.remove("amplitude")  # the ripple's transfer differs; its size at the fitted location is not the truth's
    for k in compare:
        v = float(cause.params[k])
        if got.get(k) is None:
            if k in got and _may_be_unidentifiable(cause, k, case):
                continue  # reported as not identifiable, and rightly
            j.failures.append(f"{e}: {k} missing (got {sorted(got)})")
            continue
        err = abs(float(got[k]) / v - 1.0)
        j.parameter_errors[f"{e}.{k}"] = err
        if err > REL_TOL[k]:
            j.failures.append(f"{e}: {k} = {float(got[k]):.5g}, truth {v:.5g} ({100 * err:.2f} % > {100 * REL_TOL[k]:g} %)")
    if "phase" in cause.params and (e != "torque_ripple" or _ripple_at_fitted_location(cause, case)):
        if got.get("phase") is None:
            j.failures.append(f"{e}: phase missing")
        else:
            d = abs(_wrap(float(got["phase"]) - float(cause.params["phase"])))
            j.parameter_errors[f"{e}.phase_rad"] = d
            if d > PHASE_TOL_RAD:
                j.failures.append(f"{e}: phase off by {d:.3f} rad > {PHASE_TOL_RAD}")


def _same_group(a: str, b: str, doc: dict[str, Any]) -> bool:
    return any(a in g and b in g for g in doc.get("indistinguishable") or [])


def _check_half_backlash(case: Case, found: dict[str, dict[str, Any]], j: Judgement) -> None:
    lost = any(c != "no_loss" for c in case.contact_classes)
    named = "backlash" in found and found["backlash"].get("scale") is not None
    if lost and not named:
        j.failures.append("half backlash changed and contact is lost at some point: `backlash` not named")
    if not lost and named:
        j.failures.append("backlash named with a number although contact is never lost (not identifiable)")


def judge(case: Case, doc: dict[str, Any], model: Model | None = None) -> Judgement:
    """The acceptance criteria of issue 11: the right set of causes; tooth and orders exact,
    frequencies within 1 %, scale, xi and n within 5 %, amplitudes (and the inertia ratio, the
    fault's loss area) within 10 %, phases within 0.1 rad; ``complete`` false when a cause outside
    the catalogue is visible; nothing named on a null case."""
    model = model or load_model("chen2014")
    doc = as_v2(doc)
    found = {c["effect"]: dict(c.get("parameters") or {}) for c in doc["causes"]}
    j = Judgement(ok=True, verdict_ok=True, found="+".join(sorted(found)) or doc["verdict"],
                  complete=doc.get("complete"))
    truth = {c.effect: c for c in case.catalogue_causes}
    allowed = set(truth)
    for c in case.outside_causes:
        allowed |= set(OUTSIDE[c.effect].may_appear_as)
    for name, cause in truth.items():
        match = name if name in found else next((f for f in found if _same_group(name, f, doc)), None)
        if match is None:
            j.failures.append(f"{name} not found (found {j.found})")
        elif match == name:
            _check_parameters(cause, found[name], case, model, j)
    for name in found:
        if name not in allowed and not any(_same_group(name, t, doc) for t in truth):
            j.failures.append(f"{name} named, not in the truth ({case.truth_label()})")
    if not case.causes and doc["verdict"] != "none":
        j.failures.append(f"null case: verdict {doc['verdict']} (expected none)")
    for c in case.outside_causes:
        if c.effect == "half_backlash":
            _check_half_backlash(case, found, j)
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
