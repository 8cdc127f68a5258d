"""Exact single-tone response of the chain (docs/numerics.md Sec. 2.4; paper Fig. 1B, after Eguiluz et al. 2000).

For ``F_ext = a e^{i w t}``: ``z_j = u_j e^{i w t}`` with ``x_j = |u_j|^2`` the unique root of

    x [ (|mu_j| + x)^2 + (1 - w / w_j)^2 ] = |F_j|^2,     F_1 = a,  F_j = kappa u_{j-1}      (mu_j <= 0)

In the linear regime the gain at CF is ``1 / |mu|``; at ``mu = 0`` and ``w = w_j``, ``R = a^(1/3)``.
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from .errors import InputError, SelfOscillationError
from .model import Cochlea
from .solvers.single_tone import single_tone_cascade
from .units import AMPLITUDE_UNITS, db_spl_to_amplitude


def single_tone_response(cochlea: Cochlea, freq_rad_s: ArrayLike, level_db: ArrayLike) -> xr.Dataset:
    """Steady response of every oscillator to one tone, on the grid ``level_db x freq_rad_s``.

    Returns ``response`` (complex u_j) and ``amplitude`` (R_j = |u_j|) with dims
    ``(level_db, freq_rad_s, oscillator)`` (scalar arguments stay scalar coordinates).
    """
    if cochlea.self_oscillating:
        raise SelfOscillationError("mu > 0: a self-oscillating oscillator has no unique single-tone steady state")
    w = np.asarray(freq_rad_s, dtype=float)
    lev = np.asarray(level_db, dtype=float)
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise InputError("freq_rad_s: every frequency must be finite and positive")
    if not np.all(np.isfinite(lev)):
        raise InputError("level_db: every level must be finite")
    W, LV = np.meshgrid(np.atleast_1d(w), np.atleast_1d(lev))
    u = single_tone_cascade(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, W, db_spl_to_amplitude(LV))
    ds = xr.Dataset(
        {"response": (("level_db", "freq_rad_s", "oscillator"), u,
                      {"long_name": "complex steady amplitude u_j (z_j = u_j e^{i w t})", "units": AMPLITUDE_UNITS}),
         "amplitude": (("level_db", "freq_rad_s", "oscillator"), np.abs(u),
                       {"long_name": "response amplitude R_j = |z_j|", "units": AMPLITUDE_UNITS})},
        coords={"level_db": ("level_db", np.atleast_1d(lev), {"units": "dB SPL"}),
                "freq_rad_s": ("freq_rad_s", np.atleast_1d(w), {"units": "rad/s"}),
                "oscillator": cochlea.oscillator,
                "cf_rad_s": ("oscillator", cochlea.cf_rad_s, {"units": "rad/s"}),
                "input_amplitude": ("level_db", np.atleast_1d(db_spl_to_amplitude(lev)), {"units": AMPLITUDE_UNITS})},
        attrs={**cochlea.attrs(), "method": "exact single-tone cascade (docs/numerics.md Sec. 2.4)"},
    )
    if lev.ndim == 0:
        ds = ds.isel(level_db=0)
    if w.ndim == 0:
        ds = ds.isel(freq_rad_s=0)
    return ds
