"""The dataset's layout (its variables and dimensions, from the output registry) and the packing
of a batch's results into arrays, which runs on the workers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from groovewear.sweeps.registry import (
    STATUS_CODES,
    STATUS_ERROR,
    OutputSpec,
    output_specs,
)


@dataclass(frozen=True)
class Layout:
    """What each point contributes: the outputs and the fixed lengths of their dims (a dim
    absent from ``dim_sizes`` takes the largest length any result gives it)."""

    #: the outputs, as the result class declares them (model.outputs.output_specs)
    specs: tuple[OutputSpec, ...]
    dim_sizes: dict[str, int]


def make_layout(result_type: type, profiles: bool, max_layers: int, bands: bool = False) -> Layout:
    """The layout of a result class's outputs (``model.outputs.output_specs``, ``DIM_COORDS``).

    Parameters
    ----------
    result_type
        A dataclass with fields declared by ``model.outputs.output_field``.
    profiles
        Include the ``psi_deg`` profile outputs.
    max_layers
        Largest lattice layer count of the sweep's points [-]; per-layer outputs are padded with
        NaN to it.
    bands
        Include the uncertainty bands (``<output>_band`` over ``quantile``: some point has
        ``[model] uncertainty_samples`` > 0).
    """
    from groovewear.model.outputs import DIM_COORDS

    specs = tuple(output_specs(profiles, result_type, bands=bands))
    sizes: dict[str, int] = {}
    for spec in specs:
        for dim in spec.dims:
            coord = DIM_COORDS.get(dim)
            if dim == "layer":
                sizes[dim] = max_layers
            elif coord is not None:
                sizes[dim] = len(coord)
    return Layout(specs, sizes)


def dim_coord(dim: str, size: int) -> np.ndarray:
    """Coordinate values of an output dimension (``DIM_COORDS``; None means 1..n)."""
    from groovewear.model.outputs import DIM_COORDS

    coord = DIM_COORDS.get(dim)
    if coord is None:
        return np.arange(1, size + 1, dtype=np.int64)
    return np.asarray(coord)


# --------------------------------------------------------------------------------------------
# packing (runs on the workers)


def _as_float(value: Any, shape: tuple[int, ...]) -> np.ndarray:
    if value is None:
        return np.full(shape, np.nan)
    arr = np.asarray(value, dtype=float)
    if arr.shape == shape:
        return arr
    if arr.ndim != len(shape):
        raise ValueError(f"expected {len(shape)} dims, got shape {arr.shape}")
    out = np.full(tuple(max(a, b) for a, b in zip(arr.shape, shape, strict=True)), np.nan)
    out[tuple(slice(0, n) for n in arr.shape)] = arr
    return out


class _PerPoint(Exception):
    """Some output of the batch does not convert at once: pack point by point."""


def pack_results(results: Sequence[Any], errors: Sequence[str | None], layout: Layout) -> dict:
    """Arrays of a batch: ``status`` (int8), ``message`` (list of str) and one array per output
    with the batch as first axis. ``errors[i]`` is the message of a point whose evaluation
    raised (its ``results[i]`` is ignored).

    Each scalar output of all the points is converted in one array call; if any output of any
    point does not convert so (a bad value), the batch is packed point by point, where such a
    point gets status error naming the output (the same arrays either way)."""
    try:
        return _pack_at_once(results, errors, layout)
    except _PerPoint:
        return _pack_per_point(results, errors, layout)


def _status_of(result: Any) -> tuple[int, str]:
    """(status code, message) of a result that did not raise."""
    code = STATUS_CODES.get(getattr(result, "status", None))
    text = str(getattr(result, "message", "") or "")
    if code is None:
        code, text = STATUS_ERROR, f"unknown status {getattr(result, 'status', None)!r}"
    return code, text


def _pack_at_once(results: Sequence[Any], errors: Sequence[str | None], layout: Layout) -> dict:
    """:func:`pack_results` with each scalar output converted for all the points at once;
    raises :class:`_PerPoint` where a value does not convert as :func:`_as_float` takes it."""
    n = len(errors)
    status = np.zeros(n, dtype=np.int8)
    message: list[str] = []
    ok: list[int] = []
    for i in range(n):
        if errors[i] is not None:
            status[i], text = STATUS_ERROR, errors[i]
        else:
            status[i], text = _status_of(results[i])
            if status[i] != STATUS_ERROR:
                ok.append(i)
        message.append(text.replace("\n", " ").strip())
    arrays: dict[str, Any] = {"status": status, "message": message}
    taken = [results[i] for i in ok]
    for spec in layout.specs:
        name = spec.name
        if not spec.dims:
            values = [getattr(r, name, None) for r in taken]
            try:
                column = np.array([np.nan if v is None else v for v in values], dtype=float)
            except (TypeError, ValueError):
                raise _PerPoint from None
            if column.shape != (len(ok),):
                raise _PerPoint
            out = np.full(n, np.nan)
            out[ok] = column
        else:
            sizes = tuple(layout.dim_sizes.get(d, 0) for d in spec.dims)
            try:
                values = [_as_float(getattr(r, name, None), sizes) for r in taken]
            except (TypeError, ValueError):
                raise _PerPoint from None
            shape = tuple(max([sizes[k]] + [v.shape[k] for v in values]) for k in range(len(sizes)))
            out = np.full((n, *shape), np.nan)
            for i, v in zip(ok, values, strict=True):
                out[(i, *(slice(0, m) for m in v.shape))] = v
        if spec.dtype == "bool":
            out = np.where(np.isnan(out), 0, out).astype(np.int8)
        arrays[name] = out
    return arrays


def _pack_per_point(results: Sequence[Any], errors: Sequence[str | None], layout: Layout) -> dict:
    """:func:`pack_results` point by point: a point whose output does not convert gets status
    error with the output's name."""
    n = len(errors)
    status = np.zeros(n, dtype=np.int8)
    message: list[str] = []
    rows: list[dict[str, np.ndarray]] = []
    for i in range(n):
        row: dict[str, np.ndarray] = {}
        if errors[i] is not None:
            status[i], text = STATUS_ERROR, errors[i]
        else:
            result = results[i]
            code, text = _status_of(result)
            status[i] = code
            if code != STATUS_ERROR:
                try:
                    for spec in layout.specs:
                        shape = tuple(layout.dim_sizes.get(d, 0) for d in spec.dims)
                        row[spec.name] = _as_float(getattr(result, spec.name, None), shape)
                except (TypeError, ValueError) as exc:
                    row, status[i] = {}, STATUS_ERROR
                    text = f"bad output {spec.name}: {exc}"
        message.append(text.replace("\n", " ").strip())
        rows.append(row)
    arrays: dict[str, Any] = {"status": status, "message": message}
    for spec in layout.specs:
        shapes = [r[spec.name].shape for r in rows if spec.name in r]
        shape = tuple(
            max([layout.dim_sizes.get(d, 0)] + [s[k] for s in shapes])
            for k, d in enumerate(spec.dims)
        )
        out = np.full((n, *shape), np.nan)
        for i, r in enumerate(rows):
            if spec.name in r:
                v = r[spec.name]
                out[(i, *(slice(0, m) for m in v.shape))] = v
        if spec.dtype == "bool":
            out = np.where(np.isnan(out), 0, out).astype(np.int8)
        arrays[spec.name] = out
    return arrays
