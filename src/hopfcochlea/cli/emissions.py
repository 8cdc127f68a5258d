"""Above the bifurcation on the command line: ``spontaneous``, ``entrainment`` and ``emission-suppression``
(docs/numerics.md Secs. 2.6, 2.7); the model options with ``--mu-at J=MU`` make a section emit."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from ..errors import InputError, NotConvergedError
from .app import app, check_writable, json_text, show
from .options import JSON_OPT, ModelOptions, model_options, named
from .protocols import parse_ratios

OUT_OPT = Annotated[Path | None, typer.Option("--out", help="folder for the .nc and .png")]
SOURCE_OPT = Annotated[int | None, typer.Option("--oscillator", help="the emitting section (1-based) "
                                                "[default: the first that emits]")]
RATIOS_OPT = Annotated[str, typer.Option("--ratios", help="tone / emission frequency ratios START:STOP:N "
                                         "(log-spaced, r = 1 left out)")]


def _write(out: Path | None, name: str, ds, plot) -> list:
    if out is None:
        return []
    from ..experiments.render import render_png
    from ..io import to_netcdf

    return [to_netcdf(ds, out / f"{name}.nc"), render_png(plot, (ds,), out / f"{name}.png")]


def _source(cochlea, oscillator: int | None) -> int:
    from ..protocols.emissions import sources

    if oscillator is not None:
        return oscillator
    src = sources(cochlea)
    if src.size == 0:
        raise InputError("--oscillator: no section emits (mu <= 0 everywhere); make one with --mu-at J=MU, MU > 0")
    return int(src[0]) + 1


@app.command()
@model_options(probe=False)
def spontaneous(model: ModelOptions, as_json: JSON_OPT = False, out: OUT_OPT = None,
                noise: Annotated[float | None, typer.Option("--noise", help="noise intensity D in every section's "
                                                            "forcing: also the noisy emission spectrum")] = None,
                duration_s: Annotated[float | None, typer.Option("--duration-s", help="seconds of noisy silence "
                                                                 "for the spectrum (with --noise; 10 unless "
                                                                 "told)")] = None,
                seed: Annotated[int | None, typer.Option("--seed", help="the noise's seed (with --noise; 0 unless "
                                                         "told)")] = None) -> None:
    """The unforced cochlea's emissions: each emitting section's line at its CF, sqrt(mu) there, and the locked
    cascade it drives below it; with --noise, the noisy spectrum (psd in the .nc) and each line's peak."""
    from ..protocols.emissions import plot_spontaneous
    from ..protocols.emissions import spontaneous as solve
    from ..status import Status

    cochlea = model.cochlea()
    if noise is None and (duration_s is not None or seed is not None):  # an option that would do nothing
        raise InputError(f"{'--duration-s' if duration_s is not None else '--seed'}: only with --noise (the noisy "
                         "spectrum); without it the emissions are the exact unforced state")
    duration_s, seed = 10.0 if duration_s is None else duration_s, 0 if seed is None else seed
    if noise is not None:  # the arguments first: a bad one makes no --out folder
        named(lambda: _check_noise(cochlea, noise, duration_s, seed),
              {"noise": "--noise", "duration_s": "--duration-s", "seed": "--seed"})
    if out is not None:
        check_writable(out)
    ds = solve(cochlea) if noise is None else solve(cochlea, noise=noise, duration_s=duration_s, seed=seed)
    written = _write(out, "spontaneous", ds, plot_spontaneous)
    record = {"component_hz": ds.component_hz.values.tolist(), "source": ds.source.values.tolist(),
              "amplitude": ds.amplitude.values.tolist(),
              "status": [[Status(int(s)).name.lower() for s in row] for row in ds.status.values],
              "model": model.record(), "units": {"component_hz": "Hz", "amplitude": "input amplitude units "
                                                 "(0 dB SPL = 1e-4)"}, "written": [str(p) for p in written]}
    if noise is not None:
        peaks = [float(ds.freq_hz[int(np.argmax(ds.psd.isel(oscillator=int(s) - 1).values))])
                 for s in ds.source.values]
        record.update(noise=noise, duration_s=duration_s, seed=seed, spectrum_peak_hz=peaks,
                      resolution_hz=ds.attrs["resolution_hz"])
        record["units"].update(spectrum_peak_hz="Hz", resolution_hz="Hz")
    if as_json:
        typer.echo(json_text(record))
        return
    from rich.table import Table

    table = Table(title=f"spontaneous emissions of {cochlea.n} sections")
    for col in ("source", "frequency (Hz)", "|z| at the source", "largest |z| below", "status"):
        table.add_column(col, justify="right")
    for k in range(ds.sizes["component"]):
        s = int(ds.source[k])
        below = ds.amplitude.values[k, s:][np.isfinite(ds.amplitude.values[k, s:])]
        st = sorted({Status(int(v)).name.lower() for v in ds.status.values[k]})
        table.add_row(str(s), f"{float(ds.component_hz[k]):.6g}", f"{float(ds.amplitude[k, s - 1]):.6g}",
                      f"{below.max():.6g}" if below.size else "-", ", ".join(st))
    show(table)
    if noise is not None:
        for s_, f in zip(ds.source.values, record["spectrum_peak_hz"], strict=True):
            typer.echo(f"noisy spectrum at section {int(s_)}: peak at {f:.6g} Hz ({ds.attrs['resolution_hz']:.3g} Hz "
                       "bins)")
    if not ds.sizes["component"]:
        typer.echo("no section emits (mu <= 0 everywhere); make one with --mu-at J=MU, MU > 0")
    for p in written:
        typer.echo(f"wrote {p}")


