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

What it does not claim: on contacts truncated at the ring's hardness (docs/model.md 16.2) every
fully plastic surface particle carries the same force H A_p (17 N on 45 steel, below F_b), so a
threshold sheds all of them at once when it falls below that force: the fit reproduces test 1
(-5 %) and over-predicts the other five 4.5-9 fold, with N_0 far below one pass and k_b at 50. A
threshold criterion on per-particle forces is not a predictor of load or speed effects; the law
is kept to reproduce paper A's own analysis. The uncertainties are those of the least-squares fit
on log wear mass.
"""

from __future__ import annotations

from typing import Any

from groovewear.model.constants import BOND_STRENGTH_REF

#: ``rate-impact`` (docs/model.md 11.1): Miner accumulation with a Basquin exponent on exposed
#: particles plus impact energy, fitted by ``groovewear calibrate --law rate-impact`` to paper A's
#: six dry wear tests (paper A, Tables 1 and 3: 45 steel rings, 3 h each; model/data/
#: paper_a_tests.csv) with the default numerics (d = 0.1 mm, 12 layers, 36 cage steps, ball
#: positions every d/4), the steel-45 ring (200 HV) and paper B's Si3N4 balls, on the contacts
#: truncated at the ring's hardness and the impacts of docs/model.md 16; F_b held at 36.8858 N.
#: m is held at 9: under contacts truncated at H most exposed particles carry the same capped
#: force H A_p (17 N on 45 steel), so the tests see a and m only as a (H A_p / F_b)^m; the fit's
#: misfit is flat from m = 6 to 16 (rms 0.110 to 0.108 in a first fit). 9 is the stress-life exponent of
#: rolling contact fatigue (Lundberg-Palmgren; Basquin exponents of steels 8-12).
#: Every test within 13.9 %, each left-out test predicted within 17.7 % by the other five.
#: What it does not claim: six tests at one duration cannot tell wear linear in time from
#: accelerating wear (``weibull`` fits them as well); m is not determined by them; the fit says
#: nothing outside 2000-3000 N and 3000-6000 rpm, nor for another ring material (the hardness
#: scaling of docs/model.md 16.4 is an assumption).
PAPER_A_RATE_IMPACT: dict[str, float | str] = {
    "rate_coefficient": 1.3607e-05,
    "rate_exponent": 9.0,
    "impact_coefficient": 1.5088,
    "rate_coefficient_std": 3.17e-06,
    "rate_exponent_std": 0.0,
    "impact_coefficient_std": 0.296,
    "rms_log_error": 0.093,
    "source": "groovewear calibrate --law rate-impact on paper A Tables 1 and 3 (m held at 9)",
}

#: The covariance of the ``rate-impact`` fit above in its coordinates (ln a, m, ln b):
#: s^2 (J^T J)^-1, J the Jacobian of the log residuals, s^2 the residual variance on 6 - 2 = 4
#: degrees of freedom (docs/model.md 13); m is held (no variance). Source: ``groovewear
#: calibrate --law rate-impact --set model.rate_exponent=9 --out fit.toml`` on paper A's six
#: tests with the numerics above; corr(ln a, ln b) = -0.90. ``[model] uncertainty_samples``
#: draws from the multivariate t with these degrees of freedom.
PAPER_A_RATE_IMPACT_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_rate_coefficient", "rate_exponent", "ln_impact_coefficient"),
    "covariance": (
        (0.0541918, 0.0, -0.0412796),
        (0.0, 0.0, 0.0),
        (-0.0412796, 0.0, 0.0385072),
    ),
    "dof": 4,
    "source": "groovewear calibrate --law rate-impact --out on paper A Tables 1 and 3",
}

#: ``weibull`` (docs/model.md 11.2): renewal of Weibull particle lives, fitted by ``groovewear
#: calibrate --law weibull`` to the same six tests with the same numerics and contacts. The shape
#: beta is held at 2.5: tests at one duration cannot tell it from the force exponent. The fit
#: drives the impact coefficient to zero: the accelerating renewal carries the speed effect alone.
#: Every test within 11.7 %, leave-one-out within 14.9 % (b held at 0 in the leave-one-out fits).
PAPER_A_WEIBULL: dict[str, float | str] = {
    "weibull_n0": 5.9451e06,
    "weibull_beta": 2.5,
    "weibull_exponent": 2.0596,
    "impact_coefficient": 0.0,
    "weibull_n0_std": 1.08e07,
    "weibull_exponent_std": 5.25,
    "rms_log_error": 0.088,
    "source": "groovewear calibrate --law weibull on paper A Tables 1 and 3",
}

#: The covariance of the ``weibull`` fit above in its coordinates (ln N_0, beta, m_w, ln b),
#: as :data:`PAPER_A_RATE_IMPACT_COVARIANCE`: beta (held) and b (at its bound) have no
#: variance and are not drawn; 6 - 2 = 4 degrees of freedom; corr(ln N_0, m_w) = -1.00 (the
#: capped forces again: N_0 and m_w enter nearly as one number).
#: Source: ``groovewear calibrate --law weibull --out fit.toml``.
PAPER_A_WEIBULL_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_weibull_n0", "weibull_beta", "weibull_exponent", "ln_impact_coefficient"),
    "covariance": (
        (3.31665, 0.0, -9.55213, 0.0),
        (0.0, 0.0, 0.0, 0.0),
        (-9.55213, 0.0, 27.5135, 0.0),
        (0.0, 0.0, 0.0, 0.0),
    ),
    "dof": 4,
    "source": "groovewear calibrate --law weibull --out on paper A Tables 1 and 3",
}

#: ``rate-impact`` refitted through the march of the worn geometry (docs/model.md 17.4;
#: ``groovewear calibrate --law rate-impact --set model.geometry_evolution=true``): the same six
#: tests, numerics and ring, every prediction the march's wear after 3 h; m held at 9 as above.
#: A config with ``geometry_evolution = true`` takes these values for every law key it leaves
#: out (``sweeps.tables.fill_law_defaults``). On 45 steel the march lowers the exit's impact
#: energy (the ends blend into the raceway), so b is about three times the fixed geometry's.
#: Every test within 14.2 %, leave-one-out within 17.9 %.
PAPER_A_RATE_IMPACT_MARCHED: dict[str, float | str] = {
    "rate_coefficient": 1.3156e-05,
    "rate_exponent": 9.0,
    "impact_coefficient": 4.424,
    "rate_coefficient_std": 3.0e-06,
    "rate_exponent_std": 0.0,
    "impact_coefficient_std": 0.891,
    "rms_log_error": 0.096,
    "source": "groovewear calibrate --law rate-impact --set model.geometry_evolution=true "
    "on paper A Tables 1 and 3 (m held at 9)",
}

#: The covariance of the marched ``rate-impact`` refit, as :data:`PAPER_A_RATE_IMPACT_COVARIANCE`.
PAPER_A_RATE_IMPACT_MARCHED_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_rate_coefficient", "rate_exponent", "ln_impact_coefficient"),
    "covariance": (
        (0.0521132, 0.0, -0.0414181),
        (0.0, 0.0, 0.0),
        (-0.0414181, 0.0, 0.040596),
    ),
    "dof": 4,
    "source": "groovewear calibrate --law rate-impact --set model.geometry_evolution=true --out",
}

#: ``weibull`` refitted through the march (docs/model.md 17.4), as
#: :data:`PAPER_A_RATE_IMPACT_MARCHED`: beta held at 2.5, b again driven to zero (no impact
#: removal, so the ends wear by their quasi-static removal alone and the march moves the fit
#: little). Every test within 11.8 %, leave-one-out within 14.7 %.
PAPER_A_WEIBULL_MARCHED: dict[str, float | str] = {
    "weibull_n0": 6.0228e06,
    "weibull_beta": 2.5,
    "weibull_exponent": 2.072,
    "impact_coefficient": 0.0,
    "weibull_n0_std": 1.14e07,
    "weibull_exponent_std": 5.47,
    "rms_log_error": 0.089,
    "source": "groovewear calibrate --law weibull --set model.geometry_evolution=true "
    "on paper A Tables 1 and 3",
}

#: The covariance of the marched ``weibull`` refit, as :data:`PAPER_A_WEIBULL_COVARIANCE`.
PAPER_A_WEIBULL_MARCHED_COVARIANCE: dict[str, Any] = {
    "coordinates": ("ln_weibull_n0", "weibull_beta", "weibull_exponent", "ln_impact_coefficient"),
    "covariance": (
        (3.57057, 0.0, -10.331, 0.0),
        (0.0, 0.0, 0.0, 0.0),
        (-10.331, 0.0, 29.8945, 0.0),
        (0.0, 0.0, 0.0, 0.0),
    ),
    "dof": 4,
    "source": "groovewear calibrate --law weibull --set model.geometry_evolution=true --out",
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
    "fatigue_n0": 4.6736e-11,
    "fatigue_exponent": 50.006,
    "fatigue_n0_log_std": 0.42,
    "fatigue_exponent_std": 0.872,
    "rms_log_error": 1.773,
    "source": "groovewear calibrate --law threshold on paper A Tables 1 and 3",
}
