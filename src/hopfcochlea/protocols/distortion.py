"""Distortion products of two primaries (cf. Robles, Ruggero & Rich 1997 for the basilar membrane), exact.

Primaries ``f1 < f2``: f2 at the CF of ``f2_oscillator``, ``f1 = f2 / (f2/f1)``. Harmonic balance with
``w_p = w1``, ``D = w2 - w1`` gives the steady state ``z_j(t) = e^{i w1 t} sum_n c_{j,n} e^{i n D t}``
(docs/numerics.md Sec. 2), so every intermodulation product is one coefficient:

    (n+1) f1 - n f2  is component -n    (2f1-f2: n = -1),
    (n+1) f2 - n f1  is component n+1   (2f2-f1: n = 2).

The levels form an L1 x L2 grid, or follow a paradigm of L2 (``PARADIGMS``): equal levels, L1 = L2 + 10, or
the "scissors" rule L1 = 0.4 L2 + 39 (Kummer, Janssen & Arnold 1998, J. Acoust. Soc. Am. 103:3431). Growth
slopes are finite differences over the user's level grid (``numpy.gradient``: second-order differences of the
neighbouring levels, one-sided at the ends; dB/dB, amplitude convention), which equal the derivative only where
the grid is fine (use a dense grid, or :func:`hopfcochlea.theory.fit_slope_db` over a stated range). The f2/f1
ratio that maximises 2f1-f2 at the f2 place is found, for each level, by golden-section search between the
neighbours of the grid's best ratio (not read off the grid; an end of the range and its neighbour where the
grid's best is an end).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from ..errors import InputError, reals
from ..model import Cochlea
from ..status import OK, flag_attrs
from ..steady import HB_RETRY_HARMONICS, search_stability, solve_points
from ..units import AMPLITUDE_UNITS, HZ, LEVEL_UNITS, amplitude_to_db_spl, db_spl_to_amplitude

#: L1 as a function of L2 for the common paradigms (dB SPL).
PARADIGMS = {"equal": (1.0, 0.0), "l1=l2+10": (1.0, 10.0), "scissors": (0.4, 39.0)}
#: Highest order n of the products: (n+1)f2-nf1 is component n+1, within the least K (4) harmonic balance keeps.
MAX_ORDERS = 3
#: Width (in log f2/f1, i.e. relative) at which the golden-section search for the best ratio stops.
RATIO_TOLERANCE = 1e-4
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _levels(name: str, value: ArrayLike) -> np.ndarray:
    a = np.atleast_1d(reals(name, value))
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise InputError(f"{name}: need a non-empty list of finite levels (dB SPL)")
    if np.any(np.diff(a) <= 0):
        raise InputError(f"{name}: levels must increase")
    return a


def dp_labels(orders: int) -> tuple[list[str], np.ndarray]:
    """Names and component indices n of the products up to ``orders``: (n+1)f1-nf2 then (n+1)f2-nf1."""
    def name(a: int, x: str, b: int, y: str) -> str:
        return f"{a}{x}-{'' if b == 1 else b}{y}"

    lower = [(name(n + 1, "f1", n, "f2"), -n) for n in range(1, orders + 1)]
    upper = [(name(n + 1, "f2", n, "f1"), n + 1) for n in range(1, orders + 1)]
    labels, comps = zip(*(lower + upper), strict=True)
    return list(labels), np.array(comps)


def _solve(cochlea: Cochlea, w2: float, ratio: np.ndarray, l1: np.ndarray, l2: np.ndarray,
           components: np.ndarray) -> dict:
    """Harmonic balance at the points (equal 1-D arrays of f2/f1, L1, L2), keeping the spectrum's
    ``components`` only; the stability bound only where mu = 0 somewhere (``search_stability``); points that fail
    at 256 harmonics solved again with ``steady.HB_RETRY_HARMONICS``."""
    w1 = w2 / ratio
    return solve_points(cochlea, w1, w2 - w1, np.asarray(db_spl_to_amplitude(l1), complex),
                        np.asarray(db_spl_to_amplitude(l2), complex), stability=search_stability(cochlea),
                        components=components, retry_harmonics=HB_RETRY_HARMONICS)


def _best_ratio(cochlea: Cochlea, w2: float, lo: np.ndarray, hi: np.ndarray, l1: np.ndarray,
                l2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Golden-section maximisation of |2f1-f2| at the last oscillator over log(f2/f1) in [lo, hi], every level
    point at once. Returns the ratio and the DP amplitude there (NaN where the solver failed)."""
    j = cochlea.n - 1

    failed = np.zeros(np.shape(l1), bool)  # a point whose search met a failed solve has no answer

    def dp(x: np.ndarray) -> np.ndarray:
        nonlocal failed
        out = _solve(cochlea, w2, np.exp(x), l1, l2, np.array([-1]))  # 2f1-f2
        good = out["status"][:, j] == OK
        failed = failed | ~good
        return np.where(good, np.abs(out["spectrum"][:, j, 0]), -np.inf)

    a, b = np.log(lo), np.log(hi)
    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    fc, fd = dp(c), dp(d)
    while np.max(b - a) > RATIO_TOLERANCE:
        left = fc >= fd  # the maximum lies in [a, d]
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new = np.where(left, b - _GOLDEN * (b - a), a + _GOLDEN * (b - a))
        fnew = dp(new)
        c, d, fc, fd = (np.where(left, new, d), np.where(left, c, new), np.where(left, fnew, fd),
                        np.where(left, fc, fnew))
    x = 0.5 * (a + b)
    best = dp(x)
    failed = failed | ~np.isfinite(best)
    return np.where(failed, np.nan, np.exp(x)), np.where(failed, np.nan, best)


