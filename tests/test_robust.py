"""Robust optimisation (issue 16 part 3; docs/analysis.md 3): ``[optimise] statistic`` over the
damage law's parameter draws, of the duty-cycle sum per draw."""

from __future__ import annotations

import numpy as np
import pytest

from groovewear.optimise import evaluate_design, parse_optimise
from groovewear.optimise._objective import drawn_statistic
from groovewear.optimise._space import MIN_STATISTIC_SAMPLES, STATISTICS
from groovewear.sweeps.config import Config
from groovewear.sweeps.errors import ConfigError

RAW = {
    "materials": {"ring": "steel-45"},
    "model": {"uncertainty_samples": 32},
    "optimise": {
        "objective": "wear_mass_mg",
        "space": {"groove": {"edge_radius_mm": {"low": 0.05, "high": 0.6}}},
        "conditions": [
            {"speed_rpm": 3000, "radial_load_N": 2000, "weight": 0.25},
            {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.75},
        ],
    },
}
DESIGN = {"groove.edge_radius_mm": 0.2}


def _raw(statistic: str, samples: int = 32, objective: str = "wear_mass_mg") -> dict:
    return {
        **RAW,
        "model": {"uncertainty_samples": samples},
        "optimise": {**RAW["optimise"], "statistic": statistic, "objective": objective},
    }


def test_statistic_of_the_sum_per_draw():
    weights = np.array([0.25, 0.75])
    draws = [np.array([1.0, 2.0, 3.0, 10.0]), np.array([4.0, 0.0, 8.0, 0.0])]
    sums = 0.25 * draws[0] + 0.75 * draws[1]  # [3.25, 0.5, 6.75, 2.5]
    assert drawn_statistic("median", weights, draws) == pytest.approx(np.median(sums))
    assert drawn_statistic("mean", weights, draws) == pytest.approx(3.25)
    assert drawn_statistic("p95", weights, draws) == pytest.approx(np.quantile(sums, 0.95))
    # not the weighted sum of the conditions' own 95 % values
    separate = 0.25 * np.quantile(draws[0], 0.95) + 0.75 * np.quantile(draws[1], 0.95)
    assert drawn_statistic("p95", weights, draws) < separate - 1.0


def test_statistics_of_a_design_on_the_model():
    values = {}
    for statistic in STATISTICS:
        config = Config.from_raw(_raw(statistic))
        cfg = parse_optimise(config)
        assert cfg.statistic == statistic
        ev = evaluate_design(config, DESIGN, cfg)
        values[statistic] = ev.objectives[0]
        # the per-condition values stay the point values whatever the statistic
        point = [float(r.wear_mass_mg) for r in ev.results]
        assert ev.per_condition["wear_mass_mg"] == point
    weights = np.array([0.25, 0.75])
    assert values["point"] == pytest.approx(float(weights @ np.array(point)), rel=1e-12)
    sums = weights @ np.array([r.draws["wear_mass_mg"] for r in ev.results])
    assert values["median"] == pytest.approx(float(np.median(sums)), rel=1e-12)
    assert values["p95"] == pytest.approx(float(np.quantile(sums, 0.95)), rel=1e-12)
    assert values["point"] < values["p95"]
    assert values["median"] < values["mean"] < values["p95"]  # the draws' right skew


def test_statistic_needs_draws():
    assert parse_optimise(Config.from_raw({**RAW, "model": {}})).statistic == "point"
    with pytest.raises(ConfigError, match=r"optimise\.statistic: 'p95' .*\[model\] uncertain"):
        parse_optimise(Config.from_raw(_raw("p95", samples=MIN_STATISTIC_SAMPLES - 1)))
    assert parse_optimise(Config.from_raw(_raw("p95", MIN_STATISTIC_SAMPLES))).statistic == "p95"
    with pytest.raises(ConfigError, match="optimise.statistic: unknown statistic 'worst'"):
        parse_optimise(Config.from_raw(_raw("worst")))
    with pytest.raises(ConfigError, match="objective 'max_p0_GPa' has no parameter draws"):
        parse_optimise(Config.from_raw(_raw("median", objective="max_p0_GPa")))
