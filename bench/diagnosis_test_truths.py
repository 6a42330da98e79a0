"""The diagnosis CI tests' truths of another form: each CI test's truth of
another form diagnosed as its test does, one row per truth (the verdict, the causes, `complete`, the
level left, the lines refused, the simulations). The CI tests assert bounds on these; this prints
the numbers themselves.

    .venv/bin/python bench/diagnosis_test_truths.py                  # every truth
    .venv/bin/python bench/diagnosis_test_truths.py --only damping,ripple_47
    .venv/bin/python bench/diagnosis_test_truths.py --forms-screen 13  # --forms case 13: the screen's gains at its second step

Copied into a checkout of an earlier commit, the truths that code can make give its "before"
figures (the encoder truth on 5046eb2: order 5 alone, not complete).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests" / "python"), str(ROOT / "tests"), str(ROOT / "bench")]

from diagnosis_cases import make_set  # noqa: E402
from gearcore.diagnosis import diagnose  # noqa: E402
from gearcore.synth import Cause  # noqa: E402

RAMPS = "mesh.stiffness_wave"


def _ramps(transition: float) -> dict[str, Any]:
    return {RAMPS: "smoothed", "mesh.transition_mesh_periods": transition}


def _law(key: str, a: float, rpm: float) -> Any:
    from gearcore.synth import OperatingPointLaw   # (here: the encoder truth runs on code without it too)
    return OperatingPointLaw(key, reference_rpm=rpm, speed_exponent=a)


def _second(a: float):
    def make(out: Path) -> tuple[Path, dict[str, Any]]:
        ripple = Cause("torque_ripple", {"frequency_hz": 16.67, "amplitude": 0.038, "phase": 1.6},
                       point_keys=_law("effects.torque_ripple.amplitude", a, 1800.0))
        return make_set(out, speeds=(1000.0, 1600.0, 2200.0, 2800.0), causes=[("contact_exponent", {"n": 1.372})],
                        truth_causes=[ripple]), {"workers": 2}
    return make


def _stiffness(transition: float):
    return lambda out: (make_set(out, causes=[("mesh_stiffness", {"scale": 1.25})], speeds=(1000.0, 1900.0),
                                 keys=_ramps(transition)), {"effects": "mesh_stiffness,contact_exponent"})


def _mesh_te(out):
    from test_diagnosis_select import _mesh_te_keys
    return make_set(out, keys=_mesh_te_keys(1.6, 0.3), speeds=(900.0, 1500.0, 2100.0), torques=(500.0, 5000.0)), {"workers": 2}


def _gear_table(order: int, amplitude: float, phase: float) -> dict[str, Any]:
    h, ph = [0.0] * order, [0.0] * order
    h[-1], ph[-1] = amplitude, phase
    return {"te.gear_orders_rad": h, "te.gear_phases_rad": ph}


#: name -> (the test whose truth it is, out folder -> (set, diagnose's keyword arguments))
TRUTHS: dict[str, tuple[str, Callable[[Path], tuple[Path, dict[str, Any]]]]] = {
    "encoder_5_10": ("test_diagnosis_fit.py::test_encoder_error_costs_no_simulation", lambda out: (make_set(
        out, speeds=(700.0, 1300.0, 1900.0), seed=3,
        measurement_term=lambda th: 3e-6 * np.sin(5 * th + 0.4) + 6e-7 * np.sin(10 * th - 1.1)),
        {"effects": ["encoder_eccentricity"]})),
    "ripple_encoder_2_1": ("test_diagnosis_refit.py::test_a_ripple_and_an_encoder_error_on_one_line_…", lambda out: (make_set(
        out, [("torque_ripple", {"order": 2.0, "amplitude": 0.03, "phase": 0.4})], torques=(500.0, 5000.0),
        measurement_term=lambda th: 1e-5 * np.sin(2 * th - 1.0) + 4e-6 * np.sin(th + 0.5)),
        {"effects": ["torque_ripple", "encoder_eccentricity", "runout"]})),
    "runout_3_6": ("test_diagnosis_cases.py::test_runout_told_from_an_encoder_error", lambda out: (make_set(
        out, [("runout", {"order": 3, "amplitude": 2e-5, "phase": 0.7})], _gear_table(6, 4e-6, -0.5),
        speeds=(700.0, 1000.0, 1300.0)), {"effects": ["runout", "encoder_eccentricity"]})),
    "damping": ("test_diagnosis_cases.py::test_calibration_damping", lambda out: (make_set(
        out, speeds=(1900.0, 2200.0, 2500.0, 2800.0),
        truth_causes=[Cause("damping", {"xi": 0.09}, point_keys=_law("mesh.damping_ratio", 0.3, 2350.0))]),
        {"effects": ["damping", "contact_exponent"]})),
    "chaotic_damping": ("test_diagnosis_aperiodic.py::test_a_chaotic_record_…", lambda out: (make_set(
        out, speeds=(440.0, 1000.0, 1300.0, 2000.0), torques=(500.0,),
        truth_causes=[Cause("damping", {"xi": 0.008}, point_keys=_law("mesh.damping_ratio", 0.2, 1000.0))]),
        {"workers": 2})),
    "ripple_47": ("test_diagnosis_cases.py::test_torque_ripple_off_any_grid", lambda out: (make_set(
        out, truth_causes=[Cause("torque_ripple", {"frequency_hz": 47.3, "amplitude": 0.04, "phase": 0.3},
                                 point_keys=_law("effects.torque_ripple.amplitude", 0.2, 1600.0))]),
        {"effects": ["torque_ripple", "runout"]})),
    "ripple_8090": ("test_diagnosis_sidebands.py::test_ripple_above_the_band_is_found", lambda out: (make_set(
        out, speeds=(900.0, 1500.0, 2100.0),
        truth_causes=[Cause("torque_ripple", {"frequency_hz": 8090.0, "amplitude": 0.05, "phase": 0.4},
                            point_keys=_law("effects.torque_ripple.amplitude", 0.2, 1500.0))]),
        {"effects": ["torque_ripple", "runout"], "workers": 2})),
    "second_015": ("(the same at rpm^0.15, an earlier truth of that test)", _second(0.15)),
    "second_030": ("test_diagnosis_select.py::test_second_cause_found_from_the_remaining_line", _second(0.3)),
    "stiffness_005": ("test_diagnosis_calibrations.py::test_stiffness_25_percent_high_…", _stiffness(0.05)),
    "stiffness_010": ("(the same at ramps of 0.1: README)", _stiffness(0.1)),
    "narrow_window": ("test_diagnosis_fault_window.py::test_narrow_shifted_sin2_window", lambda out: (make_set(
        out, [("tooth_fault", {"tooth": 12, "depth": 0.24, "width": 0.68, "offset": -0.14})],
        {"effects.tooth_fault.window": "asymmetric", "effects.tooth_fault.peak_fraction": 0.35}),
        {"effects": ["tooth_fault", "mesh_stiffness"]})),
    "one_point": ("test_diagnosis_cases.py::test_one_operating_point_held_out_on_revolutions", lambda out: (make_set(
        out, [("tooth_fault", {"tooth": 12, "depth": 0.15})], {"effects.tooth_fault.window": "triangular"},
        speeds=(1300.0,), revolutions=4), {"effects": ["tooth_fault", "mesh_stiffness"]})),
    "mesh_te": ("test_diagnosis_select.py::test_mesh_te_error_outside_the_catalogue_is_not_named", _mesh_te),
    "rig_oval_gear": ("test_diagnosis_angles.py::test_fixed_scale_gives_gear_once_per_rev", lambda out: _rig(out)),
    "rig_oval_gear_round_disc": ("(the same with the pinion's disc out of round, 0.3 mrad at order 2: README)",
                                 lambda out: _rig(out, disc=((2, 3e-4, -0.8),))),
}


def _rig(out: Path, disc: tuple = ()) -> tuple[Path, dict[str, Any]]:
    """The encoder rig's corrected one-point set with the oval gear of test_diagnosis_angles."""
    from dataclasses import replace
    from gearcore.synth.angles import OVAL_GEAR, RIG_PINION, encoder_rig_set

    return encoder_rig_set(out, corrected=True, gear_side_harmonics=OVAL_GEAR,
                           pinion=replace(RIG_PINION, harmonics=disc)).path, {}


