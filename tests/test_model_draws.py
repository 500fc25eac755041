"""The rate-impact law over K parameter draws at once (docs/model.md 13, model.damage's
rate_impact_draws): with one exponent for every draw (the calibration holds m) the powered
columns are computed once; with exponents that differ, per draw. Both equal the law applied
draw by draw."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from groovewear.model import Params, force_field
from groovewear.model.damage import rate_impact, rate_impact_draws


@pytest.fixture(scope="module")
def field():
    params = Params().with_(operating={"radial_load": 2500.0})
    return params, force_field(params)


@pytest.mark.parametrize("spread", [0.0, 0.25])
def test_draws_equal_the_law_draw_by_draw(field, spread):
    params, ff = field
    num = params.numerics
    K = 12
    a = num.rate_coefficient * np.linspace(0.5, 2.0, K)
    # spread 0: one exponent (the held m, the shortcut); otherwise one per draw
    m = num.rate_exponent + spread * np.linspace(-1.0, 1.0, K)
    b = num.impact_coefficient_used * np.linspace(0.8, 1.2, K)
    cycles = ff.pass_frequency * params.operating.duration
    drawn = rate_impact_draws(ff, cycles, a, m, b)
    assert drawn.parts.shape == (K, 5)
    for k in range(K):
        numerics = replace(
            num,
            rate_coefficient=float(a[k]),
            rate_exponent=float(m[k]),
            impact_coefficient=float(b[k]),
        )
        one = rate_impact(replace(ff, surface=replace(ff.surface, _cache={})), cycles, numerics)
        np.testing.assert_allclose(drawn.parts[k], one.parts, rtol=1e-12)
        np.testing.assert_allclose(drawn.impact[k], one.impact, rtol=1e-12)
        assert drawn.deepest[k] == pytest.approx(one.deepest, rel=1e-12)
        assert drawn.mean_depth[k] == pytest.approx(one.mean_depth, rel=1e-12)
        assert drawn.mean_depth[k] > 0.0
    # the draws differ: wear grows with the rate coefficient
    assert np.all(np.diff(drawn.parts.sum(axis=1)) > 0) or spread > 0


def test_no_pass_removes_nothing(field):
    _, ff = field
    drawn = rate_impact_draws(ff, 0.5, np.ones(3), np.full(3, 9.0), np.ones(3))
    assert not drawn.parts.any() and not drawn.impact.any()
