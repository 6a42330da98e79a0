"""The forward selection's verdicts (gearcore.diagnosis.select): a line the catalogue cannot make
is not named as a catalogue cause, and a second cause seen only through the line it leaves is
found. The truths come through the rig chain of diagnosis_cases (speed error, drift, coloured
noise) and differ in form from what the diagnosis fits: a static-TE error, which no effect makes,
and a ripple whose amplitude follows the speed, where the fitted one has one amplitude."""
from __future__ import annotations

import json

import gearcore
import pytest
from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose
from gearcore.diagnosis.select import line_hz
from gearcore.diagnosis.fit import Cause
from gearcore.diagnosis.registry import spec


def _mesh_te_keys(scale: float, phase: float) -> dict:
    """The static TE's first mesh harmonic scaled and shifted: outside the catalogue (no effect
    changes the mesh-order static TE; a torque ripple at the mesh order only resembles it, and its
    response grows with the load where the TE's does not)."""
    m = gearcore.load_model("chen2014")
    h, ph = list(m["te.mesh_orders_rad"]), list(m["te.mesh_phases_rad"])
    h[0] *= scale
    ph[0] += phase
    return {"te.mesh_orders_rad": h, "te.mesh_phases_rad": ph}


def test_line_hz_of_harmonic_causes():
    m = gearcore.load_model("chen2014")
    ripple_hz = Cause(spec("torque_ripple"), {"frequency_hz": 47.3, "amplitude": 0.01, "phase": 0.0})
    ripple_order = Cause(spec("torque_ripple"), {"order": 2.5, "amplitude": 0.01, "phase": 0.0})
    runout_gear = Cause(spec("runout"), {"order": 3, "amplitude": 1e-6, "phase": 0.0, "shaft": "gear"})
    damping = Cause(spec("damping"), {"xi": 0.08})
    z1, z2 = (int(z) for z in m["gear.teeth"])
    assert line_hz(ripple_hz, m, 1200.0) == 47.3
    assert line_hz(ripple_order, m, 1200.0) == pytest.approx(2.5 * 20.0)
    assert line_hz(runout_gear, m, 1200.0) == pytest.approx(3 * 20.0 * z1 / z2)
    assert line_hz(damping, m, 1200.0) is None


def test_a_refusal_is_reported_once():
    """A refusal made twice by the same line check (the same fit) is listed once (the --forms suite's
    #13 and #39 listed a ripple's and an encoder's refusal twice each); other fits stay."""
    from gearcore.diagnosis.result import _cannot_belong, _unique
    from gearcore.diagnosis.select import LineCheck

    ripple = LineCheck("torque_ripple", {"order": 24.3, "amplitude": 0.06, "phase": 2.0}, 277.0, 1000.0, 3, "p.csv", 10.0)
    other = LineCheck("torque_ripple", {"order": 24.3, "amplitude": 0.05, "phase": 2.0}, 300.0, 1000.0, 3, "p.csv", 10.0)
    listed = _unique([_cannot_belong(c) for c in (ripple, ripple, other)])
    assert [e["parameters"]["amplitude"] for e in listed] == [0.06, 0.05]
    assert listed[0]["line_left"] == pytest.approx(0.277)


