"""The damage laws' registry (docs/model.md 11, "The laws' registry"): each law declared once.

A :class:`Law` names its ``[model] damage_law`` value, the docs section that defines it, its
parameters (:class:`LawParameter`: the ``[model]`` key, symbol, units, the config's allowed range,
the calibration's bounds and the fit coordinate, ln or plain or 1/x), its shipped parameter set and
covariance (``model.parameter_sets``), whether it removes material at the impacts (the impact
coefficient b) and where its functions live. Every consumer reads it: the config's allowed laws
and law keys (``sweeps.tables``), the ``Numerics`` defaults, the calibration (which keys are fitted,
in which coordinates, within which bounds, from which starts), the uncertainty draws, the
``calibrate`` / ``validate`` commands and the docs' table (tests/test_model_laws.py).

Its own module so that it imports nothing but the parameter sets: ``model.parameters`` (hence the
config and the command line) reads it without numpy, scipy or the lattice, and the calibration
and the uncertainty draws share it instead of the draws reaching into the calibration's private
bounds (the import cycle wear -> uncertainty -> calibration -> wear it replaces). The functions
of a law (the law itself, its calibration arithmetic, its starting points) are named by
``"module:function"`` and imported when first used, so that no module here imports ``damage``
or ``calibration``.

Adding a law: write its function ``law(field, cycles, numerics) -> damage.Removal`` (and, for a
surface law, ``predict(values, surface_test) -> wear mass``) in its module; add its parameter
set (and covariance) to ``model.parameter_sets``; register a :class:`Law` in :data:`LAWS`; add its
row to the table of docs/model.md 11. A parameter with a new ``[model]`` key also needs its
``Numerics`` field and ``ModelTable`` line (type and default from here: :func:`default`,
``sweeps.tables.law_field``), which the registry's tests check.
"""

from __future__ import annotations

import functools
import importlib
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Literal

from groovewear.model.parameter_sets import (
    PAPER_A_FATIGUE,
    PAPER_A_RATE_IMPACT,
    PAPER_A_RATE_IMPACT_COVARIANCE,
    PAPER_A_RATE_IMPACT_MARCHED,
    PAPER_A_RATE_IMPACT_MARCHED_COVARIANCE,
    PAPER_A_WEIBULL,
    PAPER_A_WEIBULL_COVARIANCE,
    PAPER_A_WEIBULL_MARCHED,
    PAPER_A_WEIBULL_MARCHED_COVARIANCE,
)

__all__ = [
    "DEFAULT_LAW",
    "LAWS",
    "Law",
    "LawParameter",
    "LawView",
    "default",
    "get",
    "impact_default",
    "names",
    "parameter",
]

