"""Two tones above the bifurcation by the time domain: the quasi-periodic response and its emissions
(docs/numerics.md Sec. 2.8).

With mu_q > 0 at some section a state need not be periodic in the probe's frame: where the tones do not entrain
the emission, the response of the whole chain holds the lattice ``w_p + n D`` (``D = w_s - w_p``) and, besides,
each emission's line at ``w_e`` with its intermodulation products ``w_e + n D`` (and weaker ones in the
emission's harmonics). Harmonic balance needs a periodic state; here the whole chain is integrated
(``chain.integrate_chain``, Lawson RK4 in the probe's frame, emitters started on their free cycle ``sqrt(mu_q)``)
and each window is analysed:

* samples at ``P`` per beat period ``2 pi / |D|`` over ``M`` whole beat periods, so that every lattice line lies
  on a bin of the window's DFT; the window ``sin^6(pi t / T)`` is a sum of four cosines, so a line on a bin leaks
  into three bins either side and nowhere else: ``c_n`` is the DFT at bin ``n M`` (divided by the window's sum
  and rotated to t = 0), untouched by the other lattice lines; an off-bin line leaks ~1e-9 of itself 24 bins
  away (its first five derivatives vanish at the ends: side lobes fall 42 dB an octave, where the 4-term
  Blackman-Harris of ``quasi_periodic`` stays near 1e-6 from 20 to 60 bins);
* each emitting section's emission is the largest line at that section within ``BAND`` of its CF, off the
  lattice (more than ``GUARD_BINS`` from every lattice bin) and off the lines of the emissions that reach it
  from sources above (the three strongest there: their combinations with one another and the lattice to third
  order, :func:`_distance`), above ``FLOOR`` of the section's largest response; its frequency is
  refined by maximising the windowed DFT's modulus (``scipy.optimize.minimize_scalar``), its amplitude at every
  section the windowed DFT at that frequency; none above the floor: entrained (``locked``) by the tones or by an
  emission from above;
* below another emitting section a product of the lines above can land in the band: a line there counts as the
  source's own only if its phase is free (:func:`_own_lines`: a kick to the source's state stays);
* each window is twice the last, and at least so long that every emission lies ``SEPARATION_BINS`` bins from
  every lattice line and from the lines of the emissions from above: the transient decays meanwhile, and so
  does the leakage into the lattice of the emissions' torus (the dense set of lines ``m (w_e - w_p) + n D``),
  ~128x with each doubling; two successive windows must agree to ``rtol`` at each oscillator (:func:`_changes`),
  and an oscillator that does is ``ok`` when the budget runs out. The step is the time domain's for ``rtol / 8``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import product

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal.windows import general_cosine

from ..model import downstream
from ..status import NON_FINITE, OK, TIME_BUDGET
from . import time_domain as td
from .chain import chain_step, integrate_chain

#: Lattice bins +-GUARD_BINS around each lattice line are not searched for an emission (the window's main lobe
#: is +-4 bins wide).
GUARD_BINS = 6
#: The window, sin^6 as a cosine sum (docs/numerics.md Sec. 2.8).
WINDOW = (0.3125, 0.46875, 0.1875, 0.03125)
#: The emission lies at least this many bins from every lattice line (leakage 2.2e-9 of it, measured).
SEPARATION_BINS = 24
#: The kicks to a source's state with which :func:`_own_lines` tells its own emission from a slaved line, and the
#: least move of an own line's phase, rad.
KICKS_RAD, OWN_RAD = (1.0, 2.0), 1e-2
#: The shortest window, beat periods.
MIN_PERIODS = 32
#: A section's own emission lies within BAND of its CF (a tone or an emission from above pulls it, by a few %).
BAND = 0.3
#: An off-lattice line counts as an emission above FLOOR of the section's largest response (|u| over the window).
FLOOR = 1e-5
#: Leakage of the torus lines into a lattice bin the window allows, relative to the oscillator's largest response
#: (below ten times this a component is held to the floor, not tested relatively).
LEAK = 1e-9


@dataclass(frozen=True)
class UnlockedResult:
    """One point: the lattice spectrum (oscillator, component n = -K..K) in the probe's frame, the emission of
    each source (its lab-frame frequency and its amplitude at every oscillator, NaN / 0 where locked), the
    status per oscillator and the run's diagnostics."""

    spectrum: np.ndarray
    emission_rad_s: np.ndarray  # (source,)
    emission_amplitude: np.ndarray  # (source, oscillator)
    status: np.ndarray
    change: np.ndarray  # (oscillator,): the last windows' relative change
    simulated_time_s: float
    n_steps: int
    step_s: float
    window_s: float


