"""One self-contained HTML report of groovewear results, for a design review (``groovewear
report``; :func:`groovewear.report` in the Python API).

The inputs, mixed as given: sweep files or Zarr stores, trials files or study storages (an
Optuna journal or a database URL), sensitivity-indices files. The report holds, as they apply:

- per input, the run: its config (a collapsible TOML block), the config's sha256, the
  versions, when it was made, the points by status;
- a sweep: heat maps of an output over two dimensions with the others chosen by a slider,
  line facets, the argmin table, the uncertainty bands where the file has them; a sampled
  design: the output over each input;
- a study: parallel coordinates of the trials with the infeasible ones marked, the
  optimisation history, slice and contour plots and parameter importances (Optuna's own
  plotly figures; the importances by PED-ANOVA, which needs no scikit-learn), the best
  feasible designs as a table;
- sensitivity indices: S1 and ST (or mu* and sigma) as bars with their intervals;
- the model's validation table: paper A's tests, the damage law, the errors
  (docs/model.md 13).

plotly draws the figures and its JavaScript is inlined once in the page, so the file opens
offline: it references no external URL (the only URLs in the file are strings inside the
verbatim plotly.js bundle, which it fetches only for map traces, never drawn here).
plotly is the ``report`` extra (``pip install "groovewear[report]"``).
"""

from __future__ import annotations

import datetime as _dt
import html
import itertools
import math
import os
import platform
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import ConfigError, DatasetError
from groovewear.sweeps.registry import STATUS_FLAG_MEANINGS, STATUS_FLAG_VALUES

__all__ = ["DEFAULT_VAR", "Section", "build_report", "classify", "report"]

#: the output drawn for a sweep unless ``var`` says otherwise
DEFAULT_VAR = "wear_mass_mg"
#: at most this many slider steps (combinations of the dimensions not on a heat map's axes)
MAX_STEPS = 60
#: rows of the best feasible designs' table
BEST_ROWS = 10
#: the versions the report names, beside the file's own groovewear version
VERSIONS = ("groovewear", "numpy", "xarray", "optuna", "SALib", "plotly")
#: plotly's options for every figure: no link to plotly's cloud, no logo
PLOTLY_CONFIG = {"displaylogo": False, "plotlyServerURL": ""}


@dataclass
class Section:
    """One part of the report: a heading and its HTML body (figures already rendered)."""

    title: str
    body: list[str] = field(default_factory=list)
    anchor: str = ""


# --------------------------------------------------------------------------------------------
# inputs


def classify(path: str | os.PathLike[str]) -> str:
    """What an input is: ``"storage"`` (an Optuna journal or a database URL), ``"sweep"``,
    ``"trials"`` or ``"sensitivity"`` (a netCDF file or a Zarr store).

    Raises
    ------
    DatasetError
        The file is missing or none of these (one line naming it).
    """
    from groovewear.optimise._url import is_url
    from groovewear.sweeps.stores import is_zarr_store, open_raw

    text = os.fspath(path)
    if is_url(text):
        database = text.removeprefix("sqlite:///").split("?", 1)[0]
        if (
            text.startswith("sqlite:///")
            and database != ":memory:"
            and not Path(database).is_file()
        ):
            # opening it would make an empty database (and its folder): a report reads only
            raise DatasetError(f"{text.split('?', 1)[0]}: no such study database")
        return "storage"
    p = Path(text)
    if p.suffix == ".journal":
        if not p.is_file():
            raise DatasetError(f"{p}: no such study journal")
        return "storage"
    if p.is_dir() and not is_zarr_store(p):
        raise DatasetError(f"{p}: is a folder, expected a results file or a Zarr store")
    if not p.exists():
        raise DatasetError(f"{p}: no such file")
    try:
        ds = open_raw(p)
    except Exception as exc:  # netCDF4 / zarr raise their own types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DatasetError(
            f"{p}: not a readable netCDF file or Zarr store, nor a study journal ({first})"
        ) from None
    with ds:
        if {"output", "input"} <= set(ds.dims) and ("S1" in ds or "mu_star" in ds):
            return "sensitivity"
        if "status" not in ds.variables or (
            ds.attrs.get("source") != "groovewear" and "groovewear_version" not in ds.attrs
        ):
            raise DatasetError(
                f"{p}: not a groovewear sweep, trials or sensitivity-indices file (no "
                "status variable or groovewear attributes)"
            )
        return "trials" if "trial" in ds.dims else "sweep"


