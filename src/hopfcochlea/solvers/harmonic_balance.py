"""Harmonic balance for two-tone steady states of the chain (docs/numerics.md Sec. 3).

In the frame rotating with the probe, ``z_j = e^{i w_p t} u_j``, the response to
``F_ext = f e^{i w_p t} + g e^{i w_s t}`` is periodic with period ``2 pi / D``, ``D = w_s - w_p``, for every
ratio (phase equivariance of Eq. 1). With ``u_j(t) = sum_{|n|<=K} c_n e^{i n D t}`` each oscillator solves

    R_n = a_n c_n + (|u|^2 u)_n - F_n = 0,   a_n = i ((w_p + n D) / w_j - 1) - mu_j,          (HB)

(Eq. 1 divided by ``w_j``), ``F = f, g`` at ``n = 0, 1`` for j = 1 and ``F = kappa c^{(j-1)}`` down the chain.
The cubic is evaluated by exact discrete convolutions of the coefficient vectors, so nothing aliases
(the result equals an FFT on a grid of >= 4K+2 points). Newton uses the exact Jacobian

    d(|u|^2 u) = 2 |u|^2 du + u^2 conj(du):   J1[n,m] = a_n delta_nm + 2 P_{n-m},  J2[n,m] = S_{n+m},

with P the spectrum of |u|^2 and S that of u^2, solved as a real system of size 2(2K+1).
K is raised (doubled) until the out-of-band correction ``(F_n - (|u|^2 u)_n) / a_n``, ``K < |n| <= 3K``,
is below ``tol`` times the largest coefficient: a residual check on the oversampled spectrum.
Stability. For two solutions u, v of one oscillator driven by the same input,
``d|u - v|^2/dt = 2 w_j [mu_j |u-v|^2 - Re(conj(u-v)(|u|^2 u - |v|^2 v))] <= 2 w_j mu_j |u - v|^2`` because
``z |z|^2`` is the gradient of the convex ``|z|^4 / 4``; for the linearisation the sharper bound is
``Re lambda <= -w_j (|mu_j| + min_t |u_j(t)|^2)``. So for mu < 0 the periodic state is unique and stable, and
every Floquet exponent obeys that bound (``floquet_bound``, cheap, the default). ``hill_max_real`` computes
the exponents themselves from the complex Hill matrix (the tests check them against the bound).
Because the chain is feed-forward its Floquet spectrum is the union of the oscillators' ones.

Memory follows use: each line's coefficient buffer grows to the K its points reach (never ``K_max``), and lines
run in threads (the kernels release the GIL) rather than a parallel kernel, which would cost compile time.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..status import HARMONIC_LIMIT, INPUT_NOT_CONVERGED, NEWTON_FAILED, NON_FINITE, OK, SINGULAR_JACOBIAN
from .coefficients import detuning_diag, floquet_bound, mean_field_guess, norm_inf, pad, threaded, trimmed_k


@njit(cache=True, nogil=True)
def _products(c):
    """Spectra of |u|^2 (P, -2K..2K), u^2 (S, -2K..2K) and |u|^2 u (Q, -3K..3K) by exact convolution."""
    n2 = c.size
    P = np.zeros(2 * n2 - 1, dtype=np.complex128)
    S = np.zeros(2 * n2 - 1, dtype=np.complex128)
    cc = np.conj(c)
    for i in range(n2):
        ci = c[i]
        cci = cc[i]
        for m in range(n2):
            P[m - i + n2 - 1] += c[m] * cci
            S[i + m] += ci * c[m]
    Q = np.zeros(3 * n2 - 2, dtype=np.complex128)
    for k in range(2 * n2 - 1):
        pk = P[k]
        if pk == 0:
            continue
        for m in range(n2):
            Q[k + m] += pk * c[m]
    return P, S, Q


@njit(cache=True, nogil=True)
def _residual(c, a, F, K):
    # explicit loops, not array expressions: numba's broadcasting checks would pull in (and compile) its
    # string-formatting machinery, seconds of a first run
    P, S, Q = _products(c)
    R = np.empty(2 * K + 1, dtype=np.complex128)
    for i in range(2 * K + 1):
        R[i] = a[i] * c[i] + Q[2 * K + i] - F[i]
    return R, P, S, Q


@njit(cache=True, nogil=True)
def _newton_matrix(a, P, S, K):
    n2 = 2 * K + 1
    J = np.empty((2 * n2, 2 * n2))
    for i in range(n2):
        for m in range(n2):
            j1 = 2.0 * P[i - m + 2 * K]
            if i == m:
                j1 += a[i]
            j2 = S[i + m]
            A = j1 + j2
            B = 1j * (j1 - j2)
            J[i, m] = A.real
            J[i, n2 + m] = B.real
            J[n2 + i, m] = A.imag
            J[n2 + i, n2 + m] = B.imag
    return J


@njit(cache=True, nogil=True)
def solve_dense(J, rhs):
    """(x, ok) with J x = rhs: Gaussian elimination with partial pivoting (J, rhs overwritten); ok is False
    for a matrix singular to working precision. The systems are small (2(2K+1) <= ~500) and well conditioned;
    a hand loop compiles far faster than LAPACK bindings."""
    n = rhs.size
    x = np.zeros(n)
    for k in range(n):
        p = k
        best = abs(J[k, k])
        for i in range(k + 1, n):
            if abs(J[i, k]) > best:
                best = abs(J[i, k])
                p = i
        if not best > 0.0:  # zero or NaN pivot
            return x, False
        if p != k:
            for m in range(k, n):
                J[k, m], J[p, m] = J[p, m], J[k, m]
            rhs[k], rhs[p] = rhs[p], rhs[k]
        inv = 1.0 / J[k, k]
        for i in range(k + 1, n):
            factor = J[i, k] * inv
            if factor != 0.0:
                for m in range(k + 1, n):
                    J[i, m] -= factor * J[k, m]
                rhs[i] -= factor * rhs[k]
    for k in range(n - 1, -1, -1):
        acc = rhs[k]
        for m in range(k + 1, n):
            acc -= J[k, m] * x[m]
        x[k] = acc / J[k, k]
    return x, True


@njit(cache=True, nogil=True)
def newton_oscillator(c0, F, w, mu, wp, D, tol, max_iter):
    """Newton on (HB) at fixed K = (len(c0) - 1) / 2. Returns (c, residual_inf, iterations, status)."""
    K = (c0.size - 1) // 2
    a = detuning_diag(K, w, mu, wp, D)
    Fp = pad(F, K)
    c = c0.copy()
    R, P, S, _ = _residual(c, a, Fp, K)
    rn = norm_inf(R)
    scale = max(norm_inf(Fp), 1e-300)
    if not np.isfinite(scale):
        return c, np.nan, 0, NON_FINITE
    n2 = 2 * K + 1
    rhs = np.empty(2 * n2)
    dc = np.empty(n2, dtype=np.complex128)
    trial = np.empty(n2, dtype=np.complex128)
    for it in range(max_iter):
        if rn <= tol * scale:
            return c, rn, it, OK
        if not np.isfinite(rn):
            return c, rn, it, NON_FINITE
        J = _newton_matrix(a, P, S, K)
        for i in range(n2):
            rhs[i] = -R[i].real
            rhs[n2 + i] = -R[i].imag
        sol, regular = solve_dense(J, rhs.copy())
        if not regular:
            return c, rn, it, SINGULAR_JACOBIAN
        for i in range(n2):
            dc[i] = sol[i] + 1j * sol[n2 + i]
        step = 1.0
        accepted = False
        for _ in range(30):  # backtracking: never accept a step that raises the residual
            for i in range(n2):
                trial[i] = c[i] + step * dc[i]
            Rt, Pt, St, _ = _residual(trial, a, Fp, K)
            rt = norm_inf(Rt)
            if rt < rn or rt <= tol * scale:
                c, R, P, S, rn = trial.copy(), Rt, Pt, St, rt
                accepted = True
                break
            step *= 0.5
        if not accepted:
            # stagnation at rounding level is convergence; anything else is a failure
            return c, rn, it, OK if rn <= 1e3 * tol * scale else NEWTON_FAILED
    return c, rn, max_iter, OK if rn <= tol * scale else NEWTON_FAILED


@njit(cache=True, nogil=True)
def out_of_band(c, F, w, mu, wp, D):
    """Estimated coefficients beyond the truncation, ``(F_n - (|u|^2 u)_n) / a_n`` for K < |n| <= 3K
    (and any input component beyond 3K). Returns (estimate on -3K..3K, largest modulus outside |n|<=K)."""
    K = (c.size - 1) // 2
    Kq = max(3 * K, (F.size - 1) // 2)
    P, S, Q = _products(c)
    Fq = pad(F, Kq)
    Qq = pad(Q, Kq)
    a = detuning_diag(Kq, w, mu, wp, D)
    est = np.zeros(2 * Kq + 1, dtype=np.complex128)
    worst = 0.0
    for i in range(2 * Kq + 1):
        n = i - Kq
        if -K <= n <= K:
            est[i] = c[n + K]
        else:
            est[i] = (Fq[i] - Qq[i]) / a[i]
            if abs(est[i]) > worst:
                worst = abs(est[i])
    return est, worst


@njit(cache=True, nogil=True)
def hill_max_real(c, w, mu, wp, D):
    """Largest real part of the Floquet exponents (1/s) of the linearisation about u(t) (Hill method).

    With ``delta = e^{lambda t} sum q_n e^{i n D t}`` and, independently, ``conj(delta) = e^{lambda t}
    sum p_n e^{i n D t}``: ``lambda q = [w(mu+i) - i w_p - i n D] q - w (2P * q + S * p)`` and
    ``lambda p = [w(mu-i) + i w_p - i n D] p - w (2P * p + conj(S)(-.) * q)`` (convolutions).
    """
    K = (c.size - 1) // 2
    n2 = 2 * K + 1
    P, S, Q = _products(c)
    H = np.zeros((2 * n2, 2 * n2), dtype=np.complex128)
    for i in range(n2):
        n = i - K
        H[i, i] = w * (mu + 1j) - 1j * wp - 1j * n * D
        H[n2 + i, n2 + i] = w * (mu - 1j) + 1j * wp - 1j * n * D
        for m in range(n2):
            k = i - m + 2 * K  # index of n - m in the -2K..2K spectra
            H[i, m] -= 2.0 * w * P[k]
            H[n2 + i, n2 + m] -= 2.0 * w * P[k]
            H[i, n2 + m] -= w * S[k]
            H[n2 + i, m] -= w * np.conj(S[4 * K - k])  # spectrum of conj(u^2) at n - m
    ev = np.linalg.eigvals(H)
    best = -np.inf
    for v in ev:
        if v.real > best:
            best = v.real
    return best


@njit(cache=True, nogil=True)
def solve_oscillator(F, w, mu, wp, D, c_start, K_min, K_max, tol, tol_k, max_iter):
    """Solve one oscillator with adaptive K. ``c_start`` (any length, may be empty) seeds Newton.

    Returns (c, K, residual, iterations, status, tail) where tail is the out-of-band estimate
    relative to the largest coefficient.
    """
    K = K_min
    if c_start.size > 0:
        K = max(K, (c_start.size - 1) // 2)
    K = min(K, K_max)
    if c_start.size > 0:
        c = pad(c_start, K)
    else:
        c, good = mean_field_guess(F, K, w, mu, wp, D)
        if not good:
            return c, K, np.inf, 0, NON_FINITE, np.inf
    total_it = 0
    while True:
        c_new, rn, it, st = newton_oscillator(c, F, w, mu, wp, D, tol, max_iter)
        total_it += it
        if st != OK and c_start.size > 0:
            # continuation start failed: retry from the mean-field guess
            guess, good = mean_field_guess(F, K, w, mu, wp, D)
            if not good:
                return c_new, K, rn, total_it, NON_FINITE, np.inf
            c_new, rn, it, st = newton_oscillator(guess, F, w, mu, wp, D, tol, max_iter)
            total_it += it
        if st != OK:
            return c_new, K, rn, total_it, st, np.inf
        est, worst = out_of_band(c_new, F, w, mu, wp, D)
        cmax = max(norm_inf(c_new), 1e-300)
        tail = worst / cmax
        if tail <= tol_k:
            return c_new, K, rn, total_it, OK, tail
        if K >= K_max:
            return c_new, K, rn, total_it, HARMONIC_LIMIT, tail
        K = min(2 * K, K_max)
        c = pad(est, K)


@njit(cache=True, nogil=True)
def solve_line(cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, bound):
    """One line of points down the chain; each point starts from the previous point's solution
    (continuation in level). The coefficient buffer (P, N, 2 cap + 1) grows to the largest K reached.

    Returns (coef, K used, residual, iterations, status, tail, Floquet bound or NaN), each (P, N) but coef.
    """
    N = cf.size
    P = f.size
    cap = K_min
    coef = np.zeros((P, N, 2 * cap + 1), dtype=np.complex128)
    k_used = np.zeros((P, N), dtype=np.int64)
    resid = np.zeros((P, N))
    iters = np.zeros((P, N), dtype=np.int64)
    status = np.zeros((P, N), dtype=np.int64)
    tail = np.zeros((P, N))
    floq = np.full((P, N), np.nan)
    start_k = -np.ones(N, dtype=np.int64)
    empty = np.zeros(0, dtype=np.complex128)
    for p in range(P):
        F = np.zeros(3, dtype=np.complex128)
        F[1] = f[p]
        F[2] = g[p]
        upstream_ok = True
        for j in range(N):
            k0 = start_k[j]
            cs = coef[p - 1, j, cap - k0 : cap + k0 + 1].copy() if k0 >= 0 else empty
            c, K, rn, it, st, tr = solve_oscillator(F, cf[j], mu[j], wp[p], D[p], cs, K_min, K_max, tol, tol_k,
                                                    max_iter)
            if K > cap:  # grow the buffer (centred copy) to the new K
                grown = np.zeros((P, N, 2 * K + 1), dtype=np.complex128)
                for q in range(P):  # loops, not a slice assignment (see _residual)
                    for m in range(N):
                        for i in range(2 * cap + 1):
                            grown[q, m, K - cap + i] = coef[q, m, i]
                coef = grown
                cap = K
            for i in range(c.size):
                coef[p, j, cap - K + i] = c[i]
            k_used[p, j] = K
            resid[p, j] = rn
            iters[p, j] = it
            tail[p, j] = tr
            if bound:
                floq[p, j] = floquet_bound(c, cf[j], mu[j])
            if st == OK:
                start_k[j] = trimmed_k(c, K_min, 1e-3 * tol_k)  # the next point's start
                if not upstream_ok:
                    st = INPUT_NOT_CONVERGED
            else:
                start_k[j] = -1
                upstream_ok = False
            status[p, j] = st
            F = np.empty(c.size, dtype=np.complex128)
            for i in range(c.size):
                F[i] = kappa * c[i]
    return coef, k_used, resid, iters, status, tail, floq


def solve_lines(cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, stability, progress=None):
    """Batched harmonic balance over ``L`` lines of ``P`` points each (arrays ``wp, D, f, g`` of shape (L, P)).

    Lines run in threads (one per core; the kernel releases the GIL); along a line each point starts from the
    previous point's solution (continuation in level). ``stability``: 0 none, 1 the contraction bound, 2
    Hill-matrix exponents. Returns coefficients (L, P, N, 2 K + 1) with K the largest reached, and diagnostics
    (K used, residual, Newton iterations, status, truncation estimate, Floquet value), each (L, P, N).
    ``progress(done, total)`` is called as lines finish.
    """
    L, Pn = f.shape
    args = (cf, mu, kappa)
    rest = (K_min, K_max, tol, tol_k, max_iter, stability >= 1)

    def line(i):
        return solve_line(*args, wp[i], D[i], f[i], g[i], *rest)

    parts = threaded(line, range(L), progress)
    K = max((p[0].shape[-1] - 1) // 2 for p in parts)
    coef = np.zeros((L, Pn, cf.size, 2 * K + 1), dtype=np.complex128)
    for i, part in enumerate(parts):
        k = (part[0].shape[-1] - 1) // 2
        coef[i, :, :, K - k : K + k + 1] = part[0]
    k_used, resid, iters, status, tail, floq = (np.stack([p[m] for p in parts]) for m in range(1, 7))
    if stability == 2:
        _hill_pass(coef, k_used, status, cf, mu, wp, D, floq)
    return coef, k_used, resid, iters, status, tail, floq


@njit(cache=True, nogil=True)
def _hill_pass(coef, k_used, status, cf, mu, wp, D, floq):
    L, Pn, N, n2 = coef.shape
    Kc = (n2 - 1) // 2
    for line in range(L):
        for p in range(Pn):
            for j in range(N):
                if status[line, p, j] != OK:
                    floq[line, p, j] = np.nan
                    continue
                k = k_used[line, p, j]
                floq[line, p, j] = hill_max_real(coef[line, p, j, Kc - k : Kc + k + 1].copy(), cf[j], mu[j],
                                                 wp[line, p], D[line, p])
