"""The report's HTML pieces (sweeps/report.py): a section, escaped text, table cells and
tables, a plotly figure embedded as a <div>, axis labels from a variable's attributes, notes."""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr

__all__ = [
    "PLOTLY_CONFIG",
    "Section",
    "esc",
    "figure_html",
    "fmt",
    "note_html",
    "short_label",
    "table_html",
]

#: plotly's options for every figure: no link to plotly's cloud, no logo
PLOTLY_CONFIG = {"displaylogo": False, "plotlyServerURL": ""}


@dataclass
class Section:
    """One part of the report: a heading and its HTML body (figures already rendered)."""

    title: str
    body: list[str] = field(default_factory=list)
    anchor: str = ""


def esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def fmt(value: Any) -> str:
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


def table_html(header: Sequence[str], rows: Sequence[Sequence[Any]], cls: str = "") -> str:
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    head = f"<thead><tr>{head}</tr></thead>" if header else ""
    body = "".join(
        "<tr>" + "".join(f"<td>{esc(fmt(v))}</td>" for v in row) + "</tr>" for row in rows
    )
    attr = f' class="{cls}"' if cls else ""
    return f"<table{attr}>{head}<tbody>{body}</tbody></table>"


def figure_html(fig: Any, name: str, **extra: Any) -> str:
    """A plotly figure as a <div> and its script; the library is in the page's head."""
    import plotly.io as pio

    fig.update_layout(template="plotly_white", margin={"t": 60, "l": 60, "r": 30, "b": 50})
    fig.update_layout(**extra)
    div = pio.to_html(
        fig, full_html=False, include_plotlyjs=False, config=PLOTLY_CONFIG, div_id=name
    )
    return f'<div class="figure" data-figure="{esc(name)}">{div}</div>'


def short_label(da: xr.DataArray | xr.Variable, name: str) -> str:
    units = da.attrs.get("units", "")
    return f"{name} [{units}]" if units and units != "1" else name


def note_html(text: str) -> str:
    return f'<p class="note">{esc(text)}</p>'
