"""Contacts that yield and the groove ends' kinematics (docs/model.md 16.2, 16.3, 16.5, 16.6).

The acceptance tests of the truncated Hertz field (16.2), Thornton's elastic-plastic impact on
the elliptic fillet contacts (16.3) and the exit climb and entry landing (16.5). Reference values
are rebuilt here from the closed forms (Hertz from the elliptic integrals, the pivot geometry, the
load integral of the truncated ellipsoid), and the entry's path is checked against a
time-stepped integration of the ball between its two Hertz springs written in this file.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from groovewear.model import ends, hertz, impacts
from groovewear.model.constants import GRAVITY, HV_TO_PA
from groovewear.model.groove import end_edge_shape, groove_geometry, side_edge_shape
from groovewear.model.kinematics import kinematics
from groovewear.model.lattice import (
    HcpGeometry,
    _truncated_antiderivative,
    cell_forces,
    cell_forces_grid,
)
from groovewear.model.loads import ball_set_loads, raceway_load_at
from groovewear.model.outputs import output_specs
from groovewear.model.parameters import MATERIALS, Material, Params
from groovewear.model.wear import evaluate

D = 0.1e-3  # [m] paper A's particle diameter
GEOM = HcpGeometry(D)
#: truncation levels s = H / p0 over (0, 1]
S_GRID = np.geomspace(1e-3, 1.0, 30)
#: a raceway-like Hertz ellipse (semi-axes [m], elastic peak [Pa]) and its load (2 pi / 3) p0 a b
A0, B0, P0 = 0.3e-3, 0.08e-3, 5.0e9
LOAD0 = 2.0 * math.pi / 3.0 * P0 * A0 * B0

STEEL_45 = dataclasses.replace(Params(), ring=MATERIALS["steel-45"])
#: 45 steel's elastic constants with a hardness no contact reaches: the untruncated field
STEEL_45_ELASTIC = dataclasses.replace(
    Params(), ring=dataclasses.replace(MATERIALS["steel-45"], name="elastic", hardness_HV=1e6)
)

NEW_OUTPUTS = (
    "max_p0_GPa",
    "contact_p0_elastic_GPa",
    "plastic_ratio_raceway",
    "plastic_ratio_side",
    "plastic_ratio_entry",
    "plastic_ratio_exit",
    "restitution_entry",
    "restitution_exit",
    "impact_work_entry_uJ",
    "impact_work_exit_uJ",
    "impact_p0_entry_GPa",
    "impact_p0_exit_GPa",
    "impact_speed_entry_m_s",
    "impact_speed_exit_m_s",
    "entry_landing_mm",
)


@pytest.fixture(scope="module")
def default_result():
    return evaluate(Params())


def lattice_patch(half_x: float, half_y: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres (x, y) of the A-layer cells of a patch covering |x| <= half_x, |y| <= half_y,
    off-centre from the contact by a fraction of a cell (docs/model.md 7: row j at x = j h_r,
    column o at y = (o + (j mod 2)/2) d); the cells tile the plane."""
    jmax = math.ceil(half_x / GEOM.row_spacing) + 2
    omax = math.ceil(half_y / GEOM.d) + 2
    j = np.arange(-jmax, jmax + 1)[:, None]
    o = np.arange(-omax, omax + 1)[None, :]
    x = j * GEOM.row_spacing + 0.0 * o + 0.13 * D
    y = (o + (j % 2) / 2.0) * D + 0.21 * D
    return x, y


def truncated_load(s: float, nodes: int = 8) -> float:
    """Sum of the cell forces of the truncated field at level s (semi-axes enlarged by lambda,
    docs/model.md 16.2) over a patch that covers it [N]."""
    lam = math.sqrt(2.0 / (3.0 * s - s**3))
    A, B = lam * A0, lam * B0
    x, y = lattice_patch(A, B)
    q = cell_forces(A, B, P0, x, y, GEOM.row_spacing, GEOM.d, nodes=nodes, cap=s)
    return float(q.sum())


# ---------------------------------------------------------------------------------------------
# 16.2: the truncated field


@pytest.mark.parametrize("s", S_GRID)
def test_truncated_field_conserves_the_load_in_closed_form(s):
    p0 = 7.0e9
    s_h, lam = hertz.truncation(p0, s * p0)
    assert s_h == pytest.approx(s, rel=1e-15)
    assert lam**2 == pytest.approx(2.0 / (3.0 * s - s**3), rel=1e-14)
    # the load integral of p0 min(sqrt(1 - x^2/A^2 - y^2/B^2), s) over the enlarged ellipse,
    # pi A B p0 (3 s - s^3) / 3, is the Hertz load (2 pi / 3) p0 a b
    A, B = lam * A0, lam * B0
    assert math.pi * A * B * p0 * (3.0 * s - s**3) / 3.0 == pytest.approx(
        2.0 * math.pi / 3.0 * p0 * A0 * B0, rel=1e-9
    )
    # the array form agrees
    s_a, lam_a = hertz.truncations(np.array([p0, 0.5 * s * p0]), s * p0)
    assert s_a[0] == pytest.approx(s, rel=1e-15) and lam_a[0] == pytest.approx(lam, rel=1e-14)
    assert s_a[1] == 1.0 and lam_a[1] == 1.0  # elastic: the Hertz field itself