def _rounded(p: dict[str, Any]) -> dict[str, Any]:
    return {k: (float(f"{v:.4g}") if isinstance(v, float) else v) for k, v in p.items()}


def run_truth(name: str, tmp: Path) -> dict[str, Any]:
    test, make = TRUTHS[name]
    path, kw = make(tmp / name)
    d = diagnose(path, **kw)
    doc = json.loads(d.to_json())
    return {"truth": name, "test": test, "verdict": d.verdict, "complete": d.complete,
            "causes": [(c["effect"], _rounded(c["parameters"])) for c in d.causes],
            "level_nominal": round(d.level["nominal"], 3), "level_left": round(d.level["extended"], 3),
            "cannot_belong": [(c["effect"], round(c["line_left"], 4), c.get("mesh_harmonic"), _rounded(c["parameters"]))
                              for c in doc["details"]["cannot_belong"]],
            "indistinguishable": d.indistinguishable, "simulations": d.simulations, "points": d.points}


def angles_two_speeds(tmp: Path) -> dict[str, Any]:
    """test_diagnosis_angles.py::test_two_speeds_tooth_fault_and_gear_runout: the loss area's error."""
    from gearcore.synth.angles import encoder_rig_set, rig_model
    from support.hidden_effects import _loss_moments

    truth = rig_model({"effects.tooth_fault.tooth": 4, "effects.tooth_fault.depth": 0.5,
                       "effects.tooth_fault.window": "triangular"})
    s = encoder_rig_set(tmp / "two", corrected=True, rpm=[300.0, 450.0], model=truth, nominal_model=rig_model(),
                        torque=250.0, latch_hz=50_000.0)
    d = diagnose(s.path, effects=["tooth_fault", "runout", "encoder_eccentricity", "mesh_stiffness"])
    eps = float(rig_model().geometry["contact_ratio"])
    f = next(c["parameters"] for c in d.causes if c["effect"] == "tooth_fault")
    area = _loss_moments(f["depth"], f.get("width", eps), f.get("offset", 0.0), "sin2", 0.2)[0]
    return {"truth": "angles_two_speeds", "complete": d.complete, "causes": [(c["effect"], _rounded(c["parameters"]))
                                                                           for c in d.causes],
            "loss_area_error": round(area / _loss_moments(0.5, eps, 0.0, "triangular", 0.2)[0] - 1.0, 4)}


