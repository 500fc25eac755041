"""Optuna studies over the groove geometry (the config's ``[optimise]`` table; README, "Groove
optimisation").

``run_optimisation(config, ...)`` is what ``groovewear optimise`` calls: it validates the
[optimise] table (:func:`parse_optimise`), opens or resumes the study, runs its workers until the
study holds ``n_trials`` trials, and writes the trials with the best design(s), re-evaluated at
every operating point, to netCDF, CSV and PNG plots.
"""

from groovewear.optimise._objective import (
    Evaluation,
    EvaluationError,
    clearance_margin_um,
    evaluate_design,
)
from groovewear.optimise._results import Report, best_trials, build_dataset
from groovewear.optimise._run import run_optimisation
from groovewear.optimise._space import (
    SAMPLERS,
    Condition,
    OptimiseConfig,
    SpaceParam,
    parse_optimise,
    scalar_outputs,
)
from groovewear.optimise._study import counted_trials, make_sampler, open_study, work

__all__ = [
    "SAMPLERS",
    "Condition",
    "Evaluation",
    "EvaluationError",
    "OptimiseConfig",
    "Report",
    "SpaceParam",
    "best_trials",
    "build_dataset",
    "clearance_margin_um",
    "counted_trials",
    "evaluate_design",
    "make_sampler",
    "open_study",
    "parse_optimise",
    "run_optimisation",
    "scalar_outputs",
    "work",
]
