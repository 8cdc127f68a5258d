"""The paper's commands: ``hopfcochlea steady | reproduce | theory``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from .._version import __version__
from ..errors import InputError, NotConvergedError
from .app import EXIT_NOT_CONVERGED, CliError, app, check_writable, fmt, json_text, show
from .options import JSON_OPT, METHOD_OPT, Method, ModelOptions, model_options, parse_range


def _levels(text: str, option: str):
    lev = parse_range(text, option)
    return float(lev[0]) if lev.size == 1 else lev


@app.command()
@model_options
def steady(
    model: ModelOptions,
    probe_db: Annotated[str, typer.Option("--probe-db", help="probe level(s), dB SPL: L or START:STOP[:STEP]")] = "30",
    sup_ratio: Annotated[float, typer.Option("--sup-ratio", help="suppressor / probe frequency ratio r")] = 8.0,
    sup_db: Annotated[str, typer.Option("--sup-db", help="suppressor level(s), dB SPL: L or START:STOP[:STEP]")] = "60",
    method: METHOD_OPT = Method.auto,
    rtol: Annotated[float, typer.Option("--rtol", help="relative tolerance (time domain)")] = 1e-6,
    max_time: Annotated[float | None, typer.Option("--max-time", help="simulated-time budget per oscillator, s "
                                                   "(time domain) [default: 30]")] = None,
    as_json: JSON_OPT = False,
) -> None:
    """Two-tone steady state: probe and suppressor amplitudes A_j, B_j, suppression re the probe alone."""
    import numpy as np

    from ..steady import steady_state
    from ..stimulus import TwoTone
    from ..units import CONVENTION_LABEL, DB, HZ, LEVEL_UNITS, RAD_S

    cochlea = model.cochlea()
    stim = TwoTone(_levels(probe_db, "--probe-db"), _levels(sup_db, "--sup-db"), sup_ratio,
                   probe_oscillator=model.probe_oscillator)
    if max_time is not None and method.value != "time":
        raise InputError("--max-time: applies to --method time only")
    ds = steady_state(cochlea, stim, method=method.value, rtol=rtol, strict=False, max_time_s=max_time)
    ok = ds.status.values == 0
    nan = np.where(ok, 1.0, np.nan)  # a failed point is shown as NaN, never as a number

    def values(name):
        return (ds[name].values * nan).tolist()

    from ..status import Status

    record = {
        "hopfcochlea_version": __version__, "method": ds.attrs["method"], "model": model.record(),
        "probe_db": stim.probe_db.tolist(), "sup_db": stim.sup_db.tolist(), "sup_ratio": sup_ratio,
        "dims": list(ds.probe_amplitude.dims),
        "probe_rad_s": float(ds.probe_rad_s), "probe_hz": float(ds.probe_hz),
        "sup_rad_s": float(ds.sup_rad_s), "sup_hz": float(ds.sup_hz),
        "oscillator": ds.oscillator.values.tolist(), "cf_rad_s": ds.cf_rad_s.values.tolist(),
        "cf_hz": ds.cf_hz.values.tolist(),
        "probe_amplitude": values("probe_amplitude"), "suppressor_amplitude": values("suppressor_amplitude"),
        "dp_2fp_minus_fs_amplitude": (np.abs(ds.spectrum.sel(component=-1).values) * nan).tolist(),
        "probe_alone": ds.probe_alone.values.tolist(), "suppression_db": values("suppression_db"),
        "status": [[Status(int(s)).name.lower() for s in row] for row in ds.status.values.reshape(-1, cochlea.n)],
        "converged": ds.converged.values.tolist(), "stable": ds.stable.values.tolist(),
        "problems": ds.attrs["problems"],
        "units": {"probe_db": LEVEL_UNITS, "sup_db": LEVEL_UNITS, "probe_rad_s": RAD_S, "probe_hz": HZ,
                  "sup_rad_s": RAD_S, "sup_hz": HZ, "cf_rad_s": RAD_S, "cf_hz": HZ,
                  "probe_amplitude": ds.probe_amplitude.attrs["units"],
                  "suppressor_amplitude": ds.suppressor_amplitude.attrs["units"],
                  "dp_2fp_minus_fs_amplitude": ds.probe_amplitude.attrs["units"],
                  "probe_alone": ds.probe_alone.attrs["units"],
                  "suppression_db": f"{DB} (20 log10 A / A_alone, {CONVENTION_LABEL['amplitude']})"},
    }
    if "source" in ds.coords:  # mu > 0 somewhere: each emitting section's emission (NaN where not solved)
        solved = ok.all(axis=-1)[..., None]
        record.update(source=ds.source.values.tolist(), locked=ds.locked.values.tolist(),
                      emission_hz=np.where(solved, ds.emission_hz.values, np.nan).tolist(),
                      emission_amplitude=np.where(solved[..., None], ds.emission_amplitude.values, np.nan).tolist())
        record["units"].update(emission_hz=HZ, emission_amplitude=ds.emission_amplitude.attrs["units"])
    if as_json:
        typer.echo(json_text(record))
    else:
        _steady_table(ds, model.probe_oscillator, sup_ratio, nan)
        if "source" in ds.coords:
            _emission_lines(ds, ok)
    if not ok.all():
        # the API's spellings of the remedies, as the command line spells them
        raise CliError(ds.attrs["problems"].replace("method='hb'", "--method hb").replace("max_time_s", "--max-time"),
                       EXIT_NOT_CONVERGED)


def _emission_lines(ds, ok) -> None:
    import numpy as np
    from rich.console import Console

    console = Console()
    solved = ok.all(axis=-1)
    for i, q in enumerate(ds.source.values):
        hz, locked = ds.emission_hz.values[..., i], ds.locked.values[..., i]
        amp = ds.emission_amplitude.values[..., i, int(q) - 1]
        for k in np.ndindex(hz.shape):
            where = "".join(f" {d}={float(ds[d].values[k[n]]):g}" for n, d in enumerate(ds.emission_hz.dims[:-1]))
            text = ("not solved" if not solved[k] else
                    "locked (no line of its own: the tones or an emission from above entrain it)" if locked[k] else
                    f"{hz[k]:.9g} Hz, amplitude {amp[k]:.7e} at the source")
            console.print(f"emission of oscillator {int(q)}{where}: {text}")


def _steady_table(ds, j: int, sup_ratio: float, nan) -> None:
    import numpy as np
    from rich.table import Table

    from ..status import Status

    dp = np.abs(ds.spectrum.sel(component=-1)) * nan
    sweep = [d for d in ds.probe_amplitude.dims if d != "oscillator"]
    title = (f"{ds.attrs['method']}: probe at {float(ds.probe_hz):.6g} Hz ({float(ds.probe_rad_s):.6g} rad/s), "
             f"suppressor at r = {sup_ratio!r} ({float(ds.sup_hz):.6g} Hz)")
    if sweep:  # one row per grid point, at the probe place
        sel = {"oscillator": j}
        cols = [*sweep, f"A_{j} (probe)", f"B_{j} (suppressor)", "suppression dB", "DP 2fp-fs", "status"]
        flat = {d: np.broadcast_to(ds[d].values[(...,) + (None,) * (len(sweep) - 1 - i)],
                                   ds.probe_amplitude.isel(oscillator=0).shape).ravel() for i, d in enumerate(sweep)}
        rows = [[f"{flat[d][k]:g}" for d in sweep] for k in range(next(iter(flat.values())).size)]
        title += f", oscillator {j}"
    else:
        sel = {}
        cols = ["j", "CF (Hz)", "CF (rad/s)", "A_j (probe)", "B_j (suppressor)", "suppression dB", "DP 2fp-fs",
                "status"]
        rows = [[str(o), f"{h:.6g}", f"{w:.6g}"] for o, h, w in
                zip(ds.oscillator.values, ds.cf_hz.values, ds.cf_rad_s.values, strict=True)]
        title += (f"; probe {float(ds.probe_db):g} dB SPL, suppressor {float(ds.sup_db):g} dB SPL")
    a = (ds.probe_amplitude * nan).sel(sel).values.ravel()
    b = (ds.suppressor_amplitude * nan).sel(sel).values.ravel()
    s = (ds.suppression_db * nan).sel(sel).values.ravel()
    d = dp.sel(sel).values.ravel()
    st = ds.status.sel(sel).values.ravel()
    table = Table(title=title)
    for col in cols:
        table.add_column(col, justify="right")
    for k, row in enumerate(rows):
        table.add_row(*row, fmt(a[k], ".7e"), fmt(b[k], ".7e"), fmt(s[k], ".3f"), fmt(d[k], ".3e"),
                      Status(int(st[k])).name.lower())
    show(table)


@app.command()
@model_options
def reproduce(
    model: ModelOptions,
    out: Annotated[Path, typer.Option("--out", help="output folder")] = Path("figures"),
    levels: Annotated[str, typer.Option("--levels", help="suppressor levels START:STOP[:STEP], dB SPL")] = "30:100:1",
    method: METHOD_OPT = Method.auto,
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL (paper: 30)")] = 30.0,
) -> None:
    """Recompute the paper's figures and claims; write PNG + netCDF files, report.md and claims.json."""
    import numpy as np
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from ..experiments import reproduce as rep
    from ..experiments.render import Renderer
    from ..steady import require_quiescent

    lev = np.atleast_1d(parse_range(levels, "--levels"))
    if lev.size < 2:
        raise InputError("--levels: need at least two suppressor levels")
    cochlea = model.cochlea()
    require_quiescent(cochlea)
    if not np.isfinite(probe_db):
        raise InputError("--probe-db: must be finite")
    check_writable(out)
    failures = []
    with Renderer(workers=min(2, os.cpu_count() or 1) if (os.cpu_count() or 1) > 1 else 0) as renderer, \
            Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                     TimeElapsedColumn(), transient=False, redirect_stdout=False) as progress:
        solves = progress.add_task("steady states", total=None, visible=False)

        def follow(done: int, total: int) -> None:
            progress.update(solves, completed=done, total=total, visible=done < total)

        steps = rep.steps(cochlea, lev, method.value, model.probe_oscillator, probe_db,
                          progress=follow if method.value == "time" else False)
        task = progress.add_task("reproducing", total=len(steps) + 1)
        results: dict = {}
        for step in steps:
            progress.update(task, description=f"computing {step.name}")
            try:
                written = step.run(results, out, renderer.submit)
            except NotConvergedError as exc:
                failures.append(f"{step.name}: {exc}")
                written = []
            for path in written:
                progress.console.print(f"wrote {path}")
            progress.advance(task)
        progress.update(task, description="drawing figures")
        for path in renderer.done():
            progress.console.print(f"wrote {path}")
        progress.advance(task)
    if failures:
        raise CliError(f"{len(failures)} step(s) did not converge; first: {failures[0]}", EXIT_NOT_CONVERGED)


