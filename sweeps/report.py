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

This module reads the inputs, writes the run of each and the validation table, and assembles
the page; the sections of sweeps and sensitivity indices are drawn in
:mod:`groovewear.sweeps.report_sweeps`, those of studies in
:mod:`groovewear.sweeps.report_studies`, from the HTML pieces of
:mod:`groovewear.sweeps.report_html`.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import tomllib
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import ConfigError, DatasetError
from groovewear.sweeps.registry import STATUS_FLAG_MEANINGS, STATUS_FLAG_VALUES
from groovewear.sweeps.report_html import Section, esc, table_html
from groovewear.sweeps.report_studies import study_from_storage, study_from_trials, study_sections
from groovewear.sweeps.report_sweeps import sensitivity_sections, sweep_sections

__all__ = ["build_report", "classify", "report"]

#: the versions the report names, beside the file's own groovewear version
VERSIONS = ("groovewear", "numpy", "xarray", "optuna", "SALib", "plotly")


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
# the run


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
    parts = [table_html([], rows, "run")]
    if "history" in attrs:
        parts.append(f"<details><summary>history</summary><pre>{esc(attrs['history'])}</pre>")
        parts[-1] += "</details>"
    config = attrs.get("config")
    if config:
        # config_sha256 (above) hashes the config without [output] and [execution]: two runs
        # that compute the same results hash the same (sweeps.config.Config.sha256)
        parts.append(
            '<details class="config"><summary>config (TOML; config_sha256 above hashes it '
            "without [output] and [execution])</summary>"
            f'<pre class="toml">{esc(config)}</pre></details>'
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
    table = table_html(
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
        f"<p>damage law: <b>{esc(base.numerics.damage_law)}</b> (docs/model.md 11); paper A's "
        "six tests (2000-3000 N, 3000-6000 rpm, 3 h, 45 steel rings); leave-one-out: each test "
        "predicted by the law fitted to the other five.</p>",
        table,
        f"<p>{esc(summary)}</p>",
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
    from groovewear.sweeps.stores import open_raw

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
            with reading(source), open_raw(Path(source)) as ds:  # a netCDF file or a store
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
    nav = "".join(f'<a href="#{s.anchor}">{esc(s.title)}</a>' for s in everything)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(heading)}</title>",
        f"<style>{CSS}</style>",
        f'<script type="text/javascript">{get_plotlyjs()}</script>',
        "</head><body>",
        f"<h1>{esc(heading)}</h1>",
        f'<p class="note">made {now} with {esc(versions)}</p>',
        f"<nav>{nav}</nav>",
    ]
    for s in everything:
        parts.append(f'<section id="{s.anchor}"><h2>{esc(s.title)}</h2>')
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
    from groovewear.sweeps.outputs_guard import check_folder, check_outputs

    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError(f"-o {out}: the file name must end in .html")
    if out.is_dir():
        raise ConfigError(f"-o {out}: is a folder, expected an .html file")
    check_folder("-o", out)
    check_outputs("report", [("RESULTS", p) for p in inputs], [("-o", out)], overwrite)
