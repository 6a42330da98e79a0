"""What the selection does once later causes are found (gearcore.diagnosis.select._Run): a
calibration that the joint refit takes back to its nominal is dropped (``nominal_again``), and a
cause named in place of a lookalike is replaced by it when, with every cause found, the lookalike
explains the held-out blocks better (``lookalikes_again``), and a harmonic cause that cannot make
its line alone is fitted again beside a partner on that line, an encoder error found first among
them (``with_partner_on_its_line``, a rescue only). The truths come through the rig chain of
diagnosis_cases (speed off the manifest and drifting, coloured noise) and in a form the fit lacks
(an encoder error of two orders, stiffness steps as ramps, an oval gear)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from diagnosis_cases import diagnosis_problem, make_set
from gearcore.diagnosis import diagnose, select
from gearcore.diagnosis.fit import Cause
from gearcore.diagnosis.registry import spec
from gearcore.diagnosis.result import StepRecord

pytestmark = pytest.mark.slow
EFFECTS = ("runout", "encoder_eccentricity", "contact_exponent", "mesh_stiffness")
ONCE = {"order": 1, "amplitude": 8e-5, "phase": 0.7}


def _run(path, stages: list[str] | None = None) -> select._Run:
    progress = (lambda name, calls, _: stages.append(name)) if stages is not None else None
    run = select._Run(diagnosis_problem(path), [spec(n) for n in EFFECTS], progress)
    run.warnings = []
    return run


def _as_encoder_first(run: select._Run) -> list[Cause]:
    """The verdict as suite-like sets reach it (probe: a contact exponent 0.2 low beside a gear
    runout of 3e-5 rad, 18 points): the once-per-rev line named an encoder eccentricity at the first step,
    indistinguishable from a runout then, and the exponent found after it."""
    run.steps = [StepRecord(0, [("encoder_eccentricity", dict(ONCE), 0.03, 0.07, 1e6),
                                ("runout", dict(ONCE, shaft="gear"), 0.03, 0.07, 1e6)])]
    run.indistinguishable = [["encoder_eccentricity", "runout"]]
    causes = [Cause(spec("encoder_eccentricity"), dict(ONCE)), Cause(spec("contact_exponent"), {"n": 1.3})]
    run.nuisance_from(causes)   # as the selection leaves them: the speed and drift columns of these causes
    return causes


def _oval_gear(amplitude: float) -> dict:
    """The gear's static TE beside its once-per-rev: ``amplitude`` rad again at gear order 2 (an
    eccentric wheel a little oval, as a real one is: the fitted runout is one sinusoid)."""
    return {"effects.runout.shaft": "gear", "te.gear_orders_rad": [0.0, amplitude],
            "te.gear_phases_rad": [0.0, -0.9]}


def test_a_gear_runout_named_as_its_encoder_is_replaced_once_the_exponent_is_found(tmp_path):
    """Only a runout modulates the mesh (sidebands at the mesh orders +- 1): with the exponent
    found those sidebands stand out of the noise, and the runout, refitted with the exponent,
    takes the held-out chi2 down. The truth's gear is a little oval (5 % of its runout again at
    gear order 2, which no cause here has): the swap is still made, and the runout comes out within
    2 % of the truth's once-per-rev (8.11e-5 for 8e-5). With the oval part at 20 %, what it leaves
    (held-out chi2 1.15e6) is larger than the runout's sidebands can take down by the margin, and
    the pair stays undecided: a swap is made only where it is seen past what the causes leave."""
    path = make_set(tmp_path / "s", [("contact_exponent", {"n": 1.3}), ("runout", ONCE)], _oval_gear(4e-6),
                    torques=(500.0, 5000.0))
    run = _run(path)
    causes = _as_encoder_first(run)
    before = run.p.score(causes, heldout=True).chi2
    after = run.lookalikes_again(causes)
    assert [c.name for c in after] == ["runout", "contact_exponent"], run.warnings
    assert run.p.score(after, heldout=True).chi2 < before - 25
    assert not run.indistinguishable
    assert any("replaces encoder_eccentricity" in w for w in run.warnings)
    runout = after[0].params
    assert runout["order"] == 1 and runout["amplitude"] == pytest.approx(8e-5, rel=0.02)
    assert abs(math.remainder(runout["phase"] - 0.7, 2 * math.pi)) < 0.05
    assert after[1].params["n"] == pytest.approx(1.3, rel=1e-3)

    oval = _run(make_set(tmp_path / "oval", [("contact_exponent", {"n": 1.3}), ("runout", ONCE)], _oval_gear(1.6e-5),
                         torques=(500.0, 5000.0)))
    kept = oval.lookalikes_again(_as_encoder_first(oval))
    assert [c.name for c in kept] == ["encoder_eccentricity", "contact_exponent"]
    assert oval.indistinguishable == [["encoder_eccentricity", "runout"]]


def test_lookalikes_are_not_told_apart_under_a_form_the_causes_lack(tmp_path):
    """The same truth with the stiffness steps as ramps of 0.03 mesh period (a form no cause has):
    the runout, refitted in place of its encoder lookalike, fits worse (held-out chi2 72,793 against
    25,112), though it is the truth. A worse fit under a form the causes lack does not tell the two
    apart: the encoder error stays named, and the pair stays listed as indistinguishable."""
    keys = {"effects.runout.shaft": "gear", "mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": 0.03}
    path = make_set(tmp_path / "s", [("contact_exponent", {"n": 1.3}), ("runout", ONCE)], keys, torques=(500.0, 5000.0))
    run = _run(path)
    causes = _as_encoder_first(run)
    after = run.lookalikes_again(causes)
    assert [c.name for c in after] == ["encoder_eccentricity", "contact_exponent"]
    assert run.indistinguishable == [["encoder_eccentricity", "runout"]]
    alt = run.refit_jointly([Cause(spec("runout"), dict(ONCE, shaft="gear")), causes[1]])
    assert run.p.score(alt, heldout=True).chi2 > 2 * run.p.score(causes, heldout=True).chi2


def test_an_encoder_eccentricity_is_kept_and_a_calibration_back_at_its_nominal_is_dropped(tmp_path):
    """The same verdict where the truth is the pinion encoder's error, of two orders (an
    eccentricity and a tilt of 1e-5 at order 2, which the verdict lacks: not at the noise, so the
    runout is tried): the runout's sidebands are not in the data, and the encoder stays. A mesh
    stiffness refitted to 1.0000017 beside the exponent is back at its nominal (what it had fitted
    was the exponent's change); one at 1.05 is not."""
    path = make_set(tmp_path / "s", [("contact_exponent", {"n": 1.3})], torques=(500.0, 5000.0),
                    measurement_term=lambda th: 8e-5 * np.sin(th + 0.7) + 1e-5 * np.sin(2 * th - 0.4))
    stages: list[str] = []
    run = _run(path, stages)
    causes = _as_encoder_first(run)
    kept = run.lookalikes_again(causes)
    assert [c.name for c in kept] == ["encoder_eccentricity", "contact_exponent"], run.warnings
    assert run.indistinguishable == [["encoder_eccentricity", "runout"]]
    assert "runout in place of encoder_eccentricity" in stages   # tried, not taken
    stiff_back = Cause(spec("mesh_stiffness"), {"scale": 1.0000017})
    stiff_off = Cause(spec("mesh_stiffness"), {"scale": 1.05})
    exponent = Cause(spec("contact_exponent"), {"n": 1.3})
    assert run.nominal_again([stiff_back, exponent]) == [stiff_back]
    assert "back to" in run.warnings[-1] and "mesh_stiffness" in run.warnings[-1]
    assert run.nominal_again([stiff_off, exponent]) == []


def _ripple_and_encoder_set(tmp_path):
    """A torque ripple at pinion order 2 (3 % of the torque) and the pinion encoder's error at
    order 2 (1e-5 rad): one line, whose ripple share grows with the load. The encoder's error is a
    real disc's, not one sinusoid: off centre too (4e-6 rad at order 1)."""
    return make_set(tmp_path / "s", [("torque_ripple", {"order": 2.0, "amplitude": 0.03, "phase": 0.4})],
                    torques=(500.0, 5000.0),
                    measurement_term=lambda th: 1e-5 * np.sin(2 * th - 1.0) + 4e-6 * np.sin(th + 0.5))


def test_a_ripple_and_an_encoder_error_on_one_line_are_fitted_together(tmp_path):
    """Neither fits the line alone: the ripple fitted alone leaves 70 % of it (cannot belong), the
    encoder's own start goes to the mesh sideband at order 59, and (before the pair) nothing was
    named. Fitted together, both come out at the truth; the encoder's order-1 error is named as a
    second encoder error, and the verdict is complete."""
    d = diagnose(_ripple_and_encoder_set(tmp_path), effects=["torque_ripple", "encoder_eccentricity", "runout"])
    found = {(c["effect"], c["parameters"].get("order") if c["effect"] == "encoder_eccentricity" else None): c["parameters"]
             for c in d.causes}
    assert set(found) == {("torque_ripple", None), ("encoder_eccentricity", 2), ("encoder_eccentricity", 1)}, d.explain()
    enc, ripple, once = found[("encoder_eccentricity", 2)], found[("torque_ripple", None)], found[("encoder_eccentricity", 1)]
    assert once["amplitude"] == pytest.approx(4e-6, rel=0.03) and abs(math.remainder(once["phase"] - 0.5, 2 * math.pi)) < 0.05
    assert enc["order"] == 2 and enc["amplitude"] == pytest.approx(1e-5, rel=0.03)
    assert abs(math.remainder(enc["phase"] + 1.0, 2 * math.pi)) < 0.05
    assert ripple["order"] == pytest.approx(2.0, abs=1e-3) and ripple["amplitude"] == pytest.approx(0.03, rel=0.03)
    assert abs(math.remainder(ripple["phase"] - 0.4, 2 * math.pi)) < 0.05
    assert d.complete, d.explain()
    assert any("share one line at order 2" in w for w in d.warnings)


def test_an_encoder_error_found_first_is_refitted_with_the_ripple_on_its_line(tmp_path):
    """The encoder error as an 18-point probe of this truth found it first, a compromise of both
    causes (1.19e-5 rad, phase 0.42 rad off), and the ripple fitted against it held fixed cannot
    take the line down: the rescue refits the encoder error with the ripple (linear, no
    simulation of its own), and both come out at the truth."""
    run = _run(_ripple_and_encoder_set(tmp_path))
    compromise = Cause(spec("encoder_eccentricity"), {"order": 2, "amplitude": 1.19e-5, "phase": -0.578})
    run.nuisance_from([compromise])
    ripple = Cause(spec("torque_ripple"), {"order": 2.0, "amplitude": 0.02, "phase": 0.0, "location": "pinion"})
    held, train = run.p.score([compromise], heldout=True), run.p.score([compromise], heldout=False)
    assert not run.belongs([compromise], ripple)
    f, h = run.with_partner_on_its_line([compromise], ripple, held, train)
    (enc,) = run.companions[id(f)]
    assert enc.name == "encoder_eccentricity" and enc.params["amplitude"] == pytest.approx(1e-5, rel=0.03)
    assert abs(math.remainder(enc.params["phase"] + 1.0, 2 * math.pi)) < 0.05
    assert f.params["amplitude"] == pytest.approx(0.03, rel=0.03) and h.chi2 < held.chi2 - 25
    assert any("share one line at order 2" in w for w in run.warnings)
