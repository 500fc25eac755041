"""The outputs of a study: best design(s) re-evaluated, the trials as netCDF and CSV, plots."""

from __future__ import annotations

import contextlib
import csv
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial, TrialState

from groovewear.model.outputs import OutputSpec, output_specs
from groovewear.optimise._objective import Evaluation, evaluate_design, evaluator_for
from groovewear.optimise._space import MARGIN_OBJECTIVE, OptimiseConfig, scalar_outputs
from groovewear.sweeps.config import Config
from groovewear.sweeps.dataset import command_line, global_attributes, history_line
from groovewear.sweeps.registry import (
    STATUS_ERROR,
    STATUS_FLAG_MEANINGS,
    STATUS_FLAG_VALUES,
    STATUS_INFEASIBLE,
    STATUS_OK,
    units_of,
)

#: CF flag values of the ``state`` variable (optuna's TrialState numbering)
STATE_FLAGS = {s.name.lower(): int(s.value) for s in TrialState}


def feasible(trial: FrozenTrial) -> bool:
    return trial.state == TrialState.COMPLETE and all(v <= 0.0 for v in trial.constraints.values())


def trial_status(trial: FrozenTrial) -> int:
    """The trial's ``status`` code (sweeps.registry): ok, infeasible or error."""
    if feasible(trial):
        return STATUS_OK
    if trial.state == TrialState.COMPLETE:
        return STATUS_INFEASIBLE
    return STATUS_ERROR


def trial_message(trial: FrozenTrial) -> str:
    """Why a trial is not ok: the constraints it misses, its error, or its state."""
    if feasible(trial):
        return ""
    if trial.state == TrialState.COMPLETE:
        missed = [f"{k} = {v:.6g}" for k, v in sorted(trial.constraints.items()) if v > 0]
        return "constraint not met: " + ", ".join(missed)
    error = trial.user_attrs.get("evaluation", {}).get("error")
    return str(error) if error else f"trial {trial.state.name.lower()}"


def raw_objectives(trial: FrozenTrial, n: int) -> list[float]:
    values = trial.user_attrs.get("evaluation", {}).get("objectives")
    if values is None:
        return [math.nan] * n
    return [float(v) for v in values]


def best_trials(study: optuna.Study, cfg: OptimiseConfig) -> list[FrozenTrial]:
    """The best feasible trial (one objective) or the feasible Pareto front, by the raw
    objectives (never an infeasible trial). Empty when no trial is feasible."""
    trials = [t for t in study.get_trials(deepcopy=False) if feasible(t)]
    if not trials:
        return []
    signs = np.array([1.0 if d == "minimize" else -1.0 for d in cfg.directions])
    values = np.array([raw_objectives(t, len(signs)) for t in trials]) * signs
    if len(signs) == 1:
        return [trials[int(np.argmin(values[:, 0]))]]
    front = []
    seen = set()
    for i, v in enumerate(values):
        dominated = np.any(np.all(values <= v, axis=1) & np.any(values < v, axis=1))
        design = tuple(sorted(trials[i].params.items()))
        if not dominated and design not in seen:  # a sampler may propose a design twice
            front.append(trials[i])
            seen.add(design)
    return sorted(front, key=lambda t: raw_objectives(t, len(signs))[0] * signs[0])


@dataclass
class Report:
    """What a finished study produced.

    Attributes
    ----------
    best : best trials (one, or the Pareto front)
    evaluations : re-evaluation of each best design at every condition
    paths : {"netcdf", "csv", "plots..."}: files written
    """

    best: list[FrozenTrial]
    evaluations: list[Evaluation]
    paths: dict[str, Path]


def reevaluate(config: Config, cfg: OptimiseConfig, best: list[FrozenTrial]) -> list[Evaluation]:
    """Each best design evaluated again at every condition."""
    evaluator = evaluator_for(config)
    return [evaluate_design(config, _values(t, cfg), cfg, evaluator) for t in best]


def _values(trial: FrozenTrial, cfg: OptimiseConfig) -> dict[str, Any]:
    return {p.path: trial.params[p.name] for p in cfg.space}


def _var_names(cfg: OptimiseConfig) -> dict[str, str]:
    """Dataset variable name of each design path: its key, or table_key when keys collide."""
    keys = [p.path.split(".")[-1] for p in cfg.space]
    return {
        p.path: (k if keys.count(k) == 1 else p.path.replace(".", "_"))
        for p, k in zip(cfg.space, keys, strict=True)
    }


