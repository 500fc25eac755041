"""Contact laws of paper B's DEM: Hertz normal force with Tsuji damping, Mindlin tangential
force capped by Coulomb friction, optional DMT adhesion, constant rolling friction
(paper B, B(16) to B(24); docs/dem.md).

Normal force (compression positive, on the pair along the normal)::

    F_n = K_n delta^(3/2) + eta_n v_n - F_adh                               # B(16)
    K_n = (4/3) E* sqrt(R*)                                                 # B(17)
    eta_n = alpha_d sqrt(m* K_n) delta^(1/4)                                 # B(18)
    F_adh = 2 pi R* dgamma  (DMT)                                           # B(19)

with v_n the approach speed, and no net tension from the elastic-damping part. Tsuji's
alpha_d makes the restitution independent of the impact speed; it is found here from the
target restitution by integrating the dimensionless collision (:func:`tsuji_alpha`), not from an
empirical fit, so the restitution is met to the integration tolerance.

Tangential force (Mindlin no-slip stiffness, incremental spring xi)::

    k_t = 8 G* sqrt(R* delta)                                               # B(23)
    F_t = -k_t xi - eta_t v_t,  eta_t = alpha_d sqrt(2 m* k_t / 3)          # B(20), B(21)
    |F_t| <= mu (F_n + F_adh)                                               # B(20), B(24)

eta_t follows EDEM's Hertz-Mindlin form (the tangential dashpot scales as sqrt(k_t) like the
normal one); paper B's printed B(21) is garbled.

.. [T] Tsuji, Y., Tanaka, T., Ishida, T. (1992). Lagrangian numerical simulation of plug flow
   of cohesionless particles in a horizontal pipe. Powder Technology 71: 239-250.
   doi:10.1016/0032-5910(92)88030-L
.. [M] Mindlin, R. D., Deresiewicz, H. (1953). J. Appl. Mech. 20: 327-344.
.. [D] Derjaguin, B. V., Muller, V. M., Toporov, Yu. P. (1975). J. Colloid Interface Sci. 53:
   314-326. doi:10.1016/0021-9797(75)90018-1
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numba as nb
import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq


def effective_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """E* = [(1 - nu1^2)/E1 + (1 - nu2^2)/E2]^-1 [Pa] (B(17))."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


def effective_shear_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """G* = [(2 - nu1)/G1 + (2 - nu2)/G2]^-1, G = E / (2 (1 + nu)) [Pa] (B(23))."""
    G1 = E1 / (2.0 * (1.0 + nu1))
    G2 = E2 / (2.0 * (1.0 + nu2))
    return 1.0 / ((2.0 - nu1) / G1 + (2.0 - nu2) / G2)


def _restitution_of_alpha(alpha: float) -> float:
    """Restitution of the dimensionless Tsuji collision x'' = -(x^1.5 + alpha x^0.25 x'),
    x(0) = 0, x'(0) = 1, ending when the (non-tensile) force first returns to zero."""
    if alpha <= 0.0:
        return 1.0

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        x = max(y[0], 0.0)
        f = x**1.5 + alpha * x**0.25 * y[1]
        return [y[1], -max(f, 0.0)]

    def force(_t: float, y: np.ndarray) -> float:
        x = max(y[0], 0.0)
        return x**1.5 + alpha * x**0.25 * y[1] if y[1] < 0 else 1.0

    force.terminal = True  # type: ignore[attr-defined]
    force.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 50.0), [0.0, 1.0], events=force, rtol=1e-10, atol=1e-12)
    return float(-sol.y_events[0][0][1]) if sol.t_events[0].size else 0.0


@lru_cache(maxsize=64)
def tsuji_alpha(restitution: float) -> float:
    """Tsuji's damping coefficient alpha_d giving the restitution e (B(18)) [-].

    Parameters
    ----------
    restitution : e in (0, 1] [-]

    Returns
    -------
    alpha_d [-]; 0 for e = 1.
    """
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution: must be in (0, 1], got {restitution!r}")
    if restitution == 1.0:
        return 0.0
    return float(brentq(lambda a: _restitution_of_alpha(a) - restitution, 1e-6, 20.0, xtol=1e-10))