def test_a_ripple_locked_to_a_mesh_harmonic_is_not_named(tmp_path):
    """Stiffness steps as ramps (0.03 mesh period) under a stiffness 25 % high: the stiffness found,
    what the ramps leave at the second mesh harmonic is the mesh's own line. A ripple there takes
    some of it, but is not named (suite --forms #60 named a 0.2 % ripple at order 122); one at a
    pinion order off the mesh harmonics is judged by the line check as before."""
    from diagnosis_cases import diagnosis_problem
    from gearcore.diagnosis import select

    path = make_set(tmp_path / "s", causes=[("mesh_stiffness", {"scale": 1.25})], speeds=(1000.0, 1900.0),
                    keys={"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": 0.03})
    run = select._Run(diagnosis_problem(path), [spec("mesh_stiffness"), spec("torque_ripple")], None)
    stiffness = Cause(spec("mesh_stiffness"), {"scale": 1.25})
    ripple = Cause(spec("torque_ripple"), {"order": 122.01, "amplitude": 0.002, "phase": 0.0, "location": "pinion"})
    assert select._mesh_harmonic_of(run.p.model, ripple) == 2
    near = ripple.copy({**ripple.params, "order": 121.8})
    assert select._mesh_harmonic_of(run.p.model, near) is None
    assert select._mesh_harmonic_of(run.p.model, near, revolutions=2.0) == 2   # within half a bin of 2 revolutions
    assert select._mesh_harmonic_of(run.p.model, ripple.copy({**ripple.params, "order": 121.7}), revolutions=2.0) is None
    assert not run.belongs([stiffness], ripple)
    (check,) = run.cannot_belong
    assert check.mesh_harmonic == 2
    # nor does it come in as a lookalike at the end (lookalikes_again: the --forms probe #66 with
    # an isolated-line experiment named a 6 % ripple at order 60.88 that way): the encoder error
    # named at its step stays, though the ripple in its place takes the held-out chi2 down
    from gearcore.diagnosis.result import StepRecord

    encoder = {"order": 4, "amplitude": 1e-9, "phase": 0.0}
    run.cannot_belong = []
    run.steps = [StepRecord(1, [("encoder_eccentricity", dict(encoder), 0.01, 0.01, 1e6),
                                ("torque_ripple", dict(ripple.params), 0.01, 0.01, 1e6)])]
    run.indistinguishable = [["encoder_eccentricity", "torque_ripple"]]
    causes = [stiffness, Cause(spec("encoder_eccentricity"), dict(encoder))]
    assert [c.name for c in run.lookalikes_again(causes)] == ["mesh_stiffness", "encoder_eccentricity"]
    assert run.indistinguishable == [["encoder_eccentricity", "torque_ripple"]] and run.cannot_belong == []
    alt = run.refit_jointly([stiffness, ripple.copy()])
    held = run.p.score(causes, heldout=True).chi2
    assert run.p.score(alt, heldout=True).chi2 < held - max(25.0, 0.02 * held)   # (what the lock refuses)


def test_mesh_te_error_outside_the_catalogue_is_not_named(tmp_path):
    # at two loads: a torque ripple at the mesh order can follow the TE's line at one load only
    path = make_set(tmp_path / "set", keys=_mesh_te_keys(1.6, 0.3), speeds=(900.0, 1500.0, 2100.0),
                    torques=(500.0, 5000.0))
    d = diagnose(path, workers=2)
    doc = json.loads(d.to_json())
    named = {c["effect"] for c in doc["causes"]}
    # a calibration may fit a little of the TE's form (its mesh-order response), never all of it
    assert "torque_ripple" not in named and named <= {"contact_exponent", "mesh_stiffness", "damping"}, named
    assert doc["complete"] is False
    line = doc["details"]["remaining_line"]
    assert line is not None and line["mesh_harmonic"] == 1
    tried = doc["details"]["cannot_belong"]
    assert tried and {c["effect"] for c in tried} == {"torque_ripple"}
    assert abs(tried[0]["parameters"]["order"] - 61) < 0.05 and tried[0]["mesh_harmonic"] == 1
    assert tried[0]["line_left"] > 0.15   # (nor could it make the line: it leaves 15.6 % of it)
    assert "mesh harmonic 1, the mesh's own" in d.explain()


def test_second_cause_found_from_the_remaining_line(tmp_path, monkeypatch):
    # a ripple at 16.67 Hz, at or below the band's lowest line (records of two revolutions): seen
    # through the sidebands it puts beside the mesh harmonics, which the contact exponent leaves.
    # Its amplitude grows with the speed (as rpm^0.3: 3.2 % of the torque at 1000 rpm, 4.3 % at
    # 2800), the fitted ripple's does not: named at 3.57 %, its frequency 1.5 % high (the records
    # hold a third to two thirds of its period, so a frequency error trades for an amplitude
    # change), the verdict not complete. Fitted beside the exponent at its value, the ripple left 15 %
    # of its line and was refused (belongs); fitted jointly with it, it takes its line down
    # (select._Run.jointly_with_those_before).
    from gearcore.diagnosis import select
    from gearcore.synth import Cause as TrueCause, OperatingPointLaw

    seen = []
    lines = select.remaining_lines

    def recording(problem, res):
        out = lines(problem, res)
        seen.append(out)
        return out
    monkeypatch.setattr(select, "remaining_lines", recording)
    path = make_set(tmp_path / "set", speeds=(1000.0, 1600.0, 2200.0, 2800.0),
                    causes=[("contact_exponent", {"n": 1.372})],
                    truth_causes=[TrueCause("torque_ripple", {"frequency_hz": 16.67, "amplitude": 0.038, "phase": 1.6},
                                            point_keys=OperatingPointLaw("effects.torque_ripple.amplitude",
                                                                           speed_exponent=0.3, reference_rpm=1800.0))])
    d = diagnose(path, workers=2)
    found = {c["effect"]: c["parameters"] for c in d.causes}
    assert list(found) == ["contact_exponent", "torque_ripple"], found
    assert found["torque_ripple"]["frequency_hz"] == pytest.approx(16.67, rel=0.02)
    per_point = [0.038 * (rpm / 1800.0) ** 0.3 for rpm in (1000.0, 2800.0)]
    assert per_point[0] <= found["torque_ripple"]["amplitude"] <= per_point[1]
    assert found["contact_exponent"]["n"] == pytest.approx(1.372, rel=0.05)
    assert d.cannot_belong == [] and not d.complete
    assert any("torque_ripple could not take its line down beside contact_exponent" in w for w in d.warnings)
    # the second step's start came from the line beside the second mesh harmonic: 16.67 Hz from it
    hz = [v for u, v in seen[1] if u == "hz"]
    assert any(abs(v / 16.67 - 1.0) < 0.1 for v in hz), seen[1]


