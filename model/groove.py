"""Groove statics: drop, edge angle, edge forces and the edge-fillet contacts (docs/model.md 5, 6).

The recess of axial width w is cut into the bottom of the outer raceway groove (curvature
radius ro); a ball of radius R = Dw/2 inside it rests on the two edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groovewear.model.hertz import ContactShape, contact_shape
from groovewear.model.parameters import Params


@dataclass(frozen=True)
class GrooveGeometry:
    """Attributes
    ----------
    edge_height : y_e, height of the recess edges above the groove bottom [m]
    drop : Delta, radial drop of the ball centre into the recess [m]
    edge_angle : phi = arcsin(w / Dw), edge contact half-angle [rad]
    feasible : the geometry can work (w < Dw and the ball clears the recess floor)
    reason : why not, when not feasible
    """

    edge_height: float
    drop: float
    edge_angle: float
    feasible: bool
    reason: str


def groove_geometry(params: Params) -> GrooveGeometry:
    """Drop and edge angle of docs/model.md section 5."""
    R = params.bearing.ball_diameter / 2.0
    ro = params.bearing.outer_curvature
    w = params.groove.width
    if w >= 2.0 * R:
        return GrooveGeometry(
            math.nan,
            math.nan,
            math.nan,
            False,
            f"groove width {w * 1e3:g} mm >= ball diameter {2 * R * 1e3:g} mm",
        )
    y_e = ro - math.sqrt(ro**2 - w**2 / 4.0)  # edge height above the groove bottom
    drop = R - math.sqrt(R**2 - w**2 / 4.0) - y_e  # > 0 because ro > R
    phi = math.asin(w / (2.0 * R))
    if drop >= params.groove.depth:
        return GrooveGeometry(
            y_e,
            drop,
            phi,
            False,
            f"ball drop {drop * 1e6:.1f} um reaches the recess floor "
            f"(depth {params.groove.depth * 1e6:.1f} um)",
        )
    return GrooveGeometry(y_e, drop, phi, True, "")


def edge_forces(P: np.ndarray | float, phi: float, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Forces on the two recess edges from statics (docs/model.md 5, deviation 3 of section 14).

    N_1 = P sin(phi + alpha) / sin(2 phi), N_2 = P sin(phi - alpha) / sin(2 phi); when
    phi <= alpha the far edge unloads and the ball rides on the near edge alone (N_1 = P).

    Parameters
    ----------
    P : load of the ball on the outer ring, acting at the contact angle [N]
    phi : edge contact half-angle [rad]
    alpha : contact angle [rad]

    Returns
    -------
    (N_1, N_2) : the loaded edge (the side the contact angle tilts toward) and the other [N]
    """
    P = np.asanyarray(P, dtype=float)
    if phi <= alpha:
        return P.copy(), np.zeros_like(P)
    s2 = math.sin(2.0 * phi)
    return P * math.sin(phi + alpha) / s2, P * math.sin(phi - alpha) / s2


def side_edge_shape(params: Params) -> ContactShape:
    """Ball on a side edge fillet: convex r_e across, concave dm/2 + R along the rolling
    direction (docs/model.md 5)."""
    b = params.bearing
    R = b.ball_diameter / 2.0
    return contact_shape(
        1 / R,
        1 / R,
        -1.0 / (b.pitch_diameter / 2.0 + R),
        1.0 / params.groove.edge_radius,
        params.ball,
        params.ring,
    )


def end_edge_shape(params: Params) -> ContactShape:
    """Ball on an end edge fillet: convex r_e along the rolling direction, concave ro across
    (docs/model.md 6)."""
    b = params.bearing
    R = b.ball_diameter / 2.0
    return contact_shape(
        1 / R,
        1 / R,
        1.0 / params.groove.edge_radius,
        -1.0 / b.outer_curvature,
        params.ball,
        params.ring,
    )
