"""Two-tone steady states of the whole chain by harmonic balance, oscillator by oscillator (docs/numerics.md
Sec. 3), and their stability.

The chain is feed-forward: oscillator j is driven by ``kappa`` times the state of the one feeding it (the input's
two tones for the first), so the chain is solved one oscillator at a time (``harmonic_balance.solve_oscillator``),
and its Floquet spectrum is the union of the oscillators' ones: the contraction bound
``Re lambda <= -w_j (|mu_j| + min_t |u_j(t)|^2)`` (``coefficients.floquet_bound``) or the exponents themselves from
the complex Hill matrix (:func:`hill_max_real`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..status import INPUT_NOT_CONVERGED, OK
from .coefficients import floquet_bound
from .harmonic_balance import BLOCK_BYTES, MAX_ITER, TOL, TOL_K, as_array, products, solve_oscillator, width


def hill_max_real(c: np.ndarray, w: float, mu: float, wp: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Largest real part of the Floquet exponents (1/s) of the linearisation about each u(t) (Hill method).

    With ``delta = e^{lambda t} sum q_n e^{i n D t}`` and, independently, ``conj(delta) = e^{lambda t}
    sum p_n e^{i n D t}``: ``lambda q = [w(mu+i) - i w_p - i n D] q - w (2P * q + S * p)`` and
    ``lambda p = [w(mu-i) + i w_p - i n D] p - w (2P * p + conj(S)(-.) * q)`` (convolutions).
    """
    B, n2 = c.shape
    K = (n2 - 1) // 2
    out = np.full(B, np.nan)
    i = np.arange(n2)
    n = i - K
    chunk = max(1, BLOCK_BYTES // (16 * (2 * n2) ** 2))  # Hill matrices built at once
    for s in range(0, B, chunk):
        sl = slice(s, s + chunk)
        P, S, _ = products(c[sl])
        k = i[:, None] - i[None, :] + 2 * K  # index of n - m in the -2K..2K spectra
        H = np.zeros((c[sl].shape[0], 2 * n2, 2 * n2), dtype=complex)
        H[:, :n2, :n2] = -2.0 * w * P[:, k]
        H[:, n2:, n2:] = -2.0 * w * P[:, k]
        H[:, :n2, n2:] = -w * S[:, k]
        H[:, n2:, :n2] = -w * np.conj(S[:, 4 * K - k])  # spectrum of conj(u^2) at n - m
        H[:, i, i] += w * (mu + 1j) - 1j * wp[sl, None] - 1j * n * D[sl, None]
        H[:, n2 + i, n2 + i] += w * (mu - 1j) + 1j * wp[sl, None] - 1j * n * D[sl, None]
        out[sl] = np.max(np.linalg.eigvals(H).real, axis=1)
    return out


def solve(cf: np.ndarray, mu: np.ndarray, kappa: float, wp: np.ndarray, D: np.ndarray, f: np.ndarray, g: np.ndarray,
          K_min: int, K_max: int, stability: int = 1, progress: Callable[[int, int], None] | None = None,
          tol: float = TOL, tol_k: float = TOL_K, max_iter: int = MAX_ITER,
          feeds: np.ndarray | None = None, components: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Two-tone steady states of the whole chain at every point (1-D ``wp, D, f, g``), oscillator by oscillator.

    ``stability``: 0 none, 1 the contraction bound, 2 Hill-matrix exponents. Returns coefficients (B, N, 2K + 1)
    with K the largest reached, and per (point, oscillator) the K used, residual, Newton iterations, status,
    truncation estimate and Floquet value. Downstream of a failed oscillator the status is
    ``input_not_converged``. ``feeds[j]``: the oscillator driving j (-1: the input; default the paper's chain).
    ``progress(done, N)`` is called after each oscillator. With ``components`` (harmonic numbers n) only those
    coefficients are returned, (B, N, len(components)), zero beyond an oscillator's K, and each oscillator's
    full spectrum is let go once no oscillator below it is fed by it (a large grid's memory).
    """
    B, N = f.size, cf.size
    feeds = np.arange(-1, N - 1) if feeds is None else feeds
    external = np.zeros((B, 3), dtype=complex)
    external[:, 1], external[:, 2] = f, g
    solved_ok = []
    cols = {name: np.zeros((B, N), dtype=dt) for name, dt in (("k", np.int64), ("resid", float), ("iters", np.int64),
                                                               ("status", np.int64), ("tail", float), ("floq", float))}
    cols["floq"][:] = np.nan
    coefs: list[np.ndarray | Sequence | None] = []
    extents: list[np.ndarray] = []
    last_use = {int(src): j for j, src in enumerate(feeds) if src >= 0}
    picked = None if components is None else np.zeros((B, N, len(components)), dtype=complex)
    K_reached = 0
    for j in range(N):
        src = feeds[j]
        if src < 0:
            F, upstream_ok, need = external, np.ones(B, bool), None
        else:  # (the input's extent is its source's: scale-free, and known per K solved)
            F, upstream_ok = coefs[src], solved_ok[src]
            need = extents[src] if kappa != 0 else np.zeros(B, np.int64)  # kappa = 0: no input harmonics
        c, k, rn, it, st, tl, ext = solve_oscillator(F, cf[j], mu[j], wp, D, K_min, K_max, tol, tol_k, max_iter,
                                                     need, 1.0 if src < 0 else kappa)
        extents.append(ext)
        coefs.append(c)
        K_reached = max(K_reached, width(c, K_min))
        if picked is not None:
            comps = np.asarray(components)
            if isinstance(c, np.ndarray):
                kc = (c.shape[-1] - 1) // 2
                inside = np.abs(comps) <= kc  # beyond the K reached: zero (as ``picked`` starts)
                picked[:, j, inside] = c[:, kc + comps[inside]]
            else:
                from .hb_point import pick

                picked[:, j] = pick(c, comps, width(c, K_min))
            for i in range(j + 1):
                if last_use.get(i, -1) <= j:
                    coefs[i] = None  # no oscillator below is fed by it
        st = np.where(upstream_ok, st, INPUT_NOT_CONVERGED)
        solved_ok.append(st == OK)
        for name, v in (("k", k), ("resid", rn), ("iters", it), ("status", st), ("tail", tl)):
            cols[name][:, j] = v
        if stability:
            c = as_array(c, K_min)
            good = np.isfinite(c).all(axis=1)
            if stability == 1:
                cols["floq"][good, j] = floquet_bound(c[good], cf[j], mu[j])
            else:
                cols["floq"][good, j] = hill_max_real(c[good], cf[j], mu[j], wp[good], D[good])
        if progress is not None:
            progress(j + 1, N)
    if picked is not None:
        return picked, cols["k"], cols["resid"], cols["iters"], cols["status"], cols["tail"], cols["floq"]
    coef = np.zeros((B, N, 2 * K_reached + 1), dtype=complex)
    for j, c in enumerate(coefs):
        c = as_array(c, K_min)
        k = (c.shape[-1] - 1) // 2
        coef[:, j, K_reached - k : K_reached + k + 1] = c
    return coef, cols["k"], cols["resid"], cols["iters"], cols["status"], cols["tail"], cols["floq"]
