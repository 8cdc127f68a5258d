"""The iso-response tuning curve of one place and the iso-level response, exact (docs/numerics.md Sec. 2.4).

The level ``L(f)`` of the tone that gives oscillator j the response ``|u_j| = 1e-4 10^(criterion / 20)`` is the
single-tone cascade run backwards (``solvers.single_tone.single_tone_inverse``): closed form, exact to rounding.
Nothing is read off the frequency grid: the grid only brackets.

* **tips**: every local minimum of ``L`` on the grid is refined by a bracketing minimiser on the exact curve
  (Chandrupatla's, ``scipy.optimize.elementwise.find_minimum``, in log f); the lowest is the threshold and its
  frequency the best frequency;
* **band edges**: where ``L`` crosses ``threshold + 10`` (or 40) dB around the main tip, by a bracketing root
  finder (``scipy.optimize.elementwise.find_root``); Q10 = BF / (upper - lower edge);
* **iso-level best frequency and -10 dB bandwidth**: the same two searches on the forward cascade at each level.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import elementwise

from ..model import Cochlea
from ..solvers.single_tone import single_tone_cascade, single_tone_inverse
from ..units import REFERENCE_AMPLITUDE, amplitude_to_db_spl, db_spl_to_amplitude

#: Default density of the frequency axis (points per octave): the grid brackets, the searches refine.
POINTS_PER_OCTAVE = 120
#: The default axis extends by octaves until the curve lies this far above its lowest point at both ends.
RISE_DB = 50.0
#: Tolerance of every search, in log frequency (relative frequency).
LOG_F_TOL = 1e-12


def level_db(cochlea: Cochlea, oscillator: int, freq_hz: np.ndarray, criterion_db: float) -> np.ndarray:
    """Exact tone level (dB SPL) giving oscillator ``oscillator`` (1-based) the response ``criterion_db`` (dB re
    1e-4) at ``freq_hz``; ``inf`` where no input reaches the place."""
    a = single_tone_inverse(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, cochlea.feeds, oscillator,
                            2 * np.pi * np.asarray(freq_hz, float), REFERENCE_AMPLITUDE * 10 ** (criterion_db / 20))
    with np.errstate(over="ignore"):  # far from CF the level overflows to inf: no level evokes the criterion
        return np.asarray(amplitude_to_db_spl(a))


def response_db(cochlea: Cochlea, oscillator: int, freq_hz: np.ndarray, level: np.ndarray) -> np.ndarray:
    """20 log10(|u_j| / 1e-4) of the exact forward cascade (broadcast ``freq_hz`` x ``level``), computed on the
    path from the input to the place only."""
    keep = cochlea.path(oscillator)
    u = single_tone_cascade(cochlea.cf_rad_s[keep], cochlea.mu[keep], cochlea.coupling,
                            2 * np.pi * np.asarray(freq_hz, float), db_spl_to_amplitude(level),
                            np.arange(-1, keep.size - 1))
    return np.asarray(amplitude_to_db_spl(np.abs(u[..., -1])))


def default_axis(cochlea: Cochlea, oscillator: int, criterion_db: float) -> np.ndarray:
    """From CF / 8 and twice the highest CF feeding the place (above it every section filters the tone above its
    CF) out by octaves until the curve has risen ``RISE_DB`` above its lowest point at each end, or has levelled
    off there (less than 1 dB over the last octave: far below every CF the chain passes a tone with gain near 1),
    within CF / 4096 and 16 x that highest CF; ``POINTS_PER_OCTAVE`` log-spaced points per octave."""
    cf = float(cochlea.cf_hz[oscillator - 1])
    top = float(cochlea.cf_hz[cochlea.path(oscillator)].max())
    lo, hi = cf / 8, 2 * top
    for _ in range(12):
        f = np.geomspace(lo, hi, int(round(POINTS_PER_OCTAVE * np.log2(hi / lo))) + 1)
        c = level_db(cochlea, oscillator, f, criterion_db)
        floor, o = np.min(c) + RISE_DB, POINTS_PER_OCTAVE
        grow_lo = c[0] < floor and abs(c[0] - c[o]) >= 1.0 and lo > cf / 4096
        grow_hi = c[-1] < floor and abs(c[-1] - c[-1 - o]) >= 1.0 and hi < 16 * top
        if not (grow_lo or grow_hi):
            break
        lo, hi = lo / 2 if grow_lo else lo, hi * 2 if grow_hi else hi
    return f


def refine_minimum(fun, x: np.ndarray, i: np.ndarray, args: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """Minima of ``fun(t, *args)`` (elementwise) in the brackets ``x[i - 1] < x[i] < x[i + 1]`` (``i`` interior
    grid indices at which the sampled function is no higher than at both neighbours; ``args`` broadcast with
    ``i``): (locations, values)."""
    i = np.asarray(i, dtype=np.int64)
    if i.size == 0:
        return np.empty(0), np.empty(0)
    res = elementwise.find_minimum(fun, (x[i - 1], x[i], x[i + 1]), args=args,
                                   tolerances={"xatol": LOG_F_TOL, "xrtol": 0.0})
    return np.asarray(res.x, dtype=float), np.asarray(res.f_x, dtype=float)


def minima(x: np.ndarray, y: np.ndarray, fun) -> tuple[np.ndarray, np.ndarray]:
    """Every strict interior local minimum of ``y`` (sampled on the grid ``x``) refined on ``fun``, the function
    the grid sampled: (locations, values), in the grid's order."""
    i = np.flatnonzero((y[1:-1] < y[:-2]) & (y[1:-1] <= y[2:])) + 1
    return refine_minimum(fun, x, i)


def bracket(x: np.ndarray, y: np.ndarray, x0: float, limit: float, side: int) -> tuple[float, float]:
    """The grid interval in which ``y`` (sampled on ``x``) first rises above ``limit`` going from ``x0`` (a point
    within the limit, on or between grid points) towards ``side`` (-1 down, +1 up the axis); (NaN, NaN) if it
    stays within the limit to the end of the grid."""
    idx = np.flatnonzero(x < x0)[::-1] if side < 0 else np.flatnonzero(x > x0)
    out = idx[y[idx] > limit]
    if out.size == 0:
        return np.nan, np.nan
    i = int(out[0])
    inner = x[i + 1] if side < 0 else x[i - 1]  # the grid point before it, or x0 itself
    inner = max(inner, x0) if side > 0 else min(inner, x0)
    return (float(x[i]), float(inner)) if side < 0 else (float(inner), float(x[i]))


def crossings(fun, a: np.ndarray, b: np.ndarray, limit: np.ndarray, args: tuple = ()) -> np.ndarray:
    """Where ``fun(t, *args) = limit`` inside the brackets ``[a, b]`` (elementwise; NaN brackets give NaN)."""
    a, b, limit = (np.asarray(v, dtype=float) for v in (a, b, limit))
    out = np.full(a.shape, np.nan)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.any():
        # an infinite level (overflow far from CF) kept finite, so that the bracket's ends have a sign
        res = elementwise.find_root(lambda t, lim, *rest: np.minimum(fun(t, *rest), 1e6) - lim, (a[ok], b[ok]),
                                    args=(limit[ok], *(np.broadcast_to(v, a.shape)[ok] for v in args)),
                                    tolerances={"xatol": LOG_F_TOL, "xrtol": 0.0})
        out[ok] = res.x
    return out


__all__ = ["POINTS_PER_OCTAVE", "RISE_DB", "bracket", "crossings", "default_axis", "level_db", "minima",
           "refine_minimum", "response_db"]