# --------------------------------------------------------------------------------------------
# html pieces


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _fmt(value: Any) -> str:
    """A table cell: numbers with 6 significant digits, integers as they are."""
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    head = f"<thead><tr>{head}</tr></thead>" if header else ""
    body = "".join(
        "<tr>" + "".join(f"<td>{_esc(_fmt(v))}</td>" for v in row) + "</tr>" for row in rows
    )
    attr = f' class="{cls}"' if cls else ""
    return f"<table{attr}>{head}<tbody>{body}</tbody></table>"


def _figure(fig: Any, name: str, **extra: Any) -> str:
    """A plotly figure as a <div> and its script; the library is in the page's head."""
    import plotly.io as pio

    fig.update_layout(template="plotly_white", margin={"t": 60, "l": 60, "r": 30, "b": 50})
    fig.update_layout(**extra)
    div = pio.to_html(
        fig, full_html=False, include_plotlyjs=False, config=PLOTLY_CONFIG, div_id=name
    )
    return f'<div class="figure" data-figure="{_esc(name)}">{div}</div>'


def _label(da: xr.DataArray | xr.Variable, name: str) -> str:
    long_name = da.attrs.get("long_name") or name
    units = da.attrs.get("units", "")
    return f"{long_name} [{units}]" if units and units != "1" else str(long_name)


def _short(da: xr.DataArray | xr.Variable, name: str) -> str:
    units = da.attrs.get("units", "")
    return f"{name} [{units}]" if units and units != "1" else name


def _note(text: str) -> str:
    return f'<p class="note">{_esc(text)}</p>'


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in VERSIONS:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _run_section(source: str, kind: str, ds: xr.Dataset | None, extra: dict[str, Any]) -> str:
    """The run: title, config (collapsible), its sha256, versions, created, history, status."""
    attrs = dict(ds.attrs) if ds is not None else {}
    rows: list[tuple[str, Any]] = [("input", source), ("kind", kind)]
    for key in ("title", "groovewear_version", "created", "config_sha256"):
        if key in attrs:
            rows.append((key, attrs[key]))
    rows += list(extra.items())
    parts = [_table([], rows, "run")]
    if "history" in attrs:
        parts.append(f"<details><summary>history</summary><pre>{_esc(attrs['history'])}</pre>")
        parts[-1] += "</details>"
    config = attrs.get("config")
    if config:
        # config_sha256 (above) hashes the config without [output] and [execution]: two runs
        # that compute the same results hash the same (sweeps.config.Config.sha256)
        parts.append(
            '<details class="config"><summary>config (TOML; config_sha256 above hashes it '
            "without [output] and [execution])</summary>"
            f'<pre class="toml">{_esc(config)}</pre></details>'
        )
    if ds is not None and "status" in ds.variables:
        values = np.asarray(ds["status"].values).ravel()
        names = STATUS_FLAG_MEANINGS.split()
        counts = [
            (n, int(np.sum(values == v))) for n, v in zip(names, STATUS_FLAG_VALUES, strict=True)
        ]
        parts.append(
            "<p>points by status: "
            + ", ".join(f'<span class="status" data-status="{n}">{c} {n}</span>' for n, c in counts)
            + f" (of {values.size})</p>"
        )
    return "\n".join(parts)


# --------------------------------------------------------------------------------------------
# sweeps


