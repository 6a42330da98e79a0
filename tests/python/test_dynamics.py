"""Periodic orbits, Floquet multipliers, continuation and Poincaré sections (gearcore.dynamics)."""
from __future__ import annotations

import numpy as np
import pytest

import gearcore
import gearcore.dynamics.branch
from gearcore.dynamics import ShootingError, continuation, periodic_orbit
from gearcore.dynamics.branch import crossings, open_branch, to_csv, to_netcdf
from gearcore.dynamics.poincare import poincare_sweep, section_period

#: the issue's case: n = 1, xi = 0.03 (two stable responses coexist at 500 N m from 950 to 2350 rpm)
ISSUE_CASE = {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03}


@pytest.fixture(scope="module")
def issue_model():
    return gearcore.load_model("chen2014", ISSUE_CASE)


def _linear_model(xi: float):
    """Constant stiffness, no TE, a purely elastic contact (e = 1) that is never lost: the forced
    linear oscillator x'' + 2 xi x' + x - 1 = F0 (1 + sigma sin(2 pi fm t))."""
    return gearcore.load_model("chen2014", {
        "mesh.damping_ratio": xi, "mesh.exponent": 1.0, "mesh.stiffness_harmonics": 0,
        "te.shaft_orders_rad": [0.0] * 4, "te.mesh_orders_rad": [0.0] * 3,
        "contact.restitution_velocity_coefficient": 0.0, "load.fluctuation": 0.1})


def test_linear_limit_multipliers_closed_form():
    xi, rpm, torque = 0.002, 1000.0, 500.0
    model = _linear_model(xi)
    F0 = torque / model.geometry["base_radius_m"][0] / (model["mesh.stiffness_N_per_m"] * model["mesh.half_backlash_m"])
    orbit = periodic_orbit(model, rpm, torque, guess=[1.0 + F0, 0.0], rtol=1e-12, atol=1e-14, tol=1e-10,
                           fd_step=1e-2, workers=2)
    assert orbit.contact_class == "no_loss"
    assert not orbit.revolution_forced  # forced at the mesh frequency only: the map is z1 mesh periods
    wn_T = model.geometry["natural_frequency_rad_s"] * 60.0 / rpm  # the map's period in tau = wn t
    mu = np.exp((-xi + 1j * np.sqrt(1.0 - xi**2)) * wn_T)
    expected = np.sort_complex(np.array([mu, np.conj(mu)]))
    assert np.abs(np.sort_complex(orbit.multipliers) - expected).max() < 1e-6
    assert orbit.stable and abs(abs(mu) - 0.155) < 0.01  # a multiplier the test can see (|mu| not ~0)


def test_stable_orbit_df_equals_simulate_from_its_state(issue_model):
    orbit = periodic_orbit(issue_model, 1600.0, 500.0, rtol=1e-11, atol=1e-13, tol=1e-9, workers=2)
    assert orbit.stable and orbit.residual <= 1e-9
    r = gearcore.simulate(issue_model, 1600.0, 500.0, initial_state=list(orbit.state), rtol=1e-11, atol=1e-13,
                          transient_time_constants=0.0, min_transient_mesh_periods=0, max_transient_revolutions=3)
    assert r.periodic
    assert abs(r.df - orbit.df) <= 1e-8 * orbit.df
    assert np.abs(np.asarray(r.final_state) - orbit.state).max() < 1e-8


#: mesh-forced (no shaft-order TE), light load and little damping: near f_mesh = 2 f_n the period-one
#: orbit loses stability by period doubling (a mesh-period multiplier through -1; with z1 = 61 odd
#: the revolution map's multiplier crosses -1 too)
PD_CASE = {"mesh.damping_ratio": 0.01, "mesh.exponent": 1.0, "te.shaft_orders_rad": [0.0] * 4}


def _revolution_growth(model, rpm, orbit, revolutions=3):
    """|x - x*| at the marker after the last revolution over that after the one before, and
    whether the deviation alternates in sign from mesh period to mesh period, from ``simulate``
    started at the orbit's state + 1e-6 in x (independent of the finite-difference Jacobians)."""
    start = np.array(orbit.state) + np.array([1e-6, 0.0])
    r = gearcore.simulate(model, rpm, 100.0, revolutions=revolutions, samples_per_mesh=1, rtol=1e-11, atol=1e-13,
                          initial_state=list(start), record_from_initial_state=True, max_extra_revolutions=0)
    d = np.append(r.x, r.final_state[0]) - orbit.state[0]
    z1 = int(model["gear.teeth"][0])
    tail = d[-z1 - 1:]
    return abs(d[-1]) / abs(d[-z1 - 1]), bool(np.all(tail[1:] * tail[:-1] < 0))


