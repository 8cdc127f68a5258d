"""
A sweep's result
================

A TOML-defined study over the bifurcation parameter mu and the chain's CF ratio gamma, run into a zarr store
(one task per grid point; the store survives a kill and resumes), read back as one ``xarray.Dataset``: the
suppression of the probe at its CF place by a high-side suppressor at 90 dB SPL.
"""

import tempfile
from pathlib import Path

from matplotlib.figure import Figure

from hopfcochlea.sweep import load, open_sweep, run_sweep

study = """
protocol = "steady"
[model]
cf_map = "geometric"
n = 10
cf1_hz = 15915.494309189535
[stimulus]
probe_db = 30
sup_db = 90
sup_ratio = 8.0
probe_oscillator = 5
[grid]
mu = {start = -0.2, stop = -0.01, num = 6}
gamma = [1.5, 2.0, 2.5]
[run]
method = "hb"
components = 4
"""
with tempfile.TemporaryDirectory() as tmp:
    path = Path(tmp) / "study.toml"
    path.write_text(study)
    print(run_sweep(load(path), Path(tmp) / "study.zarr", workers=1).line(Path(tmp) / "study.zarr"))
    s = open_sweep(Path(tmp) / "study.zarr").suppression_db.sel(oscillator=5).squeeze().load()

fig = Figure(figsize=(5.5, 3.8), layout="constrained")
ax = fig.add_subplot()
for g in s.gamma.values:
    ax.plot(s.mu, s.sel(gamma=g), "o-", label=f"gamma = {g:g}")
ax.set_xlabel("mu")
ax.set_ylabel("suppression of the probe (dB, 20 log10)")
ax.set_title("HSS (r = 8) at 90 dB SPL, oscillator 5", fontsize=9)
ax.legend(fontsize=8)