def _sweep_var(ds: xr.Dataset, var: str | None, source: str) -> str:
    from groovewear.sweeps.query import point_dims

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
        parts.append(f"{d} = {_fmt(v)}{units}")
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
                colorbar={"title": {"text": _short(ds[var], var)}},
                visible=i == 0,
                name=_combo_text(ds, combo),
                hovertemplate=f"{x}=%{{x}}<br>{y}=%{{y}}<br>{var}=%{{z:.4g}}<extra></extra>",
            )
        )
    layout: dict[str, Any] = {
        "title": {"text": f"{_label(ds[var], var)} over {x} and {y}"},
        "xaxis": {"title": {"text": _label(ds[x], x)}},
        "yaxis": {"title": {"text": _label(ds[y], y)}},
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
    return _figure(fig, f"heatmap-{var}")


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
                        name=f"{name}: {_fmt(float(band['quantile'][0]))}-"
                        f"{_fmt(float(band['quantile'][-1]))} band",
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
        fig.update_xaxes(title_text=_label(ds[x], x), row=1, col=col)
    fig.update_yaxes(title_text=_label(ds[var], var), row=1, col=1)
    title = f"{var} over {x}"
    if fixed:
        title += f" ({_combo_text(ds, fixed)})"
    fig.update_layout(title={"text": title}, height=440)
    return _figure(fig, f"facets-{var}")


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
        *[_short(ds[d], d) for d in others],
        f"{_short(ds[over], over)} at min",
        f"{_short(ds[var], var)} min",
        "points not ok",
    ]
    return over, _table(header, rows, "argmin")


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
        fig.update_xaxes(title_text=_short(ds[name], name), row=1, col=col)
    fig.update_yaxes(title_text=_label(ds[var], var), row=1, col=1)
    fig.update_layout(title={"text": f"{var} over each sampled input"}, height=400)
    return _figure(fig, f"sampled-{var}")


def sweep_sections(ds: xr.Dataset, source: str, var: str | None = None) -> list[Section]:
    """The sections of a sweep file: heat map, line facets, argmin table (a grid), or the
    output over each input (a sampled design)."""
    from groovewear.sweeps.query import point_dims, status_mask

    name = _sweep_var(ds, var, source)
    dims = list(point_dims(ds))
    masked = ds[name].where(status_mask(ds)).load()
    body: list[str] = []
    if len(dims) == 1 and dims[0] in ("sample", "point"):
        body.append(_sampled(ds, name, masked, dims[0]))
    else:
        body.append(f"<h3>heat map of {_esc(name)}</h3>")
        if len(dims) >= 2:
            body.append(_heatmap(ds, name, masked, dims))
            if len(dims) > 2:
                body.append(_note("the slider under the heat map chooses the other dimensions"))
        else:
            body.append(_note("one dimension: no heat map"))
        body.append(f"<h3>line facets of {_esc(name)}</h3>")
        body.append(_facets(ds, name, masked, dims))
        if _bands(ds, name) is not None:
            body.append(_note(f"shaded: the uncertainty band {name}_band (docs/model.md 13)"))
        over, table = _argmin_table(ds, name, dims)
        body.append(f"<h3>argmin of {_esc(name)} over {_esc(over)}</h3>")
        body.append(table)
    not_ok = int((~status_mask(ds)).sum())
    if not_ok:
        body.append(_note(f"{not_ok} points whose status is not ok are left out of the figures"))
    return [Section(f"sweep {Path(source).name}: {name}", body)]


# --------------------------------------------------------------------------------------------
# studies


@dataclass
class StudyData:
    """A study for the report: Optuna's study (the storage's, or rebuilt in memory from a
    trials file), its objectives and directions, and, from a trials file, the dataset."""

    study: Any
    objectives: list[str]
    directions: list[str]
    ds: xr.Dataset | None = None


def _space(ds: xr.Dataset, source: str) -> dict[str, Any]:
    """Optuna distributions of the design variables: the config's [optimise] space, else the
    ranges the trials cover."""
    from optuna.distributions import CategoricalDistribution, FloatDistribution

    try:
        from groovewear.optimise._space import parse_optimise

        cfg = parse_optimise(tomllib.loads(ds.attrs["config"]), source)
        return cfg.distributions()
    except Exception:  # a config this version cannot parse: the trials' own ranges
        out: dict[str, Any] = {}
        for v in ds.data_vars.values():
            path = v.attrs.get("config_path")
            if not path:
                continue
            values = v.values
            if values.dtype.kind in "fiu":
                finite = values[np.isfinite(values)]
                lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0, 1)
                out[path] = FloatDistribution(lo, hi if hi > lo else lo + 1.0)
            else:
                out[path] = CategoricalDistribution(sorted({str(x) for x in values}))
        return out


