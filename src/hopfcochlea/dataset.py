"""Assembly of solver output into labelled ``xarray.Dataset`` s (docs/numerics.md Sec. 3.6).

Every two-tone result has the same variables whatever the method; a diagnostic that a method cannot know is
NaN (floats) or -1 (integers) with a ``missing_reason`` attribute. Coordinates carry rad/s and Hz, per-oscillator
``mu`` and units; attributes carry the package version and every model, stimulus and solver setting.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ._version import __version__
from .model import Cochlea
from .solvers.single_tone import single_tone_cascade
from .status import INPUT_NOT_CONVERGED, OK, UNSTABLE, flag_attrs
from .stimulus import GRID_DIMS, Tones, TwoTone
from .units import AMPLITUDE_UNITS, CONVENTION_LABEL, DB, HZ, LEVEL_UNITS, RAD_S, db_spl_to_amplitude, relative_db

#: name -> (long_name, units, fill, reason) of the per-(point, oscillator) diagnostics; ``fill`` is what a
#: method that does not produce the value stores, ``reason`` says which method produces it.
DIAGNOSTICS = {
    "n_harmonics": ("harmonics K resolved (components -K..K)", "1", -1, ""),
    "residual": ("max |R_n| of the harmonic-balance equations (Eq. 1 / w_j)", AMPLITUDE_UNITS, np.nan,
                 "harmonic balance only (the time domain has no algebraic residual)"),
    "iterations": ("Newton and chord steps", "1", -1, "harmonic balance only"),
    "truncation": ("out-of-band correction estimate relative to the largest coefficient", "1", np.nan,
                   "harmonic balance only"),
    "floquet_max_real": ("largest real part of the Floquet exponents, or its upper bound (see attrs stability)",
                         "1/s", np.nan, "not computed: stability='none'"),
    "doubling_change": ("largest coefficient change from K to 2K harmonics, relative to the largest", "1", np.nan,
                        "computed by harmonic balance with verify_harmonics=True"),
    "change": ("relative change between the last two steady-state windows", "1", np.nan,
               "time domain only (harmonic balance solves for the periodic state directly)"),
    "step_change": ("relative change of c_0, c_1 from halving the time step (discretisation error estimate)", "1",
                    np.nan, "computed by the time domain with verify_step=True"),
    "simulated_time_s": ("simulated time until steady state", "s", np.nan, "time domain only"),
    "n_steps": ("time steps taken", "1", -1, "time domain only"),
}


def _var(dims, values, long_name: str, units: str, **extra) -> xr.Variable:
    return xr.Variable(dims, values, {"long_name": long_name, "units": units, **extra})


def diagnostics(solved: dict, shape: tuple, dims: tuple) -> dict:
    """The status, converged, stable and every :data:`DIAGNOSTICS` variable, filled where absent."""
    out = {}
    status = np.asarray(solved["status"]).reshape(shape)
    out["status"] = xr.Variable(dims, status.astype(np.int8), flag_attrs())
    out["converged"] = _var(dims, status == OK, "solver reached its tolerance (status == ok)", "1")
    floq = solved.get("floquet_max_real")
    if "stable" in solved:  # the time domain above the bifurcation: the state it settles on attracts
        out["stable"] = _var(dims, np.asarray(solved["stable"]).reshape(shape), "the state the whole chain's "
                             "integration settles on (an attractor), where it converged", "1")
    else:
        stable = np.full(shape, False) if floq is None else np.asarray(floq).reshape(shape) < 0
        out["stable"] = _var(dims, stable, "every Floquet exponent (or its bound) has negative real part", "1")
        if floq is None:
            out["stable"].attrs["missing_reason"] = "not computed: stability='none'"
    for name, (long_name, units, fill, reason) in DIAGNOSTICS.items():
        if name in solved:
            out[name] = _var(dims, np.asarray(solved[name]).reshape(shape), long_name, units)
        else:
            dtype = np.int64 if isinstance(fill, int) else float
            out[name] = _var(dims, np.full(shape, fill, dtype=dtype), long_name, units, missing_reason=reason)
    return out


def mark_unstable(solved: dict, feeds: np.ndarray | None = None) -> None:
    """Status ``unstable`` where a converged state has a non-negative Floquet exponent (or bound). With ``feeds``
    (a cochlea with mu > 0, where a state can be unstable) the sections below an unstable or failed one become
    ``input_not_converged``: their input is not a state the cochlea settles on (docs/numerics.md Sec. 2.6)."""
    floq = solved.get("floquet_max_real")
    if floq is not None:
        st = solved["status"]
        solved["status"] = np.where((st == OK) & ~(np.asarray(floq) < 0), UNSTABLE, st)
    if feeds is not None:
        st = solved["status"].copy()
        for j, src in enumerate(feeds):
            if src >= 0:
                st[:, j] = np.where((st[:, src] != OK) & (st[:, j] == OK), INPUT_NOT_CONVERGED, st[:, j])
        solved["status"] = st


def probe_alone(cochlea: Cochlea, stimulus: TwoTone, wp: float) -> np.ndarray:
    """The probe's response without suppressor, exactly (single-tone cascade, docs/numerics.md Sec. 2):
    complex u_j over ``probe_db`` (scalar or 1-D) x oscillator."""
    f = np.asarray(db_spl_to_amplitude(stimulus.probe_db)) * np.exp(1j * stimulus.probe_phase_rad)
    if cochlea.self_oscillating:  # the locked cascade: NaN where the probe alone does not entrain a section
        from .solvers.single_tone import locked_cascade

        return locked_cascade(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, np.full(np.shape(f), wp), f,
                              cochlea.feeds)[0]
    return single_tone_cascade(cochlea.cf_rad_s, cochlea.mu, cochlea.coupling, np.full(np.shape(f), wp), f,
                               cochlea.feeds)


def two_tone(cochlea: Cochlea, stimulus: TwoTone, wp: float, solved: dict, settings: dict) -> xr.Dataset:
    """The two-tone Dataset: spectrum over ``component``, A_j, B_j, the probe alone, suppression, status and
    diagnostics, over the stimulus' array axes x oscillator."""
    N = cochlea.n
    K = solved["K"]
    keep = stimulus.array_dims()
    full = stimulus.grid_shape()
    grid = tuple(size for name, size in zip(GRID_DIMS, full, strict=True) if name in keep)
    dims = (*keep, "oscillator")
    spec = solved["spectrum"].reshape(*grid, N, 2 * K + 1)
    probe, sup = spec[..., K], spec[..., K + 1]
    alone = probe_alone(cochlea, stimulus, wp)  # (probe_db?, N)
    alone_dims = ("probe_db", "oscillator") if stimulus.probe_db.ndim else ("oscillator",)
    variables = {
        "spectrum": _var((*dims, "component"), spec, "complex amplitude c_{j,n} of the component at "
                         "w_p + n (w_s - w_p)", AMPLITUDE_UNITS),
        "probe": _var(dims, probe, "complex response at the probe frequency, c_{j,0}", AMPLITUDE_UNITS),
        "suppressor": _var(dims, sup, "complex response at the suppressor frequency, c_{j,1}", AMPLITUDE_UNITS),
        "probe_amplitude": _var(dims, np.abs(probe), "A_j = |c_{j,0}|, response to the probe (paper Fig. 3A)",
                                AMPLITUDE_UNITS),
        "suppressor_amplitude": _var(dims, np.abs(sup), "B_j = |c_{j,1}|, response to the suppressor "
                                     "(paper Fig. 3B)", AMPLITUDE_UNITS),
        "probe_alone": _var(alone_dims, np.abs(alone), "A_j of the probe alone (no suppressor; exact single-tone "
                            "cascade)", AMPLITUDE_UNITS),
    }
    # broadcast by dimension name (Variables, no alignment): the probe alone against A_j
    ratio = variables["probe_amplitude"] / variables["probe_alone"].set_dims(
        dict(zip(dims, (*grid, N), strict=True))).transpose(*dims)
    variables["suppression_db"] = _var(dims, relative_db(ratio.values, 1.0, "amplitude"),
                                       "20 log10(A_j / A_j of the probe alone); negative = suppressed", DB,
                                       convention=CONVENTION_LABEL["amplitude"])
    variables.update(diagnostics(solved, (*grid, N), dims))
    # one constructor: assigning variables one by one merged (and copied) the whole Dataset each time
    ds = xr.Dataset(variables, coords=_coords(cochlea, stimulus, wp, K))
    ds.attrs.update(cochlea.attrs())
    ds.attrs.update(stimulus.attrs())
    ds.attrs.update(settings)
    ds.attrs["frame"] = "rotating with the probe: z_j = exp(i w_p t) sum_n c_n exp(i n (w_s - w_p) t)"
    return ds


