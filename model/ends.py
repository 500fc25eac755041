"""Groove ends and impacts (docs/model.md sections 6 and 16.5).

The ball moves towards increasing psi: it enters the groove at psi_g - theta/2 and leaves at
psi_g + theta/2. At each end it rolls over the end edge's fillet quasi-statically, with the load
of a ball standing on the raceway at that end. At the exit it strikes the fillet as it climbs
out, pivoting about the fillet's centre. At the entry it follows the fillet down while its
contacts unload, then lands on the two side edges (16.5): the entry's impact is on the side
edges, not on the entry fillet. The contact shapes are ``groove.end_edge_shape`` and
``groove.side_edge_shape``; the impacts ``impacts.elliptic_impact``; the lattice loading
``envelopes.end_envelopes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groovewear.model.constants import GRAVITY
from groovewear.model.groove import (
    GrooveGeometry,
    end_edge_shape,
    groove_geometry,
    side_edge_shape,
)
from groovewear.model.hertz import truncation
from groovewear.model.impacts import Impact, elliptic_impact
from groovewear.model.kinematics import Kinematics
from groovewear.model.loads import BallSetLoads, raceway_load_at
from groovewear.model.parameters import Params

#: The two ends, in the order of every per-end array (``damage.PARTS`` names them alike).
END_NAMES: tuple[str, str] = ("entry", "exit")


@dataclass(frozen=True)
class EndEdge:
    """One end edge of the groove (docs/model.md 6, 16).

    Attributes
    ----------
    name : "entry" or "exit"
    psi : azimuth of the end psi_g -+ theta/2 [rad]
    load : quasi-static load P_end = Q_end + F_c + G cos(psi_end) [N]
    semi_x, semi_y : semi-axes of the quasi-static contact's truncated field across (a, capped
        at w/2) and along (b) the rolling direction (16.2: enlarged where p0 > H) [m]
    p0 : its elastic peak pressure, 0 when unloaded (raised where a is capped at w/2) [Pa]
    cap : truncation level s = H / p0 of that field (>= 1: elastic) [-]
    impact_speed : normal speed of the ball at its impact: the exit's climb onto the fillet, the
        entry's landing on the side edges (16.5) [m/s]
    impact : the impact (16.3): at the exit on the fillet's centreline; at the entry on each of
        the two side edges (the ball's mass shared by their normal directions)
    impact_energy : kinetic energy of the ball's normal motion, 1/2 m_b v^2 [J]
    impact_sites : 1 (exit: on the end fillet) or 2 (entry: one contact on each side edge)
    landing : distance along the groove from the entry fillet's centre at which the ball lands
        on the side edges (16.5); nan at the exit or when the ball never leaves its contacts [m]
    descent_share : f = u_i / (u_i + u_f), the share of the rigid pivot's descent rate at which
        the ball follows the entry fillet (16.5); nan at the exit [-]
    """

    name: str
    psi: float
    load: float
    semi_x: float
    semi_y: float
    p0: float
    cap: float
    impact_speed: float
    impact: Impact
    impact_energy: float
    impact_sites: int = 1
    landing: float = math.nan
    descent_share: float = math.nan

    @property
    def p0_carried(self) -> float:
        """The carried peak pressure min(p0, H) of the quasi-static contact (16.2) [Pa]."""
        return self.p0 * min(self.cap, 1.0)

    @property
    def plastic_work(self) -> float:
        """First-pass plastic work of the impact over all its contacts, (1 - e^2) E_n [J]."""
        return self.impact.plastic_work * self.impact_sites


def exit_speed(params: Params, kin: Kinematics, drop: float) -> float:
    """v_out = v_c sqrt(1 - ((R + r_e - Delta) / (R + r_e))^2) (docs/model.md 16.5): the ball
    climbs out pivoting about the exit fillet's centre, R + r_e from its own centre (section 6
    pivoted about the edge itself, at R) [m/s]."""
    R = params.bearing.ball_diameter / 2.0
    pivot = R + params.groove.edge_radius
    return kin.v_c * math.sqrt(max(0.0, 1.0 - ((pivot - drop) / pivot) ** 2))


@dataclass(frozen=True)
class EntryPath:
    """The ball's path over the entry fillet and its landing on the side edges (16.5).

    Attributes
    ----------
    separation : delta_s, the descent at which both contacts have unloaded: the ball's elastic
        approach at the entry [m]
    share : f = u_i / (u_i + u_f), inner-ring share of that approach [-]
    angle : phi_s, the pivot angle about the fillet's centre at separation [rad]
    speed : v_in = sqrt((f v_c sin phi_s)^2 + 2 a_c (Delta - delta_s)) at the landing [m/s]
    landing : x_l = (R + r_e) sin phi_s + v_c t_f from the fillet's centre [m]
    """

    separation: float
    share: float
    angle: float
    speed: float
    landing: float


def entry_path(
    params: Params, kin: Kinematics, drop: float, approach: float, u_inner: float, u_fillet: float
) -> EntryPath:
    """The entry of docs/model.md 16.5. The ball stays pressed between the inner ring and the
    entry fillet as it rolls over it (the pivot needs m_b v_c^2 / (R + r_e), a few newtons,
    against the hundreds it carries, and the contacts' natural period is short against the
    time over the fillet), so it follows the fillet quasi-statically while both contacts unload
    together: its centre descends at f = u_i / (u_i + u_f) of the rigid pivot's rate and the
    contacts separate at a descent delta_s equal to its approach at the entry. It then crosses
    the rest of the drop, Delta - delta_s (the unloading margin there), in free flight under
    a_c = omega_c^2 dm/2 + g cos(psi_g), and lands on the two side edges. ``approach`` >= Delta
    (no unloading margin): the ball meets the side edges while still following the fillet, at
    its descent speed f v_c sin(phi) where it has descended by Delta, with no flight.

    Parameters
    ----------
    approach : the ball's elastic approach at the entry, delta_r cos(psi_entry) - Pd/2 [m]
    u_inner, u_fillet : the inner-ring and fillet contacts' shares of it [m]
    """
    b = params.bearing
    R = b.ball_diameter / 2.0
    pivot = R + params.groove.edge_radius
    a_c = max(
        kin.omega_c**2 * b.pitch_diameter / 2.0 + GRAVITY * math.cos(params.groove.center), 0.0
    )
    delta_s = min(max(approach, 0.0), drop)
    total = u_inner + u_fillet
    f = u_inner / total if total > 0 else 0.0
    phi_s = math.acos(min((pivot - delta_s) / pivot, 1.0))
    v0 = f * kin.v_c * math.sin(phi_s)  # radial speed at separation
    if approach >= drop and f > 0:
        # no unloading margin: the ball meets the side edges while still pressed between the
        # inner ring and the fillet. On the quasi-static path its centre has descended by
        # (1 - f) approach + f h when the pivot has descended by h, so it reaches Delta at
        # h_l = (Delta - (1 - f) approach) / f, with its descent speed there (the limit of the
        # landing as the margin closes; the specification's "no landing" would make wear jump
        # down as the margin closes)
        h_l = max((drop - (1.0 - f) * max(approach, 0.0)) / f, 0.0)
        phi_l = math.acos(min((pivot - h_l) / pivot, 1.0))
        v_l = f * kin.v_c * math.sin(phi_l)
        return EntryPath(delta_s, f, phi_l, v_l, pivot * math.sin(phi_l))
    v_in = math.sqrt(v0**2 + 2.0 * a_c * (drop - delta_s))
    t_f = (v_in - v0) / a_c if a_c > 0 else 0.0
    return EntryPath(delta_s, f, phi_s, v_in, pivot * math.sin(phi_s) + kin.v_c * t_f)


def impact_speeds(params: Params, kin: Kinematics, drop: float) -> tuple[float, float]:
    """(v_in, v_out) [m/s] of docs/model.md 16.5 with the ball's loads at the ends solved from
    the ball-set equilibrium (``loads.ball_set_loads``): the landing on the side edges after
    the entry fillet, and the climb about the exit fillet's centre."""
    from groovewear.model.loads import ball_set_loads

    loads = ball_set_loads(params, drop)
    entry, exit_ = end_edges(params, kin, groove_geometry(params), loads)
    return entry.impact_speed, exit_.impact_speed


