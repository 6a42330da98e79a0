"""
A frequency-response curve over a narrow range
==============================================

A sweep shows one response per speed, the one its starting state falls into.
:func:`gearcore.dynamics.frequency_response.frequency_response` computes the periodic orbits
themselves by multiple shooting and pseudo-arclength continuation, with their Floquet
multipliers (stable where all lie inside the unit circle) and the folds where the sweeps jump.
Here n = 1.0, 500 N·m, light damping ξ = 0.03, 2300–2450 rpm, the settings of ``gearcore frc``:
the upper, contact-losing branch folds at about 2370 rpm, where a sweep up jumps down.
"""
import matplotlib.pyplot as plt

import gearcore
from gearcore.dynamics.frequency_response import frequency_response

model = gearcore.load_model("chen2014", overrides={"mesh.exponent": 1.0, "mesh.damping_ratio": 0.03})
branch, sweeps = frequency_response(model, rpm=(2300, 2450), torque=500, sweep_points=7, max_segments=3,
                                    max_points=60, rtol=1e-10, atol=1e-12, segments=32, progress=False)
stable = branch.stable.values.astype(bool)
print(f"{branch.sizes['point']} branch points, {stable.sum()} stable, {(~stable).sum()} unstable")
folds = branch.rpm.values[branch.bifurcation.values == "fold"]
print("folds at rpm:", ", ".join(f"{x:.1f}" for x in folds))

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
for seg in sorted(set(branch.segment.values.tolist())):
    part = branch.where(branch.segment == seg, drop=True)
    s = part.stable.values.astype(bool)
    ax.plot(part.rpm.where(s), part.df.where(s), "k-", lw=1.2)
    ax.plot(part.rpm.where(~s), part.df.where(~s), "k--", lw=0.8)
ax.plot(sweeps["up"]["value"], sweeps["up"]["df"], "o", mfc="none", label="sweep up")
ax.plot(sweeps["down"]["value"], sweeps["down"]["df"], ".", label="sweep down")
ax.set_xlabel("pinion speed (rpm)")
ax.set_ylabel("DF")
ax.set_title("periodic orbits: solid stable, dashed unstable")
ax.legend()
plt.show()
