"""Judging a diagnosis (gearcore-diagnosis/2 JSON) against a validation set's truth.

The truth is one case of a ``truth.json`` in the rig-cases format (``../shared/rig-cases/README.md``;
the hold-out sets of ``bench/validation_holdout.py`` write the same): ``verdict`` (one catalogue
effect, ``a+b`` for several, or ``none``) and ``expected`` (the parameters of the one cause, or
``causes: {effect: {parameter: value}}``; ``optional: {effect: {...}}``, equivalents that may be named
beside the causes). Two keys extend the format for sets whose truth is not all in the catalogue:
``expected.outside`` (names of the causes the catalogue does not hold) with
``expected.may_appear_as`` (catalogue effects a diagnosis may name for them without being wrong),
and ``expected.complete`` (false where the truth's form leaves a residual the catalogue cannot
take, e.g. a fault window of another shape: such a case is not counted for ``complete``).

What counts as right (the rig-cases README, "What counts as right"):

- the set of causes named equals the truth's, the ``optional`` equivalents allowed beside them, and
  a cause the diagnosis lists as indistinguishable from a truth's cause standing for it; a truth
  ``none`` must give the verdict ``none``;
- each listed parameter within: ``tooth`` ±1 modulo the teeth of its shaft, ``order`` ±0.05,
  ``frequency_hz`` 1 %, ``scale`` / ``xi`` / ``n`` within a tenth of the distance from the nominal
  value and at least 0.2 % of the value itself; ``shaft`` equal. An optional cause, when named, is
  judged on its parameters the same way;
- the held-out gain (``gain.heldout``) at least 0.6, except for a ``none`` truth (and a truth with
  no catalogue cause).

``complete`` is judged apart: it is expected where the truth is all in the catalogue and the causes
were found right (and ``expected.complete`` does not say otherwise); a truth with a cause outside
the catalogue must not be called complete.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

#: held-out gain a diagnosis must reach on a set with causes (dimensionless)
MIN_HELDOUT_GAIN = 0.6
#: tolerances of the README: tooth in teeth, order in orders (absolute); frequency relative
TOOTH_TOL = 1
ORDER_TOL = 0.05
FREQUENCY_REL_TOL = 0.01
#: scale / xi / n: a tenth of the distance from the nominal value, at least 0.2 % of the value
DISTANCE_FRACTION = 0.1
VALUE_FLOOR_REL = 0.002
#: the catalogue's effect names (docs/data-format.md §7; fixed by DATA.md)
CATALOGUE_NAMES = ("tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness", "damping",
                   "contact_exponent", "encoder_eccentricity", "backlash")


@dataclass(frozen=True)
class Nominal:
    """The nominal model's numbers the tolerances need."""

    teeth: tuple[int, int] = (61, 61)   #: pinion and gear teeth (dimensionless)
    xi: float = 0.07                    #: nominal mesh damping ratio (dimensionless)
    n: float = 1.5                      #: nominal contact exponent (dimensionless)
    scale: float = 1.0                  #: nominal scale of mesh stiffness and backlash (dimensionless)

    @classmethod
    def of_model(cls, model: Any) -> "Nominal":
        """The nominal numbers of a ``gearcore.model.Model``."""
        z1, z2 = model["gear.teeth"]
        return cls((int(z1), int(z2)), float(model["mesh.damping_ratio"]), float(model["mesh.exponent"]))


@dataclass
class Verdict:
    """The judgement of one diagnosis."""

    right: bool
    reasons: list[str] = field(default_factory=list)   #: why it is wrong (empty when right)
    named: list[dict[str, Any]] = field(default_factory=list)  #: the causes named, effect and parameters
    gain_heldout: float | None = None    #: the diagnosis's gain.heldout (dimensionless)
    complete: bool | None = None         #: what the diagnosis said
    complete_expected: bool | None = None  #: True: complete should be true; False: must be false; None: not judged
    complete_right: bool | None = None   #: complete == complete_expected (None where not judged)

    def as_dict(self) -> dict[str, Any]:
        return {"right": self.right, "reasons": list(self.reasons), "named": self.named,
                "gain_heldout": self.gain_heldout, "complete": self.complete,
                "complete_expected": self.complete_expected, "complete_right": self.complete_right}


def _relative_ok(got: float, want: float, rel: float) -> bool:
    return abs(got - want) <= rel * abs(want)


def parameter_error(name: str, got: Any, want: Any, nominal: Nominal, shaft: str = "pinion") -> str | None:
    """None when parameter ``name`` found as ``got`` is within the README's tolerance of the truth
    ``want``; else the reason. Units: tooth (index), order (shaft orders), frequency_hz (Hz),
    scale / xi / n (dimensionless)."""
    if name not in ("tooth", "order", "frequency_hz", "scale", "xi", "n", "shaft"):
        raise ValueError(f"truth parameter {name!r}: the judge knows tooth, order, frequency_hz, scale, xi, n, shaft")
    if got is None:
        return f"{name} not given (true {want})"
    if name == "shaft":
        return None if str(got) == str(want) else f"shaft {got} (true {want})"
    try:
        g, w = float(got), float(want)
    except (TypeError, ValueError):
        return f"{name} = {got!r} is not a number (true {want})"
    if not math.isfinite(g):
        return f"{name} = {got!r} is not finite (true {want})"
    if name == "tooth":
        teeth = nominal.teeth[1] if shaft == "gear" else nominal.teeth[0]
        d = abs(g - w) % teeth
        return None if min(d, teeth - d) <= TOOTH_TOL + 1e-9 else f"tooth {got:g} (true {want:g}, ±{TOOTH_TOL} of {teeth})"
    if name == "order":
        return None if abs(g - w) <= ORDER_TOL + 1e-12 else f"order {g:.4g} (true {w:g}, ±{ORDER_TOL})"
    if name == "frequency_hz":
        return None if _relative_ok(g, w, FREQUENCY_REL_TOL) else \
            f"frequency_hz {g:.5g} (true {w:.5g}: {100 * (g / w - 1):+.2f} %, ±{100 * FREQUENCY_REL_TOL:g} %)"
    ref = {"scale": nominal.scale, "xi": nominal.xi, "n": nominal.n}[name]   # scale, xi, n
    tol = max(DISTANCE_FRACTION * abs(w - ref), VALUE_FLOOR_REL * abs(w))
    return None if abs(g - w) <= tol * (1 + 1e-12) else \
        f"{name} {g:.6g} (true {w:.6g}, nominal {ref:.6g}: ±{tol:.3g})"


