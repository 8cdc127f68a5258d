"""Running a sweep: tasks on local worker processes or a Dask distributed cluster, results written as they come.

A worker computes a task and writes its data chunks (``task_in_worker``: its own chunks, never shared);
the parent creates the store and is the only writer of the bookkeeping (``store.SweepStore``), which it records
after the worker returns. At most ``4 x workers`` tasks are in flight, so a study of 10^6 tasks
needs no more memory than one of 10. A task that fails is recorded (``task_status``, ``task_message``) and the
sweep goes on.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass

from ..errors import InputError
from .config import SweepConfig
from .store import SweepStore, write_record
from .tasks import compute_task, describe


@dataclass(frozen=True)
class Summary:
    """What a run did: tasks in the grid, already done before it, computed now, failed now."""

    total: int
    skipped: int
    computed: int
    failed: int
    seconds: float
    write_seconds: float = 0.0  # in the workers, writing their chunks
    failed_in_store: int = 0  # failed tasks recorded in the store, those of earlier runs included

    def line(self, out) -> str:
        return (f"{self.total} tasks: {self.computed} computed ({self.failed} failed), {self.skipped} already "
                f"done, in {self.seconds:.1f} s -> {out}")


#: Thread counts of the numerical libraries in local workers: one core each, so N workers use N cores.
_ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
                                "HOPFCOCHLEA_THREADS")}


def task_in_worker(text: str, index: tuple[int, ...], store: str) -> tuple:
    """Run one task and write its data chunks into the existing store (they are its own: chunk-aligned, safe
    beside other workers). Returns (index, ok, message, compute seconds, write seconds, permanent): the parent
    records the bookkeeping."""
    index, record, _, message, seconds, permanent = compute_task(text, index)
    if record is None:
        return index, False, message, seconds, 0.0, permanent
    t = time.perf_counter()
    try:
        write_record(store, text, index, record)
    except Exception as exc:  # a full disk, a vanished store: not the task's fault, so tried again on resume
        return index, False, f"writing the result: {describe(exc)}", seconds, time.perf_counter() - t, False
    return index, True, "", seconds, time.perf_counter() - t, True


def _worker_start(parent: int, protocol: str, method: str | None) -> None:
    """In each new worker: die with the parent (a parent killed alone must not leave workers writing into a
    store a resumed run is using), then import and load what a task needs while the parent computes its first
    task."""
    import signal

    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG (Linux)
    except (OSError, AttributeError):
        import threading

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(0.5)
            os._exit(1)

        threading.Thread(target=watch, daemon=True).start()
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
    import numcodecs.blosc  # noqa: F401  (zarr and its codecs: 0.15 s of imports a first write would pay)
    import zarr  # noqa: F401

    from .. import steady  # noqa: F401
    from . import chunks, store, tasks  # noqa: F401

    try:
        tasks.warm_up(protocol, method)
    except Exception:  # only a head start: a failure here must not break the pool (the task says what is wrong)
        pass


def _noop() -> None:
    return None


@contextmanager
def _pool(workers: int, protocol: str, method: str | None) -> Iterator:
    """A pool of spawned worker processes (nothing inherited from the parent's threads), each single-threaded,
    already importing the package."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    os.environ.update(_ONE_THREAD)  # inherited by the workers spawned now
    restored = False
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_start, initargs=(os.getpid(), protocol, method)) as pool:
            for _ in range(workers):  # one submission per worker spawns them all now
                pool.submit(_noop)
            _restore(saved)  # the parent's own first task keeps every core
            restored = True
            yield pool
    finally:
        if not restored:
            _restore(saved)


def _restore(saved: dict) -> None:
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _local(pool, text: str, pending: list, store: str, workers: int) -> Iterator[tuple]:
    """Results from the local pool, at most 4 tasks per worker in flight."""
    from concurrent.futures import FIRST_COMPLETED, wait

    todo = iter(pending)
    live = set()
    while True:
        while len(live) < 4 * workers:
            ix = next(todo, None)
            if ix is None:
                break
            live.add(pool.submit(task_in_worker, text, ix, store))
        if not live:
            return
        done, live = wait(live, return_when=FIRST_COMPLETED)
        for f in done:
            yield f.result()


