"""The [optimise] table: search space, duty cycle, objectives and study settings.

Everything is checked here, before any trial runs: a bad table raises
:class:`sweeps.errors.ConfigError` with one line naming the key and the allowed values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
)

from groovewear.model.outputs import output_specs
from groovewear.sweeps.config import Config, as_config
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.outputs_guard import check_study_name
from groovewear.sweeps.tables import DESIGN_TABLES, DesignConfig

SAMPLERS: tuple[str, ...] = ("tpe", "nsga2", "gp", "cmaes", "random")
#: samplers that search a Pareto front (several objectives)
MULTI_OBJECTIVE_SAMPLERS: tuple[str, ...] = ("tpe", "nsga2", "random")
DIRECTIONS: tuple[str, ...] = ("minimize", "maximize")
#: operating keys that the duty cycle sets; they cannot be design variables
CONDITION_KEYS: tuple[str, ...] = ("speed_rpm", "radial_load_N", "duration_h", "weight")
OPTIMISE_KEYS: tuple[str, ...] = (
    "objective",
    "objectives",
    "direction",
    "directions",
    "n_trials",
    "sampler",
    "seed",
    "storage",
    "study",
    "drop_margin_um",
    "space",
    "conditions",
    "statistic",
)
SPACE_KEYS: tuple[str, ...] = ("low", "high", "log", "step", "choices")
#: [optimise] statistic: the objective's point value (the fitted parameters), or a statistic
#: of its duty-cycle sum over the damage law's parameter draws (docs/analysis.md 3)
STATISTICS: tuple[str, ...] = ("point", "median", "mean", "p95")
#: the fewest draws ([model] uncertainty_samples) a statistic other than "point" needs
MIN_STATISTIC_SAMPLES = 16


#: an objective computed by optimise itself rather than by the model: the smallest groove
#: clearance margin over the conditions (see optimise._objective), for a wear-vs-margin front
MARGIN_OBJECTIVE = "clearance_margin_um"


def objective_names() -> list[str]:
    """The allowed objectives: the model's scalar outputs and :data:`MARGIN_OBJECTIVE`."""
    return [*scalar_outputs(), MARGIN_OBJECTIVE]


def scalar_outputs() -> list[str]:
    """Names of the model's scalar floating-point outputs (the possible objectives)."""
    return [s.name for s in output_specs(profiles=False) if s.dims == () and s.dtype == "f8"]


@dataclass(frozen=True)
class SpaceParam:
    """One design variable of the search.

    Attributes
    ----------
    path : dotted config path, e.g. ``"groove.span_deg"``
    low, high : bounds (config units) for a numeric range, None for choices
    log : sample on a log scale
    step : grid step (config units), None for continuous
    choices : the values of a categorical variable, None for a range
    integer : the config key takes integers
    """

    path: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    integer: bool = False

    @property
    def name(self) -> str:
        """The Optuna parameter name: the dotted config path."""
        return self.path

    def distribution(self) -> BaseDistribution:
        if self.choices is not None:
            return CategoricalDistribution(self.choices)
        if self.integer:
            return IntDistribution(
                int(self.low), int(self.high), log=self.log, step=int(self.step or 1)
            )
        return FloatDistribution(self.low, self.high, log=self.log, step=self.step)


@dataclass(frozen=True)
class Condition:
    """One operating point of the duty cycle.

    Attributes
    ----------
    speed_rpm : inner ring speed [rpm]
    radial_load_N : radial load [N]
    duration_h : duration [h]; None keeps [operating] duration_h
    weight : weight of this point in the objective's sum [-], > 0
    """

    speed_rpm: float
    radial_load_N: float
    duration_h: float | None
    weight: float

    def values(self) -> dict[str, float]:
        """{config path: value} of this operating point (for :meth:`Config.apply`)."""
        out = {"operating.speed_rpm": self.speed_rpm, "operating.radial_load_N": self.radial_load_N}
        if self.duration_h is not None:
            out["operating.duration_h"] = self.duration_h
        return out