@app.command()
def theory(
    sup_ratio: Annotated[float, typer.Option("--sup-ratio", "--ratio",
                                             help="suppressor / probe frequency ratio r")] = 0.125,
    sup_db: Annotated[str, typer.Option("--sup-db", help="suppressor levels START:STOP[:STEP], dB SPL")] = "30:140:5",
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL")] = 30.0,
    mu: Annotated[float, typer.Option("--mu", help="bifurcation parameter mu (<= 0)")] = -0.05,
    as_json: JSON_OPT = False,
) -> None:
    """Two-oscillator theory (paper Sec. IV): probe response at the probe place, exact two-mode and approximate."""
    import numpy as np

    from .. import theory as th
    from ..units import CONVENTION_LABEL, LEVEL_UNITS

    lev = np.atleast_1d(parse_range(sup_db, "--sup-db"))
    if lev.size < 2:
        raise InputError("--sup-db: need at least two levels to fit a slope")
    ds = th.probe_response(probe_db, lev, sup_ratio, mu=mu)
    approx = th.asymptotic_slope(ds, "probe_approx")
    exact = th.asymptotic_slope(ds, "probe_exact")
    record = {
        "hopfcochlea_version": __version__, "sup_ratio": sup_ratio, "side": ds.attrs["side"], "probe_db": probe_db,
        "mu": mu, "sup_db": lev.tolist(),
        "probe_amplitude_exact": ds.probe_exact.values.tolist(),
        "probe_amplitude_approx": ds.probe_approx.values.tolist(),
        "asymptotic_slope_approx": approx["paper"], "asymptotic_slope_exact": exact["paper"],
        "asymptotic_slope_approx_amplitude_db": approx["amplitude"],
        "asymptotic_slope_exact_amplitude_db": exact["amplitude"],
        "slope_fit_range_db": approx["range"], "slope_fit_points": approx["n_points"],
        "approximation": ds.attrs["approximation"],
        "units": {"sup_db": LEVEL_UNITS, "probe_db": LEVEL_UNITS,
                  "probe_amplitude_exact": ds.probe_exact.attrs["units"],
                  "probe_amplitude_approx": ds.probe_approx.attrs["units"],
                  "asymptotic_slope_approx": f"dB/dB ({CONVENTION_LABEL['paper']})",
                  "asymptotic_slope_exact": f"dB/dB ({CONVENTION_LABEL['paper']})",
                  "asymptotic_slope_approx_amplitude_db": f"dB/dB ({CONVENTION_LABEL['amplitude']})",
                  "asymptotic_slope_exact_amplitude_db": f"dB/dB ({CONVENTION_LABEL['amplitude']})"},
    }
    if as_json:
        typer.echo(json_text(record))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"two-oscillator theory, r = {sup_ratio!r} ({ds.attrs['side']}), probe {probe_db:g} dB SPL, "
                        f"mu = {mu:g}")
    for col in ("sup dB SPL", "A exact (two-mode)", f"A approx ({ds.attrs['approximation']})"):
        table.add_column(col, justify="right")
    for i, L in enumerate(record["sup_db"]):
        table.add_row(f"{L:g}", f"{record['probe_amplitude_exact'][i]:.6e}",
                      f"{record['probe_amplitude_approx'][i]:.6e}")
    show(table)
    console = Console()
    lo, hi = approx["range"]
    console.print(f"asymptotic slope of A over {lo:g}-{hi:g} dB SPL ({approx['n_points']} levels), dB/dB:\n"
                  f"  exact two-mode      {exact['paper']:.4f} (paper convention, 10 log10)   "
                  f"{exact['amplitude']:.4f} (20 log10)\n"
                  f"  paper approximation {approx['paper']:.4f} (paper convention, 10 log10)   "
                  f"{approx['amplitude']:.4f} (20 log10)")