def contact_path(params: Params, drop: float, step: float) -> np.ndarray:
    """Positions of the quasi-static contact along the rolling direction as the ball rolls over
    the fillet, pivoting about its centre: 0, step, ... up to the path length r_e phi_max,
    cos phi_max = (R + r_e - Delta) / (R + r_e) (docs/model.md 16.5) [m]."""
    R = params.bearing.ball_diameter / 2.0
    pivot = R + params.groove.edge_radius
    climb_angle = math.acos((pivot - drop) / pivot)
    return np.arange(0.0, params.groove.edge_radius * climb_angle + step / 2, step)


def capped_contact(
    a_e: float, b_e: float, load: float, width: float, H: float
) -> tuple[float, float, float, float]:
    """(semi_x, semi_y, p0, cap) of an end-edge contact (docs/model.md 6, 16.2): the Hertz
    ellipse (a_e, b_e) under ``load`` capped at a = w/2 (the ellipse cannot be longer than the
    edge) with p0 raised so that the pressure still integrates to the load, then truncated at
    H (``hertz.truncation``: the capped semi-axis stays, the other grows by lambda^2)."""
    a_cap = min(a_e, width / 2.0)
    p0 = 3.0 * load / (2.0 * math.pi * a_cap * b_e) if load > 0 else 0.0
    s, lam = truncation(p0, H)
    if a_cap < a_e:
        return a_cap, b_e * lam**2, p0, s
    return a_cap * lam, b_e * lam, p0, s


