"""The cochleagram of a :func:`hopfcochlea.run` result: envelope in dB over time and CF, the waveform above."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .waveform import Waveform


def plot(ds: xr.Dataset, waveform: Waveform | None = None, title: str = "") -> Figure:
    """Envelope ``20 log10(|z_j| / 1e-4)`` (dB re the amplitude of 0 dB SPL) over time and CF (Hz, log axis)."""
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    if waveform is not None:
        ax_w, ax = fig.subplots(2, 1, sharex=True, height_ratios=[1, 3])
        ax_w.plot(waveform.time_s, waveform.samples, lw=0.5, color="k")
        ax_w.set_ylabel("input\n(amplitude units)")
        ax_w.set_title(title, fontsize=9)
    else:
        ax = fig.add_subplot()
        ax.set_title(title, fontsize=9)
    env = ds.envelope_db.transpose("oscillator", "time").values
    order = np.argsort(ds.cf_hz.values)
    finite = env[np.isfinite(env)]
    vmax = float(finite.max()) if finite.size else 0.0
    mesh = ax.pcolormesh(ds.time_s.values, ds.cf_hz.values[order], env[order], shading="nearest", cmap="magma",
                         vmin=vmax - 80.0, vmax=vmax)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("CF (Hz)")
    fig.colorbar(mesh, ax=ax, label="envelope, dB re the amplitude of 0 dB SPL (1e-4)")
    return fig
