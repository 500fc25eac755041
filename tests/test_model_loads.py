"""Radial load distribution over the discrete ball set with the groove (docs/model.md section 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from groovewear.model import evaluate
from groovewear.model.groove import groove_geometry
from groovewear.model.hertz import combined_stiffness, inner_race_shape, outer_race_shape
from groovewear.model.kinematics import kinematics
from groovewear.model.loads import (
    in_groove,
    load_distribution,
    raceway_load_at,
    stribeck_qmax,
    wrap_angle,
)
from groovewear.model.parameters import Params

DEFAULT = Params()
NO_GROOVE_SPAN = 1e-9  # [rad]: a groove no ball can be inside


def _K_n(p: Params = DEFAULT) -> float:
    b = p.bearing
    gamma = kinematics(p).gamma
    outer = outer_race_shape(b.ball_diameter, b.outer_curvature, gamma, p.ball, p.ring)
    inner = inner_race_shape(b.ball_diameter, b.inner_curvature, gamma, p.ball, p.ring)
    return combined_stiffness(inner.stiffness, outer.stiffness)


def _distribution(
    p: Params = DEFAULT,
    drop: float | None = None,
    span: float | None = None,
    steps: int = 12,
    balls: int | None = None,
    radial_load: float | None = None,
):
    return load_distribution(
        p.operating.radial_load if radial_load is None else radial_load,
        p.bearing.balls if balls is None else balls,
        _K_n(p),
        p.bearing.contact_angle,
        p.bearing.clearance,
        p.groove.center,
        p.groove.span if span is None else span,
        groove_geometry(p).drop if drop is None else drop,
        steps,
    )


def test_stribeck_jr_of_half_is_0_2288() -> None:
    # J_r(0.5) = (1 / 2 pi) int_{-pi/2}^{pi/2} cos^(5/2) psi dpsi (Harris, ch. 7)
    J_r = quad(lambda psi: math.cos(psi) ** 2.5, -math.pi / 2, math.pi / 2)[0] / (2 * math.pi)
    assert J_r == pytest.approx(0.2288, abs=0.00005)
    assert stribeck_qmax(2000.0, 14, 0.0) == pytest.approx(2000.0 / (14 * 0.2288), rel=1e-12)


@pytest.mark.parametrize("alpha_deg", [0.0, 15.0])
def test_qmax_approaches_stribeck_as_the_ball_count_grows(alpha_deg: float) -> None:
    alpha = math.radians(alpha_deg)
    p = DEFAULT.with_(bearing={"contact_angle": alpha})
    J_r = quad(lambda psi: math.cos(psi) ** 2.5, -math.pi / 2, math.pi / 2)[0] / (2 * math.pi)
    errors = []
    for Z in (14, 40, 100, 400, 1000):
        dist = _distribution(p, drop=0.0, span=NO_GROOVE_SPAN, steps=1, balls=Z)
        q_max = dist.Q[0].max()  # psi_0 = 0: ball 0 sits on the load line
        errors.append(abs(2000.0 / (q_max * Z * math.cos(alpha)) - J_r))
        # the shape is Stribeck's Q_max cos^(3/2) psi
        loaded = dist.Q[0] > 0
        expected = q_max * np.cos(dist.psi[0][loaded]) ** 1.5
        np.testing.assert_allclose(dist.Q[0][loaded], expected, rtol=1e-9)
        if Z >= 100:
            assert q_max == pytest.approx(stribeck_qmax(2000.0, Z, alpha), rel=2.2e-4)
    assert errors[-1] < 1e-6 * J_r
    assert errors[-1] < errors[0]


@pytest.mark.parametrize("radial_load", [1000.0, 2000.0, 3000.0])
@pytest.mark.parametrize("alpha_deg", [0.0, 15.0])
@pytest.mark.parametrize("clearance_um", [0.0, 10.0])
def test_equilibrium_carries_the_radial_load(
    radial_load: float, alpha_deg: float, clearance_um: float
) -> None:
    p = DEFAULT.with_(
        bearing={"contact_angle": math.radians(alpha_deg), "clearance": clearance_um * 1e-6}
    )
    dist = _distribution(p, steps=36, radial_load=radial_load)
    total = (dist.Q * np.cos(dist.psi)).sum(axis=1) * math.cos(p.bearing.contact_angle)
    np.testing.assert_allclose(total, radial_load, rtol=1e-9)
    # Q_j = K_n max(delta_r cos psi_j - Pd/2 - Delta_j, 0)^(3/2)
    offset = p.bearing.clearance / 2 + np.where(dist.inside, groove_geometry(p).drop, 0.0)
    delta = dist.delta_r[:, None] * np.cos(dist.psi) - offset
    np.testing.assert_allclose(dist.Q, _K_n(p) * np.maximum(delta, 0.0) ** 1.5, rtol=1e-12)


def test_azimuths_step_the_cage_over_one_ball_pitch() -> None:
    dist = _distribution(steps=9)
    Z = DEFAULT.bearing.balls
    psi0 = np.arange(9) * 2 * math.pi / Z / 9
    expected = wrap_angle(psi0[:, None] + 2 * math.pi * np.arange(Z)[None, :] / Z)
    np.testing.assert_allclose(dist.psi, expected, atol=1e-12)
    np.testing.assert_array_equal(
        dist.inside, np.abs(wrap_angle(dist.psi - DEFAULT.groove.center)) < DEFAULT.groove.span / 2
    )
    assert in_groove(
        np.radians([-11.9, 0.0, 11.9, 12.1, 180.0]), 0.0, math.radians(24)
    ).tolist() == [
        True,
        True,
        True,
        False,
        False,
    ]


def test_ball_in_a_deep_groove_carries_no_load_and_its_neighbours_more() -> None:
    drop = groove_geometry(DEFAULT).drop
    with_groove = _distribution(steps=36)
    without = _distribution(drop=0.0, steps=36)
    # the drop exceeds the elastic approach of the ball on the load line without the groove
    approach = without.delta_r.max() - DEFAULT.bearing.clearance / 2
    assert drop > approach
    assert with_groove.inside.any()
    assert np.all(with_groove.Q[with_groove.inside] == 0.0)
    assert np.all(without.Q[with_groove.inside] > 0.0)
    # the neighbours: the loaded balls next to the groove, at the same cage angle
    pitch = 2 * math.pi / DEFAULT.bearing.balls
    for s in range(36):
        if not with_groove.inside[s].any():
            continue
        outside = ~with_groove.inside[s]
        near = outside & (np.abs(with_groove.psi[s]) < DEFAULT.groove.span / 2 + pitch)
        assert near.any()
        assert np.all(with_groove.Q[s][near] > without.Q[s][near])
    # the most loaded raceway location over all configurations is beside the groove
    j = np.unravel_index(np.argmax(with_groove.Q), with_groove.Q.shape)
    assert abs(with_groove.psi[j]) >= DEFAULT.groove.span / 2
    assert abs(with_groove.psi[j]) < DEFAULT.groove.span / 2 + pitch
    assert with_groove.Q.max() > without.Q.max()


def test_shallow_drop_leaves_the_groove_ball_partly_loaded() -> None:
    # under a heavy load the elastic approach exceeds the drop: Q = K_n (delta_r cos psi - Delta)^1.5
    drop = groove_geometry(DEFAULT).drop
    dist = _distribution(steps=36, radial_load=8000.0)
    on_line = dist.inside & (np.abs(dist.psi) < 1e-12)
    assert on_line.any()
    s = np.nonzero(on_line.any(axis=1))[0][0]
    expected = _K_n() * (dist.delta_r[s] - drop) ** 1.5
    assert dist.delta_r[s] > drop
    assert dist.Q[on_line][0] == pytest.approx(expected, rel=1e-12)


def test_raceway_load_at_an_azimuth_is_the_largest_over_cage_angles() -> None:
    dist = _distribution(steps=36)
    K_n = _K_n()
    psi = math.radians(-12.0)
    expected = K_n * max(dr * math.cos(psi) for dr in dist.delta_r) ** 1.5
    assert raceway_load_at(psi, dist, K_n, 0.0) == pytest.approx(expected, rel=1e-12)


def test_evaluate_reports_the_unloaded_groove_ball_and_the_load_peak_beside_it() -> None:
    p = DEFAULT.with_(numerics={"layers": 2, "cage_steps": 36, "profiles": True})
    result = evaluate(p)
    assert result.status == "ok"
    assert result.ball_unloaded_in_groove is True
    load = result.contact_load_N
    psi = np.radians(np.arange(-180.0, 180.0, 0.5))
    peak = abs(psi[np.argmax(load)])
    assert DEFAULT.groove.span / 2 <= peak < DEFAULT.groove.span / 2 + 2 * math.pi / 14
    assert result.max_contact_load_N == pytest.approx(load.max(), rel=1e-12)
    # in the groove the ball presses on the ring with its centrifugal force and weight only
    kin = kinematics(p, drop=groove_geometry(p).drop)
    inside = np.abs(psi) < DEFAULT.groove.span / 2 - math.radians(1)
    assert np.all(load[inside] <= kin.centrifugal_force_groove + kin.weight + 1e-12)
    heavy = evaluate(p.with_(operating={"radial_load": 8000.0}))
    assert heavy.ball_unloaded_in_groove is False
