"""
An order spectrum of the DTE
============================

The dynamic transmission error at 1000 rpm and 5000 N·m over four pinion revolutions, as
single-sided amplitudes at the pinion's shaft orders (:meth:`gearcore.Response.order_spectrum`).
Mesh order r sits at shaft order r·z1 (z1 = 61); the lines between are the static TE's shaft
orders and their sidebands around the mesh harmonics.
"""
import matplotlib.pyplot as plt
import numpy as np

import gearcore

model = gearcore.load_model("chen2014")
z1 = model.entries["gear.teeth"][0]
r = gearcore.simulate(model, rpm=1000, torque=5000, revolutions=4, samples_per_mesh=32)
orders, amplitude_rad = r.order_spectrum(max_order=4 * z1)
for k in (1, 2, 3, z1, 2 * z1, 3 * z1):
    i = int(np.argmin(abs(orders - k)))
    print(f"order {k:4d}: {amplitude_rad[i]:.4e} rad")

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
ax.semilogy(orders[1:], amplitude_rad[1:], lw=0.8)
for m in range(1, 4):
    ax.axvline(m * z1, color="0.6", ls=":", lw=0.8)
    ax.text(m * z1, ax.get_ylim()[1], f" mesh {m}", va="top", fontsize=8)
ax.set_xlabel("pinion shaft order")
ax.set_ylabel("DTE amplitude (rad)")
ax.set_title("chen2014, 1000 rpm, 5000 N·m")
plt.show()
