"""The ramp path: a swept resonance against an independent linear reference (scipy), a slow ramp
against steady points, the measured-style ramp read and tracked, the CLI's files and bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import solve_ivp
from scipy.signal import hilbert

import gearcore
from gearcore.cli import main
from gearcore.data.ramp_set import (RampAngles, measured_style_angles, read_ramp_set, write_ramp_angle_set)
from gearcore.runup import SpeedRamp, simulate_runup

XI = 0.01
SIGMA = 0.01  # load fluctuation: a resonant amplitude of F0 sigma / (2 xi) = F0 / 2 keeps the contact


def _linear_model(xi: float = XI) -> gearcore.Model:
    """The preset with a linear mesh (n = 1, constant stiffness, no TE, no contact damping) forced
    by eq 23's load fluctuation at the mesh frequency: x'' + 2 xi x' + x - 1 = F0 (1 + sigma sin theta_m)."""
    return gearcore.load_model("chen2014", {
        "mesh.exponent": 1.0, "mesh.stiffness_harmonics": 0, "mesh.damping_ratio": xi,
        "contact.restitution_velocity_coefficient": 0.0, "load.fluctuation": SIGMA,
        "te.shaft_orders_rad": [0.0, 0.0, 0.0, 0.0], "te.mesh_orders_rad": [0.0, 0.0, 0.0]})


def _envelope_peak(t: np.ndarray, y: np.ndarray, omega_m: np.ndarray, wn: float) -> tuple[float, float]:
    """(forcing frequency / wn at the envelope's peak, the peak amplitude): the Hilbert envelope of y
    (its ends cut), the peak refined by a parabola through the three highest envelope samples."""
    env = np.abs(hilbert(y))
    cut = y.size // 20
    i = cut + int(np.argmax(env[cut:-cut]))
    a, b, c = env[i - 1], env[i], env[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    peak = b - 0.25 * (a - c) * d
    w = np.interp(i + d, np.arange(t.size), omega_m)
    return float(w / wn), float(peak)


def _reference(model: gearcore.Model, ramp: SpeedRamp, torque: float, t: np.ndarray) -> np.ndarray:
    """x - 1 - F0 of the linear single-degree-of-freedom oscillator swept like the ramp, integrated
    by scipy (DOP853) from its steady forced response at the first speed; the accelerating train's
    extra mesh force m2 Rb1 alpha (a constant on a linear ramp) is its static offset."""
    g = model.geometry
    wn = 2 * math.pi * g["natural_frequency_hz"]
    z1 = model["gear.teeth"][0]
    rb1, rb2 = g["base_radius_m"]
    k0, b, me = model["mesh.stiffness_N_per_m"], model["mesh.half_backlash_m"], model["mesh.equivalent_mass_kg"]
    i1, i2 = model["gear.inertia_kgm2"]
    me_derived = 1.0 / (rb1**2 / i1 + rb2**2 / i2)
    m2 = (me / me_derived) * i2 / rb2**2
    f0 = torque / rb1 / (k0 * b)
    w0, w1 = (2 * math.pi * r / 60.0 for r in ramp.rpm)
    alpha = (w1 - w0) / ramp.duration_s
    inertia = m2 * rb1 * alpha / (k0 * b)
    xi = model["mesh.damping_ratio"]

    def rhs(tau, y):
        tt = tau / wn
        tt_ramp = min(tt, ramp.duration_s)
        theta = w0 * tt_ramp + 0.5 * alpha * tt_ramp**2 + w1 * (tt - tt_ramp)
        forcing = f0 * SIGMA * math.sin(z1 * theta) + (inertia if tt < ramp.duration_s else 0.0)
        return [y[1], -2 * xi * y[1] - y[0] + forcing]

    om = z1 * w0 / wn  # steady response at the first speed: H f0 sigma sin(om tau - lag)
    h = 1.0 / math.hypot(1 - om**2, 2 * xi * om)
    lag = math.atan2(2 * xi * om, 1 - om**2)
    y0 = [-h * f0 * SIGMA * math.sin(lag), h * f0 * SIGMA * om * math.cos(lag)]
    sol = solve_ivp(rhs, (0.0, t[-1] * wn), y0, method="DOP853", rtol=1e-9, atol=1e-12, t_eval=t * wn)
    return sol.y[0] - inertia


@pytest.mark.parametrize("direction", ["up", "down"])
def test_swept_resonance_matches_the_linear_reference(direction):
    """A ramp through the mesh resonance at xi = 0.01 and a sweep rate (d omega_m/dt)/wn^2 = xi^2
    (ten times the 0.1 xi^2 asked): the peak comes late (above wn on a run-up, below on a
    coast-down) and lower than the steady 1/(2 xi); the core's peak shift and drop are within
    10 % of the scipy reference's (they agree far closer: the same linear equation)."""
    model = _linear_model()
    g = model.geometry
    wn = 2 * math.pi * g["natural_frequency_hz"]
    z1 = model["gear.teeth"][0]
    eta = XI**2
    rpm_res = g["natural_frequency_hz"] * 60.0 / z1
    lo, hi = 0.9 * rpm_res, 1.15 * rpm_res
    seconds = z1 * (hi - lo) * 2 * math.pi / 60.0 / (eta * wn**2)
    ramp = SpeedRamp.linear(lo, hi, seconds) if direction == "up" else SpeedRamp.linear(hi, lo, seconds)
    torque = 5000.0
    run = simulate_runup(model, ramp, torque, samples_per_mesh=16, rtol=1e-10, atol=1e-12)
    assert run.separations == 0 and np.all(run.contact == gearcore.CONTACT_DRIVE)
    f0 = torque / g["base_radius_m"][0] / (model["mesh.stiffness_N_per_m"] * model["mesh.half_backlash_m"])
    t = np.asarray(run.t)
    omega_m = z1 * 2 * math.pi * np.asarray(run.speed_rpm) / 60.0
    core = np.asarray(run.x) - 1.0 - f0
    ref = _reference(model, ramp, torque, t)
    core -= np.mean(core)  # the inertia offset, identical in both
    ref -= np.mean(ref)
    steady_peak = f0 * SIGMA / (2 * XI * math.sqrt(1 - XI**2))
    steady_at = math.sqrt(1 - 2 * XI**2)
    w_core, a_core = _envelope_peak(t, core, omega_m, wn)
    w_ref, a_ref = _envelope_peak(t, ref, omega_m, wn)
    shift_core, shift_ref = w_core - steady_at, w_ref - steady_at
    drop_core, drop_ref = 1 - a_core / steady_peak, 1 - a_ref / steady_peak
    print(f"{direction}: shift core {shift_core:+.5f} ref {shift_ref:+.5f} (of wn); drop core {drop_core:.4f} "
          f"ref {drop_ref:.4f}; {run.stats['steps']} steps")
    sign = 1 if direction == "up" else -1
    assert sign * shift_ref > 2 * XI * 0.2  # the known lag: a fifth of the half-power band at least
    assert drop_ref > 0.05                 # and the lowered peak
    assert abs(shift_core - shift_ref) <= 0.1 * abs(shift_ref)
    assert abs(drop_core - drop_ref) <= 0.1 * abs(drop_ref)


def test_slow_ramp_reproduces_the_steady_points():
    """A slow ramp of the preset (800 -> 830 rpm in 1.5 s, 5000 N m): its DTE order tracks agree
    with steady simulate at the window speeds (mesh order 1 and shaft order 1 within 0.1 %; they
    agree to 1e-4)."""
    model = gearcore.load_model("chen2014")
    run = simulate_runup(model, SpeedRamp.linear(800.0, 830.0, 1.5), 5000.0)
    z1 = run.teeth[0]
    tracks = run.order_tracks([1.0, float(z1)], window_revs=2)
    for i in (1, len(tracks.speed_rpm) - 2):
        rpm = float(tracks.speed_rpm[i])
        steady = gearcore.simulate(model, rpm, 5000.0)
        expected = steady.order_amplitudes([1.0, float(z1)])
        rel = np.abs(tracks.amplitude[i] / expected - 1)
        print(f"{rpm:.2f} rpm: ramp {tracks.amplitude[i]}, steady {expected}, rel {rel}")
        assert np.all(rel < 1e-3)


def test_order_tracks_of_a_known_chirp():
    """Closed form: a signal A(theta) sin(k theta + p) on a ramp's angle is tracked at amplitude A
    (the window's mean) and phase p, whatever the speed."""
    from gearcore.signal.order_tracking import track_orders, waterfall

    t = np.arange(0, 3.0, 1e-4)
    theta = 2 * np.pi * (5.0 * t + 0.5 * 4.0 * t**2)  # 5 -> 17 rev/s
    amp = 1e-5 * (1 + 0.1 * theta / theta[-1])
    x = amp * np.sin(61 * theta + 0.4) + 3e-4 * np.sin(theta + 1.0)
    tr = track_orders(t, x, theta, [1.0, 61.0], window_revs=2, samples_per_rev=256)
    centre = np.interp(tr.time_s, t, amp)
    assert np.allclose(tr.amplitude[:, 1], centre, rtol=2e-3)
    assert np.allclose(tr.amplitude[:, 0], 3e-4, rtol=1e-3)
    assert np.allclose(np.mod(tr.phase_rad[:, 1] - 0.4 + np.pi, 2 * np.pi) - np.pi, 0, atol=2e-3)
    speed = np.interp(tr.time_s, t, 60 * (5.0 + 4.0 * t))
    assert np.allclose(tr.speed_rpm, speed, rtol=1e-4)
    wf = waterfall(t, x, theta, window_revs=2, samples_per_rev=256, max_order=100)
    assert np.allclose(wf.amplitude[:, 122], tr.amplitude[:, 1])
    with pytest.raises(ValueError, match="multiples of 1/window_revs"):
        track_orders(t, x, theta, [0.3], window_revs=2)


def _measured_ramp(tmp_path, seconds=2.0):
    """A measured-style angles ramp: the preset simulated on a drifting speed (a linear ramp 600 ->
    1500 rpm plus a 1.5 Hz, 2 % wobble), latched by two 65536-count encoders at 20 kHz."""
    model = gearcore.load_model("chen2014")
    tk = np.linspace(0.0, seconds, 400)
    nominal = 600.0 + (1500.0 - 600.0) * tk / seconds
    drifted = nominal * (1 + 0.02 * np.sin(2 * np.pi * 1.5 * tk))
    run = simulate_runup(model, SpeedRamp.table(tk, drifted), 5000.0, samples_per_mesh=16)
    t, pc, gc = measured_style_angles(run, (65536, 65536), sample_rate_hz=20000.0, seed=3)
    path = write_ramp_angle_set(tmp_path / "ramp", [RampAngles(t, pc, gc, 5000.0, 600.0, 1500.0)],
                                counts_per_rev=(65536, 65536), description="measured-style run-up")
    return run, path


def test_measured_style_ramp_is_read_and_tracked(tmp_path):
    """The drifting ramp's speed is measured from the pinion counts (within 0.5 % of the true
    profile) and its order tracks on the measured angle agree with those of the simulation on its
    exact angle (shaft order 1 within 1 %, mesh order 1 within 5 %: the counts, their interpolation)."""
    run, path = _measured_ramp(tmp_path)
    s = read_ramp_set(path)
    r = s.ramps[0]
    assert r.direction == "run-up" and s.warnings == []
    true_speed = np.interp(r.t, run.t, run.speed_rpm)
    inner = slice(r.t.size // 20, -r.t.size // 20)
    assert np.max(np.abs(r.speed_rpm[inner] / true_speed[inner] - 1)) < 5e-3
    z1 = s.teeth[0]
    meas = gearcore.signal.order_tracking.track_orders(r.t, r.dte, r.pinion_angle_rad, [1.0, z1], window_revs=4)
    sim = run.order_tracks([1.0, z1], window_revs=4)
    for j, tol in ((0, 0.01), (1, 0.05)):
        ref = np.interp(meas.speed_rpm, sim.speed_rpm, sim.amplitude[:, j])
        rel = np.abs(meas.amplitude[1:-1, j] / ref[1:-1] - 1)
        print(f"order {meas.orders[j]:g}: max rel {rel.max():.3f}")
        assert rel.max() < tol


def test_orders_cli_draws_the_ramp_beside_the_model(tmp_path, capsys):
    _, path = _measured_ramp(tmp_path, seconds=1.0)
    out = tmp_path / "out"
    assert main(["orders", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "run-up" in text and "mesh 1" in text
    assert (out / "r000_waterfall.png").stat().st_size > 10000


def test_runup_cli_writes_the_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["runup", "chen2014", "--rpm", "1000:1200", "--seconds", "0.5", "--torque", "5000",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "run-up 1000 -> 1200 rpm" in text
    for name in ("runup.nc", "runup.csv", "waterfall.png", "campbell.png", "tracks.png"):
        assert (out / name).stat().st_size > 0
    ds = xr.open_dataset(out / "runup.nc")
    assert {"dte", "dmf", "speed", "contact", "track_amplitude"} <= set(ds.variables)
    assert float(ds["speed"][0]) == pytest.approx(1000.0) and float(ds["speed"][-1]) == pytest.approx(1200.0, rel=1e-3)
    header = (out / "runup.csv").read_text().splitlines()[0]
    assert header.startswith("time_s,speed_rpm,df,amp_shaft1_rad")
    # the window's DF is its largest sampled force over SMF: above 1 (the force's ripple), at most the run's
    df = ds["track_df"].values
    run_df = float(ds.attrs["max_dmf_N"]) / float(ds.attrs["smf_N"])
    assert np.all(df > 1.0) and run_df * 0.9 < df.max() <= run_df * (1 + 1e-12)
    ds.close()


@pytest.mark.parametrize("argv, message", [
    (["--rpm", "300", "--seconds", "1", "--torque", "5000"], "expected LO:HI"),
    (["--rpm", "300:300", "--seconds", "1", "--torque", "5000"], "two different"),
    (["--rpm", "300:-5", "--seconds", "1", "--torque", "5000"], "two different"),
    (["--rpm", "300:900", "--seconds", "0", "--torque", "5000"], "expected a number > 0"),
    (["--rpm", "300:900", "--seconds", "1", "--torque", "nan"], "finite"),
    (["--rpm", "300:900", "--seconds", "1", "--torque", "5000", "--set", "mesh.damping_ratio=-1"], "damping_ratio"),
])
def test_runup_cli_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, message):
    code = main(["runup", "chen2014", *argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "o").exists()


def test_bad_ramp_sets_name_the_problem(tmp_path):
    _, path = _measured_ramp(tmp_path, seconds=0.6)
    manifest = path / "measurement.toml"
    text = manifest.read_text()
    manifest.write_text(text.replace("rpm_end = 1500.0", "rpm_end = -3.0"))
    with pytest.raises(ValueError, match="rpm_end: -3.0; expected a pinion speed > 0"):
        read_ramp_set(path)
    manifest.write_text(text.replace("[[ramp]]", "[[ramp]]\nspeed = 3"))
    with pytest.raises(ValueError, match="unknown key 'speed'"):
        read_ramp_set(path)
    manifest.write_text(text.replace("65536, 65536", "65536, 60000"))
    with pytest.raises(ValueError, match="counts_per_rev"):
        read_ramp_set(path)
