"""``integrate_sampled`` for layered chains, vectorised over each layer (docs/numerics.md Sec. 4.7).

A cochlea of K interleaved chains of the paper's kind (``feeds[j] = j - K``, the first K driven by the input;
the paper's chain is K = 1) is a stack of layers of K oscillators, each layer driven at every Lawson RK4 stage
by the stage states of the layer before it. The step is written in real arithmetic over a layer, with every
quantity in a row of a flat array whose row stride ``LANES`` is a compile-time constant and whose indices are
unsigned: the compiler can then prove the rows disjoint and vectorises the loop over a layer (AVX2, 4 doubles).
Layers are padded to a multiple of ``WIDTH`` lanes with idle oscillators (w = 0, E = 1: they stay at 0), so the
whole layer runs in vector instructions. The scheme is ``time_domain.lawson_rk4``'s, term for term (with the
shift ``chain.SHIFT``); each sample may give the apical layers half the steps of the basal ones (``_plan``).
``solvers.chain.integrate_sampled`` handles any other ``feeds`` (a test checks the two agree to 1e-12 at one
rate).
"""

from __future__ import annotations

import numpy as np
from numba import literally, njit

from .chain import (
    SHIFT,
    cube_root_above,
    end_of_sample,
    exp_decay,
    interpolate,
    oscillator_rate,
    rate_from_root,
    step_level,
)

# (numba's cache of this module does not notice a change to these: after editing chain.py, delete the
# __pycache__/*.nbi files here too; an install replaces every file and so every cache)
from .noise import mix, normal_pair, sample_key

#: Lanes a row holds (a layered cochlea of more padded lanes goes to the generic kernel). A constant, so that the
#: compiler knows the distance between rows; 8 more than a power of two, so that rows do not share cache sets.
LANES = 16392
#: Doubles in a vector register (AVX2, which LLVM prefers also where AVX-512 exists): layers are padded to a
#: multiple of it.
WIDTH = 4
#: Padded lanes from which ``Stream`` lets apical layers take half the steps: below, planning each sample costs
#: more than it saves (measured: the paper chain, 40 lanes, ran 8-10 % slower; a single 100-section chain 15 % faster).
MULTIRATE_LANES = 64
#: Rows of the state array: Re u, Im u, w, Re E, Im E, Re E2, Im E2, mu, detune, rate, shift.
ROWS = 11
_R = tuple(np.uint64(k * LANES) for k in range(ROWS))
R1, R2, R3, R4, R5, R6, R7, R8, R9, R10 = _R[1:]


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


