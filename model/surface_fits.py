"""The surface laws' calibration arithmetic (docs/model.md 13), registered in model.laws: each
law's wear of a test from its surface columns (``Law.predict``, the arithmetic of model.damage
summed over the columns, equal to ``evaluate`` to rounding) and its fit's starting points
(``Law.starts``), for ``model.calibration.fit_law``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from groovewear.model import laws

if TYPE_CHECKING:
    from groovewear.model.calibration import SurfaceTest

__all__ = ["predict_rate_impact", "predict_weibull", "rate_impact_starts", "weibull_starts"]


def predict_rate_impact(values: Sequence[float], test: SurfaceTest) -> float:
    """:func:`predict` of ``rate-impact`` (docs/model.md 11.1), N >= 1."""
    a, m, b = values
    N = test.cycles
    quasi_static = a * N * float(np.dot(test.weight, (test.force / test.F_b) ** m))
    return test.particle_mass * (quasi_static + b * N * test.impact_energy)


def predict_weibull(values: Sequence[float], test: SurfaceTest) -> float:
    """:func:`predict` of ``weibull`` (docs/model.md 11.2), N >= 1."""
    from groovewear.model.damage import renewal_expected

    n0, beta, mw, b = values
    N = test.cycles
    u = (N / n0) * (test.force / test.F_b) ** (mw / beta)
    quasi_static = float(np.dot(test.weight, renewal_expected(float(beta), u)))
    return test.particle_mass * (quasi_static + b * N * test.impact_energy)


def rate_impact_starts(
    data: Sequence[SurfaceTest], measured: np.ndarray, held: dict[int, float]
) -> list[np.ndarray]:
    """``rate-impact``'s starting points: for each of a spread of exponents, the scale
    parameters that fit the tests best in the linear sense (non-negative least squares on
    relative wear)."""
    from scipy.optimize import nnls

    starts = []
    for m in (1.0, 2.0, 3.0, 5.0, 8.0):
        X = np.array(
            [
                [t.particle_mass * t.cycles * np.dot(t.weight, (t.force / t.F_b) ** m),
                 t.particle_mass * t.cycles * t.impact_energy]
                for t in data
            ]
        )  # fmt: skip
        coef, _ = nnls(X / measured[:, None], np.ones(len(data)))
        a, b = (max(c, 1e-12 * max(coef.max(), 1e-30)) for c in coef)
        if a <= 0:
            a = float(np.mean(measured / X[:, 0]))
        starts.append(np.array([math.log(a), m, math.log(max(b, 1e-15))]))
    return starts


def weibull_starts(
    data: Sequence[SurfaceTest], measured: np.ndarray, held: dict[int, float]
) -> list[np.ndarray]:
    """``weibull``'s starting points: N_0 near the passes of the most worn test, a spread of
    m_w and of beta (or the held beta)."""
    t0 = data[int(np.argmax(measured))]
    b = laws.get("weibull").keys.index("weibull_beta")
    betas = (held[b],) if b in held else (1.0, 1.5, 2.5, 4.0)
    return [
        np.array([math.log(t0.cycles), beta, mw, 0.0]) for beta in betas for mw in (1.0, 2.0, 4.0)
    ]
