"""The damage laws of docs/model.md 11 (model/damage.py) and the surface columns they act on
(model/wear.py, model/_kernels.py): closed forms, brute-force sums over real force fields,
invariants of every law, and the default law's acceptance of issue 12 (smooth in load)."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import impact_speeds
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groovewear.model import Params, damage, evaluate, force_field, laws
from groovewear.model.calibration import WearTest, predict, surface_tests
from groovewear.model.damage import rate_impact, renewal_expected, renewal_table, weibull
from groovewear.model.envelopes import contact_envelopes, loaded_window, surface_rows
from groovewear.model.kinematics import kinematics
from groovewear.model.outputs import BAND_OUTPUTS, PSI_DEG, SIDES, output_specs
from groovewear.model.parameters import MATERIALS

LAWS = ("rate-impact", "weibull", "threshold")
SURFACE_LAWS = ("rate-impact", "weibull")
#: paper A's design (45 steel rings); light numerics where a test is about the law, not the lattice
STEEL = Params(ring=MATERIALS["steel-45"])
LIGHT = {"layers": 6, "cage_steps": 12}
HOUR = 3600.0
#: the wear outputs (scalars, mg or counts) that a duration scales
WEAR_SCALARS = (
    *(n for n in BAND_OUTPUTS if n not in ("wear_mass_side_mg", "wear_depth_mean_um")),
    "broken_bond_fraction",
    "shed_particles",
)


#: a threshold below every part's capped force at every duration the tests use. The shipped
#: threshold set is degenerate (model/parameter_sets.py): on contacts truncated at H
#: (docs/model.md 16.2) every fully plastic particle carries H A_p, and its F_th lies within
#: 0.4 N of that force from 0.5 h to 5 h at 3000-6000 rpm (nothing shed at 0.5 h, no groove
#: wear at 3000 rpm). N_0 1000 times smaller puts F_th 13 % lower (k_b = 50): every part sheds
THRESHOLD_SHEDDING = {"fatigue_n0": laws.get("threshold").default("fatigue_n0") * 1e-3}


def light(law: str, numerics: dict | None = None, **operating) -> Params:
    return STEEL.with_(
        numerics={**LIGHT, "damage_law": law, **(numerics or {})}, operating=operating
    )


@pytest.fixture(scope="module")
def fields():
    """One force field per law at paper A's design, 2000 N, 6000 rpm (light numerics)."""
    return {law: force_field(light(law)) for law in LAWS}


# ---------------------------------------------------------------------------------------------
# closed forms of the renewal function (docs/model.md 11.2)


def poisson_tail(k: int, u: float) -> float:
    """P(at least k events of a unit-rate Poisson process by u) = 1 - sum_{i<k} e^-u u^i / i!"""
    return 1.0 - sum(math.exp(-u) * u**i / math.factorial(i) for i in range(k))


U_ON_GRID = [0.008, 0.02, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 63.9, 64.0, 64.5, 100.0]


@pytest.mark.parametrize("u", U_ON_GRID)
def test_renewal_function_of_an_exponential_life_is_the_poisson_mean(u: float) -> None:
    table = renewal_table(1.0)
    assert table.mean == pytest.approx(1.0, rel=1e-12)
    assert table.variance == pytest.approx(1.0, rel=1e-12)
    assert float(table.expected(u)) == pytest.approx(u, rel=1e-4)


@pytest.mark.parametrize("u", [0.001, 0.005])
def test_renewal_function_of_an_exponential_life_below_the_first_grid_step(u: float) -> None:
    assert float(renewal_table(1.0).expected(u)) == pytest.approx(u, rel=1e-4)


@pytest.mark.parametrize("k", [1, 2, 3, 5, 12])
def test_at_least_k_lives_of_an_exponential_life_is_the_poisson_tail(k: int) -> None:
    table = renewal_table(1.0)
    us = [0.0, 0.001, 0.05, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0, 63.0, 70.0]
    got = table.at_least(k, np.array(us))
    expected = [poisson_tail(k, u) for u in us]
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=2e-5)


