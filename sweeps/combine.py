"""Combining several results files into one dataset, for
:func:`groovewear.sweeps.query.open_many`: sweeps over disjoint coordinates with
:func:`xarray.combine_by_coords`, sampled designs appended and renumbered, and the config keys
(other than the sweep axes) whose values differ between the files; and the two helpers both
modules use (:func:`point_dims`, :func:`format_value`), here so that query imports combine and
not the other way round."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import DatasetError

__all__ = ["combine", "config_differences", "format_value", "point_dims"]


def point_dims(ds: xr.Dataset) -> tuple[str, ...]:
    """The dimensions of the points (sweep axes, ``sample`` or ``point``): those of ``status``."""
    return tuple(ds["status"].dims)


def format_value(value: Any) -> str:
    """A coordinate value in a message: a float as ``%g``, anything else as ``str``."""
    if isinstance(value, float | np.floating):
        return f"{float(value):g}"
    return str(value)


def combine(datasets: list[xr.Dataset], paths: list[Path]) -> xr.Dataset:
    """The open results ``datasets`` of the files ``paths`` as one dataset (what
    :func:`groovewear.sweeps.query.open_many` returns for more than one file)."""
    hashes = [str(d.attrs.get("config_sha256", "")) for d in datasets]
    differences = config_differences(datasets, paths) if len(set(hashes)) > 1 else []
    shapes = {point_dims(d) for d in datasets}
    if len(shapes) == 1 and next(iter(shapes)) in (("sample",), ("point",)):
        combined = _concat_points(datasets, paths, hashes)
        if differences:
            combined.attrs["source_config_differences"] = differences
        return combined
    if len({frozenset(shape) for shape in shapes}) > 1:
        described = "; ".join(
            f"{p.name}: {', '.join(point_dims(d)) or '(none)'}"
            for p, d in zip(paths, datasets, strict=True)
        )
        raise DatasetError(
            f"cannot combine files with different sweep axes ({described}); "
            "combine sweeps over the same axes"
        )
    try:
        combined = xr.combine_by_coords(
            datasets,
            compat="no_conflicts",
            data_vars="all",
            coords="different",
            join="outer",
            combine_attrs="drop_conflicts",
        )
    except (ValueError, KeyError) as exc:
        names = ", ".join(str(p) for p in paths)
        reason = str(exc).strip().splitlines()[0]
        raise DatasetError(f"{names}: cannot combine along the coordinates ({reason})") from None
    if not isinstance(combined, xr.Dataset):  # combine_by_coords may return a DataArray
        combined = combined.to_dataset()
    for dim in combined.dims:
        if dim in combined.indexes and not combined.indexes[dim].is_unique:
            index = combined.indexes[dim]
            twice = format_value(index[index.duplicated()][0])
            names = ", ".join(str(p) for p in paths)
            raise DatasetError(
                f"{names}: the files overlap in {dim} (at {dim}={twice}); "
                "combine files over disjoint coordinates"
            )
    combined.attrs["source_files"] = [str(p) for p in paths]
    combined.attrs["source_config_sha256"] = hashes
    if differences:
        combined.attrs["source_config_differences"] = differences
    combined.attrs["source"] = "groovewear"
    return combined


#: config tables that do not change what a point computes, or that describe the axes
_NOT_COMPARED = ("sweep", "output", "execution", "optimise")


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in node.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flat(value, path + "."))
        else:
            out[path] = value
    return out


def _swept_paths(config: dict[str, Any]) -> set[str]:
    """Config paths that are axes (or sampled, or listed points) of a config's [sweep]."""
    sweep = config.get("sweep", {})
    paths: set[str] = set()
    for point in sweep.get("points", []) or []:
        for key, value in point.items():
            if isinstance(value, dict) and "." not in key:
                paths.update(f"{key}.{k}" for k in value)
            else:
                paths.add(key)
    range_keys = {"start", "stop", "num", "step"}

    def walk(node: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict) and not set(value) & range_keys:
                walk(value, f"{prefix}{key}.")
            else:
                paths.add(f"{prefix}{key}")

    walk({k: v for k, v in sweep.items() if isinstance(v, dict)}, "")
    return paths


def config_differences(datasets: Sequence[xr.Dataset], paths: Sequence[Path]) -> list[str]:
    """The config keys other than the sweep axes whose values differ between the files, as
    ``"operating.duration_h (a.nc: 3, b.nc: 1)"`` (from each file's ``config`` attribute, the
    resolved config; a key swept in any file is not compared)."""
    import tomllib

    flats: list[dict[str, Any]] = []
    swept: set[str] = set()
    for d in datasets:
        try:
            config = tomllib.loads(str(d.attrs.get("config", "")))
        except tomllib.TOMLDecodeError:
            config = {}
        swept |= _swept_paths(config)
        flats.append(_flat({k: v for k, v in config.items() if k not in _NOT_COMPARED}))
    keys = sorted(set().union(*flats) - swept)
    out = []
    for key in keys:
        values = [f.get(key, "(unset)") for f in flats]
        if all(v == values[0] for v in values[1:]):
            continue
        shown = ", ".join(
            f"{Path(p).name}: {format_value(v) if not isinstance(v, str) else v}"
            for p, v in zip(paths, values, strict=True)
        )
        out.append(f"{key} ({shown})")
    return out


def _concat_points(datasets: list[xr.Dataset], paths: list[Path], hashes: list[str]) -> xr.Dataset:
    """Sampled designs (``sample`` / ``point`` numbered 0..n-1 in every file) are appended,
    renumbered, with ``source_index`` saying which file each point came from."""
    dim = point_dims(datasets[0])[0]
    tagged = [
        d.assign_coords(source_index=(dim, np.full(d.sizes[dim], i, dtype=np.int64)))
        for i, d in enumerate(datasets)
    ]
    combined = xr.concat(
        tagged, dim=dim, data_vars="all", join="outer", combine_attrs="drop_conflicts"
    )
    attrs = dict(combined[dim].attrs) if dim in combined.coords else {}
    combined = combined.assign_coords({dim: (dim, np.arange(combined.sizes[dim]), attrs)})
    combined["source_index"].attrs = {
        "units": "1",
        "long_name": "position of the point's file in the source_files attribute",
    }
    combined.attrs["source_files"] = [str(p) for p in paths]
    combined.attrs["source_config_sha256"] = hashes
    combined.attrs["source"] = "groovewear"
    return combined
