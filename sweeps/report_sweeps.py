"""The report's sections of a sweep file and of a sensitivity-indices file
(sweeps/report.py): a sweep's heat map (a slider over the other dimensions), line facets with
the uncertainty bands, the argmin table, or a sampled design's output over each input; the
indices as bars with their intervals, and their table."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import DatasetError
from groovewear.sweeps.plot import axis_label
from groovewear.sweeps.report_html import (
    Section,
    esc,
    figure_html,
    fmt,
    note_html,
    short_label,
    table_html,
)

__all__ = ["DEFAULT_VAR", "MAX_STEPS", "sensitivity_sections", "sweep_sections"]

#: the output drawn for a sweep unless ``var`` says otherwise
DEFAULT_VAR = "wear_mass_mg"
#: at most this many slider steps (combinations of the dimensions not on a heat map's axes)
MAX_STEPS = 60


# --------------------------------------------------------------------------------------------
# sweeps


def _sweep_var(ds: xr.Dataset, var: str | None, source: str) -> str:
    from groovewear.sweeps.combine import point_dims

    dims = set(point_dims(ds))
    scalars = [
        n
        for n, v in ds.data_vars.items()
        if n not in ("status", "message") and set(v.dims) <= dims and v.dtype.kind in "fiu"
    ]
    if var is None:
        if DEFAULT_VAR in scalars:
            return DEFAULT_VAR
        if not scalars:
            raise DatasetError(f"{source}: no numeric output of one value per point to report")
        return scalars[0]
    if var not in scalars:
        raise DatasetError(f"--var {var}: not an output of {source}; valid: {', '.join(scalars)}")
    return var


def _combos(ds: xr.Dataset, dims: Sequence[str]) -> list[dict[str, Any]]:
    values = [ds[d].values.tolist() for d in dims]
    return [dict(zip(dims, c, strict=True)) for c in itertools.product(*values)]


def _combo_text(ds: xr.Dataset, combo: dict[str, Any]) -> str:
    parts = []
    for d, v in combo.items():
        units = ds[d].attrs.get("units", "")
        units = f" {units}" if units and units != "1" else ""
        parts.append(f"{d} = {fmt(v)}{units}")
    return ", ".join(parts) or "all points"


def _heatmap(ds: xr.Dataset, var: str, masked: xr.DataArray, dims: Sequence[str]) -> str:
    import plotly.graph_objects as go

    x, y = dims[-1], dims[-2]
    others = [d for d in dims if d not in (x, y)]
    combos = _combos(ds, others)[:MAX_STEPS]
    fig = go.Figure()  # each step its own colour range: the best of each slice shows
    for i, combo in enumerate(combos):
        z = masked.sel(combo).transpose(y, x)
        fig.add_trace(
            go.Heatmap(
                x=ds[x].values,
                y=ds[y].values,
                z=z.values,
                colorbar={"title": {"text": short_label(ds[var], var)}},
                visible=i == 0,
                name=_combo_text(ds, combo),
                hovertemplate=f"{x}=%{{x}}<br>{y}=%{{y}}<br>{var}=%{{z:.4g}}<extra></extra>",
            )
        )
    layout: dict[str, Any] = {
        "title": {"text": f"{axis_label(ds[var], var)} over {x} and {y}"},
        "xaxis": {"title": {"text": axis_label(ds[x], x)}},
        "yaxis": {"title": {"text": axis_label(ds[y], y)}},
        "height": 480,
    }
    if len(combos) > 1:
        steps = [
            {
                "method": "update",
                "label": _combo_text(ds, combo),
                "args": [{"visible": [j == i for j in range(len(combos))]}],
            }
            for i, combo in enumerate(combos)
        ]
        layout["sliders"] = [
            {"active": 0, "steps": steps, "currentvalue": {"prefix": ""}, "pad": {"t": 60}}
        ]
        layout["height"] = 560
    fig.update_layout(**layout)
    return figure_html(fig, f"heatmap-{var}")


def _bands(ds: xr.Dataset, var: str) -> xr.DataArray | None:
    band = ds.get(f"{var}_band")
    if band is None or "quantile" not in band.dims or band.sizes["quantile"] < 2:
        return None
    return band


def _facets(ds: xr.Dataset, var: str, masked: xr.DataArray, dims: Sequence[str]) -> str:
    """The output over the first dimension, one line per value of the second, one facet per
    value of the third; the dimensions beyond at their first value (said in the title)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    x = dims[0]
    hue = dims[1] if len(dims) > 1 else None
    facet = dims[2] if len(dims) > 2 else None
    fixed = {d: ds[d].values[0] for d in dims[3:]}
    band = _bands(ds, var)
    facet_values = ds[facet].values.tolist() if facet else [None]
    fig = make_subplots(
        rows=1,
        cols=len(facet_values),
        shared_yaxes=True,
        subplot_titles=[_combo_text(ds, {facet: v}) if facet else "" for v in facet_values],
    )
    colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]
    for col, fv in enumerate(facet_values, start=1):
        for k, hv in enumerate(ds[hue].values.tolist() if hue else [None]):
            sel = {**fixed, **({facet: fv} if facet else {}), **({hue: hv} if hue else {})}
            line = masked.sel(sel)
            colour = colours[k % len(colours)]
            name = _combo_text(ds, {hue: hv}) if hue else var
            if band is not None:
                b = band.sel(sel).where(ds["status"].sel(sel) == 0)
                lo, hi = b.isel(quantile=0).values, b.isel(quantile=-1).values
                xs = ds[x].values
                fig.add_trace(
                    go.Scatter(
                        x=np.concatenate([xs, xs[::-1]]),
                        y=np.concatenate([hi, lo[::-1]]),
                        fill="toself",
                        fillcolor=colour,
                        opacity=0.2,
                        line={"width": 0},
                        name=f"{name}: {fmt(float(band['quantile'][0]))}-"
                        f"{fmt(float(band['quantile'][-1]))} band",
                        legendgroup=name,
                        showlegend=col == 1,
                        hoverinfo="skip",
                    ),
                    row=1,
                    col=col,
                )
            fig.add_trace(
                go.Scatter(
                    x=ds[x].values,
                    y=line.values,
                    mode="lines+markers",
                    line={"color": colour},
                    name=name,
                    legendgroup=name,
                    showlegend=col == 1,
                ),
                row=1,
                col=col,
            )
        fig.update_xaxes(title_text=axis_label(ds[x], x), row=1, col=col)
    fig.update_yaxes(title_text=axis_label(ds[var], var), row=1, col=1)
    title = f"{var} over {x}"
    if fixed:
        title += f" ({_combo_text(ds, fixed)})"
    fig.update_layout(title={"text": title}, height=440)
    return figure_html(fig, f"facets-{var}")


