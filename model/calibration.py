"""Calibration of the damage laws on wear tests (docs/model.md 13): least squares on log wear
mass with F_b held, standard errors from the fit's covariance, leave-one-out predictions.

Each test's force field is computed once (tests that differ only in duration share one); a
surface law's wear is then its arithmetic on the field's surface columns (:class:`SurfaceTest`,
:func:`predict`), or with ``geometry_evolution`` the march of docs/model.md 17 on the field
(:class:`MarchedTest`). The threshold law's own fit (a smoothed count, Nelder-Mead) is in
``model.threshold_fit``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from dataclasses import field as dataclass_field
from typing import Any

import numpy as np

from groovewear.model import laws
from groovewear.model.bonds import impact_coefficient_factor
from groovewear.model.parameters import Params
from groovewear.model.wear import ForceField, force_field


@dataclass(frozen=True)
class WearTest:
    """One wear test: operating point and measured wear.

    Attributes
    ----------
    name : label of the test
    radial_load : Fr [N]
    speed : inner ring speed [rpm]
    duration : test duration [s]
    wear_mass : measured wear mass [kg]
    ring_mass : outer ring mass before the test [kg] (NaN if unknown)
    """

    name: str
    radial_load: float
    speed: float
    duration: float
    wear_mass: float
    ring_mass: float = math.nan


def rms_log_error(predicted: np.ndarray, measured: np.ndarray) -> float:
    """Root mean square of ln(predicted / measured), the misfit every fit minimises [-]."""
    return float(np.sqrt(np.mean(np.log(np.maximum(predicted, 1e-300) / measured) ** 2)))


def test_params(base: Params, test: WearTest) -> Params:
    """The base parameters at a test's operating point."""
    return base.with_(
        operating={"radial_load": test.radial_load, "speed": test.speed, "duration": test.duration}
    )


def fields_of_tests(base: Params, tests: Sequence[WearTest]) -> list[ForceField]:
    """The force field of every test; tests that differ only in duration share one."""
    by_point: dict[tuple[float, float], ForceField] = {}
    out = []
    for test in tests:
        key = (test.radial_load, test.speed)
        if key not in by_point:
            field = force_field(test_params(base, test))
            if not field.feasible:
                raise ValueError(f"test {test.name}: design is infeasible: {field.outcome.message}")
            by_point[key] = field
        out.append(by_point[key])
    return out


# ---------------------------------------------------------------------------------------------
# every damage law: least squares on log wear, standard errors, leave-one-out (docs/model.md 13)

#: The ``[model]`` keys each law's calibration fits (F_b is held for every law): the registry's
#: ``Law.keys``.
LAW_PARAMETERS: Mapping[str, tuple[str, ...]] = laws.LawView(lambda law: law.keys)


@dataclass(frozen=True)
class SurfaceTest:
    """What the surface laws need of one test: its surface columns and passes.

    Attributes
    ----------
    force, weight : layer-1 peak force [N] and ring particles of every surface column
    impact_energy : entry plus exit impact energy per pass [J]
    cycles : passes in the test's duration [-]
    particle_mass : m_p [kg]
    F_b : bond strength [N]
    """

    force: np.ndarray
    weight: np.ndarray
    impact_energy: float
    cycles: float
    particle_mass: float
    F_b: float


@dataclass(frozen=True)
class MarchedTest(SurfaceTest):
    """A test whose wear is predicted through the march of the worn geometry (docs/model.md
    17, ``[model] geometry_evolution = true``): every prediction runs ``evolution.march`` on
    the test's force field with the law's values (docs/model.md 17.4, the refit). Its
    :class:`SurfaceTest` fields are the fixed geometry's (the fit's start).

    Attributes
    ----------
    field : the test's force field (``geometry_evolution`` on)
    duration : the test's duration [s]
    """

    field: Any = None
    duration: float = 0.0
    _memo: dict = dataclass_field(default_factory=dict, repr=False, compare=False)

    @property
    def fixed(self) -> SurfaceTest:
        """The same test on the fixed geometry."""
        return SurfaceTest(**{f.name: getattr(self, f.name) for f in fields(SurfaceTest)})

    def predict(self, law: str, values: Sequence[float]) -> float:
        """Wear mass [kg] after the march with ``law``'s parameters ``values`` (in the order of
        :data:`LAW_PARAMETERS`), memoised by the values."""
        from groovewear.model import evolution

        key = (law, tuple(float(v) for v in values))
        if key not in self._memo:
            ff = self.field
            numerics = dict(zip(laws.get(law).keys, key[1], strict=True))
            numerics["damage_law"] = law
            surface = None if ff.surface is None else replace(ff.surface, _cache={})
            run = replace(ff, params=ff.params.with_(numerics=numerics), surface=surface)
            self._memo[key] = evolution.march(run, [self.duration])[0].wear_mass_mg * 1e-6
        return self._memo[key]


