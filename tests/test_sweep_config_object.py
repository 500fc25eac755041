"""The frozen Config (sweeps/config.py): validated once, values applied in one place, its hash
kept, the DEM table resolved; the registries of sweeps/registry.py."""

from __future__ import annotations

import hashlib
import tomllib

import numpy as np
import pytest
from helpers import standin_study, toml_text

from groovewear.sweeps import config as config_mod
from groovewear.sweeps.config import Config, load_config, to_toml
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.tables import DesignConfig, construct_checked


@pytest.fixture
def validations(monkeypatch):
    """The number of design validations since the fixture started."""
    calls = []
    real = config_mod.validate_design

    def counting(raw, source="<config>"):
        calls.append(1)
        return real(raw, source)

    monkeypatch.setattr(config_mod, "validate_design", counting)
    return calls


def test_a_sweep_validates_its_base_once_and_each_point_once(validations, tmp_path):
    from dask.distributed import Client

    from groovewear.sweeps.engine import plan_sweep, run_sweep

    config = load_config(
        None,
        [
            "model.fidelity=standin",
            "model.layers=3",
            "sweep.operating.speed_rpm=[3000, 6000]",
            "sweep.groove.span_deg=[12, 18, 24]",
        ],
    )
    assert len(validations) == 1  # the base config
    plan = plan_sweep(config)
    assert len(validations) == 1 + 6  # one per point, on the client
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        report = run_sweep(plan, tmp_path / "s.nc", client=c, batch_size=4, progress=False)
    assert report.ok == 6
    assert len(validations) == 1 + 6  # the workers (threads here) validate nothing again


def test_an_optimise_study_validates_each_trial_once(validations, write_config, tmp_path):
    from groovewear.optimise import run_optimisation

    study = standin_study(
        {"span_deg": (12, 36), "width_mm": (2.0, 3.5)},
        [
            {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.5},
            {"speed_rpm": 3000, "radial_load_N": 3000, "weight": 0.5},
        ],
        model={"layers": 3},
        n_trials=5,
        sampler="random",
    )
    path = write_config(toml_text(study), "opt.toml")
    report = run_optimisation(path, output=str(tmp_path / "o.nc"), echo=lambda s: None)
    # the base; each condition and each bound of the space once (the [optimise] table's
    # checks); each trial's design once (not once per condition); each best design once again
    assert len(validations) == 1 + 2 + 2 * 2 + 5 + len(report.best)


def test_the_config_is_frozen_and_its_tables_are_copies():
    config = load_config(None, ["groove.span_deg=30", "sweep.groove.width_mm=[2, 3]"])
    with pytest.raises(AttributeError, match="frozen"):
        config.source = "x"
    table = config["sweep"]
    table["groove"]["width_mm"].append(4)
    assert config["sweep"] == {"groove": {"width_mm": [2, 3]}}
    assert config.design.groove.span_deg == 30.0
    assert config.get_path("groove.span_deg") == 30 and config.get_path("groove.x", 1) == 1


def test_the_hash_keeps_its_definition():
    """config_sha256 is the sha256 of the resolved TOML without [output] and [execution] (a
    resume compares it). Its value for the default config moved with the defaults of
    docs/model.md 16 and 17 (the refitted laws, the materials' hardness, geometry_evolution):
    a sweep interrupted before them is refused on resume ("config differs"), as it must be,
    since its points were computed by the elastic model."""
    assert load_config(None).sha256 == (
        "06e84289ec384cb8f378e2bdf7f2473a97307e0c5c574f1ea3cff6c60b1a9f9a"
    )
    resolved = {
        k: v for k, v in load_config(None).resolved.items() if k not in ("output", "execution")
    }
    assert load_config(None).sha256 == hashlib.sha256(to_toml(resolved).encode()).hexdigest()
    # [output] and [execution] are not hashed; the stored TOML is the resolved config
    config = load_config(None, ["output.path=x.nc", "execution.workers=4"])
    assert config.sha256 == load_config(None).sha256
    assert tomllib.loads(config.toml)["groove"]["width_mm"] == 3.0


