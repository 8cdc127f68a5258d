"""The layout of layered chains and the per-lane pieces of their kernel (``solvers.wavefront``; docs/numerics.md
Sec. 4.7).

A cochlea of K interleaved chains of the paper's kind (``feeds[j] = j - K``, the first K driven by the input;
the paper's chain is K = 1) is a stack of layers of K oscillators, each layer driven at every Lawson RK4 stage
by the stage states of the layer before it. Every per-oscillator quantity sits in a row of a flat array whose
row stride ``LANES`` is a compile-time constant and whose indices are unsigned: the compiler can then prove the
rows disjoint and vectorises the loops over lanes (float64 ones, or float32: ``wavefront.LANE_TYPES``). Idle
lanes (a partial last layer) hold idle oscillators (w = 0, E = 1: they stay at 0). The scheme is
``time_domain.lawson_rk4``'s, term for term (with the shift ``chain.SHIFT``); each sample may give the apical
layers half the steps of the basal ones (``_plan``). ``solvers.chain.integrate_sampled`` handles any other
``feeds`` (a test checks the two agree to 1e-12 at one rate in float64 lanes, to 1e-6 of the largest in float32).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import (
    SHIFT,
    cube_root_above,
    exp_decay,
    oscillator_rate,
    rate_from_root,
    step_level,
)

#: Lanes a row holds (a layered cochlea of more lanes goes to the generic kernel). A constant, so that the
#: compiler knows the distance between rows; 8 more than a power of two, so that rows do not share cache sets.
LANES = 16392
#: Doubles in a vector register (AVX2, which LLVM prefers also where AVX-512 exists): the plan's cost model counts
#: a layer's lanes padded to a multiple of it (``layer_lanes``).
WIDTH = 4
#: Lanes a layer must have for ``Stream`` to let apical layers take half the steps (``_plan``): narrower layers ran
#: faster at one rate in the wavefront, whose passes the two rates make more (best of 3, 0.5 s of 70 dB noise at
#: 44.1 kHz, one rate against the plan: 10, 16 and 30 lanes 1.07x, 1.09x and 1.23x faster; one 100-section chain
#: 1.23x; 100 lanes, 1000 channels in 100 chains, 0.89x).
MULTIRATE_LANES = 64
#: Rows of the state array: Re u, Im u, w, Re E, Im E, Re E^2, Im E^2 (float32 lanes: of ``d = E^2 - 1``), mu,
#: detune, rate, shift,
#: and the compensation of Re u, Im u (``wavefront._wave_step``).
ROWS = 13
_R = tuple(np.uint64(k * LANES) for k in range(ROWS))
R1, R2, R3, R4, R5, R6, R7, R8, R9, R10, R11, R12 = _R[1:]


def layer_width(feeds: np.ndarray) -> int:
    """K if ``feeds`` are K interleaved chains (``feeds[j] = -1`` for j < K, ``j - K`` after), else 0."""
    feeds = np.asarray(feeds)
    k = int(np.argmax(feeds >= 0)) if (feeds >= 0).any() else feeds.size
    ok = np.all(feeds[:k] < 0) and np.all(feeds[k:] == np.arange(k, feeds.size) - k)
    return k if ok and k > 0 else 0


@njit(cache=True)
def layer_lanes(k: int) -> int:
    """Lanes of a layer of ``k`` oscillators: ``k`` padded to a multiple of ``WIDTH``."""
    return -(-k // WIDTH) * WIDTH


@njit(cache=True, nogil=True, fastmath={"contract"}, error_model="numpy")
def _factors(S, er, ei, lo, hi, hh, single):
    """Rows 3-6 of ``S`` at the lanes ``lo .. hi``: ``E = (er + i ei) e^{-w shift hh}`` (``hh = h / 2``), and
    ``E^2`` or, for float32 lanes (``single``), ``d = E^2 - 1``, computed in double precision before they are
    stored in ``S``'s: ``d`` keeps its own relative precision where E^2 is close to 1 (a slow section's step),
    which a rounded E^2 would not (``wavefront._wave_step``)."""
    for i in range(hi - lo):
        j = np.uint64(lo) + np.uint64(i)
        d = exp_decay(hh * np.float64(S[j + R2]) * np.float64(S[j + R10]))
        a, b = er[j] * d, ei[j] * d
        S[j + R3], S[j + R4] = a, b
        S[j + R5] = (a - 1.0) * (a + 1.0) - b * b if single else a * a - b * b
        S[j + R6] = 2.0 * a * b


@njit(cache=True, nogil=True, fastmath={"contract"}, error_model="numpy")
def _rate(S, KP, NP, input2, kappa2):
    """Each lane's ``oscillator_rate`` into row 9 of ``S`` (rows 7, 8: mu, detune) and its shift ``SHIFT |u|^2``
    into row 10, the first layer driven by ``|F|^2 = input2``, the others by ``kappa2`` times the ``|u|^2`` of the
    lane ``KP`` before. (error_model "numpy": no zero-division branch, so that the lanes vectorise; the maxima
    over the layers are taken after, by the caller.)"""
    root = cube_root_above(input2)  # the first layer's drive, the same for all its lanes
    for i in range(KP):
        j = np.uint64(i)
        x2 = S[j] * S[j] + S[j + R1] * S[j + R1]
        S[j + R9] = rate_from_root(x2, root, S[j + R7], S[j + R2], S[j + R8])
        S[j + R10] = SHIFT * x2
    for i in range(NP - KP):
        y = np.uint64(i)
        j = y + np.uint64(KP)
        x2 = S[j] * S[j] + S[j + R1] * S[j + R1]
        S[j + R9] = oscillator_rate(x2, kappa2 * (S[y] * S[y] + S[y + R1] * S[y + R1]), S[j + R7], S[j + R2],
                                    S[j + R8])
        S[j + R10] = SHIFT * x2


@njit(cache=True, nogil=True, fastmath={"reassoc"})
def _finite_lanes(S, NP):
    """Whether every lane's state is finite: NaN or inf in any lane makes ``sum (x * 0)`` non-finite. Its own
    function, so that the sum may be reassociated (vectorised) without letting the caller assume finite values."""
    total = 0.0
    for i in range(NP):
        y = np.uint64(i)
        total += S[y] * 0.0 + S[y + R1] * 0.0
    return np.isfinite(total)


#: The plan's cost model, in lane-steps (one oscillator's RK4 step, 3.2-3.5 ns vectorised): a layer's step costs its
#: lanes plus ``LAYER_COST``, every step of a sample ``STEP_COST`` besides (interpolating the input at its half
#: steps, the first layer's drive, the calls). Measured: with layer-steps alone the paper chain ran 10 % slower.
LAYER_COST, STEP_COST = 2.0, 40.0


@njit(cache=True, nogil=True)
def half_levels(counts):
    """For each level of ``counts``, the level with half its steps (-1 where there is none)."""
    half = np.full(counts.size, -1)
    for lev in range(counts.size):
        for k in range(lev):
            if counts[lev] % 2 == 0 and counts[k] * 2 == counts[lev]:
                half[lev] = k
    return half


@njit(cache=True, nogil=True)
def _plan(need, KP, fs, c_h, counts, half, lo_need):
    """(level, b): the first ``b`` layers take ``counts[level]`` steps of the sample, the others half as many
    (``b`` = all layers: one rate), at the least cost (``STEP_COST``, ``LAYER_COST``) such that every layer meets
    ``h rate <= c_h`` for its own rate ``need[l]`` (at most the last level, as ``step_level``). ``lo_need``: work
    array of L + 1."""
    L = need.size
    top = 0.0
    for x in need:
        top = max(top, x)
    level = step_level(top, fs, c_h, counts)
    per_layer = KP + LAYER_COST
    best, best_b, cost = level, L, counts[level] * (STEP_COST + L * per_layer)
    lo_need[L] = 0.0  # the largest need of layers b..L-1
    for b in range(L - 1, -1, -1):
        lo_need[b] = max(lo_need[b + 1], need[b])
    hi_need = 0.0
    for b in range(1, L):
        hi_need = max(hi_need, need[b - 1])
        r = max(hi_need, 2.0 * lo_need[b])
        lev = step_level(r, fs, c_h, counts)
        while lev < counts.size and half[lev] < 0:
            lev += 1
        if lev == counts.size or r / (fs * counts[lev]) > c_h:
            continue
        c = counts[lev] * (STEP_COST + (b + 0.5 * (L - b)) * per_layer)
        if c < cost:
            best, best_b, cost = lev, b, c
    return best, best_b


@njit(cache=True, nogil=True)
def _lane_noise(NP, sigma):
    """Each level's noise scale ``sigma`` (levels x N) per lane of ``NP`` (lane j is oscillator j; 0 in the
    idle lanes after the N oscillators), for ``wavefront._kick``."""
    sig = np.zeros((sigma.shape[0], NP))
    sig[:, : sigma.shape[1]] = sigma
    return sig


__all__ = ["LANES", "MULTIRATE_LANES", "WIDTH", "half_levels", "layer_lanes", "layer_width"]
