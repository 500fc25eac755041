"""The model chain from loads to wear: reproducibility, resolution, the cycle threshold and its
static limit, the groove impacts, and evaluate_batch (docs/model.md sections 6, 10, 11, 12).

These run the "threshold" damage law (docs/model.md 11.3), which acts on the transferred
lattice forces; the surface laws have their own tests (tests/test_model_damage.py)."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from conftest import impact_speeds

from groovewear.model import ForceField, evaluate, evaluate_batch, force_field
from groovewear.model.bonds import bond_strength, fatigue_threshold
from groovewear.model.groove import end_edge_shape, groove_geometry, side_edge_shape
from groovewear.model.hertz import contact_shape, effective_modulus, hertz_impact
from groovewear.model.impacts import elliptic_impact, equivalent_radius
from groovewear.model.kinematics import kinematics
from groovewear.model.lattice import HcpGeometry
from groovewear.model.outputs import (
    BAND_OUTPUTS,
    DIM_ATTRS,
    DIM_COORDS,
    WearResult,
    output_specs,
)
from groovewear.model.parameters import MATERIALS, Params

FAST = {"layers": 6, "cage_steps": 6}
#: paper A's criterion on paper A's 45 steel rings (the calibration material: the laws' hardness
#: factors are 1, docs/model.md 16.4)
DEFAULT = Params(ring=MATERIALS["steel-45"]).with_(numerics={"damage_law": "threshold"})


def _fast(**tables) -> Params:
    numerics = {**FAST, **tables.pop("numerics", {})}
    return DEFAULT.with_(numerics=numerics, **tables)


def assert_same_result(r1: WearResult, r2: WearResult) -> None:
    d1, d2 = r1.to_dict(), r2.to_dict()
    assert d1.keys() == d2.keys()
    for key in d1:
        v1, v2 = d1[key], d2[key]
        if isinstance(v1, np.ndarray):
            np.testing.assert_array_equal(v1, v2, err_msg=key)
        elif isinstance(v1, float) and math.isnan(v1):
            assert math.isnan(v2), key
        else:
            assert v1 == v2, key


# ---------------------------------------------------------------------------------------------
# reproducibility and resolution


def test_same_seed_same_result_with_fluctuation() -> None:
    p = _fast(numerics={"fluctuation_sigma": 0.1, "seed": 7})
    assert_same_result(evaluate(p), evaluate(p))


def test_different_seed_different_result_with_fluctuation() -> None:
    r1 = evaluate(_fast(numerics={"fluctuation_sigma": 0.1, "seed": 1}))
    r2 = evaluate(_fast(numerics={"fluctuation_sigma": 0.1, "seed": 2}))
    # the surface layer is loaded directly; the fluctuation acts from the second layer on
    assert r1.max_force_per_layer_N[0] == r2.max_force_per_layer_N[0]
    assert np.abs(r1.max_force_per_layer_N[1:] - r2.max_force_per_layer_N[1:]).max() > 1e-3
    assert r1.shed_particles != r2.shed_particles


def test_no_fluctuation_ignores_the_seed() -> None:
    assert_same_result(evaluate(_fast(numerics={"seed": 1})), evaluate(_fast(numerics={"seed": 2})))


@pytest.mark.parametrize(
    "substeps",
    [DEFAULT.numerics.position_substeps, 6, 8],
    ids=["default step d/4", "step d/6", "step d/8"],
)
def test_halving_the_ball_position_step_changes_the_shed_count_by_under_one_percent(
    substeps: int,
) -> None:
    # issue 2 acceptance at the default point (d = 0.1 mm, 12 layers, 36 cage steps), and at
    # every finer step the config allows (even substeps >= 4: d/2 leaves the 32 um wide end-edge
    # contacts unconverged, odd counts miss the half-spacing offset of alternate rows)
    coarse = evaluate(DEFAULT.with_(numerics={"position_substeps": substeps}))
    fine = evaluate(DEFAULT.with_(numerics={"position_substeps": 2 * substeps}))
    assert coarse.shed_particles > 0
    change = abs(fine.shed_particles - coarse.shed_particles) / coarse.shed_particles
    assert change < 0.01, (coarse.shed_particles, fine.shed_particles)


def test_layer_maxima_fall_with_depth_at_the_defaults() -> None:
    result = evaluate(DEFAULT)
    layer_max = result.max_force_per_layer_N
    assert layer_max.shape == (DEFAULT.numerics.layers,)
    assert np.all(np.diff(layer_max) <= 0.0)
    assert result.q_max_N == pytest.approx(layer_max[0], rel=1e-12)


# ---------------------------------------------------------------------------------------------
# outputs, bond strength and the cycle threshold (docs/model.md 10, 11, 12)


def test_outputs_are_consistent_with_each_other() -> None:
    p = _fast()
    r = evaluate(p)
    assert r.status == "ok" and r.message == ""
    m_p_mg = HcpGeometry(p.numerics.particle_diameter).particle_mass(p.ring.density) * 1e6
    assert r.shed_particles > 0
    assert r.wear_mass_mg == pytest.approx(r.shed_particles * m_p_mg, rel=1e-12)
    assert r.wear_mass_mg == pytest.approx(
        r.wear_mass_raceway_mg + r.wear_mass_groove_mg, rel=1e-12
    )
    assert r.wear_rate == pytest.approx(
        r.wear_mass_mg * 1e-6 / p.bearing.outer_ring_mass, rel=1e-12
    )
    assert r.shed_per_layer.sum() == pytest.approx(r.shed_particles, rel=1e-12)
    deepest = np.nonzero(r.shed_per_layer)[0].max() + 1
    h_mm = HcpGeometry(p.numerics.particle_diameter).layer_spacing * 1e3
    assert r.wear_depth_mm == pytest.approx(deepest * h_mm, rel=1e-12)
    assert 0.0 < r.broken_bond_fraction < 1.0
    F_b = p.numerics.bond_strength
    assert r.bond_strength_N == pytest.approx(F_b, rel=1e-12)
    assert r.threshold_N == pytest.approx(
        F_b * max(1.0, r.cycles / p.numerics.fatigue_n0) ** (-1 / p.numerics.fatigue_exponent),
        rel=1e-12,
    )
    # every declared output is set, with the declared shape
    for spec in output_specs(profiles=False):
        value = getattr(r, spec.name)
        if spec.dims == ("layer",):
            assert value.shape == (p.numerics.layers,), spec.name
        elif spec.dims in (("side",), ("end",)):
            assert value.shape == (2,), spec.name
        elif spec.dtype == "f8":
            assert math.isfinite(value), spec.name


def test_profiles_only_when_asked() -> None:
    without = evaluate(_fast())
    with_profiles = evaluate(_fast(numerics={"profiles": True}))
    assert without.contact_load_N is None
    assert with_profiles.contact_load_N.shape == (720,)
    assert "contact_load_N" not in without.to_dict()
    assert with_profiles.wear_mass_mg == without.wear_mass_mg


@pytest.mark.parametrize("d_mm", [0.05, 0.1, 0.2])
def test_bond_strength_scales_with_the_particle_area(d_mm: float) -> None:
    p = _fast(numerics={"particle_diameter": d_mm * 1e-3, "bond_strength": 36.8858})
    assert bond_strength(p.numerics, p.ring) == pytest.approx(36.8858 * (d_mm / 0.1) ** 2)


def test_paper_eq12_mode_evaluates_the_paper_expression_in_si() -> None:
    p = _fast(numerics={"bond_strength_mode": "paper_eq12"})
    d = p.numerics.particle_diameter
    V = d**3 / math.sqrt(2)
    kn_h = 3 * V * p.ring.E / (4 * d**2 * (1 - 2 * p.ring.nu))  # A(10), l0 = d
    assert bond_strength(p.numerics, p.ring) == pytest.approx(kn_h * (d / 2) ** 1.5, rel=1e-12)
    assert evaluate(p).bond_strength_N == pytest.approx(kn_h * (d / 2) ** 1.5, rel=1e-12)


def test_fatigue_threshold_closed_form() -> None:
    N = np.array([0.0, 1e3, 1e6, 1e7, 1e9])
    F_th = fatigue_threshold(36.8858, N, 1e6, 10.0)
    expected = 36.8858 * np.maximum(1.0, N / 1e6) ** -0.1
    np.testing.assert_allclose(F_th, expected, rtol=1e-12)
    assert np.all(np.diff(F_th) <= 0)
    np.testing.assert_array_equal(fatigue_threshold(36.8858, N, 1e6, math.inf), 36.8858)


def _capped_force(p: Params) -> float:
    """H A_p: the most any particle carries on contacts truncated at the ring's hardness
    (docs/model.md 16.2), A_p = (sqrt(3)/2) d^2 its surface cell [N]; 16.99 N on 45 steel."""
    return p.ring.hardness * HcpGeometry(p.numerics.particle_diameter).cell_area


#: a static strength below the capped force, so that the static criterion sheds (paper A's
#: 36.89 N sheds nothing on 45 steel: test_static_criterion_sheds_nothing_on_45_steel)
SHEDDING_STRENGTH = 16.0


def test_static_limit_is_paper_a_criterion() -> None:
    assert SHEDDING_STRENGTH < _capped_force(DEFAULT)
    strong = {"bond_strength": SHEDDING_STRENGTH}
    static = _fast(numerics={**strong, "fatigue_exponent": math.inf})
    r = evaluate(static)
    assert r.threshold_N == r.bond_strength_N == SHEDDING_STRENGTH  # 45 steel: factor 1
    assert r.shed_particles >= 1.0
    # the criterion is F > F_b: no particle force exceeds the largest first-layer force (layer
    # maxima fall with depth), so a strength just above it sheds nothing, just below it sheds
    q_max = r.q_max_N
    above = evaluate(
        _fast(numerics={"fatigue_exponent": math.inf, "bond_strength": q_max * (1 + 1e-9)})
    )
    below = evaluate(
        _fast(numerics={"fatigue_exponent": math.inf, "bond_strength": q_max * (1 - 1e-6)})
    )
    assert above.shed_particles == 0.0 and above.wear_mass_mg == 0.0
    assert below.shed_particles >= 1.0
    # a fatigued threshold equal to F_b sheds exactly what the static criterion does
    fatigued = _fast(numerics=strong)
    r_fatigued = evaluate(fatigued)
    num = fatigued.numerics
    scale = max(1.0, r_fatigued.cycles / num.fatigue_n0) ** (1 / num.fatigue_exponent)
    matched = evaluate(_fast(numerics={"bond_strength": num.bond_strength * scale}))
    assert matched.threshold_N == pytest.approx(r.bond_strength_N, rel=1e-12)
    assert matched.shed_particles == r.shed_particles
    # k_b very large: the same result as the static criterion
    r_large = evaluate(_fast(numerics={**strong, "fatigue_exponent": 1e12}))
    assert r_large.threshold_N == pytest.approx(r.bond_strength_N, rel=1e-9)
    assert r_large.shed_particles == r.shed_particles
    assert r_large.wear_mass_mg == r.wear_mass_mg
    # a duration shorter than N_0 passes: no fatigue yet, the static result again (the shipped
    # N_0 is below one pass, model/parameter_sets.py: N_0 = 1e4 here)
    short = _fast(numerics={**strong, "fatigue_n0": 1e4}, operating={"duration": 1.0})
    r_short = evaluate(short)
    assert 1.0 < r_short.cycles < short.numerics.fatigue_n0
    assert r_short.threshold_N == r.bond_strength_N
    assert r_short.shed_particles == r.shed_particles
    # with fatigue, more sheds after the default duration
    assert r_fatigued.threshold_N < r.threshold_N
    assert r_fatigued.shed_particles > r.shed_particles


def test_static_criterion_sheds_nothing_on_45_steel() -> None:
    # docs/model.md 10 and 16.2: paper A's static criterion (F > F_b = 36.89 N) read on elastic
    # contacts, whose end edges put 11-16 GPa on few particles, shed at the end edges only. On
    # contacts truncated at the hardness no particle carries more than H A_p, 16.99 N on
    # 45 steel (H = 2 GPa), below F_b: nothing sheds anywhere, though every end edge yields
    r = evaluate(DEFAULT.with_(numerics={"fatigue_exponent": math.inf, "bond_strength": 36.8858}))
    cap = _capped_force(DEFAULT)
    assert cap == pytest.approx(16.986, abs=1e-3)
    assert r.bond_strength_N == 36.8858 > cap
    assert r.q_max_N <= cap * (1 + 1e-12)
    assert np.all(np.asarray(r.max_force_per_layer_N) <= cap * (1 + 1e-12))
    assert r.q_max_N > 0.99 * cap  # the most loaded particles are fully plastic
    assert r.plastic_ratio_entry > 1 and r.plastic_ratio_exit > 1 and r.plastic_ratio_raceway > 1
    assert r.wear_mass_mg == 0.0 and r.shed_particles == 0.0


# ---------------------------------------------------------------------------------------------
# groove entry and exit impacts (docs/model.md 6, 16.3, 16.5)


def _johnson_impact(m: float, v: float, R: float, E_star: float) -> tuple[float, float]:
    """Peak force and contact radius of a sphere striking a flat (Johnson 1985, 11.2)."""
    delta_max = (15 * m * v**2 / (16 * E_star * math.sqrt(R))) ** 0.4
    force = 4 / 3 * E_star * math.sqrt(R) * delta_max**1.5
    return force, math.sqrt(R * delta_max)


@pytest.mark.parametrize("v", [0.01, 0.3, 1.0, 5.0])
@pytest.mark.parametrize("R", [0.2e-3, 3.175e-3])
def test_hertz_impact_matches_the_textbook(v: float, R: float) -> None:
    E_star = effective_modulus(DEFAULT.ball, DEFAULT.ring)
    m = 1.3e-4
    impact = hertz_impact(m, v, R, E_star)
    force, radius = _johnson_impact(m, v, R, E_star)
    assert float(impact.force) == pytest.approx(force, rel=1e-3)
    assert float(impact.radius) == pytest.approx(radius, rel=1e-3)
    assert float(impact.p0) == pytest.approx(3 * force / (2 * math.pi * radius**2), rel=1e-3)
    # energy check: the work of the Hertz force up to the peak is the kinetic energy
    delta_max = radius**2 / R
    work = 2 / 5 * 4 / 3 * E_star * math.sqrt(R) * delta_max**2.5
    assert work == pytest.approx(0.5 * m * v**2, rel=1e-3)


def _thornton_sphere(m: float, v: float, R: float, E_star: float, H: float) -> float:
    """Peak force of a sphere striking a flat, elastic-perfectly plastic with limiting pressure
    H (Thornton 1997): yield at delta_y = R (pi H / (2 E*))^2, F_y = (4/3) E* sqrt(R)
    delta_y^(3/2), W_y = (2/5) F_y delta_y; beyond it F = F_y + pi H R (delta - delta_y), so
    1/2 m v^2 = W_y + F_y x + pi H R x^2 / 2 at the peak."""
    delta_y = R * (math.pi * H / (2 * E_star)) ** 2
    F_y = 4 / 3 * E_star * math.sqrt(R) * delta_y**1.5
    energy = 0.5 * m * v**2
    W_y = 0.4 * F_y * delta_y
    if energy <= W_y:
        return _johnson_impact(m, v, R, E_star)[0]
    return math.sqrt(F_y**2 + 2 * math.pi * H * R * (energy - W_y))


@pytest.mark.parametrize("v", [0.01, 0.3, 1.0, 5.0])
@pytest.mark.parametrize("ring", ["steel-45", "bearing-steel"])
def test_elliptic_impact_of_a_circular_contact_is_the_spheres(v: float, ring: str) -> None:
    # docs/model.md 16.3: the elliptic impact reduces to the sphere's closed forms, elastic
    # (Johnson 11.2) below v_y and Thornton's above, for a ball on a flat
    p = Params(ring=MATERIALS[ring])
    R = p.bearing.ball_diameter / 2
    sphere = contact_shape(1 / R, 1 / R, 0.0, 0.0, p.ball, p.ring)
    E_star = effective_modulus(p.ball, p.ring)
    H = p.ring.hardness
    m = kinematics(p).ball_mass
    impact = elliptic_impact(sphere, m, v, H)
    assert impact.force == pytest.approx(_thornton_sphere(m, v, R, E_star, H), rel=1e-6)
    elastic = v <= impact.yield_speed
    if elastic:
        assert impact.force == pytest.approx(_johnson_impact(m, v, R, E_star)[0], rel=1e-6)
    assert elastic == (impact.restitution == 1.0)
    assert impact.p0 <= H * (1 + 1e-12)
    assert 0.0 <= impact.plastic_work <= 0.5 * m * v**2


@pytest.mark.parametrize("speed", [3000.0, 6000.0])
def test_evaluated_impacts_are_textbook_impacts_at_the_groove_speeds(speed: float) -> None:
    # docs/model.md 16.3, 16.5: the exit strikes the end fillet's centreline (the end-edge
    # ellipse) with the ball's mass; the entry lands on the two side edges, each taking the
    # ball's motion along its normal (speed v cos phi, mass m_b / (2 cos^2 phi)); both
    # elastic-perfectly plastic at the ring's hardness (Thornton), at the tests' own speeds
    p = _fast(operating={"speed": speed})
    r = evaluate(p)
    v_in, v_out = impact_speeds(p)
    assert r.impact_speed_entry_m_s == pytest.approx(v_in, rel=1e-12)
    assert r.impact_speed_exit_m_s == pytest.approx(v_out, rel=1e-12)
    H = p.ring.hardness
    m_b = kinematics(p).ball_mass
    cos_phi = math.cos(groove_geometry(p).edge_angle)
    exit_ = elliptic_impact(end_edge_shape(p), m_b, v_out, H)
    entry = elliptic_impact(side_edge_shape(p), m_b / (2 * cos_phi**2), v_in * cos_phi, H)
    for name, impact, sites, v in (("entry", entry, 2, v_in), ("exit", exit_, 1, v_out)):
        assert getattr(r, f"impact_force_{name}_N") == pytest.approx(impact.force, rel=1e-12)
        assert getattr(r, f"impact_p0_{name}_GPa") == pytest.approx(impact.p0 / 1e9, rel=1e-12)
        assert getattr(r, f"restitution_{name}") == pytest.approx(impact.restitution, rel=1e-12)
        work = getattr(r, f"impact_work_{name}_uJ") * 1e-6
        assert work == pytest.approx(sites * impact.plastic_work, rel=1e-12)
        # 45 steel yields at these speeds (v_y ~ 0.05 m/s): the peak is capped at H, e < 1,
        # the plastic work below the normal kinetic energy 1/2 m_b v^2
        assert impact.speed > impact.yield_speed
        assert impact.p0 == H and 0.3 < impact.restitution < 1.0
        assert 0.0 < work < 0.5 * m_b * v**2
    # the exit's contact is the sharper ellipse of docs/model.md 16.3 (aspect about 33,
    # equivalent radius about 3.1 mm at the defaults), far blunter than the sphere
    # (1/R + 1/r_e)^-1 of section 6 (0.19 mm)
    shape = end_edge_shape(p)
    assert shape.k == pytest.approx(33, rel=0.1)
    assert equivalent_radius(shape) == pytest.approx(3.1e-3, rel=0.05)


def test_exit_impact_exceeds_entry_at_the_defaults() -> None:
    v_in, v_out = impact_speeds(DEFAULT)
    assert v_out > v_in
    r = evaluate(_fast())
    assert r.impact_force_exit_N > r.impact_force_entry_N > 0.0


# ---------------------------------------------------------------------------------------------
# one force field for many durations


def test_force_field_wear_equals_evaluate_for_each_duration() -> None:
    p = _fast()
    field = force_field(p)
    for hours in (0.0, 0.5, 3.0, 30.0):
        assert_same_result(
            field.wear(hours * 3600.0), evaluate(p.with_(operating={"duration": hours * 3600.0}))
        )


def test_evaluate_batch_equals_evaluate_point_by_point() -> None:
    base = _fast()
    points = [
        base,
        base.with_(operating={"duration": 1800.0}),  # differs only in duration
        base.with_(operating={"duration": 36000.0}),
        base.with_(operating={"speed": 3000.0}),
        base.with_(operating={"speed": 3000.0, "duration": 1800.0}),
        base.with_(groove={"width": 7e-3}),  # infeasible
        base.with_(operating={"radial_load": 2500.0}, numerics={"fluctuation_sigma": 0.1}),
        base,
    ]
    batch = evaluate_batch(points)
    assert len(batch) == len(points)
    for p, r in zip(points, batch, strict=True):
        assert_same_result(r, evaluate(p))
    # durations differ: the results do
    assert batch[0].cycles != batch[1].cycles
    assert batch[1].shed_particles <= batch[0].shed_particles <= batch[2].shed_particles


def test_wear_result_failed_has_every_output_missing() -> None:
    r = WearResult.failed("infeasible", "why", layers=5, profiles=True)
    assert r.status == "infeasible" and r.message == "why"
    for f in fields(WearResult):
        if "units" not in f.metadata:
            continue
        value = getattr(r, f.name)
        if "quantile" in f.metadata["dims"]:  # uncertainty bands: absent, as without draws
            assert value is None, f.name
            continue
        if isinstance(value, np.ndarray):
            assert np.all(np.isnan(value)), f.name
        elif f.metadata["dtype"] == "f8":
            assert math.isnan(value), f.name


def test_an_infeasible_force_field_carries_its_outcome_for_every_duration() -> None:
    """force_field has one return type: an infeasible design (docs/model.md 5) gives a stopped
    ForceField whose wear is its outcome at any duration, as evaluate gives it."""
    p = _fast(groove={"width": 7e-3})  # wider than the ball
    field = force_field(p)
    assert isinstance(field, ForceField) and not field.feasible and field.envelopes is None
    for duration in (0.0, 3600.0):
        r = field.wear(duration)
        assert r.status == "infeasible" and "groove width 7 mm" in r.message
        assert r is field.outcome
    assert_same_result(evaluate(p), field.outcome)
    assert force_field(_fast()).feasible


def test_output_specs_carry_what_a_dataset_writer_needs() -> None:
    """The one registry of outputs: every output has a name, units, a long name, at most one
    extra dimension among the registered ones with its coordinates and CF attributes, and a
    missing value."""
    specs = output_specs(profiles=True)
    names = [s.name for s in specs]
    assert len(names) == len(set(names))
    bands = {f"{name}_band" for name in BAND_OUTPUTS}
    assert (
        set(names)
        == {f.name for f in fields(WearResult)}
        - {"status", "message", "draws", "worn_geometry"}
        - bands
    )
    # the uncertainty bands (docs/model.md 13) only when asked for: the output's dims + quantile
    by_band = {s.name: s for s in output_specs(profiles=True, bands=True) if s.band}
    assert set(by_band) == bands
    for name in BAND_OUTPUTS:
        band = by_band[f"{name}_band"]
        own = next(s for s in specs if s.name == name)
        assert band.dims == (*own.dims, "quantile") and band.units == own.units, name
    assert list(DIM_COORDS["quantile"]) == [0.05, 0.5, 0.95] and "quantile" in DIM_ATTRS
    for s in specs:
        assert s.units and s.long_name, s.name
        assert s.dtype in ("f8", "bool"), s.name
        assert len(s.dims) <= 1 and s.dim == (s.dims[0] if s.dims else None), s.name
        if s.dim is not None:
            assert s.dim in DIM_COORDS and s.dim in DIM_ATTRS, s.name
        assert s.attrs["units"] == s.units and s.attrs["long_name"] == s.long_name
    by_name = {s.name: s for s in specs}
    assert by_name["shed_per_layer"].dim == "layer"
    assert by_name["wear_mass_side_mg"].dim == "side" and by_name["edge_force_N"].dim == "side"
    assert by_name["contact_load_N"].profile and not by_name["shed_per_layer"].profile
    flag = by_name["ball_unloaded_in_groove"]
    assert flag.fill_value is False and flag.attrs["flag_meanings"] == "false true"
    assert math.isnan(by_name["wear_mass_mg"].fill_value)
    for part in ("entry", "exit", "side_loaded", "side_other", "impact_entry", "impact_exit"):
        spec = by_name[f"removal_per_pass_{part}"]
        assert spec.units == "1" and spec.dims == () and "per ball pass" in spec.long_name
    assert {s.name for s in output_specs(profiles=False)} == {
        n for n in names if not by_name[n].profile
    }
