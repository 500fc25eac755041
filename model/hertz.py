"""Exact Hertz point contact and Hertz impact (docs/model.md sections 4 and 6).

.. [1] Johnson, K. L. (1985). Contact Mechanics, ch. 4 and 11. Cambridge University Press.
   doi:10.1017/CBO9781139171731
.. [2] Harris, T. A., Kotzalas, M. N. (2007). Essential Concepts of Bearing Technology, 5th ed.,
   ch. 6. CRC Press.
.. [3] Hamrock, B. J., Brewe, D. (1983). Simplified solution for stresses and deformations.
   J. Lubrication Technology 105(2): 171-177. doi:10.1115/1.3254558 (cross-check only)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from groovewear.model.parameters import Material

# k = a/b is found on [1, K_MAX]; F(rho) -> 1 as k -> infinity (line contact).
_K_MAX = 1.0e4


def effective_modulus(m1: Material, m2: Material) -> float:
    """E* from 1/E* = (1 - nu_I^2)/E_I + (1 - nu_II^2)/E_II [Pa] (docs/model.md 4)."""
    return 1.0 / ((1.0 - m1.nu**2) / m1.E + (1.0 - m2.nu**2) / m2.E)


def _curvature_difference_of_k(k: float) -> float:
    m = 1.0 - 1.0 / k**2
    E, K = ellipe(m), ellipk(m)
    return ((k**2 + 1.0) * E - 2.0 * K) / ((k**2 - 1.0) * E)


@dataclass(frozen=True)
class ContactShape:
    """Load-independent part of a Hertz point contact.

    Attributes
    ----------
    sum_rho : curvature sum [1/m]
    F_rho : curvature difference F(rho) [-]
    k : ellipticity a/b [-]
    E_k, K_k : complete elliptic integrals E(m), K(m), m = 1 - 1/k^2 [-]
    E_star : effective modulus [Pa]
    major_along_rolling : the semi-major axis a lies along the rolling direction (index 1), as
        at a side edge of the groove; otherwise across it, as on the raceway
    """

    sum_rho: float
    F_rho: float
    k: float
    E_k: float
    K_k: float
    E_star: float
    major_along_rolling: bool = False

    def semi_axes(self, Q: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Semi-major a and semi-minor b axes [m] under Q [N] (a across the rolling direction
        unless ``major_along_rolling``)."""
        c = np.cbrt(3.0 * np.asanyarray(Q, dtype=float) / (2.0 * self.sum_rho * self.E_star))
        f_a, f_b = self._axis_factors
        return f_a * c, f_b * c

    @functools.cached_property
    def _axis_factors(self) -> tuple[np.float64, np.float64]:
        """cbrt(2 k^2 E(m) / pi) and cbrt(2 E(m) / (pi k)): a and b per unit of
        cbrt(3 Q / (2 sum_rho E*)), once per shape."""
        return np.cbrt(2.0 * self.k**2 * self.E_k / np.pi), np.cbrt(
            2.0 * self.E_k / (np.pi * self.k)
        )

    def peak_pressure(self, Q: np.ndarray | float) -> np.ndarray:
        """p0 = 3 Q / (2 pi a b) [Pa]."""
        return self.axes_and_peak(Q)[2]

    def axes_and_peak(self, Q: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, p0): :meth:`semi_axes` and :meth:`peak_pressure` under Q from one
        evaluation of the semi-axes."""
        Q = np.asanyarray(Q, dtype=float)
        a, b = self.semi_axes(Q)
        with np.errstate(invalid="ignore", divide="ignore"):
            return a, b, np.where(Q > 0, 3.0 * Q / (2.0 * np.pi * a * b), 0.0)

    def approach(self, Q: np.ndarray | float) -> np.ndarray:
        """Elastic approach delta [m] under Q [N]."""
        c = np.cbrt(3.0 * np.asanyarray(Q, dtype=float) / (2.0 * self.sum_rho * self.E_star))
        return (
            2.0
            * self.K_k
            / np.pi
            * np.cbrt(np.pi / (2.0 * self.k**2 * self.E_k))
            * c**2
            * self.sum_rho
            / 2.0
        )

    @functools.cached_property
    def stiffness(self) -> float:
        """K in Q = K delta^(3/2) [N/m^1.5] (once per shape)."""
        return 1.0 / float(self.approach(1.0)) ** 1.5


@functools.lru_cache(maxsize=4096)
def contact_shape(
    rho_I1: float,
    rho_I2: float,
    rho_II1: float,
    rho_II2: float,
    body_I: Material,
    body_II: Material,
) -> ContactShape:
    """Solve the Hertz ellipticity from the principal curvatures (convex positive) [1/m].

    Index 1 is the rolling direction, index 2 across it, for both bodies; the semi-major axis a
    lies across (docs/model.md 4).
    """
    sum_rho = rho_I1 + rho_I2 + rho_II1 + rho_II2
    if sum_rho <= 0:
        raise ValueError(f"curvature sum must be positive, got {sum_rho:g} 1/m (conformal bodies)")
    F_rho = abs((rho_I1 - rho_I2) + (rho_II1 - rho_II2)) / sum_rho
    if F_rho < 1e-3:
        # near k = 1 the elliptic expression cancels catastrophically; its expansion
        # F = (3/4) x (1 - x/2) + O(x^3), k = 1 + x, inverted by fixed point (error < 1e-9)
        x = 4.0 * F_rho / 3.0
        for _ in range(4):
            x = 4.0 * F_rho / (3.0 * (1.0 - x / 2.0))
        k = 1.0 + x
    else:
        # F(k) rises monotonically from F(1.001) = 7.5e-4 to 1 as k -> infinity
        k = brentq(
            lambda kk: _curvature_difference_of_k(kk) - F_rho, 1.001, _K_MAX, xtol=1e-14, rtol=1e-13
        )
    m = 1.0 - 1.0 / k**2
    return ContactShape(
        sum_rho=sum_rho,
        F_rho=F_rho,
        k=k,
        E_k=float(ellipe(m)),
        K_k=float(ellipk(m)),
        E_star=effective_modulus(body_I, body_II),
        major_along_rolling=(rho_I1 + rho_II1) < (rho_I2 + rho_II2),
    )


def outer_race_shape(
    Dw: float, ro: float, gamma: float, ball: Material, ring: Material
) -> ContactShape:
    """Ball on the outer raceway groove bottom (docs/model.md 4)."""
    return contact_shape(2 / Dw, 2 / Dw, -(2 / Dw) * gamma / (1 + gamma), -1 / ro, ball, ring)


def inner_race_shape(
    Dw: float, ri: float, gamma: float, ball: Material, ring: Material
) -> ContactShape:
    """Ball on the inner raceway groove bottom (docs/model.md 4)."""
    return contact_shape(2 / Dw, 2 / Dw, (2 / Dw) * gamma / (1 - gamma), -1 / ri, ball, ring)


def truncation(p0: float, hardness: float) -> tuple[float, float]:
    """(s, lambda) of the truncated Hertz field p = min(p_H, H) (docs/model.md 16.2).

    p_H is the Hertz ellipsoid of the same aspect ratio and the same elastic peak p0, enlarged
    by lambda in both semi-axes so that the truncated field still carries the load:
    lambda^2 = 2 / (3 s - s^3), s = H / p0 (Johnson 1985, 6.2: the fully plastic limit s -> 0
    gives the area P / H). s >= 1 (p0 <= H): the Hertz field itself, lambda = 1.

    Parameters
    ----------
    p0 : elastic Hertz peak pressure [Pa]
    hardness : H, the limiting pressure [Pa]

    Returns
    -------
    s : truncation level H / p0, as given (>= 1 means no truncation) [-]
    lam : lambda [-]
    """
    if p0 <= hardness:
        return (hardness / p0 if p0 > 0 else math.inf), 1.0
    s = hardness / p0
    return s, math.sqrt(2.0 / (3.0 * s - s**3))


def truncations(p0: np.ndarray, hardness: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`truncation` of an array of peak pressures: (s, lambda), s capped at 1 where the
    contact is elastic (the kernels treat s >= 1 alike) [-]."""
    p0 = np.asarray(p0, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(p0 > hardness, hardness / np.where(p0 > 0, p0, 1.0), 1.0)
    lam = np.sqrt(2.0 / (3.0 * s - s**3))
    return s, lam


def combined_stiffness(K_i: float, K_o: float) -> float:
    """K_n = [(1/K_i)^(2/3) + (1/K_o)^(2/3)]^(-3/2): the two contacts in series (docs/model.md 3)."""
    return ((1.0 / K_i) ** (2.0 / 3.0) + (1.0 / K_o) ** (2.0 / 3.0)) ** -1.5


@dataclass(frozen=True)
class Impact:
    """Peak of a Hertz impact of a sphere on a body (docs/model.md 6).

    Attributes
    ----------
    force : peak force F_imp [N]
    radius : contact radius a_i at the peak [m]
    p0 : peak pressure [Pa]
    """

    force: np.ndarray
    radius: np.ndarray
    p0: np.ndarray


def hertz_impact(mass: float, speed: np.ndarray | float, R_e: float, E_star: float) -> Impact:
    """F_imp = (5/4 m v^2)^(3/5) K_e^(2/5), K_e = (4/3) E* sqrt(R_e) (Johnson 11.2).

    Parameters
    ----------
    mass : striking mass [kg]
    speed : normal approach speed [m/s]
    R_e : effective radius of curvature [m]
    E_star : effective modulus [Pa]
    """
    v = np.asanyarray(speed, dtype=float)
    K_e = 4.0 / 3.0 * E_star * np.sqrt(R_e)
    force = (1.25 * mass * v**2) ** 0.6 * K_e**0.4
    radius = np.cbrt(3.0 * force * R_e / (4.0 * E_star))
    with np.errstate(invalid="ignore", divide="ignore"):
        p0 = np.where(force > 0, 3.0 * force / (2.0 * np.pi * radius**2), 0.0)
    return Impact(force=force, radius=radius, p0=p0)
