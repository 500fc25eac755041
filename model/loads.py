"""Radial load distribution over the discrete ball set with the groove (docs/model.md section 3).

Ball j at azimuth psi_j = psi_0 + 2 pi j / Z is compressed by
delta_j = delta_r cos(psi_j) - Pd/2 - Delta_j (Delta_j = Delta inside the groove) and carries
Q_j = K_n max(delta_j, 0)^(3/2); the ring displacement delta_r solves
sum_j Q_j cos(psi_j) cos(alpha) = Fr. The cage angle psi_0 is stepped over one ball pitch.

.. [1] Harris, T. A., Kotzalas, M. N. (2007). Essential Concepts of Bearing Technology, 5th ed.,
   ch. 7 (distribution of internal loading; Stribeck's J_r). CRC Press.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from groovewear.model import _kernels_chain
from groovewear.model.hertz import combined_stiffness, inner_race_shape, outer_race_shape
from groovewear.model.parameters import Params


def wrap_angle(psi: np.ndarray | float) -> np.ndarray:
    """Angle wrapped to [-pi, pi) [rad]."""
    return (np.asanyarray(psi) + np.pi) % (2.0 * np.pi) - np.pi


def in_groove(psi: np.ndarray, center: float, span: float) -> np.ndarray:
    """True where the azimuth psi lies inside the groove span (docs/model.md 3)."""
    return np.abs(wrap_angle(psi - center)) < span / 2.0


@dataclass(frozen=True)
class LoadDistribution:
    """Ball loads for every cage configuration.

    Attributes
    ----------
    psi : ball azimuths, shape (steps, Z) [rad]
    Q : ball loads, shape (steps, Z) [N]
    delta_r : ring displacement per configuration, shape (steps,) [m]
    inside : ball inside the groove, shape (steps, Z)
    cos_psi : cos(psi), shape (steps, Z)
    """

    psi: np.ndarray
    Q: np.ndarray
    delta_r: np.ndarray
    inside: np.ndarray
    #: np.cos(psi) (read-only, shared by the points of a ball set and groove)
    cos_psi: np.ndarray


def load_distribution(
    radial_load: float,
    balls: int,
    K_n: float,
    contact_angle: float,
    clearance: float,
    groove_center: float,
    groove_span: float,
    drop: float,
    steps: int,
    worn: np.ndarray | None = None,
) -> LoadDistribution:
    """Solve the ball-set equilibrium for ``steps`` cage angles over one ball pitch.

    Parameters
    ----------
    radial_load : Fr [N]
    balls : Z [-]
    K_n : combined ball load-deflection constant, Q = K_n delta^(3/2) [N/m^1.5]
    contact_angle : alpha [rad]
    clearance : radial clearance Pd [m]
    groove_center, groove_span : psi_g and theta [rad]
    drop : Delta, the local extra clearance of the groove [m]
    steps : cage angle steps over one ball pitch [-]
    worn : (steps, Z) worn depth of the outer raceway under each ball position, an extra
        clearance like the drop (docs/model.md 17.2: the equilibrium on the worn profile);
        None: the new raceway
    """
    psi, inside, cos_psi = _azimuths(balls, steps, groove_center, groove_span)
    offset = clearance / 2.0 + np.where(inside, drop, 0.0)
    if worn is not None:
        offset = offset + worn
    cos_a = math.cos(contact_angle)
    # the residual compiled (model/_kernels_chain.py: delta_j = delta_r cos(psi_j) - offset_j,
    # pos = max(delta_j, 0), Q = K_n pos^(3/2), dQ/d(delta_r) = 1.5 K_n sqrt(pos) cos(psi_j),
    # summed as numpy sums rows); the power pos^(3/2) stays numpy's
    pos, terms = np.empty_like(cos_psi), np.empty_like(cos_psi)
    res, d_res = np.empty(steps), np.empty(steps)  # each call's, read before the next call

    def residual(dr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _kernels_chain.ball_approach(dr, cos_psi, offset, pos)
        _kernels_chain.load_residual(
            pos**1.5, pos, cos_psi, K_n, cos_a, radial_load, res, d_res, terms
        )
        return res, d_res

    # bracket: residual(lo) = -Fr < 0; grow hi until the load is carried
    lo = np.full(steps, clearance / 2.0)
    hi = lo + drop + (radial_load / (K_n * cos_a)) ** (2.0 / 3.0)
    for _ in range(200):
        r_hi, _ = residual(hi)
        if np.all(r_hi > 0):
            break
        hi = np.where(r_hi > 0, hi, lo + 2.0 * (hi - lo))
    else:  # pragma: no cover - only with a ball set that cannot carry the load at all
        raise ValueError("no ring displacement carries the radial load (all balls in the groove?)")
    # safeguarded Newton: bisection whenever the Newton step leaves the bracket
    x = 0.5 * (lo + hi)
    x_new = np.empty(steps)
    for _ in range(100):
        r, dr = residual(x)
        # lo, hi narrowed in place; x_new the Newton step, or bisection outside the bracket
        done = _kernels_chain.newton_step(x, r, dr, lo, hi, x_new)
        x, x_new = x_new, x
        if done:
            break
    _kernels_chain.ball_approach(x, cos_psi, offset, pos)
    Q = K_n * pos**1.5  # docs/model.md 3: Q_j = K_n max(delta_j, 0)^(3/2)
    return LoadDistribution(psi=psi.copy(), Q=Q, delta_r=x, inside=inside.copy(), cos_psi=cos_psi)


@functools.lru_cache(maxsize=256)
def _azimuths(
    balls: int, steps: int, groove_center: float, groove_span: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(psi, inside, cos psi), each (steps, Z): the ball azimuths of every cage configuration,
    whether each lies in the groove, and their cosines; the same for every load and drop, so
    computed once per ball set, cage steps and groove (a batch's points share them). Read-only."""
    psi0 = np.arange(steps) * (2.0 * np.pi / balls) / steps
    psi = wrap_angle(psi0[:, None] + 2.0 * np.pi * np.arange(balls)[None, :] / balls)
    out = (psi, in_groove(psi, groove_center, groove_span), np.cos(psi))
    for a in out:
        a.setflags(write=False)
    return out