@contextmanager
def _client(address: str) -> Iterator:
    """A client of the Dask cluster at ``address``, connected before anything is computed or written."""
    from distributed import Client

    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler: cannot connect to {address!r}: {exc}") from None
    try:
        yield client
    finally:
        client.close()


def _dask(client, text: str, pending: list, store: str) -> Iterator[tuple]:
    """Results from an existing Dask distributed cluster (its workers write their chunks into ``store``, which
    they must see at the same path). A worker that dies loses nothing: the scheduler runs its tasks again."""
    from distributed import as_completed

    workers = max(1, len(client.scheduler_info().get("workers", {})))
    todo = iter(pending)
    first = [client.submit(task_in_worker, text, ix, store, pure=False) for ix in _take(todo, 4 * workers)]
    queue = as_completed(first)
    for fut in queue:
        yield fut.result()
        nxt = next(todo, None)
        if nxt is not None:
            queue.add(client.submit(task_in_worker, text, nxt, store, pure=False))


def _take(it: Iterator, n: int) -> list:
    out = []
    for _ in range(n):
        x = next(it, None)
        if x is None:
            break
        out.append(x)
    return out


def run_sweep(config: SweepConfig, out: str | os.PathLike, workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int, int], None] | None = None, retry_failed: bool = False) -> Summary:
    """Run every task of ``config`` not yet in the store ``out`` (created on the first result), locally on
    ``workers`` processes (default: the core count) or on the Dask cluster at ``scheduler``; ``retry_failed``
    runs the tasks that failed before again. ``progress(done, failed, total)`` after each task."""
    if workers is not None and (int(workers) != workers or workers < 1):
        raise InputError(f"--workers: need an integer >= 1, got {workers!r}")
    workers = int(workers or os.cpu_count() or 1)
    t0 = time.perf_counter()
    with _client(scheduler) if scheduler else nullcontext() as client:
        store = SweepStore(out, config)
        try:
            pending = store.pending(retry_failed)
            warm = (config.protocol, config.run.get("method"))
            with _pool(workers, *warm) if pending and client is None else nullcontext() as pool:
                summary = _run(config, store, pending, pool, client, workers, progress, t0)
            if client is None:  # (a Dask worker may have died mid-write unseen: the next open looks)
                store.finish()
            return summary
        finally:
            store.close()


def _run(config: SweepConfig, store: SweepStore, pending: list, pool, client, workers: int, progress,
         t0: float) -> Summary:
    total = config.n_tasks
    skipped = total - len(pending)
    failed = computed = 0
    write_s = 0.0
    if progress is not None:
        progress(skipped, 0, total)
    if not store.exists:
        # the store's layout is the first result's: computed here, tasks in order until one succeeds
        held = []
        while pending:
            index, record, coords, message, seconds, permanent = compute_task(config.text, pending.pop(0))
            computed += 1
            if record is None:
                held.append((index, message, seconds, permanent))
                failed += 1
                continue
            store.create(record, coords)
            store.write(index, record, seconds)
            break
        if not store.exists and held and all(h[3] for h in held):
            store.create(None, None)  # every task failed on its own terms: the bookkeeping alone, for good
        if store.exists:  # (else nothing is written: every task is tried again by the next run)
            for index, message, seconds, permanent in held:
                store.mark(index, False, message, seconds, permanent)
        if progress is not None:
            progress(skipped + computed, failed, total)
    if not store.exists:
        return Summary(config.n_tasks, skipped, computed, failed, time.perf_counter() - t0, write_s, failed)
    where = str(store.path.resolve())
    results = _dask(client, config.text, pending, where) if client is not None else _local(pool, config.text,
                                                                                            pending, where, workers)
    for index, ok, message, seconds, wrote, permanent in (results if pending else ()):
        store.mark(index, ok, message, seconds, permanent)
        computed += 1
        failed += not ok
        write_s += wrote
        if progress is not None:
            progress(skipped + computed, failed, total)
    return Summary(total, skipped, computed, failed, time.perf_counter() - t0, write_s, store.failed_count())

