"""Shared helpers of the figure modules: reference levels, relative dB, figure style."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from ..errors import InputError
from ..model import Cochlea
from ..steady import steady_state
from ..stimulus import TwoTone
from ..units import CONVENTION_LABEL, DB, relative_db

#: Suppressor level of the reference response A_{j,30dB} (paper, Sec. III).
REFERENCE_DB = 30.0
#: Frequency ratios of the paper's Fig. 3: HSS 8, 4 and LSS 0.25, 0.125.
PAPER_RATIOS = (8.0, 4.0, 0.25, 0.125)
#: The paper's suppressor levels, 30..100 dB SPL in 1 dB steps (a tuple: module data stays plain).
PAPER_LEVELS = tuple(float(v) for v in range(30, 101))


def reference_level(levels: ArrayLike, reference_db: float | None = None) -> float:
    """The reference suppressor level of the relative responses: ``reference_db`` if given (it must be one of
    ``levels``), else the paper's 30 dB SPL when present, else the lowest level."""
    lev = np.asarray(levels, float)
    want = REFERENCE_DB if reference_db is None else float(reference_db)
    near = np.isclose(lev, want, rtol=0.0, atol=1e-9)
    if near.any():
        return float(lev[np.argmax(near)])  # the grid's own value (30.000000000000004 from a 0.1 dB range)
    if reference_db is None:
        return float(lev.min())
    raise InputError(f"reference_db: {reference_db:g} dB SPL is not among the suppressor levels "
                     f"({lev.min():g}..{lev.max():g}); include it or leave reference_db out")


def relative_to_reference(da: xr.DataArray, reference_db: float = REFERENCE_DB,
                          convention: str = "paper") -> xr.DataArray:
    """``10 log10(A / A_ref)`` (paper) or ``20 log10`` (amplitude convention) along ``sup_db``, the reference at
    ``reference_db`` (paper Figs. 2-3: 30 dB SPL)."""
    ref = da.sel(sup_db=reference_db)
    out = xr.apply_ufunc(relative_db, da, ref, kwargs={"convention": convention})
    factor = "10" if convention == "paper" else "20"
    out.attrs = {"long_name": f"{factor} log10({da.name} / {da.name} at {reference_db:g} dB SPL)",
                 "units": DB, "convention": CONVENTION_LABEL[convention], "reference_db": reference_db}
    return out


def nearest_oscillator(cochlea: Cochlea, freq_rad_s: float) -> int:
    """1-based oscillator whose CF is nearest to ``freq_rad_s`` on a log axis (the 'CF place')."""
    return int(np.argmin(np.abs(np.log(cochlea.cf_rad_s / freq_rad_s)))) + 1


def paper_label(ratio: float) -> str:
    side = "HSS" if ratio > 1 else "LSS"
    return f"r = {ratio:g} ({side})"


def suppressor_sweep(cochlea: Cochlea | None, levels_db: ArrayLike, ratios: Sequence[float], probe_db: float,
                     probe_oscillator: int, method: str, strict: bool,
                     progress: bool | Callable[[int, int], None] = False) -> tuple[Cochlea, xr.Dataset]:
    """The paper's experiment (Sec. III): probe at the CF of ``probe_oscillator``, suppressor levels x ratios,
    every oscillator. Returns the cochlea used (the paper's by default) and the steady-state Dataset."""
    cochlea = Cochlea.paper() if cochlea is None else cochlea
    levels = np.asarray(levels_db, float)
    if levels.ndim != 1 or levels.size < 2:
        raise InputError("levels_db: need a 1-D array of at least two suppressor levels")
    stim = TwoTone(probe_db, levels, list(ratios), probe_oscillator=probe_oscillator)
    return cochlea, steady_state(cochlea, stim, method=method, strict=strict, progress=progress)