def arguments(cochlea: Cochlea, f2_oscillator: int, f2_f1: ArrayLike, l1_db: ArrayLike | None,
              l2_db: ArrayLike | None, paradigm: str | None, orders: int) -> tuple:
    """``distortion``'s arguments checked (an ``InputError`` naming the argument) and set out: (ratios, L1, L2,
    level dimensions, their shape, L1 and L2 at every level point). Callers check with it before they commit
    to anything (a folder made, a long solve)."""
    if not 1 <= int(f2_oscillator) <= cochlea.n or int(f2_oscillator) != f2_oscillator:
        raise InputError(f"f2_oscillator: need an integer in 1..{cochlea.n}, got {f2_oscillator!r}")
    cochlea.require_input(int(f2_oscillator), "f2_oscillator")
    r = np.atleast_1d(reals("f2_f1", f2_f1))
    if r.ndim != 1 or r.size == 0 or not np.all(np.isfinite(r)) or np.any(r <= 1.0):
        raise InputError("f2_f1: need finite ratios f2/f1 > 1")
    if np.any(np.diff(r) <= 0):
        raise InputError("f2_f1: ratios must increase")
    if int(orders) != orders or not 1 <= orders <= MAX_ORDERS:
        raise InputError(f"orders: need an integer 1..{MAX_ORDERS}, got {orders!r}")
    default = np.arange(0.0, 81.0, 5.0)
    l2 = _levels("l2_db", default if l2_db is None else l2_db)
    if paradigm is not None and paradigm != "grid":
        if paradigm not in PARADIGMS:
            raise InputError(f"paradigm: must be one of grid, {', '.join(PARADIGMS)}, got {paradigm!r}")
        if l1_db is not None:
            raise InputError(f"l1_db: the paradigm {paradigm!r} sets L1 from L2; leave l1_db out")
        slope, offset = PARADIGMS[paradigm]
        l1 = slope * l2 + offset
        level_dims, level_shape = ("l2_db",), (l2.size,)
        pl1, pl2 = l1, l2
    else:
        l1 = _levels("l1_db", default if l1_db is None else l1_db)
        level_dims, level_shape = ("l1_db", "l2_db"), (l1.size, l2.size)
        g1, g2 = np.meshgrid(l1, l2, indexing="ij")
        pl1, pl2 = g1.ravel(), g2.ravel()
    return r, l1, l2, level_dims, level_shape, pl1, pl2


