"""The depressed cubic of a single driven oscillator (DESIGN Sec. 2).

A Stuart-Landau oscillator driven at one frequency has a constant rotating-frame amplitude
``u`` with ``x = |u|^2`` solving

    x [ (p + x)^2 + d^2 ] = a^2,      p >= 0, d real,                              (*)

where ``p = -mu`` (plus any extra damping) and ``d`` the detuning. For p >= 0 the left side is
increasing and convex on x >= 0, so the root is unique, and Newton started from an upper bound
converges monotonically from above.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cubic_root_scalar(p: float, d2: float, a2: float) -> float:
    """Unique root x >= 0 of ``x ((p + x)^2 + d2) = a2`` for p >= 0, d2 >= 0, a2 >= 0."""
    if a2 <= 0.0:
        return 0.0
    lin = p * p + d2
    x = a2 ** (1.0 / 3.0)  # x^3 <= a2
    if lin > 0.0 and a2 / lin < x:  # x (p^2 + d^2) <= a2
        x = a2 / lin
    for _ in range(200):
        q = p + x
        g = x * (q * q + d2) - a2
        dg = q * q + d2 + 2.0 * x * q
        step = g / dg
        x_new = x - step
        if x_new <= 0.0:  # cannot happen in exact arithmetic (convexity); guard rounding
            x_new = 0.5 * x
        if abs(x_new - x) <= 1e-16 * x:
            return x_new
        x = x_new
    return x


@njit(cache=True)
def _cubic_root_flat(p, d2, a2):
    out = np.empty(p.size)
    for i in range(p.size):
        out[i] = cubic_root_scalar(p[i], d2[i], a2[i])
    return out


def cubic_root(p, d2, a2) -> np.ndarray | float:
    """:func:`cubic_root_scalar` broadcast over numpy arrays (compiled lazily, not at import)."""
    pb, db, ab = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, d2, a2)))
    out = _cubic_root_flat(*(np.array(v, dtype=float).ravel() for v in (pb, db, ab))).reshape(pb.shape)
    return float(out) if out.ndim == 0 else out
