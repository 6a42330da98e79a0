"""
One operating point: DTE and contact force
==========================================

The ``chen2014`` preset with a linear contact (``mesh.exponent = 1.0``) at 800 rpm and 500 N·m on
the pinion: one revolution after the transient, 32 samples per mesh period. The contact is lost in
every mesh period at this speed (``drive_separation``), which shows as the dynamic mesh force
dropping to zero.
"""
import matplotlib.pyplot as plt

import gearcore

model = gearcore.load_model("chen2014", overrides={"mesh.exponent": 1.0})
r = gearcore.simulate(model, rpm=800, torque=500, revolutions=1, samples_per_mesh=32)
print(f"DF = {r.df:.4f}, {r.separations} drive-flank separations, contact class {r.contact_class}")
print(f"DTE peak-to-peak {r.dte_ppv:.4e} rad, rms {r.dte_rms:.4e} rad")

fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5), layout="constrained")
ax1.plot(r.t * 1e3, r.dte * 1e3)
ax1.set_ylabel("DTE (mrad)")
ax2.plot(r.t * 1e3, r.dmf / 1e3)
ax2.axhline(r.smf / 1e3, color="k", lw=0.8, ls="--", label="static mesh force")
ax2.set_ylabel("dynamic mesh force (kN)")
ax2.set_xlabel("time from the once-per-revolution marker (ms)")
ax2.legend(loc="upper right")
z1 = model.entries["gear.teeth"][0]
mesh_period_ms = 1e3 * 60 / (800 * z1)
ax2.set_xlim(0, 6 * mesh_period_ms)  # six of the 61 mesh periods, where the separations show
plt.show()
