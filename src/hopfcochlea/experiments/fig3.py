"""Paper Fig. 3: at the probe place (oscillator 5), (A) ``10 log10(A_5 / A_5,30dB)`` and
(B) ``10 log10(B_5 / B_5,30dB)`` vs suppressor level for r = 8, 4 (HSS) and 0.25, 0.125 (LSS)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..model import Cochlea
from .common import PAPER_LEVELS, PAPER_RATIOS, paper_label, reference_level, relative_to_reference, suppressor_sweep


def compute(
    cochlea: Cochlea | None = None,
    levels_db: ArrayLike = PAPER_LEVELS,
    ratios: Sequence[float] = PAPER_RATIOS,
    probe_db: float = 30.0,
    probe_oscillator: int = 5,
    method: str = "auto",
    strict: bool = True,
    progress: bool | Callable[[int, int], None] = False,
    reference_db: float | None = None,
) -> xr.Dataset:
    """Full chain on ``ratios x levels_db``; keeps every oscillator (``probe_amplitude(sup_ratio, sup_db,
    oscillator)``), the distortion-product spectrum, and the relative responses at the probe place against the
    suppressor level ``reference_db`` (default: 30 dB SPL as in the paper if among the levels, else the lowest)."""
    ref = reference_level(levels_db, reference_db)
    _, ds = suppressor_sweep(cochlea, levels_db, ratios, probe_db, probe_oscillator, method, strict, progress)
    j = probe_oscillator
    out = ds.copy()
    for var, name in (("probe_amplitude", "probe_rel_db"), ("suppressor_amplitude", "sup_rel_db")):
        # the probe place's scalar coordinates (mu, CF, ...) would clash with the Dataset's per-oscillator ones
        out[name] = relative_to_reference(ds[var].sel(oscillator=j).reset_coords(drop=True), ref)
    out.attrs.update(figure="Ouchi & Nakao Fig. 3", probe_oscillator=j, reference_db=ref)
    return out


def plot(ds: xr.Dataset) -> Figure:
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax_a, ax_b = fig.subplots(1, 2)
    j = int(ds.attrs["probe_oscillator"])
    ref = f"{ds.attrs.get('reference_db', 30.0):g}"
    for r in ds.sup_ratio.values:
        style = "-" if r > 1 else "--"
        ax_a.plot(ds.sup_db, ds.probe_rel_db.sel(sup_ratio=r), style, label=paper_label(r))
        ax_b.plot(ds.sup_db, ds.sup_rel_db.sel(sup_ratio=r), style, label=paper_label(r))
    ax_a.set_ylabel(rf"$10\log_{{10}}(A_{{{j}}} / A_{{{j},{ref}\,\mathrm{{dB}}}})$ (dB)")
    ax_b.set_ylabel(rf"$10\log_{{10}}(B_{{{j}}} / B_{{{j},{ref}\,\mathrm{{dB}}}})$ (dB)")
    ax_a.set_title(f"(A) probe response at oscillator {j}")
    ax_b.set_title(f"(B) suppressor response at oscillator {j}")
    for ax in (ax_a, ax_b):
        ax.set_xlabel("suppressor level (dB SPL)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("paper convention: 10 log10 of amplitude ratios", fontsize=8)
    return fig