def distortion(cochlea: Cochlea, f2_oscillator: int = 5, f2_f1: ArrayLike = 1.2, l1_db: ArrayLike | None = None,
               l2_db: ArrayLike | None = None, paradigm: str | None = None, orders: int = 1,
               optimal_ratio: bool = True) -> xr.Dataset:
    """Distortion products (n+1)f1-nf2 and (n+1)f2-nf1, n = 1..``orders``, at every oscillator.

    Parameters
    ----------
    f2_oscillator : 1-based oscillator at whose CF f2 lies (the "f2 place").
    f2_f1 : primary ratio(s) f2/f1 > 1 (scalar or increasing 1-D).
    l1_db, l2_db : primary levels (dB SPL, increasing; default 0..80 in 5 dB steps). With ``paradigm`` give
        ``l2_db`` only: L1 follows from L2 (``PARADIGMS``: "equal", "l1=l2+10", "scissors"; ``"grid"``, as on
        the command line, is the same as None: the L1 x L2 grid).
    optimal_ratio : with three or more ratios, also find the f2/f1 maximising 2f1-f2 at the f2 place at each
        level (``best_f2_f1``; NaN where the maximum is at an end of the ratio range).

    Returns a Dataset over ``f2_f1``, the level dimension(s) (``l1_db``, ``l2_db``; with a paradigm ``l2_db`` only,
    ``l1_db`` a coordinate along it), ``dp`` and ``oscillator``: complex ``dp_response``, ``dp_amplitude``,
    ``dp_db`` (20 log10 |c| / 1e-4: dB re the amplitude of a 0 dB SPL tone), the growth slopes ``slope_l1``,
    ``slope_l2`` (dB/dB; with a paradigm ``slope_paradigm``, along it; finite differences over the level grid,
    not derivatives: ``numpy.gradient`` of ``dp_db`` over the grid), the primaries
    ``f1_amplitude``/``f2_amplitude`` and the solver ``status``.
    """
    paradigm = None if paradigm == "grid" else paradigm
    r, l1, l2, level_dims, level_shape, pl1, pl2 = arguments(cochlea, f2_oscillator, f2_f1, l1_db, l2_db, paradigm,
                                                             orders)
    j2 = int(f2_oscillator)
    w2 = float(cochlea.cf_rad_s[j2 - 1])
    labels, comps = dp_labels(int(orders))
    npts = pl1.size
    rr = np.repeat(r, npts)
    # the products, then the primaries (components 0 and 1); every product up to MAX_ORDERS lies within the
    # solver's least K, 4
    out = _solve(cochlea, w2, rr, np.tile(pl1, r.size), np.tile(pl2, r.size), np.r_[comps, 0, 1])
    K = out["K"]
    shape = (r.size, *level_shape, cochlea.n)
    spec = out["spectrum"]
    resp = np.moveaxis(spec[:, :, : comps.size], 1, 2).reshape(*shape[:-1], comps.size, cochlea.n)
    dims = ("f2_f1", *level_dims, "dp", "oscillator")
    amp = np.abs(resp)
    db = amplitude_to_db_spl(amp)
    slopes = {}
    for name, lev in (("l1", l1), ("l2", l2)):
        if paradigm is not None and name == "l1":
            continue
        key = f"slope_{name}" if paradigm is None else "slope_paradigm"  # along a paradigm L1 moves with L2
        axis = dims.index(f"{name}_db")
        with np.errstate(invalid="ignore"):  # -inf - -inf where a place receives nothing: NaN, not a warning
            slopes[key] = (np.gradient(db, lev, axis=axis) if lev.size >= 2 else np.full(db.shape, np.nan))
    status = out["status"].reshape(shape)
    f1 = np.abs(spec[:, :, comps.size]).reshape(shape)
    f2 = np.abs(spec[:, :, comps.size + 1]).reshape(shape)
    amp_attrs = {"units": AMPLITUDE_UNITS}
    ds = xr.Dataset(
        {"dp_response": (dims, resp, {**amp_attrs, "long_name": "complex amplitude of the distortion product"}),
         "dp_amplitude": (dims, amp, {**amp_attrs, "long_name": "|distortion product|"}),
         "dp_db": (dims, db, {"units": "dB", "long_name": "20 log10(|distortion product| / 1e-4), dB re the "
                                                          "amplitude of a 0 dB SPL tone"}),
         **{k: (dims, v, {"units": "dB/dB", "long_name": ("growth with L2 along the paradigm (L1 moving with "
                                                         "L2)" if k == "slope_paradigm" else
                                                         f"growth with {k[-2:].upper()}, the other level fixed")
                          + ": finite difference of dp_db over the level grid (numpy.gradient: second-order "
                          "differences of the neighbouring grid levels, one-sided at the ends), not the derivative "
                          "at the point (amplitude convention)"})
            for k, v in slopes.items()},
         "f1_amplitude": ((*dims[:-2], "oscillator"), f1, {**amp_attrs, "long_name": "|response at f1|"}),
         "f2_amplitude": ((*dims[:-2], "oscillator"), f2, {**amp_attrs, "long_name": "|response at f2|"}),
         "status": ((*dims[:-2], "oscillator"), status.astype(np.int8), flag_attrs())},
        coords={"f2_f1": ("f2_f1", r, {"long_name": "primary ratio f2/f1", "units": "1"}),
                "f1_hz": ("f2_f1", w2 / r / (2 * np.pi), {"units": HZ}),
                "l2_db": ("l2_db", l2, {"units": LEVEL_UNITS, "long_name": "level of f2"}),
                "l1_db": (level_dims[0], l1, {"units": LEVEL_UNITS, "long_name": "level of f1"}),
                "dp": ("dp", labels), "component": ("dp", comps, {"long_name": "harmonic-balance component n"}),
                "dp_hz": (("f2_f1", "dp"), (w2 / r[:, None]) * (1 + comps[None, :] * (r[:, None] - 1)) / (2 * np.pi),
                          {"units": HZ}),
                **cochlea.coords()},
        attrs={**cochlea.attrs(), "f2_oscillator": j2, "f2_hz": w2 / (2 * np.pi), "f2_rad_s": w2,
               "paradigm": paradigm or "grid", "convention": "amplitude (20 log10)", "max_harmonics_used": K,
               "protocol": "distortion products (harmonic balance)"},
    )
    if paradigm is not None:
        slope, offset = PARADIGMS[paradigm]
        ds.l1_db.attrs["long_name"] = f"level of f1 ({paradigm}: L1 = {slope:g} L2 + {offset:g})"
    if optimal_ratio and r.size >= 3:
        ds.update(_optimal(cochlea, j2, w2, r, ds, pl1, pl2, level_dims, level_shape))
    bad = ds.status.values != OK
    ds.attrs["problems"] = (f"harmonic balance failed at {int(bad.sum())} of {bad.size} (point, oscillator) pairs"
                            if bad.any() else "none")
    return ds