def study_from_trials(ds: xr.Dataset, source: str) -> StudyData:
    """An in-memory Optuna study holding the trials of a trials file (for Optuna's plots)."""
    import optuna
    from optuna.trial import TrialState, create_trial

    objectives = str(ds.attrs.get("objectives", "")).split()
    directions = str(ds.attrs.get("directions", "")).split() or ["minimize"] * len(objectives)
    distributions = _space(ds, source)
    design = {
        v.attrs["config_path"]: n for n, v in ds.data_vars.items() if "config_path" in v.attrs
    }
    constraints = [n for n in ds.data_vars if n.startswith("constraint_")]
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # no "A new study created" line
    try:
        study = optuna.create_study(directions=directions, study_name=ds.attrs.get("study_name"))
    finally:
        optuna.logging.set_verbosity(verbosity)
    states = {int(s.value): s for s in TrialState}
    for i in range(ds.sizes["trial"]):
        state = states[int(ds["state"].values[i])]
        params = {}
        for path, name in design.items():
            value = ds[name].values[i]
            value = value.item() if hasattr(value, "item") else value
            if isinstance(value, float) and math.isnan(value):
                continue
            params[path] = value
        values = [float(ds[o].values[i]) for o in objectives]
        complete = state == TrialState.COMPLETE and all(math.isfinite(v) for v in values)
        cons = {c[len("constraint_") :]: float(ds[c].values[i]) for c in constraints}
        cons = {k: v for k, v in cons.items() if math.isfinite(v)}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # create_trial is experimental in some versions
            trial = create_trial(
                state=TrialState.COMPLETE if complete else TrialState.FAIL,
                values=values if complete else None,
                params=params,
                distributions={k: distributions[k] for k in params if k in distributions},
                user_attrs={"trial_number": int(ds["trial"].values[i])},
                constraints=cons or None,
            )
        study.add_trial(trial)
    return StudyData(study, objectives, directions, ds)


def study_from_storage(storage: str) -> StudyData:
    """The study of a journal or database (the only study there, or DatasetError listing
    them)."""
    import optuna

    from groovewear.optimise._study import open_storage
    from groovewear.optimise._url import display_storage

    shown = display_storage(storage)
    try:
        backend = open_storage(storage, label="report")
        summaries = optuna.get_all_study_summaries(backend, include_best_trial=False)
    except ConfigError as exc:
        raise DatasetError(str(exc)) from None
    except Exception as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DatasetError(f"{shown}: not a readable study storage ({first})") from None
    if len(summaries) != 1:
        names = ", ".join(s.study_name for s in summaries) or "none"
        raise DatasetError(f"{shown}: expected one study, found {len(summaries)} ({names})")
    study = optuna.load_study(study_name=summaries[0].study_name, storage=backend)
    objectives = [str(o) for o in study.user_attrs.get("objectives", [])]
    n = len(study.directions)
    if len(objectives) != n:
        objectives = ["objective"] if n == 1 else [f"objective_{i}" for i in range(n)]
    directions = [d.name.lower() for d in study.directions]
    return StudyData(study, objectives, directions, None)


def _feasible(trial: Any) -> bool:
    from groovewear.optimise._results import feasible

    return feasible(trial)


def _raw(trial: Any, n: int) -> list[float]:
    """The trial's objectives as evaluated (the evaluation record of a storage's trial; the
    stored values of a rebuilt one)."""
    raw = trial.user_attrs.get("evaluation", {}).get("objectives")
    if raw is not None:
        return [float(v) for v in raw]
    return [float(v) for v in trial.values] if trial.values is not None else [math.nan] * n


def _number(trial: Any) -> int:
    return int(trial.user_attrs.get("trial_number", trial.number))


def _parcoords(data: StudyData) -> str:
    import plotly.graph_objects as go

    trials = [t for t in data.study.get_trials(deepcopy=False) if t.params]
    names = sorted({k for t in trials for k in t.params})
    n = len(data.objectives)
    dims = []
    for name in names:
        vals = [t.params.get(name, np.nan) for t in trials]
        if all(isinstance(v, int | float) for v in vals):
            dims.append({"label": name, "values": vals})
        else:
            cats = sorted({str(v) for v in vals})
            dims.append(
                {
                    "label": name,
                    "values": [cats.index(str(v)) for v in vals],
                    "tickvals": list(range(len(cats))),
                    "ticktext": cats,
                }
            )
    for i, obj in enumerate(data.objectives):
        dims.append({"label": obj, "values": [_raw(t, n)[i] for t in trials]})
    ok = [1 if _feasible(t) else 0 for t in trials]
    dims.append(
        {
            "label": "feasible",
            "values": ok,
            "tickvals": [0, 1],
            "ticktext": ["infeasible", "feasible"],
            "range": [-0.1, 1.1],
        }
    )
    fig = go.Figure(
        go.Parcoords(
            line={
                "color": ok,
                "colorscale": [[0, "#d62728"], [0.5, "#d62728"], [0.5, "#1f77b4"], [1, "#1f77b4"]],
                "cmin": 0,
                "cmax": 1,
            },
            dimensions=dims,
        )
    )
    fig.update_layout(
        title={
            "text": f"{len(trials)} trials: {sum(ok)} feasible (blue), "
            f"{len(trials) - sum(ok)} infeasible or failed (red)"
        },
        height=480,
    )
    return _figure(fig, "parcoords", margin={"t": 110, "l": 80, "r": 80})


