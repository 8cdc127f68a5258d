"""The sound path's noise (docs/numerics.md Sec. 4.9): how large each step's draw is, and the draws themselves.

The draws are counter-based: the pair of standard normals of (seed, input sample, step within it, oscillator) is
a function of those four integers (SplitMix64 of the counters, then Box-Muller), so the noise of every step is
fixed by where it is, not by how the sound was chunked or which kernel ran it. Box-Muller's logarithm and sine and
cosine are written as polynomials in arithmetic that vectorises (no libm call, no branch): the draws of a layer's
lanes then run in vector instructions (``wavefront._draw``), within 7.2e-16 of the libm values (tested).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: 2^-53: a 53-bit integer times it is a uniform double in [0, 1).
_UNIT = 1.0 / 9007199254740992.0


@njit(cache=True, nogil=True, inline="always")
def mix(x):
    """SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijection of uint64 whose outputs pass as independent
    uniform bits for consecutive or structured inputs."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def sample_key(seed, sample):
    """The key of (``seed``, input ``sample``): one ``mix`` per counter, the seed first (seed ^ sample would give
    seed 1 at sample 0 the draws of seed 0 at sample 1)."""
    return mix(mix(np.uint64(seed)) ^ np.uint64(sample))


@njit(cache=True, nogil=True)
def step_key(seed, sample, step):
    """The key of every draw of (``seed``, input ``sample``, ``step``): ``mix(sample_key ^ step)``."""
    return mix(sample_key(seed, sample) ^ np.uint64(step))


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def log_unit(u):
    """``ln u`` for ``2^-1022 <= u <= 1`` without libm or branches: ``u = 2^e m`` from the bits of the double
    (``m`` in [1, 2), then in [1/sqrt 2, sqrt 2) by a select), and ``ln m = 2 atanh(s)``, ``s = (m - 1) / (m +
    1)``, by its odd series to s^21 (|s| <= 0.1716: the next term is below 1e-17). Reading the exponent from the
    bits, instead of seven selects of powers of two, made a draw 1.3x faster with the cosine and sine below
    (docs/numerics.md Sec. 4.9)."""
    bits = np.float64(u).view(np.int64)
    e = (bits >> np.int64(52)) - np.int64(1023)
    m = np.int64((bits & np.int64(0x000FFFFFFFFFFFFF)) | np.int64(0x3FF0000000000000)).view(np.float64)
    big = m > 1.4142135623730951
    m, e = (0.5 * m, e + np.int64(1)) if big else (m, e)
    s = (m - 1.0) / (m + 1.0)
    s2 = s * s
    p = (1.0 + s2 * (0.3333333333333333 + s2 * (0.2 + s2 * (0.14285714285714285 + s2 * (0.1111111111111111 +
        s2 * (0.09090909090909091 + s2 * (0.07692307692307693 + s2 * (0.06666666666666667 +
        s2 * (0.058823529411764705 + s2 * (0.05263157894736842 + s2 * (0.047619047619047616)))))))))))
    return 2.0 * s * p + np.float64(e) * 0.6931471805599453


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def cos_sin_turn(x):
    """``(cos 2 pi x, sin 2 pi x)`` for ``0 <= x < 1`` without libm or branches: ``x = q / 4 + r`` with ``q`` the
    nearest quarter turn (``r`` in [-1/8, 1/8], exact), the Taylor polynomials of cos and sin at ``phi = 2 pi r``
    in [-pi/4, pi/4] to degree 16 and 15 (truncation below 3e-17), and the quarter turns by selects, instead of
    polynomials of degree 30 and 29 on [-pi, pi)."""
    q = np.floor(4.0 * x + 0.5)
    phi = (x - 0.25 * q) * 6.283185307179586
    p2 = phi * phi
    sn = phi * (1.0 + p2 * (-0.16666666666666666 + p2 * (0.008333333333333333 + p2 * (-0.0001984126984126984 +
        p2 * (2.7557319223985893e-06 + p2 * (-2.505210838544172e-08 + p2 * (1.6059043836821613e-10 +
        p2 * (-7.647163731819816e-13))))))))
    cs = 1.0 + p2 * (-0.5 + p2 * (0.041666666666666664 + p2 * (-0.001388888888888889 +
        p2 * (2.48015873015873e-05 + p2 * (-2.755731922398589e-07 + p2 * (2.08767569878681e-09 +
        p2 * (-1.1470745597729725e-11 + p2 * 4.779477332387385e-14)))))))
    k = np.int64(q) & np.int64(3)  # cos(phi + k pi / 2), sin(phi + k pi / 2)
    c, s = (sn, cs) if (k & np.int64(1)) != 0 else (cs, sn)
    c = -c if (k == 1) | (k == 2) else c
    s = -s if k >= 2 else s
    return c, s


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def normal_pair(key, oscillator):
    """The two standard normals of ``oscillator`` under a ``step_key``: Box-Muller of two uniforms from
    ``mix(key ^ oscillator)`` and its ``mix`` (53 bits each; the first in (0, 1), so its logarithm is finite)."""
    k1 = mix(key ^ np.uint64(oscillator))
    k2 = mix(k1)
    u1 = (np.float64(np.int64(k1 >> np.uint64(11))) + 0.5) * _UNIT
    u2 = np.float64(np.int64(k2 >> np.uint64(11))) * _UNIT
    r = np.sqrt(-2.0 * log_unit(u1))
    c, s = cos_sin_turn(u2)
    return r * c, r * s


@njit(cache=True, nogil=True)
def gaussian_pair(seed, sample, step, oscillator):
    """Two independent standard normals for (``seed``, input ``sample``, ``step`` within it, ``oscillator``)."""
    return normal_pair(step_key(seed, sample, step), oscillator)


def noise_scales(cf: np.ndarray, mu: np.ndarray, D: np.ndarray, h: np.ndarray) -> np.ndarray:
    """The standard deviation of each real part of the noise a step of size ``h`` (rows) adds to oscillator j:
    the exact integral ``w_j int_0^h e^{w_j (mu_j + i)(h - s)} d eta_j(s)`` of the linear part, variance
    ``D_j w_j^2 (e^{2 w_j mu_j h} - 1) / (2 w_j mu_j)`` per part (``D_j w_j^2 h`` at mu_j = 0; docs/numerics.md
    Sec. 4.9)."""
    x = 2.0 * np.outer(h, cf * mu)
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(x != 0, np.expm1(x) / np.where(x != 0, x, 1.0), 1.0)
    return cf * np.sqrt(D * np.outer(h, np.ones_like(cf)) * phi)


__all__ = ["cos_sin_turn", "gaussian_pair", "log_unit", "mix", "noise_scales", "normal_pair", "sample_key",
           "step_key"]