@app.command()
@model_options(probe=False)
def entrainment(model: ModelOptions, oscillator: SOURCE_OPT = None, ratios: RATIOS_OPT = "0.5:2:41",
                as_json: JSON_OPT = False, out: OUT_OPT = None) -> None:
    """The Arnold tongue of an emission: per tone frequency the lowest level that locks it (exact) and the
    emission's frequency 1 dB below that level (pulled toward the tone or pushed away)."""
    from ..protocols.emissions import entrainment as solve
    from ..protocols.emissions import plot_entrainment, source_arguments
    from ..status import Status

    cochlea = model.cochlea()
    j = _source(cochlea, oscillator)
    r, _ = parse_ratios(ratios)
    f = r * float(cochlea.cf_hz[j - 1]) if 1 <= j <= cochlea.n else r
    named(lambda: source_arguments(cochlea, j, "tone_hz", f), {"oscillator": "--oscillator", "tone_hz": "--ratios"})
    if out is not None:
        check_writable(out)
    ds = solve(cochlea, j, f)
    written = _write(out, "entrainment", ds, plot_entrainment)
    record = {"tone_hz": f.tolist(), "lock_db": ds.lock_db.values.tolist(), "adler_db": ds.adler_db.values.tolist(),
              "pull_hz": ds.pull_hz.values.tolist(),
              "pull_status": [Status(int(v)).name.lower() for v in ds.pull_status.values],
              "emission_hz": ds.attrs["emission_hz"], "oscillator": j,
              "model": model.record(), "units": {"tone_hz": "Hz", "lock_db": "dB SPL", "adler_db": "dB SPL",
                                                 "pull_hz": "Hz", "emission_hz": "Hz"},
              "written": [str(p) for p in written]}
    if as_json:
        typer.echo(json_text(record))
        _unsolved(record["pull_status"], "pull_hz")
        return
    from rich.table import Table

    table = Table(title=f"entrainment of the emission of section {j} ({ds.attrs['emission_hz']:.6g} Hz)")
    for col in ("tone (Hz)", "lock level (dB SPL)", "Adler (dB SPL)", "emission 1 dB below (Hz)"):
        table.add_column(col, justify="right")
    for k in range(f.size):
        table.add_row(f"{f[k]:.6g}", f"{float(ds.lock_db[k]):.4f}", f"{float(ds.adler_db[k]):.4f}",
                      f"{float(ds.pull_hz[k]):.6g}")
    show(table)
    for p in written:
        typer.echo(f"wrote {p}")
    _unsolved(record["pull_status"], "pull_hz")


