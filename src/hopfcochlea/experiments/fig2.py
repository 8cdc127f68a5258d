"""Paper Fig. 2: suppression maps ``10 log10(A_j / A_j,30dB)`` over oscillator x suppressor level,
(A) LSS r = 0.125, (B) HSS r = 8; probe 30 dB SPL at the CF of oscillator 5."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..errors import InputError
from ..model import Cochlea
from .common import PAPER_LEVELS, nearest_oscillator, reference_level, relative_to_reference, suppressor_sweep

RATIOS = (0.125, 8.0)


def compute(
    cochlea: Cochlea | None = None,
    levels_db: ArrayLike = PAPER_LEVELS,
    ratios: Sequence[float] = RATIOS,
    probe_db: float = 30.0,
    probe_oscillator: int = 5,
    method: str = "auto",
    strict: bool = True,
    reference_db: float | None = None,
) -> xr.Dataset:
    """Solve the Fig. 2 sweep (paper: LSS r = 0.125 and HSS r = 8) and derive the suppression maps
    ``10 log10(A_j / A_j,ref)`` with the reference at ``reference_db`` (default: 30 dB SPL, the paper's)."""
    cochlea, ds = suppressor_sweep(cochlea, levels_db, ratios, probe_db, probe_oscillator, method, strict)
    return from_steady(cochlea, ds, ratios, reference_db)


def from_steady(cochlea: Cochlea, ds: xr.Dataset, ratios: Sequence[float] = RATIOS,
                reference_db: float | None = None) -> xr.Dataset:
    """Fig. 2 data from a two-tone result over (sup_ratio, sup_db, oscillator) that holds ``ratios``."""
    missing = [r for r in ratios if not np.any(np.isclose(ds.sup_ratio.values, r))]
    if missing:
        raise InputError(f"ratios: {missing} are not among the result's sup_ratio {ds.sup_ratio.values.tolist()}")
    ds = ds.sel(sup_ratio=list(ratios))
    ref = reference_level(ds.sup_db.values, reference_db)
    out = ds[["probe_amplitude", "suppressor_amplitude", "converged", "status"]].copy()
    out["probe_rel_db"] = relative_to_reference(ds.probe_amplitude, ref)
    out["probe_place"] = ((), nearest_oscillator(cochlea, float(ds.probe_rad_s)))
    out["sup_place"] = ("sup_ratio", [nearest_oscillator(cochlea, float(w)) for w in ds.sup_rad_s.values])
    out.attrs.update(ds.attrs, figure="Ouchi & Nakao Fig. 2", reference_db=ref)
    return out


def plot(ds: xr.Dataset) -> Figure:
    ratios = list(ds.sup_ratio.values)
    fig = Figure(figsize=(4.2 * len(ratios), 3.8), layout="constrained")
    axes = fig.subplots(1, len(ratios), squeeze=False)[0]
    vals = ds.probe_rel_db.values
    vmin, vmax = float(np.nanmin(vals)), float(max(np.nanmax(vals), 0.0))
    osc = ds.oscillator.values
    lev = ds.sup_db.values
    for ax, r, tag in zip(axes, ratios, "ABCDEFG", strict=False):
        m = ds.probe_rel_db.sel(sup_ratio=r).transpose("sup_db", "oscillator")
        mesh = ax.pcolormesh(osc, lev, m.values, shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax)
        top = lev.max() + 0.04 * (lev.max() - lev.min() + 1)
        ax.plot([int(ds.probe_place)], [top], "v", color="k", ms=9, clip_on=False, label="CF$_{probe}$")
        ax.plot([int(ds.sup_place.sel(sup_ratio=r))], [top], "o", color="r", ms=8, clip_on=False, label="CF$_{sup}$")
        side = "LSS" if r < 1 else "HSS"
        ax.set_title(f"({tag}) {side}, $\\Delta\\omega_{{sup}}$ = {r:g}", pad=14)
        ax.set_xlabel("oscillator j")
        ax.set_ylabel("suppressor level (dB SPL)")
        ax.set_xticks(osc)
    ref = ds.attrs.get("reference_db", 30.0)
    fig.colorbar(mesh, ax=list(axes),
                 label=rf"$10\log_{{10}}(A_j / A_{{j,{ref:g}\,\mathrm{{dB}}}})$ (dB, paper convention)")
    axes[0].legend(loc="lower left", fontsize=7, framealpha=0.8)
    return fig