def history_command() -> str:
    """This run's command for the trials file's ``history``: the command line when the process
    is ``groovewear`` (or ``python -m groovewear``), else the Python call."""
    return command_line() or "groovewear.run_optimisation(...)"


def build_dataset(
    study: optuna.Study,
    config: Config,
    cfg: OptimiseConfig,
    best: list[FrozenTrial],
    evaluations: list[Evaluation],
    storage_display: str,
) -> Any:
    """All trials as an xarray Dataset (dimension ``trial``), with the best designs
    re-evaluated at every condition (dimensions ``best``, ``condition``)."""
    import xarray as xr

    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    specs = {s.name: s for s in output_specs(profiles=False)}
    specs[MARGIN_OBJECTIVE] = OutputSpec(
        MARGIN_OBJECTIVE,
        "um",
        "groove clearance margin (drop minus the approach of a ball in the groove)",
        (),
        "f8",
    )
    n_obj = len(cfg.objectives)
    numbers = np.array([t.number for t in trials], dtype=np.int64)
    ds = xr.Dataset(
        coords={"trial": ("trial", numbers, {"units": "1", "long_name": "optuna trial number"})}
    )
    cond = np.arange(len(cfg.conditions))
    ds = ds.assign_coords(
        condition=(
            "condition",
            cond,
            {"units": "1", "long_name": "duty cycle operating point (index)"},
        ),
        condition_speed_rpm=(
            "condition",
            [c.speed_rpm for c in cfg.conditions],
            {
                "units": units_of("speed_rpm"),
                "long_name": "inner ring speed of the operating point",
            },
        ),
        condition_radial_load_N=(
            "condition",
            [c.radial_load_N for c in cfg.conditions],
            {"units": "N", "long_name": "radial load of the operating point"},
        ),
        condition_weight=(
            "condition",
            [c.weight for c in cfg.conditions],
            {"units": "1", "long_name": "weight of the operating point in the objective"},
        ),
    )
    names = _var_names(cfg)
    for p in cfg.space:
        col = [t.params.get(p.name, math.nan if p.choices is None else "") for t in trials]
        arr = np.array(col, dtype=object if p.choices is not None else float)
        if p.choices is not None:
            arr = arr.astype(str)
        key = p.path.split(".")[-1]
        ds[names[p.path]] = (
            "trial",
            arr,
            {
                "units": units_of(key),
                "long_name": f"design variable {p.path}",
                "config_path": p.path,
            },
        )
    for i, name in enumerate(cfg.objectives):
        spec = specs[name]
        ds[name] = (
            "trial",
            np.array([raw_objectives(t, n_obj)[i] for t in trials]),
            {
                "units": spec.units,
                "long_name": (
                    f"smallest over the operating points of the {spec.long_name}"
                    if name == MARGIN_OBJECTIVE
                    else f"duty-cycle weighted sum of the {spec.long_name}"
                ),
                "direction": cfg.directions[i],
            },
        )
        per = np.full((len(trials), len(cond)), np.nan)
        for j, t in enumerate(trials):
            values = t.user_attrs.get("evaluation", {}).get("per_condition", {}).get(name)
            if values is not None:
                per[j] = values
        ds[f"{name}_by_condition"] = (
            ("trial", "condition"),
            per,
            {"units": spec.units, "long_name": f"{spec.long_name} at each operating point"},
        )
    for key, units, long_name in (
        ("geometry", "1", "geometry constraint: 1 infeasible at some operating point, 0 feasible"),
        (
            "unloaded",
            "um",
            "unloaded-ball constraint: drop_margin_um minus the smallest clearance margin "
            "(<= 0 feasible)",
        ),
    ):
        ds[f"constraint_{key}"] = (
            "trial",
            np.array([t.constraints.get(key, math.nan) for t in trials], dtype=float),
            {"units": units, "long_name": long_name},
        )
    ds["min_margin_um"] = (
        "trial",
        np.array(
            [
                float(t.user_attrs.get("evaluation", {}).get("min_margin_um", math.nan))
                for t in trials
            ]
        ),
        {
            "units": "um",
            "long_name": "smallest groove clearance margin over the operating points "
            "(drop minus the approach of a ball in the groove)",
        },
    )
    ds["feasible"] = (
        "trial",
        np.array([1 if feasible(t) else 0 for t in trials], dtype=np.int8),
        {
            "long_name": "trial complete and all constraints met",
            "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "infeasible feasible",
        },
    )
    ds["state"] = (
        "trial",
        np.array([int(t.state.value) for t in trials], dtype=np.int8),
        {
            "long_name": "optuna trial state",
            "flag_values": np.array(list(STATE_FLAGS.values()), dtype=np.int8),
            "flag_meanings": " ".join(STATE_FLAGS),
        },
    )
    # a groovewear dataset's status and message, one per trial (query and plot read them):
    # ok (complete and feasible), infeasible (complete, a constraint not met), error (the rest)
    ds["status"] = (
        "trial",
        np.array([trial_status(t) for t in trials], dtype=np.int8),
        {
            "long_name": "trial status: ok (complete and feasible), infeasible (a constraint "
            "not met) or error (failed, pruned or not finished)",
            "flag_values": STATUS_FLAG_VALUES,
            "flag_meanings": STATUS_FLAG_MEANINGS,
        },
    )
    ds["message"] = (
        "trial",
        np.array([trial_message(t) for t in trials], dtype=str),
        {"long_name": "why a trial is not ok (empty when ok)"},
    )
    best_numbers = [t.number for t in best]
    ds["is_best"] = (
        "trial",
        np.isin(numbers, best_numbers).astype(np.int8),
        {
            "long_name": "best feasible trial (one objective) or on the feasible Pareto front",
            "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "other best",
        },
    )
    ds["duration_s"] = (
        "trial",
        np.array(
            [t.duration.total_seconds() if t.duration is not None else math.nan for t in trials]
        ),
        {"units": "s", "long_name": "wall time of the trial"},
    )
    ds["retry_of"] = (
        "trial",
        np.array(
            [
                -1
                if (r := optuna.storages.RetryHeartbeatStaleTrialCallback.retried_trial_number(t))
                is None
                else r
                for t in trials
            ],
            dtype=np.int64,
        ),
        {"long_name": "number of the failed trial this one retries (-1: none)"},
    )
    # the best designs, re-evaluated at every condition
    ds = ds.assign_coords(
        best_trial=(
            "best",
            np.array(best_numbers, dtype=np.int64),
            {"units": "1", "long_name": "trial number of the best design"},
        )
    )
    for name in scalar_outputs():
        spec = specs[name]
        ds[f"best_{name}"] = (
            ("best", "condition"),
            np.array([[float(getattr(r, name)) for r in ev.results] for ev in evaluations]).reshape(
                len(best), len(cond)
            ),
            {"units": spec.units, "long_name": f"best design: {spec.long_name}"},
        )
    ds["best_margin_um"] = (
        ("best", "condition"),
        np.array([ev.margins_um for ev in evaluations], dtype=float).reshape(len(best), len(cond)),
        {"units": "um", "long_name": "best design: groove clearance margin"},
    )
    ds["best_ball_unloaded_in_groove"] = (
        ("best", "condition"),
        np.array(
            [[int(r.ball_unloaded_in_groove) for r in ev.results] for ev in evaluations],
            dtype=np.int8,
        ).reshape(len(best), len(cond)),
        {
            "long_name": "best design: ball unloaded in the groove",
            "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "loaded unloaded",
        },
    )
    # text as CF char arrays (UTF-8 bytes over <name>_strlen), as the sweep files' message
    for name, var in ds.variables.items():
        if var.dtype.kind in "OUS":
            var.encoding.update(
                {"dtype": "S1", "_Encoding": "utf-8", "char_dim_name": f"{name}_strlen"}
            )
    ds.attrs = {
        **global_attributes(
            config, f"groovewear optimisation study {cfg.study}", history_line(history_command())
        ),
        "study_name": study.study_name,
        "storage": storage_display,
        "sampler": cfg.sampler,
        "seed": cfg.seed,
        "n_trials": cfg.n_trials,
        "objectives": " ".join(cfg.objectives),
        "directions": " ".join(cfg.directions),
        "drop_margin_um": cfg.drop_margin_um,
        "best_trials": " ".join(str(n) for n in best_numbers),
    }
    return ds


def write_csv(ds: Any, path: Path) -> None:
    """One row per trial: number, state, feasibility, design variables, objectives,
    constraints."""
    columns = [v for v in ds.data_vars if ds[v].dims == ("trial",)]
    states = {v: k for k, v in STATE_FLAGS.items()}
    statuses = dict(zip(STATUS_FLAG_VALUES.tolist(), STATUS_FLAG_MEANINGS.split(), strict=True))
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["trial", *columns])
        for i, number in enumerate(ds["trial"].values):
            row: list[Any] = [int(number)]
            for c in columns:
                v = ds[c].values[i]
                if c == "state":
                    row.append(states[int(v)])
                elif c == "status":
                    row.append(statuses[int(v)])
                else:
                    row.append(v.item() if hasattr(v, "item") else v)
            w.writerow(row)


def write_plots(
    study: optuna.Study, cfg: OptimiseConfig, stem: Path
) -> tuple[dict[str, Path], list[str]]:
    """History, parameter importances and (several objectives) the Pareto front as PNG.
    Returns (paths written, notes on plots that could not be made)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    paths: dict[str, Path] = {}
    notes: list[str] = []
    n = len(cfg.objectives)

    def target(i: int):
        return lambda t: raw_objectives(t, n)[i] if feasible(t) else float(t.values[i])

    def save(key: str, make) -> None:
        path = stem.parent / f"{stem.name}_{key}.png"
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ax = make()
            fig = ax.figure if hasattr(ax, "figure") else np.ravel(ax)[0].figure
            fig.set_size_inches(8, 5)
            fig.tight_layout()
            tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
            try:
                fig.savefig(tmp, dpi=100)
                os.replace(tmp, path)
            except BaseException:
                with contextlib.suppress(OSError):
                    tmp.unlink(missing_ok=True)
                raise
            plt.close(fig)
            paths[key] = path
        except OSError:  # a full disk, a read-only folder: a failure, not a skipped plot
            plt.close("all")
            raise
        except Exception as exc:  # e.g. too few complete trials for importances
            notes.append(
                f"{key} plot skipped: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
            )
            plt.close("all")

    for i, name in enumerate(cfg.objectives):
        key = "history" if n == 1 else f"history_{name}"
        if n == 1:  # without a target optuna also draws the best value (feasible trials)
            save(key, lambda name=name: ovm.plot_optimization_history(study, target_name=name))
        else:
            save(
                key,
                lambda i=i, name=name: ovm.plot_optimization_history(
                    study, target=target(i), target_name=name
                ),
            )
        key = "importances" if n == 1 else f"importances_{name}"
        save(
            key,
            lambda i=i, name=name: ovm.plot_param_importances(
                study, target=target(i), target_name=name
            ),
        )
    if n > 1:
        save("pareto", lambda: ovm.plot_pareto_front(study, target_names=list(cfg.objectives)))
    return paths, notes


def format_best(cfg: OptimiseConfig, best: list[FrozenTrial], evaluations: list[Evaluation]) -> str:
    """The best design(s), with the outputs at every condition, as printable text."""
    lines = []
    if not best:
        return "no feasible trial: no best design"
    title = "best design" if len(best) == 1 else f"Pareto front ({len(best)} designs)"
    lines.append(title)
    for t, ev in zip(best, evaluations, strict=True):
        design = ", ".join(
            f"{p.path}={t.params[p.name]:.6g}"
            if p.choices is None
            else f"{p.path}={t.params[p.name]}"
            for p in cfg.space
        )
        objs = ", ".join(f"{n}={v:.6g}" for n, v in zip(cfg.objectives, ev.objectives, strict=True))
        lines.append(f"  trial {t.number}: {design}")
        lines.append(f"    objectives (weighted sums; a margin: its smallest value): {objs}")
        lines.append(
            "    speed_rpm  radial_load_N  weight  "
            + "  ".join(cfg.objectives)
            + "  margin_um  unloaded"
        )
        for j, c in enumerate(cfg.conditions):
            vals = "  ".join(f"{ev.per_condition[n][j]:.6g}" for n in cfg.objectives)
            lines.append(
                f"    {c.speed_rpm:9g}  {c.radial_load_N:13g}  {c.weight:6g}  {vals}  "
                f"{ev.margins_um[j]:9.3f}  {ev.results[j].ball_unloaded_in_groove}"
            )
    return "\n".join(lines)
