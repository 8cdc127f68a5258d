"""netCDF files of results. netCDF has no complex type: complex variables are stored as
``<name>_real`` / ``<name>_imag`` pairs (attribute ``complex_pair``) and joined again on load."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import xarray as xr


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path`` (with the usual
    permissions), on failure removed, so readers never see a half-written file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def to_netcdf(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``ds`` to ``path`` atomically (a temporary file renamed into place: never half-written)."""
    from ._version import __version__

    path = Path(path)
    out = ds.copy()
    out.attrs.setdefault("hopfcochlea_version", __version__)  # every file says what wrote it
    for name in list(out.variables):
        var = out[name]
        if np.iscomplexobj(var.values):
            attrs = dict(var.attrs)
            is_coord = name in out.coords
            out = out.drop_vars(name)
            for part, values in (("real", var.values.real), ("imag", var.values.imag)):
                v = xr.Variable(var.dims, values, {**attrs, "complex_pair": f"{name} {part}"})
                if is_coord:
                    out = out.assign_coords({f"{name}_{part}": v})
                else:
                    out[f"{name}_{part}"] = v
    for key, value in list(out.attrs.items()):
        if isinstance(value, bool):
            out.attrs[key] = int(value)
        elif value is None:
            out.attrs[key] = "none"
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="netcdf4")
    return path


def open_dataset(path: str | os.PathLike) -> xr.Dataset:
    """Load a file written by :func:`to_netcdf`, rejoining complex pairs."""
    ds = xr.load_dataset(path, engine="netcdf4")
    for name in list(ds.variables):
        if name not in ds.variables:  # the imaginary half of a pair already joined
            continue
        tag = ds[name].attrs.get("complex_pair", "")
        if tag.endswith(" real"):
            base = tag[: -len(" real")]
            re, im = ds[f"{base}_real"], ds[f"{base}_imag"]
            attrs = {k: v for k, v in re.attrs.items() if k != "complex_pair"}
            var = xr.Variable(re.dims, re.values + 1j * im.values, attrs)
            coord = name in ds.coords
            ds = ds.drop_vars([f"{base}_real", f"{base}_imag"])
            ds = ds.assign_coords({base: var}) if coord else ds.assign({base: var})
    return ds
