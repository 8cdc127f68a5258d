"""Newton directions for harmonic balance (docs/numerics.md Sec. 3.2): the linear solves of a Newton step.

The step ``dc`` solves ``J1 dc + J2 conj(dc) = -R`` with ``J1[n,m] = a_n delta_nm + 2 P_{n-m}`` and
``J2[n,m] = S_{n+m}``, as a real system of size 2(2K+1) in ``dc = x + i y``. These are the numpy path's
directions, for the batches below ``harmonic_balance.COMPILED_WORK`` and for K above ``COMPILED_K`` (the rest
runs in ``hb_kernel``, LU and chord steps compiled). How it is solved depends on K:

* ``K < CHORD_K``: all points at once by LAPACK (stacked ``numpy.linalg.solve``), a fresh matrix every step;
* ``CHORD_K <= K < KRYLOV_K``: each point's LU factors (``getrf``) are kept while the steps they give (chord
  steps) contract the residual fourfold, and refactorised when they stop doing so;
* ``K >= KRYLOV_K``: GMRES on the Jacobian applied by FFT on ``M > 4K`` points (``|u|^2 du`` has degree 3K, so
  the components ``|n| <= K`` do not alias), preconditioned by the exact block of the core modes, those whose
  diagonal ``|a_n + 2 P_0|`` is below ``CORE_FACTOR`` times the coupling bound ``3 max|u|^2``, and by the
  diagonal elsewhere: off the core the detuning ``|a_n| ~ |n| D / w_j`` dominates the coupling, so the
  preconditioned operator is within ``1 / CORE_FACTOR`` of the identity there. A point whose core spans more
  than ``CORE_SHARE`` of the modes, or whose GMRES direction has a recomputed relative linear residual above
  ``KRYLOV_ACCEPT``, takes the LU instead.

Every way gives a direction, not the answer: Newton evaluates the residual by exact convolutions and only the
residual decides convergence, so the direction's accuracy changes the number of steps, never the solution.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.fft import next_fast_len
from scipy.linalg.lapack import dgetrf as getrf
from scipy.linalg.lapack import dgetrs as getrs
from scipy.sparse.linalg import LinearOperator, gmres

from .coefficients import from_grid, on_grid

#: Per point factors from this K on; GMRES from KRYLOV_K on.
CHORD_K, KRYLOV_K = 16, 128
#: Most bytes of LU factors one solve keeps for chord steps (beyond that, points take fresh steps).
FACTOR_BYTES = 256 * 2**20
#: A chord step is kept only if it takes the residual down by this factor.
CHORD_CONTRACTION = 0.25
#: GMRES's core: the modes whose diagonal ``|a_n + 2 P_0|`` is below CORE_FACTOR times the coupling bound
#: ``3 max|u|^2``; if their span exceeds CORE_SHARE of the modes, the point takes the LU instead.
CORE_FACTOR, CORE_SHARE = 3.0, 0.5
#: GMRES: the relative tolerance it aims at, most iterations (one restart cycle), and the relative linear
#: residual, recomputed, at which its direction is taken (scipy's own verdict uses the preconditioned residual).
KRYLOV_RTOL, KRYLOV_ITER, KRYLOV_ACCEPT = 1e-9, 80, 1e-6


def newton_matrices(a: np.ndarray, P: np.ndarray, S: np.ndarray) -> np.ndarray:
    """The real 2(2K+1) Newton matrices of the stacked points (``a`` (B, 2K+1), ``P``, ``S`` (B, 4K+1)):
    ``J1[n, m] = 2 P[n - m + 2K]`` is a reversed sliding window of P, ``J2[n, m] = S[n + m]`` a sliding window
    of S (views, no index arrays)."""
    B, n2 = a.shape
    J1 = 2.0 * sliding_window_view(P, n2, axis=-1)[..., ::-1]
    J1[:, np.arange(n2), np.arange(n2)] += a
    J2 = sliding_window_view(S, n2, axis=-1)
    out = np.empty((B, 2 * n2, 2 * n2))
    A = J1 + J2
    out[:, :n2, :n2], out[:, n2:, :n2] = A.real, A.imag
    A = J1 - J2  # the columns of y: i (J1 - J2) = -Im + i Re
    out[:, :n2, n2:], out[:, n2:, n2:] = -A.imag, A.real
    return out


def stacked(a: np.ndarray, P: np.ndarray, S: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stacked solves; a singular matrix marks its point (``ok`` False) instead of failing the block."""
    Jr = newton_matrices(a, P, S)
    try:
        return np.linalg.solve(Jr, rhs[..., None])[..., 0], np.ones(len(rhs), bool)
    except np.linalg.LinAlgError:
        out, ok = np.zeros_like(rhs), np.ones(len(rhs), bool)
        for b in range(len(rhs)):
            try:
                out[b] = np.linalg.solve(Jr[b], rhs[b])
            except np.linalg.LinAlgError:
                ok[b] = False
        return out, ok


def _factor(a: np.ndarray, P: np.ndarray, S: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray] | None:
    """LU factors of one point's Newton matrix restricted to the modes ``lo <= n <= hi`` (None if exactly
    singular): ``J1`` needs ``P_{n-m}``, ``|n - m| <= hi - lo``, and ``J2`` needs ``S_{n+m}``, ``2 lo..2 hi``."""
    K = (a.shape[-1] - 1) // 2
    L = hi - lo
    lu, piv, info = getrf(newton_matrices(a[None, K + lo : K + hi + 1], P[None, 2 * K - L : 2 * K + L + 1],
                                          S[None, 2 * K + 2 * lo : 2 * K + 2 * hi + 1])[0], overwrite_a=True)
    return None if info != 0 else (lu, piv)


