"""Reading groovewear results datasets: open, combine, select, and the argmin query.

The Python API behind ``groovewear query`` and ``groovewear plot``, for notebooks as well::

    from groovewear.sweeps.query import open_results, open_many, select, argmin
    ds = open_results("overnight.nc")
    best = argmin(select(ds, {"speed_rpm": 6000, "radial_load_N": 2000})[0],
                  "wear_mass_mg", over="span_deg")

Every function takes and returns :class:`xarray.Dataset` objects; nothing here needs the model.
Bad input (unknown dimension, variable or value, a file that is not a groovewear dataset) raises
:class:`DatasetError` (groovewear.sweeps.errors), which the CLI maps to exit status 2.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.combine import combine, format_value, point_dims
from groovewear.sweeps.errors import DatasetError, GroovewearError, one_line
from groovewear.sweeps.registry import EXTRA_DIMS, STATUS_OK
from groovewear.sweeps.stores import is_zarr_store, open_raw, with_labels

__all__ = [
    "parse_selections",
    "argmin",
    "check_results",
    "combine_notes",
    "default_variables",
    "open_many",
    "open_results",
    "reading",
    "select",
    "status_mask",
]


# --------------------------------------------------------------------------------------------
# opening


def check_results(ds: xr.Dataset, source: str) -> xr.Dataset:
    """Check that ``ds`` is a groovewear results dataset; return it unchanged.

    A groovewear dataset has the global attribute ``source = "groovewear"`` or a
    ``groovewear_version`` attribute, and a ``status`` variable.

    Raises
    ------
    DatasetError
        Naming ``source`` and what is missing.
    """
    if "study_name" in ds.attrs and "trial" in ds.dims and "status" not in ds.variables:
        stem = Path(source).with_suffix("")
        raise DatasetError(
            f"{source}: the trials file of the optimisation study "
            f"{ds.attrs['study_name']!r} written by a groovewear optimise before trials files "
            "had a status variable; rerun the same groovewear optimise command to rewrite it "
            f"(it runs no trial twice), or read it with xarray.open_dataset or as {stem}.csv"
        )
    missing = []
    if ds.attrs.get("source") != "groovewear" and "groovewear_version" not in ds.attrs:
        missing.append("no global attribute source = 'groovewear' or groovewear_version")
    if "status" not in ds.variables:
        missing.append("no 'status' variable")
    if missing:
        raise DatasetError(f"{source}: not a groovewear dataset ({'; '.join(missing)})")
    return ds


def open_results(path: str | Path, chunks: Mapping[str, int] | None = None) -> xr.Dataset:
    """Open one results file lazily (values are read when used) and check it.

    Parameters
    ----------
    path : str or Path
        A netCDF file or a Zarr store (``*.zarr``) written by ``groovewear sweep``. A dimension
        stored as an index with labels (``side`` and ``side_label``) comes with the labels as
        its coordinate (:func:`sweeps.stores.with_labels`).
    chunks : mapping, optional
        Dask chunks (``{}`` for one chunk per variable); None reads with xarray's lazy
        indexing, without Dask.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    DatasetError
        The file does not exist, is not netCDF, or is not a groovewear dataset.
    """
    path = Path(path)
    store = is_zarr_store(path)  # a Zarr store (sweeps.stores) is a folder
    if path.is_dir() and not store:
        what = (
            "the parts of a sweep that is running or was stopped; query its output once the "
            "sweep (or its --resume) has finished"
            if path.name.endswith(".parts")
            else "expected a results file or a Zarr store"
        )
        raise DatasetError(f"{path}: is a folder, {what}")
    if not store and not path.is_file():
        raise DatasetError(f"{path}: no such file")
    try:
        ds = open_raw(path, chunks=chunks)
    except Exception as exc:  # netCDF4/h5py/scipy/zarr each raise their own types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        kind = "Zarr store" if store else "netCDF file"
        raise DatasetError(f"{path}: not a readable {kind} ({first})") from None
    try:
        # side / region: the file's index with its side_label words -> the words (old files
        # hold the words themselves), so --sel side=loaded and plots' tick labels work
        return with_labels(check_results(ds, str(path)))
    except DatasetError:
        ds.close()
        raise


#: where a storage library's code lives: an error raised from there, while values are read,
#: is a damaged file (a corrupt Zarr chunk, a netCDF chunk that does not decompress)
_STORAGE_CODE = (
    "/zarr/",
    "numcodecs",
    "/netCDF4",
    "netCDF4/",
    "/h5py/",
    "/h5netcdf/",
    "/xarray/backends/",
)


def _from_storage(exc: BaseException) -> bool:
    tb = exc.__traceback__
    while tb is not None:
        name = tb.tb_frame.f_code.co_filename.replace("\\", "/")
        if any(part in name for part in _STORAGE_CODE):
            return True
        tb = tb.tb_next
    return False


@contextlib.contextmanager
def reading(paths: Sequence[str | Path] | str | Path) -> Iterator[None]:
    """Word an error that the storage libraries (zarr, numcodecs, netCDF4, HDF5) raise while
    the values of ``paths`` are read, a damaged chunk or a truncated file, as one
    :class:`DatasetError` naming the file(s) (exit 2, not a traceback). ``query``, ``plot``,
    ``sensitivity`` and ``report`` read their results inside it.

    Raises
    ------
    DatasetError
        ``"bad.zarr: damaged data: reading it failed (RuntimeError: Zstd decompression error:
        invalid input data); restore the file, or rerun the sweep that wrote it"``.
    """
    names = [str(paths)] if isinstance(paths, str | Path) else [str(p) for p in paths]
    try:
        yield
    except GroovewearError:
        raise
    except (BrokenPipeError, KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:
        if not _from_storage(exc):
            raise
        named = [n for n in names if n in str(exc) or str(Path(n).resolve()) in str(exc)]
        where = ", ".join(named or names)
        raise DatasetError(
            f"{where}: damaged data: reading it failed ({one_line(exc, with_type=True)}); "
            "restore the file, or rerun the sweep that wrote it"
        ) from exc


def open_many(paths: Sequence[str | Path]) -> xr.Dataset:
    """Open several results files and combine them along their coordinates.

    Two sweeps over disjoint ranges of one axis (say speeds 3000-4000 and 5000-6000 rpm, the
    other axes equal) become one dataset over the union, with
    :func:`xarray.combine_by_coords`. Sampled designs (``sample`` or ``point`` dimension) are
    appended and renumbered, with a ``source_index`` coordinate naming each point's file. Sources with different configs may be combined; global
    attributes that differ between the sources are dropped, and the combined dataset keeps every
    source's file name and ``config_sha256`` in the list attributes ``source_files`` and
    ``source_config_sha256`` (in the order of ``paths``).

    Parameters
    ----------
    paths : sequence of str or Path
        One or more results files.

    Returns
    -------
    xarray.Dataset
        Lazy (Dask-backed) when more than one file is given.

    Raises
    ------
    DatasetError
        A file is refused by :func:`open_results`, or the files overlap or do not tile a
        regular grid.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise DatasetError("no results file given")
    if len(paths) == 1:
        return open_results(paths[0])
    datasets: list[xr.Dataset] = []
    try:
        for p in paths:
            datasets.append(open_results(p, chunks={}))
        combined = combine(datasets, paths)
    except DatasetError:
        for d in datasets:
            d.close()
        raise
    combined.set_close(lambda: [d.close() for d in datasets])
    return combined


