"""``hopfcochlea sweep``: a TOML-defined study into one zarr store, locally or on a Dask cluster, resumable."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from .app import EXIT_NOT_CONVERGED, CliError, app, json_text
from .options import JSON_OPT


@app.command()
def sweep(
    config: Annotated[str | None, typer.Argument(help="sweep file (TOML); with --example: the protocol")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="result store (zarr folder); run again to resume")]
    = None,
    workers: Annotated[int | None, typer.Option("--workers", help="local worker processes [default: cores]")]
    = None,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="address of a Dask scheduler, e.g. "
                                                  "tcp://127.0.0.1:8786 (instead of local workers)")] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="print tasks, dimensions and a time estimate")]
    = False,
    example: Annotated[bool, typer.Option("--example", help="print a commented example sweep file for the "
                                          "protocol given as CONFIG (steady, tuning, distortion, listen)")] = False,
    retry_failed: Annotated[bool, typer.Option("--retry-failed", help="run the tasks that failed before again")]
    = False,
    as_json: JSON_OPT = False,
) -> None:
    """Run a sweep: every grid point of CONFIG through its protocol, written to --out as it finishes. Exit 3
    if any task failed (after writing everything else)."""
    from ..sweep.examples import EXAMPLES

    given = {"--out": out is not None, "--workers": workers is not None, "--scheduler": scheduler is not None,
             "--retry-failed": retry_failed}
    if example:
        for option in ("--dry-run", "--json", *given):
            if {"--dry-run": dry_run, "--json": as_json, **given}[option]:
                raise InputError(f"{option}: does not apply with --example; leave it out")
        name = config or "steady"
        if name not in EXAMPLES:
            raise InputError(f"--example: protocols are {', '.join(EXAMPLES)}, got {name!r}")
        typer.echo(EXAMPLES[name], nl=False)
        return
    if config is None:
        raise InputError("CONFIG: give a sweep file (hopfcochlea sweep --example prints one)")
    from ..sweep import config as sweep_config

    cfg = sweep_config.load(config)
    if dry_run:
        for option in ("--out", "--scheduler", "--retry-failed"):
            if given[option]:
                raise InputError(f"{option}: does not apply with --dry-run (nothing is run or written); leave it out")
        _dry_run(cfg, workers, as_json)
        return
    if out is None:
        raise InputError("--out: give the result store, e.g. --out result.zarr")
    if workers is not None and scheduler is not None:
        raise InputError("--workers: does not apply with --scheduler (the cluster has its workers); leave it out")
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from ..sweep.execute import run_sweep

    with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[failed]} failed"),
                  TimeRemainingColumn(), transient=True, disable=as_json, console=Console(stderr=True)) as bar:
        task = bar.add_task("sweep", total=cfg.n_tasks, failed=0)
        try:
            summary = run_sweep(cfg, out, workers, scheduler, retry_failed=retry_failed,
                                progress=lambda done, failed, total: bar.update(task, completed=done, failed=failed))
        except Exception as exc:  # a worker process died (killed, out of memory) or the cluster gave up on a task
            if type(exc).__name__ not in ("BrokenProcessPool", "KilledWorker"):
                raise
            raise CliError(f"a worker died ({type(exc).__name__}); every task finished before is in {out}: run the "
                           "same command again to resume", EXIT_NOT_CONVERGED) from None
    failed = summary.failed_in_store
    record = {"total": summary.total, "computed": summary.computed, "skipped": summary.skipped,
              "failed": failed, "seconds": summary.seconds, "out": str(out)}
    typer.echo(json_text(record) if as_json else summary.line(out))
    if failed:
        raise CliError(f"{failed} of {summary.total} tasks failed (see task_status and task_message in {out}); "
                       "the others are written", EXIT_NOT_CONVERGED)


def _dry_run(cfg, workers: int | None, as_json: bool) -> None:
    """Run the first task here, timed: its dimensions, and the run time it implies."""
    import os

    from ..sweep.tasks import compute_task

    t = time.perf_counter()
    index = next(iter(cfg.tasks()))
    _, record, coords, message, _, _ = compute_task(cfg.text, index)
    seconds = time.perf_counter() - t
    n = int(workers or os.cpu_count() or 1)
    dims = dict(zip(cfg.axes, cfg.shape, strict=True))
    if record is not None:
        for _, (vdims, a, _) in record.items():
            dims.update({d: s for d, s in zip(vdims, a.shape, strict=True) if d not in dims})
    info = {"protocol": cfg.protocol, "tasks": cfg.n_tasks, "dims": dims, "first_task_seconds": seconds,
            "estimate_seconds": seconds * cfg.n_tasks / n, "workers": n,
            "first_task": "ok" if record is not None else message}
    if as_json:
        typer.echo(json_text(info))
    else:
        typer.echo(f"{cfg.n_tasks} tasks ({cfg.protocol}); result dimensions: "
                   + ", ".join(f"{k} {v}" for k, v in dims.items()))
        typer.echo(f"first task: {seconds:.3g} s ({info['first_task']}); estimate on {n} worker(s): "
                   f"{info['estimate_seconds']:.3g} s (tasks at other grid points may cost more or less)")
    if record is None:
        raise CliError(f"the first task fails: {message}", EXIT_NOT_CONVERGED)