def test_period_doubling_detected_located_and_checked_by_simulation():
    model = gearcore.load_model("chen2014", PD_CASE)
    branch = continuation(model, (4885.0, 4920.0), 100.0, direction="down", ds=0.1, ds_max=0.3, tol=1e-8,
                          locate_iterations=8, workers=2, progress=False)
    labels = branch["bifurcation"].values
    assert list(labels).count("period_doubling") == 1, branch.attrs["stop_reason"]
    i = int(np.flatnonzero(labels == "period_doubling")[0])
    pd = float(branch["value"].values[i])
    mu = branch["multipliers"].values[i]
    assert abs(mu[np.argmin(mu.real)] + 1.0) < 0.05  # located where a real multiplier is -1
    assert branch["stable"].values[0] and not branch["stable"].values[-1]
    above, below = pd + 1.5, pd - 1.5
    orbits = {}
    for rpm in (above, below):
        (orbits[rpm],) = [o for o in gearcore.dynamics.branch.orbits_at(branch, rpm, workers=2)]
    growth_above, alternating_above = _revolution_growth(model, above, orbits[above])
    growth_below, alternating_below = _revolution_growth(model, below, orbits[below])
    assert growth_above < 0.9 and growth_below > 1.1 and alternating_above and alternating_below
    for rpm, growth in ((above, growth_above), (below, growth_below)):  # the multiplier's size, by simulation
        assert abs(abs(orbits[rpm].multipliers[0]) - growth) < 0.05 * growth
    single = periodic_orbit(model, below, 100.0, guess=orbits[below].state, segments=1, tol=1e-8, workers=2)
    assert np.abs(single.state - orbits[below].state).max() < 1e-7  # single and multiple shooting agree
    np.testing.assert_allclose(single.multipliers[0].real, orbits[below].multipliers[0].real, rtol=1e-2)


def test_shaft_compliance_orbit_has_four_states_and_matches_simulate():
    """With shaft compliance the map carries all four states (x, x', y, y'): the orbit's DF and
    state are what simulate gives from it."""
    model = gearcore.load_model("chen2014", dict(ISSUE_CASE, **{"effects.shaft_compliance.frequency_hz": 900.0,
                                                                "effects.shaft_compliance.inertia_ratio": 2.0}))
    orbit = periodic_orbit(model, 1600.0, 500.0, tol=1e-9, workers=2)
    assert orbit.state.size == 4 and orbit.multipliers.size == 4 and orbit.stable
    r = gearcore.simulate(model, 1600.0, 500.0, initial_state=list(orbit.state), rtol=1e-10, atol=1e-12,
                          transient_time_constants=0.0, min_transient_mesh_periods=0, max_transient_revolutions=3)
    assert r.periodic and abs(r.df - orbit.df) <= 1e-8 * orbit.df
    assert np.abs(np.asarray(r.final_state) - orbit.state).max() < 1e-8


def test_no_convergence_reports_the_residual(issue_model):
    with pytest.raises(ShootingError, match=r"no convergence in 1 Newton iterations .* residual") as info:
        periodic_orbit(issue_model, 1600.0, 500.0, guess=[0.5, 0.3], max_iterations=1, workers=2)
    assert info.value.residual > 1e-8


@pytest.mark.parametrize("kwargs, match", [
    (dict(rpm=1600.0), "rpm: expected a range"),
    (dict(rpm=(1700.0, 1600.0)), "expected finite lo < hi"),
    (dict(rpm=(1600.0, 1700.0), param="gear.teeth"), "single numeric value"),
    (dict(rpm=1600.0, param="mesh.damping_ratio"), "bounds: give the range"),
    (dict(rpm=(1600.0, 1700.0), ds=1.0), "ds_min <= ds <= ds_max"),
])
def test_continuation_bad_input(issue_model, kwargs, match):
    args = dict(torque=500.0)
    args.update(kwargs)
    rpm = args.pop("rpm")
    with pytest.raises(ValueError, match=match):
        continuation(issue_model, rpm, **args)


@pytest.fixture(scope="module")
def low_branch(issue_model):
    """A short piece of the lower (stable, no contact loss) branch of the issue's case."""
    return continuation(issue_model, (1590.0, 1610.0), 500.0, ds=0.5, ds_max=0.5, ds_min=1e-3, rtol=1e-10,
                        atol=1e-12, tol=1e-8, workers=2, progress=False)


