"""The fits of the diagnosis: what each device of gearcore.diagnosis.fit buys, on numbers that can
fail — the fit coordinates of a shaft mode (closed form), the evaluator's key, an encoder error
solved by linear least squares at no simulation, and a fault window of another shape read by its
loss area and centroid (the truth's window is not the fitted sin^2)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import gearcore
from diagnosis_cases import diagnosis_problem, make_set
from gearcore.diagnosis import diagnose
from gearcore.diagnosis.compare import _model_key
from gearcore.diagnosis.effects import shaft_compliance
from support.hidden_effects import _fault_moments


def test_shaft_mode_coordinates_follow_the_valley():
    """Open frequency and inertia ratio trade off along a valley on which the lower coupled mode
    stays put: (900 Hz, 2) and (932 Hz, 2.86) — where an earlier fit stopped — share it to 0.2 %,
    and the map back to the open frequency is exact."""
    m = gearcore.load_model("chen2014")
    a = shaft_compliance._to_fit(m, {"frequency_hz": 900.0, "inertia_ratio": 2.0})["coupled_hz"]
    b = shaft_compliance._to_fit(m, {"frequency_hz": 932.0, "inertia_ratio": 2.86})["coupled_hz"]
    assert b / a - 1 == pytest.approx(0.0, abs=2e-3)
    assert a < 900.0  # the mesh's compliance lowers the motor-pinion mode
    for f, r in ((30.0, 0.3), (900.0, 2.0), (4000.0, 10.0)):
        c = shaft_compliance._to_fit(m, {"frequency_hz": f, "inertia_ratio": r})
        back = shaft_compliance._from_fit(m, {"inertia_ratio": r, **c})
        assert back["frequency_hz"] == pytest.approx(f, rel=1e-9) and "coupled_hz" not in back
    # rigid shaft: the lower mode tends to motor+pinion against the gear on the mesh, never above it
    i1, i2 = m["gear.inertia_kgm2"]
    rb1, rb2 = m.geometry["base_radius_m"]
    k0 = m["mesh.stiffness_N_per_m"]
    rigid = math.sqrt(k0 * (rb1 ** 2 / (3.0 * i1) + rb2 ** 2 / i2)) / (2 * math.pi)
    assert shaft_compliance._lower_mode_hz(m, 1e6, 2.0) == pytest.approx(rigid, rel=1e-3)
    assert shaft_compliance._from_fit(m, {"inertia_ratio": 2.0, "coupled_hz": 1.5 * rigid})["frequency_hz"] == 1e5


def test_evaluator_key_ignores_round_off():
    """A value that went through a change of parameters (amplitude and phase from their quadrature
    pair) is the same model: one cached response."""
    m = gearcore.load_model("chen2014")
    a = m.with_overrides({"effects.runout.order": 3, "effects.runout.amplitude_rad": 2e-5})
    b = m.with_overrides({"effects.runout.order": 3, "effects.runout.amplitude_rad": math.hypot(2e-5 * 0.6, 2e-5 * 0.8)})
    c = m.with_overrides({"effects.runout.order": 3, "effects.runout.amplitude_rad": 2.0001e-5})
    assert _model_key(a) == _model_key(b) != _model_key(c)


@pytest.mark.slow
def test_encoder_error_costs_no_simulation(tmp_path):
    """An encoder's angle error enters the measured DTE linearly: screened and fitted by linear
    least squares on the nominal's responses, it costs no simulation beyond those (one per point and
    speed estimate). The truth's error is not one sinusoid but a disc's: order 5 and a fifth of it at
    order 10, read at the drifting rig's angle. Both orders are named (the catalogue's encoder error
    is one order; its terms add), order 5 to 1 % in amplitude and 0.01 rad in phase, order 10 to 5 %,
    and the verdict is complete.
    (Before an effect measured in the sensor could be named twice: order 5 alone, complete false.)"""
    def term(theta1):
        return 3e-6 * np.sin(5 * theta1 + 0.4) + 6e-7 * np.sin(10 * theta1 - 1.1)
    path = make_set(tmp_path / "s", speeds=(700.0, 1300.0, 1900.0), measurement_term=term, seed=3)
    d = diagnose(path, effects=["encoder_eccentricity"])
    assert d.verdict == "encoder_eccentricity", d.explain()
    found = sorted((c["parameters"] for c in d.causes), key=lambda p: p["order"])
    assert [p["order"] for p in found] == [5, 10] and all(p.get("shaft", "pinion") == "pinion" for p in found)
    # (the order-10 term is 3.7 x the noise per line: 1.3 % and 0.017 rad off measured)
    for p, (a, ph, tol) in zip(found, [(3e-6, 0.4, 0.01), (6e-7, -1.1, 0.05)]):
        assert p["amplitude"] == pytest.approx(a, rel=tol)
        assert abs(math.remainder(p["phase"] - ph, 2 * math.pi)) < tol
    # the nominal at each point (once more when the residual refines the measured speeds: the
    # rig's speed drifts; once per cause), nothing else
    assert d.simulations <= 2 * d.points
    assert d.complete


@pytest.mark.slow
def test_triangular_window_loss_area_and_centroid(tmp_path):
    """The truth's loss is a triangle one mesh period wide (depth 0.2), a shape outside the fit's
    family (sin^2 halves, tapered): tooth exact, the loss area (against 0.2 x 1 / 2) within 10 % and
    its centroid (the tooth's entry + 0.5 mesh period) within 0.1 mesh period — read below a quarter
    of the mesh frequency, where the window's shape does not show. An earlier fit named tooth 11,
    45 % low. The window's shape fitted twice (from the start and from the plain form's optimum)
    costs simulations: 42.5 a point here (4 points), against at most 25 with the sin^2 alone."""
    path = make_set(tmp_path / "s", [("tooth_fault", {"tooth": 12, "depth": 0.2})],
                    {"effects.tooth_fault.window": "triangular", "effects.tooth_fault.width_mesh_periods": 1.0})
    d = diagnose(path, effects=["tooth_fault", "mesh_stiffness"])
    assert d.verdict == "tooth_fault", d.explain()
    p = d.causes[0]["parameters"]
    assert p["tooth"] == 12
    area, centre = _fault_moments(p, {}, gearcore.load_model("chen2014"))   # of the fitted window's shape
    assert area == pytest.approx(0.2 * 1.0 / 2, rel=0.10), p
    assert p["tooth"] + centre == pytest.approx(12.5, abs=0.1), p
    assert d.simulations / d.points <= 50


def test_choice_parameters_are_judged_exactly():
    """A choice (where a ripple acts, which shaft) is right or wrong, whatever tolerance it carries:
    the suite's judge once crashed converting 'motor' to a number."""
    from gearcore.diagnosis.registry import AMPLITUDE, spec
    location = spec("torque_ripple").parameter("location")
    assert location.tolerance.accepts("pinion", "pinion") and not location.tolerance.accepts("motor", "pinion")
    assert location.tolerance.error("motor", "pinion") == 1.0
    assert AMPLITUDE.accepts("motor", "motor") and not AMPLITUDE.accepts("motor", "pinion")


