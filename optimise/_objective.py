"""The objective over a duty cycle and the constraints of a groove design.

A design is evaluated at every operating point of ``[[optimise.conditions]]``; each objective is
the weighted sum of one scalar model output over those points. Two constraints, in Optuna's
convention (a value <= 0 is feasible):

- ``geometry``: 1 when the design is infeasible at any point (model status "infeasible": width
  at or above the ball diameter, the ball reaching the recess floor), else 0;
- ``unloaded``: ``drop_margin_um - min_c margin_c``, where ``margin_c`` is the groove's clearance
  margin at point c: the drop Delta minus the largest approach ``delta_r cos(psi) - Pd/2`` of a
  ball inside the groove (docs/model.md section 3). The ball is unloaded in the groove exactly
  when the margin is >= 0, so the constraint is continuous in the design and feasible only when
  the ball leaves the inner ring with ``drop_margin_um`` to spare at every point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from groovewear.model.outputs import WearResult
from groovewear.model.parameters import Params
from groovewear.optimise._space import MARGIN_OBJECTIVE, Condition, OptimiseConfig
from groovewear.sweeps.config import Config
from groovewear.sweeps.errors import ConfigError, RunError
from groovewear.sweeps.evaluators import EVALUATORS, Evaluator, get_evaluator


class EvaluationError(RunError):
    """The model failed (status "error") at an operating point: the trial fails."""


def evaluator_for(config: Config) -> Evaluator:
    """The evaluator of ``[model] fidelity`` (sweeps.evaluators), if optimise supports it.

    Raises
    ------
    ConfigError
        A fidelity whose results do not carry what the constraints need (the DEM's).
    """
    evaluator = get_evaluator(config.fidelity)
    if not evaluator.optimise:
        allowed = ", ".join(n for n in EVALUATORS if get_evaluator(n).optimise)
        raise ConfigError(
            f"{config.source}: model.fidelity: {config.fidelity!r} is not supported by "
            f"optimise; allowed: {allowed}"
        )
    return evaluator


def clearance_margin_um(params: Params, fidelity: str) -> float:
    """The groove's clearance margin at one operating point [um]: drop minus the largest
    approach of a ball inside the groove (>= 0: the ball is unloaded in the groove), the model's
    ``groove_clearance_margin_um`` output. NaN when the geometry is infeasible."""
    (result,) = get_evaluator(fidelity).evaluate_batch([params])
    return float(result.groove_clearance_margin_um)


@dataclass
class Evaluation:
    """One design over the duty cycle.

    Attributes
    ----------
    values : {path: value} of the design variables
    objectives : weighted sums, one per objective (NaN when infeasible)
    per_condition : {objective: [value at each condition]}
    margins_um : clearance margin at each condition [um]
    results : the model's results, one per condition
    geometry_violation : 1.0 if infeasible at any condition, else 0.0
    unloaded_violation : drop_margin_um - min margin [um] (<= 0 feasible)
    """

    values: dict[str, Any]
    objectives: list[float]
    per_condition: dict[str, list[float]]
    margins_um: list[float]
    results: list[WearResult] = field(repr=False)
    geometry_violation: float
    unloaded_violation: float
    status: list[str]

    @property
    def feasible(self) -> bool:
        return self.geometry_violation <= 0.0 and self.unloaded_violation <= 0.0

    @property
    def constraints(self) -> dict[str, float]:
        return {"geometry": self.geometry_violation, "unloaded": self.unloaded_violation}


def drawn_statistic(statistic: str, weights: np.ndarray, draws: Sequence[np.ndarray]) -> float:
    """``[optimise] statistic`` of the duty-cycle sum over the parameter draws: each draw's
    weighted sum over the conditions (the same K draws at every condition), then its median,
    mean or 95 % quantile (docs/analysis.md 3; a quantile of a sum is not a sum of quantiles)."""
    sums = weights @ np.array(draws, dtype=float)  # (K,)
    if statistic == "median":
        return float(np.median(sums))
    if statistic == "mean":
        return float(np.mean(sums))
    if statistic == "p95":
        return float(np.quantile(sums, 0.95))
    raise ValueError(f"statistic {statistic!r}: not a statistic over the draws")


def condition_params(
    config: Config, values: dict[str, Any], conditions: Sequence[Condition]
) -> list[Params]:
    """Params of one design at every operating point of the duty cycle.

    The design is validated once (:meth:`Config.apply`); the operating points were validated on
    the config by :func:`optimise._space.parse_optimise`, and no rule ties [operating] to another
    table, so each is set on the validated design without validating again."""
    design = config.apply(values)
    return [design.apply_checked(c.values()).params for c in conditions]


def evaluate_design(
    config: Config,
    values: dict[str, Any],
    cfg: OptimiseConfig,
    evaluator: Evaluator | None = None,
) -> Evaluation:
    """Evaluate a design at every condition; objectives, margins and constraints.

    Parameters
    ----------
    config : the loaded config (design tables and [optimise])
    values : {config path: value} of the design variables (config units: deg, mm)
    cfg : the validated [optimise] table
    evaluator : the evaluator (default: [model] fidelity's, :func:`evaluator_for`)

    Returns
    -------
    Evaluation : objectives (weighted sums, output units), margins [um], constraints

    Raises
    ------
    ConfigError
        A value outside its key's range.
    EvaluationError
        The model reports status "error" at some condition.
    """
    if evaluator is None:
        evaluator = evaluator_for(config)
    points = condition_params(config, values, cfg.conditions)
    results = evaluator.evaluate_batch(points)
    status = [r.status for r in results]
    for r, c in zip(results, cfg.conditions, strict=True):
        if r.status == "error":
            raise EvaluationError(
                f"model error at speed_rpm={c.speed_rpm:g}, radial_load_N={c.radial_load_N:g}: "
                f"{r.message}"
            )
    infeasible = any(s != "ok" for s in status)
    weights = np.array([c.weight for c in cfg.conditions])
    if infeasible:
        margins = [math.nan] * len(points)
    else:
        margins = [float(r.groove_clearance_margin_um) for r in results]
    per_condition = {
        name: list(margins)
        if name == MARGIN_OBJECTIVE
        else [float(getattr(r, name)) for r in results]
        for name in cfg.objectives
    }
    if infeasible:
        objectives = [math.nan] * len(cfg.objectives)
        unloaded = 1.0
    else:
        # outputs: the weighted sum over the duty cycle; the margin: its smallest value
        objectives = [
            min(per_condition[n])
            if n == MARGIN_OBJECTIVE
            else drawn_statistic(cfg.statistic, weights, [r.draws[n] for r in results])
            if cfg.statistic != "point"
            else float(weights @ np.array(per_condition[n]))
            for n in cfg.objectives
        ]
        # the ball must be unloaded in the groove at every condition, with the margin
        worst = min(margins)
        unloaded = cfg.drop_margin_um - worst if math.isfinite(worst) else -math.inf
        if not all(r.ball_unloaded_in_groove for r in results):
            unloaded = max(unloaded, 1e-9)  # the model's own verdict wins
        unloaded = max(unloaded, -1e6)  # finite for Optuna's storage
    return Evaluation(
        values=values,
        objectives=objectives,
        per_condition=per_condition,
        margins_um=margins,
        results=results,
        geometry_violation=1.0 if infeasible else 0.0,
        unloaded_violation=float(unloaded),
        status=status,
    )
