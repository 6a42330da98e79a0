"""The search's verdicts (gearcore.diagnosis.search): a line the catalogue cannot make
is not named as a catalogue cause, and a second cause seen only through the line it leaves is
found. The truths come through the rig chain of diagnosis_cases (speed error, drift, coloured
noise) and differ in form from what the diagnosis fits: a static-TE error, which no effect makes,
and a ripple whose amplitude follows the speed, where the fitted one has one amplitude."""
from __future__ import annotations


import gearcore
import pytest
from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose
from gearcore.diagnosis.lines import line_hz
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


@pytest.mark.slow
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

    from gearcore.diagnosis import search

    run = SimpleNamespace(warnings=[])
    run.warn = run.warnings.append
    sig = SimpleNamespace(model=gearcore.load_model("chen2014"))
    xi0 = float(sig.model["mesh.damping_ratio"])
    near = Cause(spec("damping"), {"xi": xi0 * 1.003}, heldout_gain=0.05)
    far = Cause(spec("damping"), {"xi": xi0 * 1.2}, heldout_gain=0.05)
    ripple = Cause(spec("torque_ripple"), {"frequency_hz": 80.0, "amplitude": 1e-4, "phase": 0.0})
    assert not search.off_nominal(run, sig, near) and "within 1 % of its nominal" in run.warnings[0]
    assert search.off_nominal(run, sig, far) and search.off_nominal(run, sig, ripple)


def test_a_shaft_fit_at_its_ratio_bound_or_unbounded_is_not_determined():
    # EffectSpec.determined: the shaft's inertia ratio must end inside its range with a relative
    # 1-sigma that puts it rule.determined_sigmas() (2.58) from zero (from a 57 Hz start — the low starts, since withdrawn — a shaft beside
    # a ripple and an exponent change ended at the range's 0.05 and, refitted jointly, at
    # 0.065 +- 0.069: no shaft)
    from gearcore.diagnosis.rule import determined_sigmas
    from gearcore.diagnosis.search import determined as _determined

    s = spec("shaft_compliance")
    low = s.parameter("inertia_ratio").low

    def shaft(ratio: float, sigma: float) -> Cause:
        c = Cause(s, {"frequency_hz": 900.0, "inertia_ratio": ratio, "damping_ratio": 0.05})
        c.uncertainty = {"frequency_hz": 2.0, "inertia_ratio": sigma}
        return c
    assert _determined(shaft(2.0, 0.1))
    assert not _determined(shaft(low, 0.1 * low))                         # at the bound
    assert not _determined(shaft(0.065, 0.069))                           # unbounded
    assert not _determined(shaft(2.0, 1.01 * 2.0 / determined_sigmas()))
    assert _determined(shaft(2.0, 0.99 * 2.0 / determined_sigmas()))
    assert not _determined(shaft(2.0, float("nan")))
    assert _determined(Cause(s, {"frequency_hz": 900.0, "inertia_ratio": 2.0}))   # no uncertainty yet
    # effects that name no such parameter are never refused by it
    c = Cause(spec("damping"), {"xi": 0.2})
    c.uncertainty = {"xi": 1.0}
    assert _determined(c)
