"""The calibrations (k0, n, xi, the backlash) found from their scans (gearcore.diagnosis.calibrate).

A mean mesh stiffness 25 % high moves the resonances by 12 %: the residual's change at the nominal
(+2 %) predicted neither its value nor its gain, Levenberg–Marquardt from the linearised start
stopped in a side valley, and a contact exponent at its range's end (n = 2.5) was named instead
(diag-calib, measured on this set before the scan). Truth through the rig chain of
diagnosis_cases.RIG (speed error, drift, coloured noise)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from diagnosis_cases import make_set
from gearcore.diagnosis import calibrate
from gearcore.diagnosis.effects._calibration import SCAN_STEPS
from gearcore.diagnosis.registry import spec
from gearcore.diagnosis.pipeline import diagnose


@pytest.mark.parametrize("name", sorted(SCAN_STEPS))
def test_scan_grid_covers_the_range_at_its_step(name):
    s = spec(name)
    assert calibrate.scanned(s)
    q = s.parameters[0]
    g = calibrate.grid(s)
    assert g[0] == pytest.approx(q.low) and g[-1] == pytest.approx(q.high)
    spacing, step = SCAN_STEPS[name]
    gaps = np.diff(np.log(g)) if spacing == "log" else np.diff(g)
    assert np.all(gaps > 0) and np.all(gaps <= step * (1 + 1e-12))


def test_harmonic_and_fault_effects_are_not_scanned():
    for name in ("tooth_fault", "runout", "torque_ripple", "shaft_compliance", "encoder_eccentricity"):
        assert not calibrate.scanned(spec(name))


def _fake_chi2(law, calls):
    """calibrate.chi2_of stand-in (no simulation): ``law`` of the last cause's value, each call counted."""
    def chi2(problem, sets, idx, blocks):
        calls.append(len(sets))
        return [law(float(next(iter(c[-1].params.values())))) for c in sets]
    return chi2


def test_a_valley_narrower_than_the_scan_grid_is_searched_between_its_neighbours(monkeypatch):
    """The exponent's chi2 as measured beside a gear runout (probe, 18 points): 2.8e8, 5.0e7, 1.4e9 at
    n 1.19, 1.26, 1.34 and 7.3e5 at the truth 1.3, a response that switches just above it. The
    parabola through the grid's three points put the start at 1.24; the search between the
    neighbours, to the resolution calibrations are reported at (1 %), finds the truth's valley in a
    few evaluations."""
    def law(n):  # narrow valley at 1.3, a jump above 1.32 (another response)
        return 1.4e9 if n > 1.32 else 7.3e5 + 3.8e10 * (n - 1.3) ** 2
    calls: list[int] = []
    monkeypatch.setattr(calibrate, "chi2_of", _fake_chi2(law, calls))
    chi, cause = calibrate.scan_start(None, [], spec("contact_exponent"), [0], [])
    assert cause.params["n"] == pytest.approx(1.3, abs=2e-3) and chi < 5e6
    assert 2 < len(calls) <= 1 + 8   # (the grid, then the search)


def test_a_broad_valley_is_searched_alike(monkeypatch):
    """A broad valley (the neighbours within 3x of the best): the same search, one simulation an
    evaluation, to the 1 % resolution."""
    calls: list[int] = []
    monkeypatch.setattr(calibrate, "chi2_of", _fake_chi2(lambda n: 1e6 + 1e8 * (n - 1.3) ** 2, calls))
    chi, cause = calibrate.scan_start(None, [], spec("contact_exponent"), [0], [])
    assert calls[0] == calibrate.grid(spec("contact_exponent")).size and set(calls[1:]) == {1}
    assert 1 < len(calls) <= 1 + 8
    assert cause.params["n"] == pytest.approx(1.3, abs=0.01 * 1.3)


@pytest.mark.slow
def test_stiffness_25_percent_high_is_found_not_an_exponent(tmp_path):
    """A stiffness 25 % high whose wave is not the fitted one: the truth's steps between one and two
    tooth pairs are ramps of 0.05 mesh period (a real tooth pair's stiffness does not jump), the
    fitted wave jumps. The stiffness is named, not an exponent, its scale within 2 % (1.262 measured,
    pulled by the wave's smaller high harmonics), and the verdict says the catalogue does not
    explain everything. (At ramps of 0.1 mesh period the stiffness and an exponent are named as
    stand-ins of the wave, 1.47 and 1.75, and the verdict is still not complete: README, "Truths of
    another form".)"""
    path = make_set(tmp_path / "s", causes=[("mesh_stiffness", {"scale": 1.25})], speeds=(1000.0, 1900.0),
                    keys={"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": 0.05})
    d = diagnose(path, effects="mesh_stiffness,contact_exponent")
    assert [c["effect"] for c in d.causes] == ["mesh_stiffness"], d.explain()
    assert math.isclose(d.causes[0]["parameters"]["scale"], 1.25, rel_tol=0.02)
    assert not d.complete and "does not hold" in d.explain()
