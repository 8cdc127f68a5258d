"""Speed of hopfcochlea's steady states against what a user would otherwise write (run by hand).

    python benchmarks/bench_steady.py [--skip-ivp] [--ivp-time 1.6]

All numbers come from one run on one machine: harmonic balance (solver and full API call), the time-domain
engine, scipy.integrate.solve_ivp (DOP853, rtol 1e-8) on the same chain integrated to steady state and
demodulated over one common period, the Fig. 3 grid, the peak memory of a 100 x 100 x 10 grid, the CLI's start,
and ``hopfcochlea reproduce`` cold (a fresh, empty numba cache directory) and warm, ``--repeat`` times each,
alternating, reported as min-max ranges.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from hopfcochlea import Cochlea, TwoTone, steady_state
from hopfcochlea.solvers import harmonic_balance as hb
from hopfcochlea.solvers import hb_chain
from hopfcochlea.units import db_spl_to_amplitude

PROBE_DB, SUP_DB, RATIO = 30.0, 60.0, 8.0


def fresh_process(setup: str, work: str, report: str) -> tuple[float, float, str]:
    """``work`` timed in a new Python process after ``setup`` (numpy as np and hopfcochlea as hc imported):
    (seconds, peak resident memory in MiB (VmHWM), the value of the expression ``report``)."""
    code = (f"import numpy as np, time, hopfcochlea as hc; {setup or 'pass'}; t = time.perf_counter(); {work};"
            "peak = [int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmHWM')][0];"
            f"print(time.perf_counter() - t, peak, {report})")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1]) / 1024, out[2]


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def ivp_point(c: Cochlea, t_end: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Lab-frame chain with solve_ivp (complex state), demodulated over the last common period."""
    wp = float(c.cf_rad_s[4])
    ws = RATIO * wp
    f, g = db_spl_to_amplitude(PROBE_DB), db_spl_to_amplitude(SUP_DB)
    w, mu, kappa = c.cf_rad_s, c.mu, c.coupling

    def rhs(t, z):
        forcing = np.empty_like(z)
        forcing[0] = f * np.exp(1j * wp * t) + g * np.exp(1j * ws * t)
        forcing[1:] = kappa * z[:-1]
        return w * ((mu + 1j) * z - np.abs(z) ** 2 * z + forcing)

    period = 2 * np.pi / (ws - wp)
    m = 256
    t_eval = t_end - period + period * np.arange(m) / m
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(c.n, complex), method="DOP853", rtol=1e-8, atol=1e-12,
                    t_eval=t_eval)
    elapsed = time.perf_counter() - t0
    u = sol.y * np.exp(-1j * wp * t_eval)  # probe frame
    ph = np.exp(-1j * (ws - wp) * t_eval)
    return elapsed, np.abs(u.mean(axis=1)), np.abs((u * ph).mean(axis=1))


def shown(t: float | tuple[float, float]) -> str:
    if isinstance(t, tuple):
        return f"{shown(t[0])} - {shown(t[1])}"
    return f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s"


