"""Harmonic balance for two-tone steady states of the chain (DESIGN Sec. 3).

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
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .cubic import cubic_root_scalar

# Status codes per oscillator
OK = 0
NEWTON_FAILED = 1
K_LIMIT = 2


@njit(cache=True)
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


@njit(cache=True)
def _diag(K, w, mu, wp, D):
    a = np.empty(2 * K + 1, dtype=np.complex128)
    for i in range(2 * K + 1):
        a[i] = 1j * ((wp + (i - K) * D) / w - 1.0) - mu
    return a


@njit(cache=True)
def _pad(x, K):
    """Coefficient vector x (any length 2k+1) re-centred to length 2K+1 (truncating or zero-padding)."""
    k = (x.size - 1) // 2
    out = np.zeros(2 * K + 1, dtype=np.complex128)
    for i in range(x.size):
        n = i - k
        if -K <= n <= K:
            out[n + K] = x[i]
    return out


@njit(cache=True)
def _residual(c, a, F, K):
    P, S, Q = _products(c)
    R = a * c + Q[2 * K : 4 * K + 1] - F
    return R, P, S, Q


@njit(cache=True)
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


@njit(cache=True)
def solve_dense(J, rhs):
    """x with J x = rhs: Gaussian elimination with partial pivoting (J, rhs overwritten). The systems are
    small (2(2K+1) <= ~500) and well conditioned; a hand loop compiles far faster than LAPACK bindings."""
    n = rhs.size
    for k in range(n):
        p = k
        best = abs(J[k, k])
        for i in range(k + 1, n):
            if abs(J[i, k]) > best:
                best = abs(J[i, k])
                p = i
        if best == 0.0:
            raise ZeroDivisionError("singular harmonic-balance Jacobian")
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
    x = np.empty(n)
    for k in range(n - 1, -1, -1):
        acc = rhs[k]
        for m in range(k + 1, n):
            acc -= J[k, m] * x[m]
        x[k] = acc / J[k, k]
    return x


@njit(cache=True)
def _norm_inf(x):
    m = 0.0
    for v in x:
        av = abs(v)
        if av > m:
            m = av
    return m


@njit(cache=True)
def mean_field_guess(F, K, w, mu, wp, D, sweeps=12):
    """Start for Newton: each component driven alone, damped by the others (Gauss-Seidel on
    ``c_n [(-mu + 2 X_{!n} + |c_n|^2) + i d_n] = F_n``; the two-mode ansatz of paper Eqs. 7-8)."""
    Fp = _pad(F, K)
    a = _diag(K, w, mu, wp, D)
    c = np.zeros(2 * K + 1, dtype=np.complex128)
    total = 0.0
    for _ in range(sweeps):
        for i in range(2 * K + 1):
            if Fp[i] == 0:
                continue
            others = total - abs(c[i]) ** 2
            if others < 0.0:
                others = 0.0
            p = a[i].real + 2.0 * others
            d = a[i].imag
            y = cubic_root_scalar(p, d * d, abs(Fp[i]) ** 2)
            new = Fp[i] / ((p + y) + 1j * d)
            total += abs(new) ** 2 - abs(c[i]) ** 2
            c[i] = new
    return c


@njit(cache=True)
def newton_oscillator(c0, F, w, mu, wp, D, tol, max_iter):
    """Newton on (HB) at fixed K = (len(c0) - 1) / 2. Returns (c, residual_inf, iterations, ok)."""
    K = (c0.size - 1) // 2
    a = _diag(K, w, mu, wp, D)
    Fp = _pad(F, K)
    c = c0.copy()
    R, P, S, _ = _residual(c, a, Fp, K)
    rn = _norm_inf(R)
    scale = max(_norm_inf(Fp), 1e-300)
    n2 = 2 * K + 1
    rhs = np.empty(2 * n2)
    for it in range(max_iter):
        if rn <= tol * scale:
            return c, rn, it, True
        J = _newton_matrix(a, P, S, K)
        for i in range(n2):
            rhs[i] = -R[i].real
            rhs[n2 + i] = -R[i].imag
        sol = solve_dense(J, rhs.copy())
        dc = sol[:n2] + 1j * sol[n2:]
        step = 1.0
        accepted = False
        for _ in range(30):  # backtracking: never accept a step that raises the residual
            trial = c + step * dc
            Rt, Pt, St, _ = _residual(trial, a, Fp, K)
            rt = _norm_inf(Rt)
            if rt < rn or rt <= tol * scale:
                c, R, P, S, rn = trial, Rt, Pt, St, rt
                accepted = True
                break
            step *= 0.5
        if not accepted:
            # stagnation at rounding level is convergence; anything else is a failure
            return c, rn, it, rn <= 1e3 * tol * scale
    return c, rn, max_iter, rn <= tol * scale


@njit(cache=True)
def out_of_band(c, F, w, mu, wp, D):
    """Estimated coefficients beyond the truncation, ``(F_n - (|u|^2 u)_n) / a_n`` for K < |n| <= 3K
    (and any input component beyond 3K). Returns (estimate on -3K..3K, largest modulus outside |n|<=K)."""
    K = (c.size - 1) // 2
    Kq = max(3 * K, (F.size - 1) // 2)
    P, S, Q = _products(c)
    Fq = _pad(F, Kq)
    Qq = _pad(Q, Kq)
    a = _diag(Kq, w, mu, wp, D)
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


@njit(cache=True)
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


@njit(cache=True)
def floquet_bound(c, w, mu):
    """Upper bound ``-w (|mu| + min_t |u(t)|^2)`` (mu <= 0) on the Floquet exponents' real parts;
    ``min_t |u|^2`` on a grid 8x finer than the harmonics (the minimum of a trigonometric polynomial)."""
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


@njit(cache=True)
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
        c = _pad(c_start, K)
    else:
        c = mean_field_guess(F, K, w, mu, wp, D)
    total_it = 0
    while True:
        c_new, rn, it, ok = newton_oscillator(c, F, w, mu, wp, D, tol, max_iter)
        total_it += it
        if not ok and c_start.size > 0:
            # continuation start failed: retry from the mean-field guess
            c_new, rn, it, ok = newton_oscillator(mean_field_guess(F, K, w, mu, wp, D), F, w, mu, wp, D,
                                                  tol, max_iter)
            total_it += it
        if not ok:
            return c_new, K, rn, total_it, NEWTON_FAILED, np.inf
        est, worst = out_of_band(c_new, F, w, mu, wp, D)
        cmax = max(_norm_inf(c_new), 1e-300)
        tail = worst / cmax
        if tail <= tol_k:
            return c_new, K, rn, total_it, OK, tail
        if K >= K_max:
            return c_new, K, rn, total_it, K_LIMIT, tail
        K = min(2 * K, K_max)
        c = _pad(est, K)


@njit(cache=True)
def trimmed_k(c, K_min, floor):
    """Smallest K' >= K_min keeping every |c_n| > floor max|c|."""
    K = (c.size - 1) // 2
    cut = floor * _norm_inf(c)
    k = K
    while k > K_min and abs(c[K - k]) <= cut and abs(c[K + k]) <= cut:
        k -= 1
    return k