def _optuna_figure(key: str, make: Any, notes: list[str], height: int = 460) -> str:
    """One of optuna.visualization's plotly figures, or a note saying why it is missing."""
    try:
        with warnings.catch_warnings():  # optuna marks some plots experimental
            warnings.simplefilter("ignore")
            fig = make()
    except Exception as exc:  # e.g. too few complete trials for importances or a contour
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        notes.append(f"{key}: not drawn ({first})")
        return ""
    fig.update_layout(height=height)
    return _figure(fig, key)


def _best_table(data: StudyData) -> str:
    n = len(data.objectives)
    signs = [1.0 if d == "minimize" else -1.0 for d in data.directions]
    trials = [t for t in data.study.get_trials(deepcopy=False) if _feasible(t)]
    trials.sort(key=lambda t: [s * v for s, v in zip(signs, _raw(t, n), strict=True)])
    names = sorted({k for t in trials for k in t.params})
    rows = [
        [_number(t), *[t.params.get(k, "") for k in names], *_raw(t, n)] for t in trials[:BEST_ROWS]
    ]
    if not rows:
        return _note("no feasible trial: no best design")
    units = {}
    if data.ds is not None:
        for v in data.ds.data_vars.values():
            if "config_path" in v.attrs:
                units[v.attrs["config_path"]] = v.attrs.get("units", "")
        for o in data.objectives:
            units[o] = data.ds[o].attrs.get("units", "") if o in data.ds else ""

    def head(k: str) -> str:
        u = units.get(k, "")
        return f"{k} [{u}]" if u and u != "1" else k

    return _table(["trial", *map(head, names), *map(head, data.objectives)], rows, "best")


def _reevaluated(ds: xr.Dataset) -> str:
    """The best design(s) re-evaluated at every condition (from the trials file)."""
    if "best_trial" not in ds.coords or ds.sizes.get("best", 0) == 0:
        return ""
    keys = [
        k
        for k in ("best_wear_mass_mg", "best_wear_mass_impact_mg", "best_margin_um")
        if k in ds.data_vars
    ]
    rows = []
    for b in range(ds.sizes["best"]):
        for c in range(ds.sizes["condition"]):
            rows.append(
                [
                    int(ds["best_trial"].values[b]),
                    float(ds["condition_speed_rpm"].values[c]),
                    float(ds["condition_radial_load_N"].values[c]),
                    float(ds["condition_weight"].values[c]),
                    *[float(ds[k].values[b, c]) for k in keys],
                ]
            )
    header = [
        "trial",
        "speed [rpm]",
        "radial load [N]",
        "weight",
        *[_short(ds[k], k) for k in keys],
    ]
    return _table(header, rows, "reevaluated")


