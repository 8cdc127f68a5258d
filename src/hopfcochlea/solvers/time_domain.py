"""Compiled fixed-step time integration of the chain (paper Eq. 1; docs/numerics.md Sec. 4).

Scheme: integrating-factor (Lawson) RK4 in the frame rotating at a reference frequency ``w_r``,
``z_j = e^{i w_r t} u_j``:

    du_j/dt = L_j u_j + w_j ( -|u_j|^2 u_j + F_j(t) e^{-i w_r t} ),    L_j = w_j (mu_j + i) - i w_r,

the stiff linear rotation/decay ``L_j`` is integrated exactly; the step is set by the fastest remaining
time scale (nonlinear rate ``3 w_j |u_j|^2``, forcing and detuning frequencies). Fourth order.

The scheme (``lawson_rk4``) is shared with the whole-chain integrators of ``solvers.chain``. Here:

* ``td_two_tone`` — two-tone steady states. The chain is feed-forward, so oscillator j is integrated
  alone, driven by the *converged periodic output* of oscillator j-1 (in the probe frame the two-tone
  response has period ``2 pi / |w_s - w_p|`` for every ratio). Each oscillator thus runs at its own step
  and for its own settling time (multirate). Steady state is declared when two successive windows,
  each at least ``1 / sigma_j`` long, give Fourier coefficients that agree to ``rtol``; the window
  length uses the contraction bound ``d|delta|/dt <= -w_j (|mu_j| + min|u_j|^2) |delta|`` (min |u_j|^2 taken
  from the previous window and halved), so the remaining transient is below 0.6 of the last change.
  Coefficients are the DFT over the last whole period (exact for the periodic state up to aliasing beyond
  the resolved harmonics).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from ..status import INPUT_NOT_CONVERGED, NON_FINITE, OK, TIME_BUDGET, VERIFY_FAILED
from .coefficients import cores, detuning, mean_field_guess, pad, significant_k, threaded

TWO_PI = 2.0 * np.pi
#: Rounding noise per sqrt(step) of fixed-step integration, relative to the largest component
#: (measured: 1e-15..6e-14 of the largest after 1e3..1e4 steps per window).
ROUNDING_FLOOR = 2e-16
#: Most harmonics the DFT of one period resolves.
DFT_MAX_K = 256


@njit(cache=True, nogil=True)
def _nl(u, w, forcing, shift):
    return w * (forcing - (u.real * u.real + u.imag * u.imag - shift) * u)


@njit(cache=True, nogil=True)
def lawson_rk4(u, E, E2, h, w, f1, f2, f3, f4, shift):
    """One Lawson RK4 step of one oscillator, ``E = e^{L h / 2}``, ``E2 = E^2``, forcings ``f1..f4`` at the four
    stages (t, t + h/2, t + h/2, t + h). ``shift``: a real part ``-w shift`` moved from the cubic into the exact
    linear part (``L = w (mu + i - shift) - i w_r``, the cubic then ``-w (|u|^2 - shift) u``): 0 in the two-tone
    engine here, ``chain.SHIFT |u|^2`` at each sample's start in the sampled-sound engine. Returns the new state
    and the stage states 2-4 (the forcing of the next oscillator of the chain at those stages, over kappa). The
    only place the scheme is written."""
    k1 = _nl(u, w, f1, shift)
    s2 = E * (u + 0.5 * h * k1)
    k2 = _nl(s2, w, f2, shift)
    s3 = E * u + 0.5 * h * k2
    k3 = _nl(s3, w, f3, shift)
    s4 = E2 * u + h * E * k3
    k4 = _nl(s4, w, f4, shift)
    return E2 * u + (h / 6.0) * (E2 * k1 + 2.0 * E * (k2 + k3) + k4), s2, s3, s4


@njit(cache=True, nogil=True)
def _forcing_table(F, D, M):
    """Forcing ``sum_n F_n e^{i n D t}`` at the half steps ``t = m h / 2``, h = T / M, m = 0..2M-1."""
    K = (F.size - 1) // 2
    sgn = 1.0 if D > 0 else -1.0
    tab = np.zeros(2 * M, dtype=np.complex128)
    for i in range(F.size):
        if F[i] == 0:
            continue
        n = i - K
        for m in range(2 * M):
            tab[m] += F[i] * np.exp(1j * sgn * TWO_PI * n * m / (2.0 * M))
    return tab


@njit(cache=True, nogil=True)
def _periods(u, lam, w, tab, M, h, n_periods, samples):
    """Lawson RK4 over whole periods for one oscillator; the last period's M states go to ``samples``."""
    E = np.exp(lam * 0.5 * h)
    E2 = E * E
    xmin = np.inf
    for p in range(n_periods):
        last = p == n_periods - 1
        for m in range(M):
            if last:
                samples[m] = u
                x = u.real * u.real + u.imag * u.imag
                if x < xmin:
                    xmin = x
            fb = tab[2 * m + 1]
            u, _, _, _ = lawson_rk4(u, E, E2, h, w, tab[2 * m], fb, fb, tab[(2 * m + 2) % (2 * M)], 0.0)
    return u, xmin


