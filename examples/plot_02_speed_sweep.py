"""
A speed sweep: the dynamic factor over speed
============================================

:func:`gearcore.sweep` runs a grid of operating points on a thread pool over the GIL-free core and
returns an :class:`xarray.Dataset`. Here the preset at 500 N·m with the contact exponent n = 1.5
(the paper's Hertzian contact) and n = 1.0, 29 speeds from 200 to 3000 rpm. The shaded band is the
paper's resonance region (speed ratio N = f_mesh/f_n between 0.85 and 1.15); points where the
contact is lost are marked.
"""
import matplotlib.pyplot as plt
import numpy as np

import gearcore
from gearcore.analysis import region_bounds_rpm

model = gearcore.load_model("chen2014")
rpm = np.linspace(200, 3000, 29)
ds = gearcore.sweep(model, rpm=rpm, torque=[500], overrides_grid={"mesh.exponent": [1.0, 1.5]},
                    progress=False)
print(ds["df"].sel(torque=500).to_pandas().T.round(3).iloc[::4])

lo, hi = region_bounds_rpm(model)[:2]
fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
ax.axvspan(lo, hi, color="0.9", label="resonance region")
for n in (1.0, 1.5):
    point = ds.sel(torque=500, **{"mesh.exponent": n})
    line, = ax.plot(point.rpm, point.df, "o-", ms=3, label=f"n = {n}")
    lost = point.contact_class != "no_loss"
    ax.plot(point.rpm[lost], point.df[lost], "x", color=line.get_color())
ax.set_xlabel("pinion speed (rpm)")
ax.set_ylabel("dynamic factor DF = max|DMF| / SMF")
ax.set_title("chen2014, 500 N·m (x: contact lost)")
ax.legend()
plt.show()