def study_sections(data: StudyData, source: str) -> list[Section]:
    """The sections of a study: parallel coordinates, history, slice, contour, importances,
    the best feasible designs."""
    import optuna.visualization as ov
    from optuna.importance import PedAnovaImportanceEvaluator

    study = data.study
    n = len(data.objectives)
    body = [_parcoords(data)]
    notes: list[str] = []

    def target(i: int) -> Any:
        return lambda t: _raw(t, n)[i]

    for i, obj in enumerate(data.objectives):
        tgt = target(i) if n > 1 or data.ds is None else None
        body.append(f"<h3>optimisation history of {_esc(obj)}</h3>")
        body.append(
            _optuna_figure(
                f"history-{obj}",
                lambda tgt=tgt, obj=obj: ov.plot_optimization_history(
                    study, target=tgt, target_name=obj
                ),
                notes,
            )
        )
        body.append(f"<h3>slice plots of {_esc(obj)}</h3>")
        body.append(
            _optuna_figure(
                f"slice-{obj}",
                lambda tgt=tgt, obj=obj: ov.plot_slice(study, target=tgt, target_name=obj),
                notes,
            )
        )
        params = sorted({k for t in study.get_trials(deepcopy=False) for k in t.params})
        if len(params) >= 2:
            body.append(f"<h3>contour plots of {_esc(obj)}</h3>")
            body.append(
                _optuna_figure(
                    f"contour-{obj}",
                    lambda tgt=tgt, obj=obj: ov.plot_contour(study, target=tgt, target_name=obj),
                    notes,
                    height=460 if len(params) == 2 else 280 * len(params),  # a matrix of panels
                )
            )
        body.append(f"<h3>parameter importances for {_esc(obj)} (PED-ANOVA)</h3>")
        body.append(
            _optuna_figure(
                f"importances-{obj}",
                lambda i=i, obj=obj: ov.plot_param_importances(
                    study,
                    evaluator=PedAnovaImportanceEvaluator(),
                    target=target(i),
                    target_name=obj,
                ),
                notes,
            )
        )
    body.append("<h3>best feasible designs</h3>")
    body.append(_best_table(data))
    if data.ds is not None:
        table = _reevaluated(data.ds)
        if table:
            body.append("<h3>best design re-evaluated at every operating point</h3>")
            body.append(table)
    body += [_note(n) for n in notes]
    return [Section(f"study {Path(source).name}", body)]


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
        body.append(_figure(fig, f"indices-{output}"))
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
    body.append(_table(["output", "input", *keys], rows, "indices"))
    if "confidence_level" in ds.attrs:
        body.append(
            _note(
                f"intervals: half-widths at confidence {ds.attrs['confidence_level']}, "
                f"{ds.attrs.get('bootstrap_resamples', '?')} bootstrap resamples"
            )
        )
    return [Section(f"sensitivity {Path(source).name}", body)]


# --------------------------------------------------------------------------------------------
# validation


def validation_section(law: str | None) -> Section:
    """Paper A's tests against the model with ``law`` (default: rate-impact), docs/model.md 13."""
    from groovewear.sweeps.testdata import default_data, read_tests, test_design
    from groovewear.sweeps.validation import test_rows

    base = test_design(None, [], law)
    rows, summary = test_rows(base, read_tests(default_data()))
    header = [
        "test",
        "load [N]",
        "speed [rpm]",
        "measured [mg]",
        "model [mg]",
        "error [%]",
        "leave-one-out [mg]",
        "leave-one-out error [%]",
    ]
    table = _table(
        header,
        [
            [
                r["test"],
                r["load_N"],
                r["speed_rpm"],
                r["measured_mg"],
                r["model_mg"],
                100 * r["error"],
                r["loo_mg"],
                100 * r["loo_error"],
            ]
            for r in rows
        ],
        "validation",
    )
    body = [
        f"<p>damage law: <b>{_esc(base.numerics.damage_law)}</b> (docs/model.md 11); paper A's "
        "six tests (2000-3000 N, 3000-6000 rpm, 3 h, 45 steel rings); leave-one-out: each test "
        "predicted by the law fitted to the other five.</p>",
        table,
        f"<p>{_esc(summary)}</p>",
    ]
    return Section("model validation (paper A's tests)", body)


