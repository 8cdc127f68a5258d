"""Beyond the paper: a Greenwood-mapped cochlea with graded mu, swept over suppressor ratio x level.

    python examples/custom_cochlea.py [out.nc]

Prints the suppression (paper convention) and the 2f1-f2 distortion product at the probe place, and saves
the whole labelled result (every oscillator, every intermodulation component) as netCDF.
"""

from __future__ import annotations

import sys

import numpy as np

import hopfcochlea as hc
from hopfcochlea.io import to_netcdf


def greenwood_cf_rad_s(n: int, a: float = 165.4, alpha: float = 2.1, k: float = 0.88) -> np.ndarray:
    """Human Greenwood map f = A (10^(alpha x) - k), x from base (1) to apex (0), in rad/s."""
    x = np.linspace(0.95, 0.25, n)
    return hc.hz_to_rad_s(a * (10 ** (alpha * x) - k))


def main() -> None:
    cf = greenwood_cf_rad_s(24)
    mu = np.linspace(-0.03, -0.08, cf.size)  # less active towards the apex
    cochlea = hc.Cochlea(cf_rad_s=cf, mu=mu)
    probe_osc = 12
    stim = hc.TwoTone(probe_db=30.0, sup_db=np.arange(30.0, 91.0, 10.0), sup_ratio=[0.5, 0.8, 1.25, 2.0],
                      probe_oscillator=probe_osc)
    ds = hc.steady_state(cochlea, stim)
    a = ds.probe_amplitude.sel(oscillator=probe_osc)
    supp = 10 * np.log10(a / a.sel(sup_db=30.0))
    dp = 20 * np.log10(np.abs(ds.spectrum.sel(component=-1, oscillator=probe_osc)))
    print(f"probe at CF of oscillator {probe_osc}: {float(ds.probe_rad_s):.1f} rad/s; "
          f"harmonics used {int(ds.n_harmonics.min())}..{int(ds.n_harmonics.max())}")
    print("suppression 10 log10(A/A_30dB) (rows: ratio, columns: suppressor level)")
    print(supp.round(2).to_pandas().to_string())
    print("2f1-f2 at the probe place, 20 log10 |c_-1|")
    print(dp.round(1).to_pandas().to_string())
    if len(sys.argv) > 1:
        print("wrote", to_netcdf(ds, sys.argv[1]))


if __name__ == "__main__":
    main()