def test_truncated_field_tends_to_the_fully_plastic_area():
    """s -> 0: the contact area pi A B tends to P / H (docs/model.md 16.2), on a real contact."""
    shape = ball_set_loads(Params(), groove_geometry(Params()).drop).outer
    P = 800.0
    a, b = (float(v) for v in shape.semi_axes(P))
    p0 = float(shape.peak_pressure(P))
    previous = math.inf
    for s in (1e-1, 1e-2, 1e-3, 1e-4):
        H = s * p0
        _, lam = hertz.truncation(p0, H)
        ratio = math.pi * lam**2 * a * b / (P / H)
        assert ratio == pytest.approx(1.0 / (1.0 - s**2 / 3.0), rel=1e-12)
        assert abs(ratio - 1.0) < previous
        previous = abs(ratio - 1.0)
    assert previous < 1e-8
    assert hertz.truncation(p0, 2.0 * p0) == (2.0, 1.0)  # s = 1 and above: Hertz


def test_chord_antiderivative_against_quadrature():
    """The truncated chord integral, the antiderivative of min(sqrt(c^2 - t^2), s) with t
    clipped to [-c, c], against scipy's quad to 1e-10 of the chord's scale c^2. The c^2 are
    drawn as the kernels form them, 1 - u^2 (so that sqrt(c^2)^2 is not c^2 in floating point),
    and many segments reach past the chord's ends."""
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(400):
        c2 = 1.0 - rng.uniform(0.0, 1.0) ** 2
        c = math.sqrt(c2)
        s = float(rng.choice([rng.uniform(0.0, c), rng.uniform(c, 2.0), 10 ** rng.uniform(-4, 0)]))
        t1, t2 = np.sort(rng.uniform(-1.3 * c, 1.3 * c, 2))
        lo, hi = max(t1, -c), min(t2, c)
        t_s = math.sqrt(max(c2 - s * s, 0.0))
        kinks = [p for p in (-t_s, t_s) if lo < p < hi] or None
        ref = quad(
            lambda t, c2=c2, s=s: min(math.sqrt(max(c2 - t * t, 0.0)), s),
            lo,
            hi,
            points=kinks,
            epsabs=0.0,
            epsrel=1e-13,
            limit=200,
        )[0]
        c2a = np.array(c2)
        got = float(
            _truncated_antiderivative(c2a, np.array(t2), np.array(s))
            - _truncated_antiderivative(c2a, np.array(t1), np.array(s))
        )
        worst = max(worst, abs(got - ref) / c2)
    assert worst < 1e-10, (
        f"chord integral off by {worst:.2e} c^2: at t clipped to +-c, sqrt(c^2 - t^2) is "
        "sqrt of one rounding (~1e-8), not 0"
    )


def test_cell_forces_of_the_plain_hertz_field_carry_the_load():
    """s = 1: the row integrand across x is a polynomial, which the 8-node Gauss-Legendre rule
    integrates exactly: the cell forces add up to the load to rounding."""
    total = truncated_load(1.0)
    assert total == pytest.approx(LOAD0, rel=1e-12)


@pytest.mark.parametrize("s", S_GRID[:-1])
def test_cell_forces_of_the_truncated_field_carry_the_load(s):
    """s < 1: the cell forces of the truncated field tile its load integral. Along the rolling
    direction the cells integrate exactly; across the rows the 8-node Gauss-Legendre rule meets
    the kink of the flat top (at |x| = A sqrt(1 - s^2)), which limits it to 2.4e-5 over the grid
    (measured; 5.1e-6 with 16 nodes, 1.2e-6 with 32)."""
    assert truncated_load(s) == pytest.approx(LOAD0, rel=5e-5)


@pytest.mark.parametrize("s", [1e-3, 1e-2, 0.1, 0.5])
def test_cell_forces_of_the_truncated_field_converge_to_the_load(s):
    """With 128 nodes across each row the quadrature error of the kink falls to about 1e-8, so
    the sum checks the truncated antiderivative itself (an error of the chord integral that
    does not shrink with the nodes grows here as the flat top's share of the field, 1/s)."""
    assert truncated_load(s, nodes=128) == pytest.approx(LOAD0, rel=3e-8)


def test_cell_forces_never_exceed_the_carried_peak_over_a_cell():
    """No cell carries more than p0 min(s, 1) times its area (docs/model.md 16.2), at many
    positions of the lattice under the contact; and where the flat top covers a whole cell it
    carries exactly that."""
    rng = np.random.default_rng(3)
    for s in (0.05, 0.3, 0.8, 1.0, 1.5):
        lam = math.sqrt(2.0 / (3.0 * s - s**3)) if s < 1 else 1.0
        A, B = lam * A0, lam * B0
        x, y = lattice_patch(A, B)
        x = x + rng.uniform(-0.5, 0.5) * D
        y = y + rng.uniform(-0.5, 0.5) * D
        q = cell_forces(A, B, P0, x, y, GEOM.row_spacing, GEOM.d, cap=s)
        bound = P0 * min(s, 1.0) * GEOM.cell_area
        assert q.max() <= bound * (1.0 + 1e-12)
        if s <= 0.3:  # the flat top spans many cells
            assert q.max() == pytest.approx(bound, rel=1e-12)


