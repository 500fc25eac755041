"""The ball's path through the groove and its load (docs/model.md 2, 3, 5, 6 for the DEM of 15).

In the local frame of :mod:`model.dem.packing` the ball's centre moves along x at the speed of
its contact over the outer raceway, v = omega_c (dm/2 + R) outside the recess and
(1 - s_g) v inside it (docs/model.md 2), and spins about the axis normal to its contact direction so
that it rolls without slip on the raceway. Its axial and radial motion is free: it is pushed
along the contact-angle direction u = (0, sin alpha, -cos alpha) by the inner ring and outward
(-z) by its centrifugal force and weight, F_c + G cos(psi) (docs/model.md 2), and held by the
particles. The drop into the recess and the climb out of it therefore follow from the contact
with the particles (docs/model.md 5, 6) rather than being prescribed.

The inner ring is a Hertz spring along u: Q = K_i max(s_i(x) - s, 0)^(3/2) with s = c . u the
ball's position along u and K_i the inner contact's constant (docs/model.md 4). Its position s_i is
calibrated so that the ball, settled on the packed raceway before the entry edge, carries the
quasi-static load Q(psi_entry) of the ball-set equilibrium (docs/model.md 3, ``model.loads``), and it
follows the ring's approach delta_tot(psi) = (Q(psi)/K_n)^(2/3) along the path:

    s_i(x) = s_0 + (Q(psi_0)/K_i)^(2/3) + delta_tot(psi(x)) - delta_tot(psi_0)

So a ball whose drop exceeds its inner-ring approach leaves the inner ring in the groove, and the
exit end edge must lift it back against the inner ring: the groove's function and the source of
the exit impact. psi(x) runs from the entry end (psi_g - theta/2) over the first half of the
simulated groove and from the exit end (psi_g + theta/2) over the second half (the simulated
middle is shortened, :class:`model.dem.parameters.DemParams`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groovewear.model.groove import GrooveGeometry, groove_geometry
from groovewear.model.hertz import combined_stiffness, inner_race_shape, outer_race_shape
from groovewear.model.kinematics import Kinematics, kinematics
from groovewear.model.parameters import Params


@dataclass(frozen=True)
class Trajectory:
    """Path and loads of the ball for one groove pass.

    Attributes
    ----------
    geometry : groove statics (drop, edge angle, feasibility)
    kin : kinematics (docs/model.md 2)
    groove_length : L_g, simulated recess length [m]
    x_start, x_end : ball centre's x at the start and end of the pass [m]
    speed_outside, speed_inside : ball speed along x outside and inside the recess [m/s]
    spin : ball angular velocity [rad/s], shape (3,)
    direction : unit vector u of the inner ring's push, shape (3,)
    body_force : F_c + G cos(psi) along -z [N], shape (3,)
    load_entry, load_exit : quasi-static ball load Q at the groove's entry and exit ends [N]
    K_inner, K_outer, K_n : Hertz constants of the inner, outer and combined contacts [N/m^1.5]
    table_x, table_delta : x [m] and the ring approach delta_tot(psi(x)) - delta_tot(psi_0) [m]
    nominal_centre : ball centre resting on the nominal raceway at x_start, no load [m], (3,)
    contact_half_length : raceway contact semi-axis along x under the larger end load [m]
    load_source : where the loads came from ("model.loads" or "stribeck")
    """

    geometry: GrooveGeometry
    kin: Kinematics
    groove_length: float
    x_start: float
    x_end: float
    speed_outside: float
    speed_inside: float
    spin: np.ndarray
    direction: np.ndarray
    body_force: np.ndarray
    load_entry: float
    load_exit: float
    K_inner: float
    K_outer: float
    K_n: float
    table_x: np.ndarray
    table_delta: np.ndarray
    nominal_centre: np.ndarray
    load_source: str
    contact_half_length: float

    @property
    def duration(self) -> float:
        """Time of the pass from x_start to x_end [s]."""
        L = self.groove_length
        inside = max(0.0, min(self.x_end, L) - max(self.x_start, 0.0))
        outside = (self.x_end - self.x_start) - inside
        return outside / self.speed_outside + inside / self.speed_inside


def _ball_loads(params: Params, drop: float, psi: np.ndarray) -> tuple[np.ndarray, str]:
    """Quasi-static load of a ball on the raceway at azimuths psi [N]: the largest over the
    cage angles of the ball-set equilibrium (docs/model.md 3, model.loads)."""
    from groovewear.model.loads import ball_set_loads, raceway_load_at

    loads = ball_set_loads(params, drop)
    clearance = params.bearing.clearance
    Q = [raceway_load_at(float(p), loads.distribution, loads.K_n, clearance) for p in psi]
    return np.array(Q), "model.loads"


def trajectory(params: Params, groove_length: float, outside_length: float) -> Trajectory:
    """The ball's path and loads for the DEM region (see the module docstring).

    Parameters
    ----------
    params : Params
    groove_length : simulated recess length L_g [m]
    outside_length : raceway packed before and after the recess [m]
    """
    b, g = params.bearing, params.groove
    geo = groove_geometry(params)  # docs/model.md 5
    kin = kinematics(params, drop=geo.drop if geo.feasible else 0.0)  # docs/model.md 2
    R, ro, alpha = b.ball_diameter / 2.0, b.outer_curvature, b.contact_angle
    r_race = b.pitch_diameter / 2.0 + R  # outer groove bottom radius
    v_out = kin.omega_c * r_race
    v_in = (1.0 - g.slip) * v_out
    u = np.array([0.0, math.sin(alpha), -math.cos(alpha)])
    spin = (v_out / R) * np.array([0.0, math.cos(alpha), math.sin(alpha)])
    inner = inner_race_shape(
        b.ball_diameter, b.inner_curvature, kin.gamma, params.ball, params.ring
    )
    outer = outer_race_shape(b.ball_diameter, ro, kin.gamma, params.ball, params.ring)
    K_n = combined_stiffness(inner.stiffness, outer.stiffness)  # docs/model.md 3
    psi_entry = g.center - g.span / 2.0
    psi_exit = g.center + g.span / 2.0
    drop = geo.drop if geo.feasible else 0.0
    Q_ends, _ = _ball_loads(params, drop, np.array([psi_entry, psi_exit]))
    # the ball starts (and ends) with its whole raceway contact ellipse (semi-axis b along x)
    # before the entry edge's fillet (after the exit edge's), half an ellipse clear of it
    _, b_half = outer.semi_axes(float(max(Q_ends.max(), 1.0)))
    reach = g.edge_radius + 1.5 * float(b_half)
    x_start = -reach
    x_end = groove_length + reach
    table_x = np.linspace(x_start, x_end, 33)
    psi = np.where(
        table_x < groove_length / 2.0,
        psi_entry + table_x / r_race,
        psi_exit + (table_x - groove_length) / r_race,
    )
    Q, source = _ball_loads(params, drop, np.concatenate([psi, [psi_entry, psi_exit]]))
    Q_path, Q_entry, Q_exit = Q[:-2], float(Q[-2]), float(Q[-1])
    delta_tot = (Q_path / K_n) ** (2.0 / 3.0)  # docs/model.md 3: Q = K_n delta^(3/2)
    body = np.array([0.0, 0.0, -(kin.centrifugal_force + kin.weight * math.cos(psi_entry))])
    centre = np.array([x_start, (ro - R) * math.sin(alpha), ro - (ro - R) * math.cos(alpha)])
    return Trajectory(
        geometry=geo,
        kin=kin,
        groove_length=groove_length,
        x_start=x_start,
        x_end=x_end,
        speed_outside=v_out,
        speed_inside=v_in,
        spin=spin,
        direction=u,
        body_force=body,
        load_entry=Q_entry,
        load_exit=Q_exit,
        K_inner=inner.stiffness,
        K_outer=outer.stiffness,
        K_n=K_n,
        table_x=table_x,
        table_delta=delta_tot - delta_tot[0],
        nominal_centre=centre,
        load_source=source,
        contact_half_length=float(b_half),
    )


def first_touch(
    centre: np.ndarray, direction: np.ndarray, R: float, pos: np.ndarray, radius: np.ndarray
) -> float:
    """Distance t along ``direction`` at which a ball of radius R starting at ``centre`` first
    touches one of the particles (negative: it overlaps already and must back off) [m]."""
    d = pos - centre[None, :]
    b = d @ direction
    c = (d**2).sum(axis=1) - (R + radius) ** 2
    disc = b**2 - c
    ok = disc >= 0
    if not ok.any():
        return math.inf
    return float((b[ok] - np.sqrt(disc[ok])).min())
