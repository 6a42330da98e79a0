"""A ramp set read as a steady set of quasi-steady windows (gearcore.data.ramp_windows), and the
synthetic rig's run-ups (gearcore.synth.ramp): the criterion's closed form at the resonance, windows
of whole revolutions marker to marker at their measured speed, refusals that name their figure, the
rig's ramp against the steady solver, and the diagnose command's refusal of a set with no
quasi-steady window. The diagnosis of synthetic run-ups is bench/runup_diagnosis.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

import gearcore
from gearcore.analysis import linear_modes_hz
from gearcore.cli import main as cli
from gearcore.data.ramp_set import RampAngles, read_ramp_set, write_ramp_angle_set
from gearcore.data.ramp_windows import quasi_steady_figures, ramp_windows
from gearcore.synth.ramp import synth_ramp_set

Z = 61
CPR = (1 << 24, 1 << 24)
RUNOUT_RAD = 3e-5
FS = 5000.0


@pytest.fixture(scope="module")
def model():
    return gearcore.load_model("chen2014")


def _analytic_ramp(folder, rpm0: float, rpm1: float, seconds: float, fs: float = FS):
    """An angles ramp set of a linear speed ramp whose DTE is a pure order-3 line of RUNOUT_RAD:
    pinion θ1 = ω0 t + α t²/2 (zero at the marker), gear θ2 = θ1 − DTE (z1 = z2)."""
    t = np.arange(0.0, seconds, 1.0 / fs)
    w0, w1 = 2 * np.pi * rpm0 / 60, 2 * np.pi * rpm1 / 60
    th1 = w0 * t + 0.5 * (w1 - w0) / seconds * t * t
    dte = RUNOUT_RAD * np.sin(3 * th1 + 0.4)
    th2 = th1 - dte
    pc = np.floor(th1 * CPR[0] / (2 * np.pi))
    gc = np.floor(th2 * CPR[1] / (2 * np.pi))
    return write_ramp_angle_set(folder, [RampAngles(t, pc, gc, 5000.0, rpm0, rpm1)], counts_per_rev=CPR,
                                reference="index"), (rpm0, rpm1, seconds)


def test_response_change_at_the_resonance_is_the_span_over_the_half_bandwidth(model):
    fn = linear_modes_hz(model, 5000.0)[0]
    xi = float(model["mesh.damping_ratio"])
    rpm = 60.0 * fn / Z           # the mesh frequency on the mode: h = 1 is the worst harmonic
    change, sweep = quasi_steady_figures(model, 5000.0, rpm, 6.0, 0.5)
    df = Z * 6.0 / 60.0
    assert change == pytest.approx(df / (xi * fn), rel=1e-9)
    nh = int(model["mesh.stiffness_harmonics"])   # the stiffness wave's harmonics (10) are looked at
    assert sweep == pytest.approx(nh * 2 * np.pi * df / 0.5 / (2 * np.pi * xi * fn) ** 2, rel=1e-9)
    # twice the speed change, twice the figure; far below the mode, the harmonic nearest it rules
    assert quasi_steady_figures(model, 5000.0, rpm, 12.0, 0.5)[0] == pytest.approx(2 * change, rel=1e-12)
    low = quasi_steady_figures(model, 5000.0, 300.0, 6.0, 0.5)[0]
    h = round(fn / (Z * 5.0))
    assert low == pytest.approx(max(k * df / math.hypot(k * Z * 5.0 - fn, xi * fn) for k in (h - 1, h, h + 1)),
                                rel=1e-9)
    assert quasi_steady_figures(model.with_overrides({"mesh.stiffness_harmonics": 0}), 5000.0, 300.0, 6.0, 0.5)[0] \
        == pytest.approx(3 * df / math.hypot(3 * Z * 5.0 - fn, xi * fn), rel=1e-9)


def test_windows_are_whole_revolutions_at_their_measured_speed(model, tmp_path):
    # below 940 rpm: the preset keeps its contact at 5000 N m
    folder, (rpm0, rpm1, seconds) = _analytic_ramp(tmp_path / "slow", 600.0, 800.0, 12.0)
    w = ramp_windows(read_ramp_set(folder), windows_per_ramp=4)
    assert len(w.measurement.points) == 4 and not w.refused
    alpha = (rpm1 - rpm0) / seconds
    for p, win in zip(w.measurement.points, w.windows):
        theta = p.pinion_angle_rad
        step = 2 * np.pi * p.rpm / 60 / FS
        assert 0.0 <= theta[0] < 1.5 * step                      # from a marker ...
        assert abs(theta[-1] + step - 2 * np.pi * 2) < 1.5 * step  # ... to the second after it
        # the measured mean speed is the profile's over the window (closed form)
        t0, t1 = win.start / FS, win.stop / FS
        exact = rpm0 + alpha * 0.5 * (t0 + t1)
        assert p.rpm == pytest.approx(exact, rel=2e-4)
        assert win.rpm_change == pytest.approx(alpha * (t1 - t0), rel=0.05)
        # the window's DTE is the ramp's order-3 line, read on its angle
        a = 2 * np.abs(np.mean((p.dte - p.dte.mean()) * np.exp(-3j * theta)))
        assert a == pytest.approx(RUNOUT_RAD, rel=2e-3)
    assert [p.rpm for p in w.measurement.points] == sorted(p.rpm for p in w.measurement.points)
    assert w.measurement.quantity == "angles" and w.measurement.reference == "index"


def test_a_fast_ramp_has_its_windows_refused_with_their_figures(model, tmp_path):
    folder, _ = _analytic_ramp(tmp_path / "fast", 1000.0, 1400.0, 1.0)
    rs = read_ramp_set(folder)
    w = ramp_windows(rs, speeds_rpm=[1350.0, 1150.0], max_response_change=0.2)
    kept, refused = w.measurement.points, w.refused
    assert len(kept) == 1 and len(refused) == 1
    assert 0.1 < w.windows[0].response_change <= 0.2 < refused[0].response_change
    assert refused[0].target_rpm == 1150.0
    assert "not quasi-steady" in refused[0].reason and f"{refused[0].response_change:.3g}" in refused[0].reason
    assert any("1150 rpm refused" in s for s in w.measurement.warnings)
    with pytest.raises(ValueError, match="no quasi-steady window"):
        ramp_windows(rs, speeds_rpm=[1150.0])
    with pytest.raises(ValueError, match="does not hold 2 whole revolutions around 3000 rpm"):
        ramp_windows(rs, speeds_rpm=[3000.0])
    with pytest.raises(ValueError, match="window_revs"):
        ramp_windows(rs, window_revs=0)
    with pytest.raises(ValueError, match="speeds_rpm"):
        ramp_windows(rs, speeds_rpm=[-5.0])



def test_diagnose_refuses_a_ramp_set_without_a_quasi_steady_window(tmp_path, capsys):
    folder, _ = _analytic_ramp(tmp_path / "faster", 1000.0, 2600.0, 0.8)
    out = tmp_path / "d.json"
    assert cli(["diagnose", str(folder), "--quiet", "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no quasi-steady window of 2 revolutions" in err[0]
    assert not out.exists()


def test_the_rig_ramp_carries_its_runout_as_the_steady_solver_does(model, tmp_path):
    folder, truth = synth_ramp_set(tmp_path / "rig", model, "runout", {"amplitude": 2e-5, "order": 3, "phase": -0.6},
                                   torques=(5000.0,), rpm_start=1190.0, rpm_end=1210.0, seconds=1.2,
                                   sample_rate_hz=25600.0)
    rs = read_ramp_set(folder)
    assert rs.reference == "index" and "runout" in rs.description
    w = ramp_windows(rs, speeds_rpm=[1200.0])
    p = w.measurement.points[0]
    theta = p.pinion_angle_rad
    steady = gearcore.simulate(truth, p.rpm, 5000.0)
    for k in (3.0, float(Z)):
        ramp_line = 2 * np.mean((p.dte - p.dte.mean()) * np.exp(-1j * k * theta))
        steady_line = 2 * np.mean(steady.dte * np.exp(-1j * k * 2 * np.pi * p.rpm / 60 * steady.t))
        assert abs(ramp_line) == pytest.approx(abs(steady_line), rel=0.01)
        assert abs(np.angle(ramp_line / steady_line)) < 0.02
    nominal = gearcore.simulate(model, p.rpm, 5000.0)
    nominal_3 = 2 * np.mean(nominal.dte * np.exp(-3j * 2 * np.pi * p.rpm / 60 * nominal.t))
    assert abs(2 * np.mean((p.dte - p.dte.mean()) * np.exp(-3j * theta)) - nominal_3) == pytest.approx(2e-5, rel=0.05)


def test_a_window_where_the_model_loses_contact_is_refused_unless_kept(model, tmp_path):
    folder, _ = _analytic_ramp(tmp_path / "loss", 1880.0, 1920.0, 3.0)
    rs = read_ramp_set(folder)
    assert gearcore.simulate(model, 1900.0, 5000.0).separations > 0   # the preset separates there
    with pytest.raises(ValueError, match=r"1900 rpm: the nominal model loses contact at 1[89]\d\d(\.\d+)? rpm and 5000 N\*m"):
        ramp_windows(rs, speeds_rpm=[1900.0], max_response_change=0.5)
    kept = ramp_windows(rs, speeds_rpm=[1900.0], max_response_change=0.5, contact_loss="keep")
    assert len(kept.measurement.points) == 1
    with pytest.raises(ValueError, match="contact_loss"):
        ramp_windows(rs, contact_loss="maybe")


def test_a_pinion_encoder_that_turns_with_its_share_of_the_mesh_motion_is_a_nuisance_of_the_comparison(model, tmp_path):
    """The rig's pinion encoder turns with the train plus I2 Rb1² / (J Rb2²) of the relative motion
    (docs/runup.md), so a window tracked on it reads the response at an angle shifted by that share
    of the DTE: at 5000 N·m and 1300 rpm 47 times the noise, in the sidebands of the mesh harmonics. The
    comparison takes the share as a nuisance of each block (Record.tracking): with it the nominal
    window against the nominal model is within twice the noise (1.7: the ramp's 0.5 rpm across the
    window), without it far above."""
    from gearcore.diagnosis.compare import fitness
    from gearcore.diagnosis.noise import rewhiten
    from gearcore.diagnosis.pipeline import compare

    folder, _ = synth_ramp_set(tmp_path / "rig", model, torques=(5000.0,), rpm_start=1297.0, rpm_end=1303.0,
                               seconds=1.2, sample_rate_hz=25600.0)
    ms = ramp_windows(read_ramp_set(folder), speeds_rpm=[1300.0]).measurement
    problem, _ = compare(ms, model, 1, lambda s: None, None)
    try:
        with_share = fitness(problem.residuals([], problem.all_idx), problem.blocks).level
        for r in problem.recs:
            r.tracking = None
        rewhiten(problem)
        without = fitness(problem.residuals([], problem.all_idx), problem.blocks).level
    finally:
        problem.ev.close()
    assert with_share < 2.0
    assert without > 10.0
