"""Calibration of the cycle threshold on wear tests (docs/model.md sections 11 and 13).

The force field of a test does not depend on the bond parameters, so each test's force field is
computed once and its wear becomes a function of the threshold alone: W_i(T), a decreasing step
function (shed particles are counted). The threshold after N_i passes is
T_i = F_b max(1, N_i / N_0)^(-1/k_b) (docs/model.md 11.3).

Identifiability. With every test past N_0, log T_i = [log F_b + (log N_0) / k_b] - (log N_i) / k_b:
the tests fix the slope 1/k_b and the intercept, not F_b and N_0 apart. The fit therefore holds F_b
at its configured value (paper A's 36.8858 N by default) and fits N_0 and k_b; any (F_b, N_0) with
the same F_b N_0^(1/k_b) fits equally (reported as ``strength_at_one_pass``).

The misfit is least squares on log wear mass. Because W_i is a step function, the optimiser works
on its piecewise-linear interpolation between the sorted particle forces (a smoothed count that
agrees with the step function at every step) with Nelder-Mead from several starting points; the
reported per-test errors use the exact count.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from dataclasses import field as dataclass_field
from typing import Any

import numpy as np
from scipy.optimize import minimize

from groovewear.model import laws
from groovewear.model.bonds import fatigue_threshold, impact_coefficient_factor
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


class WearCurve:
    """Wear mass as a function of the threshold, from one force field.

    Every particle (or, for fields uniform along the rolling direction, every row of particles
    with its weight) contributes its envelope force; W(T) is the mass of those above T.
    """

    def __init__(self, field: ForceField):
        values, weights = [], []
        env = field.envelopes
        env.ensure(-np.inf)  # every contact: the curve spans all thresholds
        n_samples = env.samples
        for s in range(n_samples):
            for uniform in (env.raceway, env.side):
                values.append(uniform.env[:, s].ravel())
                weights.append(np.full(values[-1].size, env.weight / n_samples))
            for local in env.local[:, s]:
                values.append(local.ravel())
                weights.append(np.full(local.size, env.local_weight / n_samples))
        v = np.concatenate(values)
        w = np.concatenate(weights)
        keep = v > 0
        order = np.argsort(-v[keep], kind="stable")
        self.forces = v[keep][order]  # descending
        self.cumulative = np.cumsum(w[keep][order]) * field.particle_mass  # mass above each
        self.particle_mass = field.particle_mass

    def truncated(self, max_mass: float) -> WearCurve:
        """The curve down to the force where the mass above first exceeds ``max_mass``: the
        part a fit can reach (below it the curve is held at that mass)."""
        n = int(np.searchsorted(self.cumulative, max_mass)) + 2
        out = object.__new__(WearCurve)
        out.forces = self.forces[:n]
        out.cumulative = self.cumulative[:n]
        out.particle_mass = self.particle_mass
        return out

    def exact(self, threshold: np.ndarray | float) -> np.ndarray:
        """Mass of particles whose force exceeds the threshold [kg] (the model's count)."""
        T = np.asanyarray(threshold, dtype=float)
        n_above = np.searchsorted(-self.forces, -T, side="left")  # forces > T
        padded = np.concatenate([[0.0], self.cumulative])
        return padded[n_above]

    def smooth(self, threshold: np.ndarray | float) -> np.ndarray:
        """Piecewise-linear interpolation of :meth:`exact` between the sorted forces [kg]."""
        T = np.asanyarray(threshold, dtype=float)
        # increasing x for np.interp: forces reversed, mass at or above each force
        if not hasattr(self, "_ascending"):
            self._ascending = (
                np.ascontiguousarray(self.forces[::-1]),
                np.ascontiguousarray(self.cumulative[::-1]),
            )
        x, y = self._ascending
        return np.interp(T, x, y, left=self.cumulative[-1], right=0.0)


@dataclass(frozen=True)
class CalibrationResult:
    """Fitted cycle-threshold parameters and the fit's quality.

    Attributes
    ----------
    bond_strength : F_b, held fixed [N]
    fatigue_n0 : N_0 [-]
    fatigue_exponent : k_b [-]
    n0_log_std : standard error of ln N_0 [-]
    exponent_std : standard error of k_b [-]
    strength_at_one_pass : F_b N_0^(1/k_b), the combination the data determine [N]
    predicted : predicted wear mass per test, exact count [kg]
    measured : measured wear mass per test [kg]
    rms_log_error : root mean square of ln(predicted / measured) [-]
    starts : (N_0, k_b, misfit) of the optimum from each starting point
    """

    bond_strength: float
    fatigue_n0: float
    fatigue_exponent: float
    n0_log_std: float
    exponent_std: float
    strength_at_one_pass: float
    predicted: np.ndarray
    measured: np.ndarray
    cycles: np.ndarray
    rms_log_error: float
    starts: list[tuple[float, float, float]]
    correlation: np.ndarray = field(default_factory=lambda: np.eye(2))

    @property
    def relative_errors(self) -> np.ndarray:
        """(predicted - measured) / measured per test [-]."""
        return self.predicted / self.measured - 1.0


def rms_log_error(predicted: np.ndarray, measured: np.ndarray) -> float:
    """Root mean square of ln(predicted / measured), the misfit every fit minimises [-]."""
    return float(np.sqrt(np.mean(np.log(np.maximum(predicted, 1e-300) / measured) ** 2)))


def test_params(base: Params, test: WearTest) -> Params:
    """The base parameters at a test's operating point."""
    return base.with_(
        operating={"radial_load": test.radial_load, "speed": test.speed, "duration": test.duration}
    )


def wear_curves(base: Params, tests: Sequence[WearTest]) -> tuple[list[WearCurve], np.ndarray]:
    """Force field of every test as a wear curve (tests that differ only in duration share
    one), and the tests' passes."""
    curves: dict[int, WearCurve] = {}
    out, cycles = [], []
    for test, ff in zip(tests, fields_of_tests(base, tests), strict=True):
        if id(ff) not in curves:
            curves[id(ff)] = WearCurve(ff)
        out.append(curves[id(ff)])
        cycles.append(ff.pass_frequency * test.duration)
    return out, np.asarray(cycles)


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


def _misfit(curves, cycles, measured, F_b, log_n0, inv_k, smooth=True) -> np.ndarray:
    k_b = 1.0 / inv_k if inv_k > 0 else math.inf
    T = fatigue_threshold(F_b, cycles, math.exp(log_n0), k_b)
    tiny = 1e-3 * min(c.particle_mass for c in curves)
    pred = np.array(
        [(c.smooth(t) if smooth else c.exact(t)) for c, t in zip(curves, T, strict=True)]
    )
    return np.log(pred + tiny) - np.log(measured)


def calibrate(
    base: Params,
    tests: Sequence[WearTest],
    curves: Sequence[WearCurve] | None = None,
    cycles: np.ndarray | None = None,
) -> CalibrationResult:
    """Fit N_0 and k_b (F_b held at ``base``'s bond strength) to the tests' wear masses.

    Parameters
    ----------
    base : design and numerics of the tests (operating point taken from each test)
    tests : the wear tests
    curves, cycles : precomputed :func:`wear_curves` (optional)
    """
    from groovewear.model.bonds import bond_strength

    if curves is None or cycles is None:
        curves, cycles = wear_curves(base, tests)
    measured = np.array([t.wear_mass for t in tests])
    if np.any(measured <= 0):
        raise ValueError("measured wear masses must be positive for a fit on log wear")
    F_b = bond_strength(base.numerics, base.ring)
    full_curves = curves
    # the optimiser never needs more than a few hundred times the largest measured mass
    curves = [c.truncated(1e3 * float(measured.max())) for c in curves]

    def cost(theta: np.ndarray) -> float:
        log_n0, log_inv_k = theta
        r = _misfit(curves, cycles, measured, F_b, log_n0, math.exp(log_inv_k))
        return float(np.sum(r**2))

    # starting points: a spread of slopes, each with N_0 placing test 0's threshold at a force
    # where its curve reaches the measured mass
    starts = []
    for inv_k in (0.02, 0.05, 0.1, 0.2, 0.4):
        for frac in (0.3, 1.0, 3.0):
            target = measured[0] * frac
            idx = min(np.searchsorted(curves[0].cumulative, target), len(curves[0].forces) - 1)
            T0 = min(curves[0].forces[idx], 0.999 * F_b)
            log_n0 = math.log(cycles[0]) + math.log(T0 / F_b) / inv_k
            starts.append(np.array([log_n0, math.log(inv_k)]))
    optima = []
    for x0 in starts:
        res = minimize(
            cost, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-12, "maxiter": 4000}
        )
        optima.append((res.fun, res.x))
    optima.sort(key=lambda item: item[0])
    best = optima[0][1]
    log_n0, inv_k = best[0], math.exp(best[1])
    k_b = 1.0 / inv_k

    # standard errors from the smoothed residuals' Jacobian in (ln N_0, 1/k_b)
    def residual(theta: np.ndarray) -> np.ndarray:
        return _misfit(curves, cycles, measured, F_b, theta[0], theta[1])

    theta = np.array([log_n0, inv_k])
    r0 = residual(theta)
    J = np.empty((r0.size, 2))
    for k, h in enumerate((1e-3 * max(1.0, abs(log_n0)), 1e-3 * inv_k)):
        step = np.zeros(2)
        step[k] = h
        J[:, k] = (residual(theta + step) - residual(theta - step)) / (2 * h)
    dof = max(r0.size - 2, 1)
    sigma2 = float(np.sum(r0**2)) / dof
    correlation = np.eye(2)
    try:
        cov = sigma2 * np.linalg.inv(J.T @ J)
        n0_log_std = math.sqrt(max(cov[0, 0], 0.0))
        exponent_std = math.sqrt(max(cov[1, 1], 0.0)) / inv_k**2  # d(1/x) = dx / x^2
        if n0_log_std > 0 and cov[1, 1] > 0:
            # k_b = 1 / (1/k_b) falls as 1/k_b rises: the correlation changes sign
            correlation[0, 1] = correlation[1, 0] = -cov[0, 1] / math.sqrt(cov[0, 0] * cov[1, 1])
    except np.linalg.LinAlgError:
        n0_log_std = exponent_std = math.inf
    n0 = math.exp(log_n0)
    T = fatigue_threshold(F_b, cycles, n0, k_b)
    predicted = np.array([c.exact(t) for c, t in zip(full_curves, T, strict=True)])
    rms = rms_log_error(predicted, measured)
    return CalibrationResult(
        bond_strength=F_b,
        fatigue_n0=n0,
        fatigue_exponent=k_b,
        n0_log_std=n0_log_std,
        exponent_std=exponent_std,
        strength_at_one_pass=F_b * n0**inv_k,
        predicted=predicted,
        measured=measured,
        cycles=cycles,
        rms_log_error=rms,
        starts=[(math.exp(x[0]), 1.0 / math.exp(x[1]), f) for f, x in optima],
        correlation=correlation,
    )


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
        return SurfaceTest(
            force=self.force,
            weight=self.weight,
            impact_energy=self.impact_energy,
            cycles=self.cycles,
            particle_mass=self.particle_mass,
            F_b=self.F_b,
        )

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
    marched = any(isinstance(t, MarchedTest) for t in data)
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
    marched = any(isinstance(t, MarchedTest) for t in data)  # steps above the march's noise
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


