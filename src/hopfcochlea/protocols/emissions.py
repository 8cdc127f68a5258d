"""Above the bifurcation: spontaneous emissions and their entrainment by a tone (docs/numerics.md Secs. 2.6, 2.7).

A section with ``mu_j > 0`` and no input oscillates by itself at exactly its CF with ``|z_j| = sqrt(mu_j)`` (the
cubic coefficient of Eq. 1 is real): a spontaneous otoacoustic emission (SOAE) of the model. The sections it
feeds are driven by that one tone, so their state is the locked cascade at the emission's frequency; the sections
above it are silent. A tone at the source locks (entrains) the emission once its forcing exceeds the Arnold
tongue's edge ``F_lock`` (``solvers.locked.lock_amplitude``, closed form); the level that reaches it is the
single-tone cascade of the sections above the source run backwards (``single_tone.single_tone_inverse``), also
closed form. Below it the state is the limit cycle of ``solvers.limit_cycle``, whose emission is pulled toward the
tone (or pushed from it).
"""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike

from ..errors import InputError, real_scalar, reals
from ..model import Cochlea, downstream
from ..solvers.limit_cycle import unlocked_state
from ..solvers.locked import lock_amplitude
from ..solvers.single_tone import locked_cascade, single_tone_cascade, single_tone_inverse
from ..status import OK, UNLOCKED, flag_attrs
from ..units import AMPLITUDE_UNITS, HZ, LEVEL_UNITS, amplitude_to_db_spl, db_spl_to_amplitude

#: Levels below the edge at which ``pull_hz`` is taken, and the level step of the continuation up to it, dB.
PULL_OFFSET_DB, CONTINUATION_DB = 1.0, 2.0


def sources(cochlea: Cochlea) -> np.ndarray:
    """0-based indices of the emitting sections: mu > 0 with no section of mu > 0 feeding them (directly or not);
    the others with mu > 0 are driven by an emission from above."""
    out = []
    for j in np.flatnonzero(cochlea.mu > 0):
        if not np.any(cochlea.mu[cochlea.path(j + 1)[:-1]] > 0):
            out.append(int(j))
    return np.array(out, dtype=np.int64)


