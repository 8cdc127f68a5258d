"""Paper Fig. 5: the two-oscillator theory's response amplitudes vs suppressor level, log-log
(LSS solid, HSS dashed): A_probe (probe response) and B_probe (suppressor response) at the probe place,
from the paper's approximations (Eqs. 8-9 and 17, 22-23), with the exact two-mode solution dotted."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .. import theory as th
from ..units import db_spl_to_amplitude

LEVELS = tuple(float(v) for v in range(0, 161, 2))
RATIOS = (0.125, 8.0)


def compute(
    levels_db: ArrayLike = LEVELS, ratios: Sequence[float] = RATIOS, probe_db: float = 30.0, mu: float = -0.05
) -> xr.Dataset:
    parts = [
        th.probe_response(probe_db, levels_db, r, mu)[
            ["probe_exact", "sup_exact", "probe_approx", "sup_approx"]
        ].expand_dims(sup_ratio=[r])
        for r in ratios
    ]
    ds = xr.concat(parts, "sup_ratio")
    ds = ds.assign_coords(sup_amplitude=("sup_db", np.asarray(db_spl_to_amplitude(ds.sup_db.values))))
    slopes = {
        f"slope_{('lss' if r < 1 else 'hss')}_paper": th.asymptotic_slope(ds.sel(sup_ratio=r))["paper"] for r in ratios
    }
    ds.attrs.update(figure="Ouchi & Nakao Fig. 5", probe_db=probe_db, mu=mu, **slopes)
    return ds


def plot(ds: xr.Dataset) -> Figure:
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    axes = fig.subplots(1, 2)
    g = ds.sup_amplitude.values
    for r in ds.sup_ratio.values:
        style = "--" if r > 1 else "-"
        side = "HSS" if r > 1 else "LSS"
        for ax, ap, ex in ((axes[0], "probe_approx", "probe_exact"), (axes[1], "sup_approx", "sup_exact")):
            (line,) = ax.loglog(g, ds[ap].sel(sup_ratio=r), style, label=f"{side} r = {r:g}, paper approximation")
            ax.loglog(g, ds[ex].sel(sup_ratio=r), ":", color=line.get_color(), lw=1, label=f"{side}, exact two-mode")
    axes[0].set_ylabel(r"probe response $A_{probe}$")
    axes[1].set_ylabel(r"suppressor response $B_{probe}$")
    axes[0].set_title("(A) response to the probe")
    axes[1].set_title("(B) response to the suppressor")
    for ax in axes:
        ax.set_xlabel(r"suppressor amplitude $g$ (log; 20 dB per decade)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    s_l, s_h = ds.attrs.get("slope_lss_paper", np.nan), ds.attrs.get("slope_hss_paper", np.nan)
    fig.suptitle(
        f"Fig. 5: asymptotic slopes of 10 log10 A: LSS {s_l:.3f}, HSS {s_h:.3f} dB/dB (paper convention)", fontsize=8
    )
    return fig