def hertz_collision(m_star: float, R_star: float, E_star: float, v0: float) -> tuple[float, float]:
    """Closed form of an undamped Hertz collision: contact time and peak force.

    delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5), F_max = K_n delta_max^(3/2),
    t_c = 2 (delta_max / v0) int_0^1 dx / sqrt(1 - x^(5/2))  (Johnson 1985, 11.2).

    Parameters
    ----------
    m_star : reduced mass [kg]
    R_star : reduced radius [m]
    E_star : effective modulus [Pa]
    v0 : approach speed [m/s]

    Returns
    -------
    (t_c [s], F_max [N])
    """
    K = 4.0 / 3.0 * E_star * math.sqrt(R_star)
    d_max = (15.0 * m_star * v0**2 / (16.0 * E_star * math.sqrt(R_star))) ** 0.4
    integral = quad(lambda x: 1.0 / math.sqrt(1.0 - x**2.5), 0.0, 1.0, limit=200)[0]
    return 2.0 * d_max / v0 * integral, K * d_max**1.5


class Contact(NamedTuple):
    """Constants of one kind of contact (particle-particle or ball-particle), handed to the
    kernels as one argument.

    Attributes
    ----------
    E_star, G_star : effective moduli [Pa] (B(17), B(23))
    alpha : Tsuji damping coefficient alpha_d [-] (B(18))
    mu : sliding friction [-]; mu_r : rolling friction [-]
    dgamma : DMT adhesion energy [J/m^2] (B(19))
    """

    E_star: float
    G_star: float
    alpha: float
    mu: float
    mu_r: float
    dgamma: float


@nb.njit(cache=True, fastmath=True)
def hertz_mindlin(delta, n, vr, xi, R_star, m_star, c, dt):
    """One contact's forces (B(16) to B(24)).

    ``n`` = (nx, ny, nz) points from body i to body j, ``vr = v_j - v_i`` at the contact point,
    ``xi`` the stored tangential spring (3-tuples), ``c`` the :class:`Contact` constants, dt
    the time step [s]. Returns (F_n, fx, fy, fz, xix, xiy, xiz): F_n >= -F_adh is the normal
    force magnitude (compression positive; body j receives +F_n n, body i -F_n n), f the
    tangential force on body i, and the updated spring.
    """
    nx, ny, nz = n
    vrx, vry, vrz = vr
    xix, xiy, xiz = xi
    E_star, G_star, alpha_d, mu, dgamma = c.E_star, c.G_star, c.alpha, c.mu, c.dgamma
    sqrt_rd = math.sqrt(R_star * delta)
    K_n = 4.0 / 3.0 * E_star * math.sqrt(R_star)  # B(17)
    vn = vrx * nx + vry * ny + vrz * nz  # separation speed (negative while approaching)
    sd = math.sqrt(delta)
    F_el = K_n * delta * sd  # B(16)
    F_d = -alpha_d * math.sqrt(m_star * K_n) * math.sqrt(sd) * vn  # B(18)
    F_n = F_el + F_d
    if F_n < 0.0:
        F_n = 0.0
    F_adh = 2.0 * math.pi * R_star * dgamma  # B(19), DMT
    # tangential relative velocity and spring, kept in the current tangent plane
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz
    xn = xix * nx + xiy * ny + xiz * nz
    xix = xix - xn * nx + vtx * dt
    xiy = xiy - xn * ny + vty * dt
    xiz = xiz - xn * nz + vtz * dt
    k_t = 8.0 * G_star * sqrt_rd  # B(23)
    eta_t = alpha_d * math.sqrt(2.0 * m_star * k_t / 3.0)  # B(21)
    # force on body i: the spring pulls i along j's relative motion
    fx = k_t * xix + eta_t * vtx
    fy = k_t * xiy + eta_t * vty
    fz = k_t * xiz + eta_t * vtz
    f = math.sqrt(fx * fx + fy * fy + fz * fz)
    f_max = mu * (F_n)  # B(20), B(24): mu (P + 2 pi R dgamma), P = F_n - F_adh
    if f > f_max:
        if f > 0.0:
            s = f_max / f
            fx *= s
            fy *= s
            fz *= s
        if k_t > 0.0:
            # sliding: the spring holds the Coulomb force (Mindlin-Deresiewicz reset)
            xix = fx / k_t
            xiy = fy / k_t
            xiz = fz / k_t
    return F_n - F_adh, fx, fy, fz, xix, xiy, xiz
