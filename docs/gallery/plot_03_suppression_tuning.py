"""
A suppression tuning curve
==========================

For each suppressor frequency, the lowest suppressor level that reduces the probe's response at its CF place
by 1 dB (amplitude convention), root-found to 0.001 dB on the exact steady states, over the excitatory tuning
curve of the place (cf. Ruggero, Robles & Rich 1992 for the basilar membrane).
"""

import numpy as np

import hopfcochlea as hc
from hopfcochlea.protocols import suppression

tc = hc.suppression_tuning(hc.Cochlea.paper(), probe_db=30, probe_oscillator=5,
                           sup_ratio=np.delete(np.geomspace(0.1, 10, 41), 20))
fig = suppression.plot(tc)

# %%
print(f"lowest threshold {float(tc.threshold_db.min()):.3f} dB SPL at r = "
      f"{float(tc.sup_ratio[int(tc.threshold_db.argmin())]):.3g}")
