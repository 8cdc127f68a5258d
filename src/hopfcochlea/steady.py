"""Steady-state responses of the chain as labelled ``xarray.Dataset`` s.

``steady_state(cochlea, stimulus, method)`` picks a solver:

* ``"hb"`` — harmonic balance (``solvers.harmonic_balance``), exact to ~1e-13 for one or two tones;
* ``"time"`` — the compiled time-domain engine (``solvers.time_domain``), any number of tones;
* ``"auto"`` — harmonic balance for one or two tones, the time domain otherwise.

A two-tone response ``z_j(t) = e^{i w_p t} sum_n c_{j,n} e^{i n D t}``, ``D = w_s - w_p``, is returned with its
whole spectrum: dimension ``component`` (n) with frequency ``w_p + n D``; n = 0 is the probe (A_j = |c_0|,
paper Fig. 3A), n = 1 the suppressor (B_j = |c_1|, Fig. 3B), n = -1 the distortion product 2 w_p - w_s.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr

from .errors import NotConvergedError, SelfOscillationError
from .model import Cochlea
from .solvers import harmonic_balance as hb
from .solvers import time_domain as td
from .stimulus import GRID_DIMS, Tones, TwoTone

AMPLITUDE_UNITS = "input amplitude units (0 dB SPL = 1e-4)"
METHODS = ("auto", "hb", "time")
STABILITY = {"none": 0, "bound": 1, "hill": 2}
#: Largest number of harmonics harmonic balance may use per oscillator.
HB_MAX_HARMONICS = 256
#: Harmonics kept by the time-domain engine.
TD_HARMONICS = 16
#: Leakage of Blackman-Harris demodulation over 64-bin windows, relative to an oscillator's largest
#: component (measured 4e-8..1e-7 on the paper chain).
DEMOD_LEAK = 1e-7


@dataclass(frozen=True)
class _Options:
    """Solver settings of one ``steady_state`` call."""

    method: str
    rtol: float
    stability: str
    max_time_s: float
    k_min: int
    k_max: int
    verify_harmonics: bool
    verify_step: bool = False
    progress: Callable[[int, int], None] | None = None


def _check(cochlea: Cochlea, method: str, rtol: float) -> None:
    if method not in METHODS:
        raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    if not (np.isfinite(rtol) and 1e-13 <= rtol <= 1e-2):
        raise ValueError(f"rtol: must lie in [1e-13, 1e-2], got {rtol!r}")
    require_quiescent(cochlea)


def require_quiescent(cochlea: Cochlea) -> None:
    """Raise :class:`SelfOscillationError` if any mu_j > 0 (no periodic steady state exists)."""
    if cochlea.self_oscillating:
        bad = ", ".join(str(j) for j in cochlea.oscillator[cochlea.mu > 0])
        raise SelfOscillationError(
            f"mu > 0 at oscillator(s) {bad}: the oscillators self-oscillate, so no periodic steady state "
            "exists to report (use mu <= 0)"
        )


def steady_state(
    cochlea: Cochlea,
    stimulus: TwoTone | Tones,
    method: str = "auto",
    rtol: float = 1e-6,
    *,
    stability: str = "bound",
    strict: bool = True,
    max_time_s: float = 30.0,
    max_harmonics: int = HB_MAX_HARMONICS,
    min_harmonics: int = 4,
    verify_harmonics: bool = False,
    verify_step: bool = False,
    progress: bool | Callable[[int, int], None] = False,
) -> xr.Dataset:
    """Steady-state response of ``cochlea`` (paper Eq. 1) to ``stimulus``.

    Parameters
    ----------
    method : ``"auto"``, ``"hb"`` or ``"time"``.
    rtol : relative tolerance. Harmonic balance always solves to ~1e-13; the time domain chooses its step
        and its steady-state test from ``rtol``.
    stability : for harmonic-balance states, ``"bound"`` (default) reports the rigorous contraction bound
        ``-w_j (|mu_j| + min_t |u_j|^2)`` on the Floquet exponents' real parts, ``"hill"`` the largest real part
        of the exponents from the Hill matrix, ``"none"`` skips it. Either gives ``stable``.
    strict : raise :class:`NotConvergedError` (carrying the full dataset) if any point did not converge
        or is unstable; with ``strict=False`` such points are returned flagged (``converged``, ``stable``).
    max_time_s : simulated-time budget per oscillator of the time-domain engine.
    min_harmonics, max_harmonics : range of K harmonic balance may use (it starts at ``min_harmonics`` and
        doubles K until the out-of-band estimate is below 1e-13 of the largest coefficient).
    verify_harmonics : solve every harmonic-balance point again with twice the harmonics and report the
        largest change of any coefficient (``doubling_change``, relative to the oscillator's largest);
        points that change by more than 1e-10 are marked not converged.
    verify_step : time domain: carry each converged oscillator on at half the step until steady again and
        report the relative change of the probe and suppressor components (``step_change``, an estimate of
        their discretisation error at the original step); the finer result is returned, and points whose
        estimate exceeds ``rtol`` are marked not converged.
    progress : ``True`` shows a rich progress bar over the time-domain grid; a callable ``progress(done,
        total)`` is called instead (harmonic balance is a single fast call and reports nothing).

    Returns a Dataset with ``probe_amplitude`` and ``suppressor_amplitude`` (A_j, B_j), their complex values
    ``probe``/``suppressor``, the ``spectrum`` over ``component``, ``converged`` and diagnostics.
    For :class:`Tones` with three or more tones: ``response``/``amplitude`` over ``tone``.
    """
    _check(cochlea, method, rtol)
    if stability not in STABILITY:
        raise ValueError(f"stability: must be one of {', '.join(STABILITY)}, got {stability!r}")
    if not (np.isfinite(max_time_s) and max_time_s > 0):
        raise ValueError(f"max_time_s: must be finite and positive, got {max_time_s!r}")
    if not (1 <= int(min_harmonics) <= int(max_harmonics) <= 1024):
        raise ValueError("min_harmonics/max_harmonics: need 1 <= min_harmonics <= max_harmonics <= 1024")
    if isinstance(stimulus, Tones) and stimulus.n_tones > 2:
        if method == "hb":
            raise ValueError("method 'hb' handles one or two tones; use method='time' for more")
        return _tones_time(cochlea, stimulus, rtol, strict, max_time_s)
    if not isinstance(stimulus, TwoTone | Tones):
        raise TypeError(f"stimulus: need TwoTone or Tones, got {type(stimulus).__name__}")
    opts = _Options("time" if method == "time" else "hb", float(rtol), stability, float(max_time_s),
                    int(min_harmonics), int(max_harmonics), bool(verify_harmonics), bool(verify_step))
    if isinstance(stimulus, Tones):
        return _tones_via_two_tone(cochlea, stimulus, opts, strict)
    wp = stimulus.probe_frequency(cochlea)
    ratio, f, g = stimulus.grid()
    shape = stimulus.grid_shape()
    if progress is True and opts.method == "time":
        from rich.progress import Progress

        with Progress(transient=True) as bar:
            task = bar.add_task("time-domain steady states", total=ratio.size)
            opts = replace(opts, progress=lambda done, total: bar.update(task, completed=done))
            solved = _solve_two_tone(cochlea, np.full(ratio.shape, wp), (ratio - 1.0) * wp, f, g, shape, opts)
    else:
        if callable(progress):
            opts = replace(opts, progress=progress)
        solved = _solve_two_tone(cochlea, np.full(ratio.shape, wp), (ratio - 1.0) * wp, f, g, shape, opts)
    ds = _two_tone_dataset(cochlea, stimulus, wp, shape, solved, rtol)
    return _finish(ds, strict)


def _hb_lines(cochlea: Cochlea, wp, D, f, g, L: int, P: int, k_min: int, k_max: int, stability: int):
    return hb.solve_lines(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, wp.reshape(L, P), D.reshape(L, P),
                          f.reshape(L, P).astype(complex), g.reshape(L, P).astype(complex), k_min, k_max,
                          1e-14, 1e-13, 60, stability)


def _solve_two_tone(cochlea, wp, D, f, g, shape, opts: _Options) -> dict:
    """Solve on the flattened grid (C order, ``shape`` = (sup_ratio, probe_db, sup_db)). Continuation runs
    along the fastest axis that has more than one point (sup_db, or probe_db when sup_db is a scalar);
    the other axes are independent lines."""
    total = int(np.prod(shape))
    P = next((int(n) for n in reversed(shape) if n > 1), 1)
    L = total // P
    if opts.method == "hb":
        coef, k_used, resid, iters, status, tail, floq = _hb_lines(cochlea, wp, D, f, g, L, P, opts.k_min,
                                                                   opts.k_max, STABILITY[opts.stability])
        kmax = int(k_used.max())
        Kc = opts.k_max
        coef = coef[..., Kc - kmax : Kc + kmax + 1]
        out = {
            "spectrum": coef, "n_harmonics": k_used, "residual": resid, "iterations": iters,
            "truncation": tail, "status": status, "converged": status == hb.OK, "K": kmax,
            "stability": {"bound": "contraction bound -w_j(|mu_j| + min|u_j|^2)",
                          "hill": "Hill-matrix Floquet exponents", "none": "not computed"}[opts.stability],
        }
        if opts.stability != "none":
            out["floquet_max_real"] = floq
            out["stable"] = floq < 0
        if opts.verify_harmonics:
            k2 = min(max(2 * kmax, opts.k_min), 1024)
            big = _hb_lines(cochlea, wp, D, f, g, L, P, k2, k2, 0)[0]
            big = big[..., k2 - kmax : k2 + kmax + 1]
            scale = np.maximum(np.abs(coef).max(axis=-1), 1e-300)
            out["doubling_change"] = np.abs(big - coef).max(axis=-1) / scale
            out["converged"] = out["converged"] & (out["doubling_change"] <= 1e-10)
    else:
        wp, D, f, g = wp.ravel(), D.ravel(), f.ravel().astype(complex), g.ravel().astype(complex)
        parts = []
        # chunks of a few points per core: one kernel call each, so a progress bar can follow long sweeps
        chunk = max(1, 4 * (os.cpu_count() or 1))
        for start in range(0, wp.size, chunk):
            sl = slice(start, start + chunk)
            parts.append(td.td_two_tone(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, wp[sl], D[sl], f[sl], g[sl],
                                        opts.rtol / 2.0, td.step_size_constant(opts.rtol), opts.max_time_s,
                                        TD_HARMONICS, 16, opts.verify_step))
            if opts.progress is not None:
                opts.progress(min(start + chunk, wp.size), wp.size)
        coef, conv, change, sim_t, steps, step_change = (np.concatenate(a) for a in zip(*parts, strict=True))
        out = {
            "spectrum": coef.reshape(L, P, *coef.shape[1:]), "converged": conv.reshape(L, P, -1),
            "change": change.reshape(L, P, -1), "simulated_time_s": sim_t.reshape(L, P, -1),
            "n_steps": steps.reshape(L, P, -1), "K": TD_HARMONICS,
        }
        if opts.verify_step:
            out["step_change"] = step_change.reshape(L, P, -1)
            # the estimate bounds the coarse solution; the finer one returned is ~16x better
            out["converged"] = out["converged"] & (out["step_change"] <= opts.rtol)
    return out


_VAR_ATTRS = {
    "spectrum": ("complex amplitude c_{j,n} of the component at w_p + n (w_s - w_p)", AMPLITUDE_UNITS),
    "probe": ("complex response at the probe frequency, c_{j,0}", AMPLITUDE_UNITS),
    "suppressor": ("complex response at the suppressor frequency, c_{j,1}", AMPLITUDE_UNITS),
    "probe_amplitude": ("A_j = |c_{j,0}|, response to the probe (paper Fig. 3A)", AMPLITUDE_UNITS),
    "suppressor_amplitude": ("B_j = |c_{j,1}|, response to the suppressor (paper Fig. 3B)", AMPLITUDE_UNITS),
    "converged": ("solver reached its tolerance at this oscillator", "1"),
    "n_harmonics": ("harmonics K used by harmonic balance (components -K..K)", "1"),
    "residual": ("max |R_n| of the harmonic-balance equations (Eq. 1 / w_j)", AMPLITUDE_UNITS),
    "iterations": ("Newton iterations", "1"),
    "truncation": ("out-of-band correction estimate relative to the largest coefficient", "1"),
    "floquet_max_real": ("largest real part of the Floquet exponents (or its upper bound, see attrs)", "1/s"),
    "stable": ("all Floquet exponents have negative real part", "1"),
    "doubling_change": ("largest coefficient change from K to 2K harmonics, relative to the largest", "1"),
    "change": ("relative change between the last two demodulation windows", "1"),
    "step_change": ("relative change of c_0, c_1 from halving the time step (discretisation error estimate)",
                    "1"),
    "simulated_time_s": ("simulated time until steady state", "s"),
    "n_steps": ("time steps taken", "1"),
}


def _two_tone_dataset(cochlea, stimulus: TwoTone, wp: float, shape, solved: dict, rtol: float) -> xr.Dataset:
    N = cochlea.n
    K = solved["K"]
    # axes given as arrays become dimensions; scalar axes stay scalar coordinates
    keep = stimulus.array_dims()
    grid = tuple(size for name, size in zip(GRID_DIMS, shape, strict=True) if name in keep)
    dims = (*keep, "oscillator")
    spec = solved["spectrum"].reshape(*grid, N, 2 * K + 1)
    probe = spec[..., K]
    sup = spec[..., K + 1]
    data = {"spectrum": ((*dims, "component"), spec), "probe": (dims, probe), "suppressor": (dims, sup),
            "probe_amplitude": (dims, np.abs(probe)), "suppressor_amplitude": (dims, np.abs(sup))}
    for name in ("converged", "n_harmonics", "residual", "iterations", "truncation", "floquet_max_real", "stable",
                 "doubling_change", "change", "step_change", "simulated_time_s", "n_steps"):
        if name in solved:
            data[name] = (dims, np.asarray(solved[name]).reshape(*grid, N))
    axes = stimulus.axes()
    n = np.arange(-K, K + 1)
    ratio = axes["sup_ratio"]
    rdim = ("sup_ratio",) if ratio.ndim else ()
    coords = {
        "sup_ratio": (rdim, ratio, {"long_name": "suppressor / probe frequency ratio w_s / w_p", "units": "1"}),
        "probe_db": (("probe_db",) if axes["probe_db"].ndim else (), axes["probe_db"],
                     {"long_name": "probe level", "units": "dB SPL"}),
        "sup_db": (("sup_db",) if axes["sup_db"].ndim else (), axes["sup_db"],
                   {"long_name": "suppressor level", "units": "dB SPL"}),
        "oscillator": ("oscillator", cochlea.oscillator, {"long_name": "oscillator j (1 = base)", "units": "1"}),
        "cf_rad_s": ("oscillator", cochlea.cf_rad_s, {"long_name": "characteristic frequency w_j", "units": "rad/s"}),
        "component": ("component", n, {"long_name": "intermodulation index n (frequency w_p + n (w_s - w_p))",
                                       "units": "1"}),
        "component_rad_s": ((*rdim, "component"), wp + np.multiply.outer((ratio - 1.0) * wp, n),
                            {"long_name": "frequency of component n", "units": "rad/s"}),
        "sup_rad_s": (rdim, ratio * wp, {"long_name": "suppressor frequency w_s", "units": "rad/s"}),
        "probe_rad_s": ((), wp, {"long_name": "probe frequency w_p", "units": "rad/s"}),
    }
    variables = {}
    for name, (d, v) in data.items():
        long_name, units = _VAR_ATTRS.get(name, ("", ""))
        variables[name] = xr.Variable(d, v, {"long_name": long_name, "units": units})
    ds = xr.Dataset(variables, coords={k: xr.Variable(d, v, a) for k, (d, v, a) in coords.items()})
    method = "hb" if "n_harmonics" in solved else "time"
    ds.attrs.update(cochlea.attrs())
    ds.attrs.update(
        method=method,
        method_long="harmonic balance (Newton, exact Jacobian)" if method == "hb" else
        "time domain (Lawson RK4, oscillator by oscillator, DFT over whole periods)",
        rtol=rtol,
        frame="rotating with the probe: z_j = exp(i w_p t) sum_n c_n exp(i n (w_s - w_p) t)",
        stability=solved.get("stability", "none"),
        probe_phase_rad=stimulus.probe_phase_rad,
        sup_phase_rad=stimulus.sup_phase_rad,
    )
    conv = np.asarray(solved["converged"]).ravel()
    err = np.asarray(solved["truncation"] if method == "hb" else solved["change"], dtype=float).ravel()
    ds.attrs["tolerance_reached"] = float(np.max(err[conv], initial=0.0)) if method == "hb" else \
        float(np.max(err, initial=0.0))
    return ds


def _grid_label(ds: xr.Dataset, dims: tuple, mask: np.ndarray) -> str:
    first = np.argwhere(mask)[0]
    return ", ".join(f"{d}={ds[d].values[i]:g}" for d, i in zip(dims, first, strict=True))


def _finish(ds: xr.Dataset, strict: bool) -> xr.Dataset:
    notes = []
    conv = ds["converged"]
    dims, ok = conv.dims, conv.values
    if not ok.all():
        notes.append(f"{ds.attrs['method']} did not converge at {int((~ok).sum())} of {ok.size} "
                     f"(point, oscillator) pairs, first at {_grid_label(ds, dims, ~ok)}")
    if "stable" in ds:
        unstable = ~ds["stable"].transpose(*dims).values & ok
        if unstable.any():
            notes.append(f"the steady state found is unstable (a Floquet exponent has positive real part) at "
                         f"{int(unstable.sum())} (point, oscillator) pairs, first at "
                         f"{_grid_label(ds, dims, unstable)}")
    ds.attrs["problems"] = "; ".join(notes) if notes else "none"
    if notes and strict:
        raise NotConvergedError(notes[0] + "; see the dataset's converged/stable flags", dataset=ds)
    return ds


def _tones_via_two_tone(cochlea, stim: Tones, opts: _Options, strict: bool) -> xr.Dataset:
    """One or two tones through the two-tone solvers; result over ``tone``."""
    a = stim.complex_amplitudes()
    w = stim.freq_rad_s
    wp = float(w[0])
    D = float(w[1] - w[0]) if stim.n_tones == 2 else wp  # any D: a single tone has only n = 0
    g = a[1] if stim.n_tones == 2 else 0j
    solved = _solve_two_tone(cochlea, np.array([wp]), np.array([D]), np.array([a[0]]), np.array([g]), (1, 1), opts)
    K = solved["K"]
    spec = solved["spectrum"].reshape(cochlea.n, 2 * K + 1)
    resp = spec[:, K : K + stim.n_tones].T  # (tone, oscillator)
    data = {"response": (("tone", "oscillator"), resp), "amplitude": (("tone", "oscillator"), np.abs(resp)),
            "spectrum": (("oscillator", "component"), spec)}
    for name in ("converged", "n_harmonics", "residual", "floquet_max_real", "stable", "doubling_change", "change",
                 "step_change", "n_steps"):
        if name in solved:
            data[name] = (("oscillator",), np.asarray(solved[name]).reshape(cochlea.n))
    ds = _tones_dataset(cochlea, stim, data, opts.method, opts.rtol)
    ds = ds.assign_coords(component=("component", np.arange(-K, K + 1)),
                          component_rad_s=("component", wp + D * np.arange(-K, K + 1), {"units": "rad/s"}))
    return _finish(ds, strict)


def _tones_dataset(cochlea, stim: Tones, data: dict, method: str, rtol: float) -> xr.Dataset:
    ds = xr.Dataset(
        {k: (d, v) for k, (d, v) in data.items()},
        coords={
            "tone": np.arange(stim.n_tones),
            "tone_rad_s": ("tone", stim.freq_rad_s, {"units": "rad/s", "long_name": "tone frequency"}),
            "tone_amplitude": ("tone", stim.amplitude, {"units": AMPLITUDE_UNITS}),
            "oscillator": cochlea.oscillator,
            "cf_rad_s": ("oscillator", cochlea.cf_rad_s, {"units": "rad/s"}),
        },
    )
    ds["response"].attrs.update(long_name="complex response of z_j at each tone frequency", units=AMPLITUDE_UNITS)
    ds["amplitude"].attrs.update(long_name="|response|", units=AMPLITUDE_UNITS)
    ds.attrs.update(cochlea.attrs())
    ds.attrs.update(method=method, rtol=rtol)
    return ds


def _tones_time(cochlea: Cochlea, stim: Tones, rtol: float, strict: bool, max_time_s: float) -> xr.Dataset:
    """Three or more tones: the response is quasi-periodic, so the whole chain is integrated and each tone
    demodulated with a Blackman-Harris window; two successive windows must agree to ``rtol``."""
    w = stim.freq_rad_s
    w_ref = 0.5 * (w.min() + w.max())
    nu = w - w_ref
    amp = stim.complex_amplitudes()
    c_h = td.step_size_constant(rtol)
    h = td.chain_step(cochlea.cf_rad_s, cochlea.mu, nu, amp, w_ref, c_h)
    gaps = np.diff(np.sort(w))
    sigma = float(np.min(cochlea.cf_rad_s * np.maximum(np.abs(cochlea.mu), 1e-3)))
    # a window resolves tones 64 bins apart (Blackman-Harris leakage ~DEMOD_LEAK) and outlasts the slowest decay
    window = max(64 * 2 * np.pi / gaps.min(), 4.0 / sigma)
    n_win = int(np.ceil(window / h))
    # record >= 16 samples per period of the fastest rotating-frame tone (and of its intermodulation
    # lattice up to 4x): a coarser record would alias harmonics onto the demodulated bins
    nu_max = max(float(np.max(np.abs(nu))), float(gaps.min()))
    every = max(1, int(np.pi / (16.0 * nu_max * h)))
    n_win = every * int(np.ceil(n_win / every))
    u = np.zeros(cochlea.n, dtype=complex)
    t = 0.0
    prev = None
    change = np.inf
    converged = False
    while t < max_time_s:
        rec = np.empty((n_win // every, cochlea.n), dtype=complex)
        t0 = t
        t = td.integrate_chain(u, cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, w_ref, amp, nu, t0, h, n_win,
                               every, rec)
        times = t0 + every * h * np.arange(rec.shape[0])
        cur = td.demodulate(rec, times, nu)  # (tone, oscillator), rotating frame
        if prev is not None:
            # windowed demodulation leaks ~DEMOD_LEAK of an oscillator's largest component into every bin:
            # changes below twice that are leakage, not transient
            big = np.abs(rec).max(axis=0, keepdims=True)  # the whole response, not only the tones
            excess = np.maximum(np.abs(cur - prev) - 2.0 * DEMOD_LEAK * big, 0.0)
            keep = np.abs(cur) > 1e-9 * big
            change = float(np.max(excess[keep] / np.abs(cur)[keep], initial=0.0))
            if change <= rtol:
                converged = True
                break
        prev = cur
    # demodulated against exp(i nu_k t) with absolute t: the lab-frame complex amplitude at w_k
    data = {"response": (("tone", "oscillator"), cur), "amplitude": (("tone", "oscillator"), np.abs(cur)),
            "converged": (("oscillator",), np.full(cochlea.n, converged))}
    ds = _tones_dataset(cochlea, stim, data, "time", rtol)
    ds.attrs.update(tolerance_reached=change, simulated_time_s=t, step_s=h,
                    demodulation="Blackman-Harris window over the last window of %.4g s" % (n_win * h))
    return _finish(ds, strict)