def _argmin_table(ds: xr.Dataset, var: str, dims: Sequence[str]) -> tuple[str, str]:
    from groovewear.sweeps.query import argmin

    over = next((d for d in ("span_deg", "width_mm", "edge_radius_mm") if d in dims), dims[-1])
    best = argmin(ds, var, over=over)
    others = [d for d in best[f"{var}_min"].dims]
    rows = []
    for combo in _combos(best, others):
        row = best.sel(combo) if combo else best
        rows.append(
            [
                *combo.values(),
                row[f"{over}_at_min"].values.item(),
                row[f"{var}_min"].values.item(),
                int(row["excluded"].values),
            ]
        )
    header = [
        *[short_label(ds[d], d) for d in others],
        f"{short_label(ds[over], over)} at min",
        f"{short_label(ds[var], var)} min",
        "points not ok",
    ]
    return over, table_html(header, rows, "argmin")


def _sampled(ds: xr.Dataset, var: str, masked: xr.DataArray, dim: str) -> str:
    """A sampled design: the output over each sampled input (one panel per input)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    inputs = [
        c
        for c in ds.coords
        if ds[c].dims == (dim,) and ds[c].dtype.kind in "fiu" and c not in ("source_index",)
    ]
    if not inputs:
        return ""
    fig = make_subplots(rows=1, cols=len(inputs), shared_yaxes=True)
    for col, name in enumerate(inputs, start=1):
        fig.add_trace(
            go.Scatter(
                x=ds[name].values,
                y=masked.values,
                mode="markers",
                marker={"size": 4, "opacity": 0.6},
                name=name,
                showlegend=False,
            ),
            row=1,
            col=col,
        )
        fig.update_xaxes(title_text=short_label(ds[name], name), row=1, col=col)
    fig.update_yaxes(title_text=axis_label(ds[var], var), row=1, col=1)
    fig.update_layout(title={"text": f"{var} over each sampled input"}, height=400)
    return figure_html(fig, f"sampled-{var}")


def sweep_sections(ds: xr.Dataset, source: str, var: str | None = None) -> list[Section]:
    """The sections of a sweep file: heat map, line facets, argmin table (a grid), or the
    output over each input (a sampled design)."""
    from groovewear.sweeps.combine import point_dims
    from groovewear.sweeps.query import status_mask

    name = _sweep_var(ds, var, source)
    dims = list(point_dims(ds))
    masked = ds[name].where(status_mask(ds)).load()
    body: list[str] = []
    if len(dims) == 1 and dims[0] in ("sample", "point"):
        body.append(_sampled(ds, name, masked, dims[0]))
    else:
        body.append(f"<h3>heat map of {esc(name)}</h3>")
        if len(dims) >= 2:
            body.append(_heatmap(ds, name, masked, dims))
            if len(dims) > 2:
                body.append(note_html("the slider under the heat map chooses the other dimensions"))
        else:
            body.append(note_html("one dimension: no heat map"))
        body.append(f"<h3>line facets of {esc(name)}</h3>")
        body.append(_facets(ds, name, masked, dims))
        if _bands(ds, name) is not None:
            body.append(note_html(f"shaded: the uncertainty band {name}_band (docs/model.md 13)"))
        over, table = _argmin_table(ds, name, dims)
        body.append(f"<h3>argmin of {esc(name)} over {esc(over)}</h3>")
        body.append(table)
    not_ok = int((~status_mask(ds)).sum())
    if not_ok:
        body.append(
            note_html(f"{not_ok} points whose status is not ok are left out of the figures")
        )
    return [Section(f"sweep {Path(source).name}: {name}", body)]


# --------------------------------------------------------------------------------------------
# sensitivity indices


def sensitivity_sections(ds: xr.Dataset, source: str) -> list[Section]:
    """Bars of S1 and ST (or mu* and sigma) per output with their intervals, and the table."""
    import plotly.graph_objects as go

    from groovewear.sweeps.stores import with_labels

    ds = with_labels(ds)
    outputs = [str(v) for v in ds["output"].values]
    inputs = [str(v) for v in ds["input"].values]
    sobol = "S1" in ds
    pairs = (
        [("S1", "S1_conf", "first order S1"), ("ST", "ST_conf", "total ST")]
        if sobol
        else [("mu_star", "mu_star_conf", "mu*"), ("sigma", None, "sigma")]
    )
    body = []
    for i, output in enumerate(outputs):
        fig = go.Figure()
        for key, conf, label in pairs:
            row = ds[key].isel(output=i)
            err = ds[conf].isel(output=i).values if conf else None
            fig.add_trace(
                go.Bar(
                    x=inputs,
                    y=row.values,
                    name=label,
                    error_y={"type": "data", "array": err, "visible": True}
                    if err is not None
                    else None,
                )
            )
        fig.update_layout(
            barmode="group",
            title={"text": f"{output}: {'Sobol' if sobol else 'Morris'} indices"},
            yaxis={"title": {"text": "Sobol' index" if sobol else "elementary effect"}},
            height=380,
        )
        body.append(figure_html(fig, f"indices-{output}"))
    keys = [
        k
        for k in ("S1", "S1_conf", "ST", "ST_conf", "mu_star", "mu_star_conf", "mu", "sigma")
        if k in ds
    ]
    rows = [
        [o, n, *[float(ds[k].values[i, j]) for k in keys]]
        for i, o in enumerate(outputs)
        for j, n in enumerate(inputs)
    ]
    body.append(table_html(["output", "input", *keys], rows, "indices"))
    if "confidence_level" in ds.attrs:
        body.append(
            note_html(
                f"intervals: half-widths at confidence {ds.attrs['confidence_level']}, "
                f"{ds.attrs.get('bootstrap_resamples', '?')} bootstrap resamples"
            )
        )
    return [Section(f"sensitivity {Path(source).name}", body)]
