"""A torque ripple above the compared band (0.25 fs), seen only through the sidebands it modulates
onto the mesh harmonics: the remaining line's hypotheses (lines.remaining_lines) hold the
ripple's own frequency, told from the other readings of the same sideband (a sideband of another
harmonic, another sign) by the records at other speeds, and the diagnosis finds the ripple. The
truth comes through the rig chain of diagnosis_cases (speed error, drift, coloured noise): the
fitted model has none of it, and the ripple's own line is never in the data it compares."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from diagnosis_cases import make_set
from gearcore.data.measurement import read_measurement
from gearcore.diagnosis import diagnose, lines, noise
from gearcore.diagnosis.compare import Evaluator, make_blocks, measure_speeds, prepare
from gearcore.diagnosis.registry import BREADTH
from gearcore.diagnosis.fit import Problem
from gearcore.synth import Cause, OperatingPointLaw

RIPPLE_HZ = 8090.0                       # above the band: 0.25 x 25.6 kHz = 6400 Hz
SPEEDS = (900.0, 1500.0, 2100.0)


def _nominal_problem(path) -> Problem:
    """The measurement set compared with the nominal model, as diagnose() prepares it."""
    ms = read_measurement(path, ratio="report")
    model = ms.load_model()
    recs = prepare(ms, model, warn=lambda _: None)
    ev = Evaluator(recs, 2)
    measure_speeds(recs, model, ev)
    problem = Problem(model, recs, make_blocks(recs, lambda _: None), ev)
    noise.estimate_noise(problem, lambda _: None)
    return problem


def test_sideband_hypotheses_hold_the_ripple_above_the_band(tmp_path):
    # (the truth's ripple grows with the speed, as below)
    truth = Cause("torque_ripple", {"frequency_hz": RIPPLE_HZ, "amplitude": 0.05, "phase": 0.4},
                  point_keys=OperatingPointLaw("effects.torque_ripple.amplitude", speed_exponent=0.2, reference_rpm=1500.0))
    path = make_set(tmp_path / "s", speeds=SPEEDS, truth_causes=[truth])
    problem = _nominal_problem(path)
    try:
        res = problem.residuals([], problem.all_idx)
        z1 = int(problem.model["gear.teeth"][0])
        # the strongest line off the mesh harmonics is a sideband in the band (the ripple's own
        # line is not in it; what the ripple puts on the mesh harmonics, through the contact's
        # nonlinearity, may be stronger and is no reading of its frequency)
        line = lines.strongest_line_off_mesh(res, problem.train_blocks, problem.recs, z1)
        assert line["frequency_hz"] < problem.recs[0].band_hz[1] < RIPPLE_HZ
        hyps = lines.remaining_lines(problem, res)
    finally:
        problem.ev.close()
    hz = [v for u, v in hyps if u == "hz"]
    assert len(hz) <= BREADTH + 1   # the best scored, and the distance from the nearest harmonic
    # the best-scored reading is the ripple itself, to a fraction of a bin (1 / 2 revolutions)
    assert hz[0] == pytest.approx(RIPPLE_HZ, abs=2.0), hyps


def _synthetic_spectra(ripple_hz: float, rpms, z1: int, fs: float = 25600.0, revolutions: float = 2.0):
    """Whitened periodograms (noise 1) holding only a ripple's sidebands |k f_mesh +- F| in band."""
    out = []
    for rpm in rpms:
        f1 = rpm / 60.0
        fm, bin_hz = z1 * f1, f1 / revolutions
        axis = np.arange(0.0, fs / 2, bin_hz / 16)
        power = np.ones(axis.size)
        for k in range(1, int((0.25 * fs + ripple_hz) / fm) + 2):
            for f in (k * fm + ripple_hz, abs(k * fm - ripple_hz)):
                power += 50.0 * np.exp(-0.5 * ((axis - f) / (0.4 * bin_hz)) ** 2)
        out.append(lines._LineSpectrum(axis, power, f1, (2 * bin_hz, 0.25 * fs), 2 * bin_hz))
    return out


def test_every_reading_of_a_sideband_is_scored_over_the_speeds():
    """On one record every reading f + k f_mesh and |f - k f_mesh| of a sideband f predicts the
    same lines; summed over the records of every speed only the true ripple's lines up. The line
    given here is the sideband nearest a harmonic other than its own (the reading of the nearest
    harmonic alone, as before, missed it)."""
    z1 = 61
    problem = SimpleNamespace(model={"gear.teeth": [z1, z1]})
    spectra = _synthetic_spectra(RIPPLE_HZ, SPEEDS, z1)
    fm = z1 * SPEEDS[0] / 60.0
    f = 11 * fm - RIPPLE_HZ                      # a sideband of the 11th harmonic of the first record ...
    assert round(f / fm) == 2                     # ... beside the 2nd: |f - 2 f_mesh| is no reading of it
    bin_hz = SPEEDS[0] / 60.0 / 2.0
    readings = [f] + [f + k * fm for k in range(1, 20)] + [abs(f - k * fm) for k in range(1, 20)]
    scored = sorted((lines.refine_line(problem, spectra, h, "hz", None, bin_hz) for h in readings), key=lambda t: -t[1])
    assert scored[0][0] == pytest.approx(RIPPLE_HZ, abs=0.1 * bin_hz)
    assert scored[1][1] < 0.9 * scored[0][1]     # the others line up at some speeds, not at all
    assert all(abs(v - abs(f - 2 * fm)) > bin_hz for v, _ in scored[:BREADTH])
    # one record alone cannot tell them apart: the true reading and its neighbour score alike
    one = [lines.refine_line(problem, spectra[:1], h, "hz", None, bin_hz)[1] for h in (RIPPLE_HZ, RIPPLE_HZ - fm)]
    assert one[1] == pytest.approx(one[0], rel=0.2)


@pytest.mark.slow
def test_ripple_above_the_band_is_found(tmp_path):
    """The truth's ripple grows with the speed (rpm^0.2: 4.5 % of the torque at 900 rpm, 5.4 % at
    2100), the fitted one has one amplitude; seen only through its sidebands, it is named at its
    frequency with an amplitude among the truth's (4.74 % measured), and the mismatch of its law
    stays below the noise of those sidebands (complete)."""
    truth = Cause("torque_ripple", {"frequency_hz": RIPPLE_HZ, "amplitude": 0.05, "phase": 0.4},
                  point_keys=OperatingPointLaw("effects.torque_ripple.amplitude", speed_exponent=0.2, reference_rpm=1500.0))
    path = make_set(tmp_path / "s", speeds=SPEEDS, truth_causes=[truth])
    d = diagnose(path, effects=["torque_ripple", "runout"], workers=2)
    found = {c["effect"]: c["parameters"] for c in d.causes}
    assert list(found) == ["torque_ripple"], d.explain()
    p = found["torque_ripple"]
    assert p["frequency_hz"] == pytest.approx(RIPPLE_HZ, rel=0.01)
    assert 0.05 * (SPEEDS[0] / 1500.0) ** 0.2 <= p["amplitude"] <= 0.05 * (SPEEDS[-1] / 1500.0) ** 0.2
