"""Bearing kinematics with the outer ring fixed (docs/model.md section 2).

.. [1] Harris, T. A., Kotzalas, M. N. (2007). Essential Concepts of Bearing Technology, 5th ed.,
   ch. 8 (rolling-element speeds). CRC Press. doi:10.1201/9781420006599
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groovewear.model.constants import GRAVITY
from groovewear.model.parameters import Params


@dataclass(frozen=True)
class Kinematics:
    """Speeds and body forces of the ball set.

    Attributes
    ----------
    omega_i : inner ring angular speed [rad/s]
    gamma : Dw cos(alpha) / dm [-]
    omega_c : cage (orbital) angular speed [rad/s]
    v_c : ball centre speed [m/s]
    omega_b : ball spin about its own axis [rad/s]
    pass_frequency : ball passes over one outer-raceway point per second f_p [1/s]
    cycles : passes in the duration N [-]
    ball_mass : m_b [kg]
    centrifugal_force : F_c [N]
    weight : G [N]
    omega_cg : orbital speed of a ball in the groove (1 - s_g) omega_c [rad/s]
    centrifugal_force_groove : F_c at omega_cg, on the orbit radius larger by the drop [N]
    """

    omega_i: float
    gamma: float
    omega_c: float
    v_c: float
    omega_b: float
    pass_frequency: float
    cycles: float
    ball_mass: float
    centrifugal_force: float
    weight: float
    omega_cg: float
    centrifugal_force_groove: float


def ball_mass(ball_diameter: float, density: float) -> float:
    """m_b = rho_b pi Dw^3 / 6 [kg]."""
    return density * math.pi * ball_diameter**3 / 6.0


def kinematics(params: Params, drop: float = 0.0) -> Kinematics:
    """Kinematics of docs/model.md section 2 for the given parameters.

    Parameters
    ----------
    params : Params
    drop : float
        Radial drop Delta of a ball in the groove [m]; the groove ball orbits on dm/2 + Delta.
    """
    b = params.bearing
    dm, Dw, Z = b.pitch_diameter, b.ball_diameter, b.balls
    omega_i = 2.0 * math.pi * params.operating.speed / 60.0
    gamma = Dw * math.cos(b.contact_angle) / dm
    omega_c = omega_i * (1.0 - gamma) / 2.0
    v_c = omega_c * dm / 2.0
    omega_b = omega_i * dm / (2.0 * Dw) * (1.0 - gamma**2)
    f_p = Z * omega_c / (2.0 * math.pi)
    m_b = ball_mass(Dw, params.ball.density)
    F_c = m_b * omega_c**2 * dm / 2.0
    omega_cg = (1.0 - params.groove.slip) * omega_c
    F_cg = m_b * omega_cg**2 * (dm / 2.0 + drop)
    return Kinematics(
        omega_i=omega_i,
        gamma=gamma,
        omega_c=omega_c,
        v_c=v_c,
        omega_b=omega_b,
        pass_frequency=f_p,
        cycles=f_p * params.operating.duration,
        ball_mass=m_b,
        centrifugal_force=F_c,
        weight=m_b * GRAVITY,
        omega_cg=omega_cg,
        centrifugal_force_groove=F_cg,
    )


def passes(pass_frequency: float, duration: np.ndarray | float) -> np.ndarray:
    """N = f_p t: passes over one raceway point in ``duration`` [s]."""
    return pass_frequency * np.asanyarray(duration, dtype=float)
