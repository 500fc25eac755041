"""Plots of results datasets and of one evaluated point, with matplotlib's Agg backend.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot, no interactive
backend, no global state), so plotting works on headless machines and inside workers. Axis
labels come from the variables' ``long_name`` and ``units`` attributes.

- :func:`plot_line`: a variable over one dimension, one line per value of an optional hue
  dimension (or a scatter over a sampled parameter of ``sample`` / ``point`` datasets).
- :func:`plot_heatmap`: a variable over two dimensions.
- :func:`plot_point`: one :class:`model.outputs.WearResult`: the contact load around the
  raceway (paper A, Fig. 8) and the largest particle force per layer (paper A, Fig. 12).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from groovewear.model.outputs import PSI_DEG, WearResult, output_specs
from groovewear.model.parameters import Params
from groovewear.sweeps.errors import PlotError
from groovewear.sweeps.query import check_variables, select, status_mask

__all__ = ["axis_label", "plot_heatmap", "plot_line", "plot_point"]

SUFFIXES = (".png", ".pdf", ".svg")


@dataclass(frozen=True)
class PlotSummary:
    """What was drawn: for the CLI's one-line report and for tests."""

    path: Path
    kind: str
    lines: int
    points: int
    excluded: int
    notes: tuple[str, ...]
    xlabel: str
    ylabel: str
    title: str
    figure: Figure  # for inspection in notebooks and tests; already saved


def axis_label(da: xr.DataArray | xr.Variable, name: str = "") -> str:
    """``"long name [units]"`` from the attributes; the units are left out when "1" or absent."""
    long_name = da.attrs.get("long_name") or name or getattr(da, "name", "") or ""
    units = da.attrs.get("units", "")
    return f"{long_name} [{units}]" if units and units != "1" else str(long_name)


