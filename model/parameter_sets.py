"""Published and fitted parameter sets, each with its source (PyBaMM-style).

``PAPER_A_RATE_IMPACT``, ``PAPER_A_WEIBULL``: the surface damage laws (docs/model.md 11.1,
11.2), described where they are defined below. Each law's registration (``model.laws``) names
its set and covariance here; the ``Numerics`` defaults and the config's come from there.

``PAPER_A_FATIGUE``: the cycle-threshold parameters of docs/model.md 11.3, fitted by
``groovewear calibrate`` (model.calibration) to paper A's six dry wear tests
(model/data/paper_a_tests.csv: Table 1 and Table 3 of paper A, 45 steel rings, 3 h each) with the
default numerics (d = 0.1 mm, 12 layers, 36 cage steps, ball positions every d/4, no
fluctuation), the steel-45 ring and the
Si3N4 balls of paper B. F_b is held at paper A's 36.8858 N; only F_b N_0^(1/k_b) and k_b are
determined by those tests (see model.calibration).

What it does not claim: the fit reproduces the speed tests (2000 N, 3000-6000 rpm) within -8 % to
-32 %, but not the load tests (2500 and 3000 N at 4000 rpm), whose wear the model over-predicts
3-7 fold: a threshold criterion on per-particle forces makes wear far more sensitive to load than
the tests show. The uncertainties are those of the least-squares fit on log wear mass.
"""

from __future__ import annotations

from typing import Any

from groovewear.model.constants import BOND_STRENGTH_REF

#: ``rate-impact`` (docs/model.md 11.1): Miner accumulation with a Basquin exponent on exposed
#: particles plus impact energy, fitted by ``groovewear calibrate --law rate-impact`` to paper A's
#: six dry wear tests (paper A, Tables 1 and 3: 45 steel rings, 3 h each; model/data/
#: paper_a_tests.csv) with the default numerics (d = 0.1 mm, 12 layers, 36 cage steps, ball
#: positions every d/4), the steel-45 ring and paper B's Si3N4 balls; F_b held at 36.8858 N.
#: Every test within 14 %, each left-out test predicted within 20 % by the other five.
#: What it does not claim: six tests at one duration cannot tell wear linear in time from
#: accelerating wear (``weibull`` fits them as well); m is poorly determined (+- 1.7) and strongly
#: correlated with a (0.96); the fit says nothing outside 2000-3000 N and 3000-6000 rpm.
PAPER_A_RATE_IMPACT: dict[str, float | str] = {
    "rate_coefficient": 5.0517e-08,
    "rate_exponent": 2.9678,
    "impact_coefficient": 1.5646,
    "rate_coefficient_std": 4.09e-08,
    "rate_exponent_std": 1.72,
    "impact_coefficient_std": 0.284,
    "rms_log_error": 0.078,
    "source": "groovewear calibrate --law rate-impact on paper A Tables 1 and 3",
}

#: The covariance of the ``rate-impact`` fit above in its coordinates (ln a, m, ln b):
#: s^2 (J^T J)^-1, J the Jacobian of the log residuals, s^2 the residual variance on 6 - 3 = 3
#: degrees of freedom (docs/model.md 13). Source: ``groovewear calibrate --law rate-impact
#: --out fit.toml`` on paper A's six tests with the numerics above; its standard errors are
#: the ``_std`` values of :data:`PAPER_A_RATE_IMPACT` (sqrt 2.96436 = 1.72 for m), the
#: correlations 0.96 (ln a, m), 0.19 (ln a, ln b), 0.42 (m, ln b). ``[model]
#: uncertainty_samples`` draws from the multivariate t with these degrees of freedom.
PAPER_A_RATE_IMPACT_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_rate_coefficient", "rate_exponent", "ln_impact_coefficient"),
    "covariance": (
        (0.655206, 1.33915, 0.0272106),
        (1.33915, 2.96436, 0.132528),
        (0.0272106, 0.132528, 0.0328773),
    ),
    "dof": 3,
    "source": "groovewear calibrate --law rate-impact --out on paper A Tables 1 and 3",
}

#: ``weibull`` (docs/model.md 11.2): renewal of Weibull particle lives, fitted by ``groovewear
#: calibrate --law weibull`` to the same six tests with the same numerics. The shape beta is
#: held at 2.5: tests at one duration cannot tell it from the force exponent. The fit drives
#: the impact coefficient to zero: the accelerating renewal carries the speed effect alone.
#: Every test within 12 %, leave-one-out within 15 % (b held at 0 in the leave-one-out fits too).
PAPER_A_WEIBULL: dict[str, float | str] = {
    "weibull_n0": 9.5464e06,
    "weibull_beta": 2.5,
    "weibull_exponent": 0.83009,
    "impact_coefficient": 0.0,
    "weibull_n0_std": 2.3e06,
    "weibull_exponent_std": 0.756,
    "rms_log_error": 0.089,
    "source": "groovewear calibrate --law weibull on paper A Tables 1 and 3",
}

#: The covariance of the ``weibull`` fit above in its coordinates (ln N_0, beta, m_w, ln b),
#: as :data:`PAPER_A_RATE_IMPACT_COVARIANCE`: beta (held) and b (at its bound) have no
#: variance and are not drawn; 6 - 2 = 4 degrees of freedom; corr(ln N_0, m_w) = -0.997.
#: Source: ``groovewear calibrate --law weibull --out fit.toml``.
PAPER_A_WEIBULL_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_weibull_n0", "weibull_beta", "weibull_exponent", "ln_impact_coefficient"),
    "covariance": (
        (0.0578233, 0.0, -0.181143, 0.0),
        (0.0, 0.0, 0.0, 0.0),
        (-0.181143, 0.0, 0.570897, 0.0),
        (0.0, 0.0, 0.0, 0.0),
    ),
    "dof": 4,
    "source": "groovewear calibrate --law weibull --out on paper A Tables 1 and 3",
}

#: The shipped covariance of each law that has one (the surface laws), by law name: the values
#: of the laws' registry (``model.laws.Law.covariance``, which the config and the draws read),
#: kept under this name for compatibility.
SHIPPED_COVARIANCE: dict[str, dict[str, Any]] = {
    "rate-impact": PAPER_A_RATE_IMPACT_COVARIANCE,
    "weibull": PAPER_A_WEIBULL_COVARIANCE,
}

PAPER_A_FATIGUE: dict[str, float | str] = {
    "bond_strength_N": BOND_STRENGTH_REF,
    "fatigue_n0": 2.3842e4,
    "fatigue_exponent": 12.770,
    "fatigue_n0_log_std": 0.755,
    "fatigue_exponent_std": 1.3,
    "rms_log_error": 1.041,
    "source": "groovewear calibrate --law threshold on paper A Tables 1 and 3",
}
