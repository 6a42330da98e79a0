"""The validation judge (gearcore.synth.judge) on hand-made diagnosis JSONs: the rig-cases README's rules."""
from __future__ import annotations

import json

import pytest

from gearcore.synth.judge import Nominal, judge, load_truth, parameter_error

P1 = {"verdict": "tooth_fault", "rig_truth": {"fault": [0.09, 12, 1.3]}, "expected": {"tooth": 12}}
P4 = {"verdict": "mesh_stiffness", "rig_truth": {"k0_scale": 1.1},
      "expected": {"scale": 1.1, "optional": {"damping": {"xi": 0.06674238124719147}}}}
P5 = {"verdict": "none", "rig_truth": {}, "expected": {}}
P9 = {"verdict": "runout+torque_ripple", "expected": {"causes": {"runout": {"order": 5},
                                                               "torque_ripple": {"frequency_hz": 44.4}}}}


def doc(*causes: tuple[str, dict], gain: float = 0.9, complete: bool = True, verdict: str | None = None,
        indistinguishable: list | None = None) -> dict:
    cs = [{"effect": e, "parameters": p, "heldout_gain": 0.5} for e, p in causes]
    return {"format": "gearcore-diagnosis/2", "verdict": verdict or (cs[0]["effect"] if cs else "none"),
            "parameters": cs[0]["parameters"] if cs else {}, "gain": {"fit": gain, "heldout": gain},
            "causes": cs, "complete": complete, "indistinguishable": indistinguishable or []}


def test_right_tooth_fault_and_complete_expected():
    v = judge(P1, doc(("tooth_fault", {"tooth": 12, "depth": 0.09, "width": 1.3})))
    assert v.right and not v.reasons
    assert v.complete_expected is True and v.complete_right is True


def test_tooth_within_one_modulo_the_teeth():
    assert judge(P1, doc(("tooth_fault", {"tooth": 13}))).right
    edge = {"verdict": "tooth_fault", "expected": {"tooth": 0}}
    assert judge(edge, doc(("tooth_fault", {"tooth": 60}))).right          # 60 is next to 0 of 61 teeth
    assert not judge(edge, doc(("tooth_fault", {"tooth": 59}))).right


def test_wrong_tooth():
    v = judge(P1, doc(("tooth_fault", {"tooth": 14, "depth": 0.09})))
    assert not v.right
    assert any("tooth 14" in r for r in v.reasons)
    assert v.complete_expected is None   # found wrong: complete is not judged


def test_frequency_two_percent_off_is_wrong_and_half_percent_right():
    case = {"verdict": "torque_ripple", "expected": {"frequency_hz": 53.3}}
    assert not judge(case, doc(("torque_ripple", {"frequency_hz": 53.3 * 1.02, "amplitude": 0.03}))).right
    assert judge(case, doc(("torque_ripple", {"frequency_hz": 53.3 * 1.005, "amplitude": 0.03}))).right


def test_optional_may_be_missing_or_present_but_judged():
    assert judge(P4, doc(("mesh_stiffness", {"scale": 1.102}))).right    # missing optional: right
    assert judge(P4, doc(("mesh_stiffness", {"scale": 1.1}), ("damping", {"xi": 0.0668}))).right
    wrong_xi = judge(P4, doc(("mesh_stiffness", {"scale": 1.1}), ("damping", {"xi": 0.075})))
    assert not wrong_xi.right and "optional damping" in wrong_xi.reasons[0]


def test_scale_tolerance_is_a_tenth_of_the_distance_from_nominal():
    # 1.1: distance 0.1 from nominal, tolerance 0.01
    assert parameter_error("scale", 1.109, 1.1, Nominal()) is None
    assert parameter_error("scale", 1.112, 1.1, Nominal()) is not None
    # xi 0.09 against 0.07: tolerance 0.002; at least 0.2 % of the value near the nominal
    assert parameter_error("xi", 0.0919, 0.09, Nominal()) is None
    assert parameter_error("xi", 0.0921, 0.09, Nominal()) is not None
    assert parameter_error("scale", 1.0019, 1.0001, Nominal()) is None  # floor 0.2 % of 1.0001
    assert parameter_error("order", 3.04, 3, Nominal()) is None
    assert parameter_error("order", 3.06, 3, Nominal()) is not None


def test_none_vs_unexplained():
    assert judge(P5, doc()).right
    v = judge(P5, doc(verdict="unexplained", complete=False, gain=0.0))
    assert not v.right and "verdict unexplained" in v.reasons[0]
    named = judge(P5, doc(("mesh_stiffness", {"scale": 1.01})))
    assert not named.right and "not in the truth" in named.reasons[0]
    # a cause-bearing truth diagnosed unexplained: not named and no gain
    u = judge(P1, doc(verdict="unexplained", complete=False, gain=0.0))
    assert not u.right and any("not named" in r for r in u.reasons)


def test_heldout_gain_threshold():
    v = judge(P1, doc(("tooth_fault", {"tooth": 12}), gain=0.55))
    assert not v.right and "held-out gain" in v.reasons[0]


def test_two_causes_and_an_extra_one():
    good = doc(("runout", {"order": 5.0}), ("torque_ripple", {"frequency_hz": 44.39}))
    assert judge(P9, good).right
    missing = judge(P9, doc(("runout", {"order": 5.0})))
    assert not missing.right and "torque_ripple not named" in missing.reasons
    extra = judge(P9, doc(("runout", {"order": 5.0}), ("torque_ripple", {"frequency_hz": 44.4}),
                          ("damping", {"xi": 0.08})))
    assert not extra.right and "damping named" in extra.reasons[0]


def test_indistinguishable_lookalike_stands_for_the_truth():
    case = {"verdict": "runout", "expected": {"order": 3}}
    d = doc(("encoder_eccentricity", {"shaft": "pinion", "order": 3.0}),
            indistinguishable=[["runout", "encoder_eccentricity"]])
    assert judge(case, d).right
    d_no_group = doc(("encoder_eccentricity", {"shaft": "pinion", "order": 3.0}))
    assert not judge(case, d_no_group).right


def test_outside_catalogue_truth_must_not_be_complete():
    case = {"verdict": "outside:hysteretic_shaft", "expected": {"outside": ["hysteretic_shaft"],
                                                                 "may_appear_as": ["shaft_compliance"]}}
    v = judge(case, doc(("shaft_compliance", {"frequency_hz": 800.0}), complete=True))
    assert v.right and v.complete_expected is False and v.complete_right is False
    v2 = judge(case, doc(verdict="unexplained", complete=False, gain=0.0))
    assert v2.right and v2.complete_right is True


def test_gear_side_tooth_uses_the_gear_teeth():
    case = {"verdict": "tooth_fault", "expected": {"tooth": 40, "shaft": "gear"}}
    nominal = Nominal(teeth=(23, 41))
    assert judge(case, doc(("tooth_fault", {"tooth": 0, "shaft": "gear"})), nominal).right   # 40 next to 0 of 41
    assert not judge(case, doc(("tooth_fault", {"tooth": 40, "shaft": "pinion"})), nominal).right


def test_load_truth_names_the_file(tmp_path):
    bad = tmp_path / "truth.json"
    bad.write_text(json.dumps({"points": {}}))
    with pytest.raises(ValueError, match="truth.json"):
        load_truth(bad)
    with pytest.raises(ValueError, match="judge knows"):
        judge({"verdict": "tooth_fault", "expected": {"colour": 1}}, doc(("tooth_fault", {"tooth": 1})))