def _figure(width: float, height: float) -> Figure:
    """A figure drawn by the Agg canvas (no pyplot, no display needed); size in [inch]."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _check_out(path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise PlotError(f"--out {path}: the file name must end in {', '.join(SUFFIXES)}")
    if not path.parent.is_dir():
        raise PlotError(f"--out {path}: directory {path.parent} does not exist")
    return path


def _value_text(coord: xr.DataArray, name: str) -> str:
    value = coord.values.item() if coord.ndim == 0 else coord.values
    units = coord.attrs.get("units", "")
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{name} = {text}" + (f" {units}" if units and units != "1" else "")


def _fixed_title(da: xr.DataArray, title: str = "") -> str:
    fixed = [_value_text(c, str(n)) for n, c in da.coords.items() if c.ndim == 0]
    parts = [title] if title else []
    if fixed:
        parts.append(", ".join(fixed))
    return "\n".join(parts)


def _masked(ds: xr.Dataset, var: str) -> tuple[xr.DataArray, int]:
    """``var`` with points whose status is not ok set to NaN, and how many points that hid."""
    da = ds[var]
    ok = status_mask(ds)
    excluded = int((~ok).sum())
    if da.dtype.kind not in "biuf":
        raise PlotError(f"{var}: not a numeric variable; it cannot be plotted")
    return da.where(ok), excluded


def _reduce_to(da: xr.DataArray, keep: list[str], option_hint: str) -> xr.DataArray:
    """Squeeze length-1 dims outside ``keep``; refuse longer ones, naming them."""
    loose = [d for d in da.dims if d not in keep and da.sizes[d] > 1]
    if loose:
        described = ", ".join(f"{d} ({da.sizes[d]} values)" for d in loose)
        raise PlotError(
            f"{da.name}: dimensions {described} are not fixed; add "
            + " ".join(f"--sel {d}=VALUE" for d in loose)
            + option_hint
        )
    extra = [d for d in da.dims if d not in keep]
    return da.squeeze(extra, drop=False) if extra else da


def _positions(coord: xr.DataArray) -> tuple[np.ndarray, list[str] | None]:
    """Plot positions of a coordinate; string labels (``side``) go to 0..n-1 with tick labels."""
    values = coord.values
    if values.dtype.kind in "OUS":
        return np.arange(values.size, dtype=float), [str(v) for v in values]
    return values.astype(float), None


def _finish(
    out: Path,
    kind: str,
    counts: tuple[int, int, int],
    notes: list[str],
    figure: tuple[Any, Any],
    da: Any,
    ds: Any,
    left_out: str,
) -> PlotSummary:
    """Title the plot with its fixed coordinates, note the points not ok (``left_out``: how they
    are drawn), save it and return its summary; ``counts`` are (lines, points drawn, points not
    ok)."""
    fig, ax = figure
    lines, points, excluded = counts
    title = _fixed_title(da, ds.attrs.get("title", ""))
    if title:
        ax.set_title(title, fontsize="medium")
    if excluded:
        notes.append(f"note: {_points(excluded)} not ok {_be(excluded)} {left_out}")
    fig.savefig(out, dpi=110)
    xlabel, ylabel = ax.get_xlabel(), ax.get_ylabel()
    return PlotSummary(out, kind, lines, points, excluded, tuple(notes), xlabel, ylabel, title, fig)


def plot_line(
    ds: xr.Dataset,
    x: str,
    y: str,
    path: str | Path,
    hue: str | None = None,
    sel: Mapping[str, Any] | None = None,
) -> PlotSummary:
    """Line plot of variable ``y`` over dimension ``x``, one line per ``hue`` value.

    Points whose status is not ok are not drawn (gaps in the lines). When ``x`` is a parameter
    coordinate along ``sample`` / ``point`` (sampled designs), the points are drawn as markers,
    coloured by ``hue`` when that is another parameter.

    Parameters
    ----------
    ds : xarray.Dataset
        A results dataset.
    x : str
        Dimension (or sampled parameter) on the horizontal axis.
    y : str
        Variable on the vertical axis.
    path : str or Path
        Output image (.png, .pdf or .svg).
    hue : str, optional
        Dimension with one line per value.
    sel : mapping, optional
        Fixed dimensions, as for :func:`sweeps.query.select`.

    Returns
    -------
    PlotSummary

    Raises
    ------
    PlotError
        Unknown names, or dimensions of ``y`` left neither plotted nor fixed.
    """
    out = _check_out(path)
    ds, notes = select(ds, dict(sel or {}))
    check_variables(ds, [y], "--y")
    da, excluded = _masked(ds, y)
    sampled = x not in da.dims and x in ds.coords and ds[x].ndim == 1 and ds[x].dims[0] in da.dims
    valid_x = [*da.dims, *(n for n, c in ds.coords.items() if c.ndim == 1 and n not in ds.dims)]
    if x not in da.dims and not sampled:
        valid = ", ".join(map(str, valid_x)) or f"(none: {y} has one value here)"
        raise PlotError(f"--x {x}: not a dimension of {y}; valid: {valid}")
    x_dim = ds[x].dims[0] if sampled else x
    hue_is_param = False
    if hue is not None:
        hue_is_param = sampled and hue in ds.coords and ds[hue].dims == (x_dim,)
        if hue == x or (hue not in da.dims and not hue_is_param):
            valid = [str(d) for d in da.dims if d != x_dim]
            raise PlotError(f"--hue {hue}: not a dimension of {y}; valid: {', '.join(valid)}")
    keep = [x_dim] + ([hue] if hue is not None and not hue_is_param else [])
    da = _reduce_to(da, keep, " or plot them with --hue" if hue is None else "")
    fig = _figure(7.0, 4.5)
    ax = fig.add_subplot()
    lines = 0
    if sampled:
        xs = ds[x].values.astype(float)
        ys = da.values.astype(float)
        if hue_is_param:
            art = ax.scatter(xs, ys, c=ds[hue].values.astype(float), cmap="viridis", s=18)
            fig.colorbar(art, ax=ax, label=axis_label(ds[hue], hue))
        else:
            ax.plot(xs, ys, "o", markersize=4)
        lines = 1
    else:
        positions, ticks = _positions(ds[x])
        style = "o-" if positions.size <= 40 else "-"  # markers hide dense profiles
        # the uncertainty band (docs/analysis.md 2): 5-95 % over the parameter draws, shaded
        # around the line, which stays the point value (the fitted parameters)
        band = _band(ds, y, keep)
        if band is not None:
            notes.append("band: 5 % to 95 % over the damage law's parameter draws")
        if hue is None:
            ax.plot(positions, da.transpose(x_dim).values, style, markersize=4)
            if band is not None:
                lo, hi = (band.sel(quantile=q).transpose(x_dim).values for q in (0.05, 0.95))
                ax.fill_between(positions, lo, hi, alpha=0.25, label="5-95 %")
                ax.legend(fontsize="small")
            lines = 1
        else:
            hue_values = ds[hue].values
            colours = _colours(len(hue_values))
            for i in range(len(hue_values)):
                if band is not None:
                    lo, hi = (
                        band.isel({hue: i}).sel(quantile=q).transpose(x_dim).values
                        for q in (0.05, 0.95)
                    )
                    ax.fill_between(positions, lo, hi, color=colours[i], alpha=0.2)
                line = da.isel({hue: i}).transpose(x_dim).values
                ax.plot(
                    positions,
                    line,
                    style,
                    markersize=4,
                    color=colours[i],
                    label=_value_text(ds[hue].isel({hue: i}), hue),
                )
                lines += 1
            ax.legend(fontsize="small", title=axis_label(ds[hue], hue), title_fontsize="small")
        if ticks is not None:
            ax.set_xticks(positions, ticks)
    ax.set_xlabel(axis_label(ds[x], x))
    ax.set_ylabel(axis_label(ds[y], y))
    ax.grid(True, alpha=0.3)
    counts = (lines, int(da.notnull().sum()), excluded)
    kind = "scatter" if sampled else "line"
    return _finish(out, kind, counts, notes, (fig, ax), da, ds, "not drawn")


def _band(ds: xr.Dataset, y: str, keep: list[str]) -> xr.DataArray | None:
    """``<y>_band`` (over ``quantile``) reduced like ``y`` and masked where not ok; None when
    the dataset has no band for ``y`` (``[model] uncertainty_samples`` = 0)."""
    name = f"{y}_band"
    if name not in ds.data_vars or "quantile" not in ds[name].dims:
        return None
    band, _ = _masked(ds, name)
    return _reduce_to(band, [*keep, "quantile"], "")


def _points(n: int) -> str:
    return f"{n} point" if n == 1 else f"{n} points"


def _be(n: int) -> str:
    return "is" if n == 1 else "are"


def _colours(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(0.85 * i / max(n - 1, 1)) for i in range(n)]


def plot_heatmap(
    ds: xr.Dataset,
    x: str,
    y: str,
    z: str,
    path: str | Path,
    sel: Mapping[str, Any] | None = None,
) -> PlotSummary:
    """Heat map of variable ``z`` over dimensions ``x`` and ``y``; the smallest value among the
    ok points is marked with a star; points not ok are grey.

    Parameters
    ----------
    ds : xarray.Dataset
    x, y : str
        Dimensions on the horizontal and vertical axes.
    z : str
        Variable coloured.
    path, sel
        As for :func:`plot_line`.

    Returns a :class:`PlotSummary`; raises :class:`PlotError` for unknown names, ``x == y``, or
    dimensions of ``z`` left neither plotted nor fixed.
    """
    out = _check_out(path)
    ds, notes = select(ds, dict(sel or {}))
    check_variables(ds, [z], "--z")
    da, excluded = _masked(ds, z)
    for option, dim in (("--x", x), ("--y", y)):
        if dim not in da.dims:
            raise PlotError(
                f"{option} {dim}: not a dimension of {z}; valid: {', '.join(map(str, da.dims))}"
            )
    if x == y:
        raise PlotError(f"--x and --y are both {x}; a heat map needs two dimensions")
    da = _reduce_to(da, [x, y], "")
    grid = da.transpose(y, x).values.astype(float)
    xs, xticks = _positions(ds[x])
    ys, yticks = _positions(ds[y])
    fig = _figure(7.0, 5.0)
    ax = fig.add_subplot()
    from matplotlib import colormaps

    cmap = colormaps["viridis"].with_extremes(bad="lightgrey")
    mesh = ax.pcolormesh(xs, ys, np.ma.masked_invalid(grid), shading="nearest", cmap=cmap)
    fig.colorbar(mesh, ax=ax, label=axis_label(ds[z], z))
    if np.isfinite(grid).any():
        iy, ix = np.unravel_index(np.nanargmin(grid), grid.shape)
        ax.plot(xs[ix], ys[iy], "*", color="white", markersize=14, markeredgecolor="black")
    if xticks is not None:
        ax.set_xticks(xs, xticks)
    if yticks is not None:
        ax.set_yticks(ys, yticks)
    ax.set_xlabel(axis_label(ds[x], x))
    ax.set_ylabel(axis_label(ds[y], y))
    counts = (1, int(np.isfinite(grid).sum()), excluded)
    return _finish(out, "heatmap", counts, notes, (fig, ax), da, ds, "shown grey")


def _spec_label(name: str) -> str:
    spec = next(s for s in output_specs(profiles=True) if s.name == name)
    return f"{spec.long_name} [{spec.units}]"


def _plot_worn(profiles: Any, history: Any, worn: dict) -> None:
    """The worn geometry of a marched point (docs/model.md 17): each end edge's surface along
    the groove's centreline, new and worn, and the wear mass against time."""
    for (end, data), color in zip(worn["ends"].items(), ("tab:green", "tab:purple"), strict=True):
        profiles.plot(data["x_mm"], data["new_um"], color=color, linestyle="--", linewidth=0.8)
        profiles.plot(data["x_mm"], data["worn_um"], color=color, linewidth=1.2, label=end)
    changed = [d["worn_um"][d["worn_um"] != d["new_um"]] for d in worn["ends"].values()]
    low = min((float(c.min()) for c in changed if c.size), default=None)
    if low is not None and low < 0:  # the worn part, not the recess wall's depth
        profiles.set_ylim(1.5 * low, -0.15 * low)
    profiles.set_xlabel("distance from the recess wall into the ring x [mm]")
    profiles.set_ylabel("surface height, raceway = 0 [um]")
    profiles.set_title("end edges, new (dashed) and worn (docs/model.md 17)", fontsize="medium")
    profiles.legend(fontsize="small")
    profiles.grid(True, alpha=0.3)
    history.plot(worn["time_h"], worn["wear_mass_mg"], color="tab:blue", linewidth=1.2)
    history.set_xlabel("time [h]")
    history.set_ylabel(_spec_label("wear_mass_mg"))
    history.set_title("wear over the run", fontsize="medium")
    history.grid(True, alpha=0.3)