@dataclass(frozen=True)
class OptimiseConfig:
    """The validated [optimise] table.

    Attributes
    ----------
    objectives : output names; the objective is the weighted sum of each over the conditions
    directions : "minimize" or "maximize", one per objective
    n_trials : total trials of the study (all workers together) [-]
    sampler : one of :data:`SAMPLERS`
    seed : sampler seed [-]
    storage : storage URL or None (a journal file beside the outputs)
    study : study name
    drop_margin_um : the groove drop must exceed the ball's approach by this much [um]
    space : the design variables
    conditions : the duty cycle
    statistic : one of :data:`STATISTICS`: the objective is the point value's duty-cycle sum,
        or that statistic of the sum over the parameter draws
    """

    objectives: tuple[str, ...]
    directions: tuple[str, ...]
    n_trials: int
    sampler: str
    seed: int
    storage: str | None
    study: str
    drop_margin_um: float
    space: tuple[SpaceParam, ...]
    conditions: tuple[Condition, ...]
    statistic: str = "point"

    def distributions(self) -> dict[str, BaseDistribution]:
        return {p.name: p.distribution() for p in self.space}


def _fail(source: str, key: str, message: str) -> ConfigError:
    return ConfigError(f"{source}: {key}: {message}")


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def parse_optimise(config: Config | dict[str, Any], source: str | None = None) -> OptimiseConfig:
    """Validate the [optimise] table of a config (each condition and each bound of the space
    applied to the config once, :meth:`Config.apply`).

    Parameters
    ----------
    config : from :func:`sweeps.config.load_config` (a raw mapping is validated into one)
    source : the config file's name, for messages (default: the Config's)

    Returns
    -------
    OptimiseConfig

    Raises
    ------
    ConfigError
        With one line naming the key, what is wrong and the allowed values.
    """
    raw = as_config(config, source or "<config>")
    source = source or raw.source
    table = raw.get("optimise")
    if not isinstance(table, dict) or not table:
        raise ConfigError(f"{source}: [optimise]: table missing; the optimise command needs one")
    for key in table:
        if key not in OPTIMISE_KEYS:
            raise _fail(
                source, f"optimise.{key}", f"unknown key; allowed: {', '.join(OPTIMISE_KEYS)}"
            )

    objectives, directions = _parse_objectives(table, source)
    sampler = table.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise _fail(
            source,
            "optimise.sampler",
            f"unknown sampler {sampler!r}; allowed: {', '.join(SAMPLERS)}",
        )
    if len(objectives) > 1 and sampler not in MULTI_OBJECTIVE_SAMPLERS:
        raise _fail(
            source,
            "optimise.sampler",
            f"{sampler!r} searches one objective; with several objectives use one of "
            f"{', '.join(MULTI_OBJECTIVE_SAMPLERS)}",
        )
    n_trials = table.get("n_trials", 100)
    if not isinstance(n_trials, int) or isinstance(n_trials, bool) or n_trials < 1:
        raise _fail(source, "optimise.n_trials", f"must be an integer >= 1, got {n_trials!r}")
    seed = table.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _fail(source, "optimise.seed", f"must be an integer >= 0, got {seed!r}")
    storage = table.get("storage")
    if storage is not None and (not isinstance(storage, str) or not storage.strip()):
        raise _fail(source, "optimise.storage", "must be a database URL string")
    study = table.get("study", Path(source).stem if source != "<config>" else "groovewear")
    if not isinstance(study, str) or not study.strip():
        raise _fail(source, "optimise.study", f"must be a non-empty string, got {study!r}")
    if "study" in table:  # a name, not a path: results/<study>.nc stays in results/
        check_study_name(study, f"{source}: optimise.study =")
    margin = table.get("drop_margin_um", 2.0)
    if not _number(margin) or margin < 0:
        raise _fail(source, "optimise.drop_margin_um", f"must be a number >= 0, got {margin!r}")

    conditions = _parse_conditions(table.get("conditions"), raw, source)
    space = _parse_space(table.get("space"), raw, source)
    statistic = _parse_statistic(table.get("statistic", "point"), objectives, raw, source)
    return OptimiseConfig(
        objectives=objectives,
        directions=directions,
        n_trials=n_trials,
        sampler=sampler,
        seed=seed,
        storage=storage,
        study=study,
        drop_margin_um=float(margin),
        space=space,
        conditions=conditions,
        statistic=statistic,
    )


