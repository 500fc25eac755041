"""Materials' hardness and the ring's hardness in the damage laws (docs/model.md 16.1, 16.4):
the presets, H in Pa, the bond strength's and the impact coefficient's factors, the config's
``hardness_HV`` (required for a custom ring, stored with the run), the calibration material's
results unchanged, and a bearing-steel ring wearing less than a 45-steel ring at paper A's six
tests."""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr

from groovewear.model import bonds, damage, evaluate
from groovewear.model.bonds import (
    bond_strength,
    bond_strength_factor,
    impact_coefficient_factor,
    paper_eq12_strength,
)
from groovewear.model.constants import BOND_STRENGTH_REF, HV_REF, HV_TO_PA
from groovewear.model.outputs import output_specs
from groovewear.model.parameters import MATERIALS, Numerics, Params
from groovewear.model.wear import force_field
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import Config, load_config
from groovewear.sweeps.engine import plan_sweep, run_sweep
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.testdata import default_data, read_tests

STEEL_45 = MATERIALS["steel-45"]
BEARING = MATERIALS["bearing-steel"]
#: 45 steel's elastic constants with bearing steel's hardness: the hardness alone differs
HARD_45 = replace(STEEL_45, name="steel-45 at 750 HV", hardness_HV=750.0)
LIGHT = {"layers": 4, "cage_steps": 6}
CUSTOM_RING = "{E_GPa = 209, nu = 0.269, density_kg_m3 = 7850%s}"
MISSING = r"materials\.ring\.hardness_HV: required key missing .*between 50 and 3000 HV"


# ---------------------------------------------------------------------------------------------
# the materials (docs/model.md 16.1)


def test_presets_carry_their_handbook_hardness() -> None:
    assert STEEL_45.hardness_HV == 200.0 == HV_REF  # the calibration material
    assert BEARING.hardness_HV == 750.0
    assert MATERIALS["si3n4"].hardness_HV == 1500.0


