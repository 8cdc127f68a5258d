"""Speed and memory of ``hopfcochlea.run`` / ``Stream`` on sounds (run by hand).

    python benchmarks/bench_listen.py [--seconds 1.0]

Real-time factor (seconds of audio per second of compute, one process, best of 3; each stream primed with 0.5 s of
the noise before the timing; envelope decimated to 1050 Hz) on 44.1 kHz white noise at 70 dB SPL for the paper
chain (N = 10) and Greenwood cochleae of N = 100, 300, 1000 channels as N/10 interleaved chains, the scaling
exponent in N, the saturated single 100-section chain as a stress figure, the generic kernel on the 100-channel
cochlea as the same run's baseline, the same cochlea with its full-rate response and at rtol = 1e-3 and 1e-2, and
the peak memory of a 10x longer input with decimated output (fresh processes): through ``Stream`` and through
``hopfcochlea listen`` on a WAV file, writing the netCDF file and the cochleagram.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import hopfcochlea as hc
from hopfcochlea.sound.listen import Stream

FS = 44100.0


#: Seconds of noise through a stream before the timing starts: the output lags the input by the filters' delay
#: (0.18 s at 44.1 kHz), so a stream's first 0.18 s integrate the filters' fill, cheaper than sound.
PRIME_S = 0.5


def rtf(cochlea: hc.Cochlea, seconds: float, generic: bool = False, repeats: int = 3, rtol: float = 1e-4,
        output_rate_hz: float | None = 1050.0) -> tuple[float, float]:
    """Seconds of audio per second of compute, the best of ``repeats`` runs (the shared machine only ever slows a
    run down), and the mean steps per sample of the timed part. Each run primes its stream with ``PRIME_S`` of
    the noise (which also compiles), then times the next ``seconds``. ``generic``: the complex-valued kernel of
    ``solvers.chain`` even where the cochlea is layered chains (the baseline of ``solvers.layered``). The envelope
    is decimated to ``output_rate_hz`` (None: the full-rate complex response, ``listen``'s default)."""
    w = hc.Waveform.noise(70.0, PRIME_S + seconds, FS, seed=0)
    n0 = int(PRIME_S * FS)
    peak = float(20 * np.log10(np.abs(w.samples).max() / 1e-4)) + 6.0
    best, steps = 0.0, 0.0
    for _ in range(repeats):
        s = Stream(cochlea, FS, peak_db=peak, output_rate_hz=output_rate_hz, rtol=rtol)
        if generic:
            s._state["layers"] = 0
        s.process(w.samples[:n0])
        before = s._state["steps"], s._state["samples"]
        t = time.perf_counter()
        s.process(w.samples[n0:])
        best = max(best, seconds / (time.perf_counter() - t))
        steps = (s._state["steps"] - before[0]) / (s._state["step_unit"] * (s._state["samples"] - before[1]))
    return best, steps


MEMORY = ("import numpy as np, hopfcochlea as hc; from hopfcochlea.sound.listen import Stream;"
          "c = hc.Cochlea.paper(); s = Stream(c, 44100.0, peak_db=96.0, output_rate_hz=100.0);"
          "x = hc.Waveform.noise(70.0, 1.0, 44100.0, seed=0).samples;"
          "parts = [s.process(x) for _ in range({reps})] + [s.finish()];"
          "print([int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0])")


CLI = ("import hopfcochlea.cli as m\n"
       "try: m.main(['listen', {wav!r}, '--cf-map', 'paper', '--output-rate-hz', '1050', '--out', {out!r}, "
       "'--plot', {png!r}])\nexcept SystemExit as e: assert not e.code, e\n"
       "print([int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0])")


def peak_rss(code: str) -> int:
    """VmHWM of a fresh process running ``code`` (kB)."""
    return int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout.split()[-1])


def cli_rss(seconds: float) -> int:
    d = Path(tempfile.mkdtemp())
    hc.Waveform.noise(70.0, seconds, FS, seed=0).write(d / "in.wav", full_scale_db=100.0)
    return peak_rss(CLI.format(wav=str(d / "in.wav"), out=str(d / "o.nc"), png=str(d / "o.png")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="seconds of audio per measurement")
    opts = ap.parse_args()
    rows, ns, times = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for n in (10, 100, 300, 1000):
            c = hc.Cochlea.paper() if n == 10 else hc.Cochlea.greenwood(n, chains=n // 10)
            r, m = rtf(c, opts.seconds)
            rows.append((f"N = {n}" + (" (paper chain)" if n == 10 else f" ({n // 10} interleaved chains)"), r, m))
            ns.append(n)
            times.append(1.0 / r)
        r, m = rtf(hc.Cochlea.greenwood(100), opts.seconds)
        rows.append(("N = 100 as one chain (saturated, ~370 dB of small-signal gain)", r, m))
        default = hc.Cochlea.greenwood(100, chains=10)
        r, m = rtf(default, opts.seconds, generic=True)
        rows.append(("N = 100 (10 chains), the generic complex-valued kernel (baseline, same run)", r, m))
        r, m = rtf(default, opts.seconds, output_rate_hz=None)
        rows.append(("N = 100 (10 chains), full-rate complex response (no decimation)", r, m))
        for rtol in (1e-3, 1e-2):
            r, m = rtf(default, opts.seconds, rtol=rtol)
            rows.append((f"N = 100 (10 chains), rtol = {rtol:g}", r, m))
    expo = np.polyfit(np.log(ns[1:]), np.log(times[1:]), 1)[0]
    print(f"44.1 kHz white noise at 70 dB SPL, {opts.seconds:g} s per measurement after {PRIME_S:g} s\n")
    print("| cochlea | real-time factor | mean steps per sample |\n|---|---|---|")
    for name, r, m in rows:
        print(f"| {name} | {r:.3g}x | {m:.3g} |")
    print(f"\ncompute time ~ N^{expo:.2f} (N = 100-1000)")
    rss = [peak_rss(MEMORY.format(reps=k)) for k in (1, 10)]
    print(f"peak RSS, 1 s vs 10 s of input (paper chain, decimated output): {rss[0] / 1024:.0f} MiB vs "
          f"{rss[1] / 1024:.0f} MiB ({rss[1] / rss[0]:.2f}x)")
    rss = [cli_rss(k) for k in (1.0, 10.0)]
    print(f"peak RSS of `hopfcochlea listen` (paper chain, --output-rate-hz 1050, --out, --plot), 1 s vs 10 s WAV: "
          f"{rss[0] / 1024:.0f} MiB vs {rss[1] / 1024:.0f} MiB ({rss[1] / rss[0]:.2f}x)")


if __name__ == "__main__":
    main()
