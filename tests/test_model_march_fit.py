"""The damage laws refitted through the march of the worn geometry (docs/model.md 17.4; issue
22): a marched test predicts what ``evaluate`` gives, the shipped refit reproduces paper A's six
tests with the march on, and a config with ``geometry_evolution = true`` takes the refit (and its
covariance) for every law key it does not give."""

from __future__ import annotations

import numpy as np
import pytest

from groovewear.model import evaluate, laws
from groovewear.model.calibration import MarchedTest, predict, surface_tests
from groovewear.model.calibration import test_params as params_at
from groovewear.model.parameter_sets import (
    PAPER_A_RATE_IMPACT,
    PAPER_A_RATE_IMPACT_MARCHED,
    PAPER_A_RATE_IMPACT_MARCHED_COVARIANCE,
    PAPER_A_WEIBULL_MARCHED,
)
from groovewear.model.uncertainty import law_distribution
from groovewear.sweeps.config import load_config, params_from_raw
from groovewear.sweeps.testdata import PAPER_A_DESIGN, default_data, read_tests

TESTS = read_tests(default_data())
MARCHED = {"model": {"geometry_evolution": True}}


def _marched_params(**model):
    """Paper A's design (45 steel rings) with the march on, through the config (its defaults)."""
    return params_from_raw({**PAPER_A_DESIGN, "model": {"geometry_evolution": True, **model}})


@pytest.fixture(scope="module")
def marched_tests():
    return surface_tests(_marched_params(), TESTS)


def test_a_config_with_the_march_takes_the_refit_for_every_law_key_it_leaves_out():
    num = _marched_params().numerics
    for key in laws.get("rate-impact").keys:
        assert getattr(num, key) == pytest.approx(PAPER_A_RATE_IMPACT_MARCHED[key], rel=1e-12)
    # a key given is kept; the others still come from the refit
    num = _marched_params(rate_coefficient=2e-5).numerics
    assert num.rate_coefficient == 2e-5
    assert num.impact_coefficient == pytest.approx(
        PAPER_A_RATE_IMPACT_MARCHED["impact_coefficient"]
    )
    # the march off: the fixed geometry's fit, as before
    fixed = params_from_raw(dict(PAPER_A_DESIGN)).numerics
    assert fixed.rate_coefficient == pytest.approx(PAPER_A_RATE_IMPACT["rate_coefficient"])
    assert fixed.impact_coefficient == pytest.approx(PAPER_A_RATE_IMPACT["impact_coefficient"])
    weibull = _marched_params(damage_law="weibull").numerics
    for key in laws.get("weibull").keys:
        assert getattr(weibull, key) == pytest.approx(PAPER_A_WEIBULL_MARCHED[key], rel=1e-12)


def test_the_refit_travels_resolved_with_the_config(tmp_path):
    path = tmp_path / "march.toml"
    path.write_text('[materials]\nring = "steel-45"\n[model]\ngeometry_evolution = true\n')
    resolved = load_config(path).resolved["model"]
    assert resolved["rate_coefficient"] == pytest.approx(
        PAPER_A_RATE_IMPACT_MARCHED["rate_coefficient"], rel=1e-12
    )
    assert resolved["impact_coefficient"] == pytest.approx(
        PAPER_A_RATE_IMPACT_MARCHED["impact_coefficient"], rel=1e-12
    )


def test_the_draws_with_the_march_use_the_refits_covariance():
    dist = law_distribution(_marched_params(uncertainty_samples=8).numerics)
    np.testing.assert_allclose(
        dist.covariance, np.array(PAPER_A_RATE_IMPACT_MARCHED_COVARIANCE["covariance"]), rtol=0
    )
    fixed = law_distribution(params_from_raw({"model": {"uncertainty_samples": 8}}).numerics)
    assert not np.allclose(fixed.covariance, dist.covariance)


def test_a_marched_test_predicts_what_evaluate_gives(marched_tests):
    """The fit's prediction is the march's wear at the test's point (the same arithmetic as
    ``evaluate`` with the march on), at values other than the ones the field was built with."""
    test, t = TESTS[0], marched_tests[0]
    assert isinstance(t, MarchedTest)
    values = (2.0e-5, 9.0, 3.0)
    params = params_at(
        _marched_params(rate_coefficient=values[0], impact_coefficient=values[2]), test
    )
    expected = evaluate(params).wear_mass_mg * 1e-6
    assert predict("rate-impact", values, t) == pytest.approx(expected, rel=1e-12)
    # and not the fixed geometry's prediction (the march removes less on 45 steel)
    assert predict("rate-impact", values, t.fixed) > 1.2 * expected


def test_the_shipped_refit_reproduces_paper_as_six_tests_with_the_march_on(marched_tests):
    """Paper A, Tables 1 and 3: each test within 15 % through the march with the shipped refit
    (docs/model.md 17.4), and within the fit's own rms."""
    values = [PAPER_A_RATE_IMPACT_MARCHED[k] for k in laws.get("rate-impact").keys]
    predicted = np.array([predict("rate-impact", values, t) for t in marched_tests])
    measured = np.array([t.wear_mass for t in TESTS])
    errors = predicted / measured - 1.0
    assert np.max(np.abs(errors)) < 0.15, errors
    rms = float(np.sqrt(np.mean(np.log(predicted / measured) ** 2)))
    assert rms == pytest.approx(PAPER_A_RATE_IMPACT_MARCHED["rms_log_error"], abs=2e-3)


def test_the_bands_with_the_march_are_the_draws_spread_about_the_marchs_values():
    """docs/model.md 17.3: the draws are the fixed geometry's; their band of every wear output
    is moved to the march's value (times march / fixed), so that it brackets it: without the
    rescaling the fixed geometry's band of the deepest removal lies wholly below the march's."""
    from groovewear.model import evolution
    from groovewear.model.outputs import BAND_OUTPUTS
    from groovewear.model.wear import force_field

    # the default point (bearing-steel ring): its ends run in and wear to the ball's reach
    params = params_from_raw({"model": {"geometry_evolution": True, "uncertainty_samples": 16}})
    ff = force_field(params)
    marched = evolution.march(ff, [params.operating.duration])[0]
    fixed = evolution.fixed_wear(ff, params.operating.duration)
    assert fixed.wear_depth_mm_band[2] < marched.wear_depth_mm  # the defect it mends
    for name in BAND_OUTPUTS:
        value, base = np.asarray(getattr(marched, name)), np.asarray(getattr(fixed, name))
        ratio = np.where(base != 0, value / np.where(base != 0, base, 1.0), 0.0)
        np.testing.assert_allclose(
            getattr(marched, f"{name}_band"),
            np.asarray(getattr(fixed, f"{name}_band")) * ratio[..., None],
            rtol=1e-12,
            err_msg=name,
        )
        np.testing.assert_allclose(marched.draws[name], fixed.draws[name] * ratio, rtol=1e-12)
    for name in ("wear_mass_mg", "wear_depth_mm"):
        lo, _, hi = getattr(marched, f"{name}_band")
        assert lo < getattr(marched, name) < hi, name
