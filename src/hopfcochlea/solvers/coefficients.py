"""Fourier-coefficient helpers shared by the harmonic-balance and time-domain solvers (docs/numerics.md Secs. 3-4).

A two-tone state in the probe frame is ``u(t) = sum_{|n| <= K} c_n e^{i n D t}``, stored as a vector of length
2K + 1 with ``c_n`` at index ``n + K``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from .cubic import cubic_root_scalar


@njit(cache=True, nogil=True)
def pad(x, K):
    """Coefficient vector x (any length 2k+1) re-centred to length 2K+1 (truncating or zero-padding)."""
    k = (x.size - 1) // 2
    out = np.zeros(2 * K + 1, dtype=np.complex128)
    for i in range(x.size):
        n = i - k
        if -K <= n <= K:
            out[n + K] = x[i]
    return out


@njit(cache=True, nogil=True)
def norm_inf(x):
    """max |x_i|; NaN if any element is NaN (so that a NaN residual never passes a tolerance test)."""
    m = 0.0
    for v in x:
        av = abs(v)
        if av != av:
            return np.nan
        if av > m:
            m = av
    return m


@njit(cache=True, nogil=True)
def detuning_diag(K, w, mu, wp, D):
    """``a_n = i ((w_p + n D) / w - 1) - mu`` for n = -K..K (the linear part of Eq. 1 over w, probe frame)."""
    a = np.empty(2 * K + 1, dtype=np.complex128)
    for i in range(2 * K + 1):
        a[i] = 1j * ((wp + (i - K) * D) / w - 1.0) - mu
    return a


@njit(cache=True, nogil=True)
def mean_field_guess(F, K, w, mu, wp, D, sweeps=12):
    """Start for Newton: each component driven alone, damped by the others (Gauss-Seidel on
    ``c_n [(-mu + 2 X_{!n} + |c_n|^2) + i d_n] = F_n``; the two-mode ansatz of paper Eqs. 6-7).
    Returns (c, ok); ok is False if a cubic root failed (non-finite input)."""
    Fp = pad(F, K)
    a = detuning_diag(K, w, mu, wp, D)
    c = np.zeros(2 * K + 1, dtype=np.complex128)
    total = 0.0
    ok = True
    for _ in range(sweeps):
        for i in range(2 * K + 1):
            if Fp[i] == 0:
                continue
            others = total - abs(c[i]) ** 2
            if others < 0.0:
                others = 0.0
            p = a[i].real + 2.0 * others
            d = a[i].imag
            y, good = cubic_root_scalar(p, d * d, abs(Fp[i]) ** 2)
            if not good:
                ok = False
                continue
            new = Fp[i] / ((p + y) + 1j * d)
            total += abs(new) ** 2 - abs(c[i]) ** 2
            c[i] = new
    return c, ok


@njit(cache=True, nogil=True)
def trimmed_k(c, K_min, floor):
    """Smallest K' >= K_min keeping every |c_n| > floor max|c|."""
    K = (c.size - 1) // 2
    cut = floor * norm_inf(c)
    k = K
    while k > K_min and abs(c[K - k]) <= cut and abs(c[K + k]) <= cut:
        k -= 1
    return k


@njit(cache=True, nogil=True)
def floquet_bound(c, w, mu):
    """Upper bound ``-w (|mu| + min_t |u(t)|^2)`` (mu <= 0) on the Floquet exponents' real parts
    (docs/numerics.md Sec. 3.5); ``min_t |u|^2`` on a grid 8x finer than the harmonics."""
    K = (c.size - 1) // 2
    n_t = 16 * (2 * K + 1)
    rot = np.empty(c.size, dtype=np.complex128)
    term = c.copy()
    for i in range(c.size):
        rot[i] = np.exp(2j * np.pi * (i - K) / n_t)
    xmin = np.inf
    for _ in range(n_t):
        acc = 0j
        for i in range(c.size):
            acc += term[i]
            term[i] *= rot[i]  # c_n e^{2 pi i n m / n_t}, advanced one grid point
        x = acc.real * acc.real + acc.imag * acc.imag
        if x < xmin:
            xmin = x
    return -w * (abs(mu) + xmin) if mu <= 0 else w * mu


def threaded(work: Callable, items: Iterable, progress: Callable[[int, int], None] | None = None) -> list:
    """``[work(x) for x in items]`` on one thread per core (the compiled kernels release the GIL), in order;
    ``progress(done, total)`` after each item. Threads, not a numba parallel kernel: no extra compile time."""
    items = list(items)
    total = len(items)
    workers = min(total, os.cpu_count() or 1)
    out = []
    if workers <= 1:
        for x in items:
            out.append(work(x))
            if progress is not None:
                progress(len(out), total)
        return out
    with ThreadPoolExecutor(workers) as pool:
        for part in pool.map(work, items):
            out.append(part)
            if progress is not None:
                progress(len(out), total)
    return out
