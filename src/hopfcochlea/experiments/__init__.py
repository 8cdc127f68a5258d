"""The paper's figures, one module each: ``compute(...) -> xarray.Dataset`` and ``plot(ds) -> Figure``.

fig1b: single-oscillator tuning curves (Fig. 1B); fig2: suppression maps (Fig. 2); fig3: probe and
suppressor responses at the probe place (Fig. 3). ``claims`` measures the paper's statements on them.
"""
