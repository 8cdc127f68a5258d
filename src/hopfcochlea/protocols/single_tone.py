"""Single-tone characterisation of one place (cf. Ruggero et al. 1997, basilar-membrane I/O and tuning), on the
exact single-tone cascade (docs/numerics.md Sec. 2.4): nothing is read off a grid where a root can be found.

* I/O functions at CF and one octave below, with the compression slope (dB/dB, amplitude convention) fitted over
  a stated range;
* the iso-response tuning curve: for each frequency the tone level at which the place's response reaches
  ``criterion_db`` (dB re the amplitude of 0 dB SPL), in closed form (the cascade run backwards: every
  section's map |F| -> |u| is increasing for mu <= 0, so the level is unique); every tip refined by a bracketing
  minimiser, the threshold and best frequency at the lowest, Q10 and Q40 (best frequency over the band where the
  curve lies within 10 or 40 dB of the threshold, its edges root-found; ``summary_status`` says why one is NaN);
* best frequency and -10 dB bandwidth of the iso-level response at each level, refined the same way, and any
  jump of the best frequency between neighbouring levels (``best_freq_jumps``).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter
from numpy.typing import ArrayLike

from ..errors import InputError, real_scalar, reals
from ..model import Cochlea
from ..theory import fit_slope
from ..units import HZ, LEVEL_UNITS
from .iso_response import bracket, crossings, default_axis, level_db, minima, refine_minimum, response_db

#: A best frequency that moves by more than this between neighbouring levels (octaves) is reported as a jump.
JUMP_OCTAVES = 0.25


class CurveStatus(IntEnum):
    """Why a summary of the iso-response curve is NaN (``summary_status``)."""

    OK = 0
    #: the criterion is not reached at or below ``max_db`` at any frequency of the range.
    NO_THRESHOLD = 1
    #: the curve is lowest at an end of the frequency range: its tip lies outside (extend ``freq_hz``).
    TIP_AT_END = 2
    #: the curve does not rise that far above the threshold inside the frequency range (extend ``freq_hz``).
    BAND_OPEN = 3
    #: threshold + 10 (or 40) dB lies above ``max_db``.
    ABOVE_MAX = 4


def iso_response(cochlea: Cochlea, oscillator: int, w: np.ndarray, criterion_db: float,
                 max_db: float = 160.0) -> np.ndarray:
    """Tone level (dB SPL) at which oscillator ``oscillator`` (1-based) responds with ``criterion_db`` (dB re
    1e-4) at each frequency ``w`` (rad/s), exact (the cascade run backwards, ``iso_response.level_db``). NaN
    where the level exceeds ``max_db``."""
    lev = level_db(cochlea, oscillator, np.asarray(w, float) / (2 * np.pi), criterion_db)
    return np.where(lev <= max_db, lev, np.nan)


def _tuning(cochlea: Cochlea, j: int, f: np.ndarray, criterion_db: float, max_db: float) -> dict:
    """The curve on the grid, its refined tips, threshold, best frequency and the Q10 / Q40 bands."""
    x = np.log(f)

    def fun(t):
        return level_db(cochlea, j, np.exp(t), criterion_db)

    curve = fun(x)
    tx, ty = minima(x, curve, fun)
    keep = ty <= max_db
    tx, ty = tx[keep], ty[keep]
    out = {"curve": np.where(curve <= max_db, curve, np.nan), "tip_hz": np.exp(tx), "tip_db": ty,
           "threshold": np.nan, "bf": np.nan, "q": {10: np.nan, 40: np.nan},
           "band": {10: (np.nan, np.nan), 40: (np.nan, np.nan)}}
    if not (curve <= max_db).any():
        return {**out, "status": [CurveStatus.NO_THRESHOLD] * 3}
    if ty.size == 0 or min(curve[0], curve[-1]) < ty.min():
        return {**out, "status": [CurveStatus.TIP_AT_END] * 3}
    k = int(np.argmin(ty))
    out.update(threshold=float(ty[k]), bf=float(np.exp(tx[k])), main=k)
    status = [CurveStatus.OK]
    qs = [q for q in (10, 40) if out["threshold"] + q <= max_db]
    ends = [bracket(x, curve, tx[k], out["threshold"] + q, side) for q in qs for side in (-1, 1)]
    edges = crossings(fun, *np.array(ends).reshape(-1, 2).T,
                      np.repeat([out["threshold"] + q for q in qs], 2)).reshape(-1, 2) if qs else np.empty((0, 2))
    for q in (10, 40):
        if q not in qs:
            status.append(CurveStatus.ABOVE_MAX)
            continue
        lo, hi = edges[qs.index(q)]
        if not (np.isfinite(lo) and np.isfinite(hi)):
            status.append(CurveStatus.BAND_OPEN)
            continue
        out["band"][q] = (float(np.exp(lo)), float(np.exp(hi)))
        out["q"][q] = out["bf"] / (np.exp(hi) - np.exp(lo))
        status.append(CurveStatus.OK)
    return {**out, "status": status}


def _iso_level(cochlea: Cochlea, j: int, f: np.ndarray, lev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best frequency and -10 dB bandwidth of the iso-level response at every level, refined on the exact
    cascade (NaN where the peak, or the band, reaches an end of the frequency range)."""
    x = np.log(f)
    resp = response_db(cochlea, j, f[None, :], lev[:, None])  # (level, freq)
    k = np.argmax(resp, axis=1)
    inner = np.flatnonzero((k > 0) & (k < f.size - 1))
    bf, bw = np.full(lev.size, np.nan), np.full(lev.size, np.nan)
    px, py = refine_minimum(lambda t, L: -response_db(cochlea, j, np.exp(t), L), x, k[inner], args=(lev[inner],))
    bf[inner] = np.exp(px)
    # -response within 10 dB of its lowest value (the peak): the band's edges, every level at once
    ends = np.array([bracket(x, -resp[i], px[n], py[n] + 10.0, side) for n, i in enumerate(inner)
                     for side in (-1, 1)]).reshape(-1, 2)
    edges = crossings(lambda t, L: -response_db(cochlea, j, np.exp(t), L), ends[:, 0], ends[:, 1],
                      np.repeat(py + 10.0, 2), args=(np.repeat(lev[inner], 2),)).reshape(-1, 2)
    bw[inner] = np.exp(edges[:, 1]) - np.exp(edges[:, 0])
    return bf, bw


