"""The depressed cubic of a single driven oscillator (docs/numerics.md Sec. 2.4).

A Stuart-Landau oscillator driven at one frequency has a constant rotating-frame amplitude
``u`` with ``x = |u|^2`` solving

    x [ (p + x)^2 + d^2 ] = a^2,      p >= 0, d real,                              (*)

where ``p = -mu`` (plus any extra damping) and ``d`` the detuning. For p >= 0 the left side is
increasing and convex on x >= 0, so the root is unique and Newton converges from any start: monotonically from
above, after one overshooting step from below. The start is Cardano's formula (the largest real root of the
cubic), clipped to the bounds ``x <= a^(2/3)`` and ``x <= a^2 / (p^2 + d^2)``; Newton then polishes it to a few
ulps in two or three steps. Everything is vectorised numpy: nothing to compile.
"""

from __future__ import annotations

import numpy as np

from ..errors import NotConvergedError

#: Newton iterations allowed after the Cardano start (2-4 are used).
MAX_ITER = 100


def _cardano(p: np.ndarray, d2: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """Largest real root of x^3 + 2p x^2 + (p^2 + d2) x - a2 (x = t - 2p/3, depressed t^3 + P t + Q)."""
    P = d2 - p * p / 3.0
    Q = 16.0 * p**3 / 27.0 - 2.0 * p * (p * p + d2) / 3.0 - a2
    disc = (Q / 2.0) ** 2 + (P / 3.0) ** 3
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        one = np.cbrt(-Q / 2.0 + sq) + np.cbrt(-Q / 2.0 - sq)
        r = np.sqrt(np.maximum(-P / 3.0, 0.0))
        arg = np.clip(np.where(r > 0, -Q / (2.0 * r**3), 0.0), -1.0, 1.0)
        three = 2.0 * r * np.cos(np.arccos(arg) / 3.0)
    return np.where(disc > 0, one, three) - 2.0 * p / 3.0


def cubic_root_status(p, d2, a2) -> tuple[np.ndarray, np.ndarray]:
    """``(x, ok)``: the root of (*) over numpy arrays (broadcast), and where Newton converged to a few ulps.
    Non-finite or negative arguments give ``(nan, False)`` there; nothing raises."""
    pb, db, ab = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, d2, a2)))
    p_, d_, a_ = (np.array(v, dtype=float).ravel() for v in (pb, db, ab))
    good = np.isfinite(p_) & np.isfinite(d_) & np.isfinite(a_) & (p_ >= 0) & (d_ >= 0) & (a_ >= 0)
    p_, d_, a_ = np.where(good, p_, 0.0), np.where(good, d_, 0.0), np.where(good, a_, 0.0)
    lin = p_ * p_ + d_
    with np.errstate(divide="ignore", invalid="ignore"):
        upper = np.minimum(np.cbrt(a_), np.where(lin > 0, a_ / lin, np.inf))
    x = np.clip(np.nan_to_num(_cardano(p_, d_, a_), nan=0.0), 0.0, upper)
    active = good & (a_ > 0)
    x[~active] = 0.0
    ok = good.copy()
    for _ in range(MAX_ITER):
        if not active.any():
            break
        idx = np.flatnonzero(active)
        xa, pa, da, aa = x[idx], p_[idx], d_[idx], a_[idx]
        q = pa + xa
        new = xa - (xa * (q * q + da) - aa) / (q * q + da + 2.0 * xa * q)
        new = np.where(new <= 0.0, 0.5 * xa, new)  # cannot happen from above (convexity); guard rounding
        # a step of a few ulps is rounding level (iterates can alternate between neighbouring floats)
        done = np.abs(new - xa) <= 1e-15 * np.maximum(xa, new)
        x[idx] = new
        active[idx[done]] = False
    ok &= ~active
    x[~good] = np.nan
    return x.reshape(pb.shape), ok.reshape(pb.shape)


def cubic_root(p, d2, a2) -> np.ndarray | float:
    """The root of (*) (see :func:`cubic_root_status`); raises :class:`NotConvergedError` naming how many
    elements failed (non-finite input included) instead of returning an unconverged value."""
    x, ok = cubic_root_status(p, d2, a2)
    if not ok.all():
        raise NotConvergedError(f"cubic root: {int((~ok).sum())} of {ok.size} element(s) non-finite, negative or "
                                f"not converged in {MAX_ITER} Newton steps")
    return float(x) if x.ndim == 0 else x
