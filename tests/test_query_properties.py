"""Properties of select (nearest within one spacing) and argmin (ok points only), for all inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from groovewear.sweeps.errors import DatasetError
from groovewear.sweeps.query import argmin, select

coordinates = st.lists(
    st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: round(v, 3)),
    min_size=2,
    max_size=12,
    unique=True,
).map(sorted)


def one_axis(values: list[float]) -> xr.Dataset:
    return xr.Dataset(
        {"status": ("x", np.zeros(len(values), dtype="int8"))},
        coords={"x": ("x", np.asarray(values), {"units": "mm"})},
        attrs={"source": "groovewear"},
    )


@settings(max_examples=60, deadline=None)
@given(coordinates, st.floats(-2e4, 2e4, allow_nan=False))
def test_select_takes_the_nearest_value_within_one_spacing(values, target):
    ds = one_axis(values)
    c = np.asarray(values)
    lo_gap, hi_gap = c[1] - c[0], c[-1] - c[-2]
    inside = c[0] <= target <= c[-1]
    near_end = (c[0] - lo_gap <= target < c[0]) or (c[-1] < target <= c[-1] + hi_gap)
    if inside or near_end:
        picked, notes = select(ds, {"x": target})
        distance = abs(float(picked["x"]) - target)
        assert distance <= np.abs(c - target).min() + 1e-12  # the nearest
        exact = distance <= 1e-9 * max(abs(target), np.abs(c).max())
        assert (notes == []) == exact
    elif abs(target - c[0]) > lo_gap * (1 + 1e-6) and abs(target - c[-1]) > hi_gap * (1 + 1e-6):
        with pytest.raises(DatasetError, match=r"out of range; x ranges .* mm"):
            select(ds, {"x": target})


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 5),
    st.integers(1, 6),
    st.data(),
)
def test_argmin_equals_brute_force_over_ok_points(n_other, n_over, data):
    shape = (n_other, n_over)
    values = np.array(
        data.draw(
            st.lists(
                st.floats(0, 100, allow_nan=False),
                min_size=n_other * n_over,
                max_size=n_other * n_over,
            )
        )
    ).reshape(shape)
    status = np.array(
        data.draw(
            st.lists(
                st.sampled_from([0, 0, 1, 2]), min_size=n_other * n_over, max_size=n_other * n_over
            )
        ),
        dtype="int8",
    ).reshape(shape)
    over = np.arange(n_over) * 2.5 + 10.0
    ds = xr.Dataset(
        {"wear": (("a", "b"), values), "status": (("a", "b"), status)},
        coords={"a": np.arange(n_other) * 1000.0, "b": over},
    )
    result = argmin(ds, "wear", "b")
    for i in range(n_other):
        ok = status[i] == 0
        assert int(result["excluded"][i]) == int((~ok).sum())
        if not ok.any():
            assert math.isnan(float(result["b_at_min"][i]))
            assert math.isnan(float(result["wear_min"][i]))
            continue
        masked = np.where(ok, values[i], np.inf)
        j = int(np.argmin(masked))  # first of equal minima, as xarray's argmin
        assert float(result["b_at_min"][i]) == over[j]
        assert float(result["wear_min"][i]) == values[i, j]
    assert result.attrs["excluded_total"] == int((status != 0).sum())