def jumps(bf: np.ndarray) -> np.ndarray:
    """Indices i at which the best frequency ``bf`` (over increasing levels) moves by more than ``JUMP_OCTAVES``
    from level i to level i + 1."""
    return np.flatnonzero(np.abs(np.log2(bf[1:] / bf[:-1])) > JUMP_OCTAVES)


def _jumps(lev: np.ndarray, bf: np.ndarray) -> str:
    """The jumps of the best frequency over the levels, as text (``best_freq_jumps``)."""
    return "; ".join(f"{lev[i]:g} -> {lev[i + 1]:g} dB: {bf[i]:.5g} -> {bf[i + 1]:.5g} Hz" for i in jumps(bf)) \
        or "none"


def characterize(cochlea: Cochlea, oscillator: int, criterion_db: float = 40.0, freq_hz: ArrayLike | None = None,
                 levels_db: ArrayLike | None = None, fit_db: tuple[float, float] = (40.0, 60.0),
                 max_db: float = 160.0) -> xr.Dataset:
    """I/O functions, the iso-response tuning curve (every tip, threshold, best frequency, Q10, Q40) and the
    level dependence of the best frequency and bandwidth, at oscillator ``oscillator`` (1-based).

    The default frequency axis runs from CF / 8 and twice the highest CF feeding the place outward until the
    curve has risen 50 dB above its lowest point at both ends, 120 points per octave (``iso_response``); the grid
    only brackets: tips, band edges and iso-level peaks are found on the exact cascade. Q10 and Q40 are taken at
    the lowest tip (``best_freq_hz``) over the contiguous band where the curve lies within 10 (40) dB of it,
    which may enclose other tips (``tip_hz``). ``summary_status`` says why a threshold, Q10 or Q40 is NaN.
    """
    if not 1 <= int(oscillator) <= cochlea.n or int(oscillator) != oscillator:
        raise InputError(f"oscillator: need an integer in 1..{cochlea.n}, got {oscillator!r}")
    criterion_db, max_db = real_scalar("criterion_db", criterion_db), real_scalar("max_db", max_db)
    if not np.isfinite(criterion_db):
        raise InputError(f"criterion_db: need one finite level (dB re 1e-4), got {criterion_db!r}")
    if not np.isfinite(max_db):
        raise InputError(f"max_db: need one finite level (dB SPL), got {max_db!r}")
    fit = reals("fit_db", fit_db)
    if fit.shape != (2,) or not np.all(np.isfinite(fit)) or fit[0] >= fit[1]:
        raise InputError(f"fit_db: need two increasing finite levels (dB SPL), got {fit_db!r}")
    fit_db = (float(fit[0]), float(fit[1]))
    j = int(oscillator)
    cochlea.require_input(j)
    cf = float(cochlea.cf_hz[j - 1])
    f = default_axis(cochlea, j, criterion_db) if freq_hz is None else reals("freq_hz", freq_hz)
    lev = np.arange(0.0, 101.0, 1.0) if levels_db is None else reals("levels_db", levels_db)
    if f.ndim != 1 or f.size < 3 or not np.all(np.isfinite(f)) or np.any(f <= 0) or np.any(np.diff(f) <= 0):
        raise InputError("freq_hz: need at least 3 increasing positive frequencies")
    if lev.ndim != 1 or lev.size < 2 or not np.all(np.isfinite(lev)) or np.any(np.diff(lev) <= 0):
        raise InputError("levels_db: need at least two finite increasing levels")
    # I/O at CF and an octave below
    io = response_db(cochlea, j, np.array([cf, cf / 2])[None, :], lev[:, None])  # (level, 2)
    slopes = [fit_slope(lev, 10 ** (io[:, k] / 20), *fit_db, "amplitude")["slope"] for k in range(2)]
    tc = _tuning(cochlea, j, f, criterion_db, max_db)
    bf_lev, bw_lev = _iso_level(cochlea, j, f, lev)
    main = tc.get("main", -1)
    status = np.array([int(s) for s in tc["status"]], np.int8)
    return xr.Dataset(
        {"io_db": (("level_db", "io_freq"), io, {"long_name": "response 20 log10(|u_j| / 1e-4)", "units": "dB"}),
         "tuning_curve_db": ("freq", tc["curve"], {"long_name": f"tone level for a response of {criterion_db:g} dB "
                                                   "re 1e-4 (iso-response, exact; NaN above max_db)",
                                                   "units": LEVEL_UNITS}),
         "tip_db": ("tip", tc["tip_db"], {"long_name": "level at a local minimum (tip) of the iso-response curve",
                                          "units": LEVEL_UNITS}),
         "best_freq_hz": ("level_db", bf_lev, {"long_name": "frequency of the largest response at this level "
                                               "(NaN: at an end of the frequency range)", "units": HZ}),
         "bandwidth_10db_hz": ("level_db", bw_lev, {"long_name": "width of the response within 10 dB of its "
                                                    "peak at this level (NaN: the band reaches an end of the "
                                                    "frequency range)", "units": HZ}),
         "summary_status": ("summary", status, {
             "long_name": "why a summary of the iso-response curve is NaN",
             "flag_values": np.array([int(s) for s in CurveStatus], np.int8),
             "flag_meanings": " ".join(s.name.lower() for s in CurveStatus), "units": "1"})},
        coords={"level_db": ("level_db", lev, {"units": LEVEL_UNITS}),
                "io_freq": ("io_freq", ["cf", "octave_below"]),
                "io_freq_hz": ("io_freq", [cf, cf / 2], {"units": HZ}),
                "freq_hz": ("freq", f, {"units": HZ}),
                "tip_hz": ("tip", tc["tip_hz"], {"units": HZ, "long_name": "frequency of the tip"}),
                "summary": ("summary", ["threshold", "q10", "q40"])},
        attrs={**cochlea.attrs(coords=False), "oscillator": j, "cf_hz": cf, "criterion_db": float(criterion_db),
               "compression_slope_cf": slopes[0], "compression_slope_octave_below": slopes[1],
               "slope_fit_db": list(fit_db), "threshold_db": tc["threshold"], "best_freq_hz": tc["bf"],
               "q10": tc["q"][10], "q40": tc["q"][40], "q10_band_hz": list(tc["band"][10]),
               "q40_band_hz": list(tc["band"][40]), "main_tip": int(main),
               "q_taken_at": (f"the lowest tip, {tc['bf']:.6g} Hz (tip {main} of {tc['tip_hz'].size})"
                              if main >= 0 else "none"),
               "best_freq_jumps": _jumps(lev, bf_lev), "max_db": float(max_db),
               "convention": "amplitude (20 log10)", "protocol": "single-tone characterisation (exact cascade)"},
    )