def raceway_load_at(psi: float, dist: LoadDistribution, K_n: float, clearance: float) -> float:
    """Largest load over the cage configurations of a ball at azimuth psi on the raceway
    (outside the groove): K_n max(delta_r cos psi - Pd/2, 0)^(3/2) [N]. Used for the loads over
    the groove's end edges (docs/model.md 6)."""
    delta = dist.delta_r * math.cos(psi) - clearance / 2.0
    return float(K_n * np.max(np.maximum(delta, 0.0)) ** 1.5)


def stribeck_qmax(
    radial_load: float, balls: int, contact_angle: float, J_r: float = 0.2288
) -> float:
    """Q_max = Fr / (Z J_r cos alpha), zero clearance limit (J_r(0.5) = 0.2288) [N]."""
    return radial_load / (balls * J_r * math.cos(contact_angle))


@dataclass(frozen=True)
class BallSetLoads:
    """The load distribution of a design with its contact stiffnesses (docs/model.md 3, 4).

    Attributes
    ----------
    distribution : ball loads for every cage configuration
    K_n : combined load-deflection constant of a ball's two contacts [N/m^1.5]
    outer, inner : the Hertz shapes of the outer and inner raceway contacts
    """

    distribution: LoadDistribution
    K_n: float
    outer: object
    inner: object


def ball_set_loads(params: Params, drop: float) -> BallSetLoads:
    """Solve docs/model.md 3 for a design whose groove drops a ball by ``drop`` [m]."""
    b, g = params.bearing, params.groove
    gamma = b.ball_diameter * math.cos(b.contact_angle) / b.pitch_diameter
    outer = outer_race_shape(b.ball_diameter, b.outer_curvature, gamma, params.ball, params.ring)
    inner = inner_race_shape(b.ball_diameter, b.inner_curvature, gamma, params.ball, params.ring)
    K_n = combined_stiffness(inner.stiffness, outer.stiffness)  # docs/model.md 3
    dist = load_distribution(
        params.operating.radial_load,
        b.balls,
        K_n,
        b.contact_angle,
        b.clearance,
        g.center,
        g.span,
        drop,
        params.numerics.cage_steps,
    )
    return BallSetLoads(distribution=dist, K_n=K_n, outer=outer, inner=inner)
