"""How good is the two-mode ansatz? The exact two-mode solution (``theory.two_mode``) against harmonic
balance of the same reduced model (one oscillator at CF_probe for LSS; CF_sup -> CF_probe for HSS, paper
Fig. 4), with the size of the intermodulation components the ansatz neglects."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from .. import theory as th
from ..model import Cochlea
from ..steady import steady_state
from ..stimulus import TwoTone
from .common import PAPER_LEVELS, PAPER_RATIOS


def compute(
    levels_db: ArrayLike = PAPER_LEVELS,
    ratios: Sequence[float] = PAPER_RATIOS,
    probe_db: float = 30.0,
    mu: float = -0.05,
    w_p: float = 6250.0,
) -> xr.Dataset:
    """Per ratio and level: relative errors of A and B of the exact two-mode solution against harmonic
    balance, and ``im_over_a`` = largest neglected component (|n| not 0, 1) over A, at each oscillator."""
    levels = np.asarray(levels_db, float)
    rows = []
    for r in ratios:
        cf = [1.0] if r < 1 else [r, 1.0]
        hb = steady_state(
            Cochlea(cf_rad_s=np.array(cf) * w_p, mu=mu), TwoTone(probe_db, levels, r, probe_rad_s=w_p), method="hb"
        )
        tm = th.probe_response(probe_db, levels, r, mu)
        spec = np.abs(hb.spectrum.values)  # (sup_db, oscillator, component)
        K = spec.shape[-1] // 2
        others = spec.copy()
        others[..., K] = 0.0
        others[..., K + 1] = 0.0
        im = others.max(-1) / spec[..., K]  # (sup_db, oscillator)
        a_hb = hb.probe_amplitude.isel(oscillator=-1).values
        b_hb = hb.suppressor_amplitude.isel(oscillator=-1).values
        rows.append(
            xr.Dataset(
                {
                    "err_a": ("sup_db", np.abs(tm.probe_exact.values / a_hb - 1)),
                    "err_b": ("sup_db", np.abs(tm.sup_exact.values / b_hb - 1)),
                    "im_over_a": ("sup_db", im.max(-1)),
                    "im_over_a_probe_osc": ("sup_db", im[:, -1]),
                },
                coords={"sup_db": levels},
            ).expand_dims(sup_ratio=[r])
        )
    ds = xr.concat(rows, "sup_ratio")
    for v, text in (
        ("err_a", "|A_two-mode / A_HB - 1| at the probe oscillator"),
        ("err_b", "|B_two-mode / B_HB - 1| at the probe oscillator"),
        ("im_over_a", "largest neglected intermodulation component / A, over the reduced model"),
        ("im_over_a_probe_osc", "largest neglected intermodulation component / A at CF_probe"),
    ):
        ds[v].attrs = {"long_name": text, "units": "1"}
    ds.attrs.update(probe_db=probe_db, mu=mu, description=__doc__.split("\n\n")[0].replace("\n", " "))
    return ds
