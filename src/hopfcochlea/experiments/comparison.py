"""New figure: for each ratio, the full chain (harmonic balance, at the probe place), the exact two-mode
solution of the two-oscillator model, and the paper's approximation on one axis, so the reader sees where
the reduction is faithful (relative responses, paper convention)."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .common import paper_label


def compute(fig3_ds: xr.Dataset, fig6_ds: xr.Dataset) -> xr.Dataset:
    """Merge the chain's ``probe_rel_db`` with the theory's ``rel_exact``/``rel_approx`` on common levels."""
    chain = fig3_ds.probe_rel_db.rename("chain_rel_db")
    theory = fig6_ds[["rel_exact", "rel_approx"]].sel(sup_db=chain.sup_db, sup_ratio=chain.sup_ratio)
    ds = xr.merge([chain, theory], compat="override")
    ds["gap_exact_db"] = ds.rel_exact - ds.chain_rel_db
    ds["gap_approx_db"] = ds.rel_approx - ds.chain_rel_db
    ds.attrs.update(figure="theory vs full chain", convention="paper (10 log10)",
                    reference_db=fig3_ds.attrs.get("reference_db", 30.0),
                    probe_oscillator=fig3_ds.attrs.get("probe_oscillator", 5))
    return ds


def plot(ds: xr.Dataset) -> Figure:
    ratios = list(ds.sup_ratio.values)
    fig = Figure(figsize=(3.2 * len(ratios), 3.4), layout="constrained")
    axes = fig.subplots(1, len(ratios), sharey=True, squeeze=False)[0]
    for ax, r in zip(axes, ratios, strict=True):
        ax.plot(ds.sup_db, ds.chain_rel_db.sel(sup_ratio=r), "k-", lw=2, label="full chain (N oscillators)")
        ax.plot(ds.sup_db, ds.rel_exact.sel(sup_ratio=r), "C0--", label="two-mode, exact")
        ax.plot(ds.sup_db, ds.rel_approx.sel(sup_ratio=r), "C3:", lw=2, label="paper approximation")
        gap = float(np.abs(ds.gap_approx_db.sel(sup_ratio=r)).max())
        ax.set_title(f"{paper_label(r)}\nmax |approx - chain| = {gap:.1f} dB", fontsize=8)
        ax.set_xlabel("suppressor level (dB SPL)")
        ax.grid(alpha=0.3)
    ref = ds.attrs.get("reference_db", 30.0)
    axes[0].set_ylabel(rf"$10\log_{{10}}(A / A_{{{ref:g}\,\mathrm{{dB}}}})$ at the probe place "
                       f"(oscillator {ds.attrs.get('probe_oscillator', 5)}, dB)")
    axes[0].legend(fontsize=6)
    return fig
