"""What the selection does once later causes are found (gearcore.diagnosis.select._Run): a
calibration that the joint refit takes back to its nominal is dropped (``nominal_again``), and a
cause named in place of a lookalike is replaced by it when, with every cause found, the lookalike
explains the held-out blocks better (``lookalikes_again``). The truths come through the rig chain
of diagnosis_cases (speed off the manifest and drifting, coloured noise)."""
from __future__ import annotations

import numpy as np
import pytest
from diagnosis_cases import diagnosis_problem, make_set
from gearcore.diagnosis import select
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


def test_a_gear_runout_named_as_its_encoder_is_replaced_once_the_exponent_is_found(tmp_path):
    """Only a runout modulates the mesh (sidebands at the mesh orders +- 1): with the exponent
    found those sidebands stand out of the noise, and the runout, refitted with the exponent,
    takes the held-out chi2 down. Its parameters come out at the truth's."""
    path = make_set(tmp_path / "s", [("contact_exponent", {"n": 1.3}), ("runout", ONCE)],
                    {"effects.runout.shaft": "gear"}, torques=(500.0, 5000.0))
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
    assert after[1].params["n"] == pytest.approx(1.3, rel=1e-3)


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
