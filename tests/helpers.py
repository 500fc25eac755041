"""Helpers shared by test modules (import them as ``from helpers import ...``): a stand-in study's
raw tables and the TOML text of raw tables, the fault tests' sweep, progress lines, and the
comparison of two results datasets (:func:`assert_datasets_equal`)."""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.stores import open_raw


def standin_study(space: dict, conditions: list[dict], *, model: dict | None = None, **optimise):
    """The raw tables of an optimisation study of the stand-in model: [model] (fidelity
    "standin", then ``model``'s keys) and [optimise] (``optimise``'s keys, then the search
    space over the ``[groove]`` keys of ``space`` and the ``conditions``). A bound in ``space``
    is a table, or a ``(low, high)`` pair."""
    groove = {
        key: {"low": bound[0], "high": bound[1]} if isinstance(bound, tuple) else bound
        for key, bound in space.items()
    }
    return {
        "model": {"fidelity": "standin", **(model or {})},
        "optimise": {**optimise, "space": {"groove": groove}, "conditions": conditions},
    }


def toml_text(raw: dict) -> str:
    """The TOML text of ``raw``, a table of tables, written as by hand: a ``[table]`` for each
    top-level table and for each table that holds tables (its plain keys first), a
    ``[[table]]`` for each table in a list of tables, every other table inline
    (``span_deg = {low = 12, high = 28}``)."""
    lines: list[str] = []
    for name, table in raw.items():
        _table(name, table, lines)
    return "\n".join(lines) + "\n"


def _table(path: str, table: dict, lines: list[str]) -> None:
    plain = {k: v for k, v in table.items() if not _holds_tables(v) and not _table_list(v)}
    if plain:
        lines.append(f"[{path}]")
        lines.extend(f"{key} = {_value(value)}" for key, value in plain.items())
    for key, value in table.items():
        if _holds_tables(value):
            _table(f"{path}.{key}", value, lines)
        elif _table_list(value):
            for item in value:
                lines.append(f"[[{path}.{key}]]")
                lines.extend(f"{k} = {_value(v)}" for k, v in item.items())


def _holds_tables(value) -> bool:
    return isinstance(value, dict) and any(
        isinstance(v, dict) or _table_list(v) for v in value.values()
    )


def _table_list(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return repr(value)


def run_study(raw: dict, name: str, storage: str):
    """Run the study ``name`` of the raw tables ``raw`` (a config ``<name>.toml``) in this process
    to its n_trials, on ``storage``: (the Optuna study, its OptimiseConfig)."""
    from groovewear.optimise import open_study, parse_optimise, work
    from groovewear.optimise._study import WorkerSpec
    from groovewear.sweeps.config import Config

    source = f"{name}.toml"
    config = Config.from_raw(raw, source)
    cfg = parse_optimise(config)
    study, _ = open_study(config, source, cfg, storage, name)
    work(WorkerSpec(config, cfg, storage, name, cfg.n_trials, None))
    return study, cfg


def plot_cli(path, options: str, out) -> int:
    """The exit status of ``groovewear plot path OPTIONS --out out`` run in this process,
    ``options`` split at white space."""
    from groovewear.sweeps.cli import main

    return main(["plot", str(path), *options.split(), "--out", str(out)])


def sampled_sweep(mode: str, samples: int, seed: int, table: str, **ranges: tuple) -> dict:
    """A [sweep] table drawing ``samples`` points by ``mode`` ("sobol", "lhs", "morris"),
    seeded, over keys of ``[table]``, each in its ``(start, stop)`` range."""
    axes = {key: {"start": start, "stop": stop} for key, (start, stop) in ranges.items()}
    return {"mode": mode, "samples": samples, "seed": seed, table: axes}


#: a progress line of a sweep or study whose stderr is not a terminal (sweeps/progress.py)
#: The fault tests' sweep: 5 speeds x 8 spans x 2 widths = 80 stand-in points in 20 batches of 4
FAULT_SWEEP = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = {start = 2000, stop = 6000, step = 1000}
[sweep.groove]
span_deg = {start = 12, stop = 40, step = 4}
width_mm = [1.5, 2.5]
[execution]
batch_size = 4
"""


PROGRESS_LINE = re.compile(
    r"groovewear (sweep|optimise): [\d,]+ of [\d,]+ (points|trials) \(\d+ %\).*"
)


def without_progress(text: str) -> list[str]:
    """The lines of a command's stderr without its progress lines (and Dask's dashboard note)."""
    return [
        line
        for line in text.splitlines()
        if not PROGRESS_LINE.fullmatch(line) and not line.startswith("dask dashboard:")
    ]


def assert_datasets_equal(
    a: Any, b: Any, ignore_attrs: Sequence[str] = ("created", "history")
) -> None:
    """Assert two results datasets (paths, netCDF or Zarr, or xarray Datasets) are identical
    in every variable, coordinate and attribute, NaN equal to NaN, except the global attributes
    ``ignore_attrs`` (by default the two that say when and how a file was written: ``created``
    and ``history``). Values are compared, not their storage (a netCDF char array and a Zarr
    string array holding the same text are equal; attributes' numbers are compared as numbers).

    Raises
    ------
    AssertionError
        With xarray's description of the first difference.
    """

    def load(x: Any) -> xr.Dataset:
        if isinstance(x, str | os.PathLike):
            with open_raw(Path(x)) as ds:
                return ds.load()
        return x

    da, db = _plain(load(a)), _plain(load(b))
    for key in ignore_attrs:
        da.attrs.pop(key, None)
        db.attrs.pop(key, None)
    xr.testing.assert_identical(da, db)


def _plain(ds: Any) -> Any:
    """A copy whose text arrays are numpy object arrays of str and whose attributes' arrays and
    lists are tuples of Python numbers, so that storage types do not count in comparisons."""

    def attrs(mapping: dict) -> dict:
        out = {}
        for key, value in mapping.items():
            if isinstance(value, np.ndarray | list | tuple):
                value = tuple(np.asarray(value).tolist())
            elif isinstance(value, np.generic):
                value = value.item()
            out[key] = value
        return out

    ds = ds.copy()
    for name in list(ds.variables):
        var = ds.variables[name]
        if var.dtype.kind in "USOT":
            var = var.copy(data=np.asarray(var.values, dtype=object))
            if name in ds.dims:  # an index: replace it as a coordinate
                ds = ds.assign_coords({name: var})
            else:
                ds[name] = var
        ds.variables[name].attrs = attrs(dict(var.attrs))
    ds.attrs = attrs(dict(ds.attrs))
    return ds
