"""Records whose response is not periodic (a chaotic response of a lightly damped mesh near a
resonance) are compared by their spectra, not sample by sample (gearcore.diagnosis.compare
nonperiodicity / spectral_check, fit.Problem.find_aperiodic, the verdict's statistical_records).

The statistics are checked on signals whose answer is known (no simulation); the diagnosis on a
rig set whose truth is aperiodic at one of its three speeds, through the rig chain of
diagnosis_cases (speed 0.03 % fast and drifting, coloured noise, truth solved at rtol 1e-10)."""
from __future__ import annotations

import json

import numpy as np
import pytest

import gearcore
from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose
from gearcore.diagnosis.compare import NONPERIODIC_SHARE, Record, nonperiodicity, spectral_check
from gearcore.signal.noise import NoiseFloor
from gearcore.synth import Cause, OperatingPointLaw

FS = 25600.0
RPM = 600.0


def _record(y: np.ndarray, sigma: float) -> Record:
    t = np.arange(y.size) / FS
    floor = NoiseFloor(np.array([1.0, FS / 2]), np.array([sigma ** 2, sigma ** 2]), "revolution_difference",
                       np.array([0.01, 0.01]))
    return Record("p.csv", RPM, RPM, 500.0, t, y - y.mean(), FS, (2 * FS / y.size, 0.25 * FS), noise=floor)


def _periodic(rng: np.random.Generator, n: int, revolutions: float, sigma: float) -> np.ndarray:
    """A revolution-periodic signal (lines at pinion orders, far above the noise) plus white noise."""
    theta = 2 * np.pi * revolutions * np.arange(n) / n
    s = sum(1e-5 / k * np.sin(k * theta + k) for k in range(1, 400))
    return s + sigma * rng.standard_normal(n)


def _broadband(rng: np.random.Generator, n: int, gain: float, noise: float, sigma: float = 2e-7,
               smooth: int = 64) -> np.ndarray:
    """A random (aperiodic) signal: noise low-passed by a ``smooth``-sample Hann kernel (64: below
    ~800 Hz; 8: the whole band), ``gain`` times the noise level ``sigma``, plus white noise of
    standard deviation ``noise``."""
    kernel = np.hanning(smooth + 2)[1:-1]
    x = np.convolve(rng.standard_normal(n + smooth), kernel / np.sqrt(np.sum(kernel ** 2)), mode="same")[:n]
    return gain * sigma * x + noise * rng.standard_normal(n)


def test_nonperiodicity_separates_a_periodic_record_from_a_random_one():
    rng = np.random.default_rng(3)
    sigma = 2e-7
    n = int(2 * 60.0 / RPM * FS)             # two revolutions
    periodic = nonperiodicity(_record(_periodic(rng, n, 2.0, sigma), sigma))
    # a random response below ~800 Hz of the 6400 Hz band: the stretches there are far above the noise
    random = nonperiodicity(_record(_broadband(rng, n, 30.0, sigma), sigma))
    # a periodic record with a non-synchronous line (a ripple in Hz at 20 x the noise's amplitude)
    t = np.arange(n) / FS
    ripple = nonperiodicity(_record(_periodic(rng, n, 2.0, sigma) + 20 * sigma * np.sin(2 * np.pi * 473.3 * t), sigma))
    assert periodic == 0.0 and ripple == 0.0, (periodic, ripple)
    assert random is not None and 0.1 <= random < 0.25, random
    # a record shorter than a revolution plus a margin cannot be tested
    assert nonperiodicity(_record(_periodic(rng, int(0.9 * 60.0 / RPM * FS), 0.9, sigma), sigma)) is None


def test_spectral_check_agrees_on_the_same_process_and_not_on_another_level():
    rng = np.random.default_rng(11)
    sigma = 2e-7
    n = int(2 * 60.0 / RPM * FS)
    # a random response over the whole band, as a chaotic mesh response is (case 25 of the suite:
    # its revolution difference above the noise over 82-100 % of the band)
    rec = _record(_broadband(rng, n, 10.0, sigma, smooth=8), sigma)
    # other realisations of the same random process, noiseless (as a simulation is): they agree
    same = [spectral_check(rec, rec.y, _broadband(rng, n, 10.0, 0.0, smooth=8)) for _ in range(8)]
    assert all(c is not None for c in same)
    assert max(c.minus_ln_p for c in same) < 14.0, [c.minus_ln_p for c in same]
    assert all(abs(np.log(c.power_ratio)) < 0.15 for c in same), [c.power_ratio for c in same]
    # the same process 40 % stronger in amplitude (2x in power): far out
    off = spectral_check(rec, rec.y, 1.4 * _broadband(rng, n, 10.0, 0.0, smooth=8))
    assert off is not None and off.minus_ln_p > 30.0 and off.power_ratio < 0.6, off
    # a periodic prediction where the record is random: far out too
    per = spectral_check(rec, rec.y, _periodic(rng, n, 2.0, 0.0))
    assert per is not None and per.minus_ln_p > 100.0, per


