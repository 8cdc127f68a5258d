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
from numba import njit, vectorize


@njit(cache=True, inline="always")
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


@vectorize(["float64(float64, float64, float64)"], cache=True)
def cubic_root(p: float, d2: float, a2: float) -> float:
    """Vectorised :func:`cubic_root_scalar` (broadcasts over numpy arrays)."""
    return cubic_root_scalar(p, d2, a2)


def check_nonnegative_damping(p: np.ndarray) -> None:
    if np.any(np.asarray(p) < 0):
        raise ValueError("the cubic has a unique root only for p = -mu >= 0")
