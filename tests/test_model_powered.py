"""The surface laws' powered columns (model.damage's _Powered, docs/model.md 11.1): the compiled
sort and sums equal numpy's stable argsort, reversed cumulative sums and weighted bincount,
also for group indices beyond the named parts (callers that sum by other groups)."""

from __future__ import annotations

import numpy as np
import pytest

from groovewear.model import damage


@pytest.mark.parametrize("top", [4, 40])
def test_powered_columns_equal_numpy(top):
    rng = np.random.default_rng(top)
    n = 500
    force = rng.choice(rng.uniform(1.0, 5.0, 150), n)  # many equal forces: ties in g
    weight = rng.uniform(0.0, 2.0, n)
    part = rng.integers(0, top + 1, n)
    cols = damage.SurfaceColumns(force, weight, part, np.zeros(2))
    pw = damage._Powered(cols, 9.0, 2.0)
    g = (force / 2.0) ** 9.0
    order = np.argsort(g, kind="stable")
    np.testing.assert_array_equal(pw.g, g[order])
    np.testing.assert_array_equal(pw.w, weight[order])
    np.testing.assert_array_equal(pw.part, part[order])
    np.testing.assert_array_equal(pw.sw, np.append(np.cumsum(weight[order][::-1])[::-1], 0.0))
    wg = weight[order] * g[order]
    np.testing.assert_array_equal(pw.swg, np.append(np.cumsum(wg[::-1])[::-1], 0.0))
    sums = np.bincount(part, weights=g * weight, minlength=len(damage.PARTS))
    assert pw.part_sums.shape == (max(len(damage.PARTS), top + 1),)
    np.testing.assert_array_equal(pw.part_sums, sums)


def test_negative_parts_are_refused():
    cols = damage.SurfaceColumns(np.ones(2), np.ones(2), np.array([0, -1]), np.zeros(2))
    with pytest.raises(ValueError, match="non-negative"):
        damage._Powered(cols, 9.0, 1.0)
