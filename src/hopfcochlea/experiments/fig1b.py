"""Paper Fig. 1B: amplitude response R = |z| of one Stuart-Landau oscillator to ``a e^{i w t}`` vs w / w_c,
for several input levels (exact: ``R^2 [(|mu| + R^2)^2 + (1 - w/w_c)^2] = a^2``, docs/numerics.md Sec. 2)."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..exact import single_tone_response
from ..model import Cochlea

LEVELS_DB = (0.0, 20.0, 40.0, 60.0, 80.0, 100.0)


def compute(mu: float = -0.05, levels_db: ArrayLike = LEVELS_DB, rel_freq: ArrayLike | None = None) -> xr.Dataset:
    """Response of a single oscillator (w_c = 1, any w_c gives the same curves) on ``rel_freq`` x ``levels_db``."""
    if rel_freq is None:
        rel_freq = np.geomspace(0.25, 4.0, 1201)
    one = Cochlea(cf_rad_s=[1.0], mu=mu)
    ds = single_tone_response(one, np.asarray(rel_freq, float), np.asarray(levels_db, float)).isel(oscillator=0)
    ds = ds.rename(freq_rad_s="rel_freq").drop_vars(["cf_rad_s", "oscillator"])
    ds["rel_freq"].attrs = {"long_name": "relative input frequency w / w_c", "units": "1"}
    ds.attrs["figure"] = "Ouchi & Nakao Fig. 1B"
    return ds


def plot(ds: xr.Dataset) -> Figure:
    fig = Figure(figsize=(5.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    for lev in ds.level_db.values:
        ax.loglog(ds.rel_freq, ds.amplitude.sel(level_db=lev), label=f"{lev:g} dB SPL")
    ax.set_xlabel(r"relative frequency $\omega / \omega_c$")
    ax.set_ylabel(r"response amplitude $R = |z|$")
    ax.set_title(f"Fig. 1B: single oscillator, $\\mu$ = {float(np.atleast_1d(ds.attrs['mu'])[0]):g}")
    ax.set_xticks([0.25, 0.5, 1.0, 2.0, 4.0], labels=["0.25", "0.5", "1", "2", "4"])
    ax.minorticks_off()
    ax.axvline(1.0, color="0.7", lw=0.8, zorder=0)
    ax.legend(fontsize=7, title="input level", title_fontsize=7)
    return fig
