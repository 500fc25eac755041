"""The [model.dem] config table (sweeps/dem_config.py)."""

from __future__ import annotations

import dataclasses

import pytest

from groovewear.model.dem import DemParams, reduced
from groovewear.sweeps.dem_config import (
    dem_params_from_raw,
    to_dem_params,
    validate_dem_table,
)
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.tables import DemTable


def test_empty_table_gives_paper_b_defaults():
    assert to_dem_params(DemTable()) == DemParams()
    assert dem_params_from_raw({}) is None
    assert dem_params_from_raw({"model": {"dem": {}}}) == DemParams()


def test_units_become_si_and_preset_is_overridden_by_given_keys():
    table = validate_dem_table(
        {
            "preset": "reduced",
            "particle_diameter_mm": 0.05,
            "tensile_strength_MPa": 1500,
            "ramp_time_us": 12,
            "bond_modulus_GPa": 200,
            "pass_bins": 4,
        }
    )
    dem = to_dem_params(table)
    base = reduced()
    assert dem.particle_diameter == pytest.approx(0.05e-3)
    assert dem.tensile_strength == pytest.approx(1.5e9)
    assert dem.ramp_time == pytest.approx(12e-6)
    assert dem.bond_modulus == pytest.approx(200e9)
    assert dem.pass_bins == 4
    # untouched keys keep the preset's values, not paper B's
    assert dem.depth == base.depth and dem.mass_scaling == base.mass_scaling
    assert dem.shear_strength == base.shear_strength


def test_round_trip_of_every_default_key():
    table = DemTable()
    explicit = validate_dem_table(
        {k: v for k, v in table.model_dump().items() if v is not None and k != "preset"}
    )
    got, want = to_dem_params(explicit), DemParams()
    for name, value in dataclasses.asdict(want).items():
        if value is None:
            assert getattr(got, name) is None, name
        else:
            assert getattr(got, name) == pytest.approx(value, rel=1e-12), name


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"particle_size": 1}, r"f.toml: model.dem.particle_size: unknown key; allowed: preset, "),
        ({"mass_scaling": "10"}, r"f.toml: model.dem.mass_scaling: input should be a valid number"),
        (
            {"particle_diameter_mm": 0},
            r"model.dem.particle_diameter_mm = 0: must be a finite number between 0.001 and 0.5",
        ),
        ({"preset": "big"}, r"model.dem.preset: input should be 'paper-b' or 'reduced'"),
        ({"pass_bins": 2.5}, r"model.dem.pass_bins: input should be a valid integer"),
        (
            {"time_step_fraction": 2},
            r"model.dem.time_step_fraction = 2: must be a finite number between 0 and 1",
        ),
        (
            {"mass_scaling": 0.5},
            r"model.dem.mass_scaling = 0.5: must be a finite number between 1 and 100000",
        ),
    ],
)
def test_bad_keys_are_rejected_with_the_full_key(data, message):
    with pytest.raises(ConfigError, match=message):
        validate_dem_table(data, "f.toml")


def test_the_window_behind_the_ball_is_a_config_key() -> None:
    from groovewear.sweeps.config import Config

    raw = {
        "model": {"fidelity": "dem", "dem": {"preset": "reduced", "active_length_behind_mm": 0.3}}
    }
    assert Config.from_raw(raw, "t").params.dem.active_length_behind == pytest.approx(
        3e-4, rel=1e-15
    )
    default = Config.from_raw({"model": {"fidelity": "dem"}}, "t").params.dem
    assert default.active_length_behind == 0.25e-3  # the preset's, exactly
