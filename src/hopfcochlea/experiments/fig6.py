"""Paper Fig. 6: theoretical ``10 log10(A_probe / A_probe,30dB)`` vs suppressor level for r = 8, 4 (HSS)
and 0.25, 0.125 (LSS), from the paper's approximations; compare with the full chain's Fig. 3A."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from .. import theory as th
from .common import PAPER_LEVELS, PAPER_RATIOS, paper_label, reference_level, relative_to_reference


def compute(
    levels_db: ArrayLike = PAPER_LEVELS,
    ratios: Sequence[float] = PAPER_RATIOS,
    probe_db: float = 30.0,
    mu: float = -0.05,
    reference_db: float | None = None,
) -> xr.Dataset:
    """The approximations' and the exact two-mode ``10 log10(A / A_ref)`` per ratio (``rel_approx``,
    ``rel_exact``), the reference at ``reference_db`` (default 30 dB SPL if among the levels, else the lowest)."""
    levels = np.asarray(levels_db, float)
    ref_db = reference_level(levels, reference_db)
    parts = []
    for r in ratios:
        d = th.probe_response(probe_db, levels, r, mu)
        out = d[["probe_exact", "probe_approx"]]
        for var in ("probe_exact", "probe_approx"):
            out[var.replace("probe", "rel")] = relative_to_reference(d[var], ref_db)
        parts.append(out.expand_dims(sup_ratio=[r]))
    ds = xr.concat(parts, "sup_ratio")
    ds.attrs.update(figure="Ouchi & Nakao Fig. 6", probe_db=probe_db, mu=mu, reference_db=ref_db)
    return ds


def plot(ds: xr.Dataset) -> Figure:
    fig = Figure(figsize=(5.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    for r in ds.sup_ratio.values:
        ax.plot(ds.sup_db, ds.rel_approx.sel(sup_ratio=r), "-" if r > 1 else "--", label=paper_label(r))
    ax.set_xlabel("suppressor level (dB SPL)")
    ref = ds.attrs.get("reference_db", 30.0)
    ax.set_ylabel(rf"$10\log_{{10}}(A_{{probe}} / A_{{probe,{ref:g}\,\mathrm{{dB}}}})$ (dB)")
    ax.set_title("Fig. 6: two-oscillator theory (paper approximations)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig
