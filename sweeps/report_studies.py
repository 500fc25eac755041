"""The report's sections of a study (sweeps/report.py), from its storage (an Optuna journal
or a database URL) or rebuilt in memory from a trials file: parallel coordinates with the
infeasible trials marked, Optuna's own history, slice, contour and importance figures, the best
feasible designs, and the best design re-evaluated at every operating point."""

from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from groovewear.sweeps.errors import ConfigError, DatasetError
from groovewear.sweeps.report_html import (
    Section,
    esc,
    figure_html,
    note_html,
    short_label,
    table_html,
)

__all__ = ["BEST_ROWS", "StudyData", "study_from_storage", "study_from_trials", "study_sections"]

#: rows of the best feasible designs' table
BEST_ROWS = 10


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
    return figure_html(fig, "parcoords", margin={"t": 110, "l": 80, "r": 80})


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
    return figure_html(fig, key)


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
        return note_html("no feasible trial: no best design")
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

    return table_html(["trial", *map(head, names), *map(head, data.objectives)], rows, "best")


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
        *[short_label(ds[k], k) for k in keys],
    ]
    return table_html(header, rows, "reevaluated")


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
        body.append(f"<h3>optimisation history of {esc(obj)}</h3>")
        body.append(
            _optuna_figure(
                f"history-{obj}",
                lambda tgt=tgt, obj=obj: ov.plot_optimization_history(
                    study, target=tgt, target_name=obj
                ),
                notes,
            )
        )
        body.append(f"<h3>slice plots of {esc(obj)}</h3>")
        body.append(
            _optuna_figure(
                f"slice-{obj}",
                lambda tgt=tgt, obj=obj: ov.plot_slice(study, target=tgt, target_name=obj),
                notes,
            )
        )
        params = sorted({k for t in study.get_trials(deepcopy=False) for k in t.params})
        if len(params) >= 2:
            body.append(f"<h3>contour plots of {esc(obj)}</h3>")
            body.append(
                _optuna_figure(
                    f"contour-{obj}",
                    lambda tgt=tgt, obj=obj: ov.plot_contour(study, target=tgt, target_name=obj),
                    notes,
                    height=460 if len(params) == 2 else 280 * len(params),  # a matrix of panels
                )
            )
        body.append(f"<h3>parameter importances for {esc(obj)} (PED-ANOVA)</h3>")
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
    body += [note_html(n) for n in notes]
    return [Section(f"study {Path(source).name}", body)]