def end_edges(
    params: Params, kin: Kinematics, geo: GrooveGeometry, loads: BallSetLoads
) -> tuple[EndEdge, EndEdge]:
    """The entry and the exit end edge of a feasible groove (docs/model.md 6, 16).

    The quasi-static contact: the load of a ball standing on the raceway at the end
    (``loads.raceway_load_at``, the largest over the cage angles) on the end fillet, its
    ellipse capped at a = w/2 with p0 raised so that the pressure still integrates to the load,
    then truncated at H (16.2: the capped semi-axis stays, the other grows by lambda^2).
    The impacts (16.3): at the exit, the climb about the fillet's centre onto the fillet's
    centreline (the end-edge ellipse); at the entry, the landing on the two side edges
    (16.5), each taking the ball's motion along its normal."""
    b = params.bearing
    g = params.groove
    dist, K_n = loads.distribution, loads.K_n
    H = params.ring.hardness
    shape = end_edge_shape(params)
    side = side_edge_shape(params)
    azimuths = (g.center - g.span / 2.0, g.center + g.span / 2.0)
    out = []
    for name, psi_end in zip(END_NAMES, azimuths, strict=True):
        Q_end = raceway_load_at(psi_end, dist, K_n, b.clearance)
        P_end = Q_end + kin.centrifugal_force + kin.weight * math.cos(psi_end)
        a_e, b_e = (float(s) for s in shape.semi_axes(P_end))
        sx, sy, p0_e, s = capped_contact(a_e, b_e, P_end, g.width, H)
        extra: dict = {}
        if name == "exit":
            v = exit_speed(params, kin, geo.drop)
            impact = elliptic_impact(shape, kin.ball_mass, v, H)
        else:
            approach = float(np.max(dist.delta_r * math.cos(psi_end) - b.clearance / 2.0))
            u_i = float(loads.inner.approach(max(Q_end, 0.0)))
            u_f = float(shape.approach(max(P_end, 0.0)))
            path = entry_path(params, kin, geo.drop, approach, u_i, u_f)
            v = path.speed
            # 16.5: the landing along the load line, shared by the two side edges by their
            # normal directions: each edge takes the normal speed v cos(phi) with the mass
            # m_b / (2 cos^2 phi), so that each carries half the energy (section 5 geometry)
            cos_phi = math.cos(geo.edge_angle)
            impact = elliptic_impact(side, kin.ball_mass / (2.0 * cos_phi**2), v * cos_phi, H)
            extra = dict(impact_sites=2, landing=path.landing, descent_share=path.share)
        out.append(
            EndEdge(
                name=name,
                psi=psi_end,
                load=P_end,
                semi_x=sx,
                semi_y=sy,
                p0=p0_e,
                cap=s,
                impact_speed=v,
                impact=impact,
                impact_energy=0.5 * kin.ball_mass * v**2,
                **extra,
            )
        )
    return out[0], out[1]


__all__ = [
    "END_NAMES",
    "EndEdge",
    "EntryPath",
    "capped_contact",
    "contact_path",
    "end_edges",
    "entry_path",
    "exit_speed",
    "impact_speeds",
]
