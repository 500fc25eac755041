"""A cheap analytic stand-in for :func:`model.evaluate` with known values and a known optimum.

It returns a :class:`model.outputs.WearResult` of the same shape as the real model's, from closed
forms, so that the sweep engine and the optimiser can be tested fast and exactly. It is not
physics: only ``groove_drop_um`` and ``edge_angle_deg`` are the real groove statics (docs/model.md 5).

Wear (mg)::

    wear = (n / 6000)^2 (Fr / 2000) [1 + ((theta - 20)/10)^2 + ((w - 2.5)/1)^2 + ((r_e - 0.3)/0.2)^2]

with theta in degrees and w, r_e in mm. The ball is unloaded in the groove when the real drop
exceeds ``APPROACH_UM * (Fr / 2000)^(2/3)``; that constraint is active at the unconstrained
optimum (w = 2.5 mm gives a drop of 16.8 um), so the constrained optimum sits at the width whose
drop equals the approach (see :func:`constrained_optimum`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from groovewear.model.groove import groove_geometry
from groovewear.model.outputs import PSI_DEG, WearResult
from groovewear.model.parameters import Params

APPROACH_UM = 20.0
OPTIMUM = {"span_deg": 20.0, "width_mm": 2.5, "edge_radius_mm": 0.3}


def standin_wear_mg(
    speed_rpm: float, load_N: float, span_deg: float, width_mm: float, edge_radius_mm: float
) -> float:
    shape = (
        1.0
        + ((span_deg - 20.0) / 10.0) ** 2
        + ((width_mm - 2.5) / 1.0) ** 2
        + ((edge_radius_mm - 0.3) / 0.2) ** 2
    )
    return (speed_rpm / 6000.0) ** 2 * (load_N / 2000.0) * shape


def approach_um(load_N: float) -> float:
    return APPROACH_UM * (load_N / 2000.0) ** (2.0 / 3.0)


def evaluate_standin(params: Params) -> WearResult:
    """Stand-in for ``model.evaluate``: same inputs, same outputs, closed forms."""
    g = groove_geometry(params)
    layers = params.numerics.layers
    if not g.feasible:
        return WearResult.failed("infeasible", g.reason, layers, params.numerics.profiles)
    n = params.operating.speed
    Fr = params.operating.radial_load
    t_h = params.operating.duration / 3600.0
    wear_3h = standin_wear_mg(
        n,
        Fr,
        math.degrees(params.groove.span),
        params.groove.width * 1e3,
        params.groove.edge_radius * 1e3,
    )
    wear = wear_3h * t_h / 3.0
    layer = np.arange(1, layers + 1, dtype=float)
    drop_um = g.drop * 1e6
    profiles = {}
    if params.numerics.profiles:
        load = Fr * np.cos(np.radians(PSI_DEG)).clip(0) ** 1.5
        profiles = dict(
            contact_load_N=load,
            contact_a_mm=np.cbrt(load) * 0.1,
            contact_b_mm=np.cbrt(load) * 0.02,
            contact_p0_GPa=np.cbrt(load) * 0.3,
        )
    return WearResult(
        wear_mass_mg=wear,
        wear_mass_raceway_mg=0.75 * wear,
        wear_mass_groove_mg=0.25 * wear,
        wear_mass_entry_mg=0.05 * wear,
        wear_mass_exit_mg=0.1 * wear,
        wear_mass_impact_mg=0.05 * wear,
        wear_mass_side_mg=np.array([0.06, 0.04]) * wear,
        wear_rate=wear * 1e-6 / params.bearing.outer_ring_mass,
        broken_bond_fraction=wear * 1e-5,
        wear_depth_mm=0.1 * min(layers, math.ceil(wear)),
        wear_depth_mean_um=20.0 * min(layers, math.ceil(wear)),
        shed_particles=wear / 5.5e-3,
        shed_per_layer=wear / 5.5e-3 / layer**2,
        max_force_per_layer_N=Fr / 100.0 / layer,
        max_contact_load_N=Fr * 0.42,
        max_p0_GPa=2.69 * (Fr / 2000.0) ** (1 / 3),
        q_max_N=23.0 * (Fr / 2000.0) ** (1 / 3),
        bond_strength_N=params.numerics.bond_strength,
        threshold_N=params.numerics.bond_strength * 0.5,
        cycles=n * t_h,
        groove_drop_um=drop_um,
        edge_angle_deg=math.degrees(g.edge_angle),
        edge_force_N=np.array([1.0, 0.5]) * n / 6000.0,
        end_edge_load_entry_N=Fr * 0.4,
        end_edge_load_exit_N=Fr * 0.4,
        impact_force_entry_N=20.0 * n / 6000.0,
        impact_force_exit_N=40.0 * n / 6000.0,
        groove_clearance_margin_um=drop_um - approach_um(Fr),
        ball_unloaded_in_groove=bool(drop_um > approach_um(Fr)),
        **profiles,
    )


def constrained_optimum(load_N: float = 2000.0, params: Params | None = None) -> dict[str, float]:
    """The stand-in's optimum subject to ``ball_unloaded_in_groove`` at one load: the smallest
    width whose drop exceeds the approach, or 2.5 mm if that already does."""
    base = params or Params()

    def margin(width_mm: float) -> float:
        g = groove_geometry(base.with_(groove={"width": width_mm * 1e-3}))
        return g.drop * 1e6 - approach_um(load_N)

    width = 2.5 if margin(2.5) > 0 else brentq(margin, 2.5, 6.0, xtol=1e-9)
    return {"span_deg": 20.0, "width_mm": width, "edge_radius_mm": 0.3}
