"""What real rigs do, as options of the synthetic rig: a ripple on the rig's own clock, two
encoders' counts with and without an index, records that start late."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.data.measurement import read_measurement
from gearcore.model import load_model
from gearcore.synth import Cause, SensorChain, phase_per_record, synth, truth_at, write_synth_angles

MODEL = load_model("chen2014")


def test_a_ripple_on_the_rig_clock_has_its_own_phase_in_every_record():
    keys = phase_per_record("effects.torque_ripple.phase_rad", seed=7)
    cause = Cause("torque_ripple", {"frequency_hz": 71.7, "amplitude": 0.03}, point_keys=keys)
    from gearcore.synth import truth_model
    truth = truth_model(MODEL, [cause])
    phases = [truth_at(truth, [cause], rpm, tq)["effects.torque_ripple.phase_rad"]
              for rpm in (400.0, 1000.0, 2800.0) for tq in (500.0, 5000.0)]
    assert len(set(phases)) == 6 and all(-math.pi <= p < math.pi for p in phases)
    assert phases == [keys(MODEL, rpm, tq)["effects.torque_ripple.phase_rad"]
                      for rpm in (400.0, 1000.0, 2800.0) for tq in (500.0, 5000.0)]   # deterministic
    assert keys(MODEL, 400.0, 500.0) != phase_per_record("effects.torque_ripple.phase_rad", seed=8)(MODEL, 400.0, 500.0)


@pytest.mark.parametrize("reference", ["index", "none"])
def test_two_encoders_counts_read_back_as_the_dte(tmp_path, reference):
    """The counts of two 2^20-count encoders give back the synthetic DTE to within their
    quantisation; the start offset and the speed error are the record's."""
    sensor = SensorChain(noise_rad=0.0, dc_offset_rad=0.0, speed_error=2e-4, start_time_s=0.0031, anti_alias="none")
    pts, _ = synth(MODEL, [1200.0], [5000.0], causes=[Cause("tooth_fault", {"tooth": 5, "depth": 0.1})], sensor=sensor,
                   revolutions=2, workers=1)
    cpr = (2 ** 20, 2 ** 20)
    out = write_synth_angles(tmp_path / "s", MODEL, pts, cpr, reference=reference, seed=3)
    s = read_measurement(out)
    p = s[0]
    assert s.quantity == "angles" and s.reference == reference
    q = 2 * math.pi / cpr[0]
    assert p.angle_resolution_rad == pytest.approx((q, q))
    assert p.quantisation_noise_rad == pytest.approx(math.sqrt(2) * q / math.sqrt(12))
    want = pts[0].dte - pts[0].dte.mean()
    got = p.dte - p.dte.mean()
    err = got - want
    assert np.sqrt(np.mean(err ** 2)) < 1.5 * p.quantisation_noise_rad
    assert np.max(np.abs(err)) < 2.5 * q
    assert p.rpm == pytest.approx(1200.0 * (1 + 2e-4), rel=2e-5)   # the rig's speed, measured
    assert p.t[0] == pytest.approx(0.0031)
    counts = np.loadtxt(out / "p000.csv", delimiter=",", skiprows=1)
    theta0 = 2 * math.pi * 1200.0 * (1 + 2e-4) / 60.0 * 0.0031     # the pinion's angle at the first sample
    if reference == "index":
        assert counts[0, 1] == math.floor(theta0 / q)
    else:
        assert counts[0, 1] != math.floor(theta0 / q)


def test_angles_need_the_true_pinion_angle(tmp_path):
    pts, _ = synth(MODEL, [1200.0], [5000.0], revolutions=1, workers=1)
    pts[0].true_pinion_angle_rad = None
    with pytest.raises(ValueError, match="no true pinion angle"):
        write_synth_angles(tmp_path / "s", MODEL, pts, (4096, 4096))
