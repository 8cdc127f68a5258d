"""
The paper's Fig. 3: two-tone suppression at the probe place
===========================================================

The probe (30 dB SPL at the CF of oscillator 5) and the suppressor response at the probe place, for
suppressors above (HSS, r = 4, 8) and below (LSS, r = 1/4, 1/8) the probe's frequency, by harmonic balance
(exact to about 1e-14). The paper's claim: the probe decays much more slowly with suppressor level for HSS.
"""

import numpy as np

import hopfcochlea as hc
from hopfcochlea.experiments import fig3

ds = fig3.compute(hc.Cochlea.paper(), np.arange(30.0, 101.0, 1.0))
fig = fig3.plot(ds)

# %%
# The same suppression in numbers: 20 log10 of A_5 over the probe alone at 100 dB SPL.
print(ds.suppression_db.sel(oscillator=5, sup_db=100.0).round(2).to_series())