@pytest.mark.slow
def test_a_fit_that_cannot_beat_the_set_without_it_gives_up(tmp_path):
    """levenberg_marquardt's give_up: a shaft mode started at 1500 Hz on a set with none (a tooth
    fault) starts far above the chi2 without it and cannot come below it. Given that chi2 it stops
    after a few iterations (infinite chi2, the other records not evaluated) at under half the
    simulations of the fit run out (measured: 14 against 40); run out, it indeed ends above that
    chi2 (77 times it) — the step's test would have refused it, so giving up changes no answer."""
    from gearcore.diagnosis.fit import Cause, levenberg_marquardt, whitened_vector
    from gearcore.diagnosis.registry import spec

    path = make_set(tmp_path / "s", [("tooth_fault", {"tooth": 12, "depth": 0.15})], speeds=(700.0, 1300.0, 1900.0))
    p = diagnosis_problem(path)
    start = Cause(spec("shaft_compliance"), {"frequency_hz": 1500.0, "inertia_ratio": 2.0, "damping_ratio": 0.02})
    base = whitened_vector(p.residuals([], p.train_idx), p.train_blocks)
    give_up = float(base @ base)
    calls = p.ev.calls
    _, chi_given_up, unc = levenberg_marquardt(p, [], [start], p.train_idx, p.train_blocks, max_iter=16,
                                               give_up=give_up)
    spent_given_up = p.ev.calls - calls
    p.ev.cache.clear()
    calls = p.ev.calls
    _, chi_full, _ = levenberg_marquardt(p, [], [start], p.train_idx, p.train_blocks, max_iter=16)
    spent_full = p.ev.calls - calls
    p.ev.close()
    assert chi_given_up == math.inf and unc == {}
    assert chi_full > give_up
    assert spent_given_up <= 0.5 * spent_full, (spent_given_up, spent_full)
