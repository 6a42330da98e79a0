"""Two encoders without an index: each record's pinion zero is the encoder's own, and the
diagnosis estimates the angle at the marker from the nominal model's response (compare.align_zero).
The data are the synthetic rig's (write_synth_angles draws each record's zeros from its seed), the
answer the angles it drew."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gearcore.data.measurement import read_measurement
from gearcore.diagnosis.compare import Evaluator, align_zero, measure_speeds, prepare
from gearcore.model import load_model
from gearcore.synth import Cause, SensorChain, synth, write_synth_angles

POINTS = ((1000.0, 5000.0), (1600.0, 500.0), (2200.0, 5000.0))
SEED = 11


def _aligned(tmp_path, model, causes):
    sensor = SensorChain(noise_rad=0.0, dc_offset_rad=0.0, anti_alias="none")
    pts = []
    for rpm, torque in POINTS:
        p, _ = synth(model, [rpm], [torque], causes=causes, sensor=sensor, revolutions=2, workers=1)
        pts += p
    out = write_synth_angles(tmp_path / "s", model, pts, (2 ** 24, 2 ** 24), reference="none", seed=SEED)
    rng = np.random.default_rng(SEED)
    drawn = []
    for _ in pts:   # write_synth_angles draws the pinion's zero, then the gear's, record by record
        drawn.append(float(rng.uniform(0.0, 2.0 * math.pi)))
        rng.uniform(0.0, 2.0 * math.pi)
    ms = read_measurement(out)
    recs = prepare(ms, model, warn=lambda s: None)
    ev = Evaluator(recs, 1)
    try:
        measure_speeds(recs, model, ev, lambda s: None)
        align_zero(recs, model, ev, lambda s: None)
    finally:
        ev.close()
    # the encoder read theta + drawn: the marker lies at -drawn on it
    return ([float(np.angle(np.exp(1j * (r.zero_offset_rad + d)))) for r, d in zip(recs, drawn)],
            [r.zero_offset_rad for r in recs])


def test_the_static_te_at_pinion_orders_tells_which_tooth_the_marker_is_at(tmp_path):
    """The preset's static TE has a pinion once-per-rev of 8.5e-4 rad: beside a tooth fault (a
    rectangular window, another shape than the catalogue's), every record's marker is found at the
    tooth and angle the rig drew, to 1 mrad (the tooth pitch is 103 mrad)."""
    model = load_model("chen2014")
    fault = Cause("tooth_fault", {"tooth": 15, "depth": 0.08, "width": 0.9},
                  keys={"effects.tooth_fault.window": "rectangular"})
    errors, _ = _aligned(tmp_path, model, [fault])
    assert max(abs(e) for e in errors) < 1e-3, errors


def test_without_a_static_te_at_pinion_orders_the_marker_is_known_to_within_a_tooth(tmp_path):
    """With the static TE's pinion orders zero the nominal response is tooth-periodic: the angle
    is found to within a whole tooth pitch of the drawn one, and the encoder's nearest is kept."""
    model = load_model("chen2014", {"te.shaft_orders_rad": [0.0, 0.0, 0.0, 0.0]})
    errors, offsets = _aligned(tmp_path, model, [])
    pitch = 2.0 * math.pi / 61
    teeth = [e / pitch for e in errors]
    assert all(abs(k - round(k)) < 1e-3 / pitch for k in teeth), teeth
    assert max(abs(o) for o in offsets) <= 0.5 * pitch


def test_a_pinion_line_stronger_than_the_static_te_leaves_the_encoders_zero(tmp_path):
    """A runout at pinion order 1 of 3 mrad, 3.5 times the static TE's line there, would move the
    tooth chosen from that line: the angle within a tooth is still found, the encoder's nearest
    tooth kept (the runout's phase is then fitted from there)."""
    model = load_model("chen2014")
    runout = Cause("runout", {"order": 1, "amplitude": 3e-3, "phase": 1.0})
    errors, offsets = _aligned(tmp_path, model, [runout])
    pitch = 2.0 * math.pi / 61
    assert all(abs(e / pitch - round(e / pitch)) < 1e-3 / pitch for e in errors), errors
    assert max(abs(o) for o in offsets) <= 0.5 * pitch