def test_no_first_layer_force_exceeds_the_hardness_over_a_cell():
    """At the default point with a 45-steel ring (docs/model.md 16.2, 16.6): the largest
    first-layer force is at most H times the cell area, where the elastic field of the same
    ring would carry more than twice that."""
    H = MATERIALS["steel-45"].hardness
    assert H == pytest.approx(200.0 * HV_TO_PA)
    bound = H * GEOM.cell_area
    plastic = evaluate(STEEL_45)
    elastic = evaluate(STEEL_45_ELASTIC)
    assert plastic.status == "ok" and elastic.status == "ok"
    assert plastic.q_max_N <= bound * (1.0 + 1e-12)
    assert plastic.q_max_N > 0.9 * bound  # the end edges do reach the limit
    assert elastic.q_max_N > 2.0 * bound  # so the cap is what keeps the force below it
    assert plastic.max_p0_GPa * 1e9 <= H * (1.0 + 1e-12)
    assert elastic.max_p0_GPa > 5.0 * H / 1e9


def test_kernel_agrees_with_numpy_cell_forces():
    """lattice.cell_forces_grid (the compiled kernel) against lattice.cell_forces: to 1e-12
    with a cap < 1, and the same as the untruncated field with a cap >= 1."""
    rows, cols, positions = 21, 15, 3
    x_rows = (np.arange(rows) - rows // 2) * GEOM.row_spacing + 0.17 * D
    shift = np.array([0.0, 0.31, 0.62])[:, None] * D
    y_left = (-(cols // 2) + (np.arange(rows) % 2) / 2.0)[None, :] * D + shift  # (positions, rows)
    semi_x = np.array([0.4e-3, 0.6e-3, 0.9e-3, 0.4e-3, 0.4e-3])
    semi_y = np.array([0.1e-3, 0.25e-3, 0.5e-3, 0.1e-3, 0.1e-3])
    p0 = np.array([3e9, 2e9, 1.5e9, 3e9, 3e9])
    caps = np.array([0.6, 0.2, 0.05, 1.0, 1.7])
    grid = cell_forces_grid(
        semi_x.reshape(-1, 1, 1, 1),
        semi_y.reshape(-1, 1, 1, 1),
        p0.reshape(-1, 1, 1, 1),
        x_rows.reshape(1, 1, rows, 1),
        y_left.reshape(1, positions, rows, 1),
        cols,
        GEOM.row_spacing,
        GEOM.d,
        cap=caps,
    )
    x = np.broadcast_to(x_rows[None, :, None], (positions, rows, cols))
    y = y_left[:, :, None] + np.arange(cols)[None, None, :] * D
    for i in range(semi_x.size):
        ref = cell_forces(semi_x[i], semi_y[i], p0[i], x, y, GEOM.row_spacing, GEOM.d, cap=caps[i])
        assert ref.max() > 0
        np.testing.assert_allclose(grid[i], ref, rtol=1e-12, atol=1e-12 * ref.max())
    # cap >= 1 is the plain Hertz field, exactly
    plain = cell_forces_grid(
        semi_x[3:].reshape(-1, 1, 1, 1),
        semi_y[3:].reshape(-1, 1, 1, 1),
        p0[3:].reshape(-1, 1, 1, 1),
        x_rows.reshape(1, 1, rows, 1),
        y_left.reshape(1, positions, rows, 1),
        cols,
        GEOM.row_spacing,
        GEOM.d,
    )
    np.testing.assert_array_equal(grid[3], plain[0])
    np.testing.assert_array_equal(grid[4], plain[1])
    # and the truncation does lower the peak cells
    assert (
        grid[0].max()
        < cell_forces(semi_x[0], semi_y[0], p0[0], x, y, GEOM.row_spacing, GEOM.d).max()
    )


def test_end_edge_and_impact_fields_carry_their_loads():
    """The truncated fields the lattice sees at the ends carry the contact's load, including an
    end-edge ellipse capped at a = w/2 (the other semi-axis grows by lambda^2, 16.2)."""
    for params in (STEEL_45, STEEL_45.with_(groove={"width": 1.8e-3})):
        geo = groove_geometry(params)
        kin = kinematics(params, geo.drop)
        loads = ball_set_loads(params, geo.drop)
        entry, exit_ = ends.end_edges(params, kin, geo, loads)
        for end in (entry, exit_):
            s = end.cap
            assert s < 1.0  # 45 steel yields at both end edges
            carried = end.p0 * math.pi * end.semi_x * end.semi_y * (3.0 * s - s**3) / 3.0
            assert carried == pytest.approx(end.load, rel=1e-12)
            imp = end.impact
            s = min(imp.cap, 1.0)
            carried = imp.p0_elastic * math.pi * imp.semi_x * imp.semi_y * (3.0 * s - s**3) / 3.0
            assert carried == pytest.approx(imp.force, rel=1e-12)
            assert imp.p0 <= params.ring.hardness * (1 + 1e-15)
    narrow = end_edge_shape(params)
    assert float(narrow.semi_axes(exit_.load)[0]) > params.groove.width / 2.0  # capped
    assert exit_.semi_x == pytest.approx(params.groove.width / 2.0, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# 16.3: Thornton's restitution and the elliptic impact


def test_thornton_restitution_at_and_above_the_yield_speed():
    v_y = 0.054
    assert impacts.thornton_restitution(v_y, v_y) == 1.0
    assert impacts.thornton_restitution(0.5 * v_y, v_y) == 1.0
    assert impacts.thornton_restitution(v_y * (1.0 + 1e-9), v_y) == pytest.approx(1.0, abs=1e-6)
    # continuous, and never above 1 just past v_y (where e is flat: 1 - e ~ (1 - x)^2)
    near = [
        impacts.thornton_restitution(v_y * (1.0 + eps), v_y)
        for eps in np.geomspace(1e-16, 1e-3, 60)
    ]
    assert max(near) <= 1.0, f"e = 1 + {max(near) - 1.0:.1e} just above v_y (rounding)"
    assert min(near) > 0.999
    speeds = v_y * np.geomspace(1.001, 1e4, 400)
    e = np.array([impacts.thornton_restitution(v, v_y) for v in speeds])
    assert np.all(np.diff(e) < 0)  # monotone decreasing
    assert np.all((e > 0) & (e < 1))
    # the asymptote 1.185 x^(1/4), x = v_y / v, within 2 % at v = 100 v_y
    x = 0.01
    e100 = impacts.thornton_restitution(100.0 * v_y, v_y)
    assert e100 == pytest.approx(1.185 * x**0.25, rel=0.02)
    # ... and ever closer further out: its constant sqrt(6 sqrt(3)/5) (2 sqrt(6/5))^(-1/4)
    c_inf = math.sqrt(6.0 * math.sqrt(3.0) / 5.0) * (2.0 * math.sqrt(1.2)) ** -0.25
    assert c_inf == pytest.approx(1.185, abs=5e-4)
    assert impacts.thornton_restitution(1e6 * v_y, v_y) == pytest.approx(
        c_inf * 1e-6**0.25, rel=1e-6
    )


@settings(max_examples=60, deadline=None)
@given(
    speed=st.floats(min_value=1e-4, max_value=20.0),
    ring=st.sampled_from(["steel-45", "bearing-steel"]),
    fillet=st.floats(min_value=0.05e-3, max_value=1.0e-3),
)
def test_plastic_work_within_the_impact_energy(speed, ring, fillet):
    params = Params(ring=MATERIALS[ring]).with_(groove={"edge_radius": fillet})
    mass = kinematics(params).ball_mass
    for shape in (end_edge_shape(params), side_edge_shape(params)):
        imp = impacts.elliptic_impact(shape, mass, speed, params.ring.hardness)
        energy = 0.5 * mass * speed**2
        assert imp.energy == pytest.approx(energy, rel=1e-14)
        assert 0.0 <= imp.plastic_work <= energy
        assert imp.plastic_work == pytest.approx((1.0 - imp.restitution**2) * energy, rel=1e-12)
        assert (imp.plastic_work > 0) == (speed > imp.yield_speed)
        assert imp.p0 <= params.ring.hardness * (1.0 + 1e-12)


def test_plastic_work_is_not_negative_just_above_the_yield_speed():
    params = STEEL_45
    shape = end_edge_shape(params)
    mass = kinematics(params).ball_mass
    v_y = impacts.yield_speed(shape, mass, params.ring.hardness)
    for eps in np.geomspace(1e-16, 1e-6, 40):
        imp = impacts.elliptic_impact(shape, mass, v_y * (1.0 + eps), params.ring.hardness)
        assert imp.plastic_work >= 0.0, f"W_p = {imp.plastic_work:.1e} J at v = v_y (1 + {eps:.0e})"
        assert imp.restitution <= 1.0


def test_elliptic_impact_reduces_to_the_sphere_for_a_circular_contact():
    ball, ring = MATERIALS["si3n4"], MATERIALS["bearing-steel"]
    R = Params().bearing.ball_diameter / 2.0
    shape = hertz.contact_shape(1 / R, 1 / R, 0.0, 0.0, ball, ring)  # ball on a flat
    assert shape.k == 1.0
    assert impacts.equivalent_radius(shape) == pytest.approx(R, rel=1e-12)
    mass = kinematics(Params()).ball_mass
    E_star = hertz.effective_modulus(ball, ring)
    for v in (0.01, 0.3, 0.7, 2.0):
        sphere = hertz.hertz_impact(mass, v, R, E_star)
        elliptic = impacts.elliptic_impact(shape, mass, v, math.inf)  # no yield
        assert elliptic.force == pytest.approx(float(sphere.force), rel=1e-9)
        assert elliptic.p0_elastic == pytest.approx(float(sphere.p0), rel=1e-9)
        assert elliptic.semi_x == pytest.approx(float(sphere.radius), rel=1e-9)
        assert elliptic.semi_y == pytest.approx(float(sphere.radius), rel=1e-9)
        assert elliptic.restitution == 1.0 and elliptic.plastic_work == 0.0


def test_elastic_plastic_peak_from_the_energy_balance():
    """Above v_y the peak force is where the work of F(delta) (Hertz up to delta_y, then
    F_y + pi H R_e (delta - delta_y), Thornton 1997) equals the impact energy: solved here by a
    root finder on the work integral, and at v_y it meets the elastic force."""
    params = STEEL_45
    shape = end_edge_shape(params)
    mass = kinematics(params).ball_mass
    H = params.ring.hardness
    K = shape.stiffness
    v_y = impacts.yield_speed(shape, mass, H)
    F_y = K**0.4 * (1.25 * mass * v_y**2) ** 0.6
    assert float(shape.peak_pressure(F_y)) == pytest.approx(H, rel=1e-10)
    delta_y = (F_y / K) ** (2.0 / 3.0)
    k_p = math.pi * H * impacts.equivalent_radius(shape)
    for v in (0.1, 0.7, 3.0):
        energy = 0.5 * mass * v**2

        def work(delta):
            hertz_part = quad(lambda u: K * u**1.5, 0.0, delta_y, epsrel=1e-13)[0]
            return (
                hertz_part
                + quad(lambda u: F_y + k_p * (u - delta_y), delta_y, delta, epsrel=1e-13)[0]
            )

        delta_m = brentq(
            lambda dl, energy=energy: work(dl) - energy, delta_y, 1e-3, xtol=1e-18, rtol=1e-14
        )
        imp = impacts.elliptic_impact(shape, mass, v, H)
        assert imp.force == pytest.approx(F_y + k_p * (delta_m - delta_y), rel=1e-8)
        assert imp.p0 == H
    at_yield = impacts.elliptic_impact(shape, mass, v_y * (1 + 1e-9), H)
    assert at_yield.force == pytest.approx(F_y, rel=1e-8)


def test_exit_impact_at_the_defaults_matches_the_spec_figures():
    """docs/model.md 16.3's figures at the defaults: the exit impact on the end fillet's
    centreline at v_out = 0.70 m/s is an ellipse of aspect about 33 and equivalent radius about
    3.1 mm, about 89 N and 5.5 GPa (elastic, bearing steel); yield speeds about 0.054 m/s
    (45 steel) and 1.5 m/s (bearing steel); e about 0.62 for 45 steel.

    Measured: k 32.9, R_e 3.14 mm, 86.6 N, 5.48 GPa at 0.702 m/s (89 N is the force at
    0.72 m/s, section 6's exit speed), v_y 0.0544 and 1.464 m/s, e 0.619."""
    params = Params()
    geo = groove_geometry(params)
    kin = kinematics(params, geo.drop)
    shape = end_edge_shape(params)
    assert not shape.major_along_rolling  # the long axis lies across the groove
    assert shape.k == pytest.approx(33.0, rel=0.10)
    assert impacts.equivalent_radius(shape) == pytest.approx(3.1e-3, rel=0.05)
    v = ends.exit_speed(params, kin, geo.drop)
    assert v == pytest.approx(0.70, rel=0.01)
    elastic = impacts.elliptic_impact(shape, kin.ball_mass, v, params.ring.hardness)
    assert elastic.restitution == 1.0  # bearing steel: elastic
    assert elastic.force == pytest.approx(89.0, rel=0.05)
    assert elastic.p0 == pytest.approx(5.5e9, rel=0.05)
    # the sphere of section 6 (R_e = (1/R + 1/r_e)^-1 at 0.72 m/s) gave 41.7 N and 16 GPa
    R = params.bearing.ball_diameter / 2.0
    r_sphere = 1.0 / (1.0 / R + 1.0 / params.groove.edge_radius)
    sphere = hertz.hertz_impact(kin.ball_mass, 0.72, r_sphere, shape.E_star)
    assert float(sphere.force) == pytest.approx(41.7, rel=0.02)
    assert float(sphere.p0) == pytest.approx(16e9, rel=0.05)
    # the yield speeds and 45 steel's restitution
    v_y = {}
    for name in ("steel-45", "bearing-steel"):
        p = dataclasses.replace(params, ring=MATERIALS[name])
        v_y[name] = impacts.yield_speed(end_edge_shape(p), kin.ball_mass, p.ring.hardness)
    assert v_y["steel-45"] == pytest.approx(0.054, rel=0.10)
    assert v_y["bearing-steel"] == pytest.approx(1.5, rel=0.10)
    soft = impacts.elliptic_impact(
        end_edge_shape(STEEL_45), kin.ball_mass, v, STEEL_45.ring.hardness
    )
    assert soft.restitution == pytest.approx(0.62, rel=0.05)
    assert soft.p0 == pytest.approx(STEEL_45.ring.hardness, rel=1e-15)
    # the landing's side-edge contact is elliptic too, equivalent radius about 0.8 mm
    assert impacts.equivalent_radius(side_edge_shape(params)) == pytest.approx(0.8e-3, rel=0.10)


# ---------------------------------------------------------------------------------------------
# 16.5: the groove ends' kinematics


def _independent_kinematics(params: Params) -> tuple[float, float, float]:
    """(v_c, Delta, a_c) from docs/model.md 2 and 5, written out here."""
    b, g = params.bearing, params.groove
    omega_i = 2.0 * math.pi * params.operating.speed / 60.0
    gamma = b.ball_diameter * math.cos(b.contact_angle) / b.pitch_diameter
    omega_c = omega_i * (1.0 - gamma) / 2.0
    v_c = omega_c * b.pitch_diameter / 2.0
    R, ro, w = b.ball_diameter / 2.0, b.outer_curvature, g.width
    drop = R - math.sqrt(R**2 - w**2 / 4.0) - (ro - math.sqrt(ro**2 - w**2 / 4.0))
    a_c = omega_c**2 * b.pitch_diameter / 2.0 + GRAVITY * math.cos(g.center)
    return v_c, drop, a_c


@pytest.mark.parametrize(
    "changes",
    [{}, {"groove": {"width": 2.2e-3, "edge_radius": 0.5e-3}}, {"operating": {"speed": 3000.0}}],
)
def test_exit_speed_is_the_pivot_about_the_fillet_centre(changes, default_result):
    params = Params().with_(**changes)
    v_c, drop, _ = _independent_kinematics(params)
    pivot = params.bearing.ball_diameter / 2.0 + params.groove.edge_radius
    expected = v_c * math.sqrt(1.0 - ((pivot - drop) / pivot) ** 2)
    geo = groove_geometry(params)
    assert geo.drop == pytest.approx(drop, rel=1e-12)
    got = ends.exit_speed(params, kinematics(params, geo.drop), geo.drop)
    assert got == pytest.approx(expected, rel=1e-12)
    if not changes:
        assert got == pytest.approx(0.70, rel=0.01)
        assert default_result.impact_speed_exit_m_s == pytest.approx(expected, rel=1e-12)


def entry_integration(params: Params) -> dict[str, float]:
    """The ball's radial motion over the entry fillet, time-stepped (docs/model.md 16.5).

    z is the ball centre's descent from where a rigid ball would touch the fillet's crest. The
    inner ring stays where the ring displacement puts it: it overlaps that rigid ball by the
    approach at the entry, delta_r cos(psi_entry) - Pd/2 (the largest over the cage angles), so
    the inner contact is compressed by u_i = approach - z; the fillet's surface under the ball
    descends by h(t) = (R + r_e)(1 - cos phi), phi = v_c t / (R + r_e), as the ball pivots
    about its centre, so the fillet contact is compressed by u_f = z - h. Each contact is a
    Hertz spring K u^(3/2) (the inner raceway's and the end fillet's ellipses), the ball has
    mass m_b and feels a_c = omega_c^2 dm/2 + g cos(psi_g) outwards:

        m_b z'' = K_i max(u_i, 0)^(3/2) - K_f max(u_f, 0)^(3/2) + m_b a_c

    starting at rest in equilibrium on the fillet's crest, until the centre reaches Delta (the
    landing on the side edges). Separation: the last time a contact unloads."""
    b, g = params.bearing, params.groove
    v_c, drop, a_c = _independent_kinematics(params)
    loads = ball_set_loads(params, drop)
    psi_entry = g.center - g.span / 2.0
    approach = float(np.max(loads.distribution.delta_r * math.cos(psi_entry) - b.clearance / 2))
    K_i = loads.inner.stiffness
    K_f = end_edge_shape(params).stiffness
    m = math.pi * b.ball_diameter**3 / 6.0 * params.ball.density
    pivot = b.ball_diameter / 2.0 + g.edge_radius

    def h(t):
        return pivot * (1.0 - np.cos(v_c * t / pivot))

    def rhs(t, y):
        u_i, u_f = approach - y[0], y[0] - h(t)
        force = K_i * max(u_i, 0.0) ** 1.5 - K_f * max(u_f, 0.0) ** 1.5 + m * a_c
        return [y[1], force / m]

    def inner_unloads(t, y):
        return approach - y[0]

    def fillet_unloads(t, y):
        return y[0] - h(t)

    def lands(t, y):
        return y[0] - drop

    inner_unloads.direction = fillet_unloads.direction = -1
    lands.terminal, lands.direction = True, 1
    z0 = brentq(lambda z: K_i * (approach - z) ** 1.5 + m * a_c - K_f * z**1.5, 0.0, approach)
    sol = solve_ivp(
        rhs,
        (0.0, 10.0 * pivot / v_c),
        [z0, 0.0],
        method="DOP853",
        rtol=1e-10,
        atol=1e-16,
        max_step=1e-7,  # the contacts' natural period is about 9 us
        events=(inner_unloads, fillet_unloads, lands),
    )
    assert sol.status == 1, "the ball never landed"
    unloads = [
        (t, y) for i in (0, 1) for t, y in zip(sol.t_events[i], sol.y_events[i], strict=True)
    ]
    t_l, y_l = sol.t_events[2][0], sol.y_events[2][0]
    if not unloads:  # no unloading margin: the ball meets the side edges still in contact
        phi_l = v_c * t_l / pivot
        return dict(
            approach=approach,
            separation=math.nan,
            angle=math.nan,
            separation_speed=math.nan,
            speed=y_l[1],
            landing=pivot * math.sin(phi_l),
            landing_angle=phi_l,
        )
    t_s, y_s = max(unloads, key=lambda e: e[0])
    after = sol.t > t_s
    assert np.all(approach - sol.y[0][after] < 1e-12)  # no contact after separation
    assert np.all(sol.y[0][after] - h(sol.t[after]) < 1e-12)
    phi_s = v_c * t_s / pivot
    return dict(
        approach=approach,
        separation=y_s[0],
        angle=phi_s,
        separation_speed=y_s[1],
        speed=y_l[1],
        landing=pivot * math.sin(phi_s) + v_c * (t_l - t_s),
        inner_unload=sol.t_events[0][-1],
        fillet_unload=sol.t_events[1][-1],
    )


@pytest.fixture(scope="module")
def entry_run():
    params = Params()
    geo = groove_geometry(params)
    kin = kinematics(params, geo.drop)
    loads = ball_set_loads(params, geo.drop)
    entry, _ = ends.end_edges(params, kin, geo, loads)
    # the path as end_edges builds it, with the shares of the contacts' approaches
    psi = params.groove.center - params.groove.span / 2.0
    Q_end = raceway_load_at(psi, loads.distribution, loads.K_n, params.bearing.clearance)
    P_end = Q_end + kin.centrifugal_force + kin.weight * math.cos(psi)
    approach = float(np.max(loads.distribution.delta_r * math.cos(psi)))
    path = ends.entry_path(
        params,
        kin,
        geo.drop,
        approach,
        float(loads.inner.approach(Q_end)),
        float(end_edge_shape(params).approach(P_end)),
    )
    return params, entry, path, entry_integration(params)


def test_entry_separation_matches_the_time_stepped_ball(entry_run):
    """The separation point of 16.5: the ball follows the fillet down while both contacts
    unload and leaves them at the approach at the entry. Measured: the integration's
    separation descent agrees with entry_path's to 1e-5 and its pivot angle to 0.2 %; the
    fillet unloads 0.2 us before the inner ring."""
    params, entry, path, sim = entry_run
    assert path.separation == pytest.approx(sim["approach"], rel=1e-12)
    assert sim["separation"] == pytest.approx(path.separation, rel=0.01)
    assert sim["angle"] == pytest.approx(path.angle, rel=0.01)
    # both contacts unload within a microsecond of each other (together, 16.5)
    assert abs(sim["inner_unload"] - sim["fillet_unload"]) < 1e-6
    # the descent rate at separation: f v_c sin(phi_s), f about 0.45 (measured 0.9 % apart)
    assert path.share == pytest.approx(0.45, abs=0.01)
    v_c = kinematics(params).v_c
    assert sim["separation_speed"] == pytest.approx(
        path.share * v_c * math.sin(path.angle), rel=0.015
    )


def test_entry_landing_matches_the_time_stepped_ball(entry_run, default_result):
    """The landing on the side edges of 16.5, about 0.31 m/s at 6000 rpm. Measured: the
    integration lands at 0.3075 m/s against entry_path's 0.3095 (0.7 %), 0.447 mm from the
    fillet's centre against 0.446 mm."""
    _, entry, path, sim = entry_run
    assert sim["speed"] == pytest.approx(path.speed, rel=0.01)
    assert sim["landing"] == pytest.approx(path.landing, rel=0.01)
    assert entry.impact_speed == pytest.approx(path.speed, rel=1e-12)
    assert default_result.impact_speed_entry_m_s == pytest.approx(sim["speed"], rel=0.01)
    assert default_result.impact_speed_entry_m_s == pytest.approx(0.31, rel=0.03)
    assert default_result.entry_landing_mm == pytest.approx(sim["landing"] * 1e3, rel=0.01)
    # harder out than in (paper B), and faster than section 6's free fall from the crest
    _, drop, a_c = _independent_kinematics(Params())
    assert default_result.impact_speed_exit_m_s > default_result.impact_speed_entry_m_s
    assert sim["speed"] > math.sqrt(2.0 * a_c * drop)


@pytest.mark.parametrize(
    "changes",
    [
        {"operating": {"speed": 3000.0}},
        {"operating": {"radial_load": 1000.0}},
        {"groove": {"edge_radius": 0.1e-3}},
        {"groove": {"edge_radius": 0.5e-3}},
    ],
    ids=["3000rpm", "1000N", "fillet-0.1mm", "fillet-0.5mm"],
)
def test_entry_landing_away_from_the_defaults(changes):
    """Elsewhere the undamped contacts' oscillation about the quasi-static path (excited where
    the ball rolls from the raceway onto the fillet, about 10 nm at 6000 rpm) and the last
    sub-micrometre of unloading, where the soft springs cannot keep the ball on the path, set the
    landing speed's agreement. Measured: -1.3 % (3000 rpm), -0.1 % (1000 N), -2.2 % (r_e =
    0.1 mm), -1.3 % (r_e = 0.5 mm); the separation stays at the approach and the landing point
    within 0.3 %."""
    params = Params().with_(**changes)
    geo = groove_geometry(params)
    kin = kinematics(params, geo.drop)
    entry, _ = ends.end_edges(params, kin, geo, ball_set_loads(params, geo.drop))
    sim = entry_integration(params)
    assert sim["separation"] == pytest.approx(sim["approach"], rel=1e-6)
    assert sim["speed"] == pytest.approx(entry.impact_speed, rel=0.025)
    assert sim["speed"] < entry.impact_speed  # the quasi-static path is the upper bound here
    assert sim["landing"] == pytest.approx(entry.landing, rel=0.01)


@pytest.mark.parametrize(
    "changes",
    [{"operating": {"radial_load": 3000.0}}, {"groove": {"width": 2.5e-3}}],
    ids=["3000N", "width-2.5mm"],
)
def test_entry_without_unloading_margin(changes):
    """Approach >= Delta: the ball reaches the side edges (its centre at Delta) while still
    pressed between the inner ring and the fillet. On the quasi-static path its centre is at
    z = (1 - f) approach + f h, so that happens where the pivot has descended by
    h_l = (Delta - (1 - f) approach) / f < Delta, at speed f v_c sin(phi_l). Measured against
    the integration: that formula within 2.2 % (speed) and 0.1 % (place); taking phi where
    h = Delta instead is 12 % and 24 % fast, 10 % and 26 % far."""
    params = Params().with_(**changes)
    geo = groove_geometry(params)
    kin = kinematics(params, geo.drop)
    entry, _ = ends.end_edges(params, kin, geo, ball_set_loads(params, geo.drop))
    sim = entry_integration(params)
    assert sim["approach"] > geo.drop and math.isnan(sim["separation"])
    assert entry.impact_speed == pytest.approx(sim["speed"], rel=0.03)
    assert entry.landing == pytest.approx(sim["landing"], rel=0.01)


# ---------------------------------------------------------------------------------------------
# 16.2, 16.3: the outputs


def test_new_outputs_have_units_and_names_and_are_finite(default_result):
    specs = {spec.name: spec for spec in output_specs()}
    for name in NEW_OUTPUTS:
        assert name in specs, name
        assert specs[name].units and specs[name].long_name, name
        assert specs[name].dims == (), name
        value = getattr(default_result, name)
        assert np.isfinite(value), name
    assert specs["max_p0_GPa"].units == "GPa"
    assert specs["impact_work_exit_uJ"].units == "uJ"
    assert specs["impact_speed_entry_m_s"].units == "m s-1"
    assert specs["entry_landing_mm"].units == "mm"
    assert specs["restitution_exit"].units == "1"


@pytest.mark.parametrize("params", [Params(), STEEL_45], ids=["bearing-steel", "steel-45"])
def test_carried_pressures_stay_below_the_hardness(params):
    result = evaluate(params)
    H = params.ring.hardness / 1e9
    assert result.max_p0_GPa <= H * (1 + 1e-12)
    assert result.impact_p0_entry_GPa <= H * (1 + 1e-12)
    assert result.impact_p0_exit_GPa <= H * (1 + 1e-12)
    assert result.contact_p0_elastic_GPa > result.max_p0_GPa  # both rings yield somewhere
    assert 0.0 < result.restitution_exit <= 1.0 and 0.0 < result.restitution_entry <= 1.0
    assert result.impact_work_exit_uJ >= 0.0 and result.impact_work_entry_uJ >= 0.0


def _hertz_p0(P: np.ndarray, rho: tuple[float, ...], ball: Material, ring: Material) -> np.ndarray:
    """Elastic peak pressure of docs/model.md 4, solved here from the elliptic integrals."""
    sum_rho = sum(rho)
    F_rho = abs((rho[0] - rho[1]) + (rho[2] - rho[3])) / sum_rho

    def F_of_k(k):
        m = 1.0 - 1.0 / k**2
        return ((k**2 + 1.0) * ellipe(m) - 2.0 * ellipk(m)) / ((k**2 - 1.0) * ellipe(m))

    k = brentq(lambda k: F_of_k(k) - F_rho, 1.0001, 1e3, xtol=1e-14)
    E = ellipe(1.0 - 1.0 / k**2)
    E_star = 1.0 / ((1.0 - ball.nu**2) / ball.E + (1.0 - ring.nu**2) / ring.E)
    c = 3.0 * P / (2.0 * sum_rho * E_star)
    a = (2.0 * k**2 * E / math.pi) ** (1 / 3) * c ** (1 / 3)
    b = (2.0 * E / (math.pi * k)) ** (1 / 3) * c ** (1 / 3)
    return 3.0 * P / (2.0 * math.pi * a * b)


@pytest.mark.parametrize("params", [Params(), STEEL_45], ids=["bearing-steel", "steel-45"])
def test_plastic_ratios_are_the_elastic_peaks_over_the_onset_of_flow(params):
    """plastic_ratio_* = p0 / (1.6 Y), Y = H / 3 (docs/model.md 16.1, 16.2); the raceway's
    p0 solved independently from the ball loads (the largest outer contact load outside the
    groove, P = Q + F_c + G cos psi)."""
    result = evaluate(params)
    b = params.bearing
    drop = groove_geometry(params).drop
    dist = ball_set_loads(params, drop).distribution
    v_c, _, _ = _independent_kinematics(params)
    m_b = math.pi * b.ball_diameter**3 / 6.0 * params.ball.density
    P = dist.Q + m_b * v_c**2 / (b.pitch_diameter / 2.0) + m_b * GRAVITY * np.cos(dist.psi)
    P_max = float(P[~dist.inside].max())
    gamma = b.ball_diameter * math.cos(b.contact_angle) / b.pitch_diameter
    rho = (2 / b.ball_diameter, 2 / b.ball_diameter, -(2 / b.ball_diameter) * gamma / (1 + gamma))
    p0 = _hertz_p0(P_max, (*rho, -1 / b.outer_curvature), params.ball, params.ring)
    onset = 1.6 * params.ring.hardness / 3.0
    assert result.plastic_ratio_raceway == pytest.approx(p0 / onset, rel=1e-9)
    # the ends: the larger of the quasi-static end-edge peak and the impact's elastic peak
    geo = groove_geometry(params)
    kin = kinematics(params, geo.drop)
    entry, exit_ = ends.end_edges(params, kin, geo, ball_set_loads(params, geo.drop))
    for name, end in (("entry", entry), ("exit", exit_)):
        expected = max(end.p0, end.impact.p0_elastic) / onset
        assert getattr(result, f"plastic_ratio_{name}") == pytest.approx(expected, rel=1e-12)
    assert result.plastic_ratio_exit > 1.0  # the end edges yield on either ring
    # the largest elastic peak is the largest of the parts'
    assert result.contact_p0_elastic_GPa == pytest.approx(
        max(
            p0,
            entry.p0,
            exit_.p0,
            entry.impact.p0_elastic,
            exit_.impact.p0_elastic,
            result.plastic_ratio_side * onset,
        )
        / 1e9,
        rel=1e-12,
    )
