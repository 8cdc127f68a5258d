"""Three or more tones: the quasi-periodic steady state of the whole chain (docs/numerics.md Sec. 4.6).

With M >= 3 incommensurate tones the response lives on an (M-1)-torus: it is not periodic in any frame, so the
whole chain is integrated (``time_domain.integrate_chain``, Lawson RK4 in the frame rotating at the mean of the
extreme frequencies) and each tone is demodulated with a 4-term Blackman-Harris window over a window that
resolves the closest pair of tones 64 bins apart. Steady state: two successive windows agree to ``rtol`` on
every tone above 1e-6 of the oscillator's largest response (10x the window's leakage), after allowing for the
leakage; a tone below that floor is known to the leakage, ~1e-7 of the largest response, in absolute terms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..status import NON_FINITE, OK, TIME_BUDGET
from . import time_domain as td
from .chain import chain_step, integrate_chain

#: Leakage of Blackman-Harris demodulation over 64-bin windows, relative to an oscillator's largest
#: component (measured 4e-8..1e-7 on the paper chain).
DEMOD_LEAK = 1e-7


@dataclass(frozen=True)
class QuasiPeriodicResult:
    """Demodulated complex amplitudes (tone, oscillator) in the lab frame and the run's diagnostics."""

    response: np.ndarray
    status: np.ndarray  # (oscillator,)
    change: float
    simulated_time_s: float
    n_steps: int
    step_s: float
    window_s: float
    floquet_bound: np.ndarray  # (oscillator,): -w_j (|mu_j| + min |u_j|^2 over the last window)


def solve(cf: np.ndarray, mu: np.ndarray, kappa: float, freq_rad_s: np.ndarray, amp: np.ndarray, rtol: float,
          max_time_s: float, progress: Callable[[float, float], None] | None = None,
          feeds: np.ndarray | None = None) -> QuasiPeriodicResult:
    """Integrate until two demodulation windows agree to ``rtol`` or ``max_time_s`` is spent.

    ``progress(t, max_time_s)`` is called after every window.
    """
    w = np.asarray(freq_rad_s, float)
    w_ref = 0.5 * (w.min() + w.max())
    nu = w - w_ref
    c_h = td.step_size_constant(rtol)
    h = chain_step(cf, mu, nu, amp, w_ref, c_h)
    gaps = np.diff(np.sort(w))
    sigma = float(np.min(cf * np.maximum(np.abs(mu), 1e-3)))
    # a window resolves tones 64 bins apart (Blackman-Harris leakage ~DEMOD_LEAK) and outlasts the slowest decay
    window = max(64 * 2 * np.pi / gaps.min(), 4.0 / sigma)
    n_win = int(np.ceil(window / h))
    # record >= 16 samples per period of the fastest rotating-frame tone (and of its intermodulation
    # lattice up to 4x): a coarser record would alias harmonics onto the demodulated bins
    nu_max = max(float(np.max(np.abs(nu))), float(gaps.min()))
    every = max(1, int(np.pi / (16.0 * nu_max * h)))
    n_win = every * int(np.ceil(n_win / every))
    N = cf.size
    feeds = np.arange(-1, N - 1) if feeds is None else np.asarray(feeds, dtype=np.int64)
    u = np.zeros(N, dtype=complex)
    t = 0.0
    prev = None
    change = np.inf
    status = np.full(N, TIME_BUDGET, dtype=np.int64)
    cur = np.full((w.size, N), np.nan + 0j)
    steps = 0
    bound = np.full(N, np.nan)
    while t + n_win * h <= max_time_s:  # whole windows within the budget: the budget is a budget
        rec = np.empty((n_win // every, N), dtype=complex)
        t0 = t
        t = integrate_chain(u, cf, mu, kappa, feeds, w_ref, amp, nu, t0, h, n_win, every, rec)
        steps += n_win
        if not np.isfinite(t):
            status[:] = NON_FINITE
            t = t0
            break
        times = t0 + every * h * np.arange(rec.shape[0])
        cur = demodulate(rec, times, nu)  # (tone, oscillator); against exp(i nu_k t): lab-frame amplitudes
        bound = -cf * (np.abs(mu) + np.min(np.abs(rec) ** 2, axis=0))
        if progress is not None:
            progress(min(t, max_time_s), max_time_s)
        if prev is not None:
            # windowed demodulation leaks ~DEMOD_LEAK of an oscillator's largest component into every bin:
            # changes below twice that are leakage, not transient
            big = np.abs(rec).max(axis=0, keepdims=True)  # the whole response, not only the tones
            excess = np.maximum(np.abs(cur - prev) - 2.0 * DEMOD_LEAK * big, 0.0)
            # a tone whose response is within the leakage floor cannot be demodulated to a relative tolerance
            # (a -200 dB tone is leakage only): it is held to the floor, absolutely, not tested relatively
            keep = np.abs(cur) > 10.0 * DEMOD_LEAK * big
            change = float(np.max(excess[keep] / np.abs(cur)[keep], initial=0.0))
            if change <= rtol:
                status[:] = OK
                break
        prev = cur
    return QuasiPeriodicResult(cur, status, change, t, steps, h, n_win * h, bound)


def blackman_harris(n: int) -> np.ndarray:
    """4-term Blackman-Harris window (side lobes -92 dB) for demodulating quasi-periodic responses."""
    x = 2.0 * np.pi * np.arange(n) / n
    return 0.35875 - 0.48829 * np.cos(x) + 0.14128 * np.cos(2 * x) - 0.01168 * np.cos(3 * x)


def demodulate(samples: np.ndarray, times: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Windowed (Blackman-Harris) complex amplitude of each rotating-frame frequency ``nu_k``.

    ``samples`` (T, N) -> (K, N). Used where the response is not periodic (three or more tones).
    """
    win = blackman_harris(samples.shape[0])
    phase = np.exp(-1j * np.outer(nu, times))  # (K, T)
    return (phase * win) @ samples / win.sum()
