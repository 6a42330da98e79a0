"""A shaft mode below every mesh frequency beside another cause (suite case #55's kind): a torque
ripple on the pinion at a fractional order and a 60 Hz shaft damped hysteretically (one loss factor
for every frequency: per record the viscous equivalent, which the fitted model cannot have),
through the rig's sensor chain. The mode amplifies no line the prediction has and the residual's
energy peaks elsewhere, so neither the amplified-line starts nor the grid near the energy peak
reach it (the suite named `damping` in its place). The screening of the shaft's starts, with the
ripple known, is measured here (no fit: the full diagnosis of such a set is the suite's)."""
from __future__ import annotations

from gearcore.diagnosis import select
from gearcore.diagnosis.effects import shaft_compliance as sc
from gearcore.diagnosis.fit import Cause as FitCause
from gearcore.diagnosis.registry import spec
from gearcore.synth import Cause, hysteretic_shaft_damping

from diagnosis_cases import make_set

SPEEDS = (700.0, 1300.0, 1900.0)
RIPPLE = {"order": 24.82, "amplitude": 0.06, "phase": -2.9}


def test_low_shaft_mode_beside_a_ripple_is_screened_from_a_low_start(tmp_path, monkeypatch):
    truth = [Cause("torque_ripple", RIPPLE, {"effects.torque_ripple.location": "pinion"}),
             Cause("shaft_compliance", {"frequency_hz": 60.0, "inertia_ratio": 2.5},
                   point_keys=hysteretic_shaft_damping(0.3))]
    path = make_set(tmp_path / "s", truth_causes=truth, speeds=SPEEDS)
    seen = {}

    def screen_only(run):   # the ripple as known, one screening of the shaft and the damping
        ripple = FitCause(spec("torque_ripple"), {**RIPPLE, "location": "pinion"})
        run.specs = [spec("shaft_compliance"), spec("damping")]
        seen["ranked"] = run.screen([ripple], run.signature([ripple]))
        seen["chi0"] = run.screen_chi0
        seen["sims"] = run.p.ev.calls
        return []
    monkeypatch.setattr(select._Run, "select", screen_only)
    select.diagnose(path, effects=["torque_ripple", "shaft_compliance", "damping"])
    ranked = {c.name: (chi, c) for chi, c in seen["ranked"]}
    chi_shaft, shaft = ranked["shaft_compliance"]
    lowest_mesh_hz = min(SPEEDS) / 60.0 * 61
    # the best start is a low one, below every mesh line, and it screens better than the damping
    assert shaft.params["frequency_hz"] < lowest_mesh_hz
    assert shaft.params["frequency_hz"] in [f for f in sc._low_hz_for(lowest_mesh_hz, 6400.0)]
    assert chi_shaft < ranked["damping"][0]
    assert 1.0 - chi_shaft / seen["chi0"] > 0.5
    assert seen["sims"] < 80