@njit(cache=True, nogil=True)
def _dft(samples, D, K_cap):
    """Fourier coefficients c_n of one period sampled at M points (rotating frame), |n| <= K with K
    grown until three successive pairs c_{+-n} fall below 1e-15 of the largest (the rounding level of the
    stepping; or K_cap)."""
    M = samples.size
    sgn = 1.0 if D > 0 else -1.0
    c = np.zeros(2 * K_cap + 1, dtype=np.complex128)
    cmax = 0.0
    quiet = 0
    K = 0
    for k in range(K_cap + 1):
        for side in range(2 if k > 0 else 1):
            n = k if side == 0 else -k
            acc = 0j
            rot = np.exp(-1j * sgn * TWO_PI * n / M)
            ph = 1.0 + 0j
            for m in range(M):
                acc += samples[m] * ph
                ph *= rot
                if m % 64 == 63:  # re-anchor the recursive phase against drift
                    ph = np.exp(-1j * sgn * TWO_PI * n * (m + 1) / M)
            c[n + K_cap] = acc / M
            cmax = max(cmax, abs(c[n + K_cap]))
        K = k
        if k > 0 and abs(c[K_cap + k]) <= 1e-15 * cmax and abs(c[K_cap - k]) <= 1e-15 * cmax:
            quiet += 1
            if quiet >= 3:
                break
        else:
            quiet = 0
    return c[K_cap - K : K_cap + K + 1].copy()


@njit(cache=True, nogil=True)
def step_count(F, w, mu, wp, D, c_h, min_steps):
    """Steps per period M (even) so that h Lambda <= c_h, with Lambda the fastest non-exact rate:
    nonlinear ``3 w X`` (X bounds |u|^2: X^3 <= max|F|^2) plus the largest detuning ``|w_p + n D - w|``
    over the input's significant harmonics and one beyond."""
    K = (F.size - 1) // 2
    fsum = 0.0
    fmax = 0.0
    for v in F:
        fsum += abs(v)
        fmax = max(fmax, abs(v))
    n_hi = 0
    for i in range(F.size):
        if abs(F[i]) > 1e-12 * fmax:
            n_hi = max(n_hi, abs(i - K))
    X = fsum ** (2.0 / 3.0)
    rate = 0.0
    for n in range(-n_hi - 1, n_hi + 2):
        rate = max(rate, abs(wp + n * D - w))
    lam_rate = rate + w * (abs(mu) + 3.0 * X)
    T = TWO_PI / abs(D)
    M = int(np.ceil(T * lam_rate / c_h))
    M = max(M, min_steps)
    M += M % 2
    return M


@njit(cache=True, nogil=True)
def _relative_change(c, c_old, noise):
    """Largest ``(|c_n - c_old,n| - noise) / |c_n|`` over the components above 1e-9 of the largest."""
    cmax = 0.0
    for v in c:
        cmax = max(cmax, abs(v))
    Kc = (c.size - 1) // 2
    Ko = (c_old.size - 1) // 2
    change = 0.0
    for i in range(c.size):
        n = i - Kc
        old = c_old[n + Ko] if -Ko <= n <= Ko else 0j
        if abs(c[i]) > 1e-9 * cmax:
            change = max(change, max(abs(c[i] - old) - noise, 0.0) / abs(c[i]))
    return change