@pytest.mark.parametrize(("k", "u"), [(64, 64.5), (64, 80.0), (40, 64.5), (12, 100.0)])
def test_at_least_past_the_table_is_the_renewal_clt(k: int, u: float) -> None:
    # past u = 64 the count of ended lives is taken as normal (renewal central limit theorem,
    # continuity-corrected): within 0.01 of the Poisson tail for an exponential life
    got = float(renewal_table(1.0).at_least(k, u))
    assert got == pytest.approx(poisson_tail(k, u), abs=0.01)


@pytest.mark.parametrize("u", [10.0, 20.0, 40.0, 63.0, 64.0, 64.5, 100.0])
def test_renewal_function_tends_to_its_asymptote(u: float) -> None:
    beta = 2.5
    table = renewal_table(beta)
    mu = math.gamma(1 + 1 / beta)
    var = math.gamma(1 + 2 / beta) - mu**2
    assert table.mean == pytest.approx(mu, rel=1e-12)
    assert table.variance == pytest.approx(var, rel=1e-12)
    # H(u) -> u / mu + (sigma^2 / mu^2 - 1) / 2, within the table and past it (no jump at 64)
    assert float(table.expected(u)) == pytest.approx(u / mu + 0.5 * (var / mu**2 - 1), abs=1e-4)


def test_first_life_and_renewal_interpolation_in_beta() -> None:
    u = np.array([0.001, 0.3, 1.0, 2.0, 7.0])
    for beta in (1.5, 2.5):
        np.testing.assert_allclose(
            renewal_table(beta).at_least(1, u), -np.expm1(-(u**beta)), rtol=1e-14
        )
        # exact on the grid of shapes
        np.testing.assert_array_equal(renewal_expected(beta, u), renewal_table(beta).expected(u))
    # between the grid's shapes: the ratio to the first life's distribution of this very beta
    # is interpolated (2.52 is 40 % of the way from 2.5 to 2.55), and lands within 1e-4 of
    # the exact table of 2.52
    first = {b: -np.expm1(-(u**b)) for b in (2.5, 2.52, 2.55)}
    ratio = 0.6 * renewal_table(2.5).expected(u) / first[2.5]
    ratio += 0.4 * renewal_table(2.55).expected(u) / first[2.55]
    np.testing.assert_allclose(renewal_expected(2.52, u), ratio * first[2.52], rtol=1e-12)
    np.testing.assert_allclose(
        renewal_expected(2.52, u), renewal_table(2.52).expected(u), rtol=1e-4
    )


# ---------------------------------------------------------------------------------------------
# the laws' arithmetic against brute-force sums over a real force field's columns


