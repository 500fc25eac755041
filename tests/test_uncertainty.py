"""The calibration's uncertainty carried through the damage law (issue 16 part 2; docs/model.md
13, docs/analysis.md 2): the covariance of the fit, the draws, the bands of the model and of its
commands, and the band's coverage on synthetic calibration data of known parameters."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from groovewear.model import Params, evaluate, force_field, laws
from groovewear.model.calibration import fit_law, fit_surface_tests, predict, surface_tests
from groovewear.model.damage import rate_impact, rate_impact_draws
from groovewear.model.outputs import BAND_OUTPUTS, QUANTILES, WearResult, output_specs
from groovewear.model.parameter_sets import (
    PAPER_A_RATE_IMPACT,
    PAPER_A_RATE_IMPACT_COVARIANCE,
    SHIPPED_COVARIANCE,
)
from groovewear.model.parameters import MATERIALS, Numerics
from groovewear.model.uncertainty import draw_values, law_distribution, parameter_draws
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import Config, load_config
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.layout import make_layout, pack_results
from groovewear.sweeps.testdata import default_data, read_tests

STEEL = Params(ring=MATERIALS["steel-45"])  # paper A's tests: 45 steel rings
TRUTH = tuple(
    float(PAPER_A_RATE_IMPACT[k])
    for k in ("rate_coefficient", "rate_exponent", "impact_coefficient")
)


@pytest.fixture(scope="module")
def paper_a():
    """Paper A's six tests and their surface columns (one force field each)."""
    tests = read_tests(default_data())
    return tests, surface_tests(STEEL, tests)


def _predict_draws(numerics: tuple[Numerics, ...], data) -> np.ndarray:
    """(K, tests) rate-impact wear [kg] of every draw at every test (calibration.predict's
    arithmetic, vectorised over the draws)."""
    a = np.array([n.rate_coefficient for n in numerics])
    m = np.array([n.rate_exponent for n in numerics])
    b = np.array([n.impact_coefficient_used for n in numerics])
    cols = []
    for t in data:
        powered = np.exp(m[:, None] * np.log(t.force / t.F_b)[None, :]) @ t.weight
        cols.append(t.particle_mass * t.cycles * (a * powered + b * t.impact_energy))
    return np.stack(cols, axis=1)


# ---------------------------------------------------------------------------------------------
# coverage (the acceptance of issue 16 part 2)


def test_the_90_percent_band_covers_the_true_wear_in_repeated_fits(paper_a):
    """Known (a, m, b) -> paper A's six tests with log-normal noise (sigma 0.08, about the
    shipped fit's rms of 0.091), refitted 60 times with m held at its known value, as the
    calibration holds it (model.laws: on capped forces the tests see a and m only together);
    K = 256 draws per fit: the 5-95 % band holds the true, noise-free wear at the six tests in
    80-97 % of the cases. Draws from the normal with the same covariance (nu -> inf) cover less:
    the multivariate t is what brings the band up."""
    _, data = paper_a
    true = np.array([predict("rate-impact", TRUTH, t) for t in data])
    spec = laws.get("rate-impact")
    assert spec.held == ("rate_exponent",)
    m_index = spec.keys.index("rate_exponent")
    rng = np.random.default_rng(16)
    hits_t, hits_normal = [], []
    for r in range(60):
        measured = true * np.exp(0.08 * rng.standard_normal(true.size))
        fit = fit_surface_tests(
            "rate-impact", data, measured, data[0].F_b, {m_index: TRUTH[m_index]}, False
        )
        assert fit.held == ("rate_exponent",) and fit.values[m_index] == TRUTH[m_index]
        assert fit.dof == 4 and fit.covariance.shape == (3, 3)
        assert np.all(fit.covariance[m_index] == 0) and np.all(fit.covariance[:, m_index] == 0)
        numerics = Numerics(
            rate_coefficient=float(fit.values[0]),
            rate_exponent=float(fit.values[1]),
            impact_coefficient=float(fit.values[2]),
            covariance=tuple(map(tuple, fit.covariance.tolist())),
            covariance_dof=fit.dof,
            uncertainty_samples=256,
            uncertainty_seed=r,
        )
        for dof, hits in ((fit.dof, hits_t), (10000, hits_normal)):
            pred = _predict_draws(parameter_draws(replace(numerics, covariance_dof=dof)), data)
            lo, hi = np.quantile(pred, [0.05, 0.95], axis=0)
            hits.append((lo <= true) & (true <= hi))
    coverage_t, coverage_normal = np.mean(hits_t), np.mean(hits_normal)
    assert 0.80 <= coverage_t <= 0.97
    assert coverage_normal < coverage_t - 0.02


