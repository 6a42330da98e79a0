"""The contact force exponent n is off."""
from ._calibration import calibration_spec

SPEC = calibration_spec(
    "contact_exponent", "the contact force exponent n is off", "n", "mesh.exponent", 0.8, 2.5,
    value=lambda m, n: n, start=lambda m: float(m["mesh.exponent"]), rank=70,
    # n changes the load-dependent stiffness n k0 (F/k0)^((n-1)/n): 0.08 in n is ~10 % of it
    scan=("lin", 0.08),
    lookalikes={"mesh_stiffness": "another load (n changes the stiffness with the load, k0 does not)"})
