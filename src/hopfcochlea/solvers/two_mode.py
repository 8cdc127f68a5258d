"""Exact solution of the two-mode amplitude equations (paper Eqs. 6-7, 15-16, 18-19; see ``theory``):

    X [ (p + X + 2Y)^2 + d_p^2 ] = f^2,     Y [ (p + Y + 2X)^2 + d_s^2 ] = g^2,     p = -mu >= 0,

for X = A^2, Y = B^2. For fixed Y, X(Y) is the unique root of a cubic (``cubic``); G(Y) = Y[(p + Y + 2X(Y))^2
+ d_s^2] - g^2 is then scanned on [0, g^(2/3)] (Y^3 <= g^2; G(0) = -g^2 < 0 <= G(g^(2/3))), every sign change
counted, and the first refined by bisection to the last bit, so multiple solutions are found and counted.
Vectorised over the (f, g) pairs in numpy. A failure (a cubic root that did not converge, or non-finite input)
is reported as zero solutions with NaN amplitudes, never as a value.
"""

from __future__ import annotations

import numpy as np

from .cubic import cubic_root_status

#: Points of the logarithmic scan of G over [1e-14, 1] g^(2/3).
N_GRID = 160


def _g(y, f2, g2, p, dp2, ds2):
    x, ok = cubic_root_status(p + 2.0 * y, dp2, f2)
    q = p + y + 2.0 * x
    return np.where(ok, y * (q * q + ds2) - g2, np.nan)


def two_mode_array(f: np.ndarray, g: np.ndarray, dp: float, ds: float, mu: float):
    """(A^2, B^2, number of solutions) for one oscillator over 1-D ``f``, ``g`` (same length); the lowest-B
    solution is returned. A failure returns (nan, nan, 0) at that element."""
    f = np.asarray(f, float)
    g = np.asarray(g, float)
    p, dp2, ds2 = -float(mu), float(dp) ** 2, float(ds) ** 2
    f2, g2 = f * f, g * g
    X = np.full(f.shape, np.nan)
    Y = np.full(f.shape, np.nan)
    n = np.zeros(f.shape, dtype=np.int64)
    alone = g2 == 0.0
    if alone.any():  # no suppressor: the single-tone cubic
        x, ok = cubic_root_status(p, dp2, f2[alone])
        X[alone], Y[alone], n[alone] = np.where(ok, x, np.nan), np.where(ok, 0.0, np.nan), ok.astype(np.int64)
    scan = ~alone & np.isfinite(g2) & np.isfinite(f2)
    if not scan.any():
        return X, Y, n
    fs, gs = f2[scan][:, None], g2[scan][:, None]
    hi = gs ** (1.0 / 3.0)
    grid = np.concatenate([np.zeros_like(hi), hi * 1e-14 * (1e14) ** (np.arange(N_GRID + 1) / N_GRID)], axis=1)
    G = _g(grid, fs, gs, p, dp2, ds2)
    G[:, 0] = -gs[:, 0]
    bad = ~np.isfinite(G).all(axis=1)
    change = (G[:, 1:] >= 0) != (G[:, :-1] >= 0)
    count = change.sum(axis=1)
    first = np.argmax(change, axis=1)
    rows = np.arange(grid.shape[0])
    lo, up = grid[rows, first], grid[rows, first + 1]
    g_lo = G[rows, first]
    f_1, g_1 = fs[:, 0], gs[:, 0]
    for _ in range(2000):  # bisection to the last bit (about 60 halvings)
        mid = 0.5 * (lo + up)
        live = (mid > lo) & (mid < up)
        if not live.any():
            break
        gm = _g(mid, f_1, g_1, p, dp2, ds2)
        bad |= live & ~np.isfinite(gm)
        left = live & ((gm < 0.0) == (g_lo < 0.0))
        lo, g_lo = np.where(left, mid, lo), np.where(left, gm, g_lo)
        up = np.where(live & ~left, mid, up)
    y = 0.5 * (lo + up)
    x, ok = cubic_root_status(p + 2.0 * y, dp2, f_1)
    fail = bad | ~ok | (count == 0)
    X[scan] = np.where(fail, np.nan, x)
    Y[scan] = np.where(fail, np.nan, y)
    n[scan] = np.where(fail, 0, count)
    return X, Y, n