def test_report_stages_are_not_simulated_again(tmp_path, monkeypatch):
    # the residual after each cause comes from the selection: building the verdict simulates nothing
    from gearcore.diagnosis import result

    from gearcore.synth import Cause as TrueCause, OperatingPointLaw

    # (the truth's ripple amplitude falls with the speed, as rpm^-0.2)
    law = OperatingPointLaw("effects.torque_ripple.amplitude", speed_exponent=-0.2, reference_rpm=1500.0)
    path = make_set(tmp_path / "set", speeds=(900.0, 1500.0, 2100.0), truth_causes=[
        TrueCause("torque_ripple", {"frequency_hz": 83.0, "amplitude": 0.03, "phase": 0.4}, point_keys=law)])
    calls = {}
    build = result.Diagnosis.build.__func__

    def counting(cls, problem, causes, run, *a, **k):
        before = problem.ev.calls
        out = build(cls, problem, causes, run, *a, **k)
        calls["build"] = problem.ev.calls - before
        return out
    monkeypatch.setattr(result.Diagnosis, "build", classmethod(counting))
    d = diagnose(path, workers=2)
    assert [c["effect"] for c in d.causes] == ["torque_ripple"]
    assert calls["build"] == 0
    assert len(d.data["residuals"]) == 2 and d.level["extended"] < d.level["nominal"]


def test_calibration_at_its_nominal_is_not_named():
    # a damping 0.3 % off the nominal: within the noise of what the data can tell, not a cause
    from types import SimpleNamespace

    from gearcore.diagnosis import select

    run = select._Run.__new__(select._Run)
    run.warnings = []
    sig = SimpleNamespace(model=gearcore.load_model("chen2014"))
    xi0 = float(sig.model["mesh.damping_ratio"])
    near = Cause(spec("damping"), {"xi": xi0 * 1.003}, heldout_gain=0.05)
    far = Cause(spec("damping"), {"xi": xi0 * 1.2}, heldout_gain=0.05)
    ripple = Cause(spec("torque_ripple"), {"frequency_hz": 80.0, "amplitude": 1e-4, "phase": 0.0})
    assert not run.off_nominal(sig, near) and "within 1 % of its nominal" in run.warnings[0]
    assert run.off_nominal(sig, far) and run.off_nominal(sig, ripple)


def test_a_shaft_fit_at_its_ratio_bound_or_unbounded_is_not_determined():
    # EffectSpec.determined: the shaft's inertia ratio must end inside its range with a relative
    # 1-sigma of at most 50 % (from a 57 Hz start — the low starts, since withdrawn — a shaft beside
    # a ripple and an exponent change ended at the range's 0.05 and, refitted jointly, at
    # 0.065 +- 0.069: no shaft)
    from gearcore.diagnosis.select import UNDETERMINED_REL, _determined

    s = spec("shaft_compliance")
    low = s.parameter("inertia_ratio").low

    def shaft(ratio: float, sigma: float) -> Cause:
        c = Cause(s, {"frequency_hz": 900.0, "inertia_ratio": ratio, "damping_ratio": 0.05})
        c.uncertainty = {"frequency_hz": 2.0, "inertia_ratio": sigma}
        return c
    assert _determined(shaft(2.0, 0.1))
    assert not _determined(shaft(low, 0.1 * low))                         # at the bound
    assert not _determined(shaft(0.065, 0.069))                           # unbounded
    assert not _determined(shaft(2.0, (UNDETERMINED_REL + 0.01) * 2.0))
    assert not _determined(shaft(2.0, float("nan")))
    assert _determined(Cause(s, {"frequency_hz": 900.0, "inertia_ratio": 2.0}))   # no uncertainty yet
    # effects that name no such parameter are never refused by it
    c = Cause(spec("damping"), {"xi": 0.2})
    c.uncertainty = {"xi": 1.0}
    assert _determined(c)
