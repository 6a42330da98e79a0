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
from gearcore.diagnosis.select import diagnose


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


def test_stiffness_25_percent_high_is_found_not_an_exponent(tmp_path):
    """Also: the truth is the fitted form, so the verdict is complete and the scale within a few of
    its own 1-sigma. The rig drifts (2e-4 over the record): with the speed and drift nuisance taken
    from the nominal's response the scale came out 1.2500776 +- 6.3e-6 (12 sigma off) and the
    verdict not complete (whiteness 22.8); from the causes' response, 1.2499981 +- 5.7e-6, complete."""
    path = make_set(tmp_path / "s", causes=[("mesh_stiffness", {"scale": 1.25})], speeds=(1000.0, 1900.0))
    d = diagnose(path, effects="mesh_stiffness,contact_exponent")
    assert [c["effect"] for c in d.causes] == ["mesh_stiffness"]
    scale, sigma = d.causes[0]["parameters"]["scale"], d.causes[0]["uncertainty"]["scale"]
    assert math.isclose(scale, 1.25, rel_tol=0.01)
    assert abs(scale - 1.25) < 3 * sigma
    assert d.complete