def plot(ds: xr.Dataset) -> Figure:
    """I/O functions (with 1 dB/dB for reference), the iso-response tuning curve, and best frequency vs level."""
    fig = Figure(figsize=(11.0, 3.6), layout="constrained")
    ax1, ax2, ax3 = (fig.add_subplot(1, 3, k) for k in (1, 2, 3))
    for k, name in enumerate(("at CF", "one octave below")):
        ax1.plot(ds.level_db, ds.io_db.isel(io_freq=k), label=f"{name} ({float(ds.io_freq_hz[k]):.4g} Hz)")
    lev = ds.level_db.values
    ax1.plot(lev, ds.io_db.isel(io_freq=1).values[0] + lev - lev[0], "k:", lw=0.8, label="1 dB/dB")
    ax1.set_xlabel("tone level (dB SPL)")
    ax1.set_ylabel("response 20 log10(|z| / 1e-4) (dB)")
    ax1.set_title(f"I/O at oscillator {ds.attrs['oscillator']}: {ds.attrs['compression_slope_cf']:.2f} dB/dB at CF "
                  f"({ds.attrs['slope_fit_db'][0]:g}-{ds.attrs['slope_fit_db'][1]:g} dB SPL)", fontsize=9)
    ax2.semilogx(ds.freq_hz, ds.tuning_curve_db, "k-")
    ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set_xlabel("tone frequency (Hz)")
    ax2.set_ylabel("level for the criterion response (dB SPL)")
    ax2.set_title(f"iso-response ({ds.attrs['criterion_db']:g} dB re 1e-4): Q10 {ds.attrs['q10']:.3g}, "
                  f"BF {ds.attrs['best_freq_hz']:.4g} Hz", fontsize=9)
    ax3.plot(ds.level_db, ds.best_freq_hz / ds.attrs["cf_hz"])
    ax3.set_xlabel("tone level (dB SPL)")
    ax3.set_ylabel("best frequency / CF")
    ax3.set_title("best frequency of the iso-level response", fontsize=9)
    for ax in (ax1, ax2, ax3):
        ax.grid(alpha=0.3, which="both")
    ax1.legend(fontsize=7)
    return fig
