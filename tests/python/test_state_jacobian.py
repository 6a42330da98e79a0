"""``simulate(..., state_jacobian=True)``: the binding of the core's variational equations
(``final_state_jacobian``, n x n) and the shooting map's Jacobians built on it. The core's own
tests (tests/cpp/test_state_jacobian.cpp) check Phi against exp(A t) and central differences to
1e-6; here the binding's shape, units and errors, and the map's two Jacobian methods agreeing."""
from __future__ import annotations

import pickle

import numpy as np
import pytest

import gearcore as gc
from gearcore.dynamics.flow_map import FlowMap, state_scale
from gearcore.simulate import simulate

ISSUE = {"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03}
#: the speed's column, core against central differences (step 1e-4 of the speed), relative to its
#: largest entry: measured 1.5e-4 (the differences' error: the core's is 1.3e-5 against rtol 1e-13)
DP_AGREEMENT = 1e-3


@pytest.fixture(scope="module")
def issue_model() -> gc.Model:
    return gc.load_model("chen2014").with_overrides(ISSUE)


def segment(model, rpm, y0, **kw):
    return simulate(model, rpm, 500.0, initial_state=[float(v) for v in y0], record_from_initial_state=True,
                    record_mesh_periods=4, max_extra_revolutions=0, rtol=1e-12, atol=1e-14, **kw)


def test_binding_matches_central_differences_across_separations(issue_model):
    y0 = np.asarray(simulate(issue_model, 800.0, 500.0).final_state, float)
    r = segment(issue_model, 800.0, y0, state_jacobian=True, state_jacobian_rtol=1e-10)
    phi = r.final_state_jacobian
    assert phi.shape == (2, 2) and r.separations > 0
    fd = np.zeros((2, 2))
    for j, h in enumerate((1e-5, 1e-5)):
        e = np.zeros(2)
        e[j] = h
        fd[:, j] = (np.asarray(segment(issue_model, 800.0, y0 + e).final_state)
                    - np.asarray(segment(issue_model, 800.0, y0 - e).final_state)) / (2 * h)
    # plain central differences' own error here: ~1e-5 of |Phi| (the core's test extrapolates)
    assert np.max(np.abs(phi - fd)) < 5e-5 * np.max(np.abs(phi))
    # the state itself as without the variational equations, to the integration's tolerance
    plain = segment(issue_model, 800.0, y0)
    assert plain.final_state_jacobian is None
    np.testing.assert_allclose(r.final_state, plain.final_state, rtol=0, atol=1e-10)
    # pickled with the rest of the result
    back = pickle.loads(pickle.dumps(r.result))
    np.testing.assert_array_equal(np.asarray(back.final_state_jacobian), np.asarray(r.result.final_state_jacobian))


def test_shaft_compliance_gives_four_by_four(issue_model):
    m = issue_model.with_overrides({"effects.shaft_compliance.frequency_hz": 900.0,
                                    "effects.shaft_compliance.inertia_ratio": 2.0})
    y0 = np.asarray(simulate(m, 800.0, 500.0).final_state, float)
    r = segment(m, 800.0, y0, state_jacobian=True)
    assert r.final_state_jacobian.shape == (4, 4)
    assert np.all(np.isfinite(r.final_state_jacobian))


@pytest.mark.parametrize("kw, match", [
    (dict(state_jacobian=True, record_from_initial_state=False), "state_jacobian: needs record_from_initial_state"),
    (dict(state_jacobian=True, state_jacobian_rtol=2.0), "state_jacobian_rtol"),
])
def test_bad_options_are_named(issue_model, kw, match):
    y0 = list(simulate(issue_model, 800.0, 500.0).final_state)
    with pytest.raises(ValueError, match=match):
        simulate(issue_model, 800.0, 500.0, initial_state=y0, **{"record_from_initial_state": True, **kw})


def test_refused_where_the_field_jumps_at_the_boundary(issue_model):
    m = issue_model.with_overrides({"mesh.viscous": "mesh_only"})
    y0 = list(simulate(m, 800.0, 500.0).final_state)
    with pytest.raises(ValueError, match="state_jacobian: not available.*mesh_only"):
        simulate(m, 800.0, 500.0, initial_state=y0, record_from_initial_state=True, record_mesh_periods=4,
                 state_jacobian=True)


def test_flow_map_variational_beats_differences(issue_model):
    """The map's variational segment Jacobians and its central differences on a periodic orbit with
    separations (8 shooting segments at 800 rpm, at the map's default tolerances) against the
    variational ones at rtol 1e-13: measured 0.03-0.27 % (relative to each segment's largest entry;
    the segments contract to ~1 %) against 0.1-1.3 % for the differences. The speed's column from
    the core against the central difference in the speed: within DP_AGREEMENT."""
    from gearcore.dynamics.periodic_orbit import periodic_orbit

    orbit = periodic_orbit(issue_model, 800.0, 500.0, segments=8, workers=2)
    jac = {}
    for method in ("variational", "differences"):
        with FlowMap(issue_model, 800.0, 500.0, "rpm", segments=8, workers=2, jacobian_method=method) as fm:
            fm.size = 2
            values = fm.evaluate(orbit.segment_states, 800.0)
            jac[method] = fm.jacobian(orbit.segment_states, 800.0, state_scale([v.response for v in values], 2),
                                      central=True, base=values)
    with FlowMap(issue_model, 800.0, 500.0, "rpm", segments=8, workers=2, rtol=1e-13, atol=1e-15) as fm:
        fm.size = 2
        exact = np.array([v.state_jacobian for v in fm.evaluate(orbit.segment_states, 800.0, with_jacobian=True)])
    err = {k: max(float(np.abs(a - b).max() / np.abs(b).max()) for a, b in zip(v[0], exact)) for k, v in jac.items()}
    assert err["variational"] < 5e-3
    assert err["variational"] < err["differences"]
    dp_v, dp_d = jac["variational"][1], jac["differences"][1]
    print("dP/drpm: variational against central differences", np.abs(dp_v - dp_d).max() / np.abs(dp_d).max())
    assert np.abs(dp_v - dp_d).max() < DP_AGREEMENT * np.abs(dp_d).max()
    with pytest.raises(ValueError, match="jacobian_method"):
        FlowMap(issue_model, 800.0, 500.0, jacobian_method="adjoint")


def test_flow_map_falls_back_to_differences(issue_model):
    """Where the vector field jumps at the boundary the map's default takes differences; asking
    for the variational equations there is an error naming the model key."""
    m = issue_model.with_overrides({"mesh.viscous": "mesh_only"})
    with FlowMap(m, 800.0, 500.0) as fm:
        assert fm.jacobian_method == "differences" and not fm.variational
    with FlowMap(issue_model, 800.0, 500.0) as fm:
        assert fm.variational and fm.variational_param
    with FlowMap(issue_model.with_overrides({"contact.damping_velocity": "impact"}), 800.0, 500.0) as fm:
        assert fm.variational and not fm.variational_param
    with FlowMap(issue_model, 800.0, 500.0, "mesh.damping_ratio") as fm:
        assert fm.variational and not fm.variational_param
    with pytest.raises(ValueError, match="mesh.viscous"):
        FlowMap(m, 800.0, 500.0, jacobian_method="variational")


def test_frc_cli_names_a_refused_jacobian(tmp_path, capsys):
    from gearcore.cli import main

    rc = main(["frc", "chen2014", "--rpm", "800:820", "--torque", "500", "--set", "mesh.viscous=mesh_only",
               "--jacobian", "variational", "--sweep-points", "2", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "mesh.viscous" in err and len(err.strip().splitlines()) == 1