# ---------------------------------------------------------------------------------------------
# the covariance


def test_shipped_covariance_is_the_fit_to_paper_a(paper_a):
    tests, _ = paper_a
    fit = fit_law("rate-impact", STEEL, tests, leave_one_out=False)
    shipped = np.array(PAPER_A_RATE_IMPACT_COVARIANCE["covariance"])
    np.testing.assert_allclose(fit.covariance, shipped, rtol=1e-4)
    assert fit.coordinates == PAPER_A_RATE_IMPACT_COVARIANCE["coordinates"]
    # m held (model.laws): 6 tests - 2 fitted parameters, and no variance for m
    assert fit.held == ("rate_exponent",)
    assert fit.dof == PAPER_A_RATE_IMPACT_COVARIANCE["dof"] == 4
    assert np.all(shipped[1] == 0) and np.all(shipped[:, 1] == 0) and fit.std[1] == 0
    # the standard errors are the covariance's (delta method for the log coordinates)
    assert fit.std[0] == pytest.approx(fit.values[0] * math.sqrt(shipped[0, 0]), rel=1e-4)
    assert fit.std[2] == pytest.approx(fit.values[2] * math.sqrt(shipped[2, 2]), rel=1e-4)


def test_weibull_covariance_has_no_variance_where_the_fit_holds(paper_a):
    tests, _ = paper_a
    fit = fit_law("weibull", STEEL, tests, leave_one_out=False)
    assert fit.held == ("weibull_beta", "impact_coefficient")
    assert np.all(fit.covariance[1] == 0) and np.all(fit.covariance[:, 3] == 0)
    assert fit.dof == 4
    np.testing.assert_allclose(
        fit.covariance, np.array(SHIPPED_COVARIANCE["weibull"]["covariance"]), rtol=1e-4
    )


def test_calibrate_writes_the_covariance_that_a_config_reads(tmp_path, capsys):
    out = tmp_path / "fit.toml"
    assert main(["calibrate", "--out", str(out)]) == 0
    capsys.readouterr()
    table = tomllib.loads(out.read_text())["model"]
    assert table["covariance_coordinates"] == list(PAPER_A_RATE_IMPACT_COVARIANCE["coordinates"])
    assert table["covariance_dof"] == PAPER_A_RATE_IMPACT_COVARIANCE["dof"] == 4
    np.testing.assert_allclose(
        table["covariance"], PAPER_A_RATE_IMPACT_COVARIANCE["covariance"], rtol=1e-5
    )
    numerics = load_config(str(out), ["model.uncertainty_samples=8"]).params.numerics
    assert numerics.covariance_dof == 4 and numerics.uncertainty_samples == 8
    np.testing.assert_allclose(numerics.covariance, table["covariance"], rtol=0)


# ---------------------------------------------------------------------------------------------
# the draws


def test_draws_are_seeded_and_follow_the_multivariate_t():
    dist = law_distribution(Numerics())
    values = draw_values(dist, 20000, seed=3)
    np.testing.assert_array_equal(values, draw_values(dist, 20000, seed=3))
    assert not np.array_equal(values[:100], draw_values(dist, 100, seed=4))
    from scipy.stats import t as student

    shipped = PAPER_A_RATE_IMPACT_COVARIANCE
    cov, dof = np.array(shipped["covariance"]), shipped["dof"]
    # m is held (model.laws): no variance, never drawn
    assert np.all(values[:, 1] == TRUTH[1])
    # ln a and ln b: t with the fit's degrees of freedom about the shipped values, scale the
    # square root of the shipped variance (their bounds, far in the tails, cut nothing)
    for k in (0, 2):
        t = (np.log(values[:, k]) - math.log(TRUTH[k])) / math.sqrt(cov[k, k])
        for q in (0.1, 0.25, 0.75, 0.9):
            assert np.quantile(t, q) == pytest.approx(student.ppf(q, dof), rel=0.05), (k, q)
    # the correlation of ln a and ln b is the fit's (-0.91)
    corr = cov[0, 2] / math.sqrt(cov[0, 0] * cov[2, 2])
    assert corr == pytest.approx(-0.91, abs=0.01)
    assert np.corrcoef(np.log(values[:, 0]), np.log(values[:, 2]))[0, 1] == pytest.approx(
        corr, abs=0.02
    )