def surface_tests(base: Params, tests: Sequence[WearTest]) -> list[SurfaceTest]:
    """The surface columns of every test (tests that differ only in duration share a force
    field), for :func:`predict`; with ``geometry_evolution`` each a :class:`MarchedTest`."""
    out = []
    surface_base = base.with_(numerics={"damage_law": "rate-impact"})  # any surface law
    marched = base.numerics.geometry_evolution
    for test, ff in zip(tests, fields_of_tests(surface_base, tests), strict=True):
        cols = ff.surface
        extra = {"field": ff, "duration": test.duration} if marched else {}
        out.append(
            (MarchedTest if marched else SurfaceTest)(
                force=cols.force,
                weight=cols.weight,
                # the laws scale b with the ring's hardness (docs/model.md 16.4): the fit's b
                # is the 45-steel b_ref whatever the tests' ring
                impact_energy=float(cols.impact_energy.sum())
                * impact_coefficient_factor(ff.params.ring),
                cycles=ff.pass_frequency * test.duration,
                particle_mass=ff.particle_mass,
                F_b=ff.F_b,
                **extra,
            )
        )
    return out


def predict(law: str, values: Sequence[float], test: SurfaceTest) -> float:
    """Wear mass [kg] of one test by a surface law with its parameters in the order of
    :data:`LAW_PARAMETERS` (the arithmetic of model.damage, summed over the columns: the law's
    registered ``predict``)."""
    spec = laws.get(law)
    if not spec.surface:
        raise ValueError(f"law {law!r}: not a surface law")
    if test.cycles < 1.0:
        return 0.0
    if isinstance(test, MarchedTest):
        return test.predict(law, values)
    return spec.resolve("predict")(values, test)


