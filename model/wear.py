"""The model chain, from inputs to wear (docs/model.md sections 2 to 12).

:func:`force_field` runs everything that does not depend on the duration: kinematics, groove
statics (section 5), the ball-set loads, the Hertz contacts of the raceway, the groove's side
edges, its end edges and impacts (section 6, ``model/ends.py``), their first-layer forces and the
transfer down the lattice (sections 8, 9, ``model/envelopes.py``). It returns the envelope of every
particle's largest force. :meth:`ForceField.wear` then applies the damage law for a duration
(section 11), so that many durations come from one force field. :func:`evaluate` is the two in
one; :func:`evaluate_batch` shares force fields between points that differ only in duration.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from groovewear.model import _alloc, damage, laws
from groovewear.model.bonds import bond_strength
from groovewear.model.end_fields import end_envelopes
from groovewear.model.ends import contact_path, end_edges
from groovewear.model.envelopes import Envelopes, UniformSet, surface_columns
from groovewear.model.groove import edge_forces, groove_geometry, side_edge_shape
from groovewear.model.hertz import truncations
from groovewear.model.kinematics import kinematics
from groovewear.model.lattice import HcpGeometry, bonds_touching
from groovewear.model.loads import ball_set_loads, wrap_angle
from groovewear.model.outputs import BAND_OUTPUTS, PSI_DEG, WearResult
from groovewear.model.parameters import Params

# the model's temporary arrays reuse freed memory instead of fresh pages (model/_alloc.py)
_alloc.keep_freed_memory()


@dataclass
class ForceField:
    """Everything of an evaluation except the duration; see :meth:`wear`.

    ``surface``: the layer-1 peak force of every surface column with the end edges' impact
    energies (docs/model.md 11.1), for the laws that act on the surface (None for
    ``threshold``, which acts on the transferred ``envelopes``).

    ``outcome``: the result of a point the chain stopped at before any load was computed (an
    infeasible design, docs/model.md 5), which :meth:`wear` returns for every duration; None
    for a computed force field. Such a field (:meth:`stopped`) holds no envelopes."""

    params: Params
    envelopes: Envelopes | None
    base: dict
    total_bonds: float
    particle_mass: float
    layer_spacing: float
    pass_frequency: float
    F_b: float
    surface: damage.SurfaceColumns | None = None
    outcome: WearResult | None = None

    @classmethod
    def stopped(cls, params: Params, outcome: WearResult) -> ForceField:
        """The force field of a point whose chain stopped with ``outcome``."""
        nan = math.nan
        return cls(params, None, {}, nan, nan, nan, nan, nan, outcome=outcome)

    @property
    def feasible(self) -> bool:
        """The chain ran to the end (no early :attr:`outcome`)."""
        return self.outcome is None

    def wear(self, duration: float) -> WearResult:
        """Outputs after ``duration`` [s] of running (docs/model.md 11, 12) by the configured
        damage law; with fluctuation, the mean over the samples. A stopped field gives its
        :attr:`outcome`."""
        if self.outcome is not None:
            return self.outcome
        num = self.params.numerics
        if num.geometry_evolution:  # the worn geometry marched (docs/model.md 17)
            from groovewear.model import evolution

            return evolution.march(self, [duration])[0]
        cycles = self.pass_frequency * duration
        removed = damage.removal(self, cycles, num)
        by_part = _by_part(removed)
        parts, impact_entry, impact_exit = by_part
        total = removed.total
        # per ball pass over the groove: every ball passes the (fixed) groove once per pass of
        # the raceway point, N = f_p t (docs/model.md 2, 11.1); undefined without a pass
        per_pass = 1.0 / cycles if cycles > 0 else math.nan
        bands = self._bands(cycles) if num.uncertainty_samples > 0 else {}
        return WearResult(
            **self.base,
            **self._wear_values(removed, by_part),
            **bands,
            broken_bond_fraction=removed.broken_bonds / self.total_bonds,
            shed_particles=total,
            shed_per_layer=removed.per_layer,
            removal_per_pass_entry=(parts["entry"] + impact_entry) * per_pass,
            removal_per_pass_exit=(parts["exit"] + impact_exit) * per_pass,
            removal_per_pass_side_loaded=parts["side-loaded"] * per_pass,
            removal_per_pass_side_other=parts["side-other"] * per_pass,
            removal_per_pass_impact_entry=impact_entry * per_pass,
            removal_per_pass_impact_exit=impact_exit * per_pass,
            max_force_per_layer_N=_sample_mean(self.envelopes.layer_max),
            q_max_N=float(_sample_mean(self.envelopes.q_max)),
            bond_strength_N=self.F_b,
            threshold_N=removed.reference_force,
            cycles=cycles,
            **_fixed_geometry(self, duration),
        )

    def _wear_values(
        self, removed: damage.Removal | damage.DrawnRemoval, by_part: tuple | None = None
    ) -> dict:
        """The outputs of :data:`model.outputs.BAND_OUTPUTS` from a law's removal, or from K
        draws at once (:class:`damage.DrawnRemoval`: (K,) arrays, (K, 2) for the sides);
        ``by_part``: its :func:`_by_part`, if the caller has it."""
        parts, impact_entry, impact_exit = _by_part(removed) if by_part is None else by_part
        total = removed.total
        m_p_mg = self.particle_mass * 1e6
        h_mm = self.layer_spacing * 1e3
        sides = np.array([parts["side-loaded"], parts["side-other"]]).T
        return dict(
            wear_mass_mg=total * m_p_mg,
            wear_mass_raceway_mg=parts["raceway"] * m_p_mg,
            wear_mass_groove_mg=(total - parts["raceway"]) * m_p_mg,
            wear_mass_entry_mg=(parts["entry"] + impact_entry) * m_p_mg,
            wear_mass_exit_mg=(parts["exit"] + impact_exit) * m_p_mg,
            wear_mass_impact_mg=(impact_entry + impact_exit) * m_p_mg,
            wear_mass_side_mg=sides * m_p_mg,
            wear_rate=total * self.particle_mass / self.params.bearing.outer_ring_mass,
            wear_depth_mm=removed.deepest * h_mm,
            wear_depth_mean_um=removed.mean_depth * h_mm * 1e3,
        )

    def _bands(self, cycles: float) -> dict:
        """The uncertainty bands (docs/model.md 13): the law alone applied with each of the
        K parameter draws (``model.uncertainty.parameter_draws``) on this force field, and the
        quantiles of every wear output over them; the per-draw values as ``draws``."""
        from groovewear.model import uncertainty

        draws = uncertainty.parameter_draws(self.params.numerics)
        law = laws.get(self.params.numerics.damage_law)
        if law.draws is not None:  # all draws at once (rate-impact: damage.rate_impact_draws)
            drawn = law.resolve("draws")(self, cycles, *_draw_columns(self.params.numerics))
            values = self._wear_values(drawn)
        else:  # one law evaluation per draw, each draw's powered columns not kept
            surface = None if self.surface is None else replace(self.surface, _cache={})
            field = replace(self, surface=surface)
            rows = []
            for numerics in draws:
                rows.append(field._wear_values(damage.removal(field, cycles, numerics)))
                if surface is not None:
                    surface._cache.clear()
            values = {name: np.array([r[name] for r in rows], float) for name in BAND_OUTPUTS}
        out: dict = _bands_of(values)
        out["draws"] = values
        return out


@functools.lru_cache(maxsize=64)
def _draw_columns(numerics: Any) -> tuple[np.ndarray, ...]:
    """The law's parameters over the K draws of ``numerics`` (docs/model.md 13), one (K,) array
    per parameter: the same for every point with these numerics, so built once. Read-only."""
    from groovewear.model import uncertainty

    law = laws.get(numerics.damage_law)
    draws = uncertainty.parameter_draws(numerics)
    columns = tuple(np.array(c) for c in zip(*(law.values(d) for d in draws), strict=True))
    for c in columns:
        c.setflags(write=False)
    return columns


def _bands_of(values: dict) -> dict:
    """``<name>_band`` of every per-draw output (K,) or (K, n): ``uncertainty.band`` of each,
    from one quantile call over all of them side by side (the quantiles of each column are
    those of the column alone)."""
    from groovewear.model import uncertainty

    arrays = {name: np.asarray(v, float) for name, v in values.items()}
    if not arrays:
        return {}
    K = next(iter(arrays.values())).shape[0]
    flat = uncertainty.band(np.concatenate([a.reshape(K, -1) for a in arrays.values()], axis=1))
    out, lo = {}, 0
    for name, a in arrays.items():
        width = a[0].size
        out[f"{name}_band"] = flat[lo : lo + width].reshape(*a.shape[1:], flat.shape[-1])
        lo += width
    return out


def _sample_mean(values: np.ndarray) -> np.ndarray:
    """The mean over the samples (first axis): np.mean's, and for one sample the sample itself
    (its sum over one term divided by one: the same values)."""
    if values.shape[0] == 1:
        return values[0].copy()
    return np.mean(values, axis=0)


def _fixed_geometry(field: ForceField, duration: float) -> dict:
    """The outputs of the worn geometry (docs/model.md 17.3) for the fixed one: the new
    groove's (``evolution.fixed_outputs``)."""
    from groovewear.model import evolution

    return evolution.fixed_outputs(field, duration)