def combine_notes(ds: xr.Dataset) -> list[str]:
    """A note when a combined dataset's files were computed with different configs."""
    hashes = ds.attrs.get("source_config_sha256")
    if hashes is None or len(set(hashes)) <= 1:
        return []
    differences = ds.attrs.get("source_config_differences")
    if isinstance(differences, str):
        differences = [differences]
    where = (
        "; they differ in " + "; ".join(differences)
        if differences
        else " (attribute source_config_sha256)"
    )
    return [
        f"note: the {len(hashes)} files were computed with {len(set(hashes))} different "
        f"configs{where}"
    ]


# --------------------------------------------------------------------------------------------
# structure


def status_mask(ds: xr.Dataset) -> xr.DataArray:
    """True where a point's ``status`` is ok."""
    return ds["status"] == STATUS_OK


def default_variables(ds: xr.Dataset) -> list[str]:
    """The scalar outputs (one value per point), in file order, with ``status`` last."""
    dims = set(point_dims(ds))
    names = [
        name
        for name, var in ds.data_vars.items()
        if name not in ("status", "message") and set(var.dims) <= dims and var.dtype.kind in "biuf"
    ]
    return [*names, "status"]


def _listing(names: Iterable[str]) -> str:
    return ", ".join(names) or "(none)"


