"""Where a results dataset lives: one netCDF file, or a Zarr store (an output path ending in
``.zarr``), and the labels of word-valued dimensions.

- :func:`is_zarr` tells the two apart by the path's suffix; :func:`assemble_zarr` writes the
  part files of a sweep into a Zarr store (format 3, consolidated metadata) with the netCDF
  file's variables, coordinates and attributes, each variable chunked along the sweep
  dimensions (:func:`zarr_chunks`) and whole along the outputs' own dimensions.
- :func:`open_raw` opens either as plain xarray does; :func:`with_labels` gives a dimension
  stored as an index with a ``<dim>_label`` variable (``side``, ``region``) its words back as
  coordinate, which is how groovewear's query and plot see it (``--sel side=loaded``), old
  files with the words as the coordinate itself included.

The Zarr store is written by the same two passes over the part files as the netCDF file
(:func:`sweeps.dataset.read_parts_index`, :func:`sweeps.dataset.output_groups`), so it holds at
most :data:`sweeps.dataset.ASSEMBLY_BUDGET` bytes of arrays at once; the parts folder, the
manifest, the lock and the checks of ``--resume`` / ``--overwrite`` are the netCDF file's.
"""

from __future__ import annotations

import math
import os
import shutil
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from groovewear.sweeps.errors import ConfigError

if TYPE_CHECKING:  # the read side (query, plot) imports this module: keep it light
    from groovewear.sweeps.dataset import Layout
    from groovewear.sweeps.grid import Sweep

__all__ = [
    "LABEL_SUFFIX",
    "ZARR_CHUNK_BYTES",
    "ZARR_SUFFIX",
    "assemble_zarr",
    "check_zarr_output",
    "is_zarr",
    "is_zarr_store",
    "netcdf_lock",
    "open_raw",
    "read_global_attrs",
    "remove_output",
    "replace_output",
    "with_labels",
    "zarr_chunks",
]

#: the label variable of a dimension whose values are words (``side`` -> ``side_label``)
LABEL_SUFFIX = "_label"
#: an output path with this suffix is written as a Zarr store (a folder), any other as netCDF
ZARR_SUFFIX = ".zarr"
#: the uncompressed size a Zarr chunk aims at [bytes]: along the sweep dimensions a variable is
#: cut into chunks of about this size (the outputs' own dimensions stay whole)
ZARR_CHUNK_BYTES = 8 * 2**20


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
# writing


def zarr_chunks(shape: Sequence[int], n_sweep_dims: int, itemsize: int) -> tuple[int, ...]:
    """Chunk shape of a variable whose first ``n_sweep_dims`` dimensions are the sweep's:
    whole along the rest, and along the sweep dimensions as many points as fit in
    :data:`ZARR_CHUNK_BYTES`, taken in C order (the last sweep dimension whole first, then
    rows of it, ...), so that a chunk is one contiguous run of points."""
    shape = tuple(int(n) for n in shape)
    per_point = itemsize * math.prod(shape[n_sweep_dims:])
    budget = max(1, ZARR_CHUNK_BYTES // max(1, per_point))
    chunks = list(shape)
    for k in range(n_sweep_dims - 1, -1, -1):
        size = max(1, shape[k])
        if budget >= size:
            budget //= size
            continue
        chunks[k] = max(1, budget)
        for j in range(k):
            chunks[j] = 1
        break
    return tuple(max(1, c) for c in chunks)


def assemble_zarr(
    parts_dir: Path,
    target: Path,
    sweep: Sweep,
    layout: Layout,
    n_batches: int,
    batch_size: int,
    attrs: dict[str, str],
) -> np.ndarray:
    """Assemble the part files into the Zarr store ``target`` (a new folder); returns the
    status array.

    The store has the variables, coordinates and attributes of :func:`sweeps.dataset.assemble`'s
    netCDF file (the labels and messages as strings): xarray writes the coordinates, ``status``,
    ``message`` and the outputs' metadata, then the outputs are written group by group into
    their arrays, at most :data:`sweeps.dataset.ASSEMBLY_BUDGET` bytes at a time. Every file of
    the store is synced before this returns.
    """
    import dask.array as da
    import xarray as xr
    import zarr

    from groovewear.sweeps.dataset import (
        MESSAGE_ATTRS,
        STATUS_ATTRS,
        coordinate_variables,
        output_attrs,
        output_groups,
        read_parts_index,
    )

    index = read_parts_index(parts_dir, sweep, layout, n_batches, batch_size)
    sizes = index.sizes
    sweep_dims, grid_shape = sweep.dims, sweep.shape
    coords = coordinate_variables(sweep, layout, sizes)
    n_sweep = len(sweep_dims)

    variables: dict[str, Any] = {}
    encoding: dict[str, dict[str, Any]] = {}
    variables["status"] = xr.Variable(
        sweep_dims, index.status.reshape(grid_shape), dict(STATUS_ATTRS)
    )
    encoding["status"] = {"chunks": zarr_chunks(grid_shape, n_sweep, 1)}
    variables["message"] = xr.Variable(
        sweep_dims, index.message.reshape(grid_shape), dict(MESSAGE_ATTRS)
    )
    encoding["message"] = {"chunks": zarr_chunks(grid_shape, n_sweep, 64)}
    for spec in layout.specs:
        shape = (*grid_shape, *(sizes[d] for d in spec.dims))
        dtype = np.int8 if spec.dtype == "bool" else np.float64
        chunks = zarr_chunks(shape, n_sweep, np.dtype(dtype).itemsize)
        placeholder = da.zeros(shape, dtype=dtype, chunks=chunks)
        variables[spec.name] = xr.Variable(
            (*sweep_dims, *spec.dims), placeholder, output_attrs(spec)
        )
        encoding[spec.name] = {"chunks": chunks}
        if spec.dtype != "bool":
            encoding[spec.name]["_FillValue"] = np.nan
    ds = xr.Dataset(
        variables,
        coords={c.name: xr.Variable(c.dims, c.values, dict(c.attrs)) for c in coords},
        attrs=dict(attrs),
    )
    for c in coords:  # CF 2.5.1: a coordinate variable has no _FillValue (xarray's NaN default)
        encoding[c.name] = {"chunks": (max(1, len(c.values)),), "_FillValue": None}
    with warnings.catch_warnings():
        # zarr says consolidated metadata is not yet in the format 3 specification; readers
        # that do not know it read the store's own metadata instead
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata", category=Warning)
        ds.to_zarr(target, mode="w-", compute=False, encoding=encoding, zarr_format=3)
    del ds, variables

    group = zarr.open_group(target, mode="r+", zarr_format=3)
    for full in output_groups(index, layout, batch_size):
        for name, values in full.items():
            group[name][...] = values.reshape((*grid_shape, *values.shape[1:]))
        del full
    _fsync_tree(target)
    return index.status


def _fsync_tree(root: Path) -> None:
    """fsync every file and folder of a store (so that the rename that publishes it comes
    after its data on disk)."""
    for folder, _dirs, files in os.walk(root):
        for name in files:
            with open(os.path.join(folder, name), "rb") as fh:
                os.fsync(fh.fileno())
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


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
