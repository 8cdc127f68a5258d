"""Rendering figures to PNG: each file is written to a temporary name and renamed into place, so an
interrupted run never leaves a half-written figure. ``Renderer`` draws in a forked worker process while
the caller goes on computing (drawing is a third of ``reproduce``'s wall time; the machine has 2 cores)."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path

from ..io import atomic_path

DPI = 110


def render_png(plot: Callable, args: tuple, path: Path) -> Path:
    """``plot(*args)`` -> Figure, saved atomically to ``path``."""
    fig = plot(*args)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return path


class Renderer:
    """``submit(plot, args, path)``; ``done()`` yields the written paths in submission order (re-raising a
    worker's error). ``workers=0``, or a platform without ``fork``, renders inline."""

    def __init__(self, workers: int = 1) -> None:
        self._jobs: list[Future | Path] = []
        self._pool = None
        if workers > 0 and "fork" in multiprocessing.get_all_start_methods():
            self._pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"))

    def submit(self, plot: Callable, args: tuple, path: Path) -> None:
        if self._pool is None:
            self._jobs.append(render_png(plot, args, path))
        else:
            self._jobs.append(self._pool.submit(render_png, plot, args, path))

    def done(self) -> Iterator[Path]:
        jobs, self._jobs = self._jobs, []
        for job in jobs:
            yield job if isinstance(job, Path) else job.result()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