def _lattice_bins(M: int, P: int, K: int, sign: int) -> np.ndarray:
    return (sign * M * np.arange(-K, K + 1)) % (M * P)


def _distance(freq: np.ndarray, lines: list[float], D: float) -> np.ndarray:
    """Distance of each frequency from the nearest combination ``sum_k m_k nu_k + n D`` of the emissions ``lines``
    (rotating-frame frequencies) and the lattice, n any integer, ``|m_k| <= 2``, ``sum |m_k|`` from 1 to 3: the
    emissions from above, their intermodulation with the tones and with one another."""
    out = np.full(freq.shape, np.inf)
    for m in product(range(-2, 3), repeat=len(lines)):
        if not 1 <= sum(abs(v) for v in m) <= 3:
            continue
        r = np.remainder(freq - float(np.dot(m, lines)), abs(D))
        out = np.minimum(out, np.minimum(r, abs(D) - r))
    return out


def _emission(x: np.ndarray, X: np.ndarray, win: np.ndarray, dt: float, M: int, D: float, floor: float,
              upstream: list[float], band: tuple[float, float]) -> float | None:
    """The rotating-frame frequency of the largest line of one section's samples ``x`` (DFT ``X``) within
    ``band`` (rotating-frame frequencies), off the lattice and off the lines of the emissions ``upstream``
    (:func:`_distance`), refined to the maximum of the windowed DFT's modulus; None if no line rises above
    ``floor``."""
    n = x.size
    k = np.arange(n)
    off = np.abs(((k + M // 2) % M) - M // 2) > GUARD_BINS  # distance to the nearest multiple of M, the lattice
    bin_rad = 2 * np.pi / (n * dt)
    nu = np.where(k < n // 2, k, k - n) * bin_rad
    off &= (nu >= band[0]) & (nu <= band[1])
    if upstream:
        off &= _distance(nu, upstream, D) > GUARD_BINS * bin_rad
    mag = np.abs(X) * off
    best = int(np.argmax(mag))
    if mag[best] <= floor * win.sum():
        return None
    nu0 = (best if best < n // 2 else best - n) * bin_rad
    res = minimize_scalar(lambda nu: -abs(_line(x, win, nu, dt)), bounds=(nu0 - bin_rad, nu0 + bin_rad),
                          method="bounded", options={"xatol": 1e-7 * bin_rad})
    return float(res.x)


def solve(cf: np.ndarray, mu: np.ndarray, kappa: float, feeds: np.ndarray, wp: float, D: float, f: complex,
          g: complex, K: int, rtol: float, max_time_s: float,
          progress: Callable[[float, float], None] | None = None) -> UnlockedResult:
    """Integrate the chain in windows, each twice the last, until two successive ones agree to ``rtol`` at every
    oscillator or the next would pass ``max_time_s`` (then the oscillators that agreed are ``ok``, the others
    ``time_budget``); then the phase test (:func:`_own_lines`) of the lines found at converged sources below
    another emitter."""
    N = cf.size
    sources = np.flatnonzero(mu > 0)
    nu = np.array([0.0, D])
    amp = np.array([f, g], dtype=complex)
    # samples per beat period: the lattice to +-(K + 1) D and each emission (near its CF) with its neighbours
    band = max((K + 1) * abs(D), float(np.max(np.abs(cf[sources] - wp), initial=0.0)) + 4 * abs(D))
    P = 2 * int(np.ceil(1.25 * band / abs(D)))
    T_beat = 2 * np.pi / abs(D)
    dt = T_beat / P
    h_max = chain_step(cf, mu, nu, amp, wp, td.step_size_constant(rtol / 8))  # the step's error below rtol
    every = max(1, int(np.ceil(dt / h_max)))
    h = dt / every
    sign = 1 if D > 0 else -1
    u = np.zeros(N, dtype=complex)
    u[sources] = np.sqrt(mu[sources])  # each emitter on its free limit cycle: no slow growth from rest
    M = MIN_PERIODS
    t, steps = 0.0, 0
    prev = None
    status = np.full(N, TIME_BUDGET, dtype=np.int64)
    spec = np.full((N, 2 * K + 1), np.nan + 0j)
    e_rad = np.full(sources.size, np.nan)
    e_amp = np.full((sources.size, N), np.nan)
    n_lat = np.arange(-K, K + 1)
    below = [downstream(feeds, q) for q in sources]
    chg = np.full(N, np.inf)
    used = M
    while t + M * P * every * h <= max_time_s:
        t0, used = t, M
        rec, t = _window(u, cf, mu, kappa, feeds, wp, amp, nu, t0, h, M, P, every)
        steps += M * P * every
        if rec is None:
            status[:] = NON_FINITE
            t = t0
            break
        win = general_cosine(M * P, WINDOW, sym=False)
        X = np.fft.fft(win[:, None] * rec, axis=0)
        spec = (X[_lattice_bins(M, P, K, sign)] / win.sum()).T * np.exp(-1j * n_lat * D * t0)
        big = np.abs(rec).max(axis=0)  # the whole response, emissions too: the scale of every leakage
        e_rad = np.full(sources.size, np.nan)
        e_amp = np.zeros((sources.size, N))
        need = np.full(sources.size, MIN_PERIODS)
        for i, q in enumerate(sources):
            # an emission that reaches q from above is that source's: q's own is another line, or none
            above = [k for k in range(i) if q in below[k] and np.isfinite(e_rad[k])]
            upstream = [e_rad[k] - wp for k in sorted(above, key=lambda k: -e_amp[k, q])[:3]]
            nu_e = _emission(rec[:, q], X[:, q], win, dt, M, D, FLOOR * big[q], upstream,
                             ((1 - BAND) * cf[q] - wp, (1 + BAND) * cf[q] - wp))
            if nu_e is None:
                continue
            # above the source the emission is exactly absent (the chain feeds forward): not its leakage
            e_amp[i, below[i]] = np.abs(_line(rec[:, below[i]], win, nu_e, dt))
            e_rad[i] = wp + nu_e
            # the emission to the nearest lattice line, and to the upstream emissions' lines
            sep = min(float(np.min(np.abs(nu_e - n_lat * D))), float(_distance(np.array([nu_e]), upstream, D)[0]))
            need[i] = int(np.ceil(SEPARATION_BINS * abs(D) / max(sep, 1e-300)))
        if progress is not None:
            progress(min(t, max_time_s), max_time_s)
        if prev is not None:
            chg = _changes(spec, e_rad, e_amp, prev, big, below)
            for i in range(sources.size):
                if need[i] > M:  # the emission is not yet resolved beside the lattice
                    chg[below[i]] = np.inf
            if np.all(chg <= rtol):
                break
        prev = (spec, e_rad, e_amp)
        # longer windows: the transient decays meanwhile, and the torus lines' leakage into the lattice (lines
        # m (w_e - w_p) + n D, a dense set) falls ~128x with each doubling of the window
        M = max(2 * M, int(need.max(initial=MIN_PERIODS)))
    if (status != NON_FINITE).all():
        status[chg <= rtol] = OK
        steps += _own_lines(u, cf, mu, kappa, feeds, wp, amp, nu, t, h, used, P, every, dt, sources, below, e_rad,
                            e_amp, status)
    return UnlockedResult(spec, e_rad, e_amp, status, chg, t, steps, h, used * P * dt)


def _window(u, cf, mu, kappa, feeds, wp, amp, nu, t0, h, M, P, every):
    """One window of M beat periods from ``t0`` (``u`` carried on in place): its samples and its end time, or
    (None, t0) if the state became non-finite."""
    rec = np.empty((M * P, cf.size), dtype=complex)
    t = integrate_chain(u, cf, mu, kappa, feeds, wp, amp, nu, t0, h, M * P * every, every, rec)
    if not np.isfinite(t):
        return None, t0
    return rec, t0 + M * P * every * h  # the window's end, without the rounding of n additions of h


def _line(rec: np.ndarray, win: np.ndarray, nu: float, dt: float) -> np.ndarray:
    """The windowed DFT of the samples (sample [x section]) at the rotating-frame frequency ``nu``: the line's
    complex amplitude at each section, phase referred to the window's start."""
    phase = np.exp(-1j * nu * dt * np.arange(rec.shape[0]))
    return ((win * phase) @ rec) / win.sum()


def _changes(spec, e_rad, e_amp, prev, big, below) -> np.ndarray:
    """Per oscillator, the relative change from the last window: its lattice components above 10 ``LEAK`` of
    its largest response (after 2 ``LEAK`` of it for leakage), the amplitudes of the emissions there relative
    to that response, their frequencies relatively (inf where an emission appeared or vanished)."""
    p_spec, p_rad, p_amp = prev
    keep = np.abs(spec) > 10 * LEAK * big[:, None]
    excess = np.maximum(np.abs(spec - p_spec) - 2 * LEAK * big[:, None], 0.0)
    chg = np.max(np.where(keep, excess / np.where(keep, np.abs(spec), 1.0), 0.0), axis=1)
    for i, rows in enumerate(below):
        if np.isnan(e_rad[i]) != np.isnan(p_rad[i]):
            chg[rows] = np.inf
        elif not np.isnan(e_rad[i]):
            chg[rows] = np.maximum(chg[rows], np.abs(e_amp[i, rows] - p_amp[i, rows]) / big[rows])
            chg[rows] = np.maximum(chg[rows], abs(e_rad[i] - p_rad[i]) / e_rad[i])
    return chg


def _own_lines(u, cf, mu, kappa, feeds, wp, amp, nu, t, h, M, P, every, dt, sources, below, e_rad, e_amp,
               status) -> int:
    """The phase test of a line found at a source below another emitting source: its own emission's phase is
    free, so a kick to the source's state leaves the line shifted; a line slaved to the emissions and tones above
    it (a product of theirs that lands near its CF) returns to its phase. One more window from the final state,
    and one per kick of ``KICKS_RAD`` per such source; a line whose phase moved by less than ``OWN_RAD`` under
    every kick is not the source's own: the source is entrained (NaN, 0). A free phase moves by an amount that
    depends on the instant kicked (a review saw 0.038 rad for a 1 rad kick of an own line, 0.15 rad for 2 rad),
    hence two kicks and a threshold near 0. Returns the steps taken."""
    todo = [i for i, q in enumerate(sources) if np.isfinite(e_rad[i]) and status[q] == OK
            and any(q in below[k] for k in range(i))]
    if not todo:
        return 0
    win = general_cosine(M * P, WINDOW, sym=False)
    ref, _ = _window(u.copy(), cf, mu, kappa, feeds, wp, amp, nu, t, h, M, P, every)
    if ref is None:
        return M * P * every
    for i in todo:
        q, nu_e = sources[i], e_rad[i] - wp
        a = _line(ref[:, q : q + 1], win, nu_e, dt)[0]
        moved = 0.0
        for kick in KICKS_RAD:
            kicked = u.copy()
            kicked[q] *= np.exp(1j * kick)
            rec, _ = _window(kicked, cf, mu, kappa, feeds, wp, amp, nu, t, h, M, P, every)
            if rec is not None:
                moved = max(moved, abs(np.angle(_line(rec[:, q : q + 1], win, nu_e, dt)[0] / a)))
        if moved < OWN_RAD:
            e_rad[i], e_amp[i] = np.nan, 0.0
    return (len(todo) * len(KICKS_RAD) + 1) * M * P * every


def solve_points(cf: np.ndarray, mu: np.ndarray, kappa: float, feeds: np.ndarray, wp: np.ndarray, D: np.ndarray,
                 f: np.ndarray, g: np.ndarray, K: int, rtol: float, max_time_s: float,
                 progress: Callable[[int, int], None] | None = None) -> dict:
    """:func:`solve` at every point (1-D ``wp, D, f, g``): the arrays of a two-tone result, (point, oscillator
    [, component]), and the emissions, (point, source[, oscillator])."""
    B, N, S = wp.size, cf.size, int(np.sum(mu > 0))
    out = {"spectrum": np.empty((B, N, 2 * K + 1), complex), "status": np.empty((B, N), np.int64),
           "stable": np.empty((B, N), bool),
           "emission_rad_s": np.empty((B, S)), "emission_amplitude": np.empty((B, S, N)), "K": K,
           "change": np.empty((B, N)), "simulated_time_s": np.empty((B, N)), "n_steps": np.empty((B, N), np.int64)}
    for b in range(B):
        r = solve(cf, mu, kappa, feeds, float(wp[b]), float(D[b]), complex(f[b]), complex(g[b]), K, rtol, max_time_s)
        out["spectrum"][b], out["status"][b], out["stable"][b] = r.spectrum, r.status, r.status == OK
        out["emission_rad_s"][b], out["emission_amplitude"][b] = r.emission_rad_s, r.emission_amplitude
        out["change"][b], out["simulated_time_s"][b], out["n_steps"][b] = r.change, r.simulated_time_s, r.n_steps
        if progress is not None:
            progress(b + 1, B)
    return out