def lookalike_under_ramps(tmp: Path) -> dict[str, Any]:
    """test_diagnosis_refit.py::test_lookalikes_are_not_told_apart_…: the two held-out chi2."""
    from diagnosis_cases import make_set as mk
    from gearcore.diagnosis.fit import Cause as FitCause
    from gearcore.diagnosis.registry import spec
    import test_diagnosis_refit as refit

    keys = {"effects.runout.shaft": "gear", **_ramps(0.03)}
    path = mk(tmp / "l", [("contact_exponent", {"n": 1.3}), ("runout", refit.ONCE)], keys, torques=(500.0, 5000.0))
    run = refit._run(path)
    causes = refit._as_encoder_first(run)
    alt = run.refit_jointly([FitCause(spec("runout"), dict(refit.ONCE, shaft="gear")), causes[1]])
    return {"truth": "lookalike_under_ramps", "encoder_heldout_chi2": round(run.p.score(causes, heldout=True).chi2),
            "runout_heldout_chi2": round(run.p.score(alt, heldout=True).chi2)}


def lookalike_oval_gear(tmp: Path) -> dict[str, Any]:
    """test_diagnosis_refit.py::test_a_gear_runout_named_as_its_encoder_is_replaced_…: the swap with
    the gear oval by 5 % and by 20 % (its second harmonic over its once-per-rev)."""
    from diagnosis_cases import make_set as mk
    import test_diagnosis_refit as refit

    out: dict[str, Any] = {"truth": "lookalike_oval_gear"}
    for share in (0.05, 0.20):
        path = mk(tmp / f"oval{share}", [("contact_exponent", {"n": 1.3}), ("runout", refit.ONCE)],
                  refit._oval_gear(share * refit.ONCE["amplitude"]), torques=(500.0, 5000.0))
        run = refit._run(path)
        causes = refit._as_encoder_first(run)
        before = run.p.score(causes, heldout=True).chi2
        after = run.lookalikes_again(causes)
        out[f"oval_{share:.2f}"] = {"causes": [(c.name, _rounded(c.params)) for c in after],
                                     "heldout_chi2": [round(before), round(run.p.score(after, heldout=True).chi2)],
                                     "indistinguishable": run.indistinguishable}
    return out


def forms_screen(i: int) -> dict[str, Any]:
    """The --forms suite case ``i``: each harmonic start's share of the screen's chi2 at the second step."""
    import diagnosis_suite as ds
    from gearcore.diagnosis import select
    from support.hidden_effects import draw_case, make_set as case_set

    kind, names = ds.plan(64, 2026)[i - len(ds.HARD_CASES)]
    case = draw_case(2026 * 1000 + i - len(ds.HARD_CASES), names, forms=True)
    shares: list[list[Any]] = []
    step = select._Run.step

    def recording(self, causes):
        out = step(self, causes)
        shares.append([(c.name, c.params.get("order"), round(1.0 - chi / self.screen_chi0, 5))
                       for chi, c in self.scored if c.spec.harmonic][:12])
        return out
    select._Run.step = recording
    try:
        diagnose(case_set(case, Path(tempfile.mkdtemp()) / "case"))
    finally:
        select._Run.step = step
    return {"forms_case": i, "case": case.describe(), "screen_shares_by_step": shares}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help=f"comma-separated truths (default all, and the angles and lookalike figures): "
                                   f"{', '.join(TRUTHS)}, angles_two_speeds, lookalike_under_ramps, lookalike_oval_gear")
    ap.add_argument("--forms-screen", type=int, default=None, help="a --forms suite case index (with the hard cases first)")
    a = ap.parse_args(argv)
    if a.forms_screen is not None:
        print(json.dumps(forms_screen(a.forms_screen)))
        return 0
    names = a.only.split(",") if a.only else list(TRUTHS)
    extra = {f.__name__: f for f in (angles_two_speeds, lookalike_under_ramps, lookalike_oval_gear)}
    bad = [n for n in names if n not in TRUTHS and n not in extra]
    if bad:
        ap.error(f"--only: unknown truth(s) {', '.join(bad)}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in names:
            print(json.dumps(run_truth(n, Path(tmp)) if n in TRUTHS else extra[n](Path(tmp)), default=str), flush=True)
        if not a.only:
            for f in extra.values():
                print(json.dumps(f(Path(tmp)), default=str), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