def check_variables(ds: xr.Dataset, names: Sequence[str], option: str = "--var") -> None:
    """Raise :class:`DatasetError` for a name that is not a data variable of ``ds``."""
    valid = list(ds.data_vars)
    for name in names:
        if name not in ds.data_vars:
            raise DatasetError(f"{option} {name}: unknown variable; valid: {_listing(valid)}")


def _ordered_dims(ds: xr.Dataset) -> list[str]:
    """The dimensions in a stable order for messages: the points' (sweep axes, ``sample``,
    ``point``), then :data:`EXTRA_DIMS` in their order, then any other (not the order in which
    the model happens to list its outputs)."""
    first = [d for d in point_dims(ds) if d in ds.dims] if "status" in ds.variables else []
    extra = [d for d in EXTRA_DIMS if d in ds.dims and d not in first]
    return [*first, *extra, *(str(d) for d in ds.dims if d not in first and d not in extra)]


def check_dim(ds: xr.Dataset, dim: str, option: str) -> None:
    """Raise :class:`DatasetError` when ``dim`` is not a dimension of ``ds``."""
    if dim not in ds.dims:
        raise DatasetError(f"{option} {dim}: unknown dimension; valid: {_listing(ds.dims)}")


# --------------------------------------------------------------------------------------------
# select


def _describe_range(dim: str, values: np.ndarray, units: str = "") -> str:
    if values.dtype.kind in "OUS":
        return f"valid {dim}: {_listing(str(v) for v in values)}"
    lo, hi = np.nanmin(values), np.nanmax(values)
    unit = f" {units}" if units and units != "1" else ""
    return f"{dim} ranges {format_value(lo)} to {format_value(hi)}{unit} ({values.size} values)"


def _nearest_index(
    dim: str, values: np.ndarray, target: float, units: str = ""
) -> tuple[int, bool]:
    """Index of ``target`` in the 1-D numeric ``values``: (index, exact).

    Exact is equality to 1e-9 relative; otherwise the nearest value counts if it lies within
    one coordinate spacing of the target: inside the range the spacing is the gap between the
    two values either side, beyond an end the gap between the last two values.
    """
    distance = np.abs(values - target)
    index = int(np.nanargmin(distance))
    scale = max(abs(target), float(np.nanmax(np.abs(values))), 1e-300)
    if distance[index] <= 1e-9 * scale:
        return index, True
    ordered = np.sort(values)
    if ordered.size >= 2:
        position = int(np.searchsorted(ordered, target))
        if position == 0:
            spacing = ordered[1] - ordered[0]
        elif position == ordered.size:
            spacing = ordered[-1] - ordered[-2]
        else:
            spacing = ordered[position] - ordered[position - 1]
        if distance[index] <= spacing * (1 + 1e-9):
            return index, False
    raise DatasetError(
        f"--sel {dim}={format_value(target)}: out of range; {_describe_range(dim, values, units)}"
    )


def _parse_number(dim: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"--sel {dim}={value}: not a number") from None
    if not math.isfinite(number):
        raise DatasetError(f"--sel {dim}={value}: not a finite number")
    return number


