"""The whole chain integrated in time (docs/numerics.md Secs. 4.1, 4.6): Lawson RK4 steps of every oscillator,
each driven at every stage by the stage state of the oscillator that feeds it, with the state carried across
calls (chunks of input).

* ``integrate_chain`` — the input a sum of tones (exact at any time), in a frame rotating at ``w_ref``; used for
  three or more tones and the convergence-order test.
* ``integrate_sampled`` — the input given at the half steps (a sampled sound, interpolated), in the lab frame.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .noise import gaussian_pair
from .time_domain import lawson_rk4


@njit(cache=True, nogil=True)
def chain_rk4(u, E, E2, h, cf, kappa, feeds, fa, fb, fc, s1, s2, s3, s4, shift):
    """One Lawson RK4 step of the whole chain (in place on ``u``), the input at t, t + h/2, t + h being
    ``fa, fb, fc``; oscillator j is driven by ``feeds[j]`` (-1: the input) at each stage through the stage states
    ``s1..s4`` (work arrays), with ``shift[j]`` in the exact linear part (``lawson_rk4``). Returns False if a state
    became non-finite."""
    finite = True
    for j in range(cf.size):
        src = feeds[j]
        if src < 0:
            p1, p2, p3, p4 = fa, fb, fb, fc
        else:
            p1, p2, p3, p4 = kappa * s1[src], kappa * s2[src], kappa * s3[src], kappa * s4[src]
        s1[j] = u[j]
        u[j], s2[j], s3[j], s4[j] = lawson_rk4(u[j], E[j], E2[j], h, cf[j], p1, p2, p3, p4, shift[j])
        if not np.isfinite(u[j]):
            finite = False
    return finite


@njit(cache=True, nogil=True)
def integrate_chain(u, cf, mu, kappa, feeds, w_ref, amp, nu, t0, h, n_steps, record_every, out):
    """Integrate the whole chain for ``n_steps`` steps of size ``h`` from time ``t0`` (in place on ``u``);
    oscillator j is driven by ``feeds[j]`` (-1: the input; feeds[j] < j).

    Input ``F_ext e^{-i w_r t} = sum_k amp_k e^{i nu_k t}`` (``amp`` complex, ``nu_k = w_k - w_r``).
    Every ``record_every`` steps the state is written to ``out[r, :]`` (``out`` may have 0 rows).
    Returns the final time, or NaN if the state became non-finite (``u`` then holds it).
    """
    N = cf.size
    E = np.exp((cf * (mu + 1j) - 1j * w_ref) * (0.5 * h))
    E2 = E * E
    # each oscillator's state at the four stages: the forcing of the oscillators it drives
    s1 = np.empty(N, dtype=np.complex128)
    s2 = np.empty(N, dtype=np.complex128)
    s3 = np.empty(N, dtype=np.complex128)
    s4 = np.empty(N, dtype=np.complex128)
    shift = np.zeros(N)
    n_rec = out.shape[0]
    rec = 0
    t = t0
    for s in range(n_steps):
        if record_every > 0 and s % record_every == 0 and rec < n_rec:
            out[rec, :] = u
            rec += 1
        fa = 0j
        fb = 0j
        fc = 0j
        for k in range(amp.size):
            fa += amp[k] * np.exp(1j * nu[k] * t)
            fb += amp[k] * np.exp(1j * nu[k] * (t + 0.5 * h))
            fc += amp[k] * np.exp(1j * nu[k] * (t + h))
        if not chain_rk4(u, E, E2, h, cf, kappa, feeds, fa, fb, fc, s1, s2, s3, s4, shift):
            return np.nan
        t = t0 + (s + 1) * h
    if record_every > 0 and n_steps % record_every == 0 and rec < n_rec:
        out[rec, :] = u
    return t


@njit(cache=True, nogil=True, inline="always")
def cube_root_above(d):
    """``d^(1/3)`` from above for ``d >= 0`` in arithmetic that vectorises (no libm call): Newton's iteration for
    ``x^3 = d`` never falls below the root from a start above it, here ``d^(3/8)`` (d > 1) or ``d^(5/16)``
    (d <= 1), within a factor 2.2 of the root for 1e-15 <= d <= 1e8. Four steps: within 0.1 % there (tested)."""
    q = np.sqrt(np.sqrt(d))
    x = max(q * (np.sqrt(q) if d > 1.0 else np.sqrt(np.sqrt(q))), 1e-100)
    for _ in range(4):
        x = (2.0 * x + d / (x * x)) * (1.0 / 3.0)
    return x


@njit(cache=True, nogil=True, inline="always")
def exp_decay(x):
    """``e^{-x}`` for ``0 <= x <= 4`` (relative error below 1e-14 up to x = 2, 2e-13 up to 4; tested) in
    arithmetic that vectorises: the Taylor polynomial of degree 10 at x / 16, squared four times. The step rule
    keeps x below c_h / 2 (0.32 with input 6 dB above the declared peak); beyond 4, reached only by a run that is
    already diverging, it returns e^{-4} rather than a polynomial that grows."""
    y = -(x if x < 4.0 else 4.0) * (1.0 / 16.0)
    p = 1.0 + y * (1.0 + y * (1.0 / 2 + y * (1.0 / 6 + y * (1.0 / 24 + y * (1.0 / 120 + y * (
        1.0 / 720 + y * (1.0 / 5040 + y * (1.0 / 40320 + y * (1.0 / 362880 + y * (1.0 / 3628800))))))))))
    p = p * p
    p = p * p
    p = p * p
    return p * p


#: The sampled-sound engine moves ``SHIFT |u_j|^2`` (at each sample's start) from the cubic into the exact linear
#: part: the cubic's Jacobian has the rates ``w (3|u|^2 - s)`` and ``w (|u|^2 - s)``, at most ``w max(s, 3 X - s)``
#: for ``|u|^2`` in [0, X]; s = 1.5 |u|^2 makes that 1.5 w X instead of 3 w X once |u|^2 has reached X (at an
#: onset, u ~ 0 under a loud input, it stays 3 w X) (docs/numerics.md Sec. 4.7).
SHIFT = 1.5


@njit(cache=True, nogil=True, inline="always")
def oscillator_rate(x2, drive2, mu, w, detune):
    """The fastest non-exact rate of an oscillator of CF ``w`` with ``|u|^2 = x2`` driven by ``|F|^2 = drive2``,
    with ``SHIFT x2`` in its exact linear part: ``detune + w (|mu| + max(s, 3 X - s))``, ``s = SHIFT x2``, X the
    larger of ``|u|^2``, ``|F|^(2/3)`` (the cube root of ``|F|^2``, from above) and mu."""
    return rate_from_root(x2, cube_root_above(drive2), mu, w, detune)


@njit(cache=True, nogil=True, inline="always")
def rate_from_root(x2, root, mu, w, detune):
    """``oscillator_rate`` given ``root``, the cube root of ``|F|^2`` (from above): one root serves every
    oscillator driven by the same input."""
    s = SHIFT * x2
    X = max(x2, root, mu)
    return detune + w * (abs(mu) + max(s, 3.0 * X - s))


@njit(cache=True, nogil=True)
def step_level(rate, fs, c_h, counts):
    """The level of a sample whose rate is ``rate``: the fewest steps ``counts[l]`` with ``h rate <= c_h``, at
    most the last."""
    level = 0
    while level < counts.size - 1 and rate / (fs * counts[level]) > c_h:
        level += 1
    return level


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def interpolate(m2, window, weights, Fr, Fi):
    """The input at the ``m2`` half steps of a sample into ``Fr + i Fi``: band-limited interpolation of ``window``,
    the input samples around it, by ``weights`` (half steps x taps): one dot product over the taps per half step,
    in real arithmetic, reassociated so that it vectorises (1.3-2x the loop over half steps it replaces; the sums
    differ from an in-order sum by rounding only)."""
    for k in range(m2):
        w = weights[k]
        sr = 0.0
        si = 0.0
        for t in range(window.size):
            x = window[t]
            sr += x.real * w[t]
            si += x.imag * w[t]
        Fr[k] = sr
        Fi[k] = si


@njit(cache=True, nogil=True)
def plan_sample(rate, fs, c_h, counts, window, weights, Fr, Fi):
    """``step_level`` of the sample and the input at its half steps (``interpolate`` by ``weights[level]``)."""
    level = step_level(rate, fs, c_h, counts)
    interpolate(2 * counts[level], window, weights[level], Fr, Fi)
    return level


@njit(cache=True, nogil=True, inline="always")
def end_of_sample(acc, slot, tally, power, lengths):
    """After a sample's ``|z_j|^2`` went into ``acc`` (oscillator j's at ``acc[slot[j]]``): count it, and once the
    open block holds ``lengths[tally[1]]`` samples move its sums to ``power[tally[1]]`` and clear them (``tally``:
    samples in the open block, blocks written; the blocks' lengths follow the output grid, equal for a rate that
    divides the sample rate, 44 or 45 samples for 1 kHz at 44.1 kHz)."""
    tally[0] += 1
    if tally[0] == lengths[tally[1]]:
        for j in range(slot.size):
            power[tally[1], j] = acc[slot[j]]
        acc[:] = 0.0
        tally[0] = 0
        tally[1] += 1


@njit(cache=True, nogil=True)
def integrate_sampled(u, cf, mu, kappa, feeds, abuf, n_taps, counts, weights, E_levels, fs, c_h, detune, out, used,
                      lengths, skip, power, acc, tally, sigma, seed, g0):
    """Integrate the chain (lab frame, in place on ``u``) through ``R = abuf.size - n_taps + 1`` input samples.

    Sample r takes ``m = counts[l]`` steps of ``h = 1 / (m fs)``, the smallest of ``counts`` (increasing) with
    ``h Lambda <= c_h`` for the rate at its start, ``Lambda = max_j oscillator_rate`` =
    ``detune_j + w_j (|mu_j| + max(s_j, 3 X_j - s_j))``, ``s_j = SHIFT |u_j|^2``, ``X_j`` the larger of ``|u_j|^2``
    and ``|F_j|^(2/3)`` (and of mu_j > 0), at most ``counts[-1]`` (the declared peak):
    the step follows the state, so chunking cannot change it. Its input samples are ``abuf[r : r + n_taps]``,
    ``t_r`` being the time of ``abuf[r + n_taps / 2 - 1]``: the input at ``t_r + k h / 2`` is their product with
    ``weights[l][k]`` (band-limited interpolation); ``E_levels[l]`` holds ``exp(w_j (mu_j + i) h / 2)``, to which
    each sample adds the shift ``SHIFT |u_j|^2`` of its start (``lawson_rk4``). The state at each ``t_r`` goes to
    ``out[r]`` (``lengths`` empty), or its ``|u_j|^2`` is summed over blocks of ``lengths`` samples
    from ``r = skip`` on (``end_of_sample``: the full-rate response never goes through memory); the steps taken go to
    ``used[r]``. With ``sigma`` (levels x N; empty: no noise) each step ends with the noise of its linear part,
    ``sigma[l, j] (n1 + i n2)``, the normals of ``gaussian_pair(seed, g0 + r, step, j)`` (docs/numerics.md
    Sec. 4.9). Returns the first sample whose steps made a state non-finite, or -1."""
    N = cf.size
    s1 = np.empty(N, dtype=np.complex128)
    s2 = np.empty(N, dtype=np.complex128)
    s3 = np.empty(N, dtype=np.complex128)
    s4 = np.empty(N, dtype=np.complex128)
    Q = n_taps // 2
    Fr = np.empty(weights.shape[1])
    Fi = np.empty(weights.shape[1])
    shift = np.empty(N)
    E = np.empty(N, dtype=np.complex128)
    E2 = np.empty(N, dtype=np.complex128)
    slot = np.arange(N)  # acc in oscillator order
    for r in range(abuf.size - n_taps + 1):
        if lengths.size == 0:
            out[r, :] = u
        elif r >= skip:
            for j in range(N):
                acc[j] += u[j].real * u[j].real + u[j].imag * u[j].imag
            end_of_sample(acc, slot, tally, power, lengths)
        centre = abs(abuf[r + Q - 1])  # the input at t_r
        rate = 0.0
        for j in range(N):
            x2 = u[j].real * u[j].real + u[j].imag * u[j].imag
            if feeds[j] < 0:
                drive2 = centre * centre
            else:
                v = u[feeds[j]]
                drive2 = kappa * kappa * (v.real * v.real + v.imag * v.imag)
            shift[j] = SHIFT * x2
            rate = max(rate, oscillator_rate(x2, drive2, mu[j], cf[j], detune[j]))
        level = plan_sample(rate, fs, c_h, counts, abuf[r : r + n_taps], weights, Fr, Fi)
        m = counts[level]
        h = 1.0 / (m * fs)
        for j in range(N):  # e^{w (mu + i - shift) h / 2} (w shift h / 2 <= c_h / 2 by the step rule)
            E[j] = E_levels[level, j] * exp_decay(0.5 * h * cf[j] * shift[j])
            E2[j] = E[j] * E[j]
        for s in range(m):
            fa = complex(Fr[2 * s], Fi[2 * s])
            fb = complex(Fr[2 * s + 1], Fi[2 * s + 1])
            fc = complex(Fr[2 * s + 2], Fi[2 * s + 2]) if s < m - 1 else abuf[r + Q]  # the input at t_{r+1}
            if not chain_rk4(u, E, E2, h, cf, kappa, feeds, fa, fb, fc, s1, s2, s3, s4, shift):
                return r
            if sigma.size:
                for j in range(N):
                    if sigma[level, j] > 0:
                        n1, n2 = gaussian_pair(seed, g0 + r, s, j)
                        u[j] += sigma[level, j] * complex(n1, n2)
        used[r] = m
    return -1


def chain_step(cf: np.ndarray, mu: np.ndarray, nu: np.ndarray, amp: np.ndarray, w_ref: float, c_h: float) -> float:
    """Fixed step for ``integrate_chain``: ``c_h`` over the fastest non-exact rate of the whole chain."""
    fsum = float(np.sum(np.abs(amp)))
    X = fsum ** (2.0 / 3.0)
    detune = np.max(np.abs(np.subtract.outer(w_ref + np.asarray(nu), cf))) if len(nu) else float(np.max(cf))
    rate = detune + float(np.max(cf * (np.abs(mu) + 3.0 * X)))
    return c_h / rate
