"""The [sweep] table: axes, ranges, sampling modes, points, validation of every point."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import sampled_sweep

from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.grid import parse_sweep, validate_points
from groovewear.sweeps.registry import long_name_of, units_of


def sweep_of(table: dict, **base):
    return parse_sweep({**base, "sweep": table}, "t.toml")


def test_list_and_range_axes_expand_in_config_order_c_order():
    s = sweep_of(
        {
            "operating": {
                "speed_rpm": [3000, 4000],
                "radial_load_N": {"start": 1000, "stop": 3000, "num": 3},
            },
            "groove": {"span_deg": {"start": 12, "stop": 36, "step": 12}},
        }
    )
    assert s.dims == ("speed_rpm", "radial_load_N", "span_deg")
    assert s.shape == (2, 3, 3) and s.n_points == 18
    assert s.coords()["radial_load_N"].tolist() == [1000, 2000, 3000]
    assert s.coords()["span_deg"].tolist() == [12, 24, 36]
    # C order: the last axis varies fastest
    assert s.point_values(0) == {
        "operating.speed_rpm": 3000,
        "operating.radial_load_N": 1000,
        "groove.span_deg": 12,
    }
    assert s.point_values(1)["groove.span_deg"] == 24
    assert s.point_values(17) == {
        "operating.speed_rpm": 4000,
        "operating.radial_load_N": 3000,
        "groove.span_deg": 36,
    }
    point = s.point_config(4)
    assert point["operating"] == {"speed_rpm": 3000, "radial_load_N": 2000}
    assert point["groove"] == {"span_deg": 24}
    assert point.design.operating.radial_load_N == 2000.0
    assert point.design.groove.span_deg == 24.0 and point.design.groove.width_mm == 3.0


def test_step_range_includes_stop_when_it_lands_on_it():
    s = sweep_of({"groove": {"span_deg": {"start": 0.1, "stop": 0.7, "step": 0.2}}})
    assert s.coords()["span_deg"].tolist() == [0.1, 0.3, 0.5, 0.7]
    s = sweep_of({"groove": {"width_mm": {"start": 1.0, "stop": 4.8, "step": 0.2}}})
    values = s.coords()["width_mm"]
    assert values.size == 20 and values[-1] == 4.8 and values[1] == 1.2
    # does not land: stop left out
    s = sweep_of({"groove": {"span_deg": {"start": 0, "stop": 1, "step": 0.3}}})
    assert s.coords()["span_deg"].tolist() == [0.0, 0.3, 0.6, 0.9]
    # descending
    s = sweep_of({"operating": {"speed_rpm": {"start": 6000, "stop": 3000, "step": -1000}}})
    assert s.coords()["speed_rpm"].tolist() == [6000, 5000, 4000, 3000]


def test_num_range_is_linspace_and_integer_ranges_stay_integers():
    s = sweep_of({"groove": {"width_mm": {"start": 1.0, "stop": 3.0, "num": 7}}})
    np.testing.assert_allclose(s.coords()["width_mm"], np.linspace(1, 3, 7), rtol=0, atol=1e-12)
    s = sweep_of({"model": {"layers": {"start": 4, "stop": 12, "step": 4}}})
    assert s.coords()["layers"].tolist() == [4, 8, 12]
    assert all(isinstance(v, int) for v in s.axes[0].values)


def test_sobol_and_lhs_are_seeded_scaled_and_stratified():
    table = sampled_sweep("sobol", 16, 3, "groove", span_deg=(10, 30.0), width_mm=(1.0, 3.0))
    a, b = sweep_of(table), sweep_of(table)
    assert a.dims == ("sample",) and a.shape == (16,)
    np.testing.assert_array_equal(a.coords()["span_deg"], b.coords()["span_deg"])
    span = a.coords()["span_deg"]
    assert span.min() >= 10 and span.max() <= 30
    c = sweep_of({**table, "seed": 4})
    assert not np.array_equal(span, c.coords()["span_deg"])
    assert a.point_values(5) == {
        "groove.span_deg": span[5],
        "groove.width_mm": a.coords()["width_mm"][5],
    }
    lhs = sweep_of({**table, "mode": "lhs", "samples": 10})
    width = lhs.coords()["width_mm"]
    # Latin hypercube: exactly one sample in each of the 10 equal bins of every axis
    assert sorted(np.floor((width - 1.0) / 0.2).astype(int).tolist()) == list(range(10))


def test_points_mode_takes_base_values_for_missing_paths():
    s = sweep_of(
        {
            "mode": "points",
            "points": [
                {"operating": {"speed_rpm": 3000, "radial_load_N": 2000}},
                {"operating.speed_rpm": 4000},
            ],
        },
        operating={"radial_load_N": 2500},
    )
    assert s.dims == ("point",) and s.shape == (2,)
    assert s.coords()["speed_rpm"].tolist() == [3000, 4000]
    assert s.coords()["radial_load_N"].tolist() == [2000, 2500]


def test_units_and_long_names_from_key_suffix():
    assert units_of("span_deg") == "degree"
    assert units_of("speed_rpm") == "rpm"
    assert units_of("clearance_um") == "um"
    assert units_of("radial_load_N") == "N"
    assert units_of("duration_h") == "h"
    assert units_of("outer_ring_mass_g") == "g"
    assert units_of("balls") == "1"
    assert long_name_of("operating.speed_rpm") == "inner ring speed, revolutions per minute"


def test_validate_points_reports_max_layers_and_fidelity():
    s = sweep_of({"model": {"layers": [4, 16]}}, model={"fidelity": "standin"})
    summary = validate_points(s, "t.toml")
    assert (summary.n_points, summary.max_layers, summary.fidelity) == (2, 16, "standin")


@pytest.mark.parametrize(
    "table, match",
    [
        ({"operating": {"speed_rpm": []}}, r"sweep\.operating\.speed_rpm: empty axis"),
        (
            {"groove": {"span_deg": {"start": 1, "stop": 5, "step": 0}}},
            r"span_deg\.step: must not be 0",
        ),
        ({"groove": {"span_deg": {"start": 5, "stop": 1, "step": 1}}}, r"span_deg\.step: .*empty"),
        ({"groove": {"span_deg": {"start": 5, "stop": 1}}}, r"span_deg: a range needs exactly"),
        (
            {"groove": {"span_deg": {"start": 1, "stop": 5, "num": 0}}},
            r"span_deg\.num: expected an integer >= 1",
        ),
        ({"groove": {"span_deg": [10, 10]}}, r"span_deg: duplicate values"),
        ({"groove": {"span_deg": 24}}, r"span_deg: expected a list of values or a range"),
        (
            {"materials": {"ring": {"E_GPa": [200, 210]}, "ball": {"E_GPa": [300, 310]}}},
            r"duplicate axis name 'E_GPa'",
        ),
        ({"model": {"fidelity": ["analytic", "dem"]}}, r"sweep\.model\.fidelity: cannot be swept"),
        (
            {"mode": "random"},
            r"sweep\.mode: expected one of \"grid\", \"sobol\", \"lhs\", \"points\"",
        ),
        ({"speed_rpm": [1, 2]}, r"sweep\.speed_rpm: unknown key; allowed: mode"),
        ({"groove": {"span_deg": [10]}, "samples": 4}, r"sweep\.samples: only used with mode"),
        (
            {"mode": "sobol", "groove": {"span_deg": {"start": 10, "stop": 20}}},
            r"sweep\.samples: .*needs samples",
        ),
        (
            {"mode": "lhs", "samples": 4, "groove": {"span_deg": [10, 20]}},
            r"sweep\.groove\.span_deg: mode = \"lhs\" samples ranges",
        ),
        ({"mode": "points"}, r"sweep\.points: mode = \"points\" needs"),
        ({"mode": "points", "points": [{"sweep.x": 1}]}, r"not a design key"),
    ],
)
def test_bad_sweep_tables_raise_naming_the_key(table, match):
    with pytest.raises(ConfigError, match=match):
        sweep_of(table)


def test_first_bad_point_is_reported_with_key_and_value():
    s = sweep_of({"groove": {"span_deg": [20, 179, 200, 250]}})
    with pytest.raises(
        ConfigError,
        match=r"t\.toml: groove\.span_deg = 200: must be a finite number between 0 and 180 "
        r"\(both excluded\) \(sweep point 2: span_deg=200\)",
    ):
        validate_points(s, "t.toml")
    s = sweep_of({"groove": {"spam_deg": [20]}})
    with pytest.raises(ConfigError, match=r"groove\.spam_deg: unknown key; allowed: span_deg"):
        validate_points(s, "t.toml")
    # cross-field rule: width below the ball diameter
    s = sweep_of({"groove": {"width_mm": [3.0, 6.4]}})
    with pytest.raises(
        ConfigError, match=r"groove\.width_mm: must be less than bearing\.ball_diameter_mm"
    ):
        validate_points(s, "t.toml")
