"""Shared helpers of the figure modules: reference levels, relative dB, figure style."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from ..model import Cochlea
from ..steady import steady_state
from ..stimulus import TwoTone
from ..units import relative_db

#: Suppressor level of the reference response A_{j,30dB} (paper, Sec. III).
REFERENCE_DB = 30.0
#: Frequency ratios of the paper's Fig. 3: HSS 8, 4 and LSS 0.25, 0.125.
PAPER_RATIOS = (8.0, 4.0, 0.25, 0.125)
PAPER_LEVELS = np.arange(30.0, 100.0 + 0.5, 1.0)


def parse_levels(text: str) -> np.ndarray:
    """``"START:STOP:STEP"`` in dB SPL, STOP included (e.g. ``30:100:5``)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"levels: need START:STOP:STEP, got {text!r}")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"levels: START:STOP:STEP must be numbers, got {text!r}") from None
    if not all(np.isfinite([start, stop, step])) or step <= 0 or stop < start:
        raise ValueError(f"levels: need STEP > 0 and STOP >= START, got {text!r}")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    if n > 100000:
        raise ValueError(f"levels: {n} levels is too many")
    return start + step * np.arange(n)


def check_reference(levels: np.ndarray, reference_db: float = REFERENCE_DB) -> None:
    if not np.any(np.isclose(levels, reference_db)):
        raise ValueError(f"levels: must include the reference suppressor level {reference_db:g} dB SPL")


def relative_to_reference(da: xr.DataArray, reference_db: float = REFERENCE_DB,
                          convention: str = "paper") -> xr.DataArray:
    """``10 log10(A / A_30dB)`` (paper) or ``20 log10`` (amplitude convention) along ``sup_db``."""
    ref = da.sel(sup_db=reference_db, method="nearest")
    out = xr.apply_ufunc(relative_db, da, ref, kwargs={"convention": convention})
    factor = "10" if convention == "paper" else "20"
    out.attrs = {"long_name": f"{factor} log10({da.name} / {da.name} at {reference_db:g} dB SPL)",
                 "units": "dB", "convention": convention}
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
    check_reference(levels)
    stim = TwoTone(probe_db, levels, list(ratios), probe_oscillator=probe_oscillator)
    return cochlea, steady_state(cochlea, stim, method=method, strict=strict, progress=progress)