def test_up_and_down_sweeps_lie_on_the_stable_branch(issue_model, low_branch):
    assert low_branch["stable"].all() and low_branch.attrs["stop_reason"].startswith("reached rpm = 1610")
    speeds = low_branch["rpm"].values  # the sweeps run at the branch's own points
    assert speeds.size >= 3
    for mode in ("up", "down"):
        sw = gearcore.sweep(issue_model, speeds, 500.0, mode=mode, rtol=1e-10, atol=1e-12, workers=1, progress=False)
        df = sw["df"].isel(torque=0).values
        np.testing.assert_allclose(df, low_branch["df"].values, rtol=1e-6, err_msg=mode)


def test_forward_differences_equal_central_ones_on_a_linear_map():
    """Forward differences from the segments' own values (the continuation's Jacobian at most
    points) against central differences: on a linear map both are exact, up to the map's noise."""
    from gearcore.dynamics.flow_map import FlowMap, state_scale

    model = _linear_model(0.02)
    F0 = 500.0 / model.geometry["base_radius_m"][0] / (model["mesh.stiffness_N_per_m"] * model["mesh.half_backlash_m"])
    with FlowMap(model, 1000.0, 500.0, "rpm", segments=4, rtol=1e-12, atol=1e-14, fd_step=1e-2, workers=2) as fm:
        states, values = fm.chain(np.array([1.0 + F0, 0.0]), 1000.0)  # in contact throughout: a linear map
        assert all(v.response.contact_class == "no_loss" for v in values)
        scale = state_scale([v.response for v in values], fm.size)
        central, central_dp = fm.jacobian(states, 1000.0, scale)
        forward, forward_dp = fm.jacobian(states, 1000.0, scale, base=values)
    assert central.shape == forward.shape == (4, 2, 2) and forward_dp.shape == (4, 2)
    np.testing.assert_allclose(forward, central, atol=1e-4 * np.abs(central).max())  # measured 1.5e-5
    # the map is not linear in the speed (it sets the forcing frequency): first order in the step, 1e-3
    np.testing.assert_allclose(forward_dp, central_dp, atol=3e-3 * np.abs(central_dp).max())


def test_forward_difference_points_are_the_orbits_of_fresh_newton(issue_model, low_branch):
    """A branch point whose Jacobian came from forward differences is the orbit that Newton with
    fresh central-difference Jacobians finds at its speed (DF to 1e-6), with the same stability and
    its largest multiplier within 5 %."""
    forward = np.flatnonzero(~low_branch["central_differences"].values)
    assert forward.size >= 1 and low_branch["central_differences"].values[0]  # the start: central differences
    k = int(forward[-1])
    orbit = periodic_orbit(issue_model, float(low_branch["rpm"].values[k]), 500.0,
                           guess=low_branch["segment_states"].values[k], rtol=1e-10, atol=1e-12, tol=1e-8, workers=2)
    assert abs(orbit.df - float(low_branch["df"].values[k])) <= 1e-6 * orbit.df
    assert orbit.stable == bool(low_branch["stable"].values[k])
    mu = np.abs(low_branch["multipliers"].values[k]).max()
    assert abs(mu - np.abs(orbit.multipliers).max()) <= 0.05 * np.abs(orbit.multipliers).max()


def test_branch_points_are_integrated_at_the_set_tolerances(issue_model, low_branch):
    """The corrector's first iterations integrate at looser tolerances; the point it returns does
    not: its residual recomputed at the branch's rtol is the stored one, to the bit."""
    from gearcore.dynamics.flow_map import FlowMap, residual

    for k in (1, low_branch.sizes["point"] - 2):
        y = low_branch["segment_states"].values[k]
        with FlowMap(issue_model, float(low_branch["rpm"].values[k]), 500.0, "rpm", segments=y.shape[0],
                     rtol=low_branch.attrs["rtol"], atol=low_branch.attrs["atol"], workers=2) as fm:
            fm.size = y.shape[1]
            again = float(np.max(np.abs(residual(y, fm.evaluate(y, float(low_branch["rpm"].values[k]))))))
        assert again == float(low_branch["residual"].values[k]) and again <= 20 * low_branch.attrs["tol"]