def test_held_coordinates_are_not_drawn():
    numerics = Numerics(damage_law="weibull", uncertainty_samples=32)
    draws = parameter_draws(numerics)
    assert len(draws) == 32
    assert {d.weibull_beta for d in draws} == {2.5}
    assert {d.impact_coefficient for d in draws} == {0.0}
    assert len({d.weibull_n0 for d in draws}) == 32
    assert all(d.uncertainty_samples == 0 for d in draws)


def test_every_point_gets_the_same_draws():
    a = Params().with_(numerics={"uncertainty_samples": 16}, operating={"speed": 3000.0})
    b = a.with_(operating={"radial_load": 3000.0}, groove={"width": 2.6e-3})
    assert parameter_draws(a.numerics) is parameter_draws(b.numerics)
    other_seed = replace(a.numerics, uncertainty_seed=1)
    assert parameter_draws(other_seed) != parameter_draws(a.numerics)


# ---------------------------------------------------------------------------------------------
# the model's bands


@pytest.fixture(scope="module")
def banded():
    params = STEEL.with_(numerics={"uncertainty_samples": 64})
    return params, force_field(params)


def test_the_vectorised_law_equals_the_law_per_draw(banded):
    params, field = banded
    draws = parameter_draws(params.numerics)
    cycles = field.pass_frequency * params.operating.duration
    drawn = rate_impact_draws(
        field,
        cycles,
        np.array([d.rate_coefficient for d in draws]),
        np.array([d.rate_exponent for d in draws]),
        np.array([d.impact_coefficient_used for d in draws]),
    )
    for k in (0, 17, 63):
        one = rate_impact(
            replace(field, surface=replace(field.surface, _cache={})), cycles, draws[k]
        )
        np.testing.assert_allclose(drawn.parts[k], one.parts, rtol=1e-12)
        np.testing.assert_allclose(drawn.impact[k], one.impact, rtol=1e-12)
        assert drawn.deepest[k] == pytest.approx(one.deepest, rel=1e-12)
        assert drawn.mean_depth[k] == pytest.approx(one.mean_depth, rel=1e-12)


def test_bands_are_the_quantiles_of_the_draws_and_leave_the_point_value_alone(banded):
    params, field = banded
    result = field.wear(params.operating.duration)
    plain = evaluate(STEEL)
    for spec in output_specs(profiles=False):
        if spec.name in BAND_OUTPUTS or spec.dims == ():
            np.testing.assert_array_equal(getattr(result, spec.name), getattr(plain, spec.name))
    assert plain.wear_mass_mg_band is None and plain.draws is None
    for name in BAND_OUTPUTS:
        draws = result.draws[name]
        assert draws.shape[0] == 64
        band = getattr(result, f"{name}_band")
        np.testing.assert_array_equal(
            band, np.moveaxis(np.quantile(draws, QUANTILES, axis=0), 0, -1)
        )
        assert np.all(band[..., 0] <= band[..., 1]) and np.all(band[..., 1] <= band[..., 2])
    lo, mid, hi = result.wear_mass_mg_band
    assert lo < result.wear_mass_mg < hi  # the fitted value lies inside its band
    assert 0.7 < lo / result.wear_mass_mg < 0.97 and 1.05 < hi / result.wear_mass_mg < 1.6
    assert result.wear_mass_side_mg_band.shape == (2, 3)
    # the impacts do not depend on a nor m: the impact wear's band is b's alone, the 5-95 %
    # quantiles of a t on ln b (19 % standard error, 4 degrees of freedom)
    from scipy.stats import t as student

    shipped = PAPER_A_RATE_IMPACT_COVARIANCE
    sd_ln_b = math.sqrt(shipped["covariance"][2][2])
    impact = result.wear_mass_impact_mg_band
    expected = np.exp(2 * student.ppf(0.95, shipped["dof"]) * sd_ln_b)
    assert impact[2] / impact[0] == pytest.approx(expected, rel=0.25)


