"""Distortion-product growth (physiology, docs/numerics.md Sec. 6): the cubic distortion product 2 w_1 - w_2
(component n = -1 with w_1 = w_p, w_2 = w_s) at the probe place vs the level of each primary, the other held
fixed. Robles et al. (1997) report about 2 dB/dB with the f1 level and 1 dB/dB with the f2 level at low
levels (amplitude convention, 20 log10), as a cubic nonlinearity gives (c_{-1} ~ f^2 conj(g))."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..model import Cochlea
from ..steady import steady_state
from ..stimulus import TwoTone
from ..units import AMPLITUDE_UNITS, LEVEL_UNITS

LEVELS = tuple(float(v) for v in range(0, 81, 2))


def compute(cochlea: Cochlea | None = None, levels_db: ArrayLike = LEVELS, fixed_db: float = 20.0, ratio: float = 1.2,
            probe_oscillator: int = 5, method: str = "auto", at_oscillator: int | None = None,
            strict: bool = True) -> xr.Dataset:
    """DP amplitude vs each primary's level, read at ``at_oscillator`` (default: the probe place)."""
    cochlea = Cochlea.paper() if cochlea is None else cochlea
    lev = np.asarray(levels_db, float)
    j = probe_oscillator if at_oscillator is None else int(at_oscillator)
    # the place and the oscillators feeding it only: nothing else reaches it, and an apical oscillator that the
    # time domain cannot settle within its budget must not fail a result that does not depend on it
    sub, k = cochlea.ancestors(j)
    wp = float(cochlea.cf_rad_s[probe_oscillator - 1])
    vary_f1 = steady_state(sub, TwoTone(lev, fixed_db, ratio, probe_rad_s=wp), method=method, strict=strict)
    vary_f2 = steady_state(sub, TwoTone(fixed_db, lev, ratio, probe_rad_s=wp), method=method, strict=strict)
    problems = "; ".join(p for p in (vary_f1.attrs["problems"], vary_f2.attrs["problems"]) if p != "none")
    dp1 = np.abs(vary_f1.spectrum.sel(component=-1, oscillator=k)).values
    dp2 = np.abs(vary_f2.spectrum.sel(component=-1, oscillator=k)).values
    units = AMPLITUDE_UNITS
    return xr.Dataset(
        {"dp_vs_f1": ("level_db", dp1, {"long_name": f"|2w1-w2| at oscillator {j}, f2 at {fixed_db:g} dB SPL",
                                        "units": units}),
         "dp_vs_f2": ("level_db", dp2, {"long_name": f"|2w1-w2| at oscillator {j}, f1 at {fixed_db:g} dB SPL",
                                        "units": units})},
        coords={"level_db": ("level_db", lev, {"units": LEVEL_UNITS, "long_name": "level of the varied primary"})},
        attrs={"ratio": ratio, "fixed_db": fixed_db, "probe_oscillator": j, "dp_rad_s":
               float((2.0 - ratio) * vary_f1.probe_rad_s), "figure": "distortion-product growth (not in the paper)",
               "problems": problems or "none"},
    )


def plot(ds: xr.Dataset) -> Figure:
    fig = Figure(figsize=(5.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(ds.level_db, 20 * np.log10(ds.dp_vs_f1), label="vary f1 (probe)")
    ax.plot(ds.level_db, 20 * np.log10(ds.dp_vs_f2), label="vary f2 (suppressor)")
    ref = float(ds.level_db[0])
    for s, style in ((2.0, ":"), (1.0, "--")):
        y0 = 20 * np.log10(float(ds.dp_vs_f1[0] if s == 2.0 else ds.dp_vs_f2[0]))
        ax.plot(ds.level_db, y0 + s * (ds.level_db - ref), "k" + style, lw=0.8, label=f"{s:g} dB/dB")
    ax.set_xlabel("level of the varied primary (dB SPL)")
    ax.set_ylabel(r"$20\log_{10}|2f_1 - f_2|$ at the probe place (dB)")
    ax.set_title(f"2f1-f2 growth, f2/f1 = {ds.attrs['ratio']:g}, other primary at {ds.attrs['fixed_db']:g} dB SPL",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig
