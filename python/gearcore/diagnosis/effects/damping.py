"""The damping ratio xi is off."""
from ._calibration import calibration_spec

SPEC = calibration_spec(
    "damping", "the damping ratio xi is off", "xi", "mesh.damping_ratio", 0.002, 0.4,
    value=lambda m, x: x, start=lambda m: float(m["mesh.damping_ratio"]), rank=60,
    # xi sets a resonance's height ~ 1/xi: the chi2 is smooth in log xi
    scan=("log", 0.3),
    lookalikes={"shaft_compliance": "a speed at a resonance (damping sets its height)"})