def reproduce_time(args: list[str], cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    exe = str(Path(sys.executable).with_name("hopfcochlea"))
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        subprocess.run([exe, "reproduce", "--out", out, *args], check=True, env=env, capture_output=True)
        return time.perf_counter() - t


def map_anatomy(c: Cochlea, lev: np.ndarray, ratios: np.ndarray) -> list[tuple[str, float, str]]:
    """Where the 17 x 17 x 21 distortion map's time goes: its time inside the compiled per-point solves
    (``hb_point``), and the floor of one LU factorisation (LAPACK sgetrf, float32 as the kernel's, one thread) per
    (point, oscillator) at the K it ends with; and the compiled solves' first compilation in a fresh process with
    an empty numba cache."""
    from scipy.linalg.lapack import sgetrf
    from threadpoolctl import threadpool_limits

    from hopfcochlea.protocols.distortion import distortion
    from hopfcochlea.solvers import hb_point
    from hopfcochlea.steady import solve_points

    spent = [0.0]
    inner = hb_point.solve_oscillator_compiled

    def timed(*args):
        t0 = time.perf_counter()
        out = inner(*args)
        spent[0] += time.perf_counter() - t0
        return out

    hb._kernel.cache_clear()
    hb_point.solve_oscillator_compiled = timed
    try:
        t0 = time.perf_counter()
        distortion(c, 5, ratios, lev, lev, optimal_ratio=False)
        total = time.perf_counter() - t0
    finally:
        hb_point.solve_oscillator_compiled = inner
        hb._kernel.cache_clear()
    R, L1, L2 = (x.ravel() for x in np.meshgrid(ratios, lev, lev, indexing="ij"))
    w2 = float(c.cf_rad_s[4])
    k = solve_points(c, w2 / R, w2 - w2 / R, db_spl_to_amplitude(L1).astype(complex),
                     db_spl_to_amplitude(L2).astype(complex), stability="none", components=np.array([-1]))
    k = k["n_harmonics"].ravel()
    floor = 0.0
    with threadpool_limits(1):
        for K in np.unique(k):
            n = 2 * (2 * int(K) + 1)
            A = np.asfortranarray(np.random.default_rng(0).random((n, n)) + n * np.eye(n), dtype=np.float32)
            reps = max(3, int(2e7 / n**3))
            t0 = time.perf_counter()
            for _ in range(reps):
                sgetrf(A)
            floor += np.sum(k == K) * (time.perf_counter() - t0) / reps
    with tempfile.TemporaryDirectory() as cache:
        code = ("import time; t = time.perf_counter(); from hopfcochlea.solvers import harmonic_balance as hb;"
                "hb._kernel(True); hb._kernel(False); print(time.perf_counter() - t)")  # numba and both kernels
        compile_s = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                         env=dict(os.environ, NUMBA_CACHE_DIR=cache)).stdout.split()[-1])
    return [(f"  of which in the compiled per-point solves ({total:.3g} s this run)", spent[0],
             f"{spent[0] / total:.0%}"),
            ("  floor: one LU (sgetrf, 1 thread) per (point, oscillator) at its final K", floor,
             f"{k.size} solves"),
            ("the compiled solves' first compilation (empty numba cache)", compile_s, "once per machine")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-ivp", action="store_true", help="skip the (slow) solve_ivp reference")
    ap.add_argument("--ivp-time", type=float, default=1.6, help="simulated seconds for solve_ivp (steady by ~1.5 s)")
    ap.add_argument("--repeat", type=int, default=3, help="cold/warm reproduce pairs")
    opts = ap.parse_args()
    c = Cochlea.paper()
    stim = TwoTone(PROBE_DB, SUP_DB, RATIO)
    rows = []

    ref = steady_state(c, stim, method="hb")
    wp = float(c.cf_rad_s[4])
    arrs = (np.full((1, 1), wp), np.full((1, 1), (RATIO - 1) * wp), np.full((1, 1), db_spl_to_amplitude(PROBE_DB) + 0j),
            np.full((1, 1), db_spl_to_amplitude(SUP_DB) + 0j))
    t_kernel = best_of(lambda: hb_chain.solve(c.cf_rad_s, c.mu, 1.0, *(a.ravel() for a in arrs), 4, 256, 1), 50)
    t_api = best_of(lambda: steady_state(c, stim, method="hb"), 50)
    steady_state(c, stim, method="time")
    t_td = best_of(lambda: steady_state(c, stim, method="time"), 5)
    td = steady_state(c, stim, method="time")
    err_td = float(np.max(np.abs(td.probe_amplitude / ref.probe_amplitude - 1)))
    rows += [("one steady state (paper chain, 10 osc.): HB solver (numpy)", t_kernel, "residual <= 1e-14"),
             ("one steady state: HB via steady_state() (Dataset built)", t_api, ""),
             ("one steady state: time-domain engine, rtol 1e-6", t_td, f"max rel. dev. of A_j from HB {err_td:.1e}")]
    if not opts.skip_ivp:
        t_ivp, a_ivp, b_ivp = ivp_point(c, opts.ivp_time)
        err = float(np.max(np.abs(a_ivp / ref.probe_amplitude.values - 1)))
        rows.append((f"one steady state: solve_ivp DOP853 rtol 1e-8 ({opts.ivp_time:g} s simulated)", t_ivp,
                     f"max rel. dev. of A_j from HB {err:.1e}"))

    grid = TwoTone(30.0, np.arange(30.0, 101.0, 1.0), [8.0, 4.0, 0.25, 0.125])
    steady_state(c, grid)
    t_grid = best_of(lambda: steady_state(c, grid), 5)
    rows.append(("Fig. 3 grid, 4 ratios x 71 levels x 10 osc., HB warm", t_grid, ""))
    grid5 = TwoTone(30.0, np.arange(30.0, 101.0, 5.0), [8.0, 4.0, 0.25, 0.125])
    t_grid_td = best_of(lambda: steady_state(c, grid5, method="time"), 1)
    rows.append(("Fig. 3 grid, 5 dB steps (60 points), time domain", t_grid_td, ""))

    from hopfcochlea import suppression_tuning

    suppression_tuning(c)
    t_tune = best_of(lambda: suppression_tuning(c), 3)
    rows.append(("suppression tuning curve, 100 suppressor frequencies, to 0.001 dB (paper chain)", t_tune, ""))
    from hopfcochlea.protocols.distortion import distortion

    ratios = np.linspace(1.05, 1.5, 21)
    for top in (40.0, 60.0, 80.0):
        lev = np.arange(0.0, top + 1.0, 5.0)
        distortion(c, 5, ratios[:2], lev[:2], lev[:2], optimal_ratio=False)
        t0 = time.perf_counter()
        ds_map = distortion(c, 5, ratios, lev, lev, optimal_ratio=False)
        t_map = time.perf_counter() - t0
        ds = distortion(c, 5, ratios[::10], lev[-1:], lev[-1:], optimal_ratio=False)
        rows.append((f"distortion map {lev.size} x {lev.size} (L1 x L2 = 0-{top:g} dB SPL) x 21 f2/f1 (1.05-1.5) x "
                     "10 osc., HB warm", t_map, f"K at the top level {int(ds.attrs['max_harmonics_used'])}"))
    from hopfcochlea.protocols import distortion as dp  # the golden section alone: a difference of two map
    # timings would be lost in their noise

    _, _, _, dims, shape, pl1, pl2 = dp.arguments(c, 5, ratios, lev, lev, None, 1)
    w2 = float(c.cf_rad_s[4])
    t_best = best_of(lambda: dp._optimal(c, 5, w2, ratios, ds_map, pl1, pl2, dims, shape), 2)
    rows.append(("  + best f2/f1 (golden section, 17 x 17 levels)", t_best, ""))
    t, peak, _ = fresh_process("from hopfcochlea.protocols.distortion import distortion",
                               "lev = np.arange(0.0, 81.0, 5.0); distortion(hc.Cochlea.paper(), 5, "
                               "np.linspace(1.05, 1.5, 21), lev, lev, optimal_ratio=False)", "0")
    rows.append(("the 17 x 17 x 21 distortion map in a fresh process", t, f"peak RSS {peak:.0f} MiB"))
    rows += map_anatomy(c, lev, ratios)
    with tempfile.TemporaryDirectory() as where:
        t_char = best_of(lambda: subprocess.run([str(Path(sys.executable).with_name("hopfcochlea")), "characterize",
                                                 "--out", where], check=True, capture_output=True), 2)
    rows.append(("hopfcochlea characterize (paper chain), fresh process", t_char, "every protocol, 4 netCDF, 3 PNG, "
                 "physiology.md"))
    with tempfile.TemporaryDirectory() as where, tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)  # nothing compiled yet: the first run on a new machine
        t0 = time.perf_counter()
        subprocess.run([str(Path(sys.executable).with_name("hopfcochlea")), "characterize", "--out", where],
                       check=True, capture_output=True, env=env)
        rows.append(("hopfcochlea characterize, cold: empty numba cache", time.perf_counter() - t0, ""))
    t, peak, n_comp = fresh_process("", "ds = hc.steady_state(hc.Cochlea.paper(), hc.TwoTone(30, np.linspace(30, 100, "
                                    "100), np.geomspace(0.1, 10, 101)[np.r_[0:50, 51:101]]), strict=False)",
                                    "ds.sizes['component']")
    rows.append(("100 x 100 grid (ratios 0.1-10 x 30-100 dB SPL) x 10 osc., HB, fresh process", t,
                 f"peak RSS {peak:.0f} MiB, K up to {(int(n_comp) - 1) // 2}"))
    exe = str(Path(sys.executable).with_name("hopfcochlea"))
    t_help = best_of(lambda: subprocess.run([exe, "--help"], check=True, capture_output=True), 5)
    rows.append(("hopfcochlea --help (start-up)", t_help, "median of 5"))

    cold, warm = [], []
    with tempfile.TemporaryDirectory() as base:
        for i in range(opts.repeat):
            cache = str(Path(base) / f"cache{i}")  # a fresh numba cache: nothing compiled yet
            cold.append(reproduce_time([], cache))
            warm.append(reproduce_time([], cache))
        rows.append(("hopfcochlea reproduce (1 dB steps), cold: empty numba cache", (min(cold), max(cold)),
                     f"{opts.repeat} runs"))
        rows.append(("hopfcochlea reproduce (1 dB steps), warm", (min(warm), max(warm)), f"{opts.repeat} runs; "
                     f"cold/warm {min(c / w for c, w in zip(cold, warm, strict=True)):.2f}-"
                     f"{max(c / w for c, w in zip(cold, warm, strict=True)):.2f}"))
        td_args = ["--method", "time", "--levels", "30:100:5"]
        reproduce_time(td_args, cache)  # compiles the time-domain kernels into this cache
        rows.append(("hopfcochlea reproduce --method time --levels 30:100:5, warm", reproduce_time(td_args, cache),
                     ""))

    print(f"machine: {os.cpu_count()} cores; python {sys.version.split()[0]}\n")
    print("| task | time | note |\n|---|---|---|")
    for name, t, note in rows:
        print(f"| {name} | {shown(t)} | {note} |")
    if not opts.skip_ivp:
        print(f"\nspeed-up over solve_ivp: HB kernel {t_ivp / t_kernel:.3g}x, HB API {t_ivp / t_api:.3g}x, "
              f"time domain {t_ivp / t_td:.3g}x")


if __name__ == "__main__":
    main()