def test_a_stopped_field_has_no_band():
    ball = Params().bearing.ball_diameter  # a groove as wide as the ball: infeasible
    params = Params().with_(numerics={"uncertainty_samples": 16}, groove={"width": ball})
    result = evaluate(params)
    assert result.status == "infeasible" and result.wear_mass_mg_band is None


# ---------------------------------------------------------------------------------------------
# configs, datasets and commands


def test_config_keys_of_the_uncertainty():
    config = Config.from_raw({"model": {"uncertainty_samples": 64, "uncertainty_seed": 5}})
    assert config.params.numerics.uncertainty_samples == 64
    assert config.params.numerics.uncertainty_seed == 5
    bad = [
        ({"uncertainty_samples": 8, "damage_law": "threshold"}, "model.uncertainty_samples"),
        ({"uncertainty_samples": 8, "fidelity": "standin"}, "model.uncertainty_samples"),
        ({"covariance": [[1.0]]}, "model.covariance_coordinates: required"),
        (
            {"covariance_coordinates": ["a", "m", "b"], "covariance": [[1, 0, 0]] * 3},
            "model.covariance_coordinates: must be",
        ),
        (
            {
                "covariance_coordinates": list(PAPER_A_RATE_IMPACT_COVARIANCE["coordinates"]),
                "covariance": [[1, 0], [0, 1]],
            },
            "model.covariance: must be 3 rows",
        ),
        (
            {
                "covariance_coordinates": list(PAPER_A_RATE_IMPACT_COVARIANCE["coordinates"]),
                "covariance": [[1, 2, 0], [2, 1, 0], [0, 0, 1]],
            },
            "positive semi-definite",
        ),
        ({"uncertainty_samples": -1}, "model.uncertainty_samples"),
    ]
    for model, message in bad:
        with pytest.raises(ConfigError, match=message):
            Config.from_raw({"model": model})


def test_dataset_layout_has_the_bands_only_with_draws(banded):
    without = make_layout(WearResult, False, 12)
    assert not any(s.name.endswith("_band") for s in without.specs)
    assert len(without.specs) == len(output_specs(profiles=False))
    layout = make_layout(WearResult, False, 12, bands=True)
    bands = {s.name: s for s in layout.specs if s.band}
    assert set(bands) == {f"{n}_band" for n in BAND_OUTPUTS}
    assert bands["wear_mass_mg_band"].dims == ("quantile",)
    assert bands["wear_mass_side_mg_band"].dims == ("side", "quantile")
    assert layout.dim_sizes["quantile"] == 3
    params, field = banded
    result = field.wear(params.operating.duration)
    arrays = pack_results([result, evaluate(Params())], [None, None], layout)
    assert arrays["wear_mass_mg_band"].shape == (2, 3)
    np.testing.assert_array_equal(arrays["wear_mass_mg_band"][0], result.wear_mass_mg_band)
    assert np.all(np.isnan(arrays["wear_mass_mg_band"][1]))  # a point without draws
    assert arrays["wear_mass_side_mg_band"].shape == (2, 2, 3)


def test_evaluate_prints_the_quantiles(tmp_path, capsys):
    config = tmp_path / "point.toml"
    config.write_text("[model]\nuncertainty_samples = 64\n")
    assert main(["evaluate", str(config), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    result = evaluate(Params().with_(numerics={"uncertainty_samples": 64}))
    for name in ("wear_mass_mg", "wear_rate", "wear_depth_mm"):
        band = getattr(result, f"{name}_band")
        for k, suffix in enumerate(("_p05", "_p50", "_p95")):
            assert out[name + suffix]["value"] == pytest.approx(band[k], rel=1e-12)
            assert out[name + suffix]["units"] == out[name]["units"]
    assert out["wear_mass_side_mg_p95"]["value"] == pytest.approx(
        result.wear_mass_side_mg_band[:, 2].tolist(), rel=1e-12
    )
    assert "wear_mass_mg_band" not in out
    assert main(["evaluate", str(config)]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines[1:]]
    i = names.index("wear_mass_mg")
    assert names[i + 1 : i + 4] == ["wear_mass_mg_p05", "wear_mass_mg_p50", "wear_mass_mg_p95"]
    plain = tmp_path / "plain.toml"
    plain.write_text("")
    assert main(["evaluate", str(plain)]) == 0
    assert "_p05" not in capsys.readouterr().out
