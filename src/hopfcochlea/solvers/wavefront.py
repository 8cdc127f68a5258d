"""The sampled-sound kernel of layered chains (``solvers.layered``'s layout), swept as a wavefront
(docs/numerics.md Sec. 4.7).

Within a sample every layer takes the same ``m`` Lawson RK4 steps, and layer l's step s needs only layer l - 1's
stage states of step s. So in pass p = 0 .. m + L - 2 layer l takes its step s = p - l (when 0 <= s < m): the
active layers are one contiguous range of lanes, driven by what the layers before them wrote in pass p - 1. One
loop over all active lanes replaces L loops over one layer each, so the vector units see long loops, a layer
needs no padding (its K lanes are followed directly by the next layer's), and the overhead of a loop is paid
m + L - 1 times a sample instead of m L. It replaced a kernel that looped over one padded layer at a time and
gave the same numbers to the last bit (tested with and without noise, at one rate and with slower layers, before
that kernel was removed): the ``listen`` default ran 1.43-1.80x faster, one chain of 100 sections 2.4x.

The lanes are float64, or float32 (:data:`LANE_TYPES`), 16 to a vector, with the state's update
compensated (:func:`_wave_step`): 1.31-1.78x the speed, at a rounding floor of ~1e-7 of the loudest response.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .chain import end_of_sample, interpolate, step_level
from .layered import (
    LANES,
    R1,
    R2,
    R3,
    R4,
    R5,
    R6,
    R7,
    R10,
    R11,
    R12,
    ROWS,
    _factors,
    _finite_lanes,
    _lane_noise,
    _plan,
    _rate,
    half_levels,
    layer_lanes,
)
from .noise import mix, normal_pair, sample_key

#: The lanes' floating-point type by ``Stream``'s ``precision``. "single" (16 lanes a vector instead of 8, the
#: state's update compensated: :func:`_wave_step`) runs the ``listen`` default 1.31-1.78x faster, but its drives
#: round to ~1e-7 of the loudest response at every place, which sections 60-80 dB below it show as 1e-4 to 7e-3
#: of their own envelope whatever the tolerance (docs/numerics.md Sec. 4.7): an option, not the default.
LANE_TYPES = {"double": np.float64, "single": np.float32}


def wavefront_fits(n: int, k: int) -> bool:
    """Whether ``n`` oscillators in layers of ``k`` (and the input's slot) fit the rows; else ``Stream`` takes the
    generic kernel (``chain.integrate_sampled``)."""
    return -(-n // k) * k + k <= LANES


@njit(cache=True, nogil=True, fastmath={"contract"}, inline="always")
def _stages(S, G, Xin, j, hh):
    """Lane j's first three stages (:func:`_wave_step`): its rows and drive factor, k1, s2, k2, s3, k3."""
    g = G[j]
    wj = S[j + R2]
    a, b = S[j], S[j + R1]
    er, ei, qr, qi = S[j + R3], S[j + R4], S[j + R5], S[j + R6]
    sh = S[j + R10]
    nn = a * a + b * b - sh
    k1r = wj * (g * Xin[j] - nn * a)
    k1i = wj * (g * Xin[j + R1] - nn * b)
    tr, ti = a + hh * k1r, b + hh * k1i
    s2r, s2i = er * tr - ei * ti, er * ti + ei * tr
    nn = s2r * s2r + s2i * s2i - sh
    k2r = wj * (g * Xin[j + R2] - nn * s2r)
    k2i = wj * (g * Xin[j + R3] - nn * s2i)
    eur, eui = er * a - ei * b, er * b + ei * a
    s3r, s3i = eur + hh * k2r, eui + hh * k2i
    nn = s3r * s3r + s3i * s3i - sh
    k3r = wj * (g * Xin[j + R4] - nn * s3r)
    k3i = wj * (g * Xin[j + R5] - nn * s3i)
    return g, wj, a, b, er, ei, qr, qi, sh, k1r, k1i, s2r, s2i, k2r, k2i, s3r, s3i, k3r, k3i


@njit(cache=True, nogil=True, fastmath={"contract"}, inline="always")
def _last_stage(Xin, Xout, j, o, h, h6, g, wj, a, b, er, ei, e2ur, e2ui, e2r, e2i, sh, k1r, k1i, s2r, s2i, k2r, k2i,
                s3r, s3i, k3r, k3i):
    """Lane j's fourth stage from ``E^2 u`` and ``E^2`` (:func:`_wave_step`), its stage states written to
    ``Xout[o]``; returns ``h / 6 (E^2 k1 + 2 E (k2 + k3) + k4)``."""
    s4r = e2ur + h * (er * k3r - ei * k3i)
    s4i = e2ui + h * (er * k3i + ei * k3r)
    nn = s4r * s4r + s4i * s4i - sh
    k4r = wj * (g * Xin[j + R6] - nn * s4r)
    k4i = wj * (g * Xin[j + R7] - nn * s4i)
    mr, mi = k2r + k3r, k2i + k3i
    pr, pi = er * mr - ei * mi, er * mi + ei * mr
    Xout[o], Xout[o + R1], Xout[o + R2], Xout[o + R3] = a, b, s2r, s2i
    Xout[o + R4], Xout[o + R5], Xout[o + R6], Xout[o + R7] = s3r, s3i, s4r, s4i
    return (h6 * ((e2r * k1r - e2i * k1i) + (pr + pr) + k4r),
            h6 * ((e2r * k1i + e2i * k1r) + (pi + pi) + k4i))


@njit(cache=True, nogil=True, fastmath={"contract"})
def _wave_step(S, G, Xin, Xout, lo, n, KP, hh, h, h6, one, compensate):
    """One Lawson RK4 step (``time_domain.lawson_rk4``, in real arithmetic, the shift in row 10) of the lanes
    ``lo .. lo + n`` of ``S``, lane j driven by ``G[j]`` times the stage states at ``Xin[j]`` (rows of 8: Re, Im of
    stages 1-4; lane j - KP's, or the input for the first layer), its own stage states written to
    ``Xout[j + KP]`` (the drive of lane j + KP in the next pass). ``hh, h, h6, one``: h / 2, h, h / 6 and 1 in
    ``S``'s type, so that nothing in the loop widens it. ``compensate``: float32 lanes' compensated update (below;
    a loop of its own, so that float64 lanes pay nothing for it).

    In float32 lanes the state's update is ``u + delta``, ``delta = d u + h / 6 (...)`` with ``d = E^2 - 1`` in
    rows 5, 6 (float64 lanes keep ``E^2`` there and ``E^2 u + h / 6 (...)``), summed with a compensation (Kahan's;
    rows 11, 12): in single precision a slow section's state changes by ~1e-3 of
    itself a step and would round the same way step after step (a 110 Hz section keeps ~18 000 steps of memory),
    and a rounded ``E^2`` would bias its damping; so written, float32 lanes' states round like float64's, and
    what remains is their drives' rounding (docs/numerics.md Sec. 4.7)."""
    if compensate:  # rows 5, 6: d = E^2 - 1
        for i in range(n):
            j = np.uint64(lo) + np.uint64(i)
            g, wj, a, b, er, ei, dr, di, sh, k1r, k1i, s2r, s2i, k2r, k2i, s3r, s3i, k3r, k3i = _stages(
                S, G, Xin, j, hh)
            dur, dui = dr * a - di * b, dr * b + di * a  # the linear part's change d u
            yr, yi = _last_stage(Xin, Xout, j, j + np.uint64(KP), h, h6, g, wj, a, b, er, ei, a + dur, b + dui,
                                 dr + one, di, sh, k1r, k1i, s2r, s2i, k2r, k2i, s3r, s3i, k3r, k3i)
            yr, yi = (dur + yr) - S[j + R11], (dui + yi) - S[j + R12]
            ur, ui = a + yr, b + yi
            S[j + R11], S[j + R12] = (ur - a) - yr, (ui - b) - yi
            S[j], S[j + R1] = ur, ui
    else:  # rows 5, 6: E^2
        for i in range(n):
            j = np.uint64(lo) + np.uint64(i)
            g, wj, a, b, er, ei, e2r, e2i, sh, k1r, k1i, s2r, s2i, k2r, k2i, s3r, s3i, k3r, k3i = _stages(
                S, G, Xin, j, hh)
            e2ur, e2ui = e2r * a - e2i * b, e2r * b + e2i * a
            yr, yi = _last_stage(Xin, Xout, j, j + np.uint64(KP), h, h6, g, wj, a, b, er, ei, e2ur, e2ui, e2r,
                                 e2i, sh, k1r, k1i, s2r, s2i, k2r, k2i, s3r, s3i, k3r, k3i)
            S[j], S[j + R1] = e2ur + yr, e2ui + yi


@njit(cache=True, nogil=True)
def _pass_order(m, b, L, K):
    """The (step, lane) of every draw of a sample in the order of the passes that take them, and where each
    pass's begin (``off``, passes + 1): the m + b - 1 passes over the first b layers (lane j at step
    ``p - j // K``), then the slower layers' (lane j of layer l at the fine step ``2 (q + b - l) + 1``, whose
    noise their step of 2h takes). A pass's lanes are contiguous, so are its draws."""
    M = m // 2
    fast, slow = m + b - 1, (M + L - b - 1 if b < L else 0)
    n = b * K * m + (L - b) * K * M
    s_of, j_of = np.empty(n, np.uint64), np.empty(n, np.uint64)
    off = np.empty(fast + slow + 1, np.int64)
    i = 0
    for p in range(fast):
        off[p] = i
        for j in range(max(0, p - m + 1) * K, (min(b - 1, p) + 1) * K):
            s_of[i], j_of[i] = p - j // K, j
            i += 1
    for q in range(slow):
        off[fast + q] = i
        for j in range((b + max(0, q - M + 1)) * K, (min(L - 1, b + q) + 1) * K):
            s_of[i], j_of[i] = 2 * (q + b - j // K) + 1, j
            i += 1
    off[fast + slow] = i
    return s_of, j_of, off


@njit(cache=True, nogil=True, error_model="numpy")  # no division checks: they keep the loop scalar (41 ns a draw)
def _draw(Z, n, base, s_of, j_of):
    """A sample's draws at once (:func:`_pass_order`): ``Z[i]``, ``Z[n + i]`` = ``noise.normal_pair(mix(base ^
    s_of[i]), j_of[i])``, ``chain.integrate_sampled``'s draws bit for bit (``noise.step_key``), in one long
    vector loop where a pass covers only its layers' few lanes (10 on the paper chain)."""
    for i in range(n):
        n1, n2 = normal_pair(mix(base ^ s_of[i]), j_of[i])
        Z[i] = n1
        Z[n + i] = n2


@njit(cache=True, nogil=True, error_model="numpy")
def _kick(S, lo, hi, sig, Z, at, n, compensate):
    """A pass's noise added to its lanes ``lo .. hi``: lane j gets ``sig[j] (n1 + i n2)``, its draws at ``at``
    on (contiguous: :func:`_pass_order`), with ``compensate`` summed with the state's compensation
    (:func:`_wave_step`). No branch on the lanes: idle ones have ``sig = 0``."""
    for t in range(hi - lo):
        j = np.uint64(lo + t)
        yr, yi = sig[j] * Z[at + t], sig[j] * Z[n + at + t]
        a, b = S[j], S[j + R1]
        if compensate:
            yr, yi = yr - S[j + R11], yi - S[j + R12]
            ur, ui = a + yr, b + yi
            S[j + R11], S[j + R12] = (ur - a) - yr, (ui - b) - yi
            S[j], S[j + R1] = ur, ui
        else:
            S[j], S[j + R1] = a + yr, b + yi


@njit(cache=True, nogil=True)
def integrate_wavefront(u, K, cf, mu, kappa, abuf, n_taps, counts, weights, E_levels, fs, c_h, detune, out, used,
                        lengths, skip, power, acc, tally, sigma, seed, g0, multirate, comp, proto):
    """``chain.integrate_sampled`` (same arguments, and ``K``: oscillator j driven by j - K, the first K by the
    input) for K interleaved chains, the layers of each sample swept as a wavefront (module docstring); at one
    rate it gives ``chain.integrate_sampled``'s steps and numbers to round-off (tested). With ``multirate`` the
    sample's plan (``layered._plan``, its cost counted in lanes padded to 4) may give the layers from b on half the
    steps: the first b layers are swept over the m steps, layer b - 1's state recorded at each step's end, then
    the others over m / 2 steps of 2h, the first of them driven at its stages t, t + h, t + h, t + 2h by those
    states (the chain is feed-forward, so their input is a known function of time, sampled to 4th order); a slower
    layer's step k takes the noise of the fine step 2k + 1. ``used[r]`` counts half steps summed over the layers,
    ``2 b m + (L - b) m``, so that the sum over any chunking is exact. The lanes compute in ``proto``'s type
    (float32 or float64, :data:`LANE_TYPES`); ``comp`` (2N: Re, Im) carries the state's compensation
    (:func:`_wave_step`) from call to call, as ``u`` carries the state, so that any chunking gives the same bits."""
    N = cf.size
    L = (N + K - 1) // K
    NP = L * K  # lane j is oscillator j (no padding: a pass's loop runs over all its layers); the rest idle
    if NP + K > LANES:  # the rows would overlap (numba does not check bounds)
        raise ValueError("integrate_wavefront: more lanes than LANES; use chain.integrate_sampled")
    noisy = sigma.size > 0
    lsig = _lane_noise(NP, sigma).astype(proto.dtype)
    S = np.empty(ROWS * LANES, proto.dtype)
    single = proto.itemsize == 4  # float32 lanes: their state's update compensated
    for row in range(ROWS):  # idle lanes: state 0, w = 0, E = 1, E^2 = 1 or d = 0, mu = detune = shift = 0
        S[row * LANES : row * LANES + NP] = 1.0 if row == 3 or (row == 5 and not single) else 0.0
    G = np.full(NP, kappa).astype(proto.dtype)  # the drive's factor: 1 for the first layer (the input), kappa after
    G[:K] = 1.0
    for j in range(N):
        S[j], S[LANES + j], S[2 * LANES + j] = u[j].real, u[j].imag, cf[j]
        S[7 * LANES + j], S[8 * LANES + j] = mu[j], detune[j]
        S[11 * LANES + j], S[12 * LANES + j] = comp[j], comp[N + j]
    hv = np.empty(4, proto.dtype)  # h / 2, h, h / 6, 1 of the sample's fine steps, in the lanes' type
    hv2 = np.empty(4, proto.dtype)  # and of its slower layers' steps of 2h
    hv[3], hv2[3] = 1.0, 1.0
    EL = np.zeros((E_levels.shape[0], 2, NP))
    EL[:, 0, :] = 1.0
    EL[:, 0, :N] = E_levels.real
    EL[:, 1, :N] = E_levels.imag
    # two sets of 8 rows of stage states, swapped every pass: lane j's drive at index j (the input at 0 .. K)
    Xa = np.zeros(8 * LANES, proto.dtype)
    Xb = np.zeros(8 * LANES, proto.dtype)
    slot = np.arange(N)  # acc in oscillator order, which is lane order
    half = half_levels(counts)
    need, lo_need = np.zeros(L), np.zeros(L + 1)
    edge = np.empty((counts[-1] + 1, 2 * K))  # layer b - 1's state (Re, Im per lane) at the fine steps' ends
    half_taps = n_taps // 2
    Fr = np.empty(weights.shape[1])
    Fi = np.empty(weights.shape[1])
    bad = -1
    # a sample's draws in the passes' order (:func:`_pass_order`), kept for each plan (level, b) once built: under
    # noise the step count changed at 84 % of the samples of the listen default's 70 dB noise, and a rebuild took
    # 4.3 us of a sample's ~23
    n_draw = 0
    Z = np.empty(0, proto.dtype)
    s_of, j_of, off = np.empty(0, np.uint64), np.empty(0, np.uint64), np.empty(0, np.int64)
    plan_at = np.full((counts.size, L + 1, 2), -1, np.int64)  # (its draws', its passes' offsets) in the buffers
    plan_n = np.zeros((counts.size, L + 1), np.int64)
    s_buf, j_buf, off_buf = np.empty(0, np.uint64), np.empty(0, np.uint64), np.empty(0, np.int64)
    for r in range(abuf.size - n_taps + 1):
        if lengths.size == 0:
            for j in range(N):
                out[r, j] = complex(S[j], S[LANES + j])
        elif r >= skip:
            for i in range(N):  # |z|^2 in double precision, as from the full-rate response
                y = np.uint64(i)
                re, im = np.float64(S[y]), np.float64(S[y + R1])
                acc[i] += re * re + im * im
            end_of_sample(acc, slot, tally, power, lengths)
        centre = abs(abuf[r + half_taps - 1])
        _rate(S, K, NP, centre * centre, kappa * kappa)
        top = 0.0
        for layer in range(L):  # each layer's rate; the sample's is the largest
            need[layer] = 0.0
            for c in range(layer * K, (layer + 1) * K):
                need[layer] = max(need[layer], S[9 * LANES + c])
            top = max(top, need[layer])
        if multirate:  # the plan's cost in lanes padded to 4, as the cost model was measured
            level, b = _plan(need, layer_lanes(K), fs, c_h, counts, half, lo_need)
        else:
            level, b = step_level(top, fs, c_h, counts), L
        m = counts[level]
        h = 1.0 / (m * fs)
        hv[0], hv[1], hv[2] = 0.5 * h, h, h / 6.0
        hv2[0], hv2[1], hv2[2] = h, 2.0 * h, h / 3.0
        interpolate(2 * m, abuf[r : r + n_taps], weights[level], Fr, Fi)
        _factors(S, EL[level, 0], EL[level, 1], 0, b * K, 0.5 * h, single)
        if b < L:
            _factors(S, EL[half[level], 0], EL[half[level], 1], b * K, NP, h, single)
            for c in range(K):  # layer b - 1's state at the sample's start
                edge[0, c], edge[0, K + c] = S[(b - 1) * K + c], S[LANES + (b - 1) * K + c]
        Xin, Xout = Xa, Xb
        base = sample_key(seed, g0 + r)  # noise.step_key(seed, sample, s) = mix(base ^ s)
        if noisy:
            if plan_at[level, b, 0] < 0:
                s_new, j_new, off_new = _pass_order(m, b, L, K)
                plan_at[level, b, 0], plan_at[level, b, 1] = s_buf.size, off_buf.size
                plan_n[level, b] = s_new.size
                s_buf, j_buf = np.concatenate((s_buf, s_new)), np.concatenate((j_buf, j_new))
                off_buf = np.concatenate((off_buf, off_new))
                if 2 * s_new.size > Z.size:
                    Z = np.empty(2 * s_new.size, proto.dtype)
            at, n_draw = plan_at[level, b, 0], plan_n[level, b]
            s_of, j_of = s_buf[at : at + n_draw], j_buf[at : at + n_draw]
            off = off_buf[plan_at[level, b, 1] :]
            _draw(Z, n_draw, base, s_of, j_of)
        for p in range(m + b - 1):
            if p < m:  # the first layer's drive: the input at the four stages of step p
                far, fai, fbr, fbi = Fr[2 * p], Fi[2 * p], Fr[2 * p + 1], Fi[2 * p + 1]
                if p < m - 1:
                    fcr, fci = Fr[2 * p + 2], Fi[2 * p + 2]
                else:
                    fcr, fci = abuf[r + half_taps].real, abuf[r + half_taps].imag
                for c in range(K):
                    Xin[c], Xin[LANES + c], Xin[2 * LANES + c], Xin[3 * LANES + c] = far, fai, fbr, fbi
                    Xin[4 * LANES + c], Xin[5 * LANES + c], Xin[6 * LANES + c], Xin[7 * LANES + c] = fbr, fbi, fcr, fci
            first = max(0, p - m + 1)
            last = min(b - 1, p)
            _wave_step(S, G, Xin, Xout, first * K, (last - first + 1) * K, K, hv[0], hv[1], hv[2], hv[3], single)
            if noisy:
                _kick(S, first * K, (last + 1) * K, lsig[level], Z, off[p], n_draw, single)
            if b < L and last == b - 1:  # layer b - 1 ended its step p - (b - 1), noise included
                s = p - (b - 1) + 1
                for c in range(K):
                    edge[s, c], edge[s, K + c] = S[(b - 1) * K + c], S[LANES + (b - 1) * K + c]
            Xin, Xout = Xout, Xin
        M = m // 2
        for q in range(M + L - b - 1 if b < L else 0):  # the slower layers: steps of 2h
            if q < M:  # layer b's drive: layer b - 1's states at t, t + h, t + h, t + 2h of its step q
                o = b * K
                for c in range(K):
                    Xin[o + c], Xin[LANES + o + c] = edge[2 * q, c], edge[2 * q, K + c]
                    Xin[2 * LANES + o + c], Xin[3 * LANES + o + c] = edge[2 * q + 1, c], edge[2 * q + 1, K + c]
                    Xin[4 * LANES + o + c], Xin[5 * LANES + o + c] = edge[2 * q + 1, c], edge[2 * q + 1, K + c]
                    Xin[6 * LANES + o + c], Xin[7 * LANES + o + c] = edge[2 * q + 2, c], edge[2 * q + 2, K + c]
            first = b + max(0, q - M + 1)
            last = min(L - 1, b + q)
            _wave_step(S, G, Xin, Xout, first * K, (last - first + 1) * K, K, hv2[0], hv2[1], hv2[2], hv2[3],
                       single)
            if noisy:
                _kick(S, first * K, (last + 1) * K, lsig[half[level]], Z, off[m + b - 1 + q], n_draw, single)
            Xin, Xout = Xout, Xin
        if not _finite_lanes(S, NP):
            bad = r
            break
        used[r] = 2 * b * m + (L - b) * m
    for j in range(N):
        u[j] = complex(S[j], S[LANES + j])
        comp[j], comp[N + j] = S[11 * LANES + j], S[12 * LANES + j]
    return bad




__all__ = ["LANE_TYPES", "integrate_wavefront", "wavefront_fits"]
