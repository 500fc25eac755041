"""The threshold law's calibration on wear tests (docs/model.md sections 11.3 and 13).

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
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from groovewear.model import laws
from groovewear.model.bonds import fatigue_threshold
from groovewear.model.calibration import (
    LawFit,
    WearTest,
    fields_of_tests,
    rms_log_error,
)
from groovewear.model.parameters import Params
from groovewear.model.wear import ForceField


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