def test_quadratic_predictor_on_a_circle():
    """On a circle of radius 1 the tangent step errs by h^2 / 2; the parabola through the point
    before makes the error third order."""
    from gearcore.dynamics.continuation import BranchPoint, predict

    def point(theta: float) -> BranchPoint:
        return BranchPoint(None, np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)]),
                           np.zeros((1, 2)), 3)

    h = 0.05
    points = [point(-h), point(0.0)]
    exact = np.array([np.cos(h), np.sin(h)])
    linear = np.linalg.norm(points[-1].u + h * points[-1].tangent - exact)
    quadratic = np.linalg.norm(predict(points, h) - exact)
    assert abs(linear - h**2 / 2) < 1e-4 and quadratic < 0.05 * linear
    assert np.array_equal(predict(points[-1:], h), points[-1].u + h * points[-1].tangent)


def test_a_sweep_point_on_a_segment_is_explained_by_its_state(low_branch):
    """frequency_response seeds no segment from a sweep point whose state lies on a stable crossing,
    even where the crossing's interpolated DF is off by more than the tolerance; one off the branch
    in state and DF seeds one."""
    from gearcore.dynamics.frequency_response import _explained

    k = low_branch.sizes["point"] // 2
    v, df = float(low_branch["value"].values[k]), float(low_branch["df"].values[k])
    state = low_branch["segment_states"].values[k][0]
    assert _explained([low_branch], v, df * 1.01, state, 1e-3)
    assert not _explained([low_branch], v, df * 1.01, state + 0.5 * low_branch.attrs["y_scale"], 1e-3)
    assert _explained([low_branch], v, df, state + 0.5 * low_branch.attrs["y_scale"], 1e-3)


def test_branch_files_round_trip(low_branch, tmp_path):
    to_netcdf(low_branch, tmp_path / "b.nc")
    back = open_branch(tmp_path / "b.nc")
    np.testing.assert_array_equal(back["multipliers"].values, low_branch["multipliers"].values)
    assert back["stable"].dtype == bool and list(back["bifurcation"].values) == list(low_branch["bifurcation"].values)
    to_csv(low_branch, tmp_path / "b.csv")
    assert (tmp_path / "b.csv").read_text().count("\n") == low_branch.sizes["point"] + 1
    assert len(crossings(low_branch, 1600.0)) == 1


def test_fold_at_the_jump_of_a_fine_up_sweep(issue_model):
    """The lower branch turns at a fold near 2370 rpm (a multiplier through +1); a fine up sweep from
    2344 rpm, on that branch, jumps there. The branch is followed from 2364 rpm, close enough to stay
    on it (from 2360 rpm the first step lands on the upper branch and no fold is met)."""
    branch = continuation(issue_model, (2364.0, 2376.0), 500.0, ds=0.3, ds_max=0.5, ds_min=5e-3, tol=1e-7,
                          max_corrector_iterations=4, max_points=12, workers=2, progress=False)  # past the fold
    folds = branch["value"].values[branch["bifurcation"].values == "fold"]
    assert folds.size >= 1, branch.attrs["stop_reason"]
    # multiple shooting carries on past the fold onto the unstable side (a multiplier above +1)
    assert not branch["stable"].values[-1] and branch["multipliers"].values[-1][0].real > 1.0
    step = 2.0
    speeds = np.arange(2344.0, 2376.0 + step / 2, step)
    sw = gearcore.sweep(issue_model, speeds, 500.0, mode="up", workers=1, progress=False)
    df = sw["df"].isel(torque=0).values
    jump = int(np.argmax(np.abs(np.diff(df))))
    assert abs(df[jump + 1] - df[jump]) > 0.2  # a jump, not the slope of one branch
    assert speeds[jump] - step <= folds[0] <= speeds[jump + 1] + step


def test_poincare_section_period_one_and_cli(issue_model, tmp_path):
    ds = poincare_sweep(issue_model, [1600.0], 500.0, revolutions=3, transient_revolutions=3, progress=False)
    assert int(ds["period"].values[0]) == 1 and ds.attrs["section"] == "once per revolution"
    x = np.array([0.1, 0.2, 0.1, 0.2, 0.1, 0.2])
    assert section_period(x, x) == 2 and section_period(np.arange(6.0), np.arange(6.0)) == 0
    from gearcore.cli import main

    assert main(["frc", "chen2014", "--rpm", "1600", "--torque", "500", "--out", str(tmp_path)]) == 2
    assert main(["bifurcation", "chen2014", "--rpm", "1600", "--torque", "500", "--revolutions", "2",
                 "--transient-revolutions", "2", "--direction", "up", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "bifurcation.png").stat().st_size > 0 and (tmp_path / "bifurcation.nc").exists()
