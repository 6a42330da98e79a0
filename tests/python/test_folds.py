"""Fold, grazing and period-doubling curves (gearcore.dynamics.fold_curves, grazing, period_doubling,
fold_map) and ``gearcore folds``: small cases with closed forms or independent computations."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import xarray as xr

import gearcore
from gearcore.dynamics import (FoldSettings, fold_curve, grazing_at_torque, grazing_curve, least_penetration,
                               locate_fold, period_doubled_branch, period_one_branch)
from gearcore.dynamics.fold_map import (PERIOD_MAP_DEFAULTS, fold_map, fold_seeds, grazing_seeds, seed_torques,
                                       stable_count, sweep_jumps)
from gearcore.dynamics.branch import crossings
from gearcore.dynamics.fold_curves import FoldCurve, FoldPoint
from gearcore.dynamics.period_doubling import check_by_simulation

XI, SIGMA = 0.01, 0.1


def _linear_model():
    """Constant stiffness, no TE, an elastic contact (e = 1, no damping term): in contact
    x'' + 2 xi x' + (x - 1) = F0 (1 + sigma sin(Omega tau)), in free flight the same without the
    spring. With z = (x - 1) / F0 neither depends on F0, so (until the back flank is reached) the
    grazing and fold speeds do not depend on the torque, and the orbit in contact has the least
    penetration F0 (1 - sigma |H(Omega)|), |H| = 1 / sqrt((1 - Omega^2)^2 + (2 xi Omega)^2)."""
    return gearcore.load_model("chen2014", {
        "mesh.damping_ratio": XI, "mesh.exponent": 1.0, "mesh.stiffness_harmonics": 0,
        "te.shaft_orders_rad": [0.0] * 4, "te.mesh_orders_rad": [0.0] * 3,
        "contact.restitution_velocity_coefficient": 0.0, "load.fluctuation": SIGMA})


def _grazing_rpm_closed_form(model) -> float:
    """sigma |H(Omega)| = 1 below resonance: Omega^2 the smaller root of
    a^2 - (2 - 4 xi^2) a + 1 - sigma^2 = 0; rpm = Omega f_n 60 / z1."""
    b = 2.0 - 4.0 * XI**2
    a = 0.5 * (b - np.sqrt(b * b - 4.0 * (1.0 - SIGMA**2)))
    fn = model.geometry["natural_frequency_rad_s"] / (2 * np.pi)
    return float(np.sqrt(a) * fn * 60.0 / int(model["gear.teeth"][0]))


ORBIT = dict(forcing_period_map=True, segments=1, tol=1e-10, rtol=1e-12, atol=1e-14)


@pytest.fixture(scope="module")
def linear_model():
    return _linear_model()


@pytest.fixture(scope="module")
def pool():
    with ThreadPoolExecutor(max_workers=2) as p:
        yield p


def test_least_penetration_is_the_closed_form(linear_model, pool):
    from gearcore.dynamics.grazing import orbit

    rpm, torque = 2250.0, 500.0
    o = orbit(linear_model, rpm, torque, None, executor=pool, **ORBIT)
    F0 = torque / linear_model.geometry["base_radius_m"][0] / (
        linear_model["mesh.stiffness_N_per_m"] * linear_model["mesh.half_backlash_m"])
    omega = rpm / 60.0 * int(linear_model["gear.teeth"][0]) / (linear_model.geometry["natural_frequency_rad_s"] / (2 * np.pi))
    h = 1.0 / np.hypot(1.0 - omega**2, 2 * XI * omega)
    assert o.separations == 0 and SIGMA * h < 1.0
    expected = F0 * (1.0 - SIGMA * h)
    refined = abs(least_penetration(linear_model, o) - expected)
    sampled = abs(float(np.min(o.segments[0].x)) - 1.0 - expected)  # the least of the 32 samples per mesh period
    assert refined < 2e-5 * F0 and refined < 0.02 * sampled


def test_grazing_root_and_curve_match_the_closed_form(linear_model, pool):
    from gearcore.dynamics.grazing import orbit

    exact = _grazing_rpm_closed_form(linear_model)
    below = orbit(linear_model, 2250.0, 500.0, None, executor=pool, **ORBIT)  # in contact throughout
    assert below.separations == 0
    p = grazing_at_torque(linear_model, 500.0, exact - 15.0, exact - 10.0, below, orbit_options=ORBIT, executor=pool)
    assert abs(p.rpm - exact) < 0.02 and abs(p.least_penetration) < 1e-6
    curve = grazing_curve(linear_model, p, (400.0, 600.0), rpm_range=(2000.0, 2600.0), dtorque=50.0,
                          orbit_options=ORBIT, executor=pool)
    torques = [q.torque for q in curve.points]
    assert torques[0] == 400.0 and torques[-1] == 600.0 and 500.0 in torques, (curve.stop_low, curve.stop_high)
    assert max(abs(q.rpm - exact) for q in curve.points) < 0.02  # F0 scales out: a vertical line
    assert curve.stop_low.startswith("reached torque 400") and curve.stop_high.startswith("reached torque 600")


def test_orbit_moved_in_speed_to_first_order_and_a_start_on_the_orbit_kept(linear_model, pool):
    """dY/drpm from the shooting equations against central differences of orbits; the orbit moved
    by it to a speed 1 rpm away is off the orbit there to second order; a start on the orbit is
    the orbit without a Newton step."""
    from gearcore.dynamics.grazing import orbit, speed_sensitivity, states_at

    o = orbit(linear_model, 2250.0, 500.0, None, executor=pool, **ORBIT)
    d = speed_sensitivity(o)
    assert d is not None and o.segment_dparam is not None
    plus, minus = (orbit(linear_model, 2250.0 + s, 500.0, o, executor=pool, **ORBIT) for s in (0.05, -0.05))
    central = (plus.segment_states - minus.segment_states) / 0.1
    assert np.max(np.abs(d - central)) < 1e-3 * np.max(np.abs(central))
    far = orbit(linear_model, 2251.0, 500.0, o, executor=pool, **ORBIT)
    moved, unmoved = (float(np.max(np.abs(y - far.segment_states))) for y in (states_at(o, 2251.0), o.segment_states))
    assert moved < 0.01 * unmoved
    again = orbit(linear_model, 2250.0, 500.0, o, executor=pool, **ORBIT)
    assert again.iterations == 0 and np.max(np.abs(again.segment_states - o.segment_states)) < 1e-10
    assert far.iterations >= 1


@pytest.fixture(scope="module")
def linear_branch(linear_model, pool):
    """The branch of the linear model over 2200..2400 rpm at 500 N m (one mesh period map): it
    grazes and folds back (the free flight softens the oscillator)."""
    return period_one_branch(linear_model, (2200.0, 2400.0), 500.0, direction="up", ds=0.02, ds_max=0.05,
                             tol=1e-10, rtol=1e-12, atol=1e-14, executor=pool, progress=False)


def test_branch_points_are_the_orbits_newton_finds(pool):
    """The corrector steps by Newton with a Jacobian from one of its iterates and keeps it as the
    point's where the rest of the correction is small: on a stretch of the issue's branch each
    point is the orbit that Newton with fresh central differences finds at its speed, with the
    same largest multiplier."""
    from gearcore.dynamics import continuation
    from gearcore.dynamics.flow_map import FlowMap
    from gearcore.dynamics.periodic_orbit import newton, orbit_at

    model = gearcore.load_model("chen2014", {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03})
    options = dict(segments=8, tol=1e-7, rtol=1e-10, atol=1e-12)
    b = continuation(model, (1300.0, 1400.0), 500.0, ds_max=0.24, max_points=8, executor=pool, progress=False,
                     **options)
    forward = np.flatnonzero(~b["central_differences"].values)  # Jacobians not recomputed by central differences
    assert forward.size >= 3, b.attrs["stop_reason"]
    with FlowMap(model, 1300.0, 500.0, segments=8, rtol=1e-10, atol=1e-12, executor=pool) as fm:
        for k in forward[[0, -1]]:
            rpm, states = float(b["value"].values[k]), b["segment_states"].values[k]
            fm.size = states.shape[1]
            o = orbit_at(fm, rpm, newton(fm, rpm, states, 1e-9, 12), with_param=False)
            assert abs(o.df - float(b["df"].values[k])) < 1e-6 * o.df  # the DF tolerance
            np.testing.assert_allclose(o.segment_states, states, atol=1e-6)
            assert abs(np.max(np.abs(o.multipliers)) / float(b["max_multiplier_modulus"].values[k]) - 1.0) < 0.05


def test_fold_located_and_followed_in_torque(linear_model, linear_branch, pool):
    labels = linear_branch["bifurcation"].values
    (i,) = np.flatnonzero(labels == "fold")
    fold_rpm = float(linear_branch["value"].values[i])
    assert fold_rpm == float(linear_branch["value"].values.max())  # the point of the turn, not the bracket's end
    assert fold_rpm > _grazing_rpm_closed_form(linear_model)  # the fold lies just past the grazing
    settings = FoldSettings(rpm_range=(2200.0, 2400.0), y_scale=float(linear_branch.attrs["y_scale"]), segments=1,
                            tol=1e-10, rtol=1e-12, atol=1e-14, forcing_period_map=True)
    speeds = linear_branch["value"].values
    j = max(k for k in range(i) if fold_rpm - speeds[k] >= 4.0)  # a start 4 rpm or more before the fold: the locator
    # marches there along the branch (the points just before the fold close in on it within 0.001 rpm)
    f = locate_fold(linear_model, 500.0, linear_branch["segment_states"].values[j],
                    float(linear_branch["value"].values[j]), settings, pool, direction=1)
    assert abs(f.rpm - fold_rpm) < 0.05 and f.curvature < 0  # orbits below the fold's speed only
    mu = f.orbit.multipliers
    assert abs(mu[np.argmin(np.abs(mu - 1.0))] - 1.0) < 0.1  # a multiplier at +1 (a saddle-node)
    curve = fold_curve(linear_model, f, (400.0, 600.0), settings, dtorque=100.0, executor=pool)
    assert [q.torque for q in curve.points] == [400.0, 500.0, 600.0], (curve.stop_low, curve.stop_high)
    assert max(abs(q.rpm - f.rpm) for q in curve.points) < 0.05  # torque-independent, as the scaling says
    states = [q.orbit.state[0] - 1.0 for q in curve.points]  # x - 1 scales with F0, i.e. with the torque
    np.testing.assert_allclose(np.array(states) / np.array([400.0, 500.0, 600.0]), states[1] / 500.0, rtol=2e-3)


#: the mesh-forced period-doubling case of test_dynamics (a mesh-period multiplier through -1 near 4895 rpm)
PD_CASE = {"mesh.damping_ratio": 0.01, "mesh.exponent": 1.0, "te.shaft_orders_rad": [0.0] * 4}


def test_period_doubled_branch_followed_and_equal_to_simulate(pool):
    model = gearcore.load_model("chen2014", PD_CASE)
    one = period_one_branch(model, (4880.0, 4920.0), 100.0, direction="down", ds=0.05, ds_max=0.2, executor=pool,
                            progress=False)
    (i,) = np.flatnonzero(one["bifurcation"].values == "period_doubling")
    pd = float(one["value"].values[i])
    assert 4890.0 < pd < 4900.0
    two = period_doubled_branch(model, (4830.0, 4920.0), 100.0, pd, one["state"].values[i], executor=pool,
                                progress=False)
    rpm = two["value"].values
    assert rpm.max() - rpm.min() >= 50.0 and two.attrs["stop_reason"].startswith("reached rpm = 4830")
    seg = two["segment_states"].values  # two forcing periods: the states one period apart differ
    assert np.all(np.abs(seg[1:, 0, 0] - seg[1:, 1, 0]) > 1e-5)
    for j in range(two.sizes["point"]):
        df_diff, state_diff = check_by_simulation(model, two, j)
        assert df_diff < 1e-6 and state_diff < 1e-7
    # independent of the shooting: simulate from the unstable period-one orbit, kicked, settles on it
    k = int(np.argmin(np.abs(rpm - 4850.0)))
    assert two["stable"].values[k]
    kicked = list(one["state"].values[i] + np.array([1e-4, 0.0]))
    r = gearcore.simulate(model, float(rpm[k]), 100.0, initial_state=kicked, rtol=1e-11, atol=1e-13,
                          min_transient_mesh_periods=2000, max_transient_revolutions=60, transient_time_constants=0.0)
    assert abs(r.df - float(two["df"].values[k])) < 1e-6 * r.df


def _toy_branch(values, stable, df=None):
    n = len(values)
    return xr.Dataset({"value": ("point", np.asarray(values, float)), "df": ("point", np.ones(n) if df is None else df),
                       "stable": ("point", np.asarray(stable, bool)), "state": (("point", "c"), np.zeros((n, 2))),
                       "segment": ("point", np.zeros(n, int))})


def _fold(torques, rpms, curvature, low="reached torque", high="reached torque"):
    return FoldCurve([FoldPoint(r, t, 1.0, curvature) for t, r in zip(torques, rpms)], low, high)


def test_stable_count_carried_by_the_fold_curves():
    # an S: the branch climbs from 100 to 300 rpm, turns back at 300 to 200, on again to 400;
    # stable on its outer parts: 1 stable response outside 200..300, 2 inside
    branch = xr.concat([_toy_branch([100, 300], [True, True]), _toy_branch([300, 200], [False, False]),
                        _toy_branch([200, 400], [True, True])], dim="point")
    branch["segment"] = ("point", np.zeros(6, int))
    right = _fold([0, 10], [300, 320], -1.0, high="left the speed range at torque 12")  # pair below it
    left = _fold([0, 10], [200, 210], +1.0)  # pair above it; unknown beyond 10
    rpm = np.array([150.0, 250.0, 315.0, 350.0])
    count = stable_count([(0.0, branch)], [right, left], rpm, np.array([0.0, 10.0, 20.0]), 100.0, 400.0)
    np.testing.assert_array_equal(count[0], [1, 2, 1, 1])
    np.testing.assert_array_equal(count[1], [1, 2, 2, 1])  # the right fold moved to 320 rpm
    assert np.all(np.isnan(count[2]))  # the left fold's curve ends at 10: not known at 20


def _toy_s(*values, stable):
    """A branch of straight pieces through ``values`` (rpm), each piece stable or not."""
    pieces = [_toy_branch([a, b], [st, st]) for a, b, st in zip(values[:-1], values[1:], stable)]
    branch = xr.concat(pieces, dim="point")
    branch["segment"] = ("point", np.zeros(branch.sizes["point"], int))
    return branch


def test_stable_count_from_several_seeds():
    # at torque 0 the S of the test above (folds at 300 and 200 rpm); at torque 20 one more S inside it
    # (folds at 350 and 250 rpm), whose fold curves, followed from 20, are lost below 15
    at_0 = _toy_s(100, 300, 200, 400, stable=[True, False, True])
    at_20 = _toy_s(100, 300, 200, 350, 250, 400, stable=[True, False, True, False, True])
    curves = [_fold([0, 30], [300, 300], -1.0), _fold([0, 30], [200, 200], +1.0),
              _fold([15, 20, 30], [350, 350, 350], -1.0, low="lost at torque 12 N m"),
              _fold([15, 20, 30], [250, 250, 250], +1.0, low="lost at torque 12 N m")]
    rpm = np.array([150.0, 225.0, 275.0, 325.0, 375.0])
    torques = np.array([0.0, 10.0, 12.0, 17.0, 30.0])
    count = stable_count([(0.0, at_0), (20.0, at_20)], curves, rpm, torques, 100.0, 400.0)
    np.testing.assert_array_equal(count[0], [1, 2, 2, 1, 1])  # the branch at 0: the later curves not known there
    assert np.all(np.isnan(count[1:3]))  # below their lost ends: not known from either seed
    np.testing.assert_array_equal(count[3], [1, 2, 3, 2, 1])  # from the seed at 20, all four curves carried
    np.testing.assert_array_equal(count[4], [1, 2, 3, 2, 1])
    # one seed only: the torques where the later curves are known are not (their seed's count is missing)
    only_0 = stable_count([(0.0, at_0)], curves, rpm, torques, 100.0, 400.0)
    assert np.all(np.isfinite(only_0[0])) and np.all(np.isnan(only_0[1:]))


def test_a_curve_from_a_later_seed_joins_the_one_lost_before_it():
    from gearcore.dynamics.fold_map import _joined

    lost = _fold([700, 800, 900], [845.5, 840.8, 837.7], +1.0, low="lost at torque 687.5 N m")
    again = _fold([300, 500, 650, 750, 850], [900.0, 866.0, 849.0, 843.0, 839.2], +1.0, low="lost at torque 276 N m",
                  high="reached torque 2000 N m")
    both = _joined(lost, again)
    assert [p.torque for p in both.points] == [300, 500, 650, 700, 800, 900]
    assert both.stop_low == "lost at torque 276 N m" and both.stop_high == "reached torque"  # the old one's high end
    assert _joined(lost, _fold([650, 750], [849.0, 845.0], +1.0)) is None  # 2 rpm off at 750 N m: another fold
    assert _joined(lost, _fold([650, 750], [849.0, 843.0], -1.0)) is None  # a speed maximum: another kind
    assert _joined(lost, _fold([300, 500], [900.0, 866.0], +1.0)) is None  # no torque in common


def test_seed_torques_split_the_widest_stretch_lowest_first():
    assert seed_torques(200.0, 2000.0, 1100.0, 1) == [1100.0]
    assert seed_torques(200.0, 2000.0, 1100.0, 4) == [1100.0, 650.0, 1550.0, 425.0]
    assert seed_torques(200.0, 2000.0, 500.0, 3) == [500.0, 1250.0, 875.0]


#: mesh-forced (TE at mesh orders only), constant stiffness: the TE is a gap in backlash units that the
#: static deflection F0 (proportional to the torque) does not scale, so at light load the orbits near
#: the mesh resonance lose contact and the branch bends back (two folds), above about 670 N m it does not
ONE_END = {"mesh.damping_ratio": 0.05, "mesh.exponent": 1.0, "te.shaft_orders_rad": [0.0] * 4,
           "mesh.stiffness_harmonics": 0}


def test_map_seeds_a_further_torque_and_follows_a_fold_pair_of_the_light_loads(pool):
    model = gearcore.load_model("chen2014", ONE_END)
    kw = dict(forcing_period_map=True, check_torques=[], grid_points=41, progress=False)
    alone = fold_map(model, (1800.0, 2800.0), (250.0, 1250.0), seed_count=1, **kw)
    assert "fold" not in alone["curve_kind"].values  # the branch at 750 N m has no fold
    ds = fold_map(model, (1800.0, 2800.0), (250.0, 1250.0), **kw)
    assert list(ds.attrs["seed_torques"]) == [750.0, 500.0]
    # the 500 N m branch's two grazings lie on the curves followed from 750 N m: not followed again
    assert ds.attrs["seeds_on_curves"].count("grazing") == 2 and "fold" not in ds.attrs["seeds_on_curves"]
    folds = [k for k in ds["curve_id"].values if ds["curve_kind"].values[k] == "fold"]
    assert len(folds) == 2 and all(ds["curve_seed_torque"].values[k] == 500.0 for k in folds)
    assert all(str(ds["curve_stop_high"].values[k]).startswith("ends at a cusp") for k in folds)
    # at 250 N m the curves are the folds of the branch computed there alone
    branch = period_one_branch(model, (1800.0, 2800.0), 250.0, direction="down", executor=pool, progress=False,
                               **PERIOD_MAP_DEFAULTS)
    on_branch = np.sort(branch["value"].values[branch["bifurcation"].values == "fold"])
    on_map = np.sort([ds["rpm"].values[(ds["curve"].values == k) & (ds["torque"].values == 250.0)][0] for k in folds])
    assert on_branch.size == 2 and np.all(np.abs(on_map - on_branch) < 0.05), (on_map, on_branch)
    # and the count carried there from the seeds is that branch's number of stable orbits (away from the folds)
    grid = ds["grid_rpm"].values
    expected = np.array([sum(c["stable"] for c in crossings(branch, float(r))) for r in grid])
    away = np.min(np.abs(grid[:, None] - on_branch[None, :]), axis=1) > grid[1] - grid[0]
    assert ds["grid_torque"].values[0] == 250.0 and set(expected[away]) == {1, 2}
    np.testing.assert_array_equal(ds["stable_responses"].values[0][away], expected[away])


def test_seeds_and_jumps():
    b = _toy_branch([1, 2, 3, 3.5, 4, 5], [True] * 6, df=np.array([1.0, 1.0, 1.02, 1.0, 2.0, 2.0]))
    b["bifurcation"] = ("point", np.array(["", "fold", "fold", "", "fold", ""]))
    b["tangent_param"] = ("point", np.array([1, 0.2, 0.1, 1, 0.01, 1]))
    b["separations"] = ("point", np.array([0, 0, 3, 3, 0, 0]))
    assert fold_seeds(b, width_rpm=1.5) == [2, 4]  # one cluster in speed; two folds by DF (1.0 and 2.0)
    assert grazing_seeds(b, width_rpm=0.1) == [(1, 2), (4, 3)]
    assert sweep_jumps(np.array([0.0, 5.0, 10.0, 15.0]), np.array([1.0, 1.05, 2.0, 2.01])) == [7.5]


@pytest.mark.parametrize("argv, match", [
    (["--rpm", "2500:800", "--torque", "200:2000"], "--rpm"),
    (["--rpm", "800:2500", "--torque", "200"], "--torque"),
    (["--rpm", "800:2500", "--torque", "200:2000", "--set", "mesh.nonsense=1"], "mesh.nonsense"),
    (["--rpm", "800:2500", "--torque", "200:2000", "--seed-torque", "5000"], "--seed-torque"),
    (["--rpm", "800:2500", "--torque", "200:2000", "--seeds", "0"], "--seeds"),
])
def test_cli_bad_input_one_line_exit_2(argv, match, tmp_path, capsys):
    from gearcore.cli import main

    assert main(["folds", "chen2014", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err


def test_torque_march_halves_steps_and_says_why_it_stopped():
    from dataclasses import dataclass

    from gearcore.dynamics.torque_march import extrapolation_weight, march_in_torque

    @dataclass
    class Pt:
        rpm: float
        torque: float

    calls = []

    def step(torque, pts):  # rpm = 1000 + T / 10; no point above 730 N m; predictions from the last two exact
        calls.append(torque)
        if torque > 730.0:
            raise gearcore.SolverError("no orbit")
        w = extrapolation_weight(pts, torque)
        predicted = pts[-1].rpm + w * (pts[-1].rpm - pts[-2].rpm) if len(pts) > 1 else None
        assert predicted is None or abs(predicted - (1000.0 + torque / 10.0)) < 1e-9
        return Pt(1000.0 + torque / 10.0, torque)

    run = march_in_torque(Pt(1050.0, 500.0), (200.0, 2000.0), (800.0, 1100.0), step, dtorque=100.0, min_dtorque=12.5,
                          failure=lambda e, last, t: f"ends after {last.torque:g} N m: {e}")
    torques = [p.torque for p in run.points]
    assert torques == sorted(torques) and torques[0] == 200.0 and 500.0 in torques
    assert 718.75 <= torques[-1] <= 730.0  # halved down to 12.5 N m below the failing 730 N m
    assert run.stop_low == "reached torque 200 N m"
    assert run.stop_high.startswith(f"ends after {torques[-1]:g} N m: no orbit")
    narrow = march_in_torque(Pt(1050.0, 500.0), (200.0, 2000.0), (800.0, 1065.0), step, dtorque=100.0)
    assert narrow.stop_high.startswith("left the speed range at torque 700")  # 1070 rpm > 1065


def test_torque_march_grows_its_step_where_the_curve_is_straight():
    """From a point of the ladder of ``dtorque`` steps the march steps ``long_dtorque`` where that
    chord lies within ``chord_rpm`` of the curve (on a parabola the second difference of three
    points is exact), and its points stay on the ladder."""
    from dataclasses import dataclass

    from gearcore.dynamics.torque_march import march_in_torque

    @dataclass
    class Pt:
        rpm: float
        torque: float

    # rpm'' / 2 in rpm per (N m)^2: a chord of 200 N m lies rpm'' 200^2 / 8 off, 0.2 and 1 rpm
    for curvature, long_steps in ((0.0, True), (2e-5, True), (1e-4, False)):

        def step(torque, pts):
            return Pt(1000.0 + 0.1 * torque + curvature * (torque - 500.0) ** 2, torque)

        run = march_in_torque(step(500.0, []), (200.0, 2000.0), (0.0, 1e4), step, dtorque=100.0,
                              chord_rpm=0.25, long_dtorque=200.0)
        t = np.array([p.torque for p in run.points])
        h = np.diff(t)
        assert t[0] == 200.0 and t[-1] == 2000.0
        assert np.allclose((t - 500.0) / 100.0, np.round((t - 500.0) / 100.0))  # on the ladder
        assert set(np.round(h, 9)) <= {100.0, 200.0} and (200.0 in h) == long_steps
        assert np.all(curvature * h[h > 100.0] ** 2 / 4.0 <= 0.25 + 1e-9)  # the chord's distance: |rpm''| h^2 / 8
        plain = march_in_torque(step(500.0, []), (200.0, 2000.0), (0.0, 1e4), step, dtorque=100.0)
        assert set(t) <= {p.torque for p in plain.points}


def test_fold_seed_approach_and_cusp_end():
    from gearcore.dynamics.fold_map import _fold_side, approach_index

    # a fold at point 3 (the branch turns at 10 rpm); the point 4 rpm before it on the stable side
    b = _toy_branch([2.0, 6.0, 8.0, 10.0, 8.5, 6.0, 3.0], [True, True, True, False, False, False, False])
    b["max_multiplier_modulus"] = ("point", np.array([0.5, 0.6, 0.8, 1.0, 3.0, 9.0, 20.0]))
    assert approach_index(b, 3, 4.0) == 1  # 6 rpm on both sides: the less unstable one
    # beyond a cusp end the fold's speed is frozen at the cusp's; beyond a lost end it is not known
    cusp = _fold([0, 10], [300, 310], -1.0, high="ends at a cusp between torque 10 and 12 N m near 310 rpm")
    np.testing.assert_array_equal(_fold_side(cusp, 20.0, np.array([305.0, 315.0]), 100.0, 400.0), [1.0, 0.0])
    lost = _fold([0, 10], [300, 310], -1.0, high="lost at torque 12 N m")
    assert _fold_side(lost, 20.0, np.array([305.0]), 100.0, 400.0) is None


def test_curves_one_after_another_run_in_order_and_raise_as_a_pool_would():
    from gearcore.dynamics.fold_map import _InCallingThread, fold_map

    order: list[int] = []
    with _InCallingThread() as drivers:
        jobs = [drivers.submit(lambda k: order.append(k) or k * k, k) for k in range(3)]
        failed = drivers.submit(lambda: 1 / 0)
        assert order == [0, 1, 2]  # each job ran when submitted, before the next one
    assert [j.result() for j in jobs] == [0, 1, 4]
    with pytest.raises(ZeroDivisionError):
        failed.result()
    with pytest.raises(ValueError, match="curve_workers"):  # before any integration
        fold_map(gearcore.load_model("chen2014"), (800.0, 2500.0), (200.0, 2000.0), curve_workers=0)
    with pytest.raises(ValueError, match="seed_count"):
        fold_map(gearcore.load_model("chen2014"), (800.0, 2500.0), (200.0, 2000.0), seed_count=0)