def test_hardness_in_pascal() -> None:
    assert HV_TO_PA == 9.807e6
    assert STEEL_45.hardness == pytest.approx(1.9614e9, rel=1e-15)
    assert BEARING.hardness == pytest.approx(7.35525e9, rel=1e-15)
    assert MATERIALS["si3n4"].hardness == pytest.approx(14.7105e9, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# the laws' factors (docs/model.md 16.4)


def test_bond_strength_is_paper_a_for_45_steel_and_scales_with_hv_plus_120() -> None:
    num = Numerics()
    assert bond_strength_factor(STEEL_45) == 1.0
    assert bond_strength(num, STEEL_45) == BOND_STRENGTH_REF == 36.8858
    assert bond_strength_factor(BEARING) == pytest.approx(870.0 / 320.0, rel=1e-15)
    assert bond_strength(num, BEARING) == pytest.approx(36.8858 * 870 / 320, rel=1e-14)
    # the particle size still enters as (d / d_ref)^2
    half = replace(num, particle_diameter=0.05e-3)
    assert bond_strength(half, BEARING) == pytest.approx(36.8858 * 870 / 320 / 4, rel=1e-14)
    # a given F_b,ref is the 45-steel bond: scaled alike
    given = replace(num, bond_strength=30.0)
    assert bond_strength(given, HARD_45) == pytest.approx(30.0 * 870 / 320, rel=1e-14)


def test_paper_eq12_keeps_its_own_material_dependence() -> None:
    num = replace(Numerics(), bond_strength_mode="paper_eq12")
    d = num.particle_diameter
    assert bond_strength(num, HARD_45) == bond_strength(num, STEEL_45)
    assert bond_strength(num, HARD_45) == paper_eq12_strength(d, STEEL_45)


def test_impact_coefficient_factor_is_h_ref_over_h() -> None:
    assert impact_coefficient_factor(STEEL_45) == 1.0
    assert impact_coefficient_factor(BEARING) == pytest.approx(200.0 / 750.0, rel=1e-15)
    assert impact_coefficient_factor(MATERIALS["si3n4"]) == pytest.approx(200 / 1500, rel=1e-15)


@pytest.fixture(scope="module")
def steel_field():
    """A light force field of paper A's design on 45 steel, 2000 N, 6000 rpm."""
    return force_field(Params(ring=STEEL_45).with_(numerics=LIGHT))


@pytest.mark.parametrize("law", ["rate-impact", "weibull"])
def test_the_laws_impact_removal_scales_with_h_ref_over_h(steel_field, law: str) -> None:
    # the weibull law's shipped b is 0 (no impacts): a given b
    law_numerics = {"damage_law": law, "impact_coefficient": 1.5}
    field = replace(steel_field, params=steel_field.params.with_(numerics=law_numerics))
    hard = replace(field, params=replace(field.params, ring=HARD_45))
    cycles = field.pass_frequency * 3 * 3600.0
    num = field.params.numerics
    soft_removal = damage.removal(field, cycles, num)
    hard_removal = damage.removal(hard, cycles, num)
    b = num.impact_coefficient_used
    np.testing.assert_allclose(
        soft_removal.impact, b * cycles * field.surface.impact_energy, rtol=1e-14
    )
    np.testing.assert_allclose(hard_removal.impact, soft_removal.impact * 200 / 750, rtol=1e-14)
    assert np.all(hard_removal.impact > 0)
    # the quasi-static removal reads F_b, which this test holds: unchanged
    np.testing.assert_array_equal(hard_removal.parts, soft_removal.parts)


def test_the_drawn_law_scales_its_impacts_alike(steel_field) -> None:
    hard = replace(steel_field, params=replace(steel_field.params, ring=HARD_45))
    cycles = steel_field.pass_frequency * 3 * 3600.0
    a, m, b = np.array([5e-8, 6e-8]), np.array([2.9, 3.1]), np.array([1.5, 1.7])
    soft_drawn = damage.rate_impact_draws(steel_field, cycles, a, m, b)
    hard_drawn = damage.rate_impact_draws(hard, cycles, a, m, b)
    np.testing.assert_allclose(hard_drawn.impact, soft_drawn.impact * 200 / 750, rtol=1e-14)
    np.testing.assert_allclose(
        soft_drawn.impact, (b * cycles)[:, None] * steel_field.surface.impact_energy, rtol=1e-14
    )


def test_the_force_field_carries_the_rings_bond_strength() -> None:
    p = Params(ring=HARD_45).with_(numerics=LIGHT)
    assert force_field(p).F_b == pytest.approx(36.8858 * 870 / 320, rel=1e-14)
    assert evaluate(p).bond_strength_N == pytest.approx(36.8858 * 870 / 320, rel=1e-14)


def test_45_steel_gives_the_unscaled_code_path_exactly(monkeypatch) -> None:
    """At the calibration material the factors are exactly 1: every output equals the one of
    the code without them (both factors replaced by 1)."""
    p = Params(ring=STEEL_45)
    scaled = evaluate(p)
    monkeypatch.setattr(bonds, "bond_strength_factor", lambda ring: 1.0)
    monkeypatch.setattr(damage, "impact_coefficient_factor", lambda ring: 1.0)
    unscaled = evaluate(p)
    assert bond_strength(Numerics(), BEARING) == 36.8858  # the factors are replaced
    assert scaled.bond_strength_N == 36.8858
    for spec in output_specs(profiles=False):
        np.testing.assert_array_equal(
            getattr(scaled, spec.name), getattr(unscaled, spec.name), err_msg=spec.name
        )


@pytest.mark.parametrize("law", ["rate-impact", "weibull", "threshold"])
def test_a_bearing_steel_ring_wears_less_at_each_of_paper_a_tests(law: str) -> None:
    tests = read_tests(default_data())
    assert len(tests) == 6
    for t in tests:
        wear = {}
        for ring in ("steel-45", "bearing-steel"):
            p = Params(ring=MATERIALS[ring]).with_(
                operating={"speed": t.speed, "radial_load": t.radial_load, "duration": t.duration},
                numerics={"damage_law": law},
            )
            result = evaluate(p)
            assert result.status == "ok"
            wear[ring] = result.wear_mass_mg
        assert wear["steel-45"] > 0.5, t.name  # paper A's tests wear 2 to 9 mg
        # less, and by more than the elastic constants alone give (0.997 without 16.4)
        assert wear["bearing-steel"] < 0.8 * wear["steel-45"], (t.name, wear)


# ---------------------------------------------------------------------------------------------
# the config (docs/model.md 1, 16.1)


def test_a_custom_ring_without_hardness_is_an_input_error() -> None:
    with pytest.raises(ConfigError, match=MISSING):
        load_config(None, [f"materials.ring={CUSTOM_RING % ''}"])
    with pytest.raises(
        ConfigError, match=r"materials\.ring\.hardness_HV = 20: must be a finite number between 50"
    ):
        load_config(None, [f"materials.ring={CUSTOM_RING % ', hardness_HV = 20'}"])
    with pytest.raises(ConfigError, match=r"materials\.ball\.hardness_HV = 5000: .*and 3000"):
        load_config(None, [f"materials.ball={CUSTOM_RING % ', hardness_HV = 5000'}"])


def test_evaluate_refuses_a_custom_ring_without_hardness(tmp_path, capsys, monkeypatch) -> None:
    from groovewear import model

    def refuse(*args, **kwargs):
        raise AssertionError("the model was evaluated for a bad config")

    monkeypatch.setattr(model, "evaluate", refuse)
    config = tmp_path / "ring.toml"
    config.write_text("[materials.ring]\nE_GPa = 209\nnu = 0.269\ndensity_kg_m3 = 7850\n")
    code = main(["evaluate", str(config)])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n"), captured.err
    assert re.search(MISSING, captured.err) and str(config) in captured.err


def test_a_custom_ball_without_hardness_does_not_flow_and_a_ring_keeps_its_value() -> None:
    config = load_config(
        None,
        [
            f"materials.ring={CUSTOM_RING % ', hardness_HV = 300'}",
            "materials.ball={E_GPa = 310, nu = 0.29, density_kg_m3 = 3120}",
        ],
    )
    assert config.params.ring.hardness_HV == 300.0
    assert config.params.ring.hardness == pytest.approx(300 * 9.807e6, rel=1e-15)
    assert math.isinf(config.params.ball.hardness_HV)
    stored = tomllib.loads(config.toml)["materials"]
    assert stored["ring"]["hardness_HV"] == 300.0 and "hardness_HV" not in stored["ball"]
    again = Config.from_raw(tomllib.loads(config.toml))
    assert again.params == config.params and again.sha256 == config.sha256
    # a preset ring carries its hardness without a table
    assert load_config(None, ['materials.ring="steel-45"']).params.ring.hardness_HV == 200.0


def test_a_sweep_over_the_rings_hardness_stores_it(tmp_path, dask_client) -> None:
    raw = {
        "materials": {
            "ring": {"E_GPa": 209, "nu": 0.269, "density_kg_m3": 7850, "hardness_HV": 300}
        },
        "model": {"layers": 4, "cage_steps": 6},
        "sweep": {"materials": {"ring": {"hardness_HV": [200, 750]}}},
    }
    out = tmp_path / "hardness.nc"
    report = run_sweep(plan_sweep(raw, "hardness.toml"), out, client=dask_client, progress=False)
    assert report.ok == 2
    ds = xr.load_dataset(out)
    assert ds["hardness_HV"].values.tolist() == [200.0, 750.0]
    assert ds["hardness_HV"].attrs["units"] == "kgf mm-2"
    assert ds["hardness_HV"].attrs["long_name"] == "ring Vickers hardness"
    stored = tomllib.loads(ds.attrs["config"])
    assert stored["materials"]["ring"]["hardness_HV"] == 300
    assert Config.from_raw(stored).params.ring.hardness_HV == 300.0
    wear = ds["wear_mass_mg"].values
    expected = [
        evaluate(
            Params(ring=replace(STEEL_45, name="ring", restitution=0.5, hardness_HV=hv)).with_(
                numerics={"layers": 4, "cage_steps": 6}
            )
        ).wear_mass_mg
        for hv in (200.0, 750.0)
    ]
    np.testing.assert_allclose(wear, expected, rtol=1e-12)
    assert wear[1] < wear[0]
