"""Optuna studies over the groove geometry (the config's ``[optimise]`` table; README, "Groove
optimisation").

The public API::

    from groovewear.optimise import run_optimisation
    report = run_optimisation("configs/optimise-groove.toml", n_trials=50)
    report.best, report.evaluations, report.paths

:func:`run_optimisation` is what ``groovewear optimise`` calls: it loads the config once
(:func:`groovewear.sweeps.config.load_config`), validates the [optimise] table
(:func:`parse_optimise`), opens or resumes the study, runs its workers until the study holds
``n_trials`` trials, and writes the trials with the best design(s), re-evaluated at every
operating point, to netCDF, CSV and PNG plots. :func:`open_study` and :func:`best_trials` read a
study back; :func:`evaluate_design` evaluates one design over the duty cycle.
"""

from groovewear.optimise._objective import (
    Evaluation,
    EvaluationError,
    clearance_margin_um,
    evaluate_design,
)
from groovewear.optimise._results import Report, best_trials
from groovewear.optimise._run import run_optimisation
from groovewear.optimise._space import (
    SAMPLERS,
    Condition,
    OptimiseConfig,
    SpaceParam,
    parse_optimise,
    scalar_outputs,
)
from groovewear.optimise._study import open_study, work

__all__ = [
    "SAMPLERS",
    "Condition",
    "Evaluation",
    "EvaluationError",
    "OptimiseConfig",
    "Report",
    "SpaceParam",
    "best_trials",
    "clearance_margin_um",
    "evaluate_design",
    "open_study",
    "parse_optimise",
    "run_optimisation",
    "scalar_outputs",
    "work",
]