@dataclass(frozen=True)
class LawFit:
    """A damage law's parameters fitted to wear tests, with the fit's quality.

    Attributes
    ----------
    law : the damage law
    names : the fitted ``[model]`` keys
    values : fitted values, in the order of ``names``
    std : their standard errors (delta method through the fit's coordinates) [same units]
    correlation : correlation matrix of the fitted parameters [-]
    predicted, measured : wear mass per test [kg]
    loo_predicted : each test's wear predicted by the fit to the other tests [kg]
    rms_log_error : root mean square of ln(predicted / measured) [-]
    starts : (values, misfit) of the optimum from each starting point, best first
    bond_strength : F_b, held [N]
    held : keys of ``names`` held at their configured value (zero standard error)
    """

    law: str
    names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray
    cycles: np.ndarray
    loo_predicted: np.ndarray
    rms_log_error: float
    starts: list[tuple[np.ndarray, float]]
    bond_strength: float
    held: tuple[str, ...] = ()
    covariance: np.ndarray | None = None
    dof: int = 0

    @property
    def relative_errors(self) -> np.ndarray:
        return self.predicted / self.measured - 1.0

    @property
    def loo_errors(self) -> np.ndarray:
        return self.loo_predicted / self.measured - 1.0

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Names of the fit's coordinates, the axes of :attr:`covariance`
        (:func:`fit_coordinates`)."""
        return fit_coordinates(self.law)

    def model_table(self) -> dict[str, Any]:
        """The fit as ``[model]`` keys: the law, F_b and the fitted values (5 digits), and for
        the surface laws the covariance in the fit's coordinates with its degrees of freedom
        (docs/model.md 13: what ``uncertainty_samples`` draws from)."""
        table: dict[str, Any] = {
            "damage_law": self.law,
            "bond_strength_N": round(self.bond_strength, 6),
        }
        for name, value in zip(self.names, self.values, strict=True):
            table[name] = float(f"{value:.5g}")
        if self.covariance is not None:
            table["covariance_coordinates"] = list(self.coordinates)
            table["covariance"] = [[float(f"{v:.6g}") for v in row] for row in self.covariance]
            table["covariance_dof"] = int(self.dof)
        return table


def fit_coordinates(law: str) -> tuple[str, ...]:
    """The coordinates a surface law is fitted in (and its covariance given in), e.g.
    ``("ln_rate_coefficient", "rate_exponent", "ln_impact_coefficient")`` for rate-impact
    (the registry's ``Law.coordinates``)."""
    spec = laws.get(law)
    if not spec.surface:
        raise ValueError(f"law {law!r}: no fit covariance (not a surface law)")
    return spec.coordinates


def _bounds(law: str) -> tuple[np.ndarray, np.ndarray]:
    """The registry's bounds of a law's fit coordinates."""
    lo, hi = laws.get(law).bounds
    return np.asarray(lo, float), np.asarray(hi, float)


def _to_values(law: str, theta: np.ndarray) -> np.ndarray:
    return np.array(laws.get(law).from_fit(theta))


def _residuals(law: str, theta, data: Sequence[SurfaceTest], measured: np.ndarray) -> np.ndarray:
    values = _to_values(law, np.asarray(theta))
    pred = np.array([predict(law, values, t) for t in data])
    return np.log(np.maximum(pred, 1e-300)) - np.log(measured)


def _default_starts(law: str) -> list[np.ndarray]:
    """A law without starts of its own starts from its shipped values."""
    spec = laws.get(law)
    return [np.array(spec.to_fit([spec.default(k) for k in spec.keys]))]


def _marched(data: Sequence[SurfaceTest]) -> bool:
    """The tests are predicted through the march (:class:`MarchedTest`)."""
    return any(isinstance(t, MarchedTest) for t in data)


def _fit_surface(
    law: str,
    data: Sequence[SurfaceTest],
    measured: np.ndarray,
    extra_starts=(),
    held: dict[int, float] | None = None,
) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """The least-squares optimum (fit coordinates) and the optimum of every start; for
    ``held`` maps fit coordinates to the values they are held at."""
    from scipy.optimize import least_squares

    lo, hi = _bounds(law)
    free = np.ones(lo.size, bool)
    held = held or {}
    # through the march (docs/model.md 17.4): each residual is six marches, and the march's step
    # control makes the wear a function of the values smooth only to ~1e-4 relative, so the
    # differences are taken over 1e-3 of the coordinates and the tolerances are looser
    marched = _marched(data)
    options = (
        dict(xtol=1e-8, ftol=1e-10, gtol=1e-10, diff_step=1e-3, max_nfev=200)
        if marched
        else dict(xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
    )
    for index in held:
        free[index] = False

    def solve(x0):
        x0 = np.asarray(x0, float).copy()
        for index, value in held.items():
            x0[index] = value
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)

        def residual(sub):
            theta = x0.copy()
            theta[free] = sub
            return _residuals(law, theta, data, measured)

        res = least_squares(
            residual,
            x0[free],
            bounds=(lo[free], hi[free]),
            x_scale="jac",
            **options,
        )
        theta = x0.copy()
        theta[free] = res.x
        return theta, float(np.sum(res.fun**2))

    spec = laws.get(law)
    if marched:  # one start: given, else the fixed geometry's optimum
        fixed = [t.fixed for t in data]
        own = [] if extra_starts else [_fit_surface(law, fixed, measured, held=held)[0]]
    else:
        own = spec.resolve("starts")(data, measured, held) if spec.starts else _default_starts(law)
    starts = [*extra_starts, *own]
    optima = [solve(x0) for x0 in starts]
    optima.sort(key=lambda item: item[1])
    return optima[0][0], optima


def _covariance(law, theta, data, measured, held=()) -> np.ndarray:
    """s^2 (J^T J)^-1 in fit coordinates, J by central differences; the ``held`` coordinates
    have zero variance."""
    r0 = _residuals(law, theta, data, measured)
    marched = _marched(data)  # steps above the march's noise
    J = np.zeros((r0.size, theta.size))
    for k in range(theta.size):
        if k in held:
            continue
        h = 1e-2 if marched else 1e-4 * max(1.0, abs(theta[k]))
        step = np.zeros(theta.size)
        step[k] = h
        J[:, k] = (
            _residuals(law, theta + step, data, measured)
            - _residuals(law, theta - step, data, measured)
        ) / (2 * h)
    dof = max(r0.size - (theta.size - len(held)), 1)
    sigma2 = float(np.sum(r0**2)) / dof
    try:
        return sigma2 * np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:
        return np.full((theta.size, theta.size), np.inf)


def _spread(law: str, values: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors of the values and the correlation matrix from the fit coordinates'
    covariance (d value = value d ln value for the log coordinates)."""
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    params = laws.get(law).parameters
    scale = np.array([p.value_per_fit(v) for p, v in zip(params, values, strict=True)])
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    return sd * np.abs(scale), corr


def fit_law(
    law: str, base: Params, tests: Sequence[WearTest], leave_one_out: bool = True
) -> LawFit:
    """Fit ``law``'s parameters (F_b held) to the tests' wear masses by least squares on log
    wear, from several starting points, with standard errors, correlations and, with
    ``leave_one_out``, each test predicted from the fit to the others (docs/model.md 13)."""
    from groovewear.model.bonds import bond_strength

    measured = np.array([t.wear_mass for t in tests])
    if np.any(measured <= 0) or not np.all(np.isfinite(measured)):
        raise ValueError("measured wear masses must be positive and finite for a fit on log wear")
    spec = laws.get(law)
    F_b = bond_strength(base.numerics, base.ring)
    if not spec.surface:  # a fit of its own (threshold: a smoothed count)
        return spec.resolve("fit")(base, tests, measured, leave_one_out)
    data = surface_tests(base, tests)
    # a Weibull shape is told apart from the force exponent only by wear at several durations
    # (docs/model.md 11.2): with one duration it is held at the configured value
    fixed: dict[int, float] = {}
    held = list(spec.held)
    if spec.needs_durations and len({t.duration for t in tests}) == 1:
        held += list(spec.needs_durations)
    for key in held:
        param = spec.parameters[spec.keys.index(key)]
        fixed[spec.keys.index(key)] = param.to_fit(getattr(base.numerics, key))
    return fit_surface_tests(law, data, measured, F_b, fixed, leave_one_out)


def fit_surface_tests(
    law: str,
    data: Sequence[SurfaceTest],
    measured: np.ndarray,
    F_b: float,
    fixed: dict[int, float] | None = None,
    leave_one_out: bool = True,
) -> LawFit:
    """:func:`fit_law` of a surface law on precomputed :func:`surface_tests` (``measured``
    their wear masses [kg]; ``fixed``: fit coordinates held at the given values): repeated
    fits without recomputing a force field (tests/test_uncertainty.py)."""
    spec = laws.get(law)
    names = spec.keys
    fixed = dict(fixed or {})
    theta, optima = _fit_surface(law, data, measured, held=fixed)
    values = _to_values(law, theta)
    b = names.index("impact_coefficient") if spec.uses_impact else None
    impact_share = [
        values[b] * t.cycles * t.impact_energy * t.particle_mass / predict(law, values, t)
        for t in data
        if b is not None
    ]
    if b is not None and max(impact_share) < 1e-6:  # the fit drives b to its bound: none
        values[b] = 0.0
        theta[b] = spec.bounds[0][b]
        fixed[b] = theta[b]
    held = tuple(names[i] for i in sorted(fixed))
    held_index = tuple(sorted(fixed))
    cov = _covariance(law, theta, data, measured, held_index)
    for index in held_index:  # a held coordinate has no variance, nor any covariance
        cov[index, :] = cov[:, index] = 0.0
    std, corr = _spread(law, values, cov)
    predicted = np.array([predict(law, values, t) for t in data])
    loo = np.full(len(data), np.nan)
    if leave_one_out:
        for j in range(len(data)):
            rest = [i for i in range(len(data)) if i != j]
            theta_j, _ = _fit_surface(law, [data[i] for i in rest], measured[rest], [theta], fixed)
            loo[j] = predict(law, _to_values(law, theta_j), data[j])
    rms = rms_log_error(predicted, measured)
    return LawFit(
        law=law,
        names=names,
        values=values,
        std=std,
        correlation=corr,
        predicted=predicted,
        measured=measured,
        cycles=np.array([t.cycles for t in data]),
        loo_predicted=loo,
        rms_log_error=rms,
        starts=[(_to_values(law, x), f) for x, f in optima],
        bond_strength=F_b,
        held=held,
        covariance=cov,
        dof=len(data) - (len(names) - len(held)),
    )