def _unsolved(status: list[str], what: str) -> None:
    """Exit 3 with one line when a row's value could not be computed (it is NaN, with its status, above)."""
    bad = [s for s in status if s not in ("ok", "entrained")]
    if bad:
        raise NotConvergedError(f"{what}: {len(bad)} of {len(status)} rows not solved ({', '.join(sorted(set(bad)))})")


@app.command("emission-suppression")
@model_options(probe=False)
def emission_suppression(model: ModelOptions, oscillator: SOURCE_OPT = None, ratios: RATIOS_OPT = "0.5:2:41",
                         criterion_db: Annotated[float, typer.Option("--criterion-db", help="suppression of the "
                                                                     "emission, dB")] = 3.0,
                         as_json: JSON_OPT = False, out: OUT_OPT = None) -> None:
    """The emission's suppression tuning curve: per suppressor frequency the level at which the emission at its
    source has fallen by the criterion (an entrained emission counts as fully suppressed), and the growth."""
    from ..protocols.emission_suppression import EmissionStatus, criterion, plot
    from ..protocols.emission_suppression import emission_suppression as solve
    from ..protocols.emissions import source_arguments

    cochlea = model.cochlea()
    j = _source(cochlea, oscillator)
    r, _ = parse_ratios(ratios)
    f = r * float(cochlea.cf_hz[j - 1]) if 1 <= j <= cochlea.n else r
    named(lambda: (source_arguments(cochlea, j, "sup_hz", f), criterion(criterion_db)),
          {"oscillator": "--oscillator", "sup_hz": "--ratios", "criterion_db": "--criterion-db"})
    if out is not None:
        check_writable(out)
    ds = solve(cochlea, j, f, criterion_db)
    written = _write(out, "emission_suppression", ds, plot)
    status = [EmissionStatus(int(s)).name.lower() for s in ds.status.values]
    record = {"sup_hz": f.tolist(), "threshold_db": ds.threshold_db.values.tolist(),
              "growth_db_per_db": ds.growth_db_per_db.values.tolist(), "lock_db": ds.lock_db.values.tolist(),
              "status": status, "emission_hz": ds.attrs["emission_hz"], "oscillator": j,
              "criterion_db": criterion_db, "model": model.record(),
              "units": {"sup_hz": "Hz", "threshold_db": "dB SPL", "lock_db": "dB SPL", "emission_hz": "Hz",
                        "growth_db_per_db": "dB of emission suppression per dB of suppressor level"},
              "written": [str(p) for p in written]}
    if as_json:
        typer.echo(json_text(record))
        _unsolved(status, "threshold_db")
        return
    from rich.table import Table

    table = Table(title=f"suppression of the emission of section {j} ({ds.attrs['emission_hz']:.6g} Hz) by "
                        f"{criterion_db:g} dB")
    for col in ("suppressor (Hz)", "threshold (dB SPL)", "growth (dB/dB)", "lock level (dB SPL)", "status"):
        table.add_column(col, justify="right")
    for k in range(f.size):
        table.add_row(f"{f[k]:.6g}", f"{float(ds.threshold_db[k]):.3f}", f"{float(ds.growth_db_per_db[k]):.4f}",
                      f"{float(ds.lock_db[k]):.3f}", status[k])
    show(table)
    for p in written:
        typer.echo(f"wrote {p}")
    _unsolved(status, "threshold_db")


def _check_noise(cochlea, noise: float, duration_s: float, seed: int) -> None:
    """--noise, --duration-s and --seed checked before anything runs."""
    from ..errors import real_scalar
    from ..sound.plan import noise_intensity

    noise_intensity(noise, cochlea.n)
    T = real_scalar("duration_s", duration_s)
    if not (np.isfinite(T) and T > 0):
        raise InputError(f"duration_s: need a finite positive duration, got {duration_s!r}")
    if seed < 0:
        raise InputError(f"seed: need an integer >= 0, got {seed!r}")
