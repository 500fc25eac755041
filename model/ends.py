"""Groove ends and impacts (docs/model.md section 6).

The ball moves towards increasing psi: it enters the groove at psi_g - theta/2 and leaves at
psi_g + theta/2. At each end it meets the end edge's fillet twice: with an impact (the ball's
normal motion stopped by the edge: its fall into the recess at the entry, its climb out of it at
the exit), and quasi-statically, with the load of a ball standing on the raceway at that end, as
it rolls over the fillet. The contact shape of the fillet is ``groove.end_edge_shape``; the
lattice loading of the two contacts is ``envelopes.end_envelopes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from groovewear.model.constants import GRAVITY
from groovewear.model.groove import GrooveGeometry, end_edge_shape
from groovewear.model.hertz import Impact, effective_modulus, hertz_impact
from groovewear.model.kinematics import Kinematics
from groovewear.model.loads import LoadDistribution, raceway_load_at
from groovewear.model.parameters import Params

#: The two ends, in the order of every per-end array (``damage.PARTS`` names them alike).
END_NAMES: tuple[str, str] = ("entry", "exit")


@dataclass(frozen=True)
class EndEdge:
    """One end edge of the groove (docs/model.md 6).

    Attributes
    ----------
    name : "entry" or "exit"
    psi : azimuth of the end psi_g -+ theta/2 [rad]
    load : quasi-static load P_end = Q_end + F_c + G cos(psi_end) [N]
    semi_x, semi_y : semi-axes of the quasi-static contact across (a, capped at w/2) and along
        (b) the rolling direction [m]
    p0 : its peak pressure 3 P_end / (2 pi a b), 0 when unloaded [Pa]
    impact_speed : normal speed of the ball as it meets the edge (v_in, v_out) [m/s]
    impact : the Hertz impact at that speed
    impact_energy : kinetic energy of the normal motion, 1/2 m_b v^2 [J]
    """

    name: str
    psi: float
    load: float
    semi_x: float
    semi_y: float
    p0: float
    impact_speed: float
    impact: Impact
    impact_energy: float


def impact_speeds(params: Params, kin: Kinematics, drop: float) -> tuple[float, float]:
    """(v_in, v_out) [m/s] of docs/model.md 6: the exit speed v_c sqrt(1 - ((R - Delta)/R)^2)
    of the climb out of the recess, the entry speed sqrt(2 a_c Delta) of the fall into it, with
    a_c = omega_c^2 dm/2 + g cos(psi_g)."""
    b = params.bearing
    R = b.ball_diameter / 2.0
    v_out = kin.v_c * math.sqrt(max(0.0, 1.0 - ((R - drop) / R) ** 2))
    a_c = kin.omega_c**2 * b.pitch_diameter / 2.0 + GRAVITY * math.cos(params.groove.center)
    v_in = math.sqrt(2.0 * max(a_c, 0.0) * drop)
    return v_in, v_out


def contact_path(params: Params, drop: float, step: float) -> np.ndarray:
    """Positions of the quasi-static contact along the rolling direction as the ball climbs
    over the fillet: 0, step, ... up to the path length r_e arccos((R - Delta)/R)
    (docs/model.md 6) [m]."""
    R = params.bearing.ball_diameter / 2.0
    climb_angle = math.acos((R - drop) / R)
    return np.arange(0.0, params.groove.edge_radius * climb_angle + step / 2, step)


def end_edges(
    params: Params, kin: Kinematics, geo: GrooveGeometry, dist: LoadDistribution, K_n: float
) -> tuple[EndEdge, EndEdge]:
    """The entry and the exit end edge of a feasible groove (docs/model.md 6): the load of a
    ball standing on the raceway at the end (``loads.raceway_load_at``, the largest over the
    cage angles) on the end fillet, its ellipse capped at a = w/2 with p0 raised so that the
    pressure still integrates to the load, and the Hertz impacts (``hertz.hertz_impact``)."""
    b = params.bearing
    g = params.groove
    R = b.ball_diameter / 2.0
    shape = end_edge_shape(params)
    E_star = effective_modulus(params.ball, params.ring)
    R_e = 1.0 / (1.0 / R + 1.0 / g.edge_radius)
    speeds = impact_speeds(params, kin, geo.drop)
    azimuths = (g.center - g.span / 2.0, g.center + g.span / 2.0)
    out = []
    for name, psi_end, v in zip(END_NAMES, azimuths, speeds, strict=True):
        Q_end = raceway_load_at(psi_end, dist, K_n, b.clearance)
        P_end = Q_end + kin.centrifugal_force + kin.weight * math.cos(psi_end)
        a_e, b_e = (float(s) for s in shape.semi_axes(P_end))
        a_cap = min(a_e, g.width / 2.0)  # the ellipse cannot be longer than the edge
        p0_e = 3.0 * P_end / (2.0 * math.pi * a_cap * b_e) if P_end > 0 else 0.0
        out.append(
            EndEdge(
                name=name,
                psi=psi_end,
                load=P_end,
                semi_x=a_cap,
                semi_y=b_e,
                p0=p0_e,
                impact_speed=v,
                impact=hertz_impact(kin.ball_mass, v, R_e, E_star),
                impact_energy=0.5 * kin.ball_mass * v**2,
            )
        )
    return out[0], out[1]


__all__ = ["END_NAMES", "EndEdge", "contact_path", "end_edges", "impact_speeds"]
