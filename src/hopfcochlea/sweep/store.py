"""The zarr store of a sweep: one ``xarray.Dataset`` with the grid axes as dimensions, written task by task.

Layout: every protocol variable gets the grid dimensions in front and is chunked one grid point per chunk (its
own dimensions whole), so a task writes exactly its own chunks (chunk-aligned, never shared). ``done`` (bool),
``task_status`` (0 pending, 1 ok, 2 failed; CF flags), ``task_message`` and ``task_seconds`` are over the grid
dimensions, in chunks of up to ``TASK_CHUNK`` tasks, kept in memory and written by the parent (the one writer of
the bookkeeping) after a task's data.

Why this survives SIGKILL at any moment: the store is created in a temporary folder and renamed into place;
every chunk is written to a temporary file renamed over the old one (by zarr >= 3.1, and by ``chunks`` for the
uncompressed chunks it writes directly), so a chunk is either old or new;
and a task's ``done`` is set only after its data chunks are written. A kill loses at most the tasks in flight,
which a resumed run computes again (``pending``).
"""

from __future__ import annotations

import os
import shutil
import warnings
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

import numpy as np
import xarray as xr

from .._version import __version__
from ..errors import InputError
from .chunks import fill_value, write_chunk, write_grid_point
from .config import SweepConfig

#: Tasks per chunk of the bookkeeping variables (a few kB per chunk rewrite).
TASK_CHUNK = 4096
MESSAGE_LEN = 240
#: Chunks below this many bytes are stored uncompressed.
SMALL_CHUNK = 2**16
PENDING, OK, FAILED = 0, 1, 2
TASK_VARS = ("done", "task_status", "task_message", "task_seconds")
#: The bookkeeping the parent keeps in memory (``mark`` writes ``done`` last).
BOOK = ("task_seconds", "task_status", "done")