def spontaneous(cochlea: Cochlea, noise: ArrayLike | None = None, duration_s: float | None = None, seed: int = 0,
                resolution_hz: float | None = None) -> xr.Dataset:
    """The unforced chain's steady state: one ``component`` per emitting section (:func:`sources`), at exactly its
    CF, with ``amplitude`` (component x oscillator): ``sqrt(mu_s)`` at the source, zero at every section it does
    not feed, and below it the locked cascade driven by that tone (``single_tone.locked_cascade``). A section there
    with mu > 0 that the emission cannot lock is ``unlocked``: its limit cycle in the tone's frame (components
    W + n Omega, its own pulled emission at n = 1) and the sections below it by two-tone harmonic balance on that
    lattice are exact too, each component above ``FLOOR`` of the largest a row of its own, ``source`` that
    section. Coordinates ``component_hz`` and ``source`` (1-based); ``status`` per (component, oscillator).

    With ``noise`` (D, as in :func:`hopfcochlea.run`) and ``duration_s``, also the noisy emission spectrum: ``psd``
    (``freq_hz`` x ``oscillator``, :func:`hopfcochlea.power_spectrum` at ``resolution_hz``, default 8 / duration)
    of ``duration_s`` of silence through the cochlea at 2.5 times its highest CF, after the emissions have grown
    from the noise (``settle_s`` in attrs); its lines have the half width ``w^2 D / (4 pi mu)`` Hz to leading
    order (docs/numerics.md Sec. 4.9)."""
    if not isinstance(cochlea, Cochlea):
        raise InputError(f"cochlea: need a Cochlea, got {type(cochlea).__name__}")
    if noise is not None:
        return _noisy(cochlea, noise, duration_s, seed, resolution_hz)
    if duration_s is not None:
        raise InputError("duration_s: only with noise (the unforced state without noise is the exact one)")
    src = sources(cochlea)
    n = cochlea.n
    extra: list = []
    amp = np.zeros((src.size, n))
    status = np.full((src.size, n), OK, dtype=np.int64)
    for k, s in enumerate(src):
        below = downstream(cochlea.feeds, s)[1:]
        amp[k, s] = np.sqrt(cochlea.mu[s])
        if below.size:
            # the sub-graph fed by s, its input the emission's tone (kappa z_s), in the order of the cochlea
            feeds = np.array([-1 if cochlea.feeds[j] == s else int(np.flatnonzero(below == cochlea.feeds[j])[0])
                              for j in below])
            u, st, _ = locked_cascade(cochlea.cf_rad_s[below], cochlea.mu[below], cochlea.coupling,
                                      np.array(cochlea.cf_rad_s[s]), np.array(cochlea.coupling * amp[k, s] + 0j),
                                      feeds)
            amp[k, below], status[k, below] = np.abs(u), st
            full = np.zeros(n, complex)
            full[s], full[below] = amp[k, s], u
            for q in below[st == UNLOCKED]:  # an emitter below that the emission does not entrain
                rows = _second_emitter(cochlea, int(q), float(cochlea.cf_rad_s[s]), full, k)
                extra.extend(rows[1:])
                amp[k], status[k] = np.where(rows[0][1] >= 0, rows[0][1], amp[k]), np.where(
                    rows[0][2] >= 0, rows[0][2], status[k])
    if extra:  # the intermodulation of the unlocked emitters: components W + n Omega, n != 0
        amp = np.vstack([amp, [r[1] for r in extra]])
        status = np.vstack([status, [r[2] for r in extra]])
    freq = np.concatenate([cochlea.cf_hz[src], [r[0] for r in extra]])
    origin = np.concatenate([src + 1, [r[3] for r in extra]]).astype(np.int64)
    ds = xr.Dataset(
        {"amplitude": (("component", "oscillator"), amp, {"long_name": "amplitude |z_j| of the component",
                                                         "units": AMPLITUDE_UNITS}),
         "amplitude_db": (("component", "oscillator"), amplitude_to_db_spl(amp),
                          {"long_name": "20 log10(|z_j| / 1e-4)", "units": "dB re the amplitude of 0 dB SPL"}),
         "status": (("component", "oscillator"), status.astype(np.int8), flag_attrs())},
        coords={"component_hz": ("component", freq, {"units": HZ, "long_name": "component frequency: an "
                                                     "emission's (its source's CF) or an intermodulation product"}),
                "source": ("component", origin, {"long_name": "the section whose limit cycle it is (1-based)"}),
                **{k: xr.Variable(*v) for k, v in cochlea.coords().items()}},
        attrs={**cochlea.attrs(), "protocol": "spontaneous emissions (docs/numerics.md Sec. 2.6)",
               "n_sources": int(src.size)})
    return ds


