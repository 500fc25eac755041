"""Groove statics: drop, edge angle, edge forces, edge-fillet contacts, feasibility (docs/model.md 5, 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groovewear.model import evaluate, evaluate_batch
from groovewear.model.groove import edge_forces, end_edge_shape, groove_geometry, side_edge_shape
from groovewear.model.kinematics import kinematics
from groovewear.model.loads import ball_set_loads, raceway_load_at
from groovewear.model.parameters import Params

FAST = {"layers": 3, "cage_steps": 8}
DEFAULT = Params()


def _closed_form(width: float, p: Params = DEFAULT) -> tuple[float, float]:
    """(drop, phi) of docs/model.md 5 [m, rad]."""
    R = p.bearing.ball_diameter / 2
    ro = p.bearing.outer_curvature
    y_e = ro - math.sqrt(ro**2 - width**2 / 4)
    return R - math.sqrt(R**2 - width**2 / 4) - y_e, math.asin(width / (2 * R))


@pytest.mark.parametrize("width_mm", [0.5, 1.5, 3.0, 4.5, 6.0])
def test_drop_and_edge_angle_closed_forms(width_mm: float) -> None:
    p = DEFAULT.with_(groove={"width": width_mm * 1e-3, "depth": 2e-3})
    geo = groove_geometry(p)
    drop, phi = _closed_form(width_mm * 1e-3, p)
    assert geo.feasible and geo.reason == ""
    assert geo.drop == pytest.approx(drop, rel=1e-12)
    assert geo.edge_angle == pytest.approx(phi, rel=1e-12)
    assert geo.drop > 0  # ro > R
    ro = p.bearing.outer_curvature
    assert geo.edge_height == pytest.approx(ro - math.sqrt(ro**2 - (width_mm * 1e-3) ** 2 / 4))


def test_default_groove_drop_and_edge_angle() -> None:
    result = evaluate(DEFAULT.with_(numerics=FAST))
    drop, phi = _closed_form(3.0e-3)
    assert result.groove_drop_um == pytest.approx(drop * 1e6, rel=1e-12)
    assert result.edge_angle_deg == pytest.approx(math.degrees(phi), rel=1e-12)
    assert result.groove_drop_um == pytest.approx(25.60, abs=0.005)
    assert result.edge_angle_deg == pytest.approx(28.19, abs=0.005)


def _resultant(N1: float, N2: float, phi: float) -> np.ndarray:
    """Force of the two edges on the ball in the cross-section, (axial, radial) components.

    Edge 1 at axial +w/2 touches the ball at angle phi from the radial line through the ball
    centre, edge 2 at -phi; each pushes along its contact normal toward the ball centre."""
    return N1 * np.array([math.sin(phi), math.cos(phi)]) + N2 * np.array(
        [-math.sin(phi), math.cos(phi)]
    )


@pytest.mark.parametrize("alpha_deg", [0.0, 5.0, 15.0, 25.0])
@pytest.mark.parametrize("width_mm", [3.0, 4.0, 5.0])  # phi > alpha
def test_edge_forces_balance_the_load_along_the_contact_angle(
    alpha_deg: float, width_mm: float
) -> None:
    P = 7.5
    alpha = math.radians(alpha_deg)
    phi = math.asin(width_mm / 6.35)
    N1, N2 = (float(v) for v in edge_forces(P, phi, alpha))
    # statics: the edges' resultant equals the load P acting at the contact angle
    np.testing.assert_allclose(
        _resultant(N1, N2, phi), P * np.array([math.sin(alpha), math.cos(alpha)]), rtol=1e-12
    )
    assert N1 == pytest.approx(P * math.sin(phi + alpha) / math.sin(2 * phi), rel=1e-12)
    assert N2 == pytest.approx(P * math.sin(phi - alpha) / math.sin(2 * phi), rel=1e-12)
    if alpha_deg == 0.0:
        assert N1 == pytest.approx(P / (2 * math.cos(phi)), rel=1e-12)
        assert N2 == pytest.approx(N1, rel=1e-12)
    else:
        assert N1 > N2  # the loaded edge carries more (paper B's narrow side)
    # statics divides by cos(phi) (deviation 3): the edge forces exceed paper A's P cos(phi) / 2
    assert N1 + N2 > P * math.cos(phi)


def test_edge_forces_broadcast_over_loads() -> None:
    P = np.array([0.0, 1.0, 2.0, 10.0])
    N1, N2 = edge_forces(P, math.radians(28.0), math.radians(15.0))
    assert N1.shape == P.shape and N2.shape == P.shape
    np.testing.assert_allclose(N1, P * N1[1], rtol=1e-12)
    np.testing.assert_allclose(N2, P * N2[1], rtol=1e-12)


def test_far_edge_unloads_when_phi_does_not_exceed_alpha() -> None:
    phi = math.radians(10.0)
    N1, N2 = edge_forces(np.array([3.0]), phi, math.radians(15.0))
    assert float(N2[0]) == 0.0
    assert float(N1[0]) > 0.0


def test_evaluated_edge_forces_at_the_contact_angle() -> None:
    for alpha_deg in (0.0, 15.0):
        p = DEFAULT.with_(bearing={"contact_angle": math.radians(alpha_deg)}, numerics=FAST)
        result = evaluate(p)
        geo = groove_geometry(p)
        kin = kinematics(p, drop=geo.drop)
        # in the groove the ball is unloaded: P = F_c(omega_cg) + G cos psi, largest at psi = 0
        P = kin.centrifugal_force_groove + kin.weight
        alpha = p.bearing.contact_angle
        s2 = math.sin(2 * geo.edge_angle)
        loaded, other = result.edge_force_N
        assert loaded == pytest.approx(P * math.sin(geo.edge_angle + alpha) / s2, rel=1e-9)
        assert other == pytest.approx(P * math.sin(geo.edge_angle - alpha) / s2, rel=1e-9)
        if alpha_deg == 0.0:
            assert loaded == pytest.approx(other, rel=1e-12)
        else:
            assert loaded > other


def test_edge_fillet_contact_curvatures() -> None:
    b, g = DEFAULT.bearing, DEFAULT.groove
    R = b.ball_diameter / 2
    side = side_edge_shape(DEFAULT)
    # side edge: convex r_e across, concave dm/2 + R along the rolling direction (docs/model.md 5)
    assert side.sum_rho == pytest.approx(
        2 / R - 1 / (b.pitch_diameter / 2 + R) + 1 / g.edge_radius, rel=1e-12
    )
    assert side.major_along_rolling
    # end edge: convex r_e along the rolling direction, concave ro across (docs/model.md 6)
    end = end_edge_shape(DEFAULT)
    assert end.sum_rho == pytest.approx(
        2 / R + 1 / g.edge_radius - 1 / b.outer_curvature, rel=1e-12
    )
    assert not end.major_along_rolling
    assert end.k > side.k > 1.0


@pytest.mark.parametrize("center_deg", [0.0, 10.0])
def test_end_edge_loads_are_the_raceway_loads_at_the_groove_ends(center_deg: float) -> None:
    p = DEFAULT.with_(groove={"center": math.radians(center_deg)}, numerics=FAST)
    result = evaluate(p)
    b, g = p.bearing, p.groove
    geo = groove_geometry(p)
    kin = kinematics(p, drop=geo.drop)
    loads = ball_set_loads(p, geo.drop)  # docs/model.md 3
    dist, K_n = loads.distribution, loads.K_n
    for psi_end, value in (
        (g.center - g.span / 2, result.end_edge_load_entry_N),
        (g.center + g.span / 2, result.end_edge_load_exit_N),
    ):
        # P = Q(psi_g -+ theta/2) + F_c (docs/model.md 6; the weight term is below 2e-5 of it)
        expected = raceway_load_at(psi_end, dist, K_n, b.clearance) + kin.centrifugal_force
        assert value == pytest.approx(expected, rel=1e-4)
    if center_deg == 0.0:
        assert result.end_edge_load_entry_N == pytest.approx(result.end_edge_load_exit_N, rel=1e-9)
    else:  # the entry end is nearer the load line
        assert result.end_edge_load_entry_N > result.end_edge_load_exit_N


@pytest.mark.parametrize("width_mm", [6.35, 7.0])
def test_groove_as_wide_as_the_ball_is_infeasible(width_mm: float) -> None:
    p = DEFAULT.with_(groove={"width": width_mm * 1e-3}, numerics=FAST)
    geo = groove_geometry(p)
    assert not geo.feasible
    assert "width" in geo.reason and "ball diameter" in geo.reason
    result = evaluate(p)
    assert result.status == "infeasible"
    assert "width" in result.message
    assert math.isnan(result.wear_mass_mg)
    assert result.shed_per_layer.shape == (FAST["layers"],)


def test_ball_reaching_the_recess_floor_is_infeasible() -> None:
    drop, _ = _closed_form(DEFAULT.groove.width)
    p = DEFAULT.with_(groove={"depth": 0.5 * drop}, numerics=FAST)
    result = evaluate(p)
    assert result.status == "infeasible"
    assert "floor" in result.message
    assert math.isnan(result.wear_mass_mg)
    # just deep enough: feasible
    ok = evaluate(DEFAULT.with_(groove={"depth": 1.01 * drop}, numerics=FAST))
    assert ok.status == "ok"


def test_infeasible_points_do_not_stop_a_batch() -> None:
    good = DEFAULT.with_(numerics=FAST)
    bad = good.with_(groove={"width": 7e-3})
    results = evaluate_batch([good, bad, good])
    assert [r.status for r in results] == ["ok", "infeasible", "ok"]
    assert results[0].wear_mass_mg == results[2].wear_mass_mg


def test_end_edge_ellipse_longer_than_the_edge_is_capped_at_half_the_width() -> None:
    # docs/model.md 6: a > w/2 at an end edge -> a = w/2, p0 scaled so the pressure still
    # integrates to the load; at w = 1 mm this capped p0 is the largest elastic peak of the
    # point, and the carried peak is the ring's hardness (16.2)
    width = 1.0e-3
    p = DEFAULT.with_(groove={"width": width}, numerics=FAST)
    result = evaluate(p)
    assert result.status == "ok"
    P = max(result.end_edge_load_entry_N, result.end_edge_load_exit_N)
    shape = end_edge_shape(p)
    a, b = (float(v) for v in shape.semi_axes(P))
    assert a > width / 2
    capped_p0 = 3 * P / (2 * math.pi * (width / 2) * b)
    assert result.contact_p0_elastic_GPa == pytest.approx(capped_p0 / 1e9, rel=1e-9)
    assert result.max_p0_GPa == pytest.approx(p.ring.hardness / 1e9, rel=1e-12)
    assert capped_p0 == pytest.approx(float(shape.peak_pressure(P)) * a / (width / 2), rel=1e-12)