def _by_part(removed: damage.Removal | damage.DrawnRemoval) -> tuple[dict, Any, Any]:
    """A removal's particles by part (:data:`damage.PARTS`) and its impact particles at the
    entry and the exit: floats, or (K,) arrays for K draws. ``.T`` turns (P,) or (K, P) into
    by-part rows; it runs per duration and draw, where moveaxis cost a third of the law."""
    parts = dict(zip(damage.PARTS, np.asarray(removed.parts, dtype=float).T, strict=True))
    impact_entry, impact_exit = np.asarray(removed.impact, dtype=float).T
    return parts, impact_entry, impact_exit


# ---------------------------------------------------------------------------------------------
# the chain


def force_field(params: Params) -> ForceField:
    """Loads, contacts and lattice envelopes of one design at one operating point. An
    infeasible design (docs/model.md 5) gives a stopped field whose ``outcome`` is a WearResult
    with status "infeasible" and the reason; this function does not raise for it."""
    num = params.numerics
    b = params.bearing
    layers = num.layers
    geo = groove_geometry(params)  # docs/model.md 5
    if not geo.feasible:
        return ForceField.stopped(
            params, WearResult.failed("infeasible", geo.reason, layers, num.profiles)
        )
    kin = kinematics(params, drop=geo.drop)  # docs/model.md 2
    R = b.ball_diameter / 2.0
    g = params.groove
    loads = ball_set_loads(params, geo.drop)  # docs/model.md 3, 4
    outer, dist = loads.outer, loads.distribution
    psi = dist.psi.ravel()
    Q = dist.Q.ravel()
    inside = dist.inside.ravel()
    cos_psi = dist.cos_psi.ravel()  # np.cos(psi)
    # outer contact load, A(16), A(17): groove balls orbit at omega_cg on dm/2 + Delta
    P = (
        Q
        + np.where(inside, kin.centrifugal_force_groove, kin.centrifugal_force)
        + kin.weight * cos_psi
    )
    geom = _geometry(num.particle_diameter)
    race_radius = b.pitch_diameter / 2.0 + R  # outer raceway groove bottom radius
    d_psi = 2.0 * math.pi / (b.balls * num.cage_steps)
    weight_each = race_radius * d_psi / geom.d  # particles per row in one azimuth sample
    step = geom.d / num.position_substeps
    rolling_positions = np.arange(num.position_substeps) * step

    H = params.ring.hardness
    # raceway contacts outside the groove (docs/model.md 4), truncated at H (16.2)
    race = (~inside) & (P > 0)
    P_race = P[race]
    a_r, b_r, p0_r = outer.axes_and_peak(P_race)
    cap_r, lam_r = truncations(p0_r, H)
    # groove side edges (docs/model.md 5): two contacts per ball position in the groove
    groove_pos = inside & (P > 0)
    N1, N2 = edge_forces(P[groove_pos], geo.edge_angle, b.contact_angle)
    side = side_edge_shape(params)
    N_side = np.concatenate([N1, N2])
    keep = N_side > 0
    a_s, b_s, p0_s = side.axes_and_peak(N_side[keep])
    cap_s, lam_s = truncations(p0_s, H)
    # the side-edge ellipse's major axis lies along the rolling direction
    sx_s, sy_s = (b_s, a_s) if side.major_along_rolling else (a_s, b_s)
    # the truncated fields' enlarged semi-axes (docs/model.md 16.2)
    ax_r, ay_r = a_r * lam_r, b_r * lam_r
    ax_s, ay_s = sx_s * lam_s, sy_s * lam_s
    # end edges and impacts (docs/model.md 6, 16.3, 16.5)
    entry, exit_ = end_edges(params, kin, geo, loads)

    # the generators draw only the shares' fluctuation: without it, placeholders (one per
    # sample; a generator costs tens of microseconds to seed)
    if num.fluctuation_sigma > 0:
        rngs = [np.random.default_rng([num.seed, sample]) for sample in range(num.samples)]
    else:
        rngs = [None] * num.samples
    fluct = (num.fluctuation_sigma, num.fluctuation_kind)
    raceway = UniformSet(
        ax_r,
        ay_r,
        p0_r,
        rolling_positions,
        b.outer_curvature,
        geom,
        layers,
        rngs,
        *fluct,
        cap=cap_r,
    )
    side_set = UniformSet(
        ax_s,
        ay_s,
        p0_s,
        rolling_positions,
        None,
        geom,
        layers,
        rngs,
        *fluct,
        cap=cap_s,
    )
    side_set.loaded = int(np.count_nonzero(keep[: N1.size]))  # contacts of the loaded edge first
    # the quasi-static contact moves over the fillet as the ball climbs (path along y); where
    # the lattice sits relative to that path is unknown, so the shed count is averaged over
    # the alignments u = 0, d/n, ..., (n - 1) d/n (the impact acts at the path's start)
    surface_law = laws.get(num.damage_law).surface
    ends = end_envelopes(
        (entry, exit_),
        contact_path(params, geo.drop, step),
        rolling_positions,
        geom,
        layers,
        rngs,
        *fluct,
        surface_law=surface_law,
    )
    envelopes = Envelopes(
        raceway,
        side_set,
        weight_each,
        ends,  # its local envelopes (computed when first read for a surface law)
        ends.layer_max,
        ends.q_max,
        local_weight=ends.weight,
        local_ends=ends.ends,
    )
    surface = None
    if surface_law:
        # the surface laws act on layer 1 of the quasi-static contacts; the impacts remove
        # material by their energy (docs/model.md 11.1)
        energies = [entry.impact_energy, exit_.impact_energy]
        surface = surface_columns(
            raceway,
            side_set,
            rolling_positions,
            ends.surface,
            weight_each,
            ends.weight,
            energies,
            geom,
        )

    # all bonds of the ring: the band reached by any contact plus M particles each side
    band_half = (
        max(
            float(ax_r.max(initial=0.0)),
            g.width / 2.0 + float(ax_s.max(initial=0.0)),
            g.width / 2.0,
        )
        + layers * geom.d
    )
    band_rows = 2 * math.ceil(band_half / geom.row_spacing) + 1
    per_row_length = _bonds_per_row_length(layers, band_rows)
    total_bonds = per_row_length * (2.0 * math.pi * race_radius / geom.d)

    # elastic peaks by part, and their ratio to the onset of flow 1.6 Y = 1.6 H / 3 (16.1, 16.2)
    p0_parts = {
        "raceway": float(p0_r.max(initial=0.0)),
        "side": float(p0_s.max(initial=0.0)),
        "entry": max(entry.p0, entry.impact.p0_elastic),
        "exit": max(exit_.p0, exit_.impact.p0_elastic),
    }
    p0_elastic = max(p0_parts.values())
    onset = 1.6 * H / 3.0
    base = dict(
        max_contact_load_N=float(P_race.max(initial=0.0)),
        max_p0_GPa=min(p0_elastic, H) / 1e9,
        contact_p0_elastic_GPa=p0_elastic / 1e9,
        plastic_ratio_raceway=p0_parts["raceway"] / onset,
        plastic_ratio_side=p0_parts["side"] / onset,
        plastic_ratio_entry=p0_parts["entry"] / onset,
        plastic_ratio_exit=p0_parts["exit"] / onset,
        restitution_entry=entry.impact.restitution,
        restitution_exit=exit_.impact.restitution,
        impact_work_entry_uJ=entry.plastic_work * 1e6,
        impact_work_exit_uJ=exit_.plastic_work * 1e6,
        impact_p0_entry_GPa=entry.impact.p0 / 1e9,
        impact_p0_exit_GPa=exit_.impact.p0 / 1e9,
        impact_speed_entry_m_s=entry.impact_speed,
        impact_speed_exit_m_s=exit_.impact_speed,
        entry_landing_mm=entry.landing * 1e3,
        groove_drop_um=geo.drop * 1e6,
        edge_angle_deg=math.degrees(geo.edge_angle),
        edge_force_N=np.array([N1.max(initial=0.0), N2.max(initial=0.0)]),
        end_edge_load_entry_N=entry.load,
        end_edge_load_exit_N=exit_.load,
        impact_force_entry_N=float(entry.impact.force),
        impact_force_exit_N=float(exit_.impact.force),
        groove_clearance_margin_um=_clearance_margin(dist, geo.drop, b.clearance) * 1e6,
        ball_unloaded_in_groove=bool((Q[inside] <= 0.0).all()),
    )
    if num.profiles:
        base.update(_profiles(psi, P, race, outer, side))
    return ForceField(
        params=params,
        envelopes=envelopes,
        base=base,
        total_bonds=total_bonds,
        particle_mass=geom.particle_mass(params.ring.density),
        layer_spacing=geom.layer_spacing,
        pass_frequency=kin.pass_frequency,
        F_b=bond_strength(num, params.ring),
        surface=surface,
    )


