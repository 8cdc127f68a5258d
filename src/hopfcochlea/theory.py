"""The paper's two-oscillator theory (Sec. IV, Eqs. 3-23, Figs. 4-6; docs/numerics.md Sec. 6).

Two-mode ansatz. An oscillator of CF ``w_c`` driven by ``f e^{i w_p t} + g e^{i w_s t}`` is assumed to
respond as ``z = A e^{i w_p t} + B e^{i w_s t}`` (Eq. 5 / Eqs. 13-14). Keeping only those two frequencies of
``|z|^2 z`` (``(|A|^2 + 2|B|^2) A`` and ``(|B|^2 + 2|A|^2) B``) gives, with ``d_p = 1 - w_p / w_c`` and
``d_s = 1 - w_s / w_c``,

    A^2 [ (|mu| + A^2 + 2 B^2)^2 + d_p^2 ] = f^2,     B^2 [ (|mu| + B^2 + 2 A^2)^2 + d_s^2 ] = g^2,     (TM)

which are Eqs. 6-7 at ``w_c = w_p`` and Eqs. 15-16, 18-19 for the two oscillators of the HSS model. ``two_mode``
solves (TM) without further approximation (``solvers.two_mode``: A^2 is the unique root of a cubic for
given B^2, then every root of the remaining scalar equation for B^2 is bracketed and bisected).

Paper's approximations:

* LSS (Fig. 4A, r < 1): the probe oscillator receives f, g directly; the detuning dominates the suppressor
  equation, ``B = g / |1 - r|`` (Eq. 8), and ``A (|mu| + 2 B^2 + A^2) = f`` (Eq. 9).
* HSS (Fig. 4B, r > 1): the suppressor first meets its own CF: ``B_sup^3 = g`` (Eq. 17). The probe passes that
  oscillator far below its CF, ``A_sup = f / |1 - 1/r|`` (the same dominant-detuning step as Eq. 8, which keeps
  f_probe independent of g as the paper's slope argument does). With ``f_probe = A_sup``, ``g_probe = B_sup``:
  ``B_probe = g^(1/3) / |1 - r|`` (Eq. 22) and ``A (|mu| + 2 B_probe^2 + A^2) = f_probe`` (Eq. 23).

Asymptotic slopes: A ~ B^-2 at high level, so LSS A ~ g^-2 and HSS A ~ g^-2/3; against the 20 log10 level
axis that is -1 and -1/3 dB/dB in the paper's 10 log10 convention, -2 and -2/3 in amplitude dB (20 log10).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from .errors import InputError
from .solvers.cubic import cubic_root
from .solvers.two_mode import two_mode_array
from .units import AMPLITUDE_UNITS, LEVEL_UNITS, db_factor, db_spl_to_amplitude

#: Asymptotic slopes of 10 log10 A_probe vs suppressor level implied by the approximations (paper convention).
THEORY_SLOPES = {"LSS": -1.0, "HSS": -1.0 / 3.0}


def two_mode(f: ArrayLike, g: ArrayLike, w_p: float, w_s: float, w_c: float, mu: float) -> tuple[np.ndarray, ...]:
    """Exact solution of the two-mode equations (TM) for an oscillator of CF ``w_c``.

    Returns moduli ``(A, B, n_solutions)`` broadcast over ``f`` and ``g``; ``n_solutions > 1`` flags the
    (multi-valued) cases, where the lowest-B branch is returned.
    """
    if mu > 0:
        raise InputError("mu > 0: the two-mode equations describe a driven, quiescent oscillator (mu <= 0)")
    fb, gb = np.broadcast_arrays(np.asarray(f, float), np.asarray(g, float))
    X, Y, n = two_mode_array(np.ascontiguousarray(fb.ravel()), np.ascontiguousarray(gb.ravel()),
                             1.0 - w_p / w_c, 1.0 - w_s / w_c, float(mu))
    A, B, n = np.sqrt(X).reshape(fb.shape), np.sqrt(Y).reshape(fb.shape), n.reshape(fb.shape)
    return A, B, n


def single_oscillator(probe_db: ArrayLike, sup_db: ArrayLike, sup_ratio: float, cf_over_probe: float = 1.0,
                      mu: float = -0.05) -> xr.Dataset:
    """Exact two-mode response of one oscillator (paper Eqs. 5-7; CF = ``cf_over_probe`` x w_p) to the
    probe and suppressor on the grid ``probe_db x sup_db``: ``A``, ``B`` and ``n_solutions``."""
    lp = np.atleast_1d(np.asarray(probe_db, float))
    ls = np.atleast_1d(np.asarray(sup_db, float))
    if not (np.all(np.isfinite(lp)) and np.all(np.isfinite(ls))):
        raise InputError("probe_db, sup_db: levels must be finite")
    if not np.isfinite(sup_ratio) or sup_ratio <= 0 or not np.isfinite(cf_over_probe) or cf_over_probe <= 0:
        raise InputError("sup_ratio, cf_over_probe: need finite positive frequency ratios")
    f, g = np.meshgrid(db_spl_to_amplitude(lp), db_spl_to_amplitude(ls), indexing="ij")
    A, B, n = two_mode(f, g, 1.0, sup_ratio, cf_over_probe, mu)
    units = AMPLITUDE_UNITS
    dims = ("probe_db", "sup_db")
    return xr.Dataset(
        {"A": (dims, A, {"long_name": "probe response (two-mode ansatz, exact)", "units": units}),
         "B": (dims, B, {"long_name": "suppressor response (two-mode ansatz, exact)", "units": units}),
         "n_solutions": (dims, n, {"long_name": "real solutions of the two-mode equations"})},
        coords={"probe_db": ("probe_db", lp, {"units": LEVEL_UNITS}), "sup_db": ("sup_db", ls, {"units": LEVEL_UNITS})},
        attrs={"sup_ratio": float(sup_ratio), "cf_over_probe": float(cf_over_probe), "mu": float(mu),
               "model": "one Stuart-Landau oscillator, two-mode ansatz (Ouchi & Nakao Eqs. 5-7)"},
    )


def _probe_cubic(f: np.ndarray, b: np.ndarray, mu: float) -> np.ndarray:
    """Positive root A of ``A (|mu| + 2 b^2 + A^2) = f`` (Eqs. 9 and 23)."""
    return np.sqrt(cubic_root(-mu + 2.0 * b * b, 0.0, f * f))


def lss_approximation(f: ArrayLike, g: ArrayLike, ratio: float, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """Paper Eqs. 8-9: ``B = g / |1 - r|``, ``A (|mu| + 2 B^2 + A^2) = f``. Returns (A, B)."""
    f, g = np.broadcast_arrays(np.asarray(f, float), np.asarray(g, float))
    B = g / abs(1.0 - ratio)
    return _probe_cubic(f, B, mu), B


def hss_approximation(f: ArrayLike, g: ArrayLike, ratio: float, mu: float) -> dict[str, np.ndarray]:
    """Paper Eqs. 17, 22, 23 with ``f_probe = A_sup = f / |1 - 1/r|`` and ``g_probe = B_sup = g^(1/3)``."""
    f, g = np.broadcast_arrays(np.asarray(f, float), np.asarray(g, float))
    b_sup = np.cbrt(g)
    a_sup = f / abs(1.0 - 1.0 / ratio)
    b_probe = b_sup / abs(1.0 - ratio)
    return {"A_sup": a_sup, "B_sup": b_sup, "A": _probe_cubic(a_sup, b_probe, mu), "B": b_probe}


def probe_response(probe_db: float, sup_db: ArrayLike, sup_ratio: float, mu: float = -0.05) -> xr.Dataset:
    """Two-oscillator model of Fig. 4 for one ratio: the probe-place amplitudes vs suppressor level.

    Variables ``probe_exact``/``sup_exact`` (exact two-mode solution: one oscillator for LSS, the
    CF_sup -> CF_probe pair for HSS), ``probe_approx``/``sup_approx`` (the paper's LSS or HSS form), and for
    HSS the CF_sup oscillator's ``sup_osc_probe``/``sup_osc_sup``. Frequencies are in units of w_p.
    """
    ratio = float(sup_ratio)
    if not np.isfinite(ratio) or ratio <= 0 or ratio == 1.0:
        raise InputError(f"sup_ratio: need a positive ratio other than 1, got {ratio!r}")
    if not np.isfinite(probe_db):
        raise InputError(f"probe_db: must be finite, got {probe_db!r}")
    if not np.isfinite(mu) or mu > 0:
        raise InputError(f"mu: the theory needs a finite mu <= 0, got {mu!r}")
    lev = np.atleast_1d(np.asarray(sup_db, float))
    if not np.all(np.isfinite(lev)):
        raise InputError("sup_db: levels must be finite")
    f = float(db_spl_to_amplitude(probe_db))
    g = np.asarray(db_spl_to_amplitude(lev), float)
    data = {}
    if ratio < 1:
        side, approx = "LSS", "Eqs. 8-9"
        A, B, n = two_mode(f, g, 1.0, ratio, 1.0, mu)
        a_ap, b_ap = lss_approximation(f, g, ratio, mu)
    else:
        side, approx = "HSS", "Eqs. 17, 22-23"
        a_sup, b_sup, n1 = two_mode(f, g, 1.0, ratio, ratio, mu)  # CF_sup oscillator
        A, B, n2 = two_mode(a_sup, b_sup, 1.0, ratio, 1.0, mu)  # CF_probe oscillator fed by it
        n = np.maximum(n1, n2)
        h = hss_approximation(f, g, ratio, mu)
        a_ap, b_ap = h["A"], h["B"]
        data["sup_osc_probe"] = ("sup_db", a_sup, {"long_name": "A_sup (exact two-mode)"})
        data["sup_osc_sup"] = ("sup_db", b_sup, {"long_name": "B_sup (exact two-mode)"})
        data["sup_osc_sup_approx"] = ("sup_db", h["B_sup"], {"long_name": "B_sup = g^(1/3) (Eq. 17)"})
    units = AMPLITUDE_UNITS
    data.update({
        "probe_exact": ("sup_db", A, {"long_name": "A_probe, exact two-mode solution", "units": units}),
        "sup_exact": ("sup_db", B, {"long_name": "B_probe, exact two-mode solution", "units": units}),
        "probe_approx": ("sup_db", a_ap, {"long_name": f"A_probe, paper approximation ({approx})", "units": units}),
        "sup_approx": ("sup_db", b_ap, {"long_name": f"B_probe, paper approximation ({approx})", "units": units}),
        "n_solutions": ("sup_db", n, {"long_name": "real solutions of the two-mode equations"}),
    })
    return xr.Dataset(data, coords={"sup_db": ("sup_db", lev, {"units": LEVEL_UNITS})},
                      attrs={"sup_ratio": ratio, "side": side, "approximation": approx, "probe_db": probe_db, "mu": mu,
                             "model": "two-oscillator reduction, Ouchi & Nakao Sec. IV"})


def fit_slope_db(levels: np.ndarray, values_db: np.ndarray, lo: float, hi: float) -> dict:
    """Least-squares slope (dB/dB) of ``values_db`` against the level over lo <= level <= hi (finite values only).

    Returns ``{"slope", "n_points", "range": [first, last level fitted]}``; fewer than two points raise
    :class:`InputError` naming the range.
    """
    levels, values_db = np.asarray(levels, float), np.asarray(values_db, float)
    m = (levels >= lo - 1e-9) & (levels <= hi + 1e-9) & np.isfinite(values_db)
    if m.sum() < 2:
        raise InputError(f"slope fit: fewer than two levels in [{lo:g}, {hi:g}] dB SPL")
    used = levels[m]
    return {"slope": float(np.polyfit(used, values_db[m], 1)[0]), "n_points": int(m.sum()),
            "range": [float(used.min()), float(used.max())]}


def fit_slope(levels: np.ndarray, amplitude: np.ndarray, lo: float, hi: float, convention: str = "paper") -> dict:
    """:func:`fit_slope_db` of ``10 log10 A`` (paper) or ``20 log10 A`` (amplitude) over [lo, hi]."""
    with np.errstate(divide="ignore"):
        return fit_slope_db(levels, db_factor(convention) * np.log10(amplitude), lo, hi)


def asymptotic_slope(ds: xr.Dataset, var: str = "probe_approx", span_db: float = 20.0) -> dict:
    """Slope of ``var`` over the top ``span_db`` of the levels, in both conventions, with the range and the
    number of levels fitted."""
    lev = ds.sup_db.values
    hi = float(lev.max())
    lo = max(float(lev.min()), hi - span_db)
    a = ds[var].values
    paper = fit_slope(lev, a, lo, hi, "paper")
    return {"paper": paper["slope"], "amplitude": fit_slope(lev, a, lo, hi, "amplitude")["slope"],
            "range": paper["range"], "n_points": paper["n_points"]}
