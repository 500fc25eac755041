"""The DEM groove pass end to end on a tiny region (docs/dem.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from groovewear.model.dem import DemParams, DemResult, evaluate_dem, reduced
from groovewear.model.dem.outputs import DIM_COORDS
from groovewear.model.groove import groove_geometry
from groovewear.model.outputs import REGIONS, SIDES, output_specs
from groovewear.model.parameters import Params

#: a tiny region: coarse particles, heavy mass scaling; seconds to run
TINY = dataclasses.replace(
    reduced(),
    particle_diameter=50e-6,
    depth=0.11e-3,
    mass_scaling=1000.0,
    pass_bins=5,
    tensile_strength=1.0e9,
    shear_strength=1.0e9,
)


@pytest.fixture(scope="module")
def tiny_result() -> DemResult:
    return evaluate_dem(Params(dem=TINY))


def test_tiny_pass_runs_and_its_counts_add_up(tiny_result):
    r = tiny_result
    assert r.status == "ok", r.message
    assert "mass scaling 1000" in r.message
    assert r.mass_scaling == 1000.0
    assert r.broken_bonds > 0
    # every broken bond is in one pass bin; the groove zone's bonds in one region and one side
    assert r.broken_bonds_pass.sum() == r.broken_bonds
    assert r.broken_bonds_region.sum() + r.broken_bonds_raceway == r.broken_bonds
    assert r.broken_bonds_side.sum() == r.broken_bonds_region.sum()
    assert [r.broken_bonds_entry, r.broken_bonds_middle, r.broken_bonds_exit] == list(
        r.broken_bonds_region
    )
    assert [r.broken_bonds_loaded, r.broken_bonds_other] == list(r.broken_bonds_side)
    assert r.broken_bond_fraction == pytest.approx(r.broken_bonds / r.bonds)
    assert r.broken_bonds_pass.shape == (TINY.pass_bins,)
    assert r.time_step_s == pytest.approx(TINY.time_step_fraction * r.critical_time_step_s)
    assert 0 < r.fixed_particles < r.particles
    assert r.particle_steps_per_s == pytest.approx(r.particles * r.steps / r.cpu_time_s)
    assert r.cpu_time_s > 0 and r.wall_time_s > 0


def test_tiny_pass_physics(tiny_result):
    r = tiny_result
    p = Params()
    # the ball drops into the recess, by less than on sharp edges (the fillets hold it higher)
    drop_sharp = groove_geometry(p).drop * 1e6
    assert 0.2 * drop_sharp < r.ball_drop_um < 1.2 * drop_sharp
    # the groove unloads the ball: in the middle it carries a fraction of the end loads
    peak = r.peak_ball_force_region_N
    assert peak[1] < 0.3 * min(peak[0], peak[2])
    # at the ends it carries about the quasi-static ball load of the load distribution
    assert peak[0] == pytest.approx(r.inner_ring_load_entry_N, rel=0.25)
    assert peak[2] == pytest.approx(r.inner_ring_load_exit_N, rel=0.25)
    # the contact angle loads the +y side: the groove's broken bonds lie there
    assert r.broken_bonds_loaded >= r.broken_bonds_other


def test_infeasible_geometry_is_a_status_not_an_exception():
    wide = Params(dem=TINY).with_(groove={"width": 7.0e-3})
    r = evaluate_dem(wide)
    assert r.status == "infeasible"
    assert "groove width 7 mm >= ball diameter 6.35 mm" in r.message
    assert r.broken_bonds_pass.shape == (TINY.pass_bins,)
    assert np.isnan(r.broken_bonds) and np.isnan(r.broken_bonds_region).all()


def test_region_too_short_and_too_many_steps_are_infeasible():
    short = Params(dem=dataclasses.replace(TINY, outside_length=0.1e-3))
    r = evaluate_dem(short)
    assert r.status == "infeasible"
    assert r.message.startswith("dem.outside_length (0.1 mm) must be at least")
    capped = Params(dem=dataclasses.replace(TINY, max_steps=100))
    r = evaluate_dem(capped)
    assert r.status == "infeasible"
    assert "above dem.max_steps (100)" in r.message


def test_failed_result_has_every_output_with_fixed_dims():
    r = DemResult.failed("error", "boom", Params(dem=dataclasses.replace(TINY, pass_bins=7)))
    assert (r.status, r.message) == ("error", "boom")
    sizes = {"region": len(REGIONS), "side": len(SIDES), "pass_bin": 7}
    specs = output_specs(result_type=DemResult)
    assert {s.name for s in specs} >= {"broken_bonds", "steps", "mass_scaling", "particles"}
    for spec in specs:
        value = getattr(r, spec.name)
        if spec.dims:
            assert value.shape == (sizes[spec.dims[0]],), spec.name
        assert np.isnan(value).all(), spec.name
    assert DIM_COORDS["pass_bin"] is None
    # the default has paper B's particle size
    assert DemResult.failed("infeasible", "x").broken_bonds_pass.shape == (DemParams().pass_bins,)
    assert DemParams().particle_diameter == 0.02e-3


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"particle_diameter": 0.0}, r"dem.particle_diameter: must be > 0, got 0.0"),
        ({"mass_scaling": -1.0}, r"dem.mass_scaling: must be > 0"),
        ({"time_step_fraction": 1.5}, r"dem.time_step_fraction: must be in \(0, 1\]"),
        ({"pass_bins": 0}, r"dem.pass_bins: must be >= 1, got 0"),
        ({"restitution_ball": 1.2}, r"dem.restitution_ball: must be in \(0, 1\]"),
        ({"bond_damping": -0.1}, r"dem.bond_damping: must be >= 0"),
        ({"bond_modulus": 0.0}, r"dem.bond_modulus: must be > 0"),
    ],
)
def test_dem_params_reject_bad_values(change, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(DemParams(), **change)


def test_default_bond_strength_is_model_md_10_equivalent_stress():
    d_ref = 0.1e-3
    assert DemParams().tensile_strength == pytest.approx(36.8858 / (math.pi * (d_ref / 2) ** 2))


def test_zero_contact_angle_loads_both_sides(tiny_result):
    """The side asymmetry comes from the contact angle: at alpha = 0 both side edges break
    alike, at 15 deg (tiny_result) the side the angle loads breaks several times more."""
    r0 = evaluate_dem(Params(dem=TINY).with_(bearing={"contact_angle": 0.0}))
    assert r0.status == "ok"
    loaded, other = r0.broken_bonds_side
    assert loaded > 0 and other > 0
    assert abs(loaded - other) < 0.3 * (loaded + other)
    assert tiny_result.broken_bonds_other < 0.3 * tiny_result.broken_bonds_loaded
