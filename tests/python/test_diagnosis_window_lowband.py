"""The tooth fault's loss area read where the window's shape does not show: the depth is refitted
on the lines below min(1/4 of the mesh frequency, 0.3 cycles across the fitted window)
(effects/tooth_fault._low_band_fraction). Fixed at a quarter of the mesh frequency, a rectangular
loss 2.985 mesh periods wide fitted by the sin^2 window (capped at 3) came out 22.7 % low in area
(suite case #19). The truths here are of other shapes than sin^2, where the fit's window starts."""
from __future__ import annotations

import numpy as np
import pytest

import gearcore
from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose, search
from gearcore.diagnosis.effects import tooth_fault
from support.hidden_effects import _fault_moments, _loss_moments, window_shape

MODEL = gearcore.load_model("chen2014")

U = (np.arange(4000) + 0.5) / 4000


def _spectrum(window: str, width: float, nu: np.ndarray, peak_fraction: float = 0.2) -> np.ndarray:
    """Fourier transform of a unit-depth loss of that window over [0, width) mesh periods at nu
    cycles a mesh period."""
    w = window_shape(window, U, peak_fraction)
    s = U * width
    return (w[None, :] * np.exp(-2j * np.pi * nu[:, None] * s[None, :])).sum(axis=1) * width / U.size


@pytest.mark.parametrize("window", ["rectangular", "triangular", "asymmetric"])
@pytest.mark.parametrize("width", [0.3, 1.0, 2.0, 2.985])
def test_low_band_holds_the_area_whatever_the_shape(window, width):
    """A sin^2 window of the truth's width and centroid, its depth fitted by least squares on the
    low band of its own width, has the truth's area within 10 % (the tolerance of the judge)."""
    fit_width = min(width, 3.0)
    nu = np.linspace(1.0 / 61, tooth_fault._low_band_fraction({"width": fit_width}), 24)   # the preset's 61 teeth
    area0, centre0 = _loss_moments(1.0, width, 0.0, window, 0.2)
    truth = _spectrum(window, width, nu) * np.exp(2j * np.pi * nu * centre0)   # both centred at 0
    model = _spectrum("sin2", fit_width, nu) * np.exp(2j * np.pi * nu * fit_width / 2)
    depth = float(np.real(np.vdot(model, truth)) / np.real(np.vdot(model, model)))
    assert depth * fit_width * 0.5 == pytest.approx(area0, rel=0.10)


def test_quarter_band_was_too_wide_for_a_wide_flat_loss():
    """The same least squares on the old fixed band (a quarter of the mesh frequency) misses the
    rectangle 2.985 wide by about the 23 % the suite saw: the width-dependent band is what fixes it."""
    nu = np.linspace(1.0 / 61, 0.25, 24)
    truth = _spectrum("rectangular", 2.985, nu) * np.exp(1j * np.pi * nu * 2.985)
    model = _spectrum("sin2", 3.0, nu) * np.exp(1j * np.pi * nu * 3.0)
    depth = float(np.real(np.vdot(model, truth)) / np.real(np.vdot(model, model)))
    assert depth * 1.5 / 2.985 < 0.85
    assert tooth_fault._low_band_fraction({"width": 1.0}) == 0.25      # narrow windows: as before
    assert tooth_fault._low_band_fraction({"width": 3.0}) * 61 >= search.LOW_BAND_ORDERS   # the preset's pinion: still refitted


@pytest.fixture(scope="module")
def wide_rectangle(tmp_path_factory):
    """A rectangular loss 2.8 mesh periods wide (the fit's window is sin^2, at most 3 wide),
    through the rig chain (speed error, drift, coloured noise), diagnosed: (parameters, truth's
    area, truth's centroid from tooth 0's entry)."""
    truth = {"tooth": 20, "depth": 0.08, "width": 2.8, "offset": 0.1}
    path = make_set(tmp_path_factory.mktemp("rect") / "s", [("tooth_fault", truth)],
                    {"effects.tooth_fault.window": "rectangular"}, speeds=(900.0, 1700.0, 2500.0))
    d = diagnose(path, effects=["tooth_fault"], workers=2)
    assert d.verdict == "tooth_fault", d.explain()
    area0, centre0 = _loss_moments(0.08, 2.8, 0.1, "rectangular", 0.2)
    return d.causes[0]["parameters"], area0, 20 + centre0


@pytest.mark.slow
def test_wide_rectangular_window_area(wide_rectangle):
    """Tooth exact and the loss area within 10 % (the quarter band gave -17 % in the spectral model
    above, -22.7 % on suite case #19)."""
    p, area0, _ = wide_rectangle
    assert p["tooth"] == 20, p
    area, _ = _fault_moments(p, {}, MODEL)   # of the fitted window's shape
    assert area == pytest.approx(area0, rel=0.10), p


@pytest.mark.slow
def test_wide_rectangular_window_centroid(wide_rectangle):
    """Centred within 0.1 mesh period: with the window's shape fitted (a sin^2 capped at 3 mesh
    periods sat 0.17 late on this 3-speed set)."""
    p, _, centre0 = wide_rectangle
    _, centre = _fault_moments(p, {}, MODEL)
    assert p["tooth"] + centre == pytest.approx(centre0, abs=0.1), p