Scale = Literal["linear", "log", "inverse"]
#: prefix of a fit coordinate's name by its scale: ``ln_rate_coefficient``, ``inv_fatigue_exponent``
_PREFIX = {"linear": "", "log": "ln_", "inverse": "inv_"}


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a damage law.

    Attributes
    ----------
    key : the ``[model]`` key, also the ``model.parameters.Numerics`` field
    symbol : its symbol in docs/model.md 11 (``a``, ``m``, ``N_0``)
    units : its units (``1/pass``, ``1``, ``1/J``)
    long_name : the readable name of the config key (datasets' ``long_name``)
    fit_bounds : (lower, upper) in the fit coordinate: the calibration's bounds, which the
        uncertainty draws are truncated to (infinite: the fit has none)
    scale : the fit coordinate: ``"log"`` ln(value), ``"inverse"`` 1/value, ``"linear"`` the value
    valid : (lower, upper) the config accepts; the lower bound excluded unless ``lower_included``,
        the upper included (infinite: none)
    lower_included : the config accepts the lower bound itself
    allow_inf : the config accepts inf (``fatigue_exponent``: paper A's static criterion)
    """

    key: str
    symbol: str
    units: str
    long_name: str
    fit_bounds: tuple[float, float]
    scale: Scale = "linear"
    valid: tuple[float, float] = (0.0, math.inf)
    lower_included: bool = False
    allow_inf: bool = False

    @property
    def coordinate(self) -> str:
        """The fit coordinate's name: ``ln_<key>``, ``inv_<key>`` or the key."""
        return _PREFIX[self.scale] + self.key

    @property
    def log(self) -> bool:
        """Whether the fit coordinate is the log of the value."""
        return self.scale == "log"

    def to_fit(self, value: float) -> float:
        """The value in the fit coordinate (ln 0 = -inf, 1/inf = 0)."""
        value = float(value)
        if self.scale == "log":
            return math.log(value) if value > 0 else -math.inf
        if self.scale == "inverse":
            return 1.0 / value if value != 0 else math.inf
        return value

    def from_fit(self, x: float) -> float:
        """The value of a fit coordinate."""
        x = float(x)
        if self.scale == "log":
            return math.exp(x)
        if self.scale == "inverse":
            return 1.0 / x if x != 0 else math.inf
        return x

    def value_per_fit(self, value: float) -> float:
        """|d value / d fit coordinate| at ``value``: the delta method's factor from a fit
        coordinate's standard error to the value's."""
        if self.scale == "log":
            return abs(value)
        if self.scale == "inverse":
            return value * value
        return 1.0


@dataclass(frozen=True)
class Law:
    """A damage law of docs/model.md 11.

    Attributes
    ----------
    name : its ``[model] damage_law`` value
    section : the section of docs/model.md that defines it
    summary : one line on what it is
    parameters : the parameters the calibration fits (F_b is held for every law), in fit order
    parameter_set : its shipped values by key (``model.parameter_sets``), with ``source``
    covariance : its shipped fit covariance (``coordinates``, ``covariance``, ``dof``), or None
        (no draws: ``uncertainty_samples`` needs one)
    uses_impact : it removes b N E_end at each end edge (``impact_coefficient`` among its keys)
    surface : it acts on the surface columns and is fitted by least squares on them
        (``calibration.fit_surface_tests``); else it has a fit of its own (``fit``)
    function : ``"module:function"`` of the law, ``(field, cycles, numerics) -> Removal``
    predict : surface laws: ``"module:function"``, ``(values, SurfaceTest) -> wear mass [kg]``
        in the order of ``parameters``
    starts : surface laws: ``"module:function"``, ``(data, measured, held) -> [fit coordinates]``
        the fit's starting points; None: the parameter set's values
    fit : other laws: ``"module:function"``, ``(base, tests, measured, leave_one_out) -> LawFit``
    draws : ``"module:function"`` of the law for K parameter sets at once, ``(field, cycles,
        *values)`` with one (K,) array per parameter; None: the law once per draw
    needs_durations : keys that only tests at several durations identify: held at the
        configured value when the tests share one duration
    held : keys the calibration always holds at the configured value, because the tests'
        forces cannot identify them (rate-impact's m: under contacts truncated at the ring's
        hardness most exposed particles carry the same capped force, docs/model.md 16.2, so
        a and m enter the fit only as a (H A_p / F_b)^m)
    """

    name: str
    section: str
    summary: str
    parameters: tuple[LawParameter, ...]
    parameter_set: Mapping[str, Any]
    covariance: Mapping[str, Any] | None
    uses_impact: bool
    surface: bool
    function: str
    predict: str | None = None
    starts: str | None = None
    fit: str | None = None
    draws: str | None = None
    needs_durations: tuple[str, ...] = ()
    held: tuple[str, ...] = ()
    marched_set: Mapping[str, Any] | None = None
    marched_covariance: Mapping[str, Any] | None = None

    @property
    def keys(self) -> tuple[str, ...]:
        """The fitted ``[model]`` keys, in fit order."""
        return tuple(p.key for p in self.parameters)

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The fit coordinates' names, the axes of the covariance."""
        return tuple(p.coordinate for p in self.parameters)

    @property
    def log(self) -> tuple[bool, ...]:
        """Whether each fit coordinate is the log of its key's value."""
        return tuple(p.log for p in self.parameters)

    @property
    def bounds(self) -> tuple[list[float], list[float]]:
        """(lower, upper) of the fit coordinates: the calibration's bounds."""
        return [p.fit_bounds[0] for p in self.parameters], [
            p.fit_bounds[1] for p in self.parameters
        ]

    def default(self, key: str) -> float:
        """The shipped value of one of its keys."""
        return float(self.parameter_set[key])

    def shipped_covariance(self, marched: bool = False) -> Mapping[str, Any] | None:
        """Its shipped fit covariance, of the refit through the march with ``marched`` where it
        has one (docs/model.md 13, 17.4)."""
        if marched and self.marched_covariance is not None:
            return self.marched_covariance
        return self.covariance

    def values(self, numerics: Any) -> tuple[float, ...]:
        """Its parameters' values in ``numerics`` (a key left None takes the law's shipped
        value: ``impact_coefficient``)."""
        out = []
        for p in self.parameters:
            v = getattr(numerics, p.key)
            out.append(self.default(p.key) if v is None else float(v))
        return tuple(out)

    def to_fit(self, values: Any) -> list[float]:
        """Values (in the order of ``parameters``) -> fit coordinates."""
        return [p.to_fit(v) for p, v in zip(self.parameters, values, strict=True)]

    def from_fit(self, theta: Any) -> list[float]:
        """Fit coordinates -> values."""
        return [p.from_fit(x) for p, x in zip(self.parameters, theta, strict=True)]

    def resolve(self, role: str) -> Callable[..., Any]:
        """The function named by ``role`` (``"function"``, ``"predict"``, ``"starts"``,
        ``"fit"``, ``"draws"``), imported on first use."""
        target = getattr(self, role)
        if target is None:
            raise ValueError(f"damage law {self.name!r}: has no {role} function")
        return _function(target)


@functools.cache
def _function(target: str) -> Callable[..., Any]:
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


# ---------------------------------------------------------------------------------------------
# the laws

#: b, shared by the laws that remove material at the impacts (docs/model.md 11.1)
IMPACT_COEFFICIENT = LawParameter(
    "impact_coefficient",
    "b",
    "1/J",
    "impact removal coefficient b (particles per joule)",
    fit_bounds=(-40.0, 20.0),
    scale="log",
    lower_included=True,
)

_DAMAGE = "groovewear.model.damage"
_FITS = "groovewear.model.surface_fits"

#: ``[model] damage_law`` -> its declaration (the order is the docs' and the commands')
LAWS: dict[str, Law] = {
    "rate-impact": Law(
        name="rate-impact",
        section="11.1",
        summary="Miner accumulation on exposed particles plus impact energy",
        parameters=(
            LawParameter(
                "rate_coefficient",
                "a",
                "1/pass",
                "rate-impact removal coefficient a (layers per pass at F_b)",
                fit_bounds=(-80.0, 10.0),
                scale="log",
            ),
            LawParameter(
                "rate_exponent",
                "m",
                "1",
                "rate-impact force exponent m",
                fit_bounds=(0.05, 30.0),
                valid=(0.0, 50.0),
            ),
            IMPACT_COEFFICIENT,
        ),
        parameter_set=PAPER_A_RATE_IMPACT,
        covariance=PAPER_A_RATE_IMPACT_COVARIANCE,
        uses_impact=True,
        surface=True,
        function=f"{_DAMAGE}:rate_impact",
        predict=f"{_FITS}:predict_rate_impact",
        starts=f"{_FITS}:rate_impact_starts",
        draws=f"{_DAMAGE}:rate_impact_draws",
        held=("rate_exponent",),
        marched_set=PAPER_A_RATE_IMPACT_MARCHED,
        marched_covariance=PAPER_A_RATE_IMPACT_MARCHED_COVARIANCE,
    ),
    "weibull": Law(
        name="weibull",
        section="11.2",
        summary="probabilistic failure of exposed particles, renewed layer after layer",
        parameters=(
            LawParameter(
                "weibull_n0",
                "N_0",
                "pass",
                "weibull characteristic life N_0 at F_b",
                fit_bounds=(-10.0, 80.0),
                scale="log",
            ),
            # beta >= 1: a wear-out life (rising hazard), as fatigue is; beta = 1 is
            # rate-impact's Poisson limit
            LawParameter(
                "weibull_beta",
                "beta",
                "1",
                "weibull shape beta",
                fit_bounds=(1.0, 10.0),
                valid=(0.0, 20.0),
            ),
            LawParameter(
                "weibull_exponent",
                "m_w",
                "1",
                "weibull force exponent m_w",
                fit_bounds=(0.05, 30.0),
                valid=(0.0, 50.0),
            ),
            IMPACT_COEFFICIENT,
        ),
        parameter_set=PAPER_A_WEIBULL,
        covariance=PAPER_A_WEIBULL_COVARIANCE,
        uses_impact=True,
        surface=True,
        function=f"{_DAMAGE}:weibull",
        predict=f"{_FITS}:predict_weibull",
        starts=f"{_FITS}:weibull_starts",
        needs_durations=("weibull_beta",),
        marched_set=PAPER_A_WEIBULL_MARCHED,
        marched_covariance=PAPER_A_WEIBULL_MARCHED_COVARIANCE,
    ),
    "threshold": Law(
        name="threshold",
        section="11.3",
        summary="paper A's bond criterion with a fatigue threshold",
        parameters=(
            # the fit (threshold_fit.calibrate) is a Nelder-Mead without bounds
            LawParameter(
                "fatigue_n0",
                "N_0",
                "pass",
                "fatigue reference cycles",
                fit_bounds=(-math.inf, math.inf),
                scale="log",
                valid=(0.0, 1e30),
            ),
            LawParameter(
                "fatigue_exponent",
                "k_b",
                "1",
                "fatigue exponent",
                fit_bounds=(0.0, math.inf),
                scale="inverse",
                allow_inf=True,
            ),
        ),
        parameter_set=PAPER_A_FATIGUE,
        covariance=None,
        uses_impact=False,
        surface=False,
        function=f"{_DAMAGE}:threshold",
        fit="groovewear.model.threshold_fit:fit_threshold",
    ),
}

#: the default ``[model] damage_law`` (docs/model.md 11.1)
DEFAULT_LAW = "rate-impact"


def names() -> tuple[str, ...]:
    """The registered law names, in registration order."""
    return tuple(LAWS)


def get(name: str) -> Law:
    """The law registered as ``name``; ValueError naming the registered ones otherwise."""
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(
            f"damage law {name!r}: not a registered law; allowed: {', '.join(LAWS)}"
        ) from None


class LawView(Mapping):
    """A read-only mapping law name -> ``what(law)`` over the registry, read at each lookup (so
    that a consumer's table, ``damage.LAWS``, ``calibration.LAW_PARAMETERS``, never holds a copy
    of it)."""

    def __init__(self, what: Callable[[Law], Any]):
        self._what = what

    def __getitem__(self, name: str) -> Any:
        if name not in LAWS:
            raise KeyError(name)
        return self._what(LAWS[name])

    def __iter__(self) -> Iterator[str]:
        return iter(LAWS)

    def __len__(self) -> int:
        return len(LAWS)


def _declarations() -> Iterator[tuple[Law, LawParameter]]:
    for law in LAWS.values():
        for p in law.parameters:
            yield law, p


def parameter(key: str) -> LawParameter:
    """The declaration of a law parameter by its ``[model]`` key (a key shared by several laws,
    ``impact_coefficient``, is one declaration)."""
    for _, p in _declarations():
        if p.key == key:
            return p
    raise KeyError(f"{key!r}: not a parameter of any registered damage law")


def parameter_keys() -> tuple[str, ...]:
    """Every law parameter's ``[model]`` key, once each, in registration order."""
    return tuple(dict.fromkeys(p.key for _, p in _declarations()))


def default(key: str) -> float:
    """The shipped value of a law parameter: that of the first law that declares it."""
    for law, p in _declarations():
        if p.key == key:
            return law.default(key)
    raise KeyError(f"{key!r}: not a parameter of any registered damage law")


def impact_default(name: str) -> float:
    """b when the config leaves ``impact_coefficient`` out: the law's shipped value; for a law
    without impacts (or an unknown name) the default law's, the value configs have always
    stored for it."""
    law = LAWS.get(name)
    if law is None or not law.uses_impact:
        law = LAWS[DEFAULT_LAW]
    return law.default("impact_coefficient")
