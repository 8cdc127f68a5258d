"""
A distortion-product map
========================

The 2f1-f2 distortion product at the f2 place (oscillator 5) over the primary levels L1 x L2 at f2/f1 = 1.2,
each one a coefficient of the exact two-tone steady state (cf. Robles, Ruggero & Rich 1997).
"""

import numpy as np
from matplotlib.figure import Figure

import hopfcochlea as hc

lev = np.arange(0.0, 81.0, 5.0)
dp = hc.distortion(hc.Cochlea.paper(), f2_oscillator=5, f2_f1=1.2, l1_db=lev, l2_db=lev)
v = dp.dp_db.sel(dp="2f1-f2", oscillator=5).isel(f2_f1=0)
fig = Figure(figsize=(5.5, 4.2), layout="constrained")
ax = fig.add_subplot()
im = ax.pcolormesh(v.l2_db, v.l1_db, v.values, shading="nearest")
ax.set_xlabel("L2 (dB SPL)")
ax.set_ylabel("L1 (dB SPL)")
ax.set_title("2f1-f2 at the f2 place, dB re 1e-4 (f2/f1 = 1.2)", fontsize=9)
fig.colorbar(im, ax=ax)