def emissions(ds: xr.Dataset, cochlea: Cochlea, stimulus: TwoTone, solved: dict) -> xr.Dataset:
    """The emissions of a two-tone result with mu_q > 0 somewhere, over ``source`` (the emitting sections):
    ``locked`` (no emission line off the lattice: the tones entrain it), ``emission_hz`` (its frequency where it
    is not locked) and ``emission_amplitude`` (source x oscillator; 0 above the source, and where locked). The
    time domain measures them (docs/numerics.md Sec. 2.8); harmonic balance's periodic states are locked by
    definition, where the state solved (elsewhere NaN)."""
    keep = stimulus.array_dims()
    grid = tuple(ds.sizes[d] for d in keep)
    N, src = cochlea.n, np.flatnonzero(cochlea.mu > 0)
    status = np.asarray(solved["status"]).reshape(*grid, N)
    solved_ok = status[..., src] == OK
    if "emission_rad_s" in solved:  # known where the source converged: NaN, and not locked, elsewhere
        rad = np.where(solved_ok, np.asarray(solved["emission_rad_s"]).reshape(*grid, src.size), np.nan)
        amp = np.where(solved_ok[..., None], np.asarray(solved["emission_amplitude"]).reshape(*grid, src.size, N),
                       np.nan)
        how = ("the largest line within 30 % of the source's CF off the lattice w_p + n (w_s - w_p) and off the "
               "lines of emissions from above, above 1e-5 of its largest response, and below another source its "
               "phase free (a kick stays), else slaved: locked (time domain, docs/numerics.md Sec. 2.8)")
    else:
        rad = np.full((*grid, src.size), np.nan)
        amp = np.where(solved_ok[..., None], 0.0, np.nan) * np.ones(N)
        how = "harmonic balance: a periodic state is entrained (locked) wherever it solved"
    locked = solved_ok & np.isnan(rad)
    dims = (*keep, "source")
    variables = {
        "locked": _var(dims, locked, "the source has no line of its own: the tones (or an emission from above) "
                       "entrain it; False where unlocked or not solved (see status)", "1", method=how),
        "emission_hz": _var(dims, rad / (2 * np.pi), "frequency of the source's emission (NaN: locked or not "
                            "solved)", HZ),
        "emission_amplitude": _var((*dims, "oscillator"), amp, "amplitude of the source's emission line at each "
                                   "oscillator (0 above the source and where locked, NaN where not solved)",
                                   AMPLITUDE_UNITS),
    }
    source = xr.Variable("source", cochlea.oscillator[src], {"long_name": "the emitting section (mu > 0)",
                                                              "units": "1"})
    return ds.assign(variables).assign_coords(source=source)


