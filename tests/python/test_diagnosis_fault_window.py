"""The tooth fault's window fitted, not assumed: a wide window's start read from the middle of the
synchronous average's deviation (not its peak, which a sudden loss puts at an edge), and a
window start free to move a tooth from where its start put it (an earlier fit stopped at the
offset's old +-0.5 bound, one tooth off or on a wide shallow window)."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import gearcore
from diagnosis_cases import make_set
from gearcore.diagnosis import diagnose
from gearcore.diagnosis.effects import tooth_fault
from gearcore.diagnosis.signature import Signature
from support.hidden_effects import _fault_moments


def _plateau_signature(first: float, last: float) -> tuple[Signature, int]:
    """A signature of one record whose residual is a plateau from tooth ``first`` to ``last`` of
    the pinion with spikes at its edges (a sudden loss and return), no noise model (RMS 1)."""
    model = gearcore.load_model("chen2014")
    z = int(model["gear.teeth"][0])
    theta = np.linspace(0.0, 4 * np.pi, 64 * z, endpoint=False)
    teeth = (theta % (2 * np.pi)) / (2 * np.pi) * z
    res = np.where((teeth >= first) & (teeth < last), 1.0, 0.0)
    res += 0.3 * (np.abs(teeth - first) < 0.2)    # the loss's entry rings: the peak sits at the edge
    rec = SimpleNamespace(theta=theta, noise=None, band_hz=(0.0, 1e4))
    return Signature(model, [rec], [res], back_flank_contact=False), z


def test_wide_window_centred_on_the_deviation_not_its_peak():
    sig, z = _plateau_signature(10.0, 13.0)
    peak = sig.tsa_peak("pinion")[0] * z / (2 * math.pi)
    middle = sig.tsa_centroid("pinion") * z / (2 * math.pi)
    assert peak == pytest.approx(10.0, abs=0.4)          # at the edge
    assert middle == pytest.approx(11.5, abs=0.25)       # the plateau's middle
    starts = tooth_fault._starts(sig)
    wide = max(starts, key=lambda s: s["width"])
    assert wide["width"] == pytest.approx(3.0)
    # that start's window covers the plateau: it starts within a quarter mesh period of tooth 10
    assert wide["tooth"] + wide.get("offset", 0.0) == pytest.approx(10.0, abs=0.25)


def test_offset_fitted_beyond_half_a_mesh_period():
    """The offset's fit range lets a window start a tooth or more from its start's tooth; the
    result is still reported as the nearest tooth and an offset in [-0.5, 0.5)."""
    off = tooth_fault.SPEC.parameter("offset")
    assert off.low <= -1.0 and off.high >= 1.0
    model = gearcore.load_model("chen2014")
    p = tooth_fault._canonical(model, {"tooth": 5, "depth": 0.1, "width": 1.0, "offset": -1.3})
    assert p["tooth"] == 4 and p["offset"] == pytest.approx(-0.3)


@pytest.mark.slow
def test_narrow_shifted_sin2_window(tmp_path):
    """A narrow window (0.68 mesh period, starting 0.14 before the tooth's entry, depth 0.24; suite
    case #26 had it with a damping), not sin^2: asymmetric, its peak at 35 % of its width (a spall
    entered early). The fit's window has the truth's area (within 10 %) and centroid (within 0.05
    mesh period) and its width, not a wide shallow window stopped at the offset's bound. Its shape is
    not determined this narrow (the fit's peak came out at 0.07 of the width: a loss a fraction of a
    mesh period long shows its shape only in lines far above the mesh frequency)."""
    truth = {"tooth": 12, "depth": 0.24, "width": 0.68, "offset": -0.14}
    path = make_set(tmp_path / "s", [("tooth_fault", truth)],
                    {"effects.tooth_fault.window": "asymmetric", "effects.tooth_fault.peak_fraction": 0.35})
    d = diagnose(path, effects=["tooth_fault", "mesh_stiffness"])
    assert d.verdict == "tooth_fault", d.explain()
    model = gearcore.load_model("chen2014")
    p = d.causes[0]["parameters"]
    assert p["tooth"] == 12, p
    area, centre = _fault_moments(p, {}, model)
    area0, centre0 = _fault_moments(truth, {"effects.tooth_fault.window": "asymmetric",
                                            "effects.tooth_fault.peak_fraction": 0.35}, model)
    assert area == pytest.approx(area0, rel=0.10), p
    assert p["tooth"] + centre == pytest.approx(12 + centre0, abs=0.05), p
    assert p["width"] == pytest.approx(0.68, rel=0.15), p
