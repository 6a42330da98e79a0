"""Hidden-effect cases for testing the diagnosis: draw an effect of the catalogue (or none) with
parameters from the ranges the acceptance tests use, synthesize a rig set, and judge a diagnosis
against the truth. Used by ``tests/python/test_diagnose.py`` and ``bench/diagnosis_suite.py``.

Draws keep a margin from the nominal model for the calibration effects (|scale - 1| >= 0.05,
|xi - xi0| >= 0.015, |n - n0| >= 0.1): closer than that the data are, within the noise, the
nominal model, and ``none`` is the right answer.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gearcore.model import Model, load_model
from gearcore.synth import SensorChain, synth, write_synth

EFFECTS_AND_NONE = ("none", "tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness",
                    "damping", "contact_exponent")
SPEEDS_RPM = tuple(np.linspace(400.0, 2800.0, 9))
TORQUES_NM = (500.0, 5000.0)


@dataclass
class Case:
    effect: str
    params: dict[str, Any]
    seed: int
    label: str = ""

    def describe(self) -> str:
        p = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.params.items())
        return f"{self.effect}({p}) seed={self.seed}"


def _away(rng: np.random.Generator, lo: float, hi: float, centre: float, margin: float) -> float:
    while True:
        x = float(rng.uniform(lo, hi))
        if abs(x - centre) >= margin:
            return x


def draw_case(seed: int, effect: str | None = None, model: Model | None = None) -> Case:
    """A random case (the effect too, unless given) from the acceptance ranges."""
    rng = np.random.default_rng(seed)
    model = model or load_model("chen2014")
    effect = effect or str(rng.choice(EFFECTS_AND_NONE))
    if effect == "none":
        p: dict[str, Any] = {}
    elif effect == "tooth_fault":
        p = {"tooth": int(rng.integers(0, model["gear.teeth"][0])), "depth": float(rng.uniform(0.05, 0.3))}
    elif effect == "runout":
        p = {"order": int(rng.integers(1, 7)), "amplitude": float(math.exp(rng.uniform(math.log(5e-6), math.log(1e-4)))),
             "phase": float(rng.uniform(-math.pi, math.pi))}
    elif effect == "torque_ripple":
        p = {"amplitude": float(rng.uniform(0.01, 0.1)), "phase": float(rng.uniform(-math.pi, math.pi))}
        if rng.uniform() < 0.5:
            p["frequency_hz"] = float(math.exp(rng.uniform(math.log(5.0), math.log(500.0))))
        else:
            p["order"] = float(rng.integers(1, 11)) if rng.uniform() < 0.4 else float(rng.uniform(0.5, 10.0))
    elif effect == "shaft_compliance":
        p = {"frequency_hz": float(math.exp(rng.uniform(math.log(200.0), math.log(2000.0)))),
             "inertia_ratio": float(math.exp(rng.uniform(math.log(0.5), math.log(5.0))))}
    elif effect == "mesh_stiffness":
        p = {"scale": _away(rng, 0.8, 1.2, 1.0, 0.05)}
    elif effect == "damping":
        p = {"xi": _away(rng, 0.03, 0.12, float(model["mesh.damping_ratio"]), 0.015)}
    elif effect == "contact_exponent":
        p = {"n": _away(rng, 1.0, 1.8, float(model["mesh.exponent"]), 0.1)}
    else:
        raise ValueError(f"effect {effect!r}: expected one of {', '.join(EFFECTS_AND_NONE)}")
    return Case(effect, p, seed)


def make_set(case: Case, out: Path, model: Model | None = None, noise_rad: float = 2e-7, fs_hz: float = 25600.0,
             revolutions: int = 2, workers: int | None = None) -> Path:
    """The rig set of a case: 9 speeds 400-2800 rpm at 500 and 5000 N m, 2 revolutions, 25.6 kHz."""
    model = model or load_model("chen2014")
    pts, _ = synth(model, SPEEDS_RPM, TORQUES_NM, None if case.effect == "none" else case.effect, case.params,
                   SensorChain(fs_hz=fs_hz, noise_rad=noise_rad), revolutions=revolutions, seed=case.seed,
                   workers=workers)
    return write_synth(out, model, pts, description="hidden-effect case", overwrite=True)


@dataclass
class Judgement:
    ok: bool
    verdict_ok: bool
    parameter_errors: dict[str, float] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)


def judge(case: Case, doc: dict[str, Any]) -> Judgement:
    """The acceptance criteria: the right verdict; the tooth index and runout order exact;
    frequencies and orders within 1 %; scale, xi and n within 5 %; held-out gain >= 0.8."""
    j = Judgement(ok=True, verdict_ok=doc["verdict"] == case.effect)
    if not j.verdict_ok:
        j.failures.append(f"verdict {doc['verdict']} != {case.effect}")
    if case.effect == "none" or not j.verdict_ok:
        j.ok = j.verdict_ok
        return j
    got = doc["parameters"]
    exact = {"tooth", "order"} if case.effect != "torque_ripple" else set()
    rel = {"frequency_hz": 0.01, "order": 0.01, "scale": 0.05, "xi": 0.05, "n": 0.05}
    for k, v in case.params.items():
        if k in exact:
            if got.get(k) != v:
                j.failures.append(f"{k} = {got.get(k)} != {v}")
            continue
        if k not in rel:
            continue
        if k not in got:
            j.failures.append(f"{k} missing (got {sorted(got)})")
            continue
        err = abs(got[k] / v - 1.0)
        j.parameter_errors[k] = err
        if err > rel[k]:
            j.failures.append(f"{k} = {got[k]:.5g}, truth {v:.5g} ({100 * err:.2f} % > {100 * rel[k]:g} %)")
    if doc["gain"]["heldout"] < 0.8:
        j.failures.append(f"held-out gain {doc['gain']['heldout']:.3f} < 0.8")
    j.ok = not j.failures
    return j