def expected_causes(case: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The catalogue causes a truth case expects, effect -> listed parameters ({} for ``none``)."""
    exp = dict(case.get("expected") or {})
    if "causes" in exp:
        return {k: dict(v or {}) for k, v in exp["causes"].items()}
    verdict = str(case.get("verdict", "none"))
    if verdict == "none" or verdict.startswith("outside"):
        return {}
    if "+" in verdict:
        raise ValueError(f"truth verdict {verdict!r}: several causes need expected.causes")
    return {verdict: {k: v for k, v in exp.items() if k not in ("optional", "outside", "may_appear_as", "complete")}}


def _groups(doc: Mapping[str, Any]) -> list[set[str]]:
    return [set(g) for g in (doc.get("indistinguishable") or []) if isinstance(g, (list, tuple))]


def judge(case: Mapping[str, Any], doc: Mapping[str, Any], nominal: Nominal = Nominal()) -> Verdict:
    """Judge diagnosis ``doc`` (gearcore-diagnosis/2, as a dict) against truth ``case`` (one entry
    of a truth.json's ``cases``) by the rules in this module's docstring."""
    exp = dict(case.get("expected") or {})
    truth = expected_causes(case)
    optional = {k: dict(v or {}) for k, v in (exp.get("optional") or {}).items()}
    outside = list(exp.get("outside") or [])
    may_appear = set(exp.get("may_appear_as") or [])
    causes = [c for c in (doc.get("causes") or []) if isinstance(c, Mapping) and "effect" in c]
    named = [{"effect": c["effect"], "parameters": dict(c.get("parameters") or {})} for c in causes]
    gain = (doc.get("gain") or {}).get("heldout")
    v = Verdict(right=True, named=named, gain_heldout=None if gain is None else float(gain),
                complete=doc.get("complete"))
    verdict = doc.get("verdict")
    groups = _groups(doc)

    def stands_for(found: str, true: str) -> bool:
        return any(found in g and true in g for g in groups)

    used: set[int] = set()
    for name, params in truth.items():
        idx = next((i for i, c in enumerate(named) if i not in used and c["effect"] == name), None)
        if idx is None:
            idx = next((i for i, c in enumerate(named) if i not in used and stands_for(c["effect"], name)), None)
        if idx is None:
            v.reasons.append(f"{name} not named")
            continue
        used.add(idx)
        got = named[idx]["parameters"]
        shaft = str(params.get("shaft", got.get("shaft", "pinion")))
        for p, want in params.items():
            if named[idx]["effect"] != name and p not in got:
                continue   # a lookalike standing for the truth: judged on the parameters it shares
            err = parameter_error(p, got.get(p), want, nominal, shaft)
            if err:
                v.reasons.append(f"{name}: {err}")
    for i, c in enumerate(named):
        if i in used:
            continue
        if c["effect"] in optional:
            for p, want in optional[c["effect"]].items():
                err = parameter_error(p, c["parameters"].get(p), want, nominal,
                                      str(c["parameters"].get("shaft", "pinion")))
                if err:
                    v.reasons.append(f"optional {c['effect']}: {err}")
        elif c["effect"] in may_appear:
            pass
        elif c["effect"] in truth:
            v.reasons.append(f"{c['effect']} named twice")
        else:
            truth_text = "+".join(truth) or ("outside:" + "+".join(outside) if outside else "none")
            v.reasons.append(f"{c['effect']} named, not in the truth ({truth_text})")
    if not truth and not outside and verdict != "none":
        v.reasons.append(f"verdict {verdict} (truth none)")
    if truth:
        if v.gain_heldout is None or not v.gain_heldout >= MIN_HELDOUT_GAIN:
            v.reasons.append(f"held-out gain {v.gain_heldout if v.gain_heldout is None else round(v.gain_heldout, 3)}"
                             f" < {MIN_HELDOUT_GAIN}")
    v.right = not v.reasons
    if outside:
        v.complete_expected = False
    elif exp.get("complete") is False:
        v.complete_expected = None
    elif v.right:
        v.complete_expected = True
    if v.complete_expected is not None:
        v.complete_right = bool(v.complete) == v.complete_expected
    return v


def load_truth(path: Path) -> dict[str, Any]:
    """A truth.json (rig-cases format): {"cases": {name: case}, ...}; ValueError naming the file."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: expected a truth.json in the rig-cases format ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("cases"), dict):
        raise ValueError(f"{path}: expected an object with 'cases': {{name: {{verdict, expected}}}}")
    return doc