def entrainment(cochlea: Cochlea, oscillator: int, tone_hz: ArrayLike, pull_offset_db: float = PULL_OFFSET_DB
                ) -> xr.Dataset:
    """The Arnold tongue of the emission at section ``oscillator`` (1-based, mu > 0, fed by sections with mu <= 0
    only): per tone frequency, ``lock_db``, the lowest input level (dB SPL) at which a stable locked state exists
    there, exact (the tongue's edge ``F_lock`` and the cascade above the source, both in closed form), and
    ``pull_hz``, the emission's frequency ``pull_offset_db`` below ``lock_db`` (the limit cycle's ``W + Omega``,
    continued from 40 dB below the edge in ``CONTINUATION_DB`` steps); ``pull_hz`` minus the CF says whether the
    tone pulls the emission toward itself or pushes it away. Adler's small-forcing range ``|d| < F / sqrt(mu)`` is
    the tongue's limit near the CF (``adler_db``)."""
    j, above, f = source_arguments(cochlea, oscillator, "tone_hz", tone_hz)
    mu = float(cochlea.mu[j])
    off = real_scalar("pull_offset_db", pull_offset_db)
    if not (np.isfinite(off) and off > 0):
        raise InputError(f"pull_offset_db: must be finite and positive, got {pull_offset_db!r}")
    W = 2 * np.pi * f
    w = float(cochlea.cf_rad_s[j])
    delta = 1.0 - W / w
    edge = lock_amplitude(mu, delta)
    adler = np.abs(delta) * np.sqrt(mu)

    lock_db, adler_db = level_for_forcing(cochlea, above, W, edge), level_for_forcing(cochlea, above, W, adler)
    pull = np.full(f.size, np.nan)
    pull_status = np.full(f.size, OK, dtype=np.int64)
    for i in range(f.size):
        start = None
        for L in np.append(np.arange(lock_db[i] - 40.0, lock_db[i] - off, CONTINUATION_DB), lock_db[i] - off):
            F = forcing(cochlea, above, W[i], L)
            c, om, K, st = unlocked_state(w, mu, float(W[i]), F, start)
            if st != OK:
                break
            start = (c, om)
        pull_status[i] = st
        if st == OK:
            pull[i] = (W[i] + om) / (2 * np.pi)
    dims = ("tone",)
    return xr.Dataset(
        {"lock_db": (dims, lock_db, {"long_name": "lowest input level with a stable locked state at the source "
                                     "(the Arnold tongue's edge)", "units": LEVEL_UNITS}),
         "lock_forcing": (dims, edge, {"long_name": "F_lock: the forcing at the source at the edge",
                                       "units": AMPLITUDE_UNITS}),
         "adler_db": (dims, adler_db, {"long_name": "Adler's small-forcing edge |d| sqrt(mu), as an input level",
                                       "units": LEVEL_UNITS}),
         "pull_hz": (dims, pull, {"long_name": f"emission frequency {off:g} dB below lock_db", "units": HZ}),
         "pull_status": (dims, pull_status.astype(np.int8), flag_attrs())},
        coords={"tone_hz": (dims, f, {"units": HZ}), **{k: xr.Variable(*v) for k, v in cochlea.coords().items()}},
        attrs={**cochlea.attrs(), "protocol": "entrainment: the Arnold tongue (docs/numerics.md Secs. 2.6, 2.7)",
               "source_oscillator": j + 1, "emission_hz": w / (2 * np.pi), "pull_offset_db": off})


def source_arguments(cochlea: Cochlea, oscillator: int, name: str, freq_hz: ArrayLike
                     ) -> tuple[int, np.ndarray, np.ndarray]:
    """(0-based source, the 0-based path above it, the tone frequencies) checked: an emitting section fed by
    sections with mu <= 0 only, finite positive frequencies (an ``InputError`` naming the argument)."""
    if not isinstance(cochlea, Cochlea):
        raise InputError(f"cochlea: need a Cochlea, got {type(cochlea).__name__}")
    j = int(real_scalar("oscillator", oscillator)) - 1
    if not (0 <= j < cochlea.n) or j + 1 != oscillator:
        raise InputError(f"oscillator: need an integer in 1..{cochlea.n}, got {oscillator!r}")
    if cochlea.mu[j] <= 0:
        raise InputError(f"oscillator: section {j + 1} has mu = {cochlea.mu[j]:g} <= 0; it does not emit")
    above = cochlea.path(j + 1)[:-1]
    if np.any(cochlea.mu[above] > 0):
        raise InputError(f"oscillator: section {j + 1} is fed by sections with mu > 0 "
                         f"({', '.join(str(k + 1) for k in above[cochlea.mu[above] > 0])}); their emissions reach it")
    cochlea.require_input(j + 1)
    f = np.atleast_1d(reals(name, freq_hz)).astype(float)
    if f.ndim != 1 or not (np.all(np.isfinite(f)) and np.all(f > 0)):
        raise InputError(f"{name}: need finite positive frequencies (a scalar or a 1-D array)")
    fe = float(cochlea.cf_hz[j])
    if np.any(np.abs(f - fe) <= 1e-12 * fe):  # (F_lock = 0: any level entrains it, the edge is at -inf dB)
        raise InputError(f"{name}: {fe:.10g} Hz is the emission's own frequency, where any level entrains it; "
                         "leave it out")
    return j, above, f


