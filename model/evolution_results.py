"""The march's snapshots and its outputs (docs/model.md 17.3): the state kept at each duration
asked for, the wear outputs of section 12 from it (the depth including every marched removal),
the march's geometry (recession, radius, plastic run-in, drop, margin, life) and the profiles for
plots; and the fixed geometry's outputs of 17.3 (``model.evolution``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from groovewear.model import damage
from groovewear.model.evolution_rates import _subset
from groovewear.model.outputs import WearResult, rescaled_bands

#: Depth below the raceway that marks a worn or rounded end edge for the recession [m].
RECESSION_DEPTH = 1e-6


@dataclass
class Snapshot:
    """The march's state at one duration: what the outputs need."""

    cycles: float
    parts: np.ndarray  # particles by damage.PARTS (quasi-static)
    impact: np.ndarray  # (2,) particles
    ends: list[dict]
    side_depth: np.ndarray
    side_volume: float  # volume removed from the side edges [m^3]
    landing: float  # particles of the entry's landing on the side edges (16.5), not marched
    drop: float
    margin: float
    life: float
    loaded: float
    steps: int
    end_load: tuple[float, float]
    raceway_depth: float
    history: np.ndarray  # (steps + 1, 2): time [s] and removed particles at every step


def end_snapshots(profiles: list) -> list[dict]:
    """The end edges' profiles and state at a snapshot (copies)."""
    ends = []
    for e in profiles:
        s = e.surface
        ends.append(
            dict(
                worn=e.worn.copy(),
                plastic_depth=float(e.plastic.max(initial=0.0)),
                lip=e.lip,
                radius=e.radius,
                recession=_recession(e.x, s) - _recession(e.x, e.s0),
                x=e.x.copy(),
                width=e.width,
                surface=s.copy(),
                s0=e.s0.copy(),
                reach=e.reach,
                local_approach=e.local_approach,
            )
        )
    return ends


def _recession(x: np.ndarray, s: np.ndarray) -> float:
    """Position of the end edge: the farthest point below the raceway by RECESSION_DEPTH [m]."""
    below = np.nonzero(s < -RECESSION_DEPTH)[0]
    return float(x[below[-1]]) if below.size else 0.0


def worn_geometry(state: Any, snap: Any) -> dict:
    """The profiles and the wear history of a snapshot for plots (``WearResult.worn_geometry``):
    per end edge x [mm], the new and the worn surface height [um] over the part that changed
    (plus a reach each side), and the wear mass [mg] against time [h]."""
    ends = {}
    for name, e in zip(("entry", "exit"), snap.ends, strict=True):
        changed = np.nonzero(np.abs(e["surface"] - e["s0"]) > 0)[0]
        last = int(changed[-1]) if changed.size else 0
        stop = min(last + int(state.reach0 / (e["x"][1] - e["x"][0])) + 1, e["x"].size)
        ends[name] = dict(
            x_mm=e["x"][:stop] * 1e3,
            new_um=e["s0"][:stop] * 1e6,
            worn_um=e["surface"][:stop] * 1e6,
        )
    m_p_mg = state.ff.particle_mass * 1e6
    return dict(
        ends=ends,
        time_h=snap.history[:, 0] / 3600.0,
        wear_mass_mg=snap.history[:, 1] * m_p_mg,
    )


def fixed_outputs(ff: Any, duration: float) -> dict:
    """The outputs of docs/model.md 17.3 for the fixed geometry (``geometry_evolution =
    false``): the new groove's, nothing recedes, flows or wears its margin; the groove works for
    the whole duration if its margin is positive, else not at all."""
    r_e = ff.params.groove.edge_radius
    margin = float(ff.base.get("groove_clearance_margin_um", math.nan))
    hours = duration / 3600.0
    works = not margin <= 0.0  # a NaN or inf margin (no ball enters the groove) works
    return dict(
        edge_recession_mm=np.zeros(2),
        edge_radius_final_mm=np.full(2, r_e * 1e3),
        edge_plastic_depth_um=np.zeros(2),
        edge_lip_volume_mm3=np.zeros(2),
        groove_drop_final_um=float(ff.base.get("groove_drop_um", math.nan)),
        unloading_margin_final_um=margin,
        groove_life_h=hours if works else 0.0,
        groove_loaded_h=0.0 if works else hours,
    )


def evolution_outputs(snap: Any, duration: float) -> dict:
    """The outputs of docs/model.md 17.3 from a snapshot."""
    life = snap.life if not math.isnan(snap.life) else duration
    return dict(
        edge_recession_mm=np.array([e["recession"] for e in snap.ends]) * 1e3,
        edge_radius_final_mm=np.array([e["radius"] for e in snap.ends]) * 1e3,
        edge_plastic_depth_um=np.array([e["plastic_depth"] for e in snap.ends]) * 1e6,
        edge_lip_volume_mm3=np.array([e["lip"] for e in snap.ends]) * 1e9,
        groove_drop_final_um=snap.drop * 1e6,
        unloading_margin_final_um=snap.margin * 1e6,
        groove_life_h=min(life, duration) / 3600.0,
        groove_loaded_h=snap.loaded / 3600.0,
    )


