"""Speed and memory of ``hopfcochlea.run`` / ``Stream`` on sounds (run by hand).

    python benchmarks/bench_listen.py [--seconds 1.0]

Real-time factor (seconds of audio per second of compute, one process, best of 3; each stream primed with 0.5 s of
the noise before the timing; envelope decimated to 1050 Hz) on 44.1 kHz white noise at 70 dB SPL for the paper chain
(N = 10) and Greenwood cochleae of N = 100, 300, 1000 channels as N/10 interleaved chains, the scaling exponent in
N, the saturated single 100-section chain as a stress figure, the generic kernel on the 100-channel cochlea as the
same run's baseline, the same cochlea with float32 lanes, with its full-rate response, at rtol = 5e-4, 1e-3 and 1e-2
and with noise, every row with its envelope error against an rtol = 1e-7 float64 run; the accuracy table over six
sounds (within 80 and 60 dB of the loudest, with float32 lanes at rtol 5e-4 beside float64); and the peak memory of
a 10x longer input with decimated output (fresh processes): through ``Stream`` and through ``hopfcochlea listen`` on
a WAV file, writing the netCDF file and the cochleagram.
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
from hopfcochlea.sound.plan import SOUND_RTOL

FS = 44100.0


#: Seconds of noise through a stream before the timing starts: the output lags the input by the filters' delay
#: (0.18 s at 44.1 kHz), so a stream's first 0.18 s integrate the filters' fill, cheaper than sound.
PRIME_S = 0.5


def rtf(cochlea: hc.Cochlea, seconds: float, generic: bool = False, repeats: int = 3, rtol: float = 1e-4,
        output_rate_hz: float | None = 1050.0, noise: float = 0.0,
        fs: float = FS, level_db: float = 70.0, error: bool = False,
        precision: str = "double") -> tuple[float, float, float]:
    """Seconds of audio per second of compute, the best of ``repeats`` runs (the shared machine only ever slows a
    run down), the mean steps per sample of the timed part, and (``error``) the worst oscillator's RMS envelope
    error of the timed part against an rtol = 1e-7 run of the same sound (:func:`worst_error`; NaN otherwise, and
    with noise, whose draws follow the step plan). Each run primes its stream with ``PRIME_S`` of the noise (which
    also compiles), then times the next ``seconds``. ``generic``: the complex-valued kernel of ``solvers.chain``
    even where the cochlea is layered chains (the baseline of ``solvers.wavefront``); ``precision``:
    ``Stream``'s (the reference run is double). The envelope is decimated to
    ``output_rate_hz`` (None: the full-rate complex response)."""
    w = hc.Waveform.noise(level_db, PRIME_S + seconds, fs, seed=0)
    n0 = int(PRIME_S * fs)
    peak = float(20 * np.log10(np.abs(w.samples).max() / 1e-4)) + 6.0

    def stream(tol: float) -> Stream:
        s = Stream(cochlea, fs, peak_db=peak, output_rate_hz=output_rate_hz, rtol=tol, noise=noise,
                   precision=precision if tol == rtol else "double")
        if generic:
            s._state["layers"] = 0
        s.process(w.samples[:n0])
        return s

    best, steps = 0.0, 0.0
    for _ in range(repeats):
        s = stream(rtol)
        before = s._state["steps"], s._state["samples"]
        t = time.perf_counter()
        out = s.process(w.samples[n0:])
        best = max(best, seconds / (time.perf_counter() - t))
        steps = (s._state["steps"] - before[0]) / (s._state["step_unit"] * (s._state["samples"] - before[1]))
    err = worst_error(out.envelope.values, stream(1e-7).process(w.samples[n0:]).envelope.values) if (
        error and not noise) else float("nan")
    return best, steps, err


MEMORY = ("import numpy as np, hopfcochlea as hc; from hopfcochlea.sound.listen import Stream;"
          "c = hc.Cochlea.paper(); s = Stream(c, 44100.0, peak_db=96.0, output_rate_hz=100.0);"
          "x = hc.Waveform.noise(70.0, 1.0, 44100.0, seed=0).samples;"
          "parts = [s.process(x) for _ in range({reps})] + [s.finish()];"
          "print([int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0])")


CLI = ("import hopfcochlea.cli as m\n"
       "try: m.main(['listen', {wav!r}, '--cf-map', 'paper', '--output-rate-hz', '1050', '--out', {out!r}, "
       "'--plot', {png!r}])\nexcept SystemExit as e: assert not e.code, e\n"
       "print([int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0])")


#: Google CARFAC's C++ front end (83 channels, float32, -O3 -march=native, one thread) as timed on a machine of
#: this kind for the filter-bank-speed issue: 44-47x real time, about 5.8 ns per channel-sample. Cited, not run.
CARFAC_NS_PER_CHANNEL_SAMPLE = 5.8

#: Sounds of the accuracy table (0.3 s each at 44.1 kHz): what the defaults must keep within 1e-3.
SOUNDS = {
    "pink noise 70 dB + 1733 Hz tone": lambda: hc.Waveform.noise(70.0, 0.3, FS, color="pink", seed=1)
    + hc.Waveform.tone(1733.0, 70.0, 0.3, FS, ramp_s=0.02),
    "tone at 0.45 fs, 80 dB": lambda: hc.Waveform.tone(0.45 * FS, 80.0, 0.3, FS, ramp_s=0.005),
    "click 95 dB (peak-equivalent)": lambda: hc.Waveform.click(95.0, 0.3, FS, delay_s=0.05),
    "two tones 2000/2400 Hz, 70/80 dB": lambda: hc.Waveform.tones([2000.0, 2400.0], [70.0, 80.0], 0.3, FS),
    # two an independent review found (loud, near Nyquist): over 1e-3 at rtol 5e-4, and the burst at 1e-4 too
    "tone at 0.44 fs, 90 dB": lambda: hc.Waveform.tone(0.44 * FS, 90.0, 0.3, FS),
    "20 ms burst at 18 kHz, 90 dB": lambda: hc.Waveform.concat([
        hc.Waveform(np.zeros(int(0.02 * FS)), FS), hc.Waveform.tone(18000.0, 90.0, 0.02, FS, ramp_s=0.002),
        hc.Waveform(np.zeros(int(0.26 * FS)), FS)]),
}
#: Oscillators counted in the envelope error: those within the cochleagram's 80 dB of the loudest (a response
#: 120 dB down, where the relative error of any integrator grows, is not what a person looks at).
SHOWN_DB = 80.0
#: The narrower window the accuracy table also gives: a cochleagram shown over 60 dB.
VIEW_DB = 60.0


def worst_error(envelope: np.ndarray, reference: np.ndarray, window_db: float = SHOWN_DB) -> float:
    """The worst oscillator's RMS envelope error relative to its own RMS, over the oscillators within
    ``window_db`` of the loudest (``reference``: time x oscillator, the rtol = 1e-7 run)."""
    rms = np.sqrt(np.mean(reference**2, axis=0))
    shown = rms >= rms.max() * 10 ** (-window_db / 20)
    return float((np.sqrt(np.mean((envelope - reference) ** 2, axis=0))[shown] / rms[shown]).max())


def envelope_errors(cochlea: hc.Cochlea, settings: tuple[tuple[float, str], ...]
                    ) -> list[tuple[str, float, str, float, float, float]]:
    """(sound, rtol, precision, :func:`worst_error` within ``SHOWN_DB`` and within ``VIEW_DB``, real-time factor)
    for each (rtol, precision) of ``settings``, against an rtol = 1e-7 run in float64; the envelope at 1050 Hz."""
    from hopfcochlea.sound.listen import peak_db

    def envelope(w, rtol, precision="double"):
        s = Stream(cochlea, FS, peak_db=peak_db(w), output_rate_hz=1050.0, rtol=rtol, precision=precision)
        t = time.perf_counter()
        e = np.concatenate([s.process(w.samples).envelope.values, s.finish().envelope.values])
        return e, w.duration_s / (time.perf_counter() - t)

    out = []
    for name, make in SOUNDS.items():
        w = make()
        ref, _ = envelope(w, 1e-7)
        for rtol, precision in settings:
            e, r = envelope(w, rtol, precision)
            out.append((name, rtol, precision, worst_error(e, ref), worst_error(e, ref, VIEW_DB), r))
    return out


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
            r, m, e = rtf(c, opts.seconds, error=True)
            rows.append((f"N = {n}" + (" (paper chain)" if n == 10 else f" ({n // 10} interleaved chains)"), r, m, e))
            ns.append(n)
            times.append(1.0 / r)
        rows.append(("N = 100 as one chain (saturated, ~370 dB of small-signal gain)",
                     *rtf(hc.Cochlea.greenwood(100), opts.seconds, error=True)))
        default = hc.Cochlea.greenwood(100, chains=10, high_hz=0.45 * FS)  # the listen default at 44.1 kHz
        rows.append(("N = 100 (10 chains), the generic complex-valued kernel (baseline, same run)",
                     *rtf(default, opts.seconds, generic=True, error=True)))
        rows.append(("N = 100 (10 chains), precision = 'single' (float32 lanes)",
                     *rtf(default, opts.seconds, error=True, precision="single")))
        rows.append(("N = 100 (10 chains), full-rate complex response (no decimation)",
                     *rtf(default, opts.seconds, output_rate_hz=None, error=True)))
        for rtol in (5e-4, 1e-3, 1e-2):
            rows.append((f"N = 100 (10 chains), rtol = {rtol:g}", *rtf(default, opts.seconds, rtol=rtol, error=True)))
        rows.append(("N = 100 (10 chains), noise = 1e-9 (the draws: ~1200 pairs a sample; no pathwise reference)",
                     *rtf(default, opts.seconds, noise=1e-9)))
    expo = np.polyfit(np.log(ns[1:]), np.log(times[1:]), 1)[0]
    print(f"44.1 kHz white noise at 70 dB SPL, {opts.seconds:g} s per measurement after {PRIME_S:g} s\n")
    print(f"| cochlea | real-time factor | mean steps per sample | ns per channel-sample | of CARFAC's "
          f"throughput | envelope error (within {SHOWN_DB:g} dB, against rtol = 1e-7) |\n|---|---|---|---|---|---|")
    for (name, r, m, e), n in zip(rows, [*ns, 100, 100, 100, 100, 100, 100, 100, 100], strict=True):
        per = 1e9 / (r * FS * n)
        err = "-" if np.isnan(e) else f"{e:.2e}"
        print(f"| {name} | {r:.3g}x | {m:.3g} | {per:.3g} | {CARFAC_NS_PER_CHANNEL_SAMPLE / per:.3f} | {err} |")
    print(f"\nCARFAC C++ (cited, 83 channels, one thread): {CARFAC_NS_PER_CHANNEL_SAMPLE:g} ns per channel-sample")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paper = hc.Cochlea.paper()
        # the whole 60 s, not extrapolated: and the same sound without noise in the same run, the baseline
        noisy = rtf(paper, 60.0, noise=1e-9, fs=16000.0, level_db=60.0, repeats=1)[0]
        quiet = rtf(paper, 60.0, fs=16000.0, level_db=60.0, repeats=1)[0]
    print(f"\n60 s of 60 dB SPL noise through the paper chain at 16 kHz with noise = 1e-9 (a noisy emission's "
          f"spectrum): {60 / noisy:.1f} s; without noise {60 / quiet:.1f} s ({quiet / noisy:.2f}x)")
    print(f"\nworst oscillator's RMS envelope error (within {SHOWN_DB:g} and {VIEW_DB:g} dB of the loudest) against "
          "rtol = 1e-7 in float64, the listen default cochlea (100 Greenwood channels up to 0.45 fs, 10 chains), "
          "0.3 s sounds\n")
    print(f"| sound | rtol | precision | envelope error within {SHOWN_DB:g} dB | within {VIEW_DB:g} dB | real-time "
          "factor |\n|---|---|---|---|---|---|")
    settings = ((SOUND_RTOL, "double"), (5e-4, "double"), (1e-3, "double"), (1e-2, "double"), (5e-4, "single"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, rtol, precision, err, view, r in envelope_errors(default, settings):
            print(f"| {name} | {rtol:g} | {precision} | {err:.2e} | {view:.2e} | {r:.3g}x |")
    print(f"\ncompute time ~ N^{expo:.2f} (N = 100-1000)")
    rss = [peak_rss(MEMORY.format(reps=k)) for k in (1, 10)]
    print(f"peak RSS, 1 s vs 10 s of input (paper chain, decimated output): {rss[0] / 1024:.0f} MiB vs "
          f"{rss[1] / 1024:.0f} MiB ({rss[1] / rss[0]:.2f}x)")
    rss = [cli_rss(k) for k in (1.0, 10.0)]
    print(f"peak RSS of `hopfcochlea listen` (paper chain, --output-rate-hz 1050, --out, --plot), 1 s vs 10 s WAV: "
          f"{rss[0] / 1024:.0f} MiB vs {rss[1] / 1024:.0f} MiB ({rss[1] / rss[0]:.2f}x)")


if __name__ == "__main__":
    main()