def _optimal(cochlea: Cochlea, j2: int, w2: float, r: np.ndarray, ds: xr.Dataset, pl1: np.ndarray,
             pl2: np.ndarray, level_dims: tuple, level_shape: tuple) -> dict:
    """Best f2/f1 for 2f1-f2 at the f2 place, per level point: golden section between the neighbours of the
    grid's best ratio (an end of the grid and its neighbour where the best ratio is an end)."""
    a = ds.dp_amplitude.sel(dp="2f1-f2").isel(oscillator=j2 - 1).values.reshape(r.size, -1)
    ok = (ds.status.isel(oscillator=j2 - 1).values == OK).reshape(r.size, -1)
    k = np.argmax(np.where(ok & np.isfinite(a), a, -np.inf), axis=0)
    # a failed grid point in the bracket (or at an end) leaves the maximum undetermined: no answer there
    gap = ~ok[np.maximum(k - 1, 0), np.arange(k.size)] | ~ok[np.minimum(k + 1, r.size - 1), np.arange(k.size)]
    # the bracket: the grid's best ratio and its neighbours; at an end of the grid the maximum may still lie
    # between the end and its neighbour, so that interval is searched too
    found = (ok & np.isfinite(a)).any(axis=0) & ~gap & ok[0] & ok[-1]
    best_r = np.full(pl1.size, np.nan)
    best_a = np.full(pl1.size, np.nan)
    if found.any():
        sub, _ = cochlea.ancestors(j2)
        i = np.flatnonzero(found)
        lo, hi = r[np.maximum(k[i] - 1, 0)], r[np.minimum(k[i] + 1, r.size - 1)]
        x, amp = _best_ratio(sub, w2, lo, hi, pl1[i], pl2[i])
        # a search that ends on an end of the range found the end, not a maximum inside it
        end = (np.log(x / r[0]) <= RATIO_TOLERANCE) | (np.log(r[-1] / x) <= RATIO_TOLERANCE)
        best_r[i], best_a[i] = np.where(end, np.nan, x), np.where(end, np.nan, amp)
    return {"best_f2_f1": (level_dims, best_r.reshape(level_shape), {
                "units": "1", "long_name": "f2/f1 maximising 2f1-f2 at the f2 place (NaN: the largest value of the "
                          "ratio range is at one of its ends, or the solver failed)"}),
            "best_dp_db": (level_dims, np.asarray(amplitude_to_db_spl(best_a)).reshape(level_shape), {
                "units": "dB", "long_name": "2f1-f2 at the f2 place at the best ratio, dB re 1e-4"})}


def plot(ds: xr.Dataset) -> Figure:
    """2f1-f2 and 2f2-f1 at the f2 place against L2 (first ratio): one line per L1, or along the paradigm."""
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    j = ds.attrs["f2_oscillator"]
    at = ds.isel(f2_f1=0).sel(oscillator=j)
    for i, name in enumerate(("2f1-f2", "2f2-f1")):
        ax = fig.add_subplot(1, 2, i + 1)
        v = at.dp_db.sel(dp=name)
        if "l1_db" in v.dims:
            for l1 in v.l1_db.values[:: max(1, v.l1_db.size // 6)]:
                ax.plot(v.l2_db, v.sel(l1_db=l1), label=f"L1 = {l1:g}")
        else:
            ax.plot(v.l2_db, v, label=f"{ds.attrs['paradigm']}")
        ax.set_xlabel("L2 (dB SPL)")
        ax.set_ylabel(f"{name} at oscillator {j} (dB re 1e-4)")
        ax.set_title(f"{name}, f2 = {ds.attrs['f2_hz']:.5g} Hz, f2/f1 = {float(at.f2_f1):.3g}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


__all__ = ["PARADIGMS", "distortion", "dp_labels", "plot"]
