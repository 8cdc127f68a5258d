"""Whole-chunk writes into zarr v3 arrays of a local store, without zarr's per-chunk machinery.

A task writes ~20 chunks. ``zarr.Array.__setitem__`` spends about 1 ms on each (selection, codec pipeline and
store calls hop through zarr's event loop and thread pool), ten times the file write itself
(``benchmarks/bench_sweep.py``). The zarr v3 specification defines a stored chunk as the chunk's elements in C
order, in the ``bytes`` codec's byte order, then through the array's bytes-to-bytes codecs, under the array's
chunk key (a regular grid: edge chunks are stored whole, padded with the fill value). ``write_chunk`` writes
exactly that for arrays whose codecs are ``bytes`` alone or ``bytes`` + ``blosc`` (compressed by numcodecs'
Blosc with the array's own configuration, which is what zarr's codec calls), atomically as zarr does: a
temporary ``*.partial`` file beside the chunk, renamed over it. Arrays with any other codec, or in another kind
of store, go through zarr.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import numpy as np

#: Fill of the places a task does not reach, by dtype kind.
FILL = {"f": np.nan, "c": complex(np.nan, np.nan), "i": -1, "u": 0, "b": False, "U": ""}


def fill_value(dtype: np.dtype):
    return FILL[np.dtype(dtype).kind]


def _plan(arr) -> tuple[Path, object] | None:
    """(the array's folder, its compressor or None) if its chunks can be written directly."""
    from zarr.codecs import BloscCodec, BytesCodec
    from zarr.storage import LocalStore

    meta = arr.metadata
    store = arr.store_path.store
    codecs = tuple(getattr(meta, "codecs", ()))
    if not isinstance(store, LocalStore) or not codecs or not isinstance(codecs[0], BytesCodec):
        return None
    if getattr(meta.chunk_key_encoding, "name", None) != "default" or len(codecs) > 2:
        return None
    compressor = None
    if len(codecs) == 2:
        if not isinstance(codecs[1], BloscCodec):
            return None
        from numcodecs import Blosc

        conf = codecs[1].to_dict()["configuration"]
        shuffle = {"noshuffle": Blosc.NOSHUFFLE, "shuffle": Blosc.SHUFFLE, "bitshuffle": Blosc.BITSHUFFLE}
        compressor = Blosc(cname=conf["cname"], clevel=conf["clevel"], shuffle=shuffle[conf["shuffle"]],
                           blocksize=conf["blocksize"], typesize=conf["typesize"])
    return Path(store.root) / arr.path, compressor


def _encoded(arr, block: np.ndarray) -> bytes:
    endian = arr.metadata.codecs[0].endian
    dtype = np.dtype(arr.dtype)
    if dtype.itemsize > 1 and endian is not None:
        dtype = dtype.newbyteorder("<" if endian.value == "little" else ">")
    return np.ascontiguousarray(block, dtype=dtype).tobytes()


def write_chunk(arr, chunk: tuple[int, ...], block: np.ndarray) -> bool:
    """Write ``block`` (the chunk's values, edge chunks possibly smaller than the chunk shape) as chunk
    ``chunk`` of ``arr``. False (nothing written) where the array is not one this can write."""
    plan = _plan(arr)
    if plan is None:
        return False
    folder, compressor = plan
    shape = tuple(arr.chunks)
    block = np.asarray(block)
    if block.shape != shape:  # an edge chunk of the regular grid: stored whole, padded with the fill value
        if block.ndim != len(shape) or any(b > s for b, s in zip(block.shape, shape, strict=True)):
            raise ValueError(f"block of shape {block.shape} does not fit chunks of {shape}")
        full = np.full(shape, arr.metadata.fill_value, dtype=arr.dtype)
        full[tuple(slice(0, b) for b in block.shape)] = block
        block = full
    path = folder / arr.metadata.encode_chunk_key(tuple(int(c) for c in chunk))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex}.partial")
    try:
        data = _encoded(arr, block)
        with open(tmp, "wb") as f:
            f.write(data if compressor is None else compressor.encode(data))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return True


def write_grid_point(arr, index: tuple[int, ...], values: np.ndarray) -> bool:
    """The chunk of grid point ``index`` of an array chunked one grid point per chunk, the trailing
    (protocol) dimensions whole: ``arr[index] = values``. False where the array is not one this can write."""
    values = np.asarray(values)
    if tuple(arr.chunks) != (1,) * len(index) + values.shape:
        return False
    return write_chunk(arr, tuple(index) + (0,) * values.ndim, values.reshape((1,) * len(index) + values.shape))


__all__ = ["write_chunk", "write_grid_point"]
