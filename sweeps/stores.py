"""Where a results dataset lives: one netCDF file, or a Zarr store (an output path ending in
``.zarr``), and the labels of word-valued dimensions.

- :func:`is_zarr` tells the two apart by the path's suffix (both are written by
  :mod:`sweeps.writers`); :func:`replace_output` publishes a finished one, :func:`remove_output`
  removes it.
- :func:`open_raw` opens either as plain xarray does; :func:`with_labels` gives a dimension
  stored as an index with a ``<dim>_label`` variable (``side``, ``region``) its words back as
  coordinate, which is how groovewear's query and plot see it (``--sel side=loaded``), old
  files with the words as the coordinate itself included.

A Zarr store has the parts folder, the manifest, the lock and the checks of ``--resume`` /
``--overwrite`` of a netCDF file.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from groovewear.sweeps.errors import ConfigError  # (light: query and plot import this module)

__all__ = [
    "LABEL_SUFFIX",
    "ZARR_SUFFIX",
    "check_zarr_output",
    "is_zarr",
    "is_zarr_store",
    "netcdf_lock",
    "open_raw",
    "read_global_attrs",
    "remove_output",
    "replace_output",
    "with_labels",
]

#: the label variable of a dimension whose values are words (``side`` -> ``side_label``)
LABEL_SUFFIX = "_label"
#: an output path with this suffix is written as a Zarr store (a folder), any other as netCDF
ZARR_SUFFIX = ".zarr"


def is_zarr(path: str | os.PathLike) -> bool:
    """An output path that names a Zarr store (``*.zarr``)."""
    return Path(path).name.lower().endswith(ZARR_SUFFIX)


def is_zarr_store(path: Path) -> bool:
    """A folder that holds a Zarr group (format 3's ``zarr.json`` or format 2's ``.zgroup``)."""
    return path.is_dir() and ((path / "zarr.json").is_file() or (path / ".zgroup").is_file())


# --------------------------------------------------------------------------------------------
# reading


def netcdf_lock() -> Any:
    """The lock xarray holds around every call of its netCDF4 backend into the netCDF-C and
    HDF5 libraries (``xarray.backends.netCDF4_.NETCDF4_PYTHON_LOCK``); groovewear's own
    netCDF4 calls (the assembly, :func:`read_global_attrs`) hold it too.

    The HDF5 library in the netCDF4 wheels is not thread-safe and netCDF4 releases the GIL in
    its calls, so no two threads of a process may be inside it at once. Without this lock a
    dataset that was never closed, collected by the garbage collector on another thread (a Dask
    client's event loop), closed its file while the assembly wrote, and the process crashed
    (segmentation fault). xarray closes a collected file only when it can take this lock at
    once; while groovewear holds it such a file stays open in xarray's file cache until the
    cache evicts it (under the lock) or the process ends. Close datasets instead of leaving
    them to the collector.
    """
    from xarray.backends.netCDF4_ import NETCDF4_PYTHON_LOCK

    return NETCDF4_PYTHON_LOCK


def open_raw(path: Path, chunks: Mapping[str, int] | None = None) -> Any:
    """Open a netCDF file or a Zarr store as ``xarray.open_dataset`` does (lazily, CF
    decoding, no groovewear conventions applied)."""
    import xarray as xr

    if is_zarr_store(path):
        return xr.open_dataset(path, engine="zarr", chunks=chunks)
    return xr.open_dataset(path, chunks=chunks)


def read_global_attrs(path: Path) -> dict[str, Any]:
    """The global attributes of a netCDF file or a Zarr store (metadata only: no data read).

    Raises
    ------
    OSError, ValueError, KeyError
        Not readable as either (the caller names the path).
    """
    if is_zarr_store(path):
        import zarr

        return dict(zarr.open_group(path, mode="r").attrs)
    import netCDF4

    with netcdf_lock(), netCDF4.Dataset(path) as nc:
        return {k: nc.getncattr(k) for k in nc.ncattrs()}


def with_labels(ds: Any) -> Any:
    """``ds`` with every index dimension that has a label variable (``side`` with
    ``side_label``) labelled by its words: the words become the dimension's coordinate (with
    the label variable's attributes) and the label variable is dropped. A dataset without label
    variables (an older groovewear's, whose ``side`` holds the words) is returned unchanged.
    Closing the labelled dataset closes ``ds``'s file (xarray's new Dataset would not)."""
    labelled = ds
    for name in list(ds.coords):
        dim = str(name).removesuffix(LABEL_SUFFIX)
        if name == dim or dim not in ds.dims or ds[name].dims != (dim,):
            continue
        label = ds[name]
        words = np.asarray([str(v) for v in label.values], dtype=object)
        labelled = labelled.drop_vars(name).assign_coords({dim: (dim, words, dict(label.attrs))})
    if labelled is not ds:
        labelled.set_close(ds.close)
    return labelled


# --------------------------------------------------------------------------------------------
# publishing


def remove_output(path: Path) -> None:
    """Remove a written (or half-written) output: a file, or a store's folder."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def replace_output(tmp: Path, output: Path) -> None:
    """Publish the finished ``tmp`` as ``output``. A file replaces an existing file atomically
    (``os.replace``); a store's folder cannot replace a folder in one step, so an existing store
    is first moved aside (``.<name>.<pid>.old``), the new one renamed into place, and the old
    one removed: ``output`` is missing only between the two renames, never half written."""
    if not tmp.is_dir():
        os.replace(tmp, output)
        return
    old = output.with_name(f".{output.name}.{os.getpid()}.old")
    if output.exists():
        os.replace(output, old)
    try:
        os.replace(tmp, output)
    except OSError:
        if old.exists() and not output.exists():
            os.replace(old, output)
        raise
    remove_output(old)


def check_zarr_output(output: Path, label: str) -> None:
    """Refuse a ``*.zarr`` output that exists but is not a Zarr store (a file, or a folder
    without Zarr metadata, which ``--overwrite`` would otherwise delete).

    Raises
    ------
    ConfigError
    """
    if output.exists() and not is_zarr_store(output):
        what = "a file" if not output.is_dir() else "a folder that is not a Zarr store"
        raise ConfigError(
            f"{label} {output}: is {what}; a .zarr output must be a Zarr store or not exist "
            "(move it away or choose another name)"
        )