@contextmanager
def _quiet():
    """zarr warns that fixed-length strings and consolidated metadata are not in the v3 spec yet; they read back
    with zarr-python and xarray, which is what the store promises."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(Zarr V3 specification|Consolidated metadata).*")
        yield


def task_chunks(shape: tuple[int, ...]) -> tuple[int, ...]:
    """Chunks of the grid for the bookkeeping variables: trailing axes whole, at most TASK_CHUNK tasks."""
    out, budget = [], TASK_CHUNK
    for n in reversed(shape):
        c = max(1, min(n, budget))
        out.append(c)
        budget = max(1, budget // c)
    return tuple(reversed(out))


class SweepStore:
    """Open (or prepare) the store of ``config`` at ``path``; a store of another config is refused."""

    def __init__(self, path: str | os.PathLike, config: SweepConfig) -> None:
        self.path, self.config = Path(path), config
        self._arrays: dict = {}
        self._lock = None
        self._take_lock()  # first: whether the store exists is only known under the lock
        try:
            if self.path.exists():
                self._open()
        except BaseException:
            self.close()
            raise

    def _take_lock(self) -> None:
        """One run per store: an exclusive lock beside it (the kernel drops it when a killed run dies), then
        the leftovers of a killed creation can go. The lock file's creation also tests the folder."""
        import fcntl

        try:
            self._lock = open(self.path.parent / f".{self.path.name}.lock", "a")  # noqa: SIM115 (held for the run)
        except OSError:
            raise InputError(f"--out: cannot create {str(self.path)!r} (the folder {str(self.path.parent)!r} "
                             "does not exist or is not writable)") from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            self._lock = None
            raise InputError(f"--out: another sweep is writing to {str(self.path)!r}; wait for it or stop it "
                             "first") from None
        for stale in self.path.parent.glob(f".{self.path.name}.creating-*"):  # a creation that was killed
            shutil.rmtree(stale, ignore_errors=True)

    @property
    def _clean(self) -> Path:
        return self.path.parent / f".{self.path.name}.clean"

    def finish(self) -> None:
        """Say that the run ended cleanly (every write of it complete, no worker killed): the next open skips
        the search for the temporary files of killed writes."""
        if self.exists:
            self._clean.touch()

    def close(self) -> None:
        """Release the lock. Its (empty) file stays: removing it would let a run that opened it a moment before
        and one that creates it anew both hold 'the' lock."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    @property
    def exists(self) -> bool:
        return bool(self._arrays)

    def _open(self) -> None:
        import zarr

        try:
            with _quiet():
                group = zarr.open_group(self.path, mode="r+")
            text = group.attrs["sweep_config"]
        except Exception:
            raise InputError(f"--out: {str(self.path)!r} exists and is not a hopfcochlea sweep store") from None
        if text != self.config.text:
            raise InputError(f"--out: {str(self.path)!r} holds a sweep of another config "
                             f"({self.config.diff(text)}); use the same config or another --out")
        made_by = group.attrs.get("hopfcochlea_version")
        if made_by != __version__:  # the layout and the numbers may differ between versions: never mix them
            raise InputError(f"--out: {str(self.path)!r} was made by hopfcochlea {made_by}, this is {__version__}; "
                             "finish it with that version or start another --out")
        if self._clean.exists():  # the last run ended cleanly: no write of it was killed half-way
            self._clean.unlink()
        else:  # (a walk over every chunk file: minutes for 10^7 files)
            for partial in self.path.rglob("*.partial"):  # a chunk write that was killed: its old chunk is intact
                partial.unlink(missing_ok=True)
        self._arrays = {name: group[name] for name in group.array_keys()}
        # the parent is the one writer of the bookkeeping (under the lock): it keeps it in memory and rewrites
        # a task's chunks whole, without reading them (the messages stay on disk: 1 kB per task)
        self._book = {name: np.asarray(self._arrays[name][...]) for name in BOOK}

    def failed_count(self) -> int:
        """Failed tasks recorded in the store (also those of earlier runs)."""
        return int(np.sum(self._book["task_status"] == FAILED))

    def pending(self, retry_failed: bool = False) -> list[tuple[int, ...]]:
        """Grid indices of the tasks not yet done (and, with ``retry_failed``, of those that failed), C order."""
        if not self.exists:
            return list(self.config.tasks())
        todo = ~self._book["done"].astype(bool).reshape(self.config.shape)
        if retry_failed:
            todo |= self._book["task_status"].reshape(self.config.shape) == FAILED
        return [tuple(int(i) for i in ix) for ix in np.argwhere(todo)]

    def create(self, record: dict | None, coords: dict | None) -> None:
        """Create the store from the first result (its variables and index coordinates) or, if every task failed,
        with the bookkeeping variables only."""
        import dask.array as da
        from zarr.codecs import BloscCodec

        compressor = BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")

        cfg = self.config
        gdims, gshape = tuple(cfg.axes), cfg.shape
        data, enc = {}, {}
        for name, (dims, a, attrs) in (record or {}).items():
            if name in cfg.axes:
                continue  # the grid coordinate holds it
            if invariant(cfg, name):  # the same in every task: stored once, as a coordinate
                data[name] = (dims, a, {**attrs, "comment": "the same for every task of the sweep"})
                continue
            data[name] = (gdims + dims, da.full(gshape + a.shape, fill_value(a.dtype), dtype=a.dtype,
                                                chunks=(1,) * len(gshape) + a.shape), attrs)
            enc[name] = {"chunks": (1,) * len(gshape) + a.shape, "fill_value": fill_value(a.dtype)}
            # compressing a few kB costs more time than it saves space; larger chunks get a fast compressor
            # (lz4 on shuffled bytes: 1/3 of the time of zarr's default zstd at the same size for a spectrum)
            enc[name]["compressors"] = None if a.nbytes < SMALL_CHUNK else compressor
        tchunks = task_chunks(gshape)
        data.update({
            "done": (gdims, np.zeros(gshape, bool), {"long_name": "task written (ok or failed)"}),
            "task_status": (gdims, np.zeros(gshape, np.int8), {"long_name": "task status", "flag_values":
                            np.array([PENDING, OK, FAILED], np.int8), "flag_meanings": "pending ok failed",
                            "units": "1"}),
            "task_message": (gdims, np.full(gshape, "", f"<U{MESSAGE_LEN}"), {"long_name": "why a task failed"}),
            "task_seconds": (gdims, np.full(gshape, np.nan), {"long_name": "compute time of the task",
                                                             "units": "s"})})
        for name in TASK_VARS:  # uncompressed (a few kB per chunk) so that the parent rewrites them directly
            enc[name] = {"chunks": tchunks, **({} if name == "task_message" else {"compressors": None})}
        grid = {name: (name, np.asarray(values), {"units": cfg.unit(name), "long_name": f"sweep axis {name}"})
                for name, values in cfg.axes.items()}
        index = {name: (name, values, attrs) for name, (values, attrs) in (coords or {}).items()
                 if name not in cfg.axes}
        ds = xr.Dataset(data, coords={**grid, **index},
                        attrs={"sweep_config": cfg.text, "protocol": cfg.protocol, "hopfcochlea_version": __version__,
                               "grid_dims": " ".join(gdims), "fingerprint": cfg.fingerprint,
                               "model": "feed-forward Stuart-Landau chain, Ouchi & Nakao Eq. 1"})
        tmp = self.path.parent / f".{self.path.name}.creating-{os.getpid()}"
        try:
            with _quiet():
                ds.to_zarr(tmp, mode="w-", compute=False, zarr_format=3, consolidated=True, encoding=enc)
            os.rename(tmp, self.path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        self._open()

    def write(self, index: tuple[int, ...], record: dict, seconds: float) -> None:
        """A task's data chunks (the parent's own first result), then its bookkeeping."""
        _write_data(self._arrays, self.config, index, record)
        self.mark(index, True, "", seconds)

    def mark(self, index: tuple[int, ...], ok: bool, message: str, seconds: float, permanent: bool = True) -> None:
        """The bookkeeping of a task whose data chunks are written (or that failed): ``done`` last. A failure that
        is not ``permanent`` is recorded but left not done, so that the next run tries it again."""
        book = self._book
        # an empty message is the fill (most tasks write none); an old failure's is cleared before its status
        # says ok, a new one written after its status says failed: a kill in between never leaves a message
        # beside a status that does not fail
        clear = ok and book["task_status"][index] == FAILED
        if clear:
            self._arrays["task_message"][index] = ""
        book["task_seconds"][index], book["task_status"][index] = seconds, OK if ok else FAILED
        self._write_book("task_seconds", index)
        self._write_book("task_status", index)
        if not ok:
            self._arrays["task_message"][index] = message[:MESSAGE_LEN]
        # done last: only a task whose data and bookkeeping are on disk counts as done (and a failure that is
        # not the task's own never does, even where an earlier run had recorded one that was)
        book["done"][index] = bool(ok or permanent)
        self._write_book("done", index)

    def _write_book(self, name: str, index: tuple[int, ...]) -> None:
        """The chunk of ``name`` that holds task ``index``, from memory."""
        arr, values = self._arrays[name], self._book[name]
        chunk = tuple(i // c for i, c in zip(index, arr.chunks, strict=True))
        block = values[tuple(slice(k * c, (k + 1) * c) for k, c in zip(chunk, arr.chunks, strict=True))]
        if not write_chunk(arr, chunk, block):
            arr[index] = values[index]


def _set_many(writes: list) -> None:
    """``arr[index] = value`` for every (arr, index, value) that ``chunks`` cannot write itself (codecs other
    than bytes and Blosc), concurrently on zarr's event loop. (zarr 3's ``Array._async_array`` and
    ``zarr.core.sync.sync``; one at a time if they are not there.)"""
    try:
        import asyncio

        from zarr.core.sync import sync

        async def all_of():
            await asyncio.gather(*(arr._async_array.setitem(index, value) for arr, index, value in writes))

        sync(all_of())
    except (ImportError, AttributeError):
        for arr, index, value in writes:
            arr[index] = value


#: Variables of a protocol's result that only depend on the parameters named (the model's CF map and the place
#: of the stimulus): with none of those swept they are the same in every task and are stored once.
CF_MAP = {"cf_map", "n", "gamma", "cf1_hz", "low_hz", "high_hz", "chains", "species"}
_TONES = CF_MAP | {"probe_oscillator", "sup_ratio"}
_MU = CF_MAP | {"mu"}
INVARIANT = {
    # (not component_rad_s / component_hz: a task fills them only as far as its own harmonics reach)
    "steady": {"cf_rad_s": CF_MAP, "cf_hz": CF_MAP, "feeds": CF_MAP, "mu": _MU, "probe_rad_s": _TONES,
               "probe_hz": _TONES, "sup_rad_s": _TONES, "sup_hz": _TONES},
    "tuning": {"cf_rad_s": CF_MAP, "cf_hz": CF_MAP, "feeds": CF_MAP, "sup_rad_s": _TONES, "sup_hz": _TONES,
               "probe_hz": _TONES},
    "distortion": {"cf_rad_s": CF_MAP, "cf_hz": CF_MAP, "feeds": CF_MAP, "mu": _MU,
                   "f1_hz": CF_MAP | {"f2_oscillator", "f2_f1"}, "dp_hz": CF_MAP | {"f2_oscillator", "f2_f1"},
                   "f2_hz": CF_MAP | {"f2_oscillator"}},
    "listen": {"cf_rad_s": CF_MAP, "cf_hz": CF_MAP, "feeds": CF_MAP, "mu": _MU},
}


def invariant(config: SweepConfig, name: str) -> bool:
    """Whether variable ``name`` is the same in every task of ``config`` (none of its parameters swept)."""
    deps = INVARIANT.get(config.protocol, {}).get(name)
    return deps is not None and not deps & set(config.axes)


def _write_data(arrays: dict, config: SweepConfig, index: tuple[int, ...], record: dict) -> None:
    writes = []
    for name, (_, a, _) in record.items():
        if name in config.axes:
            continue
        arr = arrays.get(name)
        if arr is None:
            raise RuntimeError(f"task result has a variable {name!r} that the store does not")
        if invariant(config, name):  # stored once; a task that disagrees is a bug, not a silent overwrite
            stored = _stored(arr, config)
            same = (np.allclose(stored, a, rtol=1e-12, atol=0.0, equal_nan=True) if a.dtype.kind in "fc"
                    else np.array_equal(stored, a))  # (the last bit of a map may differ between machines)
            if stored.shape != a.shape or not same:
                raise RuntimeError(f"{name!r} differs between tasks though none of its parameters is swept")
            continue
        if _all_fill(a):  # what the method does not know (NaN, -1): the unwritten chunk reads the same
            continue
        if not write_grid_point(arr, index, a):  # (a codec chunks.py does not write: through zarr)
            writes.append((arr, index, a))
    _set_many(writes)


def _all_fill(a: np.ndarray) -> bool:
    """Whether every value is the dtype's fill: such a chunk is never written (zarr reads its fill value), so
    skipping it loses nothing, also on a resume (the same task gives the same values)."""
    if a.dtype.kind == "c":  # the fill is nan + nan j: both parts
        return bool(np.isnan(a.real).all() and np.isnan(a.imag).all())
    if a.dtype.kind == "f":
        return bool(np.isnan(a).all())
    return bool((a == fill_value(a.dtype)).all())


_STORED: dict = {}


def _stored(arr, config: SweepConfig) -> np.ndarray:
    """An invariant variable's values, read once per process and store (the key holds the config's
    fingerprint: a store made anew at the same path is read anew)."""
    key = (str(arr.store_path), arr.path, config.fingerprint)
    if key not in _STORED:
        _STORED[key] = np.asarray(arr[...])
    return _STORED[key]


@lru_cache(maxsize=4)
def _worker_arrays(path: str, fingerprint: str) -> dict:
    import zarr

    with _quiet():
        group = zarr.open_group(path, mode="r+")
    return {name: group[name] for name in group.array_keys()}


def write_record(path: str, text: str, index: tuple[int, ...], record: dict) -> None:
    """A worker writes its task's data chunks (its own; the arrays are opened once per process)."""
    from .config import from_text

    config = from_text(text)
    _write_data(_worker_arrays(path, config.fingerprint), config, index, record)


def open_sweep(path: str | os.PathLike) -> xr.Dataset:
    """The store as an ``xarray.Dataset`` (``xarray.open_zarr`` reads it as well)."""
    with _quiet():
        return xr.open_zarr(path)