@njit(cache=True, nogil=True)
def _settle(u, F, w, mu, wp, D, M, rtol, t, t_end, steps):
    """Integrate whole periods at M steps per period from state ``u`` at time ``t`` until two windows
    agree to ``rtol`` or ``t_end``. Returns (c, status, change, t, steps, u)."""
    T = TWO_PI / abs(D)
    h = T / M
    K_cap = min(M // 2 - 1, DFT_MAX_K)
    tab = _forcing_table(F, D, M)
    lam = w * (mu + 1j) - 1j * wp
    samples = np.empty(M, dtype=np.complex128)
    c_old = np.zeros(1, dtype=np.complex128)
    have_old = False
    xmin = 0.0
    change = np.inf
    while t < t_end:
        sigma = w * (abs(mu) + 0.5 * xmin)  # min |u|^2 of the last window, halved for safety
        n_per = 1 if sigma <= 0 else max(1, int(np.ceil(1.0 / (sigma * T))))
        fit = int(np.floor((t_end - t) / T))  # whole periods left in the budget: the budget is a budget
        if fit < 1:
            break
        n_per = min(n_per, fit)
        u, xmin = _periods(u, lam, w, tab, M, h, n_per, samples)
        if not np.isfinite(u):
            return c_old, NON_FINITE, change, t, steps, u
        t += n_per * T
        steps += n_per * M
        c = _dft(samples, D, K_cap)
        if have_old:
            cmax = 0.0
            for v in c:
                cmax = max(cmax, abs(v))
            # rtol relative on every component above 1e-9 of the largest, up to the rounding noise of
            # fixed-step integration (ROUNDING_FLOOR sqrt(steps) of the largest)
            change = _relative_change(c, c_old, ROUNDING_FLOOR * np.sqrt(n_per * M) * cmax)
            if change <= rtol:
                return c, OK, change, t, steps, u
        c_old = c
        have_old = True
    return c_old, TIME_BUDGET, change, t, steps, u


@njit(cache=True, nogil=True)
def td_oscillator(u, F, w, mu, wp, D, rtol, c_h, max_time, min_steps, verify):
    """Periodic steady state of one oscillator driven by the periodic forcing ``F`` (coefficients), integrated
    from the state ``u`` at t = 0.

    With ``verify`` the converged state is carried on at half the step until steady again; the relative
    change of the probe and suppressor components (``step_change``, ~15/16 of the coarse solution's
    discretisation error for a 4th-order scheme) is returned and the finer coefficients are kept.
    A beat period ``2 pi / |D|`` longer than ``max_time`` is not integrated at all (status time_budget).
    Returns (c over the resolved harmonics, status, last change, simulated time, steps, step_change).
    """
    empty = np.full(1, np.nan + 0j)  # nothing was integrated: no value to report
    if TWO_PI / abs(D) > max_time:
        return empty, TIME_BUDGET, np.inf, 0.0, 0, np.nan
    if not np.isfinite(u):
        return empty, NON_FINITE, np.inf, 0.0, 0, np.nan
    for v in F:
        if not np.isfinite(v):
            return empty, NON_FINITE, np.inf, 0.0, 0, np.nan
    M = step_count(F, w, mu, wp, D, c_h, min_steps)
    c, st, change, t, steps, u = _settle(u, F, w, mu, wp, D, M, rtol, 0.0, max_time, 0)
    step_change = np.nan
    if verify and st == OK:
        c2, st, change, t, steps, u = _settle(u, F, w, mu, wp, D, 2 * M, rtol, t, t + max_time, steps)
        # on the probe and suppressor components (n = 0, 1): higher harmonics, being faster, carry larger
        # relative discretisation errors, and harmonic balance is the tool for them
        step_change = 0.0
        K2, K1 = (c2.size - 1) // 2, (c.size - 1) // 2
        for n in range(2):
            if n <= K1 and n <= K2 and abs(c2[K2 + n]) > 0:
                step_change = max(step_change, abs(c2[K2 + n] - c[K1 + n]) / abs(c2[K2 + n]))
        c = c2
        if st == OK and step_change > rtol:
            st = VERIFY_FAILED
    return c, st, change, t, steps, step_change


@njit(cache=True, nogil=True)
def td_batch(u0, F, w, mu, wp, D, rtol, c_h, max_time, K_out, min_steps, verify):
    """One oscillator at a batch of points (rows of ``F`` (B, 2k+1), starts ``u0`` (B,), ``wp``, ``D`` (B,)).

    Returns coefficients (B, 2 K_out + 1) in the probe frame (K_out = ``DFT_MAX_K``: everything the DFT resolved,
    which the next oscillator is driven by), status, change, simulated time, steps, the half-step change (NaN
    unless ``verify``) and the harmonics resolved, each (B,).
    """
    B = u0.size
    coef = np.zeros((B, 2 * K_out + 1), dtype=np.complex128)
    status = np.zeros(B, dtype=np.int64)
    change = np.zeros(B)
    sim_t = np.zeros(B)
    steps = np.zeros(B, dtype=np.int64)
    step_change = np.zeros(B)
    k_res = np.zeros(B, dtype=np.int64)
    for b in range(B):
        c, st, ch, t, stp, sc = td_oscillator(u0[b], F[b], w, mu, wp[b], D[b], rtol, c_h, max_time, min_steps,
                                              verify)
        Kc = (c.size - 1) // 2
        if c.size == 1 and not np.isfinite(c[0]):  # nothing integrated: no component has a value
            coef[b, :] = np.nan
        for i in range(c.size):
            n = i - Kc
            if -K_out <= n <= K_out:
                coef[b, n + K_out] = c[i]
        status[b], change[b], sim_t[b], steps[b], step_change[b], k_res[b] = st, ch, t, stp, sc, Kc
    return coef, status, change, sim_t, steps, step_change, k_res


def td_two_tone(cf: np.ndarray, mu: np.ndarray, kappa: float, wp: np.ndarray, D: np.ndarray, f: np.ndarray,
                g: np.ndarray, rtol: float, c_h: float, max_time: float, K_out: int, min_steps: int, verify: bool,
                progress: Callable[[int, int], None] | None = None,
                feeds: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """Two-tone steady states at every point (1-D ``wp, D, f, g``), oscillator by oscillator: each driven by the
    converged periodic output of the one before (its harmonics above 1e-16 of the largest), started from the
    mean-field guess of its input (``coefficients.mean_field_guess``, as harmonic balance is), the points of one
    oscillator split over one thread per core (the kernel releases the GIL).

    Returns coefficients (B, N, 2 K_out + 1), status, change, simulated time, steps, half-step change and
    harmonics resolved, each (B, N). Downstream of a failed oscillator the status is ``input_not_converged``.
    ``progress(done, total)`` is called as chunks of points finish, counting (point, oscillator) solves.
    """
    B, N = f.size, cf.size
    feeds = np.arange(-1, N - 1) if feeds is None else feeds
    external = np.zeros((B, 3), dtype=complex)
    external[:, 1], external[:, 2] = f, g
    out = [[] for _ in range(7)]
    forward, solved_ok = [], []  # per oscillator: every resolved harmonic (the next one's input), status ok
    chunk = max(1, min(16, B // (4 * cores())))
    slices = [slice(s, min(s + chunk, B)) for s in range(0, B, chunk)]
    for j in range(N):
        if feeds[j] < 0:
            F, upstream_ok = external, np.ones(B, bool)
        else:
            F, upstream_ok = kappa * forward[feeds[j]], solved_ok[feeds[j]]
        Kf = (F.shape[1] - 1) // 2
        guess, _ = mean_field_guess(F, detuning(Kf, cf[j], mu[j], wp, D))
        u0 = guess.sum(axis=1)  # the guess at t = 0

        def run(sl, j=j, u0=u0, F=F):
            res = td_batch(u0[sl], F[sl], cf[j], mu[j], wp[sl], D[sl], rtol, c_h, max_time, DFT_MAX_K, min_steps,
                           verify)
            # below rounding: dropped, row by row, so that a point's input to the next oscillator does not
            # depend on the points that share its chunk (the chunks follow the core count)
            rk = significant_k(np.nan_to_num(res[0]), 1e-16)
            c = np.where(np.abs(np.arange(-DFT_MAX_K, DFT_MAX_K + 1))[None, :] <= rk[:, None], res[0], 0)
            k = int(np.max(rk, initial=0))
            return (c[:, DFT_MAX_K - k : DFT_MAX_K + k + 1], *res[1:])

        report = None if progress is None else (
            lambda done, total, j=j: progress(j * B + min(done * chunk, B), N * B))
        parts = threaded(run, slices, report)
        k = max((p[0].shape[1] - 1) // 2 for p in parts)
        res = [np.concatenate([pad(p[0], k) for p in parts])] + [np.concatenate([p[m] for p in parts])
                                                                  for m in range(1, 7)]
        res[1] = np.where(upstream_ok, res[1], INPUT_NOT_CONVERGED)
        solved_ok.append(res[1] == OK)
        forward.append(res[0])
        kept = pad(res[0], K_out)
        kept[~np.isfinite(res[0]).all(axis=1)] = np.nan  # a point never integrated has no component at all
        out[0].append(kept)
        for m in range(1, 7):
            out[m].append(res[m])
    return (np.stack(out[0], axis=1), *(np.stack(a, axis=1) for a in out[1:]))


def step_size_constant(rtol: float) -> float:
    """``h Lambda`` for a requested tolerance. RK4's error scales as (h Lambda)^4; measured against
    harmonic balance on the paper chain, h Lambda = 0.1 gives <= 3e-8 relative, so 0.15 (rtol/1e-6)^(1/4)
    keeps the discretisation error near rtol / 10 (tests check it against the exact cascade and HB)."""
    return float(min(0.4, 0.15 * (rtol / 1e-6) ** 0.25))


__all__ = [
    "lawson_rk4",
    "td_two_tone",
    "td_batch",
    "td_oscillator",
    "step_size_constant",
]


#: Time-domain work (integration steps) above which ``steady_state`` says so before it starts.
WORK_WARN_STEPS = 1e9


def two_tone_work(cf: np.ndarray, mu: np.ndarray, wp: np.ndarray, D: np.ndarray, f: np.ndarray, g: np.ndarray,
                  rtol: float, c_h: float, max_time_s: float) -> float:
    """An estimate of the two-tone time domain's integration steps, summed over points and oscillators: each
    oscillator integrates for about ``2T + ln(1 / rtol) / (w_j |mu_j|)`` (its transient's decay; the budget
    where mu_j = 0), at least three beat periods ``T = 2 pi / |D|``, within ``max_time_s``, at ``Lambda / c_h``
    steps per second, ``Lambda`` the fastest rate the step plan resolves: the detuning of either tone from CF
    plus ``w_j (|mu_j| + 3 X)``, ``X = (|f| + |g|)^(2/3)`` bounding |u|^2 (:func:`step_count`)."""
    w, mu = np.asarray(cf)[None, :], np.abs(mu)[None, :]
    T = 2 * np.pi / np.abs(D)[:, None]
    with np.errstate(divide="ignore"):
        settle = np.where(mu > 0, 2 * T + np.log(1.0 / rtol) / (w * mu), max_time_s)
    t = np.minimum(np.maximum(settle, 3 * T), max_time_s)
    X = (np.abs(f) + np.abs(g))[:, None] ** (2.0 / 3.0)
    rate = np.maximum(np.abs(wp[:, None] - w), np.abs(wp[:, None] + D[:, None] - w)) + w * (mu + 3 * X)
    return float(np.sum(t * rate / c_h))