def _parse_statistic(value: Any, objectives: tuple[str, ...], raw: Config, source: str) -> str:
    """``[optimise] statistic``: a statistic over the parameter draws needs ``[model]
    uncertainty_samples`` >= :data:`MIN_STATISTIC_SAMPLES` and objectives that have draws."""
    from groovewear.model.outputs import BAND_OUTPUTS

    key = "optimise.statistic"
    if value not in STATISTICS:
        raise _fail(source, key, f"unknown statistic {value!r}; allowed: {', '.join(STATISTICS)}")
    if value == "point":
        return value
    samples = raw.design.model.draws
    if samples < MIN_STATISTIC_SAMPLES:
        raise _fail(
            source,
            key,
            f"{value!r} is over the parameter draws and needs [model] uncertainty_samples >= "
            f"{MIN_STATISTIC_SAMPLES} (got {samples})",
        )
    drawn = [n for n in scalar_outputs() if n in BAND_OUTPUTS]
    for name in objectives:
        if name not in drawn and name != MARGIN_OBJECTIVE:
            raise _fail(
                source,
                key,
                f"objective {name!r} has no parameter draws; with {value!r} use one of "
                f"{', '.join(drawn)}",
            )
    return value


def _parse_objectives(
    table: dict[str, Any], source: str
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    allowed = objective_names()
    if "objectives" in table:
        if "objective" in table or "direction" in table:
            raise _fail(
                source,
                "optimise.objectives",
                "give either objective/direction or objectives/directions, not both",
            )
        objectives = table["objectives"]
        if not isinstance(objectives, list) or not objectives:
            raise _fail(source, "optimise.objectives", "must be a non-empty list of output names")
        directions = table.get("directions", ["minimize"] * len(objectives))
        if not isinstance(directions, list) or len(directions) != len(objectives):
            raise _fail(
                source,
                "optimise.directions",
                f"must be a list of {len(objectives)} directions, one per objective",
            )
        key, dkey = "optimise.objectives", "optimise.directions"
    else:
        if "directions" in table:
            raise _fail(source, "optimise.directions", "goes with objectives = [...]")
        objectives = [table.get("objective", "wear_mass_mg")]
        directions = [table.get("direction", "minimize")]
        key, dkey = "optimise.objective", "optimise.direction"
    for name in objectives:
        if name not in allowed:
            raise _fail(
                source,
                key,
                f"unknown objective {name!r}; allowed: the scalar outputs {', '.join(allowed[:-1])}, "
                f"or {allowed[-1]}",
            )
    if len(set(objectives)) != len(objectives):
        raise _fail(source, key, f"objectives repeat: {objectives}")
    for d in directions:
        if d not in DIRECTIONS:
            raise _fail(source, dkey, f"unknown direction {d!r}; allowed: {', '.join(DIRECTIONS)}")
    return tuple(objectives), tuple(directions)


def _parse_conditions(value: Any, raw: Config, source: str) -> tuple[Condition, ...]:
    key = "optimise.conditions"
    if value is None or (isinstance(value, list) and not value):
        raise _fail(
            source,
            key,
            "empty: give at least one [[optimise.conditions]] table with speed_rpm, "
            "radial_load_N and weight",
        )
    if not isinstance(value, list) or not all(isinstance(c, dict) for c in value):
        raise _fail(source, key, "must be an array of tables ([[optimise.conditions]])")
    out = []
    for i, table in enumerate(value):
        where = f"{key}[{i}]"
        for k in table:
            if k not in CONDITION_KEYS:
                raise _fail(
                    source, f"{where}.{k}", f"unknown key; allowed: {', '.join(CONDITION_KEYS)}"
                )
        for k in ("speed_rpm", "radial_load_N"):
            if k not in table:
                raise _fail(source, f"{where}.{k}", "required key missing")
        for k, v in table.items():
            if not _number(v):
                raise _fail(source, f"{where}.{k}", f"must be a number, got {v!r}")
        weight = table.get("weight", 1.0)
        if weight <= 0:
            raise _fail(source, f"{where}.weight", f"must be > 0, got {weight!r}")
        cond = Condition(
            float(table["speed_rpm"]),
            float(table["radial_load_N"]),
            None if "duration_h" not in table else float(table["duration_h"]),
            float(weight),
        )
        try:  # the operating point must be a valid design too (positive load, ...)
            raw.apply(cond.values())
        except ConfigError as exc:
            detail = str(exc).removeprefix(f"{raw.source}: ")
            raise _fail(source, where, detail) from None
        out.append(cond)
    return tuple(out)


def _table_fields(table: str) -> dict[str, Any]:
    return DesignConfig.model_fields[table].annotation.model_fields


def _parse_space(value: Any, raw: Config, source: str) -> tuple[SpaceParam, ...]:
    key = "optimise.space"
    if not isinstance(value, dict) or not value:
        raise _fail(
            source,
            key,
            "empty: open at least one design key, e.g. [optimise.space.groove] "
            "span_deg = {low = 12, high = 36}",
        )
    out = []
    for table, keys in value.items():
        if table not in DESIGN_TABLES:
            raise _fail(
                source, f"{key}.{table}", f"unknown table; allowed: {', '.join(DESIGN_TABLES)}"
            )
        if not isinstance(keys, dict) or not keys:
            raise _fail(source, f"{key}.{table}", "must be a table of design keys")
        fields = _table_fields(table)
        for name, spec in keys.items():
            path = f"{table}.{name}"
            where = f"{key}.{path}"
            if name not in fields:
                raise _fail(
                    source,
                    where,
                    f"unknown parameter path {path!r}; allowed in [{table}]: {', '.join(fields)}",
                )
            if table == "operating" and name in ("speed_rpm", "radial_load_N", "duration_h"):
                raise _fail(
                    source, where, "set by [[optimise.conditions]]; it cannot be a design variable"
                )
            out.append(_parse_param(path, spec, fields[name].annotation, raw, source, where))
    return tuple(out)


def _parse_param(
    path: str, spec: Any, annotation: Any, raw: Config, source: str, where: str
) -> SpaceParam:
    if not isinstance(spec, dict):
        raise _fail(source, where, "must be a table {low, high, log?, step?} or {choices = [...]}")
    for k in spec:
        if k not in SPACE_KEYS:
            raise _fail(source, f"{where}.{k}", f"unknown key; allowed: {', '.join(SPACE_KEYS)}")
    integer = annotation is int
    if "choices" in spec:
        if set(spec) != {"choices"}:
            raise _fail(source, where, "choices cannot be combined with low, high, log or step")
        choices = spec["choices"]
        if not isinstance(choices, list) or not choices:
            raise _fail(source, f"{where}.choices", "must be a non-empty list")
        for c in choices:
            _check_value(path, c, raw, source, f"{where}.choices")
        return SpaceParam(path, choices=tuple(choices))
    for k in ("low", "high"):
        if k not in spec:
            raise _fail(source, f"{where}.{k}", "required key missing (or give choices = [...])")
        if not _number(spec[k]):
            raise _fail(source, f"{where}.{k}", f"must be a number, got {spec[k]!r}")
        if integer and not isinstance(spec[k], int):
            raise _fail(source, f"{where}.{k}", f"must be an integer, got {spec[k]!r}")
    low, high = spec["low"], spec["high"]
    if low > high:
        raise _fail(source, where, f"`low <= high` must hold, but got (low={low}, high={high})")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise _fail(source, f"{where}.log", f"must be true or false, got {log!r}")
    if log and low <= 0:
        raise _fail(source, f"{where}.log", f"a log scale needs low > 0, got low={low}")
    step = spec.get("step")
    if step is not None:
        if not _number(step) or step <= 0:
            raise _fail(source, f"{where}.step", f"must be a number > 0, got {step!r}")
        if log:
            raise _fail(source, f"{where}.step", "cannot be combined with log = true")
    _check_value(path, low, raw, source, f"{where}.low")
    _check_value(path, high, raw, source, f"{where}.high")
    return SpaceParam(
        path, float(low), float(high), log=log, step=None if step is None else float(step),
        integer=integer,
    )  # fmt: skip


def _check_value(path: str, value: Any, raw: Config, source: str, where: str) -> None:
    """The design at this value must validate (inside the key's allowed range)."""
    try:
        raw.apply({path: value})
    except ConfigError as exc:
        detail = str(exc).removeprefix(f"{raw.source}: ")
        raise _fail(source, where, f"{value!r} is not an allowed design value ({detail})") from None


def suggest(trial: optuna.Trial, space: tuple[SpaceParam, ...]) -> dict[str, Any]:
    """Ask the trial for one value per design variable; returns {path: value}."""
    out: dict[str, Any] = {}
    for p in space:
        dist = p.distribution()
        if isinstance(dist, CategoricalDistribution):
            out[p.path] = trial.suggest_categorical(p.name, list(dist.choices))
        elif isinstance(dist, IntDistribution):
            out[p.path] = trial.suggest_int(
                p.name, dist.low, dist.high, step=dist.step, log=dist.log
            )
        else:
            out[p.path] = trial.suggest_float(
                p.name, dist.low, dist.high, step=dist.step, log=dist.log
            )
    return out
