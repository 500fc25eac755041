"""Impacts of the ball on the groove: the elliptic Hertz impact and its yield (docs/model.md 16.3).

The ball strikes the groove's fillets where the ring surface is curved differently along and
across the groove, so the impact contact is an ellipse (section 4's exact contact), not a sphere.
Its force-approach law is Q = K delta^(3/2) with K the stiffness of that ellipse
(``ContactShape.stiffness``); the elastic peak follows from the energy balance
1/2 m v^2 = (2/5) K delta^(5/2) (Johnson 1985, 11.4), which reduces to the sphere's closed form
for a circular contact.

Above the yield speed v_y, at which the elastic peak pressure reaches the limiting pressure,
taken as the hardness H (16.1), the contact is elastic-perfectly-plastic (Thornton 1997): the
pressure is capped at H, the force grows by pi H R_e per unit approach beyond yield, with R_e the
contact's equivalent radius sqrt(R' R''), and the restitution is Thornton's e(v).

.. [1] Johnson, K. L. (1985). Contact Mechanics, ch. 11. Cambridge University Press.
   doi:10.1017/CBO9781139171731
.. [2] Thornton, C. (1997). Coefficient of restitution for collinear collisions of elastic-
   perfectly plastic spheres. J. Appl. Mech. 64(2): 383-386. doi:10.1115/1.2787319
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from groovewear.model.hertz import ContactShape, truncation

#: sqrt(6 sqrt(3) / 5): the prefactor of Thornton's restitution, eq. 19 of [2]
_THORNTON_PREFACTOR = math.sqrt(6.0 * math.sqrt(3.0) / 5.0)


def thornton_restitution(speed: float, yield_speed: float) -> float:
    """Thornton's coefficient of restitution of an elastic-perfectly-plastic impact [-].

    e = sqrt(6 sqrt(3) / 5) sqrt(1 - x^2/6) [x / (x + 2 sqrt(6/5 - x^2/5))]^(1/4), x = v_y / v,
    for v > v_y ([2] eq. 19; asymptote 1.185 x^(1/4)); e = 1 for v <= v_y (elastic).

    Parameters
    ----------
    speed : normal impact speed v [m/s]
    yield_speed : v_y, the speed at which the elastic peak pressure reaches H [m/s]
    """
    if speed <= yield_speed or speed <= 0.0:
        return 1.0
    x = yield_speed / speed
    e = (
        _THORNTON_PREFACTOR
        * math.sqrt(1.0 - x * x / 6.0)
        * (x / (x + 2.0 * math.sqrt(6.0 / 5.0 - x * x / 5.0))) ** 0.25
    )
    return min(e, 1.0)  # e(v_y) = 1 exactly; rounding just above v_y must not exceed it


def equivalent_radius(shape: ContactShape) -> float:
    """R_e = sqrt(R' R''), the equivalent radius of an elliptic contact whose relative principal
    curvatures are 1/R' = sum_rho (1 + F) / 2 and 1/R'' = sum_rho (1 - F) / 2 [m]
    (Johnson 1985, 4.2); R_e = R for a sphere on a flat."""
    return 2.0 / (shape.sum_rho * math.sqrt(max(1.0 - shape.F_rho**2, 0.0)))


@dataclass(frozen=True)
class Impact:
    """Peak of an impact on a groove fillet (docs/model.md 16.3).

    Attributes
    ----------
    speed : normal speed at first contact v [m/s]
    mass : the striking mass (the ball's, or its share on one of two edges) [kg]
    energy : kinetic energy of the normal motion 1/2 m v^2 [J]
    force : peak force (elastic, or elastic-plastic above v_y) [N]
    semi_x, semi_y : semi-axes of the truncated field at the peak, across and along the groove
        (the elastic ellipse at the peak force enlarged by lambda, 16.2) [m]
    p0_elastic : the elastic Hertz peak pressure at the peak force [Pa]
    p0 : the carried peak pressure, min(p0_elastic, H) [Pa]
    cap : truncation level s = H / p0_elastic of the field, >= 1 when elastic [-]
    yield_speed : v_y [m/s]
    restitution : Thornton's e(v) [-]
    plastic_work : first-pass plastic work (1 - e^2) 1/2 m v^2 [J]
    """

    speed: float
    mass: float
    energy: float
    force: float
    semi_x: float
    semi_y: float
    p0_elastic: float
    p0: float
    cap: float
    yield_speed: float
    restitution: float
    plastic_work: float

    @classmethod
    def none(cls, mass: float) -> Impact:
        """No impact (the ball never leaves its contacts)."""
        return cls(0.0, mass, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, math.inf, 1.0, 0.0)


def yield_speed(shape: ContactShape, mass: float, hardness: float) -> float:
    """v_y: the impact speed at which the elliptic contact's elastic peak pressure reaches the
    limiting pressure H (docs/model.md 16.3) [m/s]. p0 grows as Q^(1/3), so the yield load is
    Q_y = (H / p0(1 N))^3 N; its approach delta_y = (Q_y / K)^(2/3) stores (2/5) K delta_y^(5/2)."""
    K = shape.stiffness
    Q_y = (hardness / float(shape.peak_pressure(1.0))) ** 3
    delta_y = (Q_y / K) ** (2.0 / 3.0)
    return math.sqrt(0.8 * K * delta_y**2.5 / mass)


def elliptic_impact(shape: ContactShape, mass: float, speed: float, hardness: float) -> Impact:
    """The impact of ``mass`` at normal ``speed`` on a contact of ``shape`` (docs/model.md 16.3).

    Elastic (v <= v_y): F = K^(2/5) (5/4 m v^2)^(3/5), with K the ellipse's stiffness
    (Johnson 11.4; K = (4/3) E* sqrt(R) for a sphere on a flat, the sphere's closed form).
    Elastic-plastic (v > v_y, Thornton 1997 with limiting pressure H): beyond the yield approach
    delta_y the force grows as F = F_y + pi H R_e (delta - delta_y); the energy
    1/2 m v^2 = W_y + F_y x + pi H R_e x^2 / 2, x = delta - delta_y, gives the peak
    F = sqrt(F_y^2 + 2 pi H R_e (1/2 m v^2 - W_y)). The lattice sees the truncated field of that
    force (16.2).

    Parameters
    ----------
    shape : the contact's shape (its semi-major axis across the groove unless
        ``shape.major_along_rolling``)
    mass : striking mass [kg]
    speed : normal speed at first contact [m/s]
    hardness : H of the softer body, the ring [Pa]
    """
    energy = 0.5 * mass * speed**2
    if speed <= 0.0:
        return Impact.none(mass)
    K = shape.stiffness
    v_y = yield_speed(shape, mass, hardness)
    if speed <= v_y:
        force = K**0.4 * (1.25 * mass * speed**2) ** 0.6
    else:
        Q_y = (hardness / float(shape.peak_pressure(1.0))) ** 3  # yield load
        W_y = 0.5 * mass * v_y**2
        k_p = math.pi * hardness * equivalent_radius(shape)
        force = math.sqrt(Q_y**2 + 2.0 * k_p * (energy - W_y))
    a, b = (float(v) for v in shape.semi_axes(force))
    p0_e = float(shape.peak_pressure(force))
    s, lam = truncation(p0_e, hardness)
    sx, sy = (b, a) if shape.major_along_rolling else (a, b)
    e = thornton_restitution(speed, v_y)
    return Impact(
        speed=speed,
        mass=mass,
        energy=energy,
        force=force,
        semi_x=sx * lam,
        semi_y=sy * lam,
        p0_elastic=p0_e,
        p0=min(p0_e, hardness),
        cap=s,
        yield_speed=v_y,
        restitution=e,
        plastic_work=(1.0 - e * e) * energy,
    )


__all__ = [
    "Impact",
    "elliptic_impact",
    "equivalent_radius",
    "thornton_restitution",
    "yield_speed",
]