def level_for_forcing(cochlea: Cochlea, above: np.ndarray, W: np.ndarray, F: np.ndarray) -> np.ndarray:
    """The input level (dB SPL) of a tone W whose forcing at the section below ``above`` has modulus F: the
    cascade above it run backwards (``single_tone.single_tone_inverse``), exact."""
    if above.size == 0:
        return amplitude_to_db_spl(F)
    sub, k = cochlea.ancestors(int(above[-1]) + 1)
    return amplitude_to_db_spl(single_tone_inverse(sub.cf_rad_s, sub.mu, sub.coupling, sub.feeds, k, W,
                                                   F / abs(cochlea.coupling)))


def forcing(cochlea: Cochlea, above: np.ndarray, W: float, level_db: float) -> complex:
    """The complex forcing at the section below ``above`` (0-based path) for a tone W at ``level_db``."""
    a = complex(db_spl_to_amplitude(level_db))
    if above.size == 0:
        return a
    sub, k = cochlea.ancestors(int(above[-1]) + 1)
    u = single_tone_cascade(sub.cf_rad_s, sub.mu, sub.coupling, np.array(W), np.array(a), sub.feeds)
    return complex(cochlea.coupling * u[..., k - 1])


def plot_spontaneous(ds: xr.Dataset):
    """Each emission's level along the cochlea (dB re the amplitude of 0 dB SPL)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 3.6))
    ax = fig.add_subplot()
    for k in range(ds.sizes["component"]):
        ax.plot(ds.oscillator, ds.amplitude_db.isel(component=k), "o-", ms=3,
                label=f"section {int(ds.source[k])}: {float(ds.component_hz[k]):.5g} Hz")
    ax.set_xlabel("oscillator")
    ax.set_ylabel("|z_j| (dB re 1e-4)")
    ax.set_title("spontaneous emissions" if ds.sizes["component"] else "no section emits (mu <= 0 everywhere)")
    if ds.sizes["component"]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_entrainment(ds: xr.Dataset):
    """The Arnold tongue (lock_db and Adler's edge against the tone frequency) and the emission's pull."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 5.5))
    ax, ax2 = fig.subplots(2, 1, sharex=True)
    ax.plot(ds.tone_hz, ds.lock_db, "o-", ms=3, label="locking edge (lock_db)")
    ax.plot(ds.tone_hz, ds.adler_db, color="0.6", lw=1, label="Adler |d| sqrt(mu)")
    ax.set_ylabel("tone level (dB SPL)")
    ax.set_title(f"entrainment of section {ds.attrs['source_oscillator']} ({ds.attrs['emission_hz']:.5g} Hz)")
    ax.legend(fontsize=8)
    ax2.axhline(0.0, color="0.8", lw=1)
    ax2.plot(ds.tone_hz, ds.pull_hz - ds.attrs["emission_hz"], "o-", ms=3)
    ax2.set_xlabel("tone frequency (Hz)")
    ax2.set_ylabel(f"emission shift {ds.attrs['pull_offset_db']:g} dB\nbelow the edge (Hz)")
    fig.tight_layout()
    return fig


def _noisy(cochlea: Cochlea, noise: ArrayLike, duration_s: float | None, seed: int,
           resolution_hz: float | None) -> xr.Dataset:
    from ..sound.listen import Stream
    from ..sound.spectrum import power_spectrum

    exact = spontaneous(cochlea)
    T = real_scalar("duration_s", duration_s) if duration_s is not None else np.nan
    if not (np.isfinite(T) and T > 0):
        raise InputError(f"duration_s: need a finite positive duration with noise, got {duration_s!r}")
    fs = 2.5 * float(cochlea.cf_hz.max())
    src = sources(cochlea)
    # the emissions grow from the noise at w mu: ten e-foldings of the slowest, at most half the record
    settle = min(0.5 * T, 10.0 / float(np.min(cochlea.cf_rad_s[src] * cochlea.mu[src]))) if src.size else 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # (no sound: the filter's and Nyquist's warnings do not apply)
        stream = Stream(cochlea, fs, peak_db=0.0, noise=noise, seed=seed)
    n = int(round((settle + T) * fs))
    parts = [stream.process(np.zeros(n)), stream.finish()]
    ds = xr.concat(parts, "time", data_vars="minimal", coords="minimal", compat="override", combine_attrs="override")
    ds = ds.isel(time=slice(int(round(settle * fs)), None))
    res = 8.0 / T if resolution_hz is None else resolution_hz
    ps = power_spectrum(ds, res)
    out = exact.assign(psd=ps.psd).assign_coords(freq_hz=ps.freq_hz)
    out.attrs.update(ps.attrs, **{k: v for k, v in exact.attrs.items()}, settle_s=settle, duration_s=T,
                     spectrum_sample_rate_hz=fs)
    return out


#: Intermodulation components kept: above FLOOR of the largest amplitude below an unlocked emitter.
FLOOR = 1e-6


def _second_emitter(cochlea: Cochlea, q: int, W: float, u: np.ndarray, k: int) -> list:
    """Section q (mu > 0) driven by the tone W of an emission above that does not entrain it: its limit cycle in
    the tone's frame (``limit_cycle.unlocked_state``: components W + n Omega) and the sections below it by two-tone
    harmonic balance on that lattice (``wp = W, D = Omega``), exact. Returns the rows: first (nan, the tone row's
    amplitudes and statuses where they change, -1 elsewhere), then (frequency Hz, amplitudes, statuses, q + 1) of
    every component n != 0 above ``FLOOR``."""
    from ..solvers.harmonic_balance import solve_oscillator
    from ..solvers.hb_chain import hill_max_real
    from ..status import INPUT_NOT_CONVERGED, UNSTABLE

    n = cochlea.n
    wq, mu_q = float(cochlea.cf_rad_s[q]), float(cochlea.mu[q])
    c, om, K, st = unlocked_state(wq, mu_q, W, complex(cochlea.coupling * u[cochlea.feeds[q]]))
    spectra = {q: c}
    stat = {q: UNLOCKED if st == OK else st}
    below = [j for j in range(n) if q in cochlea.path(j + 1)[:-1]]
    for j in below:
        src = int(cochlea.feeds[j])
        if stat.get(src, OK) not in (OK, UNLOCKED):
            spectra[j], stat[j] = None, INPUT_NOT_CONVERGED
            continue
        F = (cochlea.coupling * spectra[src])[None, :]
        res = solve_oscillator(F, float(cochlea.cf_rad_s[j]), float(cochlea.mu[j]), np.array([W]), np.array([om]),
                               4, 256)
        cj = np.asarray(res[0])[0]
        ok = res[4][0] == OK
        if ok and cochlea.mu[j] > 0 and not hill_max_real(cj[None], float(cochlea.cf_rad_s[j]), float(cochlea.mu[j]),
                                                          np.array([W]), np.array([om]))[0] < 0:
            ok, res[4][0] = False, UNSTABLE
        spectra[j], stat[j] = (cj, OK) if ok else (None, int(res[4][0]))
    width = max((len(v) - 1) // 2 for v in spectra.values() if v is not None)
    table = np.zeros((2 * width + 1, n))
    for j, v in spectra.items():
        if v is not None:
            kj = (len(v) - 1) // 2
            table[width - kj : width + kj + 1, j] = np.abs(v)
    tone_row, tone_st = np.full(n, -1.0), np.full(n, -1, dtype=np.int64)
    for j in spectra:
        tone_row[j] = table[width, j] if spectra[j] is not None else np.nan
        tone_st[j] = stat[j]
    rows = [(np.nan, tone_row, tone_st, q + 1)]
    top = table.max()
    order = sorted((m for m in range(-width, width + 1) if m != 0 and table[width + m].max() > FLOOR * top),
                   key=lambda m: (m != 1, -table[width + m].max()))  # its own emission first
    for m in order:
        amp = np.zeros(n)
        st_row = np.full(n, OK, dtype=np.int64)
        for j in spectra:
            amp[j] = table[width + m, j] if spectra[j] is not None else np.nan
            st_row[j] = stat[j]
        rows.append(((W + m * om) / (2 * np.pi), amp, st_row, q + 1))
    return rows