def select(ds: xr.Dataset, sel: Mapping[str, Any]) -> tuple[xr.Dataset, list[str]]:
    """Fix dimensions at values: exact match, else the nearest value within one spacing.

    Parameters
    ----------
    ds : xarray.Dataset
    sel : mapping
        Dimension name -> value (numbers or their strings; strings for string coordinates such
        as ``side``, matched exactly). A dimension without a coordinate takes an integer index.
        A 1-D non-dimension coordinate along the points (a sampled parameter along ``sample``)
        keeps the points equal to the value (exact match only).

    Returns
    -------
    (xarray.Dataset, list of str)
        The selection (fixed dimensions dropped, their values kept as scalar coordinates) and
        one note per value that was replaced by its nearest coordinate, e.g.
        ``"note: span_deg=24.3 -> nearest 24"``.

    Raises
    ------
    DatasetError
        Unknown dimension (listing the valid ones), a value that is not a number or lies out of
        range (giving the range), or a string value that is not a coordinate label.
    """
    notes: list[str] = []
    indexers: dict[str, int] = {}
    masks: list[tuple[str, xr.DataArray]] = []
    selectable = _ordered_dims(ds)
    selectable += [
        str(name)
        for name, coord in ds.coords.items()
        if name not in ds.dims and coord.ndim == 1 and coord.dims[0] in point_dims(ds)
    ]
    for dim, raw in sel.items():
        if dim not in selectable:
            raise DatasetError(f"--sel {dim}: unknown dimension; valid: {_listing(selectable)}")
        if dim not in ds.dims:  # a parameter along sample / point
            coord = ds[dim]
            target = _parse_number(dim, raw) if coord.dtype.kind in "biuf" else str(raw)
            if isinstance(target, float):
                scale = max(abs(target), 1e-300)
                hit = np.abs(coord - target) <= 1e-9 * scale
            else:
                hit = coord == target
            if not bool(hit.any()):
                raise DatasetError(
                    f"--sel {dim}={raw}: no point has this value; "
                    f"{_describe_range(dim, coord.values, coord.attrs.get('units', ''))}"
                )
            masks.append((coord.dims[0], hit))
            continue
        if dim not in ds.coords:  # a dimension without coordinate: positions
            size = ds.sizes[dim]
            try:
                position = int(str(raw))
            except ValueError:
                raise DatasetError(f"--sel {dim}={raw}: not an integer index") from None
            if not 0 <= position < size:
                raise DatasetError(
                    f"--sel {dim}={raw}: out of range; {dim} is an index 0 to {size - 1}"
                )
            indexers[dim] = position
            continue
        values = ds[dim].values
        if values.dtype.kind in "OUS":
            labels = [str(v) for v in values]
            if str(raw) not in labels:
                raise DatasetError(f"--sel {dim}={raw}: unknown value; valid: {_listing(labels)}")
            indexers[dim] = labels.index(str(raw))
            continue
        target = _parse_number(dim, raw)
        index, exact = _nearest_index(
            dim, values.astype(float), target, ds[dim].attrs.get("units", "")
        )
        if not exact:
            notes.append(
                f"note: {dim}={format_value(raw)} -> nearest {format_value(values[index])}"
            )
        indexers[dim] = index
    keep: dict[str, np.ndarray] = {}
    for dim, hit in masks:
        keep[dim] = keep[dim] & hit.values if dim in keep else hit.values
    for dim in list(keep):
        if dim in indexers:  # an index and a parameter value on the same points
            keep[dim] = keep[dim] & (np.arange(keep[dim].size) == indexers.pop(dim))
    for hit in keep.values():
        if not hit.any():
            given = ", ".join(f"{k}={v}" for k, v in sel.items() if k not in ds.dims)
            raise DatasetError(f"--sel {given}: no point has all these values")
    out = ds.isel({**indexers, **{dim: np.flatnonzero(hit) for dim, hit in keep.items()}})
    return out, notes


# --------------------------------------------------------------------------------------------
# argmin