def _clearance_margin(dist, drop: float, clearance: float) -> float:
    """Drop minus the largest approach delta_r cos(psi) - Pd/2 of a ball inside the groove
    (docs/model.md 3): positive while the groove does its job [m]; inf when no ball enters it."""
    if not dist.inside.any():
        return math.inf
    approach = dist.delta_r[:, None] * dist.cos_psi - clearance / 2.0
    return float(drop - approach[dist.inside].max())


@functools.lru_cache(maxsize=64)
def _geometry(d: float) -> HcpGeometry:
    """The lattice geometry of particle diameter d, one object per diameter (its derived
    lengths computed once, and the per-patch caches keyed by it find it by identity)."""
    return HcpGeometry(d)


@functools.lru_cache(maxsize=256)
def _bonds_per_row_length(layers: int, rows: int) -> float:
    """Bonds per particle spacing along a band of ``rows`` rows, ``layers`` deep."""
    return float(bonds_touching(np.ones((layers, rows, 1), bool), periodic_cols=True))


def _profiles(psi, P, race, outer, side) -> dict:
    """Contact load and raceway (or, in the groove, loaded side-edge) contact size around the
    raceway, on the fixed PSI_DEG grid (nearest ball position)."""
    order = np.argsort(psi)
    psi_s = np.degrees(psi[order])
    Ps = np.maximum(P[order], 0.0)
    on_race = race[order]
    a_o, b_o = outer.semi_axes(Ps)
    a_e, b_e = side.semi_axes(Ps)
    a = np.where(on_race, a_o, a_e)
    bb = np.where(on_race, b_o, b_e)
    p0 = np.where(on_race, outer.peak_pressure(Ps), side.peak_pressure(Ps))
    dist = np.abs(wrap_angle(np.radians(PSI_DEG[:, None] - psi_s[None, :])))
    nearest = np.argmin(dist, axis=1)
    return dict(
        contact_load_N=Ps[nearest],
        contact_a_mm=a[nearest] * 1e3,
        contact_b_mm=bb[nearest] * 1e3,
        contact_p0_GPa=p0[nearest] / 1e9,
    )


def evaluate(params: Params) -> WearResult:
    """Wear of one groove design at one operating point (docs/model.md 12). Infeasible designs
    return status "infeasible" with the reason; this function does not raise for them."""
    return force_field(params).wear(params.operating.duration)


def evaluate_batch(points: Sequence[Params]) -> list[WearResult]:
    """:func:`evaluate` over many points; points that differ only in duration share one force
    field (the damage law is applied per duration, docs/model.md 11). One force field is alive
    at a time: each is dropped once its points are evaluated."""
    groups: dict[Params, list[int]] = {}
    for i, params in enumerate(points):
        key = replace(params, operating=replace(params.operating, duration=0.0))
        groups.setdefault(key, []).append(i)
    out: list[WearResult | None] = [None] * len(points)
    from groovewear.model import evolution

    for members in groups.values():
        field = force_field(points[members[0]])
        # one march for all the durations with geometry_evolution (docs/model.md 17)
        results = evolution.batch(field, [points[i].operating.duration for i in members])
        for i, result in zip(members, results, strict=True):
            out[i] = result
    return out


__all__ = ["ForceField", "evaluate", "evaluate_batch", "force_field"]
