"""``groovewear query DATASET``: select from a results file, or find the argmin over a dimension.

Output goes to stdout as an aligned table (units in the header), CSV or JSON, one row per
combination of the remaining dimensions; notes (nearest values used, points left out) go to
stderr so that stdout stays machine-readable.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.cli._options import add_command, add_results_options
from groovewear.sweeps.errors import DatasetError
from groovewear.sweeps.query import (
    argmin,
    check_dim,
    check_variables,
    combine_notes,
    default_variables,
    open_many,
    parse_selections,
    point_dims,
    reading,
    select,
)

FORMATS = ("table", "csv", "json")


@dataclass(frozen=True)
class Column:
    name: str
    units: str
    values: np.ndarray  # flattened over the rows


def _flag_labels(var: xr.DataArray) -> dict[int, str] | None:
    meanings = var.attrs.get("flag_meanings")
    flags = var.attrs.get("flag_values")
    if meanings is None or flags is None:
        return None
    return {int(v): m for v, m in zip(np.atleast_1d(flags), str(meanings).split(), strict=False)}


def columns_of(
    ds: xr.Dataset, names: list[str], dim_order: list[str] | None = None
) -> list[Column]:
    """Columns of a long-format table of ``names``: first the coordinates (one per dimension and
    one per scalar selection, in ``dim_order`` when given), then the parameters along
    ``sample`` / ``point``, then the variables, broadcast over the union of their dims.

    ``status`` shows its flag meanings ("ok", "infeasible", "error"; "missing" for a point in
    none of several combined files).
    """
    arrays = [ds[n] for n in names]
    dims: list[str] = []
    for da in arrays:
        dims += [d for d in da.dims if d not in dims]
    order = [d for d in ds.dims if d in dims]
    shape = tuple(ds.sizes[d] for d in order)
    size = math.prod(shape)
    columns: list[Column] = []
    grids = np.indices(shape).reshape(len(order), size) if order else np.zeros((0, 1), int)
    leading = [str(n) for n, c in ds.coords.items() if c.ndim == 0 or n in order]
    leading += [d for d in order if d not in leading]  # dimensions without coordinate
    if dim_order:  # the file's order, also for dims fixed by --sel
        rank = {d: i for i, d in enumerate(dim_order)}
        leading.sort(key=lambda d: rank.get(d, len(rank)))
    for name in leading:
        units = ds[name].attrs.get("units", "") if name in ds.coords else ""
        if name in order:
            values = ds[name].values if name in ds.coords else np.arange(ds.sizes[name])
            columns.append(Column(name, units, values[grids[order.index(name)]]))
        else:
            columns.append(Column(name, units, np.full(size, ds[name].values.item())))
    for name, coord in ds.coords.items():  # parameters along sample / point
        if coord.ndim == 1 and name not in order and coord.dims[0] in order:
            axis = order.index(coord.dims[0])
            units = coord.attrs.get("units", "")
            columns.append(Column(str(name), units, coord.values[grids[axis]]))
    for name, da in zip(names, arrays, strict=True):
        missing = {d: ds.sizes[d] for d in order if d not in da.dims}
        full = da.expand_dims(missing) if missing else da
        values = np.asarray(full.transpose(*order).values).reshape(size)
        labels = _flag_labels(da) if name == "status" else None  # booleans stay 0/1
        if labels is not None:
            values = np.array(
                [labels.get(int(v), str(v)) if v == v else "missing" for v in values],
                dtype=object,
            )  # NaN status: a point absent from every combined file
        columns.append(Column(name, da.attrs.get("units", ""), values))
    return columns


def _cells(values: np.ndarray, fmt: str) -> list[Any]:
    """One column's values for ``fmt``: floats as ``repr`` in CSV (exact round trip), ``%.6g``
    in tables, numbers or null in JSON; integers and strings as they are."""
    items = values.tolist()  # Python scalars, fast
    if values.dtype.kind == "f":
        if fmt == "csv":
            return [repr(v) for v in items]
        if fmt == "json":
            return [v if math.isfinite(v) else None for v in items]
        return [f"{v:.6g}" for v in items]
    out = [v.decode() if isinstance(v, bytes) else v for v in items]
    if values.dtype.kind == "O":  # mixed objects: floats among them formatted like floats
        out = [_cells(np.array([v]), fmt)[0] if isinstance(v, float) else v for v in out]
    return out


def render(columns: list[Column], fmt: str) -> str:
    """The table as text in ``fmt`` (table, csv or json)."""
    cells = [_cells(np.asarray(c.values), fmt) for c in columns]
    if fmt == "json":
        names = [c.name for c in columns]
        records = [dict(zip(names, row, strict=True)) for row in zip(*cells, strict=True)]
        doc = {"units": {c.name: c.units for c in columns}, "rows": records}
        return json.dumps(doc, indent=1, allow_nan=False) + "\n"
    if fmt == "csv":
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([c.name for c in columns])
        writer.writerows(zip(*cells, strict=True))
        return buffer.getvalue()
    header = [f"{c.name} [{c.units}]" if c.units else c.name for c in columns]
    texts = [[str(v) for v in column] for column in cells]
    widths = [max([len(h), *map(len, t)]) for h, t in zip(header, texts, strict=True)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines += [
        "  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True))
        for row in zip(*texts, strict=True)
    ]
    return "\n".join(lines) + "\n"


def _check_extra_dims(ds: xr.Dataset, names: list[str]) -> None:
    """Refuse variables whose extra dims (layer, psi_deg, ...) differ: their table would be a
    cross product of unrelated axes."""
    extras: dict[tuple[str, ...], str] = {}
    for name in names:
        extra = tuple(d for d in ds[name].dims if d not in point_dims(ds))
        if extra:
            extras.setdefault(extra, name)
    if len(extras) > 1:
        described = "; ".join(f"{n} over {', '.join(e)}" for e, n in extras.items())
        raise DatasetError(
            f"--var: variables with different extra dimensions cannot share a table "
            f"({described}); query them separately"
        )


def query(args: argparse.Namespace) -> tuple[str, list[str]]:
    """Run the query of parsed arguments: (text for stdout, notes for stderr)."""
    if (args.argmin is None) != (args.over is None):
        raise DatasetError("--argmin VAR and --over DIM go together; give both")
    sel = parse_selections(args.sel)
    with reading(args.dataset), open_many(args.dataset) as ds:
        return _query(ds, args, sel)


def _query(ds: xr.Dataset, args: argparse.Namespace, sel: dict[str, str]) -> tuple[str, list[str]]:
    names = list(dict.fromkeys(args.var))
    check_variables(ds, names)
    combined = combine_notes(ds)
    points = point_dims(ds)
    dim_order = [*points, *(str(d) for d in ds.dims if d not in points)]
    ds, notes = select(ds, sel)
    notes = combined + notes
    if args.argmin is not None:
        check_variables(ds, [args.argmin], "--argmin")
        if args.over in sel:
            raise DatasetError(f"--over {args.over}: already fixed by --sel; choose another")
        check_dim(ds, args.over, "--over")
        result = argmin(ds, args.argmin, args.over, report=[n for n in names if n != args.argmin])
        excluded = result.attrs["excluded_total"]
        if excluded:
            points = "1 point not ok was" if excluded == 1 else f"{excluded} points not ok were"
            notes.append(f"note: {points} left out")
        shown = list(result.data_vars)
        return render(columns_of(result, shown, dim_order), args.format), notes
    if not names:
        names = default_variables(ds)
    _check_extra_dims(ds, names)
    return render(columns_of(ds, names, dim_order), args.format), notes


def run(args: argparse.Namespace) -> int:
    text, notes = query(args)
    for note in notes:
        print(note, file=sys.stderr)
    sys.stdout.write(text)
    return 0


HELP = "select from a results file; --argmin finds the best value over a dimension"
DESCRIPTION = """\
Select from one or more results files (several are combined along their coordinates). --argmin
VAR --over DIM gives, for every combination of the other coordinates, the DIM value minimising
VAR among the points whose status is ok.
"""


def add_parser(subparsers: Any) -> None:
    parser = add_command(subparsers, "query", run, HELP, DESCRIPTION)
    add_results_options(parser)
    parser.add_argument(
        "--var",
        action="append",
        default=[],
        metavar="NAME",
        help="variable to show (default: all scalar outputs); repeatable",
    )
    parser.add_argument("--argmin", metavar="VAR", help="variable to minimise")
    parser.add_argument("--over", metavar="DIM", help="dimension to minimise over")
    parser.add_argument("--format", choices=FORMATS, default="table", help="output format")
