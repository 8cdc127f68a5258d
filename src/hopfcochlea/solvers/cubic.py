"""The depressed cubic of a single driven oscillator (docs/numerics.md Sec. 2).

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

from ..errors import NotConvergedError

#: Newton iterations allowed; from the upper bound the iteration converges quadratically in < 60.
MAX_ITER = 200


@njit(cache=True, nogil=True)
def cubic_root_scalar(p: float, d2: float, a2: float) -> tuple[float, bool]:
    """Unique root x >= 0 of ``x ((p + x)^2 + d2) = a2`` for p >= 0, d2 >= 0, a2 >= 0, and whether Newton
    converged (to a few ulps). Non-finite or negative arguments return (nan, False)."""
    if not (p >= 0.0 and d2 >= 0.0 and a2 >= 0.0) or not (np.isfinite(p) and np.isfinite(d2) and np.isfinite(a2)):
        return np.nan, False
    if a2 == 0.0:
        return 0.0, True
    lin = p * p + d2
    x = a2 ** (1.0 / 3.0)  # x^3 <= a2
    if lin > 0.0 and a2 / lin < x:  # x (p^2 + d^2) <= a2
        x = a2 / lin
    for _ in range(MAX_ITER):
        q = p + x
        g = x * (q * q + d2) - a2
        dg = q * q + d2 + 2.0 * x * q
        x_new = x - g / dg
        if x_new <= 0.0:  # cannot happen in exact arithmetic (convexity); guard rounding
            x_new = 0.5 * x
        # from above the iterates decrease monotonically: a step of a few ulps, or none, is rounding level
        if x_new >= x or x - x_new <= 4.5e-16 * x:
            return x_new, True
        x = x_new
    return x, False


def cubic_root(p, d2, a2) -> np.ndarray | float:
    """The root of (*) over numpy arrays (broadcast): the same monotone Newton iteration, vectorised in numpy
    (no compilation). Raises :class:`NotConvergedError` if any element fails (non-finite input included)."""
    pb, db, ab = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, d2, a2)))
    p_, d_, a_ = (np.array(v, dtype=float).ravel() for v in (pb, db, ab))
    bad = ~(np.isfinite(p_) & np.isfinite(d_) & np.isfinite(a_) & (p_ >= 0) & (d_ >= 0) & (a_ >= 0))
    lin = p_ * p_ + d_
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.cbrt(a_)
        x = np.where((lin > 0) & (a_ / lin < x), a_ / lin, x)
    x[bad] = np.nan
    active = ~bad & (a_ > 0)
    x[~bad & (a_ == 0)] = 0.0
    for _ in range(MAX_ITER):
        if not active.any():
            break
        xa, pa, da, aa = x[active], p_[active], d_[active], a_[active]
        q = pa + xa
        new = xa - (xa * (q * q + da) - aa) / (q * q + da + 2.0 * xa * q)
        new = np.where(new <= 0.0, 0.5 * xa, new)
        done = (new >= xa) | (xa - new <= 4.5e-16 * xa)
        x[active] = new
        idx = np.flatnonzero(active)
        active[idx[done]] = False
    if bad.any() or active.any():
        raise NotConvergedError(f"cubic root: {int(bad.sum())} non-finite or negative argument(s), "
                                f"{int(active.sum())} not converged in {MAX_ITER} Newton steps")
    out = x.reshape(pb.shape)
    return float(out) if out.ndim == 0 else out
