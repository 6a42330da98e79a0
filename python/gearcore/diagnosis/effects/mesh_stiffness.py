"""The mean mesh stiffness k0 is off by a factor."""
from ._calibration import calibration_spec

SPEC = calibration_spec(
    "mesh_stiffness", "the mean mesh stiffness k0 is off", "scale", "mesh.stiffness_N_per_m", 0.5, 2.0,
    value=lambda m, s: float(m["mesh.stiffness_N_per_m"]) * s, start=lambda m: 1.0, rank=50,
    # a 10 % change of k0 moves a resonance by 5 %, about its half-power width at xi ~ 0.07
    scan=("log", 0.07),
    lookalikes={"contact_exponent": "another load (k0 scales the force alike at every load, n does not)"})