def padded_lanes(n: int, k: int) -> int:
    """Lanes the vectorised kernel needs for ``n`` oscillators in layers of ``k``."""
    return -(-n // k) * layer_lanes(k)


@njit(cache=True, nogil=True, fastmath={"contract"})
def _layer_step(S, X, lo, n, h, g, din, qout):
    """One Lawson RK4 step of the lanes ``lo .. lo + n`` of ``S`` (rows ``ROWS``; the shift in row 10),
    driven by ``g`` times the stage states in the rows ``din .. din + 8`` of ``X`` (Re, Im of stages 1-4, lanes
    0 .. n); the layer's own stage states go to the rows ``qout .. qout + 8``, the next layer's drive. ``din`` and
    ``qout`` are compile-time constants (``literally``: a variant for each pair), so that two arrays, not three,
    need the compiler's run-time overlap check before each layer (measured: 13 % off a 12-lane layer's step)."""
    literally(din)
    literally(qout)
    d0 = np.uint64(din * LANES)
    q0 = np.uint64(qout * LANES)
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(n):
        j = np.uint64(lo) + np.uint64(i)
        c = np.uint64(i) + d0
        o = np.uint64(i) + q0
        wj = S[j + R2]
        a, b = S[j], S[j + R1]
        er, ei, e2r, e2i = S[j + R3], S[j + R4], S[j + R5], S[j + R6]
        sh = S[j + R10]
        # k1 = w (f1 - (|u|^2 - shift) u)
        nn = a * a + b * b - sh
        k1r = wj * (g * X[c] - nn * a)
        k1i = wj * (g * X[c + R1] - nn * b)
        # s2 = E (u + h/2 k1)
        tr, ti = a + hh * k1r, b + hh * k1i
        s2r, s2i = er * tr - ei * ti, er * ti + ei * tr
        nn = s2r * s2r + s2i * s2i - sh
        k2r = wj * (g * X[c + R2] - nn * s2r)
        k2i = wj * (g * X[c + R3] - nn * s2i)
        # s3 = E u + h/2 k2
        eur, eui = er * a - ei * b, er * b + ei * a
        s3r, s3i = eur + hh * k2r, eui + hh * k2i
        nn = s3r * s3r + s3i * s3i - sh
        k3r = wj * (g * X[c + R4] - nn * s3r)
        k3i = wj * (g * X[c + R5] - nn * s3i)
        # s4 = E2 u + h E k3
        e2ur, e2ui = e2r * a - e2i * b, e2r * b + e2i * a
        s4r = e2ur + h * (er * k3r - ei * k3i)
        s4i = e2ui + h * (er * k3i + ei * k3r)
        nn = s4r * s4r + s4i * s4i - sh
        k4r = wj * (g * X[c + R6] - nn * s4r)
        k4i = wj * (g * X[c + R7] - nn * s4i)
        # u <- E2 u + h/6 (E2 k1 + 2 E (k2 + k3) + k4)
        mr, mi = k2r + k3r, k2i + k3i
        S[j] = e2ur + h6 * ((e2r * k1r - e2i * k1i) + 2.0 * (er * mr - ei * mi) + k4r)
        S[j + R1] = e2ui + h6 * ((e2r * k1i + e2i * k1r) + 2.0 * (er * mi + ei * mr) + k4i)
        X[o], X[o + R1], X[o + R2], X[o + R3] = a, b, s2r, s2i
        X[o + R4], X[o + R5], X[o + R6], X[o + R7] = s3r, s3i, s4r, s4i


@njit(cache=True, nogil=True, fastmath={"contract"}, error_model="numpy")
def _factors(S, er, ei, lo, hi, hh):
    """Rows 3-6 of ``S`` at the lanes ``lo .. hi``: ``E = (er + i ei) e^{-w shift hh}`` (``hh = h / 2``) and
    ``E2 = E^2``."""
    for i in range(hi - lo):
        j = np.uint64(lo) + np.uint64(i)
        d = exp_decay(hh * S[j + R2] * S[j + R10])
        a, b = er[j] * d, ei[j] * d
        S[j + R3], S[j + R4], S[j + R5], S[j + R6] = a, b, a * a - b * b, 2.0 * a * b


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


@njit(cache=True, nogil=True, error_model="numpy")
def _kick(S, lo, hi, osc, sig, base, p, layer_of):
    """The noise of a step added to the lanes ``lo .. hi``: lane j, at step ``p - layer_of[j]`` of the sample
    whose key is ``base = noise.sample_key(seed, sample)``, gets ``sig[j] (n1 + i n2)``, the
    ``noise.normal_pair(mix(base ^ step), osc[j])`` of its oscillator ``osc[j]`` (``chain.integrate_sampled``'s
    draws, bit for bit: ``noise.step_key``). ``layer_of`` is 0 where all lanes take the same step, each lane's layer
    in the wavefront's pass. No branch (idle lanes have ``sig = 0``), and each lane mixes its own key (gathering a
    key per layer did not vectorise: 40 ns a lane against 7), so the draws run in vector instructions."""
    for i in range(hi - lo):
        j = np.uint64(lo) + np.uint64(i)
        n1, n2 = normal_pair(mix(base ^ np.uint64(p - layer_of[j])), osc[j])
        S[j] += sig[j] * n1
        S[j + R1] += sig[j] * n2


@njit(cache=True, nogil=True)
def _lane_noise(lane, NP, sigma):
    """Each lane's oscillator (uint64; 0 in idle lanes) and each level's noise scale ``sigma`` (levels x N) per lane
    (0 in idle lanes), for ``_kick``."""
    osc = np.zeros(NP, dtype=np.uint64)
    sig = np.zeros((sigma.shape[0], NP))
    for j in range(lane.size):
        osc[lane[j]] = j
        for lev in range(sigma.shape[0]):
            sig[lev, lane[j]] = sigma[lev, j]
    return osc, sig


@njit(cache=True, nogil=True)
def integrate_layered(u, K, cf, mu, kappa, abuf, n_taps, counts, weights, E_levels, fs, c_h, detune, out, used,
                      lengths, skip, power, acc, tally, sigma, seed, g0, multirate):
    """``chain.integrate_sampled`` (same arguments) for ``K`` interleaved chains: oscillator j driven by j - K, the
    first K by the input. Without ``multirate`` the same steps and the same result to round-off. With it, each
    sample's basal layers take ``m`` steps and the layers from ``b`` on ``m / 2`` (``_plan``): a layer at half the
    rate is driven at its stages t, t + 2h/2, t + 2h by the states of the layer before at its step boundaries (the
    chain is feed-forward, so that layer's input is a known function of time, sampled to 4th order). ``used[r]``
    is the sample's steps summed over the layers, counted in half steps (``2 b m + (L - b) m``), so that the sum over
    any chunking is exact. Noise (``sigma``, ``seed``, ``g0``) as in ``chain.integrate_sampled``, each layer's at the
    end of its own steps (those of 2h with ``sigma`` of the half level)."""
    N = cf.size
    KP = layer_lanes(K)
    L = (N + K - 1) // K
    if L * KP > LANES:  # the rows would overlap (numba does not check bounds)
        raise ValueError("integrate_layered: more padded lanes than LANES; use chain.integrate_sampled")
    lane = np.empty(N, dtype=np.int64)
    for j in range(N):
        lane[j] = (j // K) * KP + j % K
    noisy = sigma.size > 0
    osc, lsig = _lane_noise(lane, L * KP, sigma)
    same_step = np.zeros(L * KP, dtype=np.int64)  # _kick's layer_of: every lane at the step of the loop
    NP = L * KP
    # rows of LANES lanes, of which the first NP are used (np.empty: the rest is never touched)
    S = np.empty(ROWS * LANES)
    for row in range(ROWS):  # idle lanes: state 0, w = 0, E = E2 = 1, mu = detune = shift = 0 (rate 0)
        S[row * LANES : row * LANES + NP] = 1.0 if row in (3, 5) else 0.0
    for j in range(N):
        x = lane[j]
        S[x], S[LANES + x], S[2 * LANES + x] = u[j].real, u[j].imag, cf[j]
        S[7 * LANES + x], S[8 * LANES + x] = mu[j], detune[j]
    # e^{w (mu + i) h / 2} of every level in lane order (idle lanes: 1)
    EL = np.zeros((E_levels.shape[0], 2, NP))
    EL[:, 0, :] = 1.0
    for j in range(N):
        EL[:, 0, lane[j]] = E_levels[:, j].real
        EL[:, 1, lane[j]] = E_levels[:, j].imag
    half = np.full(counts.size, -1)  # the level of half the steps, where there is one
    for lev in range(counts.size):
        for k in range(lev):
            if counts[lev] % 2 == 0 and counts[k] * 2 == counts[lev]:
                half[lev] = k
    # stage states in three sets of 8 rows: the layers alternate between sets 0 and 8 (the input in set 0), the
    # slower layers' drive is assembled in set 16
    X = np.empty(24 * LANES)
    for row in range(24):
        X[row * LANES : row * LANES + KP] = 0.0
    need, lo_need = np.zeros(L), np.zeros(L + 1)
    lane_acc = np.zeros(NP)  # the open decimation block, in lane order
    for j in range(N):
        lane_acc[lane[j]] = acc[j]
    half_taps = n_taps // 2
    Fr = np.empty(weights.shape[1])
    Fi = np.empty(weights.shape[1])
    bad = -1
    for r in range(abuf.size - n_taps + 1):
        if lengths.size == 0:
            for j in range(N):
                out[r, j] = complex(S[lane[j]], S[LANES + lane[j]])
        elif r >= skip:  # |u|^2 summed in lane order (contiguous, so vectorised; idle lanes hold 0)
            for i in range(NP):
                y = np.uint64(i)
                lane_acc[i] += S[y] * S[y] + S[y + R1] * S[y + R1]
            end_of_sample(lane_acc, lane, tally, power, lengths)
        centre = abs(abuf[r + half_taps - 1])  # the input at t_r
        _rate(S, KP, NP, centre * centre, kappa * kappa)
        top = 0.0
        for layer in range(L):  # each layer's rate; the sample's is the largest
            need[layer] = 0.0
            for c in range(layer * KP, (layer + 1) * KP):
                need[layer] = max(need[layer], S[9 * LANES + c])
            top = max(top, need[layer])
        if multirate:
            level, b = _plan(need, KP, fs, c_h, counts, half, lo_need)
        else:
            level, b = step_level(top, fs, c_h, counts), L
        m = counts[level]
        h = 1.0 / (m * fs)
        interpolate(2 * m, abuf[r : r + n_taps], weights[level], Fr, Fi)
        base = sample_key(seed, g0 + r)  # noise.step_key(seed, g0 + r, s) = mix(base ^ s)
        _factors(S, EL[level, 0], EL[level, 1], 0, b * KP, 0.5 * h)
        if b < L:
            _factors(S, EL[half[level], 0], EL[half[level], 1], b * KP, NP, h)
        for s in range(m):
            far, fai, fbr, fbi = Fr[2 * s], Fi[2 * s], Fr[2 * s + 1], Fi[2 * s + 1]
            if s < m - 1:
                fcr, fci = Fr[2 * s + 2], Fi[2 * s + 2]
            else:  # the input at t_{r+1}
                fcr, fci = abuf[r + half_taps].real, abuf[r + half_taps].imag
            for c in range(KP):  # the first layer's drive: the input at the four stages, set 0
                X[c], X[LANES + c], X[2 * LANES + c], X[3 * LANES + c] = far, fai, fbr, fbi
                X[4 * LANES + c], X[5 * LANES + c], X[6 * LANES + c], X[7 * LANES + c] = fbr, fbi, fcr, fci
            for layer in range(b):
                g = 1.0 if layer == 0 else kappa
                if layer % 2 == 0:
                    _layer_step(S, X, layer * KP, KP, h, g, 0, 8)
                else:
                    _layer_step(S, X, layer * KP, KP, h, g, 8, 0)
            if noisy:
                _kick(S, 0, b * KP, osc, lsig[level], base, s, same_step)
            if b < L:  # layer b - 1's state at t, t + h, t + 2h drive the slower layers
                z = (8 if (b - 1) % 2 == 0 else 0) * LANES  # the set layer b - 1 wrote
                last = (b - 1) * KP
                if s % 2 == 0:
                    for c in range(KP):
                        X[16 * LANES + c], X[17 * LANES + c] = X[z + c], X[z + LANES + c]
                else:
                    for c in range(KP):
                        X[18 * LANES + c], X[19 * LANES + c] = X[z + c], X[z + LANES + c]
                        X[20 * LANES + c], X[21 * LANES + c] = X[z + c], X[z + LANES + c]
                        X[22 * LANES + c], X[23 * LANES + c] = S[last + c], S[LANES + last + c]
                    for k in range(L - b):
                        if k == 0:
                            _layer_step(S, X, b * KP, KP, 2.0 * h, kappa, 16, 0)
                        elif k % 2 == 1:
                            _layer_step(S, X, (b + k) * KP, KP, 2.0 * h, kappa, 0, 8)
                        else:
                            _layer_step(S, X, (b + k) * KP, KP, 2.0 * h, kappa, 8, 0)
                    if noisy:
                        _kick(S, b * KP, NP, osc, lsig[half[level]], base, s, same_step)
        if not _finite_lanes(S, NP):
            bad = r
            break
        used[r] = 2 * b * m + (L - b) * m
    for j in range(N):
        u[j] = complex(S[lane[j]], S[LANES + lane[j]])
        acc[j] = lane_acc[lane[j]]
    return bad


__all__ = ["LANES", "MULTIRATE_LANES", "WIDTH", "integrate_layered", "layer_width", "padded_lanes"]