def argmin(ds: xr.Dataset, var: str, over: str, report: Sequence[str] = ()) -> xr.Dataset:
    """For every combination of the other coordinates, the ``over`` value minimising ``var``.

    Only points whose ``status`` is ok (and whose ``var`` is not NaN) compete; points not ok are
    left out and counted. A combination without any ok point gets NaN.

    Parameters
    ----------
    ds : xarray.Dataset
        A results dataset (possibly a selection).
    var : str
        The variable to minimise, e.g. ``"wear_mass_mg"``.
    over : str
        The dimension to minimise over, e.g. ``"span_deg"``.
    report : sequence of str
        Further variables to report at the minimising point, as ``<name>_at_min``.

    Returns
    -------
    xarray.Dataset
        Over the other dimensions of ``var``: ``<over>_at_min`` (the coordinate value; for a
        dimension without coordinate the index), ``<var>_min``, ``<name>_at_min`` for each
        reported variable and for each parameter coordinate along ``over`` (sampled designs),
        and ``excluded``, the number of points not ok left out per combination. The total left
        out is in the attribute ``excluded_total``.

    Raises
    ------
    DatasetError
        ``var`` or a reported name unknown, or ``over`` not a dimension of ``var``.
    """
    check_variables(ds, [var], "--argmin")
    check_variables(ds, list(report), "--var")
    values = ds[var]
    if over not in values.dims:
        raise DatasetError(
            f"--over {over}: not a dimension of {var}; valid: {_listing(values.dims)}"
        )
    if values.dtype.kind not in "biuf":
        raise DatasetError(f"--argmin {var}: not a numeric variable")
    ok = status_mask(ds)
    valid = ok & values.notnull()
    index = values.where(valid, np.inf).argmin(over).compute()
    found = valid.any(over).compute()

    def at_min(da: xr.DataArray) -> xr.DataArray:
        if over not in da.dims:
            picked = da
        else:
            picked = da.isel({over: index})
        picked = picked.drop_vars([c for c in picked.coords if c not in picked.dims])
        if picked.dtype.kind in "biuf":
            picked = picked.where(found)
        return picked

    out = xr.Dataset(coords={k: v for k, v in index.coords.items() if k in index.dims})
    if over in ds.coords:
        coord = ds[over]
        out[f"{over}_at_min"] = at_min(coord).broadcast_like(index)
        out[f"{over}_at_min"].attrs = {
            "units": coord.attrs.get("units", ""),
            "long_name": f"{coord.attrs.get('long_name', over)} at the minimum of {var}",
        }
    else:
        out[f"{over}_at_min"] = index.where(found).drop_vars(
            [c for c in index.coords if c not in index.dims]
        )
        out[f"{over}_at_min"].attrs = {"units": "1", "long_name": f"{over} index at the minimum"}
    out[f"{var}_min"] = at_min(values)
    out[f"{var}_min"].attrs = {
        "units": values.attrs.get("units", ""),
        "long_name": f"smallest {values.attrs.get('long_name', var)} over {over}",
    }
    parameters = [
        str(name) for name, coord in ds.coords.items() if name != over and coord.dims == (over,)
    ]
    for name in [*parameters, *report]:
        if name in (var,):
            continue
        picked = at_min(ds[name]).broadcast_like(index)
        picked.attrs = dict(ds[name].attrs)
        out[f"{name}_at_min"] = picked
    not_ok = ~ok
    excluded = not_ok.sum(over) if over in not_ok.dims else not_ok.astype("int64")
    out["excluded"] = excluded.astype("int64").drop_vars(
        [c for c in excluded.coords if c not in excluded.dims]
    )
    out["excluded"].attrs = {"units": "1", "long_name": f"points not ok left out over {over}"}
    out.attrs["excluded_total"] = int(not_ok.sum())
    out.attrs["argmin"] = f"{var} over {over}"
    for name, coord in ds.coords.items():  # keep scalar selections as scalar coordinates
        if coord.ndim == 0 and name not in out.coords:
            out = out.assign_coords({name: coord})
    return out


def parse_selections(items: list[str]) -> dict[str, str]:
    """``["span_deg=24", "side=loaded"]`` -> ``{"span_deg": "24", "side": "loaded"}``."""
    out: dict[str, str] = {}
    for item in items:
        dim, sep, value = item.partition("=")
        dim, value = dim.strip(), value.strip()
        if not sep or not dim or not value:
            raise DatasetError(f"--sel {item}: expected DIM=VALUE, e.g. --sel span_deg=24")
        if dim in out:
            raise DatasetError(f"--sel {dim}: given twice ({out[dim]} and {value})")
        out[dim] = value
    return out