def march_result(state: Any, snap: Snapshot) -> WearResult:
    """The outputs of docs/model.md 17.3 at a snapshot: the wear outputs of section 12
    from the march (the depth including every marched removal), the force field's own
    outputs of the new groove, and the geometry's."""
    ff = state.ff
    num = ff.params.numerics
    n = snap.cycles
    duration = n / state.f_p
    m_p_mg = ff.particle_mass * 1e6
    h = state.h
    parts, impact = snap.parts, snap.impact
    total = float(parts.sum() + impact.sum())
    race = float(parts[0])
    # per layer and depth: the raceway's and side edges' columns by the law, the end edges'
    # profiles by their layer bands
    cols = ff.surface
    keep = cols.part <= 2
    rem = damage.removal(replace(ff, surface=_subset(cols, keep, cols.part[keep])), n, num)
    per_layer = np.asarray(rem.per_layer, float).copy()
    deepest = float(rem.deepest) * h
    worn_area = 0.0
    if rem.mean_depth > 0:
        worn_area += float(np.asarray(rem.parts).sum()) / rem.mean_depth * state.geom.cell_area
    edges = np.arange(num.layers + 1) * h
    for e in snap.ends:
        u = e["worn"]
        dx = e["x"][1] - e["x"][0]
        # the profile in columns one particle long (the lattice's columns, section 11.1)
        k = max(int(round(state.geom.d / dx)), 1)
        cols_u = np.pad(u, (0, (-u.size) % k)).reshape(-1, k).mean(axis=1)
        deepest = max(deepest, float(u.max(initial=0.0)))
        worn_area += float(np.count_nonzero(cols_u >= damage.WORN_LAYERS * h)) * k * dx * e["width"]
        band = np.clip(u[:, None] - edges[None, :-1], 0.0, h)
        per_layer += band.sum(axis=0) * dx * e["width"] / state.Vc
    volume = (total - snap.landing) * state.Vc
    mean_um = volume / worn_area * 1e6 if worn_area > 0 else 0.0
    per_pass = 1.0 / n if n > 0 else math.nan
    out = dict(
        wear_mass_mg=total * m_p_mg,
        wear_mass_raceway_mg=race * m_p_mg,
        wear_mass_groove_mg=(total - race) * m_p_mg,
        wear_mass_entry_mg=(parts[3] + impact[0]) * m_p_mg,
        wear_mass_exit_mg=(parts[4] + impact[1]) * m_p_mg,
        wear_mass_impact_mg=float(impact.sum()) * m_p_mg,
        wear_mass_side_mg=np.array([parts[1], parts[2]]) * m_p_mg,
        wear_rate=total * ff.particle_mass / ff.params.bearing.outer_ring_mass,
        wear_depth_mm=deepest * 1e3,
        wear_depth_mean_um=mean_um,
        broken_bond_fraction=damage.BONDS_PER_REMOVED_PARTICLE * total / ff.total_bonds,
        shed_particles=total,
        shed_per_layer=per_layer,
        removal_per_pass_entry=(parts[3] + impact[0]) * per_pass,
        removal_per_pass_exit=(parts[4] + impact[1]) * per_pass,
        removal_per_pass_side_loaded=parts[1] * per_pass,
        removal_per_pass_side_other=parts[2] * per_pass,
        removal_per_pass_impact_entry=impact[0] * per_pass,
        removal_per_pass_impact_exit=impact[1] * per_pass,
    )
    out.update(evolution_outputs(snap, duration))
    out["worn_geometry"] = worn_geometry(state, snap)
    note = validity_note(ff.params, snap, duration)
    if note:
        out["message"] = note
    # the force field's outputs (docs/model.md 12) are the new groove's (t = 0)
    fixed = fixed_wear(ff, duration)
    out.update(rescaled_bands(fixed, out))  # the draws' spread about the march's values (17.3)
    return replace(fixed, **{k: v for k, v in out.items() if hasattr(fixed, k)})


def validity_note(params: Any, snap: Snapshot, duration: float) -> str:
    """A one-line note where an end edge has receded farther than the groove's own length
    along the raceway, theta (dm/2 + R) (docs/model.md 17.6): the march holds the groove's
    span, the ends' azimuths and their loads, so a worn groove more than twice as long as the
    designed one is outside its validity (the point's status stays ok); "" otherwise."""
    b, g = params.bearing, params.groove
    length = g.span * (b.pitch_diameter + b.ball_diameter) / 2.0
    for name, e in zip(("entry", "exit"), snap.ends, strict=True):
        if e["recession"] > length:
            return (
                f"geometry_evolution: the {name} end edge receded {e['recession'] * 1e3:.3g} mm "
                f"by {duration / 3600.0:.3g} h, more than the groove's own length "
                f"({length * 1e3:.3g} mm): the march holds the groove's span and its end loads, "
                "outside its validity (docs/model.md 17.6)"
            )
    return ""


def fixed_wear(ff: Any, duration: float) -> WearResult:
    """The fixed geometry's result (docs/model.md 11, 12) of a force field, whatever its
    ``geometry_evolution``."""
    num = ff.params.numerics
    if num.geometry_evolution:
        ff = replace(ff, params=replace(ff.params, numerics=replace(num, geometry_evolution=False)))
    return ff.wear(duration)


__all__ = [
    "RECESSION_DEPTH",
    "Snapshot",
    "end_snapshots",
    "evolution_outputs",
    "fixed_outputs",
    "fixed_wear",
    "march_result",
    "validity_note",
    "worn_geometry",
]
