"""What the data can determine of a shaft mode (no simulation): the low starts that reach a mode
below every mesh frequency, the statement that a shaft whose upper coupled mode makes no resonance
in the band has no measurable open frequency or inertia ratio, and the judge that accepts that
statement only where the truth's mode is really above the band."""
from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from scipy.optimize import fsolve

import gearcore
from gearcore.analysis import linear_modes_hz
from gearcore.diagnosis.effects import shaft_compliance as sc
from gearcore.synth import Cause

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from support.hidden_effects import Case, judge  # noqa: E402

MODEL = gearcore.load_model("chen2014")
TORQUES = (500.0, 5000.0)


def _sig(speeds_rpm, band_hz=6400.0, low_band=(1e4, 300)):
    recs = [SimpleNamespace(rpm=s, torque=5000.0) for s in speeds_rpm]
    return SimpleNamespace(recs=recs, model=MODEL, band_limit_hz=band_hz, low_band_excess=lambda fraction: low_band)


def test_low_starts_cover_20_hz_to_the_lowest_mesh_frequency():
    """A factor 2 apart, one in each cell from 20 Hz to the lowest record's mesh frequency (400 rpm x
    61 teeth = 407 Hz), at the middle ratio and damping: the suite's low modes (55 Hz, 98 Hz) are
    within 1.2x of one."""
    low = sc._low_hz(_sig((400.0, 1000.0, 2800.0)))
    assert low == pytest.approx([28.28, 56.57, 113.14, 226.27], rel=1e-3)
    assert all(20.0 <= f < 400.0 * 61 / 60 for f in low)
    for truth in (54.96, 97.92):
        assert min(abs(math.log(f / truth)) for f in low) < math.log(1.2)
    # faster records: the cells end lower than their lowest mesh line
    assert max(sc._low_hz(_sig((1500.0, 2500.0)))) < 1500.0 * 61 / 60
    assert sc._low_hz(_sig((10.0,))) == []   # mesh line below 20 Hz: no cell
    # the low band at the noise (300 Hann bins, correlated: 1-sigma 48; the excess within the
    # Gamma law's 1 % tail, 119): no low start
    assert sc._low_hz(_sig((400.0, 1000.0), low_band=(110.0, 300))) == []
    assert len(sc._low_hz(_sig((400.0, 1000.0), low_band=(125.0, 300)))) == 4


def test_undetermined_where_the_upper_mode_makes_no_resonance_in_the_band():
    # the suite's in-band shafts as fitted: every number stands
    for f, r, z in ((774.9, 2.281, 0.0507), (526.3, 2.446, 0.0171), (3696.8, 1.493, 0.0257),
                    (2387.6, 7.827, 0.0888), (4771.1, 0.8397, 0.0581), (97.9, 2.64, 0.074)):
        assert sc.undetermined(MODEL, {"frequency_hz": f, "inertia_ratio": r, "damping_ratio": z}, 6400.0, TORQUES) == {}
    # the upper mode above the band: neither number
    why = sc.undetermined(MODEL, {"frequency_hz": 8630.0, "inertia_ratio": 6.145, "damping_ratio": 0.095}, 6400.0, TORQUES)
    assert set(why) == {"frequency_hz", "inertia_ratio"} and "above the 6400 Hz band" in why["frequency_hz"]
    # in the band with a larger record band, measured
    assert sc.undetermined(MODEL, {"frequency_hz": 8630.0, "inertia_ratio": 6.145, "damping_ratio": 0.095},
                           10000.0, TORQUES) == {}
    # suite case #63's fit: 2821 Hz damped at 0.355, no resonance
    why = sc.undetermined(MODEL, {"frequency_hz": 2821.4, "inertia_ratio": 2.375, "damping_ratio": 0.355}, 6400.0, TORQUES)
    assert set(why) == {"frequency_hz", "inertia_ratio"} and "no resonance" in why["frequency_hz"]


def _lower(f_hz, ratio, n, torque):
    m = MODEL.with_overrides({"effects.shaft_compliance.frequency_hz": f_hz,
                              "effects.shaft_compliance.inertia_ratio": ratio, "mesh.exponent": n})
    return linear_modes_hz(m, torque)[0]


def test_above_the_band_the_open_frequency_cannot_be_measured():
    """Why: the band shows the lower coupled modes at the two loads; a shaft at 8630 Hz (ratio 6.14)
    and a rigid one at ratio 8.4 with the contact exponent 1 % off make the same ones exactly, so
    neither the open frequency nor the ratio (to its 10 %) is in the data."""
    n0 = float(MODEL["mesh.exponent"])
    target = [_lower(8629.6, 6.1449, n0, t) for t in TORQUES]

    def gap(x):
        return [math.log(_lower(1e5, math.exp(x[0]), x[1], t) / y) for t, y in zip(TORQUES, target)]
    x = fsolve(gap, [math.log(6.1449), n0], xtol=1e-12)
    assert max(abs(g) for g in gap(x)) < 1e-9
    assert abs(x[1] / n0 - 1.0) < 0.012            # a mesh law within ~1 %
    assert math.exp(x[0]) / 6.1449 - 1.0 > 0.3      # the ratio 30 % off


def _shaft_case(params):
    return Case(seed=1, causes=(Cause("shaft_compliance", params),))


def _doc(fitted, not_identifiable=None):
    return {"verdict": "shaft_compliance", "complete": False, "indistinguishable": [],
            "not_identifiable": not_identifiable or {},
            "causes": [{"effect": "shaft_compliance", "parameters": fitted}]}


def test_judge_accepts_the_statement_only_where_the_mode_is_above_the_band():
    above = _shaft_case({"frequency_hz": 8630.0, "inertia_ratio": 6.145, "damping_ratio": 0.095})
    wrong = {"frequency_hz": 2821.4, "inertia_ratio": 2.375, "damping_ratio": 0.355}
    said = {"shaft_compliance.frequency_hz": "...", "shaft_compliance.inertia_ratio": "..."}
    # a precise wrong number without the statement: rejected
    j = judge(above, _doc(wrong))
    assert not j.ok and any("frequency_hz" in f for f in j.failures) and any("inertia_ratio" in f for f in j.failures)
    # with it: accepted
    assert judge(above, _doc(wrong, said)).ok
    # the statement for one parameter excuses that one only
    j = judge(above, _doc(wrong, {"shaft_compliance.frequency_hz": "..."}))
    assert [f for f in j.failures if "shaft_compliance" in f] == [f for f in j.failures if "inertia_ratio" in f] != []
    # a mode in the band: the statement excuses nothing
    inband = _shaft_case({"frequency_hz": 2387.0, "inertia_ratio": 7.817, "damping_ratio": 0.089})
    j = judge(inband, _doc(wrong, said))
    assert not j.ok and any("frequency_hz" in f for f in j.failures)
    assert judge(inband, _doc({"frequency_hz": 2390.0, "inertia_ratio": 7.9, "damping_ratio": 0.09})).ok
