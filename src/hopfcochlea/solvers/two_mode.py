"""Exact solution of the two-mode amplitude equations (paper Eqs. 6-7, 15-16, 18-19; see ``theory``):

    X [ (p + X + 2Y)^2 + d_p^2 ] = f^2,     Y [ (p + Y + 2X)^2 + d_s^2 ] = g^2,     p = -mu >= 0,

for X = A^2, Y = B^2. For fixed Y, X(Y) is the unique root of a cubic (``cubic``); G(Y) = Y[(p + Y + 2X(Y))^2
+ d_s^2] - g^2 is then scanned on [0, g^(2/3)] (Y^3 <= g^2), and every sign change refined by bisection to
the last bit, so multiple solutions are found and counted. A failure (a cubic root that did not converge, or
non-finite input) is reported as zero solutions with NaN amplitudes, never as a value.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .cubic import cubic_root_scalar


@njit(cache=True)
def _g(y, f2, g2, p, dp2, ds2):
    x, ok = cubic_root_scalar(p + 2.0 * y, dp2, f2)
    q = p + y + 2.0 * x
    return y * (q * q + ds2) - g2 if ok else np.nan


@njit(cache=True)
def _bisect(a, b, ga, f2, g2, p, dp2, ds2):
    for _ in range(2000):
        m = 0.5 * (a + b)
        if m <= a or m >= b:
            break
        gm = _g(m, f2, g2, p, dp2, ds2)
        if not np.isfinite(gm):
            return np.nan
        if gm == 0.0:
            return m
        if (gm < 0.0) == (ga < 0.0):
            a, ga = m, gm
        else:
            b = m
    return 0.5 * (a + b)


@njit(cache=True)
def two_mode_scalar(f, g, dp, ds, mu, n_grid=160):
    """(A^2, B^2, number of solutions) for one oscillator; the lowest-B solution is returned.
    A failure returns (nan, nan, 0)."""
    p = -mu
    f2, g2, dp2, ds2 = f * f, g * g, dp * dp, ds * ds
    if g2 == 0.0:
        x, ok = cubic_root_scalar(p, dp2, f2)
        return (x, 0.0, 1) if ok else (np.nan, np.nan, 0)
    if not np.isfinite(g2):
        return np.nan, np.nan, 0
    hi = g2 ** (1.0 / 3.0)
    lo = hi * 1e-14
    prev_y = 0.0
    prev_g = -g2
    found = 0
    y_first = hi
    for i in range(n_grid + 1):
        y = lo * (hi / lo) ** (i / n_grid)
        gy = _g(y, f2, g2, p, dp2, ds2)
        if not np.isfinite(gy):
            return np.nan, np.nan, 0
        if (gy >= 0.0) != (prev_g >= 0.0):
            root = _bisect(prev_y, y, prev_g, f2, g2, p, dp2, ds2)
            if not np.isfinite(root):
                return np.nan, np.nan, 0
            if found == 0:
                y_first = root
            found += 1
        prev_y, prev_g = y, gy
    # G(0) = -g^2 < 0 <= G(g^(2/3)): a sign change always exists, so none found means the scan failed
    x, ok = cubic_root_scalar(p + 2.0 * y_first, dp2, f2)
    if found == 0 or not ok:
        return np.nan, np.nan, 0
    return x, y_first, found


@njit(cache=True)
def two_mode_array(f, g, dp, ds, mu):
    """Vectorised :func:`two_mode_scalar` over 1-D ``f``, ``g`` (same length)."""
    n = f.size
    X = np.empty(n)
    Y = np.empty(n)
    k = np.empty(n, dtype=np.int64)
    for i in range(n):
        X[i], Y[i], k[i] = two_mode_scalar(f[i], g[i], dp, ds, mu)
    return X, Y, k