@njit(cache=True)
def _solve_line(cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, stability, coef, k_used, resid,
                iters, status, tail, floq):
    """One line of points down the chain; each point starts from the previous point's solution
    (continuation in level). One compiled function: every extra layer of calls costs compile time."""
    N = cf.size
    n2 = 2 * K_max + 1
    start_k = -np.ones(N, dtype=np.int64)
    starts = np.zeros((N, n2), dtype=np.complex128)
    empty = np.zeros(0, dtype=np.complex128)
    for p in range(f.size):
        F = np.zeros(3, dtype=np.complex128)
        F[1] = f[p]
        F[2] = g[p]
        for j in range(N):
            k0 = start_k[j]
            cs = starts[j, K_max - k0 : K_max + k0 + 1].copy() if k0 >= 0 else empty
            c, K, rn, it, st, tr = solve_oscillator(F, cf[j], mu[j], wp[p], D[p], cs, K_min, K_max, tol, tol_k,
                                                    max_iter)
            coef[p, j, :] = _pad(c, K_max)
            k_used[p, j] = K
            resid[p, j] = rn
            iters[p, j] = it
            status[p, j] = st
            tail[p, j] = tr
            floq[p, j] = floquet_bound(c, cf[j], mu[j]) if stability == 1 else np.nan
            if st == OK:
                starts[j, :] = coef[p, j, :]
                start_k[j] = trimmed_k(c, K_min, 1e-3 * tol_k)  # the next point's start
            else:
                start_k[j] = -1
            F = kappa * c


def _allocate(L, Pn, N, K_max):
    n2 = 2 * K_max + 1
    return (np.zeros((L, Pn, N, n2), dtype=np.complex128), np.zeros((L, Pn, N), dtype=np.int64),
            np.zeros((L, Pn, N)), np.zeros((L, Pn, N), dtype=np.int64), np.zeros((L, Pn, N), dtype=np.int64),
            np.zeros((L, Pn, N)), np.zeros((L, Pn, N)))


@njit(cache=True, parallel=True)
def _lines_parallel(cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, stability, coef, k_used, resid,
                    iters, status, tail, floq):
    for line in prange(f.shape[0]):
        _solve_line(cf, mu, kappa, wp[line], D[line], f[line], g[line], K_min, K_max, tol, tol_k, max_iter,
                    stability, coef[line], k_used[line], resid[line], iters[line], status[line], tail[line],
                    floq[line])


#: Below this many lines the serial kernel is used (it compiles faster; parallelism pays only for big grids).
PARALLEL_MIN_LINES = 8


def solve_lines(cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, stability):
    """Batched harmonic balance over ``L`` lines of ``P`` points each (arrays ``wp, D, f, g`` of shape (L, P)).

    Lines run in parallel (numba ``prange``) when there are at least ``PARALLEL_MIN_LINES``; along a line each
    point starts from the previous point's solution (continuation in level). ``stability``: 0 none, 1 the
    contraction bound, 2 Hill-matrix exponents. Returns coefficients (L, P, N, 2 K_max + 1) and diagnostics
    (K used, residual, Newton iterations, status, truncation estimate, Floquet value), each (L, P, N).
    """
    L, Pn = f.shape
    out = _allocate(L, Pn, cf.size, K_max)
    args = (cf, mu, kappa, wp, D, f, g, K_min, K_max, tol, tol_k, max_iter, min(stability, 1), *out)
    if L >= PARALLEL_MIN_LINES:
        _lines_parallel(*args)
    else:
        for line in range(L):
            _solve_line(cf, mu, kappa, wp[line], D[line], f[line], g[line], K_min, K_max, tol, tol_k, max_iter,
                        min(stability, 1), *(a[line] for a in out))
    coef, k_used, resid, iters, status, tail, floq = out
    if stability == 2:
        _hill_pass(coef, k_used, status, cf, mu, wp, D, floq)
    return out


@njit(cache=True)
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
