"""The writers of a sweep's final output: the part files assembled into one compressed CF netCDF
file (:func:`assemble`) or into a Zarr store (:func:`assemble_zarr`, an output path ending in
``.zarr``).

Both make the same two passes over the part files: :func:`read_parts_index` reads every point's
``status`` and ``message`` and the outputs' dimension lengths, then :func:`output_groups` hands
the outputs' full arrays a group at a time, at most :data:`ASSEMBLY_BUDGET` bytes at once. The
variables, coordinates and attributes both write are :mod:`sweeps.dataset`'s; where an output
lives (netCDF file or Zarr store), how it is read back and published are :mod:`sweeps.stores`'.
The netCDF file is written with the netCDF4 library and reads with plain
``xarray.open_dataset``; the Zarr store is format 3 with consolidated metadata, each variable
chunked along the sweep dimensions (:func:`zarr_chunks`) and whole along the outputs' own.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from groovewear.sweeps.dataset import (
    MESSAGE_ATTRS,
    STATUS_ATTRS,
    CoordVar,
    auxiliary_coordinates,
    coordinate_variables,
    extra_dims,
    output_attrs,
)
from groovewear.sweeps.errors import RunError, one_line
from groovewear.sweeps.grid import Sweep
from groovewear.sweeps.layout import Layout
from groovewear.sweeps.partfiles import part_name
from groovewear.sweeps.registry import OutputSpec
from groovewear.sweeps.stores import netcdf_lock

__all__ = [
    "ASSEMBLY_BUDGET",
    "ZARR_CHUNK_BYTES",
    "PartsIndex",
    "assemble",
    "assemble_zarr",
    "output_groups",
    "read_parts_index",
    "zarr_chunks",
]

#: bytes of full-size arrays held at once while assembling the final file
ASSEMBLY_BUDGET = 256 * 2**20
COMPRESSION = {"compression": "zlib", "complevel": 4, "shuffle": True}
#: the uncompressed size a Zarr chunk aims at [bytes]: along the sweep dimensions a variable is
#: cut into chunks of about this size (the outputs' own dimensions stay whole)
ZARR_CHUNK_BYTES = 8 * 2**20


# --------------------------------------------------------------------------------------------
# the two passes over the part files, and the netCDF file


@dataclass
class PartsIndex:
    """What the first pass over the part files gives: every point's ``status`` and
    ``message`` (flat, in point order) and the length of every output dimension."""

    status: np.ndarray
    message: np.ndarray
    sizes: dict[str, int]
    parts: list[Path]


def read_parts_index(
    parts_dir: Path, sweep: Sweep, layout: Layout, n_batches: int, batch_size: int
) -> PartsIndex:
    """Status, message and the dims' lengths from the part files (:func:`assemble`'s and
    :func:`assemble_zarr`'s first pass).

    Raises
    ------
    RunError
        A part file is missing, does not read or holds another batch's points.
    """
    n = sweep.n_points
    parts = [parts_dir / part_name(b) for b in range(n_batches)]
    missing = [p.name for p in parts if not p.is_file()]
    if missing:
        raise RunError(f"{parts_dir}: missing part files {missing[:3]}")
    sizes = dict(layout.dim_sizes)
    status = np.empty(n, dtype=np.int8)
    message = np.empty(n, dtype=object)
    for b, path in enumerate(parts):
        with _read_part(path) as part:
            lo = b * batch_size
            k = len(part["status"])
            if k != min(batch_size, n - lo):  # never a file with another batch's points
                raise RunError(
                    f"{path}: holds {k} points, batch {b} has {min(batch_size, n - lo)}; "
                    "rerun with --resume to compute it again"
                )
            status[lo : lo + k] = part["status"]
            message[lo : lo + k] = part["message"].tolist()
            names, lengths = part["dim_names"].tolist(), part["dim_sizes"].tolist()
            for dim, length in zip(names, lengths, strict=True):
                if dim not in layout.dim_sizes:
                    sizes[dim] = max(sizes.get(dim, 0), length)
    for dim in extra_dims(layout):
        sizes.setdefault(dim, 0)
    return PartsIndex(status, message, sizes, parts)


@contextlib.contextmanager
def _read_part(path: Path) -> Iterator[Any]:
    """A part file opened with :func:`numpy.load`; a part that does not read (damaged after
    it was checked) raises RunError naming it, as one line."""
    try:
        with np.load(path) as part:
            yield part
    except (RuntimeError, OSError):
        raise
    except Exception as exc:  # zipfile, numpy: BadZipFile, ValueError, EOFError, KeyError
        raise RunError(
            f"{path}: unreadable part ({one_line(exc, with_type=True)}); rerun with --resume "
            "to compute it again"
        ) from exc


def output_groups(
    index: PartsIndex, layout: Layout, batch_size: int
) -> Iterator[dict[str, np.ndarray]]:
    """The outputs' full arrays (points first, flat), a group at a time: each group's arrays
    take at most :data:`ASSEMBLY_BUDGET` bytes (one output more than that goes alone)."""
    n, sizes = index.status.size, index.sizes
    for group in _groups(layout.specs, n, sizes):
        full = {
            s.name: np.full(
                (n, *(sizes[d] for d in s.dims)),
                0 if s.dtype == "bool" else np.nan,
                dtype=np.int8 if s.dtype == "bool" else float,
            )
            for s in group
        }
        for b, path in enumerate(index.parts):
            with _read_part(path) as part:
                lo = b * batch_size
                for s in group:
                    arr = part[s.name]
                    full[s.name][
                        (slice(lo, lo + arr.shape[0]), *(slice(0, m) for m in arr.shape[1:]))
                    ] = arr
        yield full
        del full


def _write_coord(nc: Any, coord: CoordVar) -> None:
    if coord.is_text:
        _write_text(nc, coord.name, coord.dims, coord.values, coord.attrs)
        return
    values = np.asarray(coord.values)
    dtype = "i8" if values.dtype.kind in "iub" else "f8"
    var = nc.createVariable(coord.name, dtype, coord.dims)
    var[:] = values.astype(dtype)
    for key, value in coord.attrs.items():
        var.setncattr(key, value)


def _write_text(
    nc: Any, name: str, dims: tuple[str, ...], values: np.ndarray, attrs: dict, **kwargs: Any
) -> Any:
    """A text variable as a CF char array (its UTF-8 bytes over the last dimension
    ``<name>_strlen``, ``_Encoding = "utf-8"``): what CF 1.0 to 1.10 and every checker read;
    xarray reads it back as strings. Returns the variable."""
    import netCDF4

    encoded = [str(v).encode("utf-8") for v in np.asarray(values, dtype=object).ravel()]
    width = max([1, *(len(e) for e in encoded)])
    strlen = f"{name}_strlen"
    nc.createDimension(strlen, width)
    var = nc.createVariable(name, "S1", (*dims, strlen), **kwargs)
    var.set_auto_chartostring(False)
    chars = netCDF4.stringtochar(np.array(encoded, dtype=f"S{width}"))
    var[...] = chars.reshape((*np.shape(values), width))
    var.setncattr("_Encoding", "utf-8")
    for key, value in attrs.items():
        var.setncattr(key, value)
    return var


def assemble(
    parts_dir: Path,
    target: Path,
    sweep: Sweep,
    layout: Layout,
    n_batches: int,
    batch_size: int,
    attrs: dict[str, str],
) -> np.ndarray:
    """Assemble the part files into ``target`` (compressed netCDF4); returns the status array.

    Memory: full arrays of at most :data:`ASSEMBLY_BUDGET` bytes are held at once (outputs are
    read from the parts group by group, :func:`output_groups`).
    """
    import netCDF4

    index = read_parts_index(parts_dir, sweep, layout, n_batches, batch_size)
    sizes = index.sizes
    sweep_dims = sweep.dims
    grid_shape = sweep.shape
    coords = coordinate_variables(sweep, layout, sizes)
    specs = {s.name: s for s in layout.specs}

    # under xarray's netCDF lock: no other thread may be in HDF5 meanwhile (stores.netcdf_lock)
    with netcdf_lock(), netCDF4.Dataset(target, "w", format="NETCDF4") as nc:
        for key, value in attrs.items():
            nc.setncattr(key, value)
        for dim, size in zip(sweep_dims, grid_shape, strict=True):
            nc.createDimension(dim, size)
        for dim in extra_dims(layout):
            nc.createDimension(dim, sizes[dim])
        for coord in coords:
            _write_coord(nc, coord)

        # status and message
        point_coords = auxiliary_coordinates(coords, sweep_dims)
        var = nc.createVariable("status", "i1", sweep_dims, **COMPRESSION)
        for key, value in STATUS_ATTRS.items():
            var.setncattr(key, value)
        if point_coords:
            var.setncattr("coordinates", point_coords)
        var[...] = index.status.reshape(grid_shape)
        var = _write_text(
            nc, "message", sweep_dims, index.message.reshape(grid_shape), {}, **COMPRESSION
        )
        for key, value in MESSAGE_ATTRS.items():
            var.setncattr(key, value)
        if point_coords:
            var.setncattr("coordinates", point_coords)

        # outputs, in groups that fit the memory budget
        for full in output_groups(index, layout, batch_size):
            for name, values in full.items():
                s = specs[name]
                dims = (*sweep_dims, *s.dims)
                if s.dtype == "bool":
                    var = nc.createVariable(s.name, "i1", dims, **COMPRESSION)
                else:
                    var = nc.createVariable(s.name, "f8", dims, fill_value=np.nan, **COMPRESSION)
                for key, value in output_attrs(s).items():
                    var.setncattr(key, value)
                aux = auxiliary_coordinates(coords, dims)
                if aux:
                    var.setncattr("coordinates", aux)
                var[...] = values.reshape((*grid_shape, *values.shape[1:]))
    with open(target, "rb") as fh:
        os.fsync(fh.fileno())
    return index.status


def _groups(specs: Sequence[OutputSpec], n: int, sizes: dict[str, int]) -> list[list[OutputSpec]]:
    groups: list[list[OutputSpec]] = [[]]
    used = 0
    for s in specs:
        nbytes = 8 * n * int(np.prod([sizes[d] for d in s.dims]))
        if groups[-1] and used + nbytes > ASSEMBLY_BUDGET:
            groups.append([])
            used = 0
        groups[-1].append(s)
        used += nbytes
    return [g for g in groups if g]


# --------------------------------------------------------------------------------------------
# the Zarr store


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

    The store has the variables, coordinates and attributes of :func:`assemble`'s
    netCDF file (the labels and messages as strings): xarray writes the coordinates, ``status``,
    ``message`` and the outputs' metadata, then the outputs are written group by group into
    their arrays, at most :data:`ASSEMBLY_BUDGET` bytes at a time. Every file of
    the store is synced before this returns.
    """
    import dask.array as da
    import xarray as xr
    import zarr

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