def fit_threshold(base, tests, measured, leave_one_out) -> LawFit:
    """The threshold law through :func:`calibrate` (a smoothed count, Nelder-Mead)."""
    curves, cycles = wear_curves(base, tests)
    full = calibrate(base, tests, curves, cycles)
    values = np.array([full.fatigue_n0, full.fatigue_exponent])
    loo = np.full(len(tests), np.nan)
    if leave_one_out:
        for j in range(len(tests)):
            rest = [i for i in range(len(tests)) if i != j]
            sub = calibrate(base, [tests[i] for i in rest], [curves[i] for i in rest], cycles[rest])
            T = fatigue_threshold(
                sub.bond_strength, cycles[j], sub.fatigue_n0, sub.fatigue_exponent
            )
            loo[j] = float(curves[j].exact(T))
    return LawFit(
        law="threshold",
        names=laws.get("threshold").keys,
        values=values,
        std=np.array([full.fatigue_n0 * full.n0_log_std, full.exponent_std]),
        correlation=full.correlation,
        predicted=full.predicted,
        measured=measured,
        cycles=cycles,
        loo_predicted=loo,
        rms_log_error=full.rms_log_error,
        starts=[(np.array([n0, kb]), f) for n0, kb, f in full.starts],
        bond_strength=full.bond_strength,
    )