# --------------------------------------------------------------------------------------------
# the page

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:1.5em auto;max-width:1200px;
color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
h3{font-size:1.05em;margin-top:1.4em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
td,th{border:1px solid #ddd;padding:.25em .6em;text-align:right}
th{background:#f3f3f3}table.run td{text-align:left}
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:.85em}
.note{color:#555;font-size:.9em}nav a{margin-right:1em}
"""


def build_report(
    paths: Sequence[str | os.PathLike[str]],
    *,
    var: str | None = None,
    validation: bool = True,
    title: str | None = None,
) -> str:
    """The report's HTML, from the inputs in the order given.

    Parameters
    ----------
    paths : sweep files or Zarr stores, trials files, study storages (a ``.journal`` file or
        a database URL) and sensitivity-indices files, mixed
    var : the output of the sweeps' heat maps and lines (default ``wear_mass_mg``)
    validation : add the model's validation table (paper A's tests; 2-3 s of model time)
    title : the page's heading (default: "groovewear report")

    Raises
    ------
    DatasetError
        An input is missing or not one of these (one line naming it); ``var`` unknown.
    ConfigError
        No input given; plotly not installed.
    """
    from groovewear.sweeps.query import open_results, reading

    if not paths:
        raise ConfigError("report: name at least one results file, study storage or indices file")
    try:
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise ConfigError(
            'report: needs plotly, the report extra: pip install "groovewear[report]"'
        ) from None
    kinds = [(os.fspath(p), classify(p)) for p in paths]  # every input checked before any work
    sections: list[Section] = []
    laws: list[str] = []
    for source, kind in kinds:
        name = Path(source).name if kind != "storage" else source
        if kind == "storage":
            from groovewear.optimise._url import display_storage

            data = study_from_storage(source)
            shown = display_storage(source)
            extra = {
                "study": data.study.study_name,
                "trials": len(data.study.get_trials(deepcopy=False)),
            }
            sections.append(Section(f"run: {shown}", [_run_section(shown, kind, None, extra)]))
            sections += study_sections(data, shown)
            continue
        if kind == "sensitivity":
            with (
                reading(source),
                xr.open_dataset(source)
                if not Path(source).is_dir()
                else xr.open_zarr(source) as ds,
            ):
                ds = ds.load()
            extra = {k: ds.attrs[k] for k in ("design", "bootstrap_resamples") if k in ds.attrs}
            sections.append(Section(f"run: {name}", [_run_section(source, kind, ds, extra)]))
            sections += sensitivity_sections(ds, source)
            continue
        with reading(source), open_results(source) as ds:  # a damaged chunk: one line
            ds = ds.load()
        law = tomllib.loads(ds.attrs.get("config", "")).get("model", {}).get("damage_law")
        if law:
            laws.append(law)
        extra = {}
        if kind == "trials":
            extra = {
                k: ds.attrs[k]
                for k in ("study_name", "storage", "sampler", "n_trials", "objectives")
                if k in ds.attrs
            }
        sections.append(Section(f"run: {name}", [_run_section(source, kind, ds, extra)]))
        if kind == "sweep":
            sections += sweep_sections(ds, source, var)
        else:
            sections += study_sections(study_from_trials(ds, source), source)
    if validation:
        sections.append(validation_section(laws[0] if laws else None))
    everything = sections
    for i, s in enumerate(everything):
        s.anchor = f"s{i}"
    heading = title or "groovewear report"
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    versions = ", ".join(f"{k} {v}" for k, v in _versions().items())
    nav = "".join(f'<a href="#{s.anchor}">{_esc(s.title)}</a>' for s in everything)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_esc(heading)}</title>",
        f"<style>{CSS}</style>",
        f'<script type="text/javascript">{get_plotlyjs()}</script>',
        "</head><body>",
        f"<h1>{_esc(heading)}</h1>",
        f'<p class="note">made {now} with {_esc(versions)}</p>',
        f"<nav>{nav}</nav>",
    ]
    for s in everything:
        parts.append(f'<section id="{s.anchor}"><h2>{_esc(s.title)}</h2>')
        parts += [b for b in s.body if b]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def report(
    paths: Sequence[str | os.PathLike[str]] | str | os.PathLike[str],
    output: str | os.PathLike[str] = "report.html",
    *,
    overwrite: bool = False,
    var: str | None = None,
    validation: bool = True,
    title: str | None = None,
) -> Path:
    """Write the HTML report of ``paths`` to ``output`` (see :func:`build_report`); returns
    its path. An existing ``output`` is refused unless ``overwrite``; the file is written
    whole or not at all (a temporary file renamed into place)."""
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    out = Path(output)
    check_output(out, overwrite, paths)
    text = build_report(paths, var=var, validation=validation, title=title)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def check_output(out: Path, overwrite: bool, inputs: Sequence[str | os.PathLike[str]] = ()) -> None:
    """ConfigError for an output that is not an .html file in an existing folder, that is one
    of the inputs, or that exists without ``overwrite`` (the one rule of every command's
    outputs, sweeps/outputs_guard.py)."""
    from groovewear.sweeps.outputs_guard import check_outputs

    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError(f"-o {out}: the file name must end in .html")
    if out.is_dir():
        raise ConfigError(f"-o {out}: is a folder, expected an .html file")
    if not out.resolve().parent.is_dir():
        raise ConfigError(f"-o {out}: folder {out.parent} does not exist")
    check_outputs("report", [("RESULTS", p) for p in inputs], [("-o", out)], overwrite)