class _NoSimulations:
    """An evaluator stand-in: the nominal simulation's flags per record, nothing simulated."""

    def __init__(self, aperiodic: set[int]):
        self.flags, self.aperiodic = aperiodic, set()

    def info(self, model, i):
        return {"aperiodic": i in self.flags}


def test_a_held_out_record_taken_out_makes_the_split_again():
    # three speeds: the middle one is held out; when it does not repeat, the held-out blocks are
    # made again from the records left (alternate revolutions), none of the random one's
    from gearcore.diagnosis.compare import make_blocks
    from gearcore.diagnosis.fit import Problem

    rng = np.random.default_rng(5)
    sigma = 2e-7
    n = int(2 * 60.0 / RPM * FS)
    recs = [_record(_periodic(rng, n, 2.0, sigma), sigma), _record(_broadband(rng, n, 30.0, sigma), sigma),
            _record(_periodic(rng, n, 2.0, sigma), sigma)]
    for r, rpm in zip(recs, (600.0, 601.0, 602.0)):
        r.rpm_nominal = rpm
    warnings: list[str] = []
    ev = _NoSimulations(set())
    p = Problem(gearcore.load_model("chen2014"), recs, make_blocks(recs, warnings.append), ev)
    assert p.held_idx == [1]
    assert p.find_aperiodic(warnings.append)
    assert set(p.statistical) == {1} and ev.aperiodic == {1}
    assert p.train_idx == [0, 2] and p.held_idx == [0, 2]
    assert all(b.rec != 1 for b in p.blocks)
    assert any("compared only statistically" in w and "p.csv" in w for w in warnings)
    said = len(warnings)
    assert not p.find_aperiodic(warnings.append) and len(warnings) == said   # nothing new, nothing said again
    # a nominal simulation that is not periodic where the record repeats: evidence, kept sample-wise
    warnings.clear()
    p = Problem(gearcore.load_model("chen2014"), recs[::2], make_blocks(recs[::2], warnings.append), _NoSimulations({0}))
    assert not p.find_aperiodic(warnings.append) and not p.statistical
    assert any("nominal model's response is not periodic" in w for w in warnings)


@pytest.mark.slow
def test_a_chaotic_record_is_compared_statistically_and_the_cause_found(tmp_path):
    # damping xi 0.008 (nominal 0.07): at 440 rpm and 500 N m the mesh's response is aperiodic
    # (chaotic over 400-475 rpm: the truth at rtol 1e-10 and the diagnosis at 1e-6 end on different
    # trajectories), at 1000-2000 rpm it is periodic. The truth comes through the rig chain (speed
    # error and drift, coloured noise); the diagnosis must name damping from the periodic records and
    # say that the 440 rpm record was compared by its spectrum only. The truth's damping is not the
    # fitted form: it grows with the speed (an oil film's, as rpm^0.2: 0.0068 at 440 rpm, 0.0092 at
    # 2000), the fitted model has one ratio; the one named lies among the periodic records' values.
    law = OperatingPointLaw("mesh.damping_ratio", speed_exponent=0.2, reference_rpm=1000.0)
    path = make_set(tmp_path / "set", speeds=(440.0, 1000.0, 1300.0, 2000.0), torques=(500.0,),
                    truth_causes=[Cause("damping", {"xi": 0.008}, point_keys=law)])
    d = diagnose(path, workers=2)
    doc = json.loads(d.to_json())
    named = {c["effect"]: c["parameters"] for c in doc["causes"]}
    assert set(named) == {"damping"}, named
    assert 0.008 <= named["damping"]["xi"] <= 0.008 * 2.0 ** 0.2
    stat = doc["details"]["statistical_records"]
    assert [s["file"] for s in stat] == ["p000.csv"], stat
    assert stat[0]["nonperiodicity"] >= NONPERIODIC_SHARE
    # the nominal model's spectrum there is far from the record's
    assert stat[0]["nominal"]["minus_ln_p"] > 14.0
    assert "p000.csv" not in doc["details"]["training"] + doc["details"]["heldout"]
    assert any("p000.csv" in w and "compared only statistically" in w for w in doc["warnings"])
    assert "compared by the band powers" in d.explain()
    # complete only when the spectrum agrees as well
    assert not doc["complete"] or stat[0]["agrees"]
    # the chaotic record enters no fit: 522 simulations on this set (4 points, the full catalogue
    # screened, a fault window's shape among its starts); a fit over that record would add hundreds
    assert doc["details"]["simulations"] < 600