def test_apply_validates_and_names_the_key():
    config = load_config(None)
    assert config.apply({"groove.width_mm": 2}).design.groove.width_mm == 2.0
    with pytest.raises(ConfigError, match=r"<config>: groove.width_mm: must be less than"):
        config.apply({"groove.width_mm": 7})
    with pytest.raises(ConfigError, match=r"materials.ring.E_GPa: 'ring' is a value"):
        load_config(None, ['materials.ring="steel-45"']).apply({"materials.ring.E_GPa": 200})


@pytest.mark.parametrize(
    "values",
    [
        {"operating.speed_rpm": 1000, "groove.span_deg": 8},
        {"model.damage_law": "weibull"},
        {"model.damage_law": "threshold", "model.layers": 3},
        {"materials.ring": {"E_GPa": 200, "nu": 0.3, "density_kg_m3": 7800, "hardness_HV": 200}},
        {"model.fidelity": "dem", "model.dem": {"preset": "reduced", "mass_scaling": 10}},
        {"bearing.balls": 9, "model.impact_coefficient": 3},
    ],
)
def test_a_checked_point_is_the_validated_point(values):
    config = load_config(None, ["model.profiles=true"])
    checked, validated = config.apply_checked(values), config.apply(values)
    assert checked.params == validated.params
    assert checked.design.model_dump() == validated.design.model_dump()
    for table in ("bearing", "groove", "operating", "model"):
        a, b = getattr(checked.design, table), getattr(validated.design, table)
        assert a.model_fields_set == b.model_fields_set
        assert {k: type(v) for k, v in a} == {k: type(v) for k, v in b}
    assert construct_checked(DesignConfig, {}) == DesignConfig()


def test_a_dem_config_stores_the_dem_defaults_and_reads_back_the_same():
    from groovewear.model.dem import reduced

    config = load_config(None, ["model.fidelity=dem", 'model.dem.preset="reduced"'])
    stored = tomllib.loads(config.toml)["model"]["dem"]
    from groovewear.sweeps.tables import DEM_FIELDS

    # the preset and every key but the three whose default is None ("the material's"): TOML
    # has no null
    assert len(DEM_FIELDS) == 28
    assert stored["depth_mm"] == 0.1 and stored["pass_bins"] == 8
    assert len(stored) == 1 + 28 - 3
    assert config.params.dem == reduced()
    again = Config.from_raw(tomllib.loads(config.toml))
    assert again.params == config.params and again.sha256 == config.sha256
    # fidelity "dem" without a [model.dem] table: paper B's, stored in full
    assert (
        tomllib.loads(load_config(None, ["model.fidelity=dem"]).toml)["model"]["dem"]["preset"]
        == "paper-b"
    )


def test_defaults_come_from_the_model_and_restitution_keeps_its_config_value():
    from groovewear.model.parameters import Material

    config = load_config(
        None, ["materials.ring={E_GPa = 200, nu = 0.3, density_kg_m3 = 7800, hardness_HV = 200}"]
    )
    assert config.params.bearing.pitch_diameter == 42.5e-3
    assert config.params.ring.restitution == 0.5  # what configs always gave, not Material's
    assert Material("x", 1.0, 0.3, 1.0).restitution == 0.56


def test_registries():
    from groovewear.model.outputs import DIM_COORDS
    from groovewear.sweeps import registry

    assert registry.EXTRA_DIMS == tuple(DIM_COORDS)
    assert "pass_bin" in registry.EXTRA_DIMS and "pass_bin" in registry.RESERVED_DIMS
    assert registry.STATUS_FLAG_MEANINGS == "ok infeasible error"
    assert registry.STATUS_FLAG_VALUES.tolist() == [0, 1, 2]
    assert registry.STATUS_FLAG_VALUES.dtype == np.int8 and registry.STATUS_OK == 0
    assert registry.units_of("model.dem.ramp_time_us") == "us"
    assert registry.key_attrs("groove.span_deg") == {
        "units": "degree",
        "long_name": "groove span angle",
        "config_path": "groove.span_deg",
    }
