"""Steady-state responses of the chain as labelled ``xarray.Dataset`` s: dispatch to a solver.

``steady_state(cochlea, stimulus, method)`` picks one:

* ``"hb"`` — harmonic balance (``solvers.harmonic_balance``), exact to ~1e-14 for one or two tones;
* ``"time"`` — the compiled time-domain engine (``solvers.time_domain``; three or more tones:
  ``solvers.quasi_periodic``);
* ``"auto"`` — harmonic balance for one or two tones, the time domain otherwise.

A two-tone response ``z_j(t) = e^{i w_p t} sum_n c_{j,n} e^{i n D t}``, ``D = w_s - w_p``, is returned with its
whole spectrum: dimension ``component`` (n) with frequency ``w_p + n D``; n = 0 is the probe (A_j = |c_0|,
paper Fig. 3A), n = 1 the suppressor (B_j = |c_1|, Fig. 3B), n = -1 the distortion product 2 w_p - w_s
(docs/numerics.md Sec. 2).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from . import dataset
from .errors import InputError, NotConvergedError, SelfOscillationError
from .model import Cochlea
from .solvers import hb_chain
from .solvers.coefficients import floquet_bound
from .status import OK, TIME_BUDGET, UNSTABLE, VERIFY_FAILED
from .status import summary as status_summary
from .stimulus import Tones, TwoTone
from .units import HZ, RAD_S

METHODS = ("auto", "hb", "time")
STABILITY = {"none": 0, "bound": 1, "hill": 2}
#: Largest number of harmonics harmonic balance may use per oscillator (default of ``max_harmonics``).
HB_MAX_HARMONICS = 256
#: The budget with which the protocols solve again the points that fail at HB_MAX_HARMONICS (loud, nearly equal
#: tones: the paper chain's 100 dB probe beside an equal suppressor needs 512, at 110 dB 768).
HB_RETRY_HARMONICS = 1024
HB_MIN_HARMONICS = 4
#: Harmonics kept in the output of the time-domain engine.
TD_HARMONICS = 16
#: Default simulated-time budget per oscillator of the time domain, s.
TD_MAX_TIME_S = 30.0
PATHS = {"hb": "harmonic balance", "time": "the two-tone time domain",
         "quasi": "the time domain for three or more tones",
         "unlocked": "the time domain above the bifurcation (two tones and the emissions)"}
_STABILITY_TEXT = {"bound": "contraction bound -w_j(|mu_j| + min|u_j|^2)", "hill": "Hill-matrix Floquet exponents",
                   "none": "not computed"}


@dataclass(frozen=True)
class Options:
    """Solver settings of one ``steady_state`` call (validated; see :func:`steady_state`)."""

    path: str  # "hb", "time" or "quasi"
    rtol: float
    stability: str
    max_time_s: float
    k_min: int
    k_max: int
    verify_harmonics: bool
    verify_step: bool

    def attrs(self) -> dict:
        out = {"method": "hb" if self.path == "hb" else "time", "solver": PATHS[self.path], "rtol": self.rtol,
               "stability": _STABILITY_TEXT[self.stability], "verify_harmonics": int(self.verify_harmonics),
               "verify_step": int(self.verify_step)}
        if self.path == "hb":
            out.update(method_long="harmonic balance (Newton, exact Jacobian; solves to ~1e-14 whatever rtol)",
                       min_harmonics=self.k_min, max_harmonics=self.k_max)
        else:
            out.update(method_long="time domain (Lawson RK4, " + {
                "time": "oscillator by oscillator, DFT over whole periods)",
                "quasi": "whole chain, Blackman-Harris demodulation)",
                "unlocked": "whole chain, sin^6-windowed DFT over whole beat periods, emissions off the lattice)"}[
                    self.path], max_time_s=self.max_time_s)
        return out


def require_quiescent(cochlea: Cochlea) -> None:
    """Raise :class:`SelfOscillationError` if any mu_j > 0 (no periodic steady state exists)."""
    if cochlea.self_oscillating:
        bad = ", ".join(str(j) for j in cochlea.oscillator[cochlea.mu > 0])
        raise SelfOscillationError(
            f"mu > 0 at oscillator(s) {bad}: the oscillators self-oscillate, and this needs one steady state "
            "per point (use mu <= 0; entrained states: steady_state with method='hb'; emissions: spontaneous, "
            "entrainment, emission_suppression)"
        )


def _above_bifurcation(cochlea: Cochlea, opts: Options) -> Options:
    """With mu > 0 somewhere two tones take harmonic balance with the Hill matrix's exponents (the contraction
    bound needs mu <= 0), a state found unstable being ``unstable`` (another, stable one may exist: harmonic
    balance finds one periodic state from its start, not all) and the sections below it
    ``input_not_converged`` (docs/numerics.md Sec. 2.6); or, with ``method="time"``, the whole chain's
    quasi-periodic response with its emissions (``solvers.unlocked_two_tone``, Sec. 2.8), whose state is the one
    the integration settles on (no stability to compute)."""
    if not cochlea.self_oscillating:
        return opts
    if opts.path == "time":
        if opts.verify_step:
            raise InputError("verify_step: does not apply to the time domain above the bifurcation (mu > 0: the "
                             "whole chain is integrated, not each oscillator to a periodic state); leave it out")
        return replace(opts, path="unlocked", stability="none")
    if opts.path != "hb":
        bad = ", ".join(str(j) for j in cochlea.oscillator[cochlea.mu > 0])
        raise SelfOscillationError(
            f"mu > 0 at oscillator(s) {bad}: three or more tones need every mu_j <= 0 (two tones: method='hb' for "
            "the entrained states, method='time' for the quasi-periodic response with its emissions)")
    return replace(opts, stability="hill" if opts.stability == "bound" else opts.stability)


def _options(stimulus, method: str, rtol: float, stability: str, max_time_s, max_harmonics, min_harmonics,
             verify_harmonics: bool, verify_step: bool) -> Options:
    """Validate every option against the path it would take; an option that cannot apply is an error."""
    method = str(method).lower()
    if method not in METHODS:
        raise InputError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    if not (np.isfinite(rtol) and 1e-13 <= rtol <= 1e-2):
        raise InputError(f"rtol: must lie in [1e-13, 1e-2], got {rtol!r}")
    if stability not in STABILITY:
        raise InputError(f"stability: must be one of {', '.join(STABILITY)}, got {stability!r}")
    if not isinstance(stimulus, TwoTone | Tones):
        raise InputError(f"stimulus: need TwoTone or Tones, got {type(stimulus).__name__}")
    many = isinstance(stimulus, Tones) and stimulus.n_tones > 2
    if many and method == "hb":
        raise InputError("method 'hb' handles one or two tones; use method='time' for more")
    path = "quasi" if many else ("time" if method == "time" else "hb")
    where = PATHS[path]
    inapplicable = {
        "hb": {"max_time_s": max_time_s is not None, "verify_step": verify_step},
        "time": {"max_harmonics": max_harmonics is not None, "min_harmonics": min_harmonics is not None,
                 "verify_harmonics": verify_harmonics, "stability='hill'": stability == "hill"},
        "quasi": {"max_harmonics": max_harmonics is not None, "min_harmonics": min_harmonics is not None,
                  "verify_harmonics": verify_harmonics, "verify_step": verify_step,
                  "stability='hill'": stability == "hill"},
    }[path]
    for name, given in inapplicable.items():
        if given:
            raise InputError(f"{name}: does not apply to {where} (method={method!r}); leave it out")
    max_time_s = TD_MAX_TIME_S if max_time_s is None else max_time_s
    if not (np.isfinite(max_time_s) and max_time_s > 0):
        raise InputError(f"max_time_s: must be finite and positive, got {max_time_s!r}")
    k_min = HB_MIN_HARMONICS if min_harmonics is None else min_harmonics
    k_max = HB_MAX_HARMONICS if max_harmonics is None else max_harmonics
    if int(k_min) != k_min or int(k_max) != k_max or not (1 <= int(k_min) <= int(k_max) <= 1024):
        raise InputError("min_harmonics/max_harmonics: need integers with 1 <= min_harmonics <= max_harmonics <= "
                         f"1024, got {min_harmonics!r} and {max_harmonics!r}")
    return Options(path, float(rtol), stability, float(max_time_s), int(k_min), int(k_max), bool(verify_harmonics),
                   bool(verify_step))


def steady_state(
    cochlea: Cochlea,
    stimulus: TwoTone | Tones,
    method: str = "auto",
    rtol: float = 1e-6,
    *,
    stability: str = "bound",
    strict: bool = True,
    max_time_s: float | None = None,
    max_harmonics: int | None = None,
    min_harmonics: int | None = None,
    verify_harmonics: bool = False,
    verify_step: bool = False,
    progress: bool | Callable[[int, int], None] = False,
) -> xr.Dataset:
    """Steady-state response of ``cochlea`` (paper Eq. 1) to ``stimulus``.

    Parameters
    ----------
    method : ``"auto"``, ``"hb"`` or ``"time"`` (any case).
    rtol : relative tolerance of the time domain (its step and steady-state test). Harmonic balance always
        solves to ~1e-14 and records ``rtol`` only.
    stability : ``"bound"`` (default) reports the rigorous contraction bound ``-w_j (|mu_j| + min_t |u_j|^2)`` on
        the Floquet exponents' real parts (any method), ``"hill"`` the largest real part of the exponents from
        the Hill matrix (harmonic balance only), ``"none"`` skips it. Either gives ``stable``.
    strict : raise :class:`NotConvergedError` (carrying the full dataset) if any point did not converge
        or is unstable; with ``strict=False`` such points are returned flagged (``status``, ``converged``).
    max_time_s : simulated-time budget per oscillator of the time domain (default 30 s; time domain only).
    min_harmonics, max_harmonics : range of K harmonic balance may use (default 4..256; it starts at
        the input's own extent, but at no more than 16 harmonics (within that range), and raises K to the extent
        the out-of-band estimate gives until that estimate is below 1e-15 of the largest coefficient).
    verify_harmonics : harmonic balance: solve every point again with twice the harmonics and report the
        largest change of any coefficient (``doubling_change``, relative to the oscillator's largest);
        points that change by more than 1e-10 get status ``verify_failed``.
    verify_step : two-tone time domain: carry each converged oscillator on at half the step until steady again
        and report the relative change of the probe and suppressor components (``step_change``, an estimate of
        their discretisation error at the original step); the finer result is returned, and points whose
        estimate exceeds ``rtol`` get status ``verify_failed``.
    progress : ``True`` shows a rich progress bar; a callable ``progress(done, total)`` is called instead
        (harmonic balance: oscillators; time domain: (point, oscillator) solves; three or more tones: simulated
        seconds).

    With mu_j > 0 somewhere (docs/numerics.md Secs. 2.6-2.8), harmonic balance gives the entrained (periodic)
    states with the Hill matrix's stability, and ``method="time"`` the response the whole chain settles on,
    quasi-periodic where the tones do not entrain an emission: the lattice as ``spectrum`` and, over ``source``
    (the sections with mu > 0), ``locked``, ``emission_hz`` and ``emission_amplitude``. Three or more tones
    raise :class:`SelfOscillationError` there.

    An option that does not apply to the path taken raises :class:`InputError` naming it.
    Returns, for two tones, a Dataset with ``probe_amplitude`` and ``suppressor_amplitude`` (A_j, B_j), their
    complex values ``probe``/``suppressor``, the ``spectrum`` over ``component``, ``probe_alone`` and
    ``suppression_db`` (20 log10 A_j / A_j,alone), ``status`` and the same diagnostics for every method.
    For :class:`Tones`: ``response``/``amplitude`` over ``tone``, ``status`` and the diagnostics.
    """
    opts = _options(stimulus, method, rtol, stability, max_time_s, max_harmonics, min_harmonics, verify_harmonics,
                    verify_step)
    opts = _above_bifurcation(cochlea, opts)
    with _progress(progress, {"hb": "harmonic balance (oscillators)", "time": "time-domain steady states",
                              "quasi": "time domain (simulated s)", "unlocked": "time domain (points)"}[opts.path]
                   ) as report:
        if opts.path == "quasi":
            return _finish(_tones_quasi(cochlea, stimulus, opts, report), strict)
        if isinstance(stimulus, Tones):
            return _finish(_tones_via_two_tone(cochlea, stimulus, opts, report), strict)
        wp = stimulus.probe_frequency(cochlea)
        ratio, f, g = stimulus.grid()
        solved = solve_two_tone(cochlea, np.full(ratio.shape, wp), (ratio - 1.0) * wp, f, g, opts, report)
    ds = dataset.two_tone(cochlea, stimulus, wp, solved, opts.attrs())
    if cochlea.self_oscillating:
        ds = dataset.emissions(ds, cochlea, stimulus, solved)
    return _finish(ds, strict)


class _progress:
    """Context manager giving a ``report(done, total)`` callable (or None) for the ``progress`` argument."""

    def __init__(self, progress, label: str) -> None:
        self._progress, self._label, self._bar = progress, label, None

    def __enter__(self) -> Callable[[float, float], None] | None:
        if self._progress is True:
            from rich.progress import Progress

            self._bar = Progress(transient=True)
            self._bar.start()
            task = self._bar.add_task(self._label, total=None)
            return lambda done, total: self._bar.update(task, completed=done, total=total)
        return self._progress if callable(self._progress) else None

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()


def search_stability(cochlea: Cochlea) -> str:
    """The stability check a protocol that does not report it still needs: ``"none"`` when every mu_j < 0 (every
    state is then the unique, globally attracting one, docs/numerics.md Sec. 3.5), else the contraction bound,
    which marks the states it cannot prove stable (mu_j = 0) ``unstable``."""
    return "none" if bool(np.all(cochlea.mu < 0)) else "bound"


def solve_points(cochlea: Cochlea, wp: np.ndarray, D: np.ndarray, f: np.ndarray, g: np.ndarray,
                 method: str = "hb", stability: str = "bound", components: ArrayLike | None = None,
                 max_harmonics: int | None = None, retry_harmonics: int | None = None) -> dict:
    """Two-tone steady states at arbitrary points (1-D ``wp``, ``D = w_s - w_p``, complex ``f``, ``g``), not a
    grid: for protocols that search (root finding over level and frequency at once). The arrays of
    :func:`solve_two_tone`, per (point, oscillator); ``stability="none"`` skips the contraction bound (a search
    whose intermediate points are not reported). With ``components`` (harmonic numbers n; harmonic balance)
    ``spectrum`` holds only those, (point, oscillator, len(components)), and a large grid never holds every
    oscillator's full spectrum at once. ``max_harmonics``: harmonic balance's budget (default 256, at most 1024);
    ``retry_harmonics``: the points at which some oscillator failed are solved again with that budget (loud,
    nearly equal tones need more than 256 harmonics; ``components`` required, so that the rows merge)."""
    require_quiescent(cochlea)
    opts = _options(TwoTone(0.0, 0.0, 2.0), method, 1e-6, stability, None, max_harmonics, None, False, False)
    if components is not None:
        comps = np.asarray(components)
        if opts.path != "hb" or comps.ndim != 1 or comps.size == 0 or comps.dtype.kind not in "iu":
            raise InputError("components: need a 1-D list of integer harmonic numbers, and harmonic balance "
                             "(method='hb') to select them")
    arrays = [np.ravel(np.asarray(v)) for v in (wp, D, f, g)]
    comps = None if components is None else np.asarray(components, dtype=np.int64)
    out = solve_two_tone(cochlea, *(a.astype(float) for a in arrays[:2]), *arrays[2:], opts, components=comps)
    bad = np.flatnonzero((out["status"] != OK).any(axis=1))
    if retry_harmonics is not None and comps is not None and bad.size and int(retry_harmonics) > opts.k_max:
        B = out["status"].shape[0]
        again = solve_points(cochlea, *(np.broadcast_to(a, (B,))[bad] for a in arrays), method, stability, comps,
                             int(retry_harmonics))
        for key, value in out.items():
            if isinstance(value, np.ndarray) and value.shape[:1] == (B,):
                value[bad] = again[key]
        out["K"] = max(out["K"], again["K"])
    return out


def solve_two_tone(cochlea: Cochlea, wp: np.ndarray, D: np.ndarray, f: np.ndarray, g: np.ndarray, opts: Options,
                   progress: Callable[[int, int], None] | None = None, components: np.ndarray | None = None) -> dict:
    """Solve every point of the flattened grid (1-D ``wp, D, f, g``); returns the arrays of
    :func:`dataset.two_tone`, shaped (point, oscillator[, component])."""
    cf, mu, kappa = cochlea.cf_rad_s, cochlea.mu, cochlea.coupling
    f, g = f.astype(complex), g.astype(complex)
    if opts.path == "hb":
        coef, k_used, resid, iters, status, tail, floq = hb_chain.solve(cf, mu, kappa, wp, D, f, g, opts.k_min,
                                                                        opts.k_max, STABILITY[opts.stability],
                                                                        progress, feeds=cochlea.feeds,
                                                                        components=components)
        K = (coef.shape[-1] - 1) // 2 if components is None else int(k_used.max(initial=opts.k_min))
        out = {"spectrum": coef, "n_harmonics": k_used, "residual": resid, "iterations": iters, "truncation": tail,
               "status": status, "K": K}
        if opts.stability != "none":
            out["floquet_max_real"] = floq
            if cochlea.self_oscillating:
                dataset.mark_unstable(out, cochlea.feeds)
        if opts.verify_harmonics:
            k2 = max(2 * K, opts.k_min)
            if k2 > 1024:  # cannot double: no verdict rather than a comparison of K with itself
                out["doubling_change"] = np.full(status.shape, np.nan)
            else:
                big = hb_chain.solve(cf, mu, kappa, wp, D, f, g, k2, k2, 0, feeds=cochlea.feeds)[0]
                big = big[..., k2 - K : k2 + K + 1]
                scale = np.maximum(np.abs(coef).max(axis=-1), 1e-300)
                out["doubling_change"] = np.abs(big - coef).max(axis=-1) / scale
            out["status"] = np.where((status == OK) & ~(out["doubling_change"] <= 1e-10), VERIFY_FAILED, status)
    elif opts.path == "unlocked":
        from .solvers import unlocked_two_tone as ut

        out = ut.solve_points(cochlea.cf_rad_s, cochlea.mu, kappa, cochlea.feeds, wp, D, f, g, TD_HARMONICS,
                              opts.rtol, opts.max_time_s, progress)
    else:
        from .solvers import time_domain as td  # numba: imported (and compiled) only when the time domain runs

        steps = td.two_tone_work(cochlea.cf_rad_s, cochlea.mu, wp, D, f, g, opts.rtol, td.step_size_constant(opts.rtol),
                                 opts.max_time_s)
        if steps > td.WORK_WARN_STEPS and progress is None:
            warnings.warn(f"time domain: about {steps:.2g} integration steps ahead (a minute or more; estimated "
                          "from each oscillator's transient and fastest rate); pass progress=True for a bar, a "
                          "smaller max_time_s, or method='hb' (exact, no time steps)", UserWarning, stacklevel=4)
        coef, status, change, sim_t, steps, step_change, k_res = td.td_two_tone(
            cf, mu, kappa, wp, D, f, g, opts.rtol / 2.0, td.step_size_constant(opts.rtol), opts.max_time_s,
            TD_HARMONICS, 16, opts.verify_step, progress=progress, feeds=cochlea.feeds)
        out = {"spectrum": coef, "status": status, "change": change, "simulated_time_s": sim_t, "n_steps": steps,
               "n_harmonics": k_res, "K": TD_HARMONICS}
        if opts.stability != "none":  # the contraction bound from the time domain's own coefficients
            floq = np.full(status.shape, np.nan)
            for j in range(cochlea.n):
                good = np.isfinite(coef[:, j]).all(axis=1)
                floq[good, j] = floquet_bound(coef[good, j], cf[j], mu[j])
            out["floquet_max_real"] = floq
        if opts.verify_step:
            out["step_change"] = step_change
    dataset.mark_unstable(out)
    return out


def _grid_label(ds: xr.Dataset, dims: tuple, mask: np.ndarray) -> str:
    first = np.argwhere(mask)[0]
    return ", ".join(f"{d}={ds[d].values[i]:g}" for d, i in zip(dims, first, strict=True))


def _finish(ds: xr.Dataset, strict: bool) -> xr.Dataset:
    """Summarise the status variable into ``attrs['problems']``; raise if ``strict`` and anything failed."""
    status = ds["status"]
    bad = status.values != 0
    if bad.any():
        problem = (f"{ds.attrs['solver']} failed at {int(bad.sum())} of {bad.size} (point, oscillator) pairs "
                   f"({status_summary(status.values)}), first at {_grid_label(ds, status.dims, bad)}")
        budget = status.values == TIME_BUDGET
        if budget.any() and "sup_ratio" in ds.coords and ds.attrs.get("solver") != PATHS["unlocked"]:
            beat = 2 * np.pi / np.abs(ds.sup_rad_s.values - float(ds.probe_rad_s))
            if np.max(beat) > ds.attrs.get("max_time_s", np.inf):
                problem += (f"; the beat period 2 pi/|w_s - w_p| = {np.max(beat):.4g} s exceeds the simulated-time "
                            f"budget max_time_s = {ds.attrs['max_time_s']:g} s: use method='hb' (no such limit) or a "
                            "larger max_time_s")
        if budget.any() and ds.attrs.get("solver") == PATHS["unlocked"]:
            problem += ("; a quasi-periodic state needs windows that resolve each emission beside the lattice, "
                        "longer where a line of the emission's torus nearly meets a lattice line (docs/numerics.md "
                        "Sec. 2.8): a larger max_time_s")
        if (status.values == UNSTABLE).any() and "mu" in ds.coords and bool((ds.mu > 0).any()):
            problem += ("; harmonic balance's periodic state is unstable there (the tones may not entrain the "
                        "emission): method='time' gives the response the chain settles on")
        ds.attrs["problems"] = problem
        if strict:
            raise NotConvergedError(problem + "; see the dataset's status variable", dataset=ds)
    else:
        ds.attrs["problems"] = "none"
    return ds


def _tones_via_two_tone(cochlea: Cochlea, stim: Tones, opts: Options, progress) -> xr.Dataset:
    """One or two tones through the two-tone solvers; result over ``tone`` (and the spectrum over component)."""
    a = stim.complex_amplitudes()
    w = stim.freq_rad_s
    wp = float(w[0])
    D = float(w[1] - w[0]) if stim.n_tones == 2 else wp  # any D: a single tone has only n = 0
    g = a[1] if stim.n_tones == 2 else 0j
    solved = solve_two_tone(cochlea, np.array([wp]), np.array([D]), np.array([a[0]]), np.array([g]), opts, progress)
    K = solved["K"]
    spec = solved["spectrum"].reshape(cochlea.n, 2 * K + 1)
    ds = dataset.tones(cochlea, stim, spec[:, K : K + stim.n_tones].T, solved, opts.attrs())
    n = np.arange(-K, K + 1)
    ds["spectrum"] = (("oscillator", "component"), spec, {"long_name": "complex amplitude c_{j,n} at w_0 + n "
                                                          "(w_1 - w_0)", "units": ds.response.attrs["units"]})
    return ds.assign_coords(component=("component", n),
                            component_rad_s=("component", wp + D * n, {"units": RAD_S}),
                            component_hz=("component", (wp + D * n) / (2 * np.pi), {"units": HZ}))


def _tones_quasi(cochlea: Cochlea, stim: Tones, opts: Options, progress) -> xr.Dataset:
    from .solvers import quasi_periodic as qp

    res = qp.solve(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, stim.freq_rad_s, stim.complex_amplitudes(),
                   opts.rtol, opts.max_time_s, progress, feeds=cochlea.feeds)
    N = cochlea.n
    solved = {"status": res.status, "change": np.full(N, res.change), "simulated_time_s": np.full(N,
              res.simulated_time_s), "n_steps": np.full(N, res.n_steps)}
    if opts.stability != "none":
        solved["floquet_max_real"] = res.floquet_bound
    dataset.mark_unstable(solved)
    ds = dataset.tones(cochlea, stim, res.response, solved, opts.attrs())
    ds.attrs.update(tolerance_reached=res.change, step_s=res.step_s,
                    demodulation=f"Blackman-Harris window over the last {res.window_s:.4g} s")
    return ds
