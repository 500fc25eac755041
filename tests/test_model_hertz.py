"""Exact Hertz point contact (docs/model.md section 4), its limits and the end-edge scale (section 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ellipe, ellipk

from groovewear.model.groove import end_edge_shape
from groovewear.model.hertz import (
    combined_stiffness,
    contact_shape,
    effective_modulus,
    inner_race_shape,
    outer_race_shape,
)
from groovewear.model.kinematics import kinematics
from groovewear.model.parameters import MATERIALS, Material, Params

STEEL = MATERIALS["bearing-steel"]
SI3N4 = MATERIALS["si3n4"]
# docs/model.md 4 reference point: alpha = 0, Si3N4 ball on the bearing steel outer race
ALPHA0 = Params().with_(bearing={"contact_angle": 0.0})
Q_REF = 624.3  # [N], 4.37 Fr / Z at Fr = 2000 N


def _half_unit(quoted: str) -> float:
    """Half a unit in the last quoted digit: the tolerance the quoted digits imply."""
    decimals = len(quoted.split(".")[1]) if "." in quoted else 0
    return 0.5 * 10.0**-decimals


def assert_quoted(value: float, quoted: str) -> None:
    assert value == pytest.approx(float(quoted), abs=_half_unit(quoted)), (value, quoted)


def _outer(p: Params = ALPHA0):
    b = p.bearing
    gamma = kinematics(p).gamma
    return outer_race_shape(b.ball_diameter, b.outer_curvature, gamma, p.ball, p.ring)


def _inner(p: Params = ALPHA0):
    b = p.bearing
    gamma = kinematics(p).gamma
    return inner_race_shape(b.ball_diameter, b.inner_curvature, gamma, p.ball, p.ring)


def test_reference_point_of_model_md_4() -> None:
    shape = _outer()
    a, b = shape.semi_axes(Q_REF)
    assert_quoted(shape.sum_rho, "293.1")
    assert_quoted(shape.F_rho, "0.8697")
    assert_quoted(shape.k, "5.641")
    assert_quoted(float(a) * 1e3, "0.791")
    assert_quoted(float(b) * 1e3, "0.140")
    assert_quoted(float(shape.peak_pressure(Q_REF)) / 1e9, "2.69")
    assert_quoted(float(shape.approach(Q_REF)) * 1e6, "8.68")
    # the semi-major axis lies across the raceway
    assert not shape.major_along_rolling


def test_reference_inner_contact_adds_about_9_um() -> None:
    assert_quoted(float(_inner().approach(Q_REF)) * 1e6, "8.9")


def test_ellipticity_solves_the_curvature_difference_equation() -> None:
    shape = _outer()
    k = shape.k
    m = 1 - 1 / k**2
    F_of_k = ((k**2 + 1) * ellipe(m) - 2 * ellipk(m)) / ((k**2 - 1) * ellipe(m))  # docs/model.md 4
    assert F_of_k == pytest.approx(shape.F_rho, rel=1e-10)
    assert shape.E_k == pytest.approx(ellipe(m), rel=1e-12)
    assert shape.K_k == pytest.approx(ellipk(m), rel=1e-12)
    # p0 = 3Q / (2 pi a b)
    a, b = shape.semi_axes(Q_REF)
    assert float(shape.peak_pressure(Q_REF)) == pytest.approx(
        3 * Q_REF / (2 * math.pi * a * b), rel=1e-12
    )


def test_effective_modulus() -> None:
    expected = 1 / ((1 - 0.29**2) / 310e9 + (1 - 0.30**2) / 207e9)
    assert effective_modulus(SI3N4, STEEL) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("Q", [1.0, 100.0, 2500.0])
@pytest.mark.parametrize("radius", [1e-3, 3.175e-3, 10e-3])
def test_sphere_on_flat_limit(Q: float, radius: float) -> None:
    shape = contact_shape(1 / radius, 1 / radius, 0.0, 0.0, SI3N4, STEEL)
    E_star = effective_modulus(SI3N4, STEEL)
    a_flat = (3 * Q * radius / (4 * E_star)) ** (1 / 3)  # Johnson (4.22)
    a, b = shape.semi_axes(Q)
    assert shape.k == 1.0
    assert float(a) == pytest.approx(a_flat, rel=1e-12)
    assert float(b) == pytest.approx(a_flat, rel=1e-12)
    assert float(shape.approach(Q)) == pytest.approx(a_flat**2 / radius, rel=1e-12)


@pytest.mark.parametrize("F_rho", [1e-5, 1e-4, 1e-3])
def test_nearly_circular_contact_tends_to_the_sphere_on_flat(F_rho: float) -> None:
    radius = 3.175e-3
    Q = 500.0
    E_star = effective_modulus(SI3N4, STEEL)
    a_flat = (3 * Q * radius / (4 * E_star)) ** (1 / 3)
    # a slightly elliptical contact of the same curvature sum 2/R and curvature difference F_rho
    split = F_rho / radius
    shape = contact_shape(1 / radius + split, 1 / radius - split, 0.0, 0.0, SI3N4, STEEL)
    assert shape.F_rho == pytest.approx(F_rho, rel=1e-9)
    a, b = shape.semi_axes(Q)
    assert shape.k > 1.0
    assert float(np.sqrt(a * b)) == pytest.approx(a_flat, rel=1e-6)
    assert float(shape.approach(Q)) == pytest.approx(a_flat**2 / radius, rel=1e-6)


def _hamrock_brewe(rx: float, ry: float, Q: float, E_star: float) -> tuple[float, ...]:
    """Hamrock & Brewe (1983) closed forms: (k, a, b, delta) [-, m, m, m]; Rx along rolling."""
    ratio = ry / rx
    k = 1.0339 * ratio**0.636
    E_bar = 1.0003 + 0.5968 / ratio
    F_bar = 1.5277 + 0.6023 * math.log(ratio)
    R = 1 / (1 / rx + 1 / ry)
    E_prime = 2 * E_star
    a = (6 * k**2 * E_bar * Q * R / (math.pi * E_prime)) ** (1 / 3)
    b = (6 * E_bar * Q * R / (math.pi * k * E_prime)) ** (1 / 3)
    delta = F_bar * (9 / (2 * E_bar * R) * (Q / (math.pi * k * E_prime)) ** 2) ** (1 / 3)
    return k, a, b, delta


@pytest.mark.parametrize("contact_angle_deg", [0.0, 15.0])
@pytest.mark.parametrize("race", ["outer", "inner"])
def test_hamrock_brewe_cross_check(race: str, contact_angle_deg: float) -> None:
    p = Params().with_(bearing={"contact_angle": math.radians(contact_angle_deg)})
    b = p.bearing
    gamma = kinematics(p).gamma
    R = b.ball_diameter / 2
    if race == "outer":
        shape = _outer(p)
        rho_x = 1 / R - (1 / R) * gamma / (1 + gamma)
        rho_y = 1 / R - 1 / b.outer_curvature
    else:
        shape = _inner(p)
        rho_x = 1 / R + (1 / R) * gamma / (1 - gamma)
        rho_y = 1 / R - 1 / b.inner_curvature
    k, a, b_, delta = _hamrock_brewe(1 / rho_x, 1 / rho_y, Q_REF, shape.E_star)
    a_ex, b_ex = shape.semi_axes(Q_REF)
    assert shape.k == pytest.approx(k, rel=0.03)
    assert float(a_ex) == pytest.approx(a, rel=0.03)
    assert float(b_ex) == pytest.approx(b_, rel=0.03)
    assert float(shape.approach(Q_REF)) == pytest.approx(delta, rel=0.03)


def test_load_deflection_constant_and_series_stiffness() -> None:
    outer, inner = _outer(), _inner()
    for shape in (outer, inner):
        # Q = K delta^(3/2) at any load
        for Q in (10.0, Q_REF, 3000.0):
            assert shape.stiffness * float(shape.approach(Q)) ** 1.5 == pytest.approx(Q, rel=1e-9)
    K_n = combined_stiffness(inner.stiffness, outer.stiffness)
    # in series the approaches add at the same load
    total = float(outer.approach(Q_REF) + inner.approach(Q_REF))
    assert K_n * total**1.5 == pytest.approx(Q_REF, rel=1e-9)


def test_end_edge_scale_of_model_md_6() -> None:
    p = Params()
    shape = end_edge_shape(p)
    a, b = shape.semi_axes(850.0)
    assert_quoted(float(a) * 1e3, "1.07")
    assert_quoted(float(b) * 1e3, "0.032")
    assert_quoted(float(shape.peak_pressure(850.0)) / 1e9, "11.7")
    # about 0.6 N per micrometre of edge: the load over the ellipse's length 2a
    # "a line load of about 0.6 N per micrometre": the peak line load 3Q / (4a)
    assert 3 * 850.0 / (4 * float(a) * 1e6) == pytest.approx(0.6, abs=0.05)


def test_conformal_contact_is_refused() -> None:
    with pytest.raises(ValueError, match="curvature sum must be positive"):
        contact_shape(1.0, 1.0, -2.0, -1.0, SI3N4, Material("x", 200e9, 0.3, 7800.0))
