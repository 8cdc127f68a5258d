"""Beyond the paper: a Greenwood-mapped cochlea (3 interleaved chains) with graded mu, swept over suppressor
ratio x level.

    python examples/custom_cochlea.py [out.nc]

Prints the suppression (relative to the probe alone, amplitude convention) and the 2f1-f2 distortion product at
the probe place, and saves
the whole labelled result (every oscillator, every intermodulation component) as netCDF.
"""

from __future__ import annotations

import sys

import numpy as np

import hopfcochlea as hc
from hopfcochlea.io import to_netcdf


def main() -> None:
    # the human Greenwood map between 95 % and 25 % of the partition's length from the apex, as 3 interleaved
    # chains: one chain of 24 sections this dense would have a small-signal gain of 130 dB (and warn)
    cochlea = hc.Cochlea.greenwood(24, low_hz=530.0, high_hz=15700.0, mu=np.linspace(-0.03, -0.08, 24), chains=3)
    gain = cochlea.small_signal_gain(cochlea.cf_hz).gain_db
    print(f"small-signal gain at the CF places: {float(np.diag(gain).min()):.0f}-{float(np.diag(gain).max()):.0f} dB")
    probe_osc = 12
    stim = hc.TwoTone(probe_db=30.0, sup_db=np.arange(30.0, 91.0, 10.0), sup_ratio=[0.5, 0.8, 1.25, 2.0],
                      probe_oscillator=probe_osc)
    ds = hc.steady_state(cochlea, stim)
    supp = ds.suppression_db.sel(oscillator=probe_osc)  # 20 log10(A / A of the probe alone)
    dp = 20 * np.log10(np.abs(ds.spectrum.sel(component=-1, oscillator=probe_osc)))
    print(f"probe at CF of oscillator {probe_osc}: {float(ds.probe_rad_s):.1f} rad/s; "
          f"harmonics used {int(ds.n_harmonics.min())}..{int(ds.n_harmonics.max())}")
    print("suppression 20 log10(A / A_alone), dB (rows: ratio, columns: suppressor level)")
    print(supp.round(2).to_pandas().to_string())
    print("2f1-f2 at the probe place, 20 log10 |c_-1|")
    print(dp.round(1).to_pandas().to_string())
    if len(sys.argv) > 1:
        print("wrote", to_netcdf(ds, sys.argv[1]))


if __name__ == "__main__":
    main()