def _brute_depths(n: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """(deepest, mean over the columns losing >= 0.01 layer) of layers removed n."""
    worn = n >= 0.01
    mean = float(np.dot(w[worn], n[worn]) / w[worn].sum()) if worn.any() else 0.0
    return float(n.max()), mean


@pytest.mark.parametrize("scale", [1.0, 3.0, 10.0, 40.0])
def test_rate_impact_equals_the_brute_force_sum_over_columns(fields, scale: float) -> None:
    field = fields["rate-impact"]
    num = field.params.numerics
    cols = field.surface
    N = field.pass_frequency * 3 * HOUR * scale
    a, m, b = num.rate_coefficient, num.rate_exponent, num.impact_coefficient_used
    n = a * N * (cols.force / field.F_b) ** m  # layers removed from each column
    removed = rate_impact(field, N, num)
    # layer k of a column is removed as far as n_c - (k - 1) lies in [0, 1]
    brute = [float(np.dot(cols.weight, np.clip(n - (k - 1), 0, 1))) for k in range(1, 7)]
    np.testing.assert_allclose(removed.per_layer, brute, rtol=1e-10, atol=1e-12)
    parts = np.bincount(cols.part, weights=cols.weight * n, minlength=len(damage.PARTS))
    np.testing.assert_allclose(removed.parts, parts, rtol=1e-10)
    np.testing.assert_allclose(removed.impact, b * N * cols.impact_energy, rtol=1e-14)
    deepest, mean = _brute_depths(n, cols.weight)
    assert removed.deepest == pytest.approx(deepest, rel=1e-12)
    assert removed.mean_depth == pytest.approx(mean, rel=1e-10)
    total = float(np.dot(cols.weight, n)) + b * N * float(cols.impact_energy.sum())
    assert removed.total == pytest.approx(total, rel=1e-10)
    assert removed.reference_force == pytest.approx(field.F_b * (a * N) ** (-1 / m), rel=1e-12)
    # the deeper layers are reached at the larger durations only
    assert (removed.per_layer[1] > 0) == (deepest > 1)


@pytest.mark.parametrize(
    ("n0", "beta", "mw"), [(9.5464e6, 2.5, 0.83009), (2.0e6, 2.0, 1.5), (5.0e5, 1.0, 3.0)]
)
def test_weibull_equals_the_brute_force_sum_over_columns(fields, n0, beta, mw) -> None:
    field = fields["weibull"]
    num = light("weibull", {"weibull_n0": n0, "weibull_beta": beta, "weibull_exponent": mw})
    num = num.numerics
    cols = field.surface
    N = field.pass_frequency * 3 * HOUR
    table = renewal_table(beta)
    u = (N / n0) * (cols.force / field.F_b) ** (mw / beta)
    n = table.expected(u)
    removed = weibull(field, N, num)
    brute = [float(np.dot(cols.weight, table.at_least(k, u))) for k in range(1, 7)]
    np.testing.assert_allclose(removed.per_layer, brute, rtol=1e-10, atol=1e-10)
    parts = np.bincount(cols.part, weights=cols.weight * n, minlength=len(damage.PARTS))
    np.testing.assert_allclose(removed.parts, parts, rtol=1e-10)
    deepest, mean = _brute_depths(n, cols.weight)
    assert removed.deepest == pytest.approx(deepest, rel=1e-12)
    assert removed.mean_depth == pytest.approx(mean, rel=1e-10)
    assert removed.reference_force == pytest.approx(field.F_b * (N / n0) ** (-beta / mw), rel=1e-12)


# ---------------------------------------------------------------------------------------------
# the row-peak kernel (model/_kernels.py::row_peaks_into)


@pytest.mark.parametrize("substeps", [4, 8, 16])
@pytest.mark.parametrize("load", [1000.0, 2000.0, 3500.0])
def test_row_peaks_equal_the_layer_one_envelope(load: float, substeps: int) -> None:
    field = force_field(
        light("rate-impact", {"position_substeps": substeps}, radial_load=load, speed=4000.0)
    )
    for uniform in (field.envelopes.raceway, field.envelopes.side):
        positions, incline, geom, layers = uniform.args
        assert uniform.semi_x.size > 0
        assert positions.size == substeps
        args = (uniform.semi_x, uniform.semi_y, uniform.p0, positions, incline, geom)
        rows = surface_rows(*args, uniform.frame)
        env, _, _ = contact_envelopes(
            *args, layers, reduce_cols=True, depth=[1], frame=uniform.frame
        )  # (contacts, samples, layers, patch rows)
        r_in, _ = loaded_window(uniform.frame, geom)
        layer_one = env[:, 0, 0, :]
        scale = float(layer_one.max())
        assert scale > 0
        np.testing.assert_allclose(rows, layer_one[:, r_in], rtol=1e-12, atol=1e-12 * scale)
        # nothing outside the window's rows
        outside = np.setdiff1d(np.arange(layer_one.shape[1]), r_in)
        assert np.all(layer_one[:, outside] == 0.0)


# ---------------------------------------------------------------------------------------------
# every law


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
def test_every_law_fills_every_output(law: str) -> None:
    r = evaluate(light(law, {"profiles": True}))
    assert r.status == "ok", r.message
    sizes = {"layer": LIGHT["layers"], "side": len(SIDES), "psi_deg": PSI_DEG.size, "end": 2}
    specs = output_specs(profiles=True)
    assert {"wear_mass_entry_mg", "wear_mass_exit_mg", "wear_depth_mean_um"} <= {
        s.name for s in specs
    }
    for spec in specs:
        value = getattr(r, spec.name)
        if spec.dtype == "bool":
            assert isinstance(value, bool | np.bool_), spec.name
            continue
        value = np.asarray(value, dtype=float)
        assert value.shape == tuple(sizes[d] for d in spec.dims), spec.name
        assert np.all(np.isfinite(value)), spec.name
    assert r.wear_mass_mg > 0 and r.wear_depth_mm > 0 and r.wear_depth_mean_um > 0


def _point(law: str, load: float, speed: float) -> object:
    field = force_field(light(law, radial_load=load, speed=speed))
    assert not hasattr(field, "status"), field.message
    return field


MONOTONE_SETTINGS = settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
pairs = st.tuples  # a lower and a higher value of one input, drawn independently and sorted


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
@MONOTONE_SETTINGS
@given(
    loads=pairs(st.floats(1000.0, 3500.0), st.floats(1000.0, 3500.0)),
    speeds=pairs(st.floats(2000.0, 7000.0), st.floats(2000.0, 7000.0)),
    hours=pairs(st.floats(0.5, 10.0), st.floats(0.5, 10.0)),
)
def test_wear_is_never_negative_and_never_falls_with_duration_load_or_speed(
    law, loads, speeds, hours
) -> None:
    (F, F_hi), (n, n_hi), (h, h_hi) = (sorted(p) for p in (loads, speeds, hours))
    field = _point(law, F, n)
    base, longer = field.wear(h * HOUR), field.wear(h_hi * HOUR)
    for name in WEAR_SCALARS:
        assert getattr(base, name) >= 0.0, name
        assert getattr(longer, name) >= getattr(base, name) * (1 - 1e-12), name
    assert np.all(base.shed_per_layer >= 0.0)
    assert longer.wear_depth_mean_um >= 0.0
    heavier = _point(law, F_hi, n).wear(h * HOUR)
    faster = _point(law, F, n_hi).wear(h * HOUR)
    assert heavier.wear_mass_mg >= base.wear_mass_mg * (1 - 1e-12)
    assert faster.wear_mass_mg >= base.wear_mass_mg * (1 - 1e-12)


@pytest.mark.parametrize("k", [2.0, 3.7, 10.0])
def test_rate_impact_is_exactly_linear_in_duration(fields, k: float) -> None:
    field = fields["rate-impact"]
    m = field.params.numerics.rate_exponent
    t = 3 * HOUR
    once, longer = field.wear(t), field.wear(k * t)
    assert once.wear_mass_mg > 0 and once.wear_mass_impact_mg > 0
    # every wear output and the deepest column (wear_depth_mm); not wear_depth_mean_um, the mean
    # over the columns losing >= 0.01 layer, a set that grows with the duration (its value is
    # checked against that definition in test_rate_impact_equals_the_brute_force_sum_over_columns)
    for name in (*WEAR_SCALARS, "cycles"):
        assert getattr(longer, name) == pytest.approx(k * getattr(once, name), rel=1e-12), name
    # the force that removes one layer in the duration: F_b (a N)^(-1/m)
    assert longer.threshold_N == pytest.approx(once.threshold_N * k ** (-1 / m), rel=1e-12)
    # while no column is deeper than the lattice, the layers hold every quasi-static removal
    h_mm = field.layer_spacing * 1e3
    for r in (once, longer):
        quasi_static = r.shed_particles - r.wear_mass_impact_mg / (field.particle_mass * 1e6)
        if r.wear_depth_mm / h_mm <= LIGHT["layers"]:
            assert r.shed_per_layer.sum() == pytest.approx(quasi_static, rel=1e-12)
        else:
            assert r.shed_per_layer.sum() < quasi_static


# ---------------------------------------------------------------------------------------------
# consistency of the outputs


@pytest.mark.parametrize(
    ("law", "numerics", "load", "speed", "hours"),
    [
        ("rate-impact", {}, 2000.0, 3000.0, 3.0),
        ("rate-impact", {"rate_exponent": 4.0, "impact_coefficient": 0.3}, 3000.0, 6000.0, 1.5),
        ("weibull", {}, 2000.0, 3000.0, 3.0),
        ("weibull", {"weibull_beta": 2.0, "impact_coefficient": 0.5}, 3000.0, 6000.0, 7.0),
    ],
)
def test_calibration_predict_equals_the_model(law, numerics, load, speed, hours) -> None:
    p = light(law, numerics, radial_load=load, speed=speed, duration=hours * HOUR)
    num = p.numerics
    if law == "rate-impact":
        values = (num.rate_coefficient, num.rate_exponent, num.impact_coefficient_used)
    else:
        values = (num.weibull_n0, num.weibull_beta, num.weibull_exponent)
        values = (*values, num.impact_coefficient_used)
    [test] = surface_tests(p, [WearTest("t", load, speed, hours * HOUR, 1e-6)])
    model = evaluate(p).wear_mass_mg * 1e-6
    assert model > 0
    assert predict(law, values, test) == pytest.approx(model, rel=1e-9)


def test_calibration_predict_equals_the_model_off_the_grid_of_shapes() -> None:
    p = light("weibull", {"weibull_beta": 2.52, "weibull_n0": 2e6}, duration=3 * HOUR)
    num = p.numerics
    values = (num.weibull_n0, num.weibull_beta, num.weibull_exponent, 0.0)
    [test] = surface_tests(p, [WearTest("t", 2000.0, 6000.0, 3 * HOUR, 1e-6)])
    assert predict("weibull", values, test) == pytest.approx(
        evaluate(p).wear_mass_mg * 1e-6, rel=1e-9
    )


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
@pytest.mark.parametrize("speed", [3000.0, 6000.0])
def test_wear_parts_add_up(law: str, speed: float) -> None:
    # the shipped threshold set is degenerate (THRESHOLD_SHEDDING): at 3000 rpm its F_th sits
    # within 1e-7 N of the raceway's capped 16.99 N and above the end edges' 16.76 N, so the
    # groove sheds nothing; the parts are summed on a threshold below every part's force
    r = evaluate(light(law, THRESHOLD_SHEDDING if law == "threshold" else {}, speed=speed))
    assert r.wear_mass_mg > 0
    parts = r.wear_mass_raceway_mg + r.wear_mass_groove_mg
    assert r.wear_mass_mg == pytest.approx(parts, rel=1e-12)
    assert r.wear_mass_raceway_mg > 0 and r.wear_mass_groove_mg > 0
    assert r.wear_mass_entry_mg > 0 and r.wear_mass_exit_mg > 0
    assert r.wear_mass_entry_mg + r.wear_mass_exit_mg <= r.wear_mass_groove_mg * (1 + 1e-12)
    assert 0 <= r.wear_mass_impact_mg <= r.wear_mass_entry_mg + r.wear_mass_exit_mg
    # the groove is its two side edges and its two end edges (impacts in the end edges)
    side = np.asarray(r.wear_mass_side_mg)
    assert np.all(side >= 0)
    groove = side.sum() + r.wear_mass_entry_mg + r.wear_mass_exit_mg
    assert r.wear_mass_groove_mg == pytest.approx(groove, rel=1e-12)
    # the mean depth is at most the deepest
    assert 0 < r.wear_depth_mean_um * 1e-3 <= r.wear_depth_mm * (1 + 1e-12)
    assert r.wear_mass_mg == pytest.approx(r.shed_particles * _particle_mass_mg(), rel=1e-12)


def _particle_mass_mg() -> float:
    d = STEEL.numerics.particle_diameter
    return STEEL.ring.density * d**3 / math.sqrt(2) * 1e6  # rho V_c, V_c = d^3 / sqrt(2)


def _impact_energies(p: Params) -> tuple[float, float]:
    """(E_in, E_out) = 1/2 m_b v^2 at the impact speeds of docs/model.md 16.5 [J]: the entry's
    landing on the two side edges (each takes half of it along its normal) and the exit's
    climb onto its fillet."""
    m_b = p.ball.density * math.pi / 6 * p.bearing.ball_diameter**3
    return tuple(0.5 * m_b * v**2 for v in impact_speeds(p))


@pytest.mark.parametrize(
    ("law", "b"), [("rate-impact", None), ("rate-impact", 0.4), ("weibull", 0.5), ("weibull", None)]
)
@pytest.mark.parametrize("speed", [3000.0, 6000.0])
def test_impact_wear_is_b_N_E_times_the_particle_mass(law: str, b, speed: float) -> None:
    p = light(law, {"impact_coefficient": b}, speed=speed, duration=2 * HOUR)
    r = evaluate(p)
    b_used = p.numerics.impact_coefficient_used
    # unset: the law's shipped value (model.parameter_sets through the registry; weibull's 0)
    assert b_used == (b if b is not None else laws.get(law).default("impact_coefficient"))
    assert b is not None or law == "weibull" or b_used > 0
    N = kinematics(p).pass_frequency * 2 * HOUR
    assert r.cycles == pytest.approx(N, rel=1e-12)
    E_in, E_out = _impact_energies(p)
    expected = b_used * N * (E_in + E_out) * _particle_mass_mg()
    assert r.wear_mass_impact_mg == pytest.approx(expected, rel=1e-9, abs=0.0)
    # each end carries its own impact (the entry's the landing on the side edges near it,
    # counted in the entry part, 16.5): exit minus entry is the impact difference
    quasi_static = r.wear_mass_entry_mg - b_used * N * E_in * _particle_mass_mg()
    assert r.wear_mass_exit_mg - b_used * N * E_out * _particle_mass_mg() == pytest.approx(
        quasi_static, rel=1e-9
    )  # paper A's groove is symmetric about its centre: equal quasi-static end edges


def test_threshold_law_has_no_impact_removal() -> None:
    r = evaluate(light("threshold"))
    assert r.wear_mass_impact_mg == 0.0
    assert r.wear_mass_mg > 0


@pytest.mark.parametrize("law", SURFACE_LAWS, ids=SURFACE_LAWS)
def test_shed_per_layer_holds_the_quasi_static_removal(fields, law: str) -> None:
    field = fields[law]
    r = field.wear(3 * HOUR)
    h_mm = field.layer_spacing * 1e3
    assert 0 < r.wear_depth_mm / h_mm <= LIGHT["layers"]
    quasi_static = r.shed_particles - r.wear_mass_impact_mg / (field.particle_mass * 1e6)
    # rate-impact: exact; weibull: the layer tables against the renewal table (1e-5)
    rel = 1e-12 if law == "rate-impact" else 1e-4
    assert r.shed_per_layer.sum() == pytest.approx(quasi_static, rel=rel)
    assert np.all(np.diff(r.shed_per_layer) <= 1e-12)  # deeper layers lose less
    assert r.wear_depth_mean_um * 1e-3 <= r.wear_depth_mm


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
@pytest.mark.parametrize("passes", [0.0, 0.5, 0.999])
def test_nothing_is_removed_before_the_first_pass(fields, law: str, passes: float) -> None:
    field = fields[law]
    r = field.wear(passes / field.pass_frequency)
    assert r.cycles == pytest.approx(passes, abs=1e-12)
    for name in (*WEAR_SCALARS, "wear_depth_mean_um"):
        assert getattr(r, name) == 0.0, name
    np.testing.assert_array_equal(r.shed_per_layer, np.zeros(LIGHT["layers"]))
    # one pass later something is
    assert field.wear(1.5 / field.pass_frequency).wear_mass_mg >= 0.0
    assert field.wear(3 * HOUR).wear_mass_mg > 0.0


def test_the_reference_outputs_are_the_threshold_laws() -> None:
    """tests/test_model_reference.py (the saved outputs at 1e-9) runs every point on the
    threshold law, and the other laws' outputs differ from them."""
    here = Path(__file__).parent
    spec = importlib.util.spec_from_file_location("reference", here / "test_model_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    reference = json.loads((here / "data" / "reference_outputs.json").read_text())
    assert len(reference["points"]) >= 10
    for record in reference["points"]:
        params = module.THRESHOLD.with_(**module._decode(record["changes"]))
        assert params.numerics.damage_law == "threshold", record["changes"]
    saved = reference["points"][0]["outputs"]["wear_mass_mg"]
    assert evaluate(module.THRESHOLD).wear_mass_mg == pytest.approx(saved, rel=1e-9)
    assert evaluate(STEEL).wear_mass_mg != pytest.approx(saved, rel=1e-2)


# ---------------------------------------------------------------------------------------------
# the default law's acceptance (issue 12)


def test_default_law_wear_is_smooth_in_load() -> None:
    """Default law and numerics, paper A's design, 4000 rpm, 3 h, 1000 N to 3500 N in 250 N
    steps: wear never falls and no step raises it by more than 1.5x."""
    assert STEEL.numerics.damage_law == "rate-impact"
    base = STEEL.with_(operating={"speed": 4000.0, "duration": 3 * HOUR})
    loads = np.arange(1000.0, 3501.0, 250.0)
    assert loads.size == 11
    wear = np.array(
        [evaluate(base.with_(operating={"radial_load": F})).wear_mass_mg for F in loads]
    )
    steps = wear[1:] / wear[:-1]
    assert np.all(steps >= 1.0), steps
    assert np.all(steps <= 1.5), steps


# ---------------------------------------------------------------------------------------------
# one force field, many durations; what the surface laws do not depend on


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
def test_evaluate_batch_shares_one_force_field_between_durations(monkeypatch, law: str) -> None:
    from groovewear import model

    calls = []
    original = model.wear.force_field

    def counting(params):
        calls.append(params)
        return original(params)

    # the shipped threshold sheds nothing in 0.5 h (THRESHOLD_SHEDDING)
    numerics = THRESHOLD_SHEDDING if law == "threshold" else {}
    points = [light(law, numerics, duration=h * HOUR) for h in (5.0, 0.5, 3.0)]
    alone = [evaluate(p).to_dict() for p in points]
    monkeypatch.setattr(model.wear, "force_field", counting)
    batch = [r.to_dict() for r in model.wear.evaluate_batch(points)]
    assert len(calls) == 1
    for got, expected in zip(batch, alone, strict=True):
        assert got.keys() == expected.keys()
        for name, value in expected.items():
            np.testing.assert_array_equal(got[name], value, err_msg=name)
    assert batch[0]["wear_mass_mg"] > batch[2]["wear_mass_mg"] > batch[1]["wear_mass_mg"] > 0


@pytest.mark.parametrize("law", SURFACE_LAWS, ids=SURFACE_LAWS)
def test_surface_laws_do_not_see_the_lattice_fluctuation(law: str) -> None:
    """The surface laws act on layer 1, whose forces the transfer's fluctuation (docs/model.md
    9) leaves alone: every wear output is the same with and without it."""
    plain = evaluate(light(law))
    noisy = evaluate(light(law, {"fluctuation_sigma": 0.1, "samples": 3, "seed": 5}))
    for name in (*WEAR_SCALARS, "wear_depth_mean_um", "shed_per_layer", "wear_mass_side_mg"):
        np.testing.assert_array_equal(getattr(noisy, name), getattr(plain, name), err_msg=name)
    # the threshold law, on the transferred forces, does see it
    threshold = [
        evaluate(light("threshold", extra)).wear_mass_mg
        for extra in ({}, {"fluctuation_sigma": 0.1, "samples": 3, "seed": 5})
    ]
    assert threshold[1] != pytest.approx(threshold[0], rel=1e-3)


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
def test_side_edges_wear_alike_without_a_contact_angle(law: str) -> None:
    upright = evaluate(
        STEEL.with_(numerics={**LIGHT, "damage_law": law}, bearing={"contact_angle": 0.0})
    )
    np.testing.assert_allclose(upright.edge_force_N[0], upright.edge_force_N[1], rtol=1e-12)
    loaded, other = upright.wear_mass_side_mg
    assert loaded == pytest.approx(other, rel=1e-12, abs=0.0)
    tilted = evaluate(light(law))  # 15 degrees: the loaded edge carries more
    assert tilted.edge_force_N[0] > tilted.edge_force_N[1]
    if law != "threshold":  # whose side edges stay below the threshold
        assert tilted.wear_mass_side_mg[0] > tilted.wear_mass_side_mg[1] > 0
    else:
        np.testing.assert_array_equal(tilted.wear_mass_side_mg, [0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# removal per ball pass (docs/model.md 11.1, 12)

PER_PASS = {
    "entry": "removal_per_pass_entry",
    "exit": "removal_per_pass_exit",
    "side-loaded": "removal_per_pass_side_loaded",
    "side-other": "removal_per_pass_side_other",
}


def test_removal_per_pass_is_the_rate_impact_sum_over_the_parts_columns() -> None:
    """By hand from the force field's surface columns: a sum_c w_c (F1_c / F_b)^m over the
    part's columns, plus b E_end at an end (E_end = 1/2 m_b v^2 at the speeds of docs/model.md
    16.5: the entry's landing on the side edges, counted in the entry part, and the exit's
    climb), at every duration (the law is linear in N)."""
    p = light("rate-impact", {"impact_coefficient": 0.8}, radial_load=2500.0, speed=5000.0)
    field = force_field(p)
    num = p.numerics
    cols = field.surface
    g = num.rate_coefficient * (cols.force / field.F_b) ** num.rate_exponent
    energies = dict(zip(("entry", "exit"), _impact_energies(p), strict=True))
    for hours in (1.0, 3.0, 7.5):
        r = field.wear(hours * HOUR)
        for part, name in PER_PASS.items():
            mine = cols.part == damage.PARTS.index(part)
            expected = float(np.sum(cols.weight[mine] * g[mine])) + 0.8 * energies.get(part, 0.0)
            assert getattr(r, name) == pytest.approx(expected, rel=1e-12), (part, hours)
        for end, energy in energies.items():
            value = getattr(r, f"removal_per_pass_impact_{end}")
            assert value == pytest.approx(0.8 * energy, rel=1e-12)
    # at this point (the groove ball loaded, 2500 N: no unloading margin at the entry, where the
    # ball meets the side edges from the fillet at its descent speed, 16.5) the impacts are 97 %
    # of the entry's removal and 99 % of the exit's; on contacts truncated at H (16.2) the end
    # edges' quasi-static removal is ~1e4 times the loaded side edge's, which is ~400 times the
    # other's; the exit's impact is the harder
    per_pass = [getattr(r, name) for name in PER_PASS.values()]
    np.testing.assert_allclose(
        per_pass, [1.134419e-5, 5.764945e-5, 3.564775e-11, 9.502000e-14], rtol=1e-5
    )  # at the shipped a = 1.3607e-5 (the side edges' values are proportional to it)
    assert r.removal_per_pass_impact_exit > r.removal_per_pass_impact_entry > 0.0
    for end in ("entry", "exit"):
        share = getattr(r, f"removal_per_pass_impact_{end}") / getattr(r, f"removal_per_pass_{end}")
        assert 0.95 < share < 1.0, end


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
def test_removal_per_pass_times_the_passes_is_the_parts_wear(law: str, fields) -> None:
    """Per pass over the groove: the part's removed particles over N = f_p t for every law, so
    that times N and m_p it is the part's wear mass; no pass, no value (NaN)."""
    field = fields[law]
    r = field.wear(3.0 * HOUR)
    m_p = _particle_mass_mg()
    assert r.removal_per_pass_entry * r.cycles * m_p == pytest.approx(r.wear_mass_entry_mg, 1e-12)
    assert r.removal_per_pass_exit * r.cycles * m_p == pytest.approx(r.wear_mass_exit_mg, 1e-12)
    sides = np.array([r.removal_per_pass_side_loaded, r.removal_per_pass_side_other])
    np.testing.assert_allclose(sides * r.cycles * m_p, r.wear_mass_side_mg, rtol=1e-12)
    impacts = r.removal_per_pass_impact_entry + r.removal_per_pass_impact_exit
    assert impacts * r.cycles * m_p == pytest.approx(r.wear_mass_impact_mg, rel=1e-12, abs=0.0)
    if law == "threshold":  # its impacts load the lattice instead of removing by energy
        assert impacts == 0.0
    none = field.wear(0.0)
    assert math.isnan(none.removal_per_pass_entry) and none.wear_mass_mg == 0.0