def plot_point(result: WearResult, path: str, params: Params | None = None) -> None:
    """Two panels for one evaluated point: contact load around the raceway (paper A, Fig. 8)
    and the largest particle force per lattice layer (paper A, Fig. 12).

    Parameters
    ----------
    result : model.outputs.WearResult
        An ok result evaluated with profiles on (``contact_load_N`` over
        :data:`model.outputs.PSI_DEG`).
    path : str
        Output image (.png, .pdf or .svg).
    params : Params, optional
        The point's inputs; when given, the groove's span is shaded on the load profile.

    Raises
    ------
    PlotError
        The result is not ok, or has no profiles.
    """
    out = _check_out(path)
    if result.status != "ok":
        raise PlotError(f"plot: the point is {result.status} ({result.message}); nothing to plot")
    if result.contact_load_N is None:
        raise PlotError(
            "plot: the result has no load profile; evaluate with profiles on "
            "([model] profiles = true)"
        )
    load = np.asarray(result.contact_load_N, dtype=float)
    layer_force = np.asarray(result.max_force_per_layer_N, dtype=float)
    layers = np.arange(1, layer_force.size + 1)
    worn = getattr(result, "worn_geometry", None)  # geometry_evolution (docs/model.md 17)
    fig = _figure(11.0, 8.4 if worn is not None else 4.2)
    if worn is not None:
        (left, right), (profiles, history) = fig.subplots(2, 2, width_ratios=(1.6, 1.0))
        _plot_worn(profiles, history, worn)
    else:
        left, right = fig.subplots(1, 2, width_ratios=(1.6, 1.0))
    left.plot(PSI_DEG, load, color="tab:blue", linewidth=1.2)
    if params is not None:
        centre = math.degrees(params.groove.center)
        half = math.degrees(params.groove.span) / 2.0
        left.axvspan(centre - half, centre + half, color="tab:orange", alpha=0.25, label="groove")
        left.legend(fontsize="small", loc="upper right")
    left.set_xlim(PSI_DEG[0], PSI_DEG[-1])
    left.set_xticks(np.arange(-180, 181, 45))
    left.set_xlabel("azimuth from the load line psi [degree]")
    left.set_ylabel(_spec_label("contact_load_N"))
    left.set_title("contact load around the raceway (paper A, Fig. 8)", fontsize="medium")
    left.grid(True, alpha=0.3)
    right.plot(layers, layer_force, "o-", color="tab:red", markersize=5, label="largest force")
    if math.isfinite(result.threshold_N):
        right.axhline(
            result.threshold_N,
            color="black",
            linestyle="--",
            linewidth=1,
            label=(
                "threshold F_th"
                if params is not None and params.numerics.damage_law == "threshold"
                else "force removing one layer in the duration"
            ),
        )
    right.set_xticks(layers)
    right.set_xlabel("lattice layer (1 = surface)")
    right.set_ylabel(_spec_label("max_force_per_layer_N"))
    right.set_title("largest particle force per layer (paper A, Fig. 12)", fontsize="medium")
    right.legend(fontsize="small")
    right.grid(True, alpha=0.3)
    if math.isfinite(result.wear_mass_mg):
        text = f"wear mass {result.wear_mass_mg:.4g} mg"
        band = getattr(result, "wear_mass_mg_band", None)
        if band is not None:  # uncertainty_samples > 0 (docs/analysis.md 2)
            text += f" (5-95 % over the parameter draws: {band[0]:.4g} to {band[2]:.4g} mg)"
        fig.suptitle(text, fontsize="medium")
    fig.savefig(out, dpi=110)
