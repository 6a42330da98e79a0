"""
A diagnosis of a small synthetic measurement set
================================================

:func:`gearcore.synth.synth` makes records the way a rig does, with a cause hidden in the truth:
here a stiffness loss of 12 % while pinion tooth 17 meshes, at three speeds and 2000 N·m, two
revolutions each, with white and coloured noise. :func:`gearcore.diagnose` is given only the set
and the nominal model. It measures the noise floor from the data, screens the whole catalogue,
fits the best candidates on two speeds and scores them on the third, which it has not seen.
"""
import tempfile
from pathlib import Path

import gearcore
from gearcore.synth import SensorChain, synth, write_synth

model = gearcore.load_model("chen2014")
points, truth = synth(model, rpm=[800, 1400, 2000], torque=[2000], effect="tooth_fault",
                      params={"tooth": 17, "depth": 0.12, "width": 1.0},
                      sensor=SensorChain(coloured_noise_rad=1e-7), revolutions=2, seed=7)
folder = Path(tempfile.mkdtemp()) / "rig_set"
write_synth(folder, model, points, description="tooth 17, 12 % stiffness loss")

d = gearcore.diagnose(folder, progress=None)
print("verdict:", d.verdict, "| complete:", d.complete)
for cause in d.causes:
    print(cause["effect"], {k: round(v, 4) if isinstance(v, float) else v
                            for k, v in cause["parameters"].items()})
print()
print(d.explain())

# %%
# The residual before and after the cause, as a synchronous average over the pinion angle and as
# an order spectrum with the catalogue's signature orders marked:
fig = d.plot_residuals()