class Directions:
    """Newton directions of the points of one solve at one K (``K >= CHORD_K``), each point's LU factors kept
    across its steps."""

    def __init__(self) -> None:
        self.factors: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.held = 0  # bytes of the kept factors

    def solve(self, idx: np.ndarray, c: np.ndarray, a: np.ndarray, P: np.ndarray, S: np.ndarray,
              rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Directions for the rows ``idx`` (``rhs`` one row each). Returns (solutions, regular, exact: a Newton
        step for this iterate rather than a chord step from older factors)."""
        K = (a.shape[-1] - 1) // 2
        out, regular, exact = np.zeros_like(rhs), np.ones(idx.size, bool), np.zeros(idx.size, bool)
        for r, b in enumerate(idx):
            b = int(b)
            if K >= KRYLOV_K and b not in self.factors:
                x = _krylov(c[b], a[b], P[b], S[b], rhs[r])
                if x is not None:
                    out[r], exact[r] = x, True
                    continue
            f = self.factors.get(b)
            if f is None:
                f = _factor(a[b], P[b], S[b], -K, K)
                if f is None:
                    regular[r] = False
                    continue
                exact[r] = True
                if self.held + f[0].nbytes <= FACTOR_BYTES:  # else used for this step only
                    self.factors[b] = f
                    self.held += f[0].nbytes
            out[r], _ = getrs(*f, rhs[r])
        return out, regular, exact

    def drop(self, rows: np.ndarray) -> None:
        """Forget the factors of ``rows``: their next step factorises afresh."""
        for b in rows:
            f = self.factors.pop(int(b), None)
            self.held -= 0 if f is None else f[0].nbytes

    def holds(self, n: int) -> np.ndarray:
        """Which of the rows 0..n-1 hold factors."""
        out = np.zeros(n, bool)
        out[list(self.factors)] = True
        return out

    def keep(self, rows: np.ndarray) -> None:
        """Forget the factors of every row but ``rows``."""
        live = {int(b) for b in rows}
        self.drop([b for b in self.factors if b not in live])


def fft_jacobian(c: np.ndarray, a: np.ndarray) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """The real Newton matrix of one point (``c``, ``a`` (2K+1,)) as a function ``[x, y] -> J [x, y]``:
    ``a_n dc_n + (2 |u|^2 du + u^2 conj(du))_n`` by FFT on ``M >= 4K + 1`` points, where the products (degree
    3K) do not alias onto ``|n| <= K``. O(K log K) instead of the matrix's O(K^2). Also returns
    ``3 max_t |u|^2`` on that grid, the bound on the norm of the coupling part."""
    n2 = a.size
    K = (n2 - 1) // 2
    M = next_fast_len(4 * K + 1)
    u = on_grid(c, M)
    w1, w2 = 2.0 * np.abs(u) ** 2, u * u

    def apply(v: np.ndarray) -> np.ndarray:
        dc = v[:n2] + 1j * v[n2:]
        g = on_grid(dc, M)
        y = a * dc + from_grid(w1 * g + w2 * np.conj(g), K)
        return np.concatenate([y.real, y.imag])

    return apply, 1.5 * float(np.max(w1))


def preconditioner(a: np.ndarray, P: np.ndarray, S: np.ndarray,
                   coupling: float) -> Callable[[np.ndarray], np.ndarray] | None:
    """GMRES's preconditioner for one point: the exact Newton matrix of the core modes (``|a_n + 2 P_0| <
    CORE_FACTOR * coupling``, ``coupling`` = 3 max|u|^2) and the diagonal ``a_n + 2 P_0`` elsewhere, as a
    function ``v -> M^-1 v`` on real vectors [x, y]. None if the core spans more than ``CORE_SHARE`` of the modes
    (the LU then pays) or its block is exactly singular."""
    n2 = a.size
    K = (n2 - 1) // 2
    diag = a + 2.0 * P[2 * K].real
    core = np.flatnonzero(np.abs(diag) < CORE_FACTOR * coupling) - K
    if core.size and core[-1] - core[0] + 1 > CORE_SHARE * n2:
        return None
    f = None if core.size == 0 else _factor(a, P, S, int(core[0]), int(core[-1]))
    if core.size and f is None:
        return None
    inner = np.r_[K + core[0] : K + core[-1] + 1, n2 + K + core[0] : n2 + K + core[-1] + 1] if core.size else None

    def apply(v: np.ndarray) -> np.ndarray:
        y = (v[:n2] + 1j * v[n2:]) / diag
        out = np.concatenate([y.real, y.imag])
        if f is not None:
            out[inner], _ = getrs(*f, v[inner])
        return out

    return apply


def _krylov(c: np.ndarray, a: np.ndarray, P: np.ndarray, S: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """GMRES for one point (None where the preconditioner declines or the direction is not accurate enough)."""
    jac, coupling = fft_jacobian(c, a)
    pre = preconditioner(a, P, S, coupling)
    if pre is None:
        return None
    shape = (rhs.size, rhs.size)
    x, _ = gmres(LinearOperator(shape, jac), rhs, rtol=KRYLOV_RTOL, atol=0.0, restart=KRYLOV_ITER, maxiter=1,
                 M=LinearOperator(shape, pre))
    good = np.all(np.isfinite(x)) and np.linalg.norm(jac(x) - rhs) <= KRYLOV_ACCEPT * np.linalg.norm(rhs)
    return x if good else None
