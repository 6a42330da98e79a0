"""Each effect of the catalogue (docs/data-format.md §7) leaves its own signature in the simulated DTE:
tooth fault -> mesh-order sidebands and a once-per-revolution event at the faulty tooth; runout -> its
shaft order; torque ripple -> a line fixed in Hz or in order; shaft compliance -> an extra resonance,
and the stiff-shaft limit is the one-DOF model. Plus the name/parameter translation of effects.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore import analysis, simulate
from gearcore.diagnosis.effects import CATALOGUE, effect_overrides, parse_effect, with_effect
from gearcore.diagnosis.registry import registry
from gearcore.signal import synchronous_average
from gearcore.signal import order_amplitudes, order_phases, order_spectrum
from gearcore.sweep import sweep

RTOL = 1e-7
Z1 = 61


# ------------------------------------------------------------------------------------------------
# tooth fault
# ------------------------------------------------------------------------------------------------

SIDEBANDS = [Z1 - 2, Z1 - 1, Z1 + 1, Z1 + 2]


def test_tooth_fault_gives_sidebands_around_the_mesh_order(preset):
    # Without the shaft-order static TE the nominal DTE is periodic in the mesh period: no sidebands
    # at all. (On the preset, h1 = 8.5e-4 rad modulating the gap already puts 3.6e-7 rad at z1 +- 1
    # at 1000 rpm; see the next test.)
    m = preset.with_overrides({"te.shaft_orders_rad": [-2.9003e-4, 0.0, 0.0, 0.0]})
    nominal = simulate(m, 2000.0, 5000.0, rtol=RTOL)
    fault = simulate(with_effect(m, "tooth_fault", {"tooth": 17, "depth": 0.1}), 2000.0, 5000.0, rtol=RTOL)
    a0 = nominal.order_amplitudes(SIDEBANDS)
    af = fault.order_amplitudes(SIDEBANDS)
    ratio = af / np.maximum(a0, 1e-300)
    assert np.all(ratio > 10), f"sideband ratios fault/nominal at orders {SIDEBANDS}: {ratio}"
    assert np.all(af > 1e-6), af  # ~2-3e-6 rad at depth 0.1, 2000 rpm
    # the mesh order itself barely changes (the fault takes 0.1 of one tooth pass in 61)
    m1 = fault.order_amplitudes([Z1])[0] / nominal.order_amplitudes([Z1])[0]
    assert abs(m1 - 1) < 0.01


@pytest.fixture(scope="module")
def preset_1000rpm(preset):
    return simulate(preset, 1000.0, 5000.0, revolutions=2, rtol=RTOL)


@pytest.mark.parametrize("tooth", [5, 40])
def test_tooth_fault_event_at_the_faulty_tooth_in_the_synchronous_average(preset, preset_1000rpm, tooth):
    nominal = preset_1000rpm
    fault = simulate(with_effect(preset, "tooth_fault", {"tooth": tooth, "depth": 0.2}), 1000.0, 5000.0,
                     revolutions=2, rtol=RTOL)
    spr = Z1 * nominal.samples_per_mesh
    avg_n = synchronous_average(nominal.t, nominal.dte, 1000.0, spr)
    avg_f = synchronous_average(fault.t, fault.dte, 1000.0, spr)
    assert avg_n.revolutions == avg_f.revolutions == 2
    d = np.abs(avg_f.average - avg_n.average)
    angle = avg_f.angle_rad[int(np.argmax(d))]
    eps = preset.geometry["contact_ratio"]
    lo, hi = 2 * np.pi * tooth / Z1, 2 * np.pi * (tooth + eps) / Z1
    assert lo <= angle <= hi, (f"largest |DTE_fault - DTE_nominal| at {angle:.4f} rad = tooth position "
                               f"{angle * Z1 / (2 * np.pi):.3f}; tooth {tooth}'s window is "
                               f"[{tooth}, {tooth + eps:.3f}] tooth pitches")
    # an isolated event: far from the window the difference is small
    far = (avg_f.angle_rad < lo - np.pi / 2) | (avg_f.angle_rad > hi + np.pi / 2)
    assert d[far].max() < 0.2 * d.max()
    # on the preset too the sidebands z1 +- 2 grow tenfold (z1 +- 1 less: h1 puts 3.6e-7 rad there)
    a0 = nominal.order_amplitudes(SIDEBANDS)
    af = fault.order_amplitudes(SIDEBANDS)
    assert af[0] / a0[0] > 10 and af[3] / a0[3] > 10, af / a0
    assert af[1] / a0[1] > 1.5 and af[2] / a0[2] > 1.1, af / a0


def test_tooth_fault_width_option(preset):
    m = with_effect(preset, "tooth_fault", {"tooth": 3, "depth": 0.3, "width_mesh_periods": 1.0})
    assert m["effects.tooth_fault.width_mesh_periods"] == 1.0
    assert m["effects.tooth_fault.tooth"] == 3 and m["effects.tooth_fault.depth"] == 0.3


# ------------------------------------------------------------------------------------------------
# runout
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order, phase", [(2, 0.0), (5, 1.0)])
def test_runout_raises_its_shaft_order_by_its_amplitude(preset, order, phase):
    """Quasi-static (order 5 at 1000 rpm is 83 Hz, fn 2474 Hz): the DTE follows the static TE."""
    A = 1e-5
    nominal = simulate(preset, 1000.0, 5000.0, rtol=RTOL)
    r = simulate(with_effect(preset, "runout", {"order": order, "amplitude": A, "phase": phase}), 1000.0, 5000.0,
                 rtol=RTOL)
    change = r.order_amplitudes([order])[0] - nominal.order_amplitudes([order])[0]
    if phase == 0.0:  # in phase with h2 = +2.55e-5: amplitudes add
        assert change == pytest.approx(A, rel=0.10), f"order {order}: amplitude change {change:.4e} rad, runout {A}"
    diff = r.dte - nominal.dte
    got = order_amplitudes(diff, 1, [order])[0]
    assert got == pytest.approx(A, rel=0.10), f"order {order}: DTE difference {got:.4e} rad, runout {A}"
    ph = order_phases(diff, 1, [order])[0]
    assert abs(np.angle(np.exp(1j * (ph - phase)))) < 0.05, f"order {order}: phase {ph:.4f}, runout phase {phase}"
    # nothing at the neighbouring orders
    others = order_amplitudes(diff, 1, [order - 1, order + 1])
    assert others.max() < 0.02 * A, others


def test_runout_at_a_high_order(preset):
    """Orders > 6 are kept apart from the shaft-order table in the core."""
    A = 5e-6
    nominal = simulate(preset, 2000.0, 5000.0, rtol=RTOL)
    r = simulate(with_effect(preset, "runout", {"order": 9, "amplitude": A}), 2000.0, 5000.0, rtol=RTOL)
    got = order_amplitudes(r.dte - nominal.dte, 1, [9])[0]
    assert got == pytest.approx(A, rel=0.10)


# ------------------------------------------------------------------------------------------------
# torque ripple
# ------------------------------------------------------------------------------------------------


def _ripple_line(nominal, rippled, max_order: float = 40.0) -> tuple[float, float]:
    """(order, amplitude) of the largest line of the DTE difference below max_order (the mesh-order
    sidebands of the ripple lie above it)."""
    o, a = order_spectrum(rippled.dte - nominal.dte, rippled.revolutions)
    keep = (o > 0) & (o < max_order)
    k = int(np.argmax(np.where(keep, a, 0.0)))
    return float(o[k]), float(a[k])


@pytest.fixture(scope="module")
def nominal_2rev(preset):
    return {rpm: simulate(preset, rpm, 5000.0, revolutions=2, rtol=RTOL) for rpm in (1000.0, 2400.0)}


@pytest.mark.parametrize("rpm", [1000.0, 2400.0])
def test_ripple_fixed_in_hz_moves_in_order_with_speed(preset, nominal_2rev, rpm):
    f = 200.0
    r = simulate(with_effect(preset, "torque_ripple", {"frequency_hz": f, "amplitude": 0.05}), rpm, 5000.0,
                 revolutions=2, rtol=RTOL)
    order, amp = _ripple_line(nominal_2rev[rpm], r)
    want = f / (rpm / 60.0)  # 12 at 1000 rpm, 5 at 2400 rpm
    assert abs(order - want) <= 0.5, f"{rpm:g} rpm: ripple line at order {order}, expected {want:.2f}"
    assert amp > 1e-6


@pytest.mark.parametrize("rpm", [1000.0, 2400.0])
def test_ripple_at_an_order_stays_at_that_order(preset, nominal_2rev, rpm):
    r = simulate(with_effect(preset, "torque_ripple", {"order": 7, "amplitude": 0.05}), rpm, 5000.0,
                 revolutions=2, rtol=RTOL)
    order, amp = _ripple_line(nominal_2rev[rpm], r)
    assert order == 7.0, f"{rpm:g} rpm: ripple line at order {order}, expected 7"
    assert amp > 1e-6
    assert r.periodic  # an integer order keeps the record periodic over the revolution


# ------------------------------------------------------------------------------------------------
# shaft compliance
# ------------------------------------------------------------------------------------------------

# A linear gear pair (n = 1, constant stiffness, shift TE with one mesh-order line) so that the
# coupled modes are those of three inertias and two springs, computed by hand below.
LINEAR = {"mesh.exponent": 1.0, "mesh.stiffness_harmonics": 0, "te.combine": "shift",
          "te.shaft_orders_rad": [0.0, 0.0, 0.0, 0.0], "te.mesh_orders_rad": [7.9473e-6, 0.0, 0.0]}


def _coupled_modes_hz(model, shaft_hz: float, ratio: float) -> np.ndarray:
    """Nonzero natural frequencies of motor (ratio I1) -- shaft -- pinion I1 -- mesh -- gear I2."""
    g = model.geometry
    I1, I2 = model["gear.inertia_kgm2"]
    rb1, rb2 = g["base_radius_m"]
    # the quoted me scales the inertias alike: mesh stiffness k0 with inertias scaled by me/me_derived
    km = model["mesh.stiffness_N_per_m"] * g["derived_equivalent_mass_kg"] / g["equivalent_mass_kg"]
    I0 = ratio * I1
    ks = (2 * np.pi * shaft_hz) ** 2 / (1 / I0 + 1 / I1)
    M = np.diag([I0, I1, I2])
    K = np.array([[ks, -ks, 0.0], [-ks, ks + km * rb1 ** 2, -km * rb1 * rb2], [0.0, -km * rb1 * rb2, km * rb2 ** 2]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    return np.sqrt(w2[1:]) / (2 * np.pi)


def test_shaft_compliance_adds_a_resonance_at_the_coupled_mode(preset):
    lin = preset.with_overrides(LINEAR)
    shaft_hz, ratio = 1200.0, 1.0
    f_low, f_high = _coupled_modes_hz(lin, shaft_hz, ratio)
    assert 990.0 < f_low < 1010.0 and f_high > 2500.0  # 1003 Hz and 2560 Hz
    comp = with_effect(lin, "shaft_compliance", {"frequency_hz": shaft_hz, "inertia_ratio": ratio,
                                                 "damping_ratio": 0.05})
    np.testing.assert_allclose(analysis.linear_modes_hz(comp, 5000.0), [f_low, f_high], rtol=1e-9)
    np.testing.assert_allclose(analysis.linear_modes_hz(lin, 5000.0), [lin.geometry["natural_frequency_hz"]],
                               rtol=1e-12)
    rpm_c = 60.0 * f_low / Z1  # mesh frequency on the low coupled mode: 986.6 rpm
    rpm = np.round(rpm_c * np.linspace(0.94, 1.06, 7), 1)
    ds = sweep(comp, rpm, 5000.0, rtol=RTOL, progress=False)
    nom = sweep(lin, rpm[[0, 3, 6]], 5000.0, rtol=RTOL, progress=False)
    df = ds["df"].values.ravel()
    df_nom = nom["df"].values.ravel()
    k = int(np.argmax(df))
    assert 0 < k < rpm.size - 1, f"DF with shaft compliance {df} peaks at the edge of {rpm}"
    assert abs(rpm[k] - rpm_c) <= 0.021 * rpm_c, f"DF peak at {rpm[k]} rpm; coupled mode at {rpm_c:.1f} rpm"
    # the nominal (one-DOF) model has no resonance there: its DF only rises towards the mesh mode
    # (fm = fn at 2433 rpm), and stays far lower
    assert np.all(np.diff(df_nom) > 0), f"nominal DF {df_nom} at {rpm[[0, 3, 6]]} rpm"
    assert df[k] - 1.0 > 3.0 * (df_nom[1] - 1.0), f"DF - 1 at the mode: {df[k] - 1:.4f} vs nominal {df_nom[1] - 1:.4f}"


def test_stiff_shaft_limit_is_the_one_dof_model(preset):
    """A very stiff shaft: the motor inertia rides on the pinion. Both models derive me from their
    inertias; xi is relative to each model's me, so the lumped model's xi is scaled to keep the
    same damping coefficient c = 2 xi sqrt(k0 me)."""
    base = preset.with_overrides(remove=["mesh.equivalent_mass_kg"])
    I1, I2 = base["gear.inertia_kgm2"]
    ratio = 1.0
    me3 = base.geometry["equivalent_mass_kg"]
    lumped = base.with_overrides({"gear.inertia_kgm2": [I1 * (1 + ratio), I2]})
    me1 = lumped.geometry["equivalent_mass_kg"]
    assert me3 == pytest.approx(4.11297, abs=1e-5) and me1 == pytest.approx(5.49725, abs=1e-5)
    lumped = lumped.with_overrides({"mesh.damping_ratio": base["mesh.damping_ratio"] * math.sqrt(me3 / me1)})
    stiff = with_effect(base, "shaft_compliance", {"frequency_hz": 2e5, "inertia_ratio": ratio})
    kw = dict(rtol=1e-8, method="bdf", nonlinear="newton", max_extra_revolutions=0)
    r1 = simulate(lumped, 2000.0, 5000.0, **kw)
    r3 = simulate(stiff, 2000.0, 5000.0, **kw)
    assert abs(r3.df - r1.df) < 1e-4 * r1.df, f"DF 3-DOF {r3.df!r} vs lumped {r1.df!r}"
    assert r3.smf == r1.smf
    np.testing.assert_allclose(r3.dte, r1.dte, atol=1e-3 * np.ptp(r1.dte))


# ------------------------------------------------------------------------------------------------
# effect_overrides / parse_effect
# ------------------------------------------------------------------------------------------------


def test_catalogue_names_are_those_of_data_md():
    assert set(CATALOGUE) == {"tooth_fault", "runout", "torque_ripple", "shaft_compliance", "mesh_stiffness", "damping",
                              "contact_exponent", "encoder_eccentricity", "backlash"}
    assert set(registry()) == set(CATALOGUE)


def test_effect_overrides_parameter_names(preset):
    assert effect_overrides(preset, "tooth_fault", {"tooth": 17, "depth": 0.11}) == {
        "effects.tooth_fault.tooth": 17, "effects.tooth_fault.depth": 0.11}
    assert effect_overrides(preset, "runout", {"order": 2.0, "amplitude": 1e-6, "phase": 0.5}) == {
        "effects.runout.order": 2, "effects.runout.amplitude_rad": 1e-6, "effects.runout.phase_rad": 0.5}
    # the TOML key names are accepted too
    assert effect_overrides(preset, "runout", {"order": 3, "amplitude_rad": 2e-6, "phase_rad": 0.1}) == {
        "effects.runout.order": 3, "effects.runout.amplitude_rad": 2e-6, "effects.runout.phase_rad": 0.1}
    assert effect_overrides(preset, "torque_ripple", {"frequency_hz": 50, "amplitude": 0.02}) == {
        "effects.torque_ripple.frequency_hz": 50.0, "effects.torque_ripple.amplitude": 0.02,
        "effects.torque_ripple.location": "pinion"}   # written: the model's default is the motor once a shaft is added
    assert effect_overrides(preset, "torque_ripple", {"order": 3, "amplitude": 0.02}) == {
        "effects.torque_ripple.order": 3.0, "effects.torque_ripple.amplitude": 0.02,
        "effects.torque_ripple.location": "pinion"}
    assert effect_overrides(preset, "shaft_compliance", {"frequency_hz": 900, "inertia_ratio": 2}) == {
        "effects.shaft_compliance.frequency_hz": 900.0, "effects.shaft_compliance.inertia_ratio": 2.0}
    assert effect_overrides(preset, "mesh_stiffness", {"scale": 1.1}) == {
        "mesh.stiffness_N_per_m": pytest.approx(9.9455e8 * 1.1, rel=1e-15)}
    assert effect_overrides(preset, "damping", {"xi": 0.05}) == {"mesh.damping_ratio": 0.05}
    assert effect_overrides(preset, "contact_exponent", {"n": 1.0}) == {"mesh.exponent": 1.0}
    for name, params in (("tooth_fault", {"tooth": 17, "depth": 0.11}), ("runout", {"order": 2, "amplitude": 1e-6}),
                         ("shaft_compliance", {"frequency_hz": 900, "inertia_ratio": 2}),
                         ("mesh_stiffness", {"scale": 0.9})):
        m = with_effect(preset, name, params)
        for k, v in effect_overrides(preset, name, params).items():
            assert m[k] == v
    assert with_effect(preset, None) is preset and with_effect(preset, "none") is preset


@pytest.mark.parametrize("name, params, match", [
    ("crack", {"depth": 0.1}, r"crack.*tooth_fault"),
    ("tooth_fault", {"tooth": 3, "depth": 0.1, "angle": 2}, r"unknown parameter.*angle"),
    ("tooth_fault", {"tooth": 3}, r"missing parameter.*depth"),
    ("tooth_fault", {"tooth": 2.5, "depth": 0.1}, r"tooth must be an integer"),
    ("runout", {"order": 1.5, "amplitude": 1e-6}, r"order must be an integer"),
    ("damping", {"zeta": 0.1}, r"unknown parameter.*zeta"),
])
def test_effect_overrides_errors(preset, name, params, match):
    with pytest.raises(ValueError, match=match):
        effect_overrides(preset, name, params)


def test_with_effect_out_of_range_value_names_the_key(preset):
    with pytest.raises(ValueError, match="effects.tooth_fault"):
        with_effect(preset, "tooth_fault", {"tooth": 3, "depth": -0.5})
    with pytest.raises(ValueError, match="effects.tooth_fault"):
        with_effect(preset, "tooth_fault", {"tooth": 99, "depth": 0.1})  # only 61 teeth


def test_parse_effect():
    assert parse_effect("tooth_fault:tooth=17,depth=0.1") == ("tooth_fault", {"tooth": 17, "depth": 0.1})
    name, p = parse_effect(" runout : order=2, amplitude=1e-6 ")
    assert name == "runout" and p == {"order": 2, "amplitude": 1e-6} and isinstance(p["order"], int)
    assert parse_effect("torque_ripple:frequency_hz=50.5,amplitude=0.02") == (
        "torque_ripple", {"frequency_hz": 50.5, "amplitude": 0.02})
    assert parse_effect("damping:xi=0.05") == ("damping", {"xi": 0.05})


@pytest.mark.parametrize("text, match", [
    ("crack:depth=0.1", r"unknown effect 'crack'"),
    ("tooth_fault:tooth=17", r"missing parameter.*depth"),
    ("tooth_fault:tooth=17,depth", r"expected key=value"),
    ("tooth_fault:tooth=17,depth=deep", r"depth.*not a number"),
    ("", r"unknown effect"),
])
def test_parse_effect_errors(text, match):
    with pytest.raises(ValueError, match=match):
        parse_effect(text)
