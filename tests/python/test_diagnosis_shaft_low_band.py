"""A shaft mode below every mesh line is named only where it shows itself
(effects/shaft_compliance.shows_low_mode): a drive motor's inertia (not an absorber's), a bounded
frequency, and a gain in the low band (the bins below 0.8 of each record's mesh frequency, where
shaft orders and other lines pass near the mode). At the mesh lines such a mode acts only through
the motor's coupling, a damper and a soft spring on the pinion, which a mesh damping change makes
as well. Each set is fitted from a low start (one Levenberg-Marquardt fit,
no selection) through the rig's sensor chain; the truths differ in form from the fitted model (a
hysteretic shaft; no shaft at all, and a mesh damping that follows the speed)."""
from __future__ import annotations

import numpy as np
import pytest

import gearcore
from gearcore.diagnosis.rule import determined_sigmas

from gearcore.diagnosis import pipeline as diagnose_module
from gearcore.diagnosis.effects import shaft_compliance as sc
from gearcore.diagnosis.fit import Cause as FitCause
from gearcore.diagnosis.fit import levenberg_marquardt
from gearcore.diagnosis.registry import spec
from gearcore.synth import Cause, hysteretic_shaft_damping, OperatingPointLaw

from diagnosis_cases import make_set

SPEEDS = (700.0, 1300.0, 1900.0)
RIPPLE = {"order": 24.82, "amplitude": 0.06, "phase": -2.9}
LOW_START = {"frequency_hz": 56.57, "inertia_ratio": 2.0, "damping_ratio": 0.05}   # a low start (_low_hz_for)


def _fit_low_shaft(path, known, monkeypatch):
    """The shaft fitted from LOW_START beside ``known`` causes; (fitted cause, held-out chi2
    without and with it, shows_low_mode's verdict, simulations)."""
    out = {}

    def fit_only(p, specs, ledger, progress=None):
        start = FitCause(spec("shaft_compliance"), dict(LOW_START))
        fitted, _, unc = levenberg_marquardt(p, known, [start], p.train_idx, p.train_blocks, max_iter=6)
        c = fitted[0]
        c.uncertainty = {k.split(".", 1)[1]: v for k, v in unc.items()}   # as the selection sets them
        out.update(cause=c, held_before=p.score(known, heldout=True).chi2,
                   held_after=p.score(list(known) + [c], heldout=True).chi2,
                   shows=sc.shows_low_mode(p, known, c), sims=p.ev.calls)
        return []
    monkeypatch.setattr(diagnose_module, "run_search", fit_only)
    diagnose_module.diagnose(path, effects=["shaft_compliance", "torque_ripple", "damping"])
    return out


@pytest.mark.slow   # 24 s at load 9 (CI time): the damping and absorber tests below are CI's
def test_low_shaft_beside_a_ripple_shows_in_the_low_band(tmp_path, monkeypatch):
    # a 60 Hz shaft damped hysteretically (the fit's is viscous) behind a pinion ripple at a
    # fractional order (below every mesh line): the ripple's line passes the mode's flank
    truth = [Cause("torque_ripple", RIPPLE, {"effects.torque_ripple.location": "pinion"}),
             Cause("shaft_compliance", {"frequency_hz": 60.0, "inertia_ratio": 2.5},
                   point_keys=hysteretic_shaft_damping(0.3))]
    path = make_set(tmp_path / "s", truth_causes=truth, speeds=SPEEDS)
    got = _fit_low_shaft(path, [FitCause(spec("torque_ripple"), {**RIPPLE, "location": "pinion"})], monkeypatch)
    c = got["cause"]
    assert c.params["frequency_hz"] == pytest.approx(60.0, rel=0.1)
    assert sc.is_low_mode(gearcore.load_model("chen2014"), c.params, min(SPEEDS) / 60.0 * 61)
    assert got["held_before"] - got["held_after"] > 100.0
    assert got["shows"]
    assert got["sims"] < 120


@pytest.mark.slow
def test_damping_change_is_no_low_shaft(tmp_path, monkeypatch):
    # no shaft: the mesh damping 15 % up, and growing with the speed (an oil film's, as rpm^0.2). A
    # low shaft fitted to it takes held-out chi2 (its coupling's damper), and low-band chi2 too (a
    # damping changes how the records' start decays), but nothing there sets its frequency: not named
    law = OperatingPointLaw("mesh.damping_ratio", speed_exponent=0.2, reference_rpm=float(np.sqrt(SPEEDS[0] * SPEEDS[-1])))
    path = make_set(tmp_path / "d", speeds=SPEEDS, truth_causes=[Cause("damping", {"xi": 0.0805}, point_keys=law)])
    got = _fit_low_shaft(path, [], monkeypatch)
    assert got["held_before"] - got["held_after"] > 25.0   # it does stand in for the damping ...
    c = got["cause"]
    assert not determined_sigmas() * abs(c.uncertainty["frequency_hz"]) <= c.params["frequency_hz"]
    assert not got["shows"]                                # ... but not as a shaft
    assert got["sims"] < 120


def test_light_motor_below_the_mesh_lines_is_an_absorber_not_a_shaft():
    # no simulation: a mode below every mesh line with an inertia ratio under the low mode's range (0.2) is
    # refused before its residuals are looked at (the withdrawn low starts named 297 Hz / 0.14 for a
    # half-backlash change); a mode the mesh lines pass through is not this test's to refuse
    from types import SimpleNamespace

    model = gearcore.load_model("chen2014")
    problem = SimpleNamespace(model=model, recs=[SimpleNamespace(rpm=s) for s in SPEEDS])   # no residuals
    absorber = FitCause(spec("shaft_compliance"), {"frequency_hz": 297.0, "inertia_ratio": 0.14, "damping_ratio": 0.12})
    assert sc.is_low_mode(model, absorber.params, min(SPEEDS) / 60.0 * 61)
    assert not sc.shows_low_mode(problem, [], absorber)
    in_band = FitCause(spec("shaft_compliance"), {"frequency_hz": 3000.0, "inertia_ratio": 0.14, "damping_ratio": 0.02})
    assert not sc.is_low_mode(model, in_band.params, min(SPEEDS) / 60.0 * 61)
    assert sc.shows_low_mode(problem, [], in_band)
