"""``hopfcochlea tuning``: the two-tone suppression tuning curve of the probe place."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from .cli import _check_writable, _json, app
from .cli_options import JSON_OPT, ModelOptions, model_options
from .errors import InputError


class Convention(StrEnum):
    amplitude = "amplitude"
    paper = "paper"


def parse_ratios(text: str):
    """``START:STOP:N``: N log-spaced ratios from START to STOP, r = 1 (the probe itself) left out."""
    import numpy as np

    parts = str(text).split(":")
    try:
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        raise InputError(f"--ratios: need START:STOP:N (N log-spaced ratios), got {text!r}") from None
    if len(parts) != 3 or not (np.isfinite(start) and np.isfinite(stop) and 0 < start < stop) or n < 1:
        raise InputError(f"--ratios: need 0 < START < STOP and N >= 1, got {text!r}")
    r = np.geomspace(start, stop, n)
    r = r[~np.isclose(r, 1.0, rtol=1e-12, atol=0.0)]
    if r.size == 0:
        raise InputError(f"--ratios: {text!r} holds no ratio other than 1")
    return r


@app.command()
@model_options
def tuning(
    model: ModelOptions,
    probe_db: Annotated[float, typer.Option("--probe-db", help="probe level, dB SPL")] = 30.0,
    criterion_db: Annotated[float, typer.Option("--criterion-db", help="suppression criterion, dB")] = 1.0,
    ratios: Annotated[str, typer.Option("--ratios", help="suppressor/probe ratios START:STOP:N (log-spaced)")]
    = "0.1:10:101",
    max_db: Annotated[float, typer.Option("--max-db", help="highest suppressor level searched, dB SPL")] = 120.0,
    convention: Annotated[Convention, typer.Option("--convention", case_sensitive=False,
                                                   help="amplitude (20 log10) or paper (10 log10)")]
    = Convention.amplitude,
    as_json: JSON_OPT = False,
    out: Annotated[Path | None, typer.Option("--out", help="folder for tuning.nc and tuning.png")] = None,
) -> None:
    """Suppression tuning curve: for each suppressor frequency, the level that suppresses the probe at its CF
    place by the criterion, relative to the probe alone (and the growth rate above it)."""
    from .protocols.suppression import TuningStatus, plot, suppression_tuning

    r = parse_ratios(ratios)
    cochlea = model.cochlea()
    if out is not None:
        _check_writable(out)
    ds = suppression_tuning(cochlea, probe_db, model.probe_oscillator, criterion_db, r, max_db,
                            convention=convention.value)
    written = []
    if out is not None:
        from .experiments.render import render_png
        from .io import to_netcdf

        written = [to_netcdf(ds, out / "tuning.nc"), render_png(plot, (ds,), out / "tuning.png")]
    status = [TuningStatus(int(s)).name.lower() for s in ds.status.values]
    record = {"sup_ratio": ds.sup_ratio.values.tolist(), "sup_hz": ds.sup_hz.values.tolist(),
              "threshold_db": ds.threshold_db.values.tolist(), "growth_db_per_db": ds.growth_db_per_db.values.tolist(),
              "status": status, "probe_db": probe_db, "probe_hz": ds.attrs["probe_hz"],
              "probe_oscillator": model.probe_oscillator, "criterion_db": criterion_db, "convention": convention.value,
              "units": {"sup_hz": "Hz", "threshold_db": "dB SPL", "probe_hz": "Hz",
                        "growth_db_per_db": "dB of suppression per dB of suppressor level"},
              "written": [str(p) for p in written]}
    if as_json:
        typer.echo(_json(record))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"suppression of the probe ({probe_db:g} dB SPL at {ds.attrs['probe_hz']:.6g} Hz, oscillator "
                        f"{model.probe_oscillator}) by {criterion_db:g} dB, {convention.value} convention")
    for col in ("r", "suppressor (Hz)", "threshold (dB SPL)", "growth (dB/dB)", "status"):
        table.add_column(col, justify="right")
    for i, s in enumerate(status):
        table.add_row(f"{record['sup_ratio'][i]:.4g}", f"{record['sup_hz'][i]:.6g}",
                      f"{record['threshold_db'][i]:.3f}", f"{record['growth_db_per_db'][i]:.3f}", s)
    Console().print(table)
    for p in written:
        typer.echo(f"wrote {p}")
