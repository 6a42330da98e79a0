"""A stiffness scale and a contact exponent are told apart best across loads.

With a contact force k0 B (delta/B)^n the mesh stiffness at a static load F is
n k0 (F / (k0 B))^((n-1)/n): a change of n acts at one load much like a change of k0, not alike at
two loads (n 1.5 -> 1.33 stiffens the mesh by 6 % at 5000 N m and by 29 % at 500 N m; a k0 scale
changes both alike). The screen's records (calibrate.screen_records) therefore hold one record of
each load first (suite case #71: both screening records at 5000 N m, the exponent's scan on top of
a k0 compromise stayed at its nominal n and the exponent was never fitted).

Both truths go through the rig chain of diagnosis_cases.RIG (speed error, drift, coloured noise).
The `[rig]` one is the fitted form itself, the control; the `[smoothed_wave]` one differs in form
from the fitted model: its stiffness wave is smoothed into ramps (outside the catalogue)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from diagnosis_cases import diagnosis_problem, make_set
from gearcore.diagnosis import calibrate
from gearcore.diagnosis.registry import spec

SMOOTHED = {"mesh.stiffness_wave": "smoothed", "mesh.transition_mesh_periods": 0.158}


def _fake(torques, mean_squares):
    problem = SimpleNamespace(train_idx=list(range(len(torques))), recs=[SimpleNamespace(torque=t) for t in torques])
    res = {i: np.full(4, np.sqrt(m)) if m is not None else None for i, m in enumerate(mean_squares)}
    return problem, res


def test_screen_records_hold_one_record_a_load():
    problem, res = _fake([5000.0, 5000.0, 500.0, 500.0, 5000.0], [9.0, 8.0, 1.0, 2.0, 7.0])
    assert calibrate.screen_records(problem, res) == [0, 3]      # the worst at 5000, the worst at 500
    problem, res = _fake([5000.0, 500.0, 1000.0, 500.0], [9.0, 8.0, 1.0, 2.0])
    assert calibrate.screen_records(problem, res) == [0, 1, 2]   # three loads: three records
    # one load: the two worst records (one cannot show a speed dependence); a record that did not
    # simulate comes last
    problem, res = _fake([5000.0] * 3, [1.0, None, 3.0])
    assert calibrate.screen_records(problem, res) == [2, 0]


@pytest.mark.parametrize("smoothed", [False, True], ids=["rig", "smoothed_wave"])
def test_exponent_scans_across_the_loads(tmp_path, smoothed):
    """n = 1.33 (preset 1.5) through the rig chain, at 1900 rpm and both loads: the exponent's scan
    over both loads' records (what screen_records keeps, above) finds n within 0.02 and leaves a fiftieth of the stiffness scan's chi2.
    Beside a smoothed stiffness wave a k0 scale leaves less than any single n (what suite case #71
    step 0 found): no one calibration is the answer there, and the exponent is found only with
    the stiffness and the damping refitted beside it."""
    path = make_set(tmp_path / "s", causes=[("contact_exponent", {"n": 1.33})], keys=SMOOTHED if smoothed else {},
                    speeds=(1900.0,), torques=(500.0, 5000.0))
    p = diagnosis_problem(path, with_nominal=False)
    try:
        idx = list(p.all_idx)   # one record a load, whatever the held-out split
        blocks = [b for b in p.blocks if b.rec in idx]
        scans = {name: calibrate.scan_start(p, [], spec(name), idx, blocks)
                 for name in ("mesh_stiffness", "contact_exponent")}
    finally:
        p.ev.close()
    assert sorted(p.recs[i].torque for i in idx) == [500.0, 5000.0]
    k0_left, n_left = scans["mesh_stiffness"][0], scans["contact_exponent"][0]
    if not smoothed:
        assert n_left < k0_left / 50.0
        assert scans["contact_exponent"][1].params["n"] == pytest.approx(1.33, abs=0.02)
    else:
        assert k0_left < n_left