def _coords(cochlea: Cochlea, stimulus: TwoTone, wp: float, K: int) -> dict:
    axes = stimulus.axes()
    n = np.arange(-K, K + 1)
    ratio = axes["sup_ratio"]
    rdim = ("sup_ratio",) if ratio.ndim else ()
    comp = wp + np.multiply.outer((ratio - 1.0) * wp, n)
    coords = {
        "sup_ratio": (rdim, ratio, {"long_name": "suppressor / probe frequency ratio w_s / w_p", "units": "1"}),
        "probe_db": (("probe_db",) if axes["probe_db"].ndim else (), axes["probe_db"],
                     {"long_name": "probe level", "units": LEVEL_UNITS}),
        "sup_db": (("sup_db",) if axes["sup_db"].ndim else (), axes["sup_db"],
                   {"long_name": "suppressor level (-inf: no suppressor)", "units": LEVEL_UNITS}),
        "component": ("component", n, {"long_name": "intermodulation index n (frequency w_p + n (w_s - w_p))",
                                       "units": "1"}),
        "component_rad_s": ((*rdim, "component"), comp, {"long_name": "frequency of component n", "units": RAD_S}),
        "component_hz": ((*rdim, "component"), comp / (2 * np.pi), {"long_name": "frequency of component n",
                                                                     "units": HZ}),
        "sup_rad_s": (rdim, ratio * wp, {"long_name": "suppressor frequency w_s", "units": RAD_S}),
        "sup_hz": (rdim, ratio * wp / (2 * np.pi), {"long_name": "suppressor frequency", "units": HZ}),
        "probe_rad_s": ((), wp, {"long_name": "probe frequency w_p", "units": RAD_S}),
        "probe_hz": ((), wp / (2 * np.pi), {"long_name": "probe frequency", "units": HZ}),
    }
    coords.update(cochlea.coords())
    return {k: xr.Variable(d, v, a) for k, (d, v, a) in coords.items()}


def tones(cochlea: Cochlea, stim: Tones, response: np.ndarray, solved: dict, settings: dict) -> xr.Dataset:
    """Dataset of a sum of tones: ``response`` / ``amplitude`` over (tone, oscillator), status, diagnostics."""
    dims = ("tone", "oscillator")
    variables = {
        "response": _var(dims, response, "complex response of z_j at each tone frequency (lab frame)",
                         AMPLITUDE_UNITS),
        "amplitude": _var(dims, np.abs(response), "|response|", AMPLITUDE_UNITS),
        **diagnostics(solved, (cochlea.n,), ("oscillator",)),
    }
    coords = {
        "tone": ("tone", np.arange(stim.n_tones), {"long_name": "tone index", "units": "1"}),
        "tone_rad_s": ("tone", stim.freq_rad_s, {"units": RAD_S, "long_name": "tone frequency"}),
        "tone_hz": ("tone", stim.freq_rad_s / (2 * np.pi), {"units": HZ, "long_name": "tone frequency"}),
        "tone_amplitude": ("tone", stim.amplitude, {"units": AMPLITUDE_UNITS, "long_name": "tone amplitude a_k"}),
        "tone_phase_rad": ("tone", stim.phase_rad, {"units": "rad", "long_name": "tone phase phi_k"}),
    }
    coords.update(cochlea.coords())
    ds = xr.Dataset(variables, coords={k: xr.Variable(d, v, a) for k, (d, v, a) in coords.items()})
    ds.attrs.update(cochlea.attrs())
    ds.attrs.update(settings)
    ds.attrs["hopfcochlea_version"] = __version__
    return ds
