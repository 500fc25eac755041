"""Worn geometry marched over the run (docs/model.md section 17).

The fixed chain (``model.wear.force_field`` then the law for a duration) holds the groove's shape
for the whole run. :func:`march` starts from that force field and marches the worn geometry from
t = 0 to the longest duration asked for:

- state (17.1): each end edge's worn profile along the groove's centreline, u(x) on a grid of at
  most 5 um (x from the recess wall into the ring; the fillet of radius r_e at the start), with
  its plastic run-in apart; each side edge's uniform worn depth u_s; the raceway's worn depth
  per azimuth sample, which the law gives at any time from the (reused) raceway field;
- each step (17.2): plastic run-in of the end edges (shakedown), the geometry (drop, unloading
  margin from the ball-set equilibrium re-solved with the worn raceway, the end edges' contacts
  and the exit's impact on the worn profiles), the law's removal of each part on that
  geometry, the update of the profiles, and the groove's life; once the rates are steady, a
  front receding at the ball's reach is translated over many passes at once (the
  travelling-front jump);
- the outputs (17.3) at every duration asked for, from one march.

The per-pass removal comes from the model's own functions: the raceway and the side edges from
the force field's surface columns through ``damage.removal``; the end edges' quasi-static removal
from the columns of the end-edge contact on a fillet of radius r (``quasi_static_contact``, the
arithmetic of ``ends.end_edges``, its layer-1 forces by ``envelopes.contact_envelopes`` along
``ends.contact_path``), tabulated over r and interpolated at the worn profile's equivalent
radius (an elastic-foundation contact on the profile); the impacts' from ``damage.removal``'s
impact removal per joule, with the exit's normal energy from 16.5's pivot on the worn edge's
radius. Tables over the passes N make any law's removal an increment between two N (exact for a
law linear in N, and telescoping to the fixed run's when nothing changes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from groovewear.model import damage
from groovewear.model.evolution_profiles import (
    _Contact,
    _deposit,
    _End,
    _open_disc,
    _open_profile,
    _peak_spread,
    _profile_contacts,
    _relief,
    _window,
    particle_kernel,
    trail_kind,
    translate_front,
)
from groovewear.model.evolution_rates import (
    _Context,
    _curve,
    _EndTable,
    _subset,
    end_loads,
    equilibrium,
    quasi_static_contact,
    raceway_at_ends,
    ring_hardness,
    shakedown_limit,
    side_columns,
)
from groovewear.model.evolution_results import (
    Snapshot,
    end_snapshots,
    fixed_outputs,
    fixed_wear,
    march_result,
)
from groovewear.model.outputs import WearResult

#: Largest end-edge grid spacing (docs/model.md 17.1) [m].
GRID_STEP = 5e-6
#: Default step control (17.2): deepening per step as a fraction of the layer spacing h, and
#: the largest change of the unloading margin and of the drop per step [m].
DEEPENING_FRACTION = 1.0 / 20.0
GEOMETRY_STEP = 0.1e-6
#: ... and the largest relative change of the exit's impact energy per step (ours: the energy
#: follows the worn edge's equivalent radius)
ENERGY_STEP = 0.02
#: A removal is spread over its contact's footprint along the profile in proportion to the
#: foundation pressure to this power (docs/model.md 17.2, step 4: Archard's wear goes as the
#: pressure; the law's force exponent, 3 to 9, would pile each step's removal into one grid
#: point of a 5 um grid, a twentieth of a particle, and make the front's shape depend on the
#: step).
SPREAD_EXPONENT = 1.0
#: The run-in rounds an end edge again once its equivalent radius has fallen below the shakedown
#: radius by this factor (wear sharpens it a little every step).
RUN_IN_HYSTERESIS = 1.02
#: A loaded groove ball's side-edge columns are rebuilt when the margin has moved by this
#: times the tolerance, and at every duration (docs/model.md 17.2, step 5) [m].
SIDE_REBUILD = 0.5e-6
#: Ball positions over an end edge's window at which the foundation contact is solved.
POSITIONS = 24
#: The ball-set equilibrium (the unloading margin) is re-solved when the raceway's deepest
#: column has moved by this since the last solve; a step is gone through in parts of at most
#: this much raceway depth for it (docs/model.md 17.2, step 2) [m].
EQUILIBRIUM_STEP = 0.5e-6
#: Travelling-front jump (docs/model.md 17.2): the rates (equivalent radii, impact energies,
#: removal per pass of each end) and the reach steady to STEADY_TOL (relative) over the last
#: STEADY_STEPS regular steps; the first jump is JUMP_FIRST regular steps, each further one
#: JUMP_GROWTH times the last while the rates stay steady (checked at every step).
STEADY_STEPS = 4
STEADY_TOL = 0.01
JUMP_FIRST = 4.0
JUMP_GROWTH = 4.0


class EvolutionError(ValueError):
    """A point the march cannot run (a law that does not act on surface columns)."""


def march(ff: Any, durations: Sequence[float], tolerance: float = 1.0) -> list[WearResult]:
    """Outputs after each of ``durations`` [s] with the worn geometry marched (docs/model.md
    17), from one march up to the longest. ``tolerance`` scales the step control (0.5: steps
    half as large). A stopped field (infeasible design) gives its outcome."""
    if ff.outcome is not None:
        return [ff.outcome for _ in durations]
    from groovewear.model import laws

    num = ff.params.numerics
    if not laws.get(num.damage_law).surface:
        raise EvolutionError(
            f"model.geometry_evolution: the {num.damage_law} law does not act on the surface "
            "columns the march updates; use a surface law or geometry_evolution = false"
        )
    state = _March(ff, max(durations), tolerance)
    wanted = sorted({float(t) for t in durations})
    snaps = state.run(wanted)
    return [state.result(snaps[float(t)]) for t in durations]


class _March:
    """The march of docs/model.md 17.2 for one force field."""

    def __init__(self, ff: Any, t_max: float, tolerance: float):
        from groovewear.model.groove import end_edge_shape, groove_geometry
        from groovewear.model.kinematics import kinematics
        from groovewear.model.lattice import HcpGeometry
        from groovewear.model.loads import ball_set_loads

        self.ff = ff
        params = ff.params
        self.params = params
        num = params.numerics
        b, g = params.bearing, params.groove
        self.R = b.ball_diameter / 2.0
        geo = groove_geometry(params)
        kin = kinematics(params, drop=geo.drop)
        loads = ball_set_loads(params, geo.drop)
        geom = HcpGeometry(num.particle_diameter)
        self.geom, self.geo, self.kin, self.loads = geom, geo, kin, loads
        self.h = geom.layer_spacing
        self.Vc = geom.cell_volume
        self.tol = tolerance
        self.f_p = ff.pass_frequency
        self.n_max = max(self.f_p * t_max, 4.0)
        step = geom.d / num.position_substeps
        positions = np.arange(num.position_substeps) * step
        dist = loads.distribution
        self.azimuths = (g.center - g.span / 2.0, g.center + g.span / 2.0)
        end_load0 = end_loads(kin, dist, loads.K_n, self.azimuths, (b.clearance, b.clearance))
        self.ctx = _Context(params, geo, geom, step, positions, end_load0)
        self.H = ring_hardness(params)
        # the raceway (its field reused) and the side edges: the law's removal against N
        cols = ff.surface
        race = cols.part == damage.PARTS.index("raceway")
        self.race_curve = _curve(ff, _subset(cols, race, 0), self.n_max, 1)
        loaded_side = cols.part == damage.PARTS.index("side-loaded")
        side = loaded_side | (cols.part == damage.PARTS.index("side-other"))
        groups = np.where(loaded_side, 0, 1)[side]
        self.side_curve = _curve(ff, _subset(cols, side, groups), self.n_max, 2)
        # the law's impact removal per joule (its impact coefficient, 16.4's scaling included)
        unit = damage.SurfaceColumns(np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.ones(2))
        self.impact_curve = _curve(ff, unit, self.n_max, 1)
        self.race_groups: tuple | None = None
        self.side_across = 0.0
        # end edges
        self.table = _EndTable(ff, self.ctx, self.n_max, self.H)
        self.E0 = np.asarray(cols.impact_energy, float).copy()
        self.F0 = np.array(
            [ff.base.get("impact_force_entry_N", 0.0), ff.base.get("impact_force_exit_N", 0.0)]
        )
        # 16.5: the entry's impact is the landing on the side edges, not on its end edge
        self.landing = "entry_landing_mm" in ff.base
        r_e = g.edge_radius
        dx = min(GRID_STEP, r_e / 8.0)
        # a removal's spread over one particle diameter: 2 k + 1 grid points (_deposit's)
        self.spread = max(int(round(geom.d / (2.0 * dx))), 0)
        self.r_e = r_e
        self.reach0 = math.sqrt(2.0 * self.R * (geo.drop + 5e-6))
        x = np.arange(0.0, r_e + 3.0 * self.reach0 + dx, dx)
        s0 = np.where(x < r_e, -r_e + np.sqrt(np.maximum(r_e**2 - (r_e - x) ** 2, 0.0)), 0.0)
        shape = end_edge_shape(params)
        # the ball's approach at each end (docs/model.md 3) and its body forces there
        self.body = [kin.centrifugal_force + kin.weight * math.cos(p) for p in self.azimuths]
        self.avail = [
            max(float(np.max(dist.delta_r * math.cos(p) - b.clearance / 2.0)), 0.0)
            for p in self.azimuths
        ]
        self.ends: list[_End] = []
        self.k_dx: list[float] = []
        self.delta_ref: list[float] = []
        self.R_x0 = 1.0 / (1.0 / self.R + 1.0 / r_e)
        for j in range(2):
            e = _End(x.copy(), s0.copy(), np.zeros_like(x), np.zeros_like(x), 0.0, radius=r_e)
            e.width = math.pi / 2.0 * float(self.table.semi_x[j, 0])
            # the foundation stiffness that gives the fillet's Hertz contact length b under
            # the end load: k = 3 P R_x / (2 b^3), R_x = (1/R + 1/r_e)^-1 (docs/model.md 17.2)
            P = max(end_load0[j], 1e-9)
            _, b_e = (float(v) for v in shape.semi_axes(P))
            self.k_dx.append(3.0 * P * self.R_x0 / (2.0 * b_e**3) * dx)
            self.ends.append(e)
            c = self._contacts(j, e, geo.drop)
            self.delta_ref.append(c.delta)
        self.approach_end = [float(loads.outer.approach(max(P, 0.0))) for P in end_load0]

    # -- contacts ----------------------------------------------------------------------------

    def _contacts(self, j: int, e: _End, drop: float) -> _Contact:
        """The ball's contacts with end j's profile (compiled, :func:`_profile_contacts`) on the
        window the ball can reach."""
        s = e.surface
        x = e.x
        dx = x[1] - x[0]
        reach = math.sqrt(2.0 * self.R * (drop + 5e-6))
        # the window: from the last point out of the ball's reach from the groove (deeper than
        # its drop) to past the front (the last point below the raceway)
        front, deep = _window(s, drop + 0.5e-6)
        lo = max(int(deep) - 2, 0) if deep >= 0 else 0
        hi = front + int(math.ceil(1.2 * reach / dx)) + 4
        if hi > x.size:
            e.extend(x[-1] + (hi - x.size + 1) * dx + reach)
            s, x = e.surface, e.x
        xs = np.ascontiguousarray(x[lo:hi])
        ss = np.ascontiguousarray(s[lo:hi])
        qs = np.empty(xs.size)  # the kernel sets every point
        imp = np.empty(xs.size)
        delta, sup, d_max = _profile_contacts(
            xs,
            ss,
            self.R,
            self.R - drop,
            self.avail[j],
            self.loads.K_n,
            self.body[j],
            max(float(self.F0[j]), 0.0),
            self.k_dx[j],
            SPREAD_EXPONENT,
            POSITIONS,
            qs,
            imp,
        )
        return _Contact(lo, qs, imp, float(delta), lo + int(sup), float(d_max))

    def _pivot(self, r: float, drop: float) -> float:
        """sin^2 of the exit's impact angle, 1 - ((R + r - Delta) / (R + r))^2 (16.5)."""
        pivot = self.R + r
        return max(1.0 - ((pivot - drop) / pivot) ** 2, 0.0)

    def _radius(self, j: int, delta: float) -> float:
        """Equivalent fillet radius of a contact of penetration delta: on the foundation a
        parabola of relative radius R_x carries the same load at delta^3 R_x = const, so
        R_x = R_x0 (delta_ref / delta)^3, r = (1/R_x - 1/R)^-1 (at most r_max)."""
        if delta <= 0 or self.delta_ref[j] <= 0:
            return self.table.r_max
        R_x = self.R_x0 * (self.delta_ref[j] / delta) ** 3
        if R_x >= self.R * 0.999:
            return self.table.r_max
        r = 1.0 / (1.0 / R_x - 1.0 / self.R)
        return float(min(max(r, 0.5 * self.params.groove.edge_radius), self.table.r_max))

    def _open_at(self, e: _End, support: int, target: float, floor: float) -> None:
        """The run-in's rounding of end ``e`` to the radius ``target`` around the grid point
        ``support`` (docs/model.md 17.2 step 1), no deeper than the ball's reach ``floor``:
        the displaced material is plastic flow (no mass), into the lip."""
        before = e.surface
        dx = e.x[1] - e.x[0]
        relief = float(_relief(before))
        ne = max(int(math.ceil(math.sqrt(2.0 * target * min(relief, floor)) / dx)), 1)
        # the run-in acts at the sharpest contact: around its support point
        lo = max(support - 2 * ne, 0)
        hi = min(support + 2 * ne + 1, before.size)
        raw = before[lo:hi]
        # the ball presses nothing deeper than its reach: the profile clamped there (material
        # below is not touched), whose relief lets the opening run in O(n) (_open_disc; the
        # direct one, the arc cut at ne, where the disc is too small for its blocks); before
        # the segment, its own first height: the run-in rounds what the ball presses, not the
        # recess wall's corner out of its reach
        seg = np.ascontiguousarray(np.maximum(raw, -floor))
        if (2 * ne + 2) * dx < target:
            opened = _open_disc(seg, dx, target, ne, float(seg[0]))
        else:
            opened = _open_profile(seg, dx, target, ne, float(seg[0]))
        flow = np.maximum(raw - opened, 0.0)
        e.plastic[lo:hi] += flow
        e.changed()
        e.lip += float(flow.sum()) * dx * e.width

    def _end_step(self, j: int, e: _End, drop: float, floor: float) -> tuple[_Contact, float]:
        """Plastic run-in (docs/model.md 17.2 step 1) and the contacts (step 2) of end j:
        where the contact's elastic peak exceeds the shakedown limit, the profile is rounded to
        the radius that meets it (r_max where none does: blended into the raceway), no deeper
        than the ball's reach ``floor``; the displaced material is plastic flow (no mass)."""
        c = self._contacts(j, e, drop)
        r = self._radius(j, c.delta)
        if math.isfinite(self.H):
            t = self.table
            aspect = t.log_interp(t.aspect[j], r)
            limit = shakedown_limit(self.H, aspect)
            if t.log_interp(t.p0[j], r) > limit * 1.001:
                target = t.radius_at_p0(j, limit)
                if target > r * RUN_IN_HYSTERESIS:
                    self._open_at(e, c.support, target, floor)
                    c = self._contacts(j, e, drop)
                    r = max(self._radius(j, c.delta), target)
        e.radius = r
        return c, r

    # -- the march ---------------------------------------------------------------------------

    def run(self, outputs: list[float]) -> dict[float, Snapshot]:
        """March to each of ``outputs`` [s] (ascending); their snapshots."""
        f_p = self.f_p
        targets = [t * f_p for t in outputs]
        h = self.h
        n = 0.0
        parts = np.zeros(len(damage.PARTS))
        impact = np.zeros(2)
        side_depth = np.zeros(2)
        side_volume = 0.0
        landing = 0.0
        history = [(0.0, 0.0)]
        snaps: dict[float, Snapshot] = {}
        drop = self.geo.drop
        margin, end_load, _ = equilibrium(self, 0.0, drop)
        self.margin0 = margin
        life = 0.0 if margin <= 0 else math.nan
        loaded = 0.0
        steps = 0
        solved = (0.0, 0.0, margin, drop)  # passes, raceway depth, margin, drop at the last solve
        side_area = self.side_area()
        per_joule = float(self.impact_curve.rate(0.0)[1])
        last_energy, last_dn = 0.0, 0.0
        side_margin = margin  # the margin the side edges' columns were built at
        rebuilt = 0.0  # ... and the passes then
        pivot0 = self._pivot(self.r_e, self.geo.drop)  # the new exit's (16.5)
        # a removal spread over one particle diameter (the step control's worst point)
        box = particle_kernel(self.spread)
        box = box / box.sum()
        recent: list[np.ndarray] = []  # the regular steps' rates, for the steadiness (17.2)
        jumps = 0  # consecutive travelling-front jumps
        self.jumps = 0
        ti = 0
        while ti < len(targets):
            u_end = raceway_at_ends(self, n)
            floor = [
                max(drop, self.approach_end[j] + u_end) for j in range(2)
            ]  # the ball's reach below the raceway, before the local approach
            contacts, r_eq = [], []
            for j, e in enumerate(self.ends):
                c, r = self._end_step(j, e, drop, floor[j])
                contacts.append(c)
                r_eq.append(r)
            # the exit's normal energy (16.5) with the worn edge's equivalent radius: the ball
            # pivots onto the shoulder, R + r from its centre, after the drop Delta_eff
            energy = np.array(
                [
                    self.E0[0] * (drop / self.geo.drop)
                    if self.landing
                    else self.E0[0] * self._pivot(r_eq[0], drop) / pivot0,
                    self.E0[1] * self._pivot(r_eq[1], drop) / pivot0,
                ]
            )
            marched = [not self.landing, True]  # whose impact removal is put on its profile
            # -- step control: deepening per pass at the worst point, and the geometry's speed
            deepen = [0.0, 0.0]
            for j, (e, c) in enumerate(zip(self.ends, contacts, strict=True)):
                cell = (e.x[1] - e.x[0]) * e.width
                wq = c.qs_weight.sum()
                wi = c.impact_weight.sum()
                a = self.table.rate(j, r_eq[j], n) / wq if wq > 0 else 0.0
                b = per_joule * energy[j] / wi if marched[j] and wi > 0 else 0.0
                peak = _peak_spread(c.qs_weight, c.impact_weight, box, a, b)
                deepen[j] = peak * self.Vc / cell
            race_rate = self.race_curve.rate_col(n, -1) * h
            side_rate = float(np.max(self.side_curve.rate(n)[:2])) * self.Vc / side_area
            limits = [targets[ti] - n]
            # the profiles follow the drop and the ball's reach: GEOMETRY_STEP per step (the
            # equilibrium follows the raceway's depth inside the step, below)
            reach_rate = side_rate
            if any(self.approach_end[j] + u_end > drop - GEOMETRY_STEP for j in range(2)):
                reach_rate = max(reach_rate, race_rate)
            if reach_rate > 0:
                limits.append(self.tol * GEOMETRY_STEP / reach_rate)
            # the exit's impact energy moves with the worn profile: no more than
            # ENERGY_STEP of itself per step (its rate from the last step)
            if steps > 0 and last_energy > 0:
                energy_rate = abs(energy[1] - last_energy) / last_energy / max(last_dn, 1e-9)
                if energy_rate > 0:
                    limits.append(self.tol * ENERGY_STEP / energy_rate)
            deepening = [
                self.tol * DEEPENING_FRACTION * h / d if d > 0 else math.inf for d in deepen
            ]
            regular = max(min(limits + deepening), 1e-6)
            # -- a travelling-front jump (17.2): once every rate has been steady over the last
            # STEADY_STEPS steps, the ends whose front recedes at the ball's reach are
            # translated by whole grid points instead of deepened
            state = [*r_eq, *energy]
            state += [self.table.removal(j, r_eq[j], n, n + 1.0) for j in range(2)]
            recent = (recent + [np.array([n, *state, *floor, drop])])[-STEADY_STEPS:]
            # behind each end's contacts' window and one particle's spread: a receding front's
            # trail (1: flat, 2: rippled, 0: neither; evolution_profiles.trail_kind)
            trail = [self._trail_start(c) for c in contacts]
            kinds = [trail_kind(self.ends[j], trail[j], floor[j], GEOMETRY_STEP) for j in range(2)]
            travel = [j for j in range(2) if kinds[j]]
            if travel and not _steady(recent):
                travel = []
            dn = regular
            if travel:
                rest = [deepening[j] for j in range(2) if j not in travel]
                cap = min(regular * JUMP_FIRST * JUMP_GROWTH**jumps, self.tol * _drift(recent))
                dn_jump = max(min(limits + rest + [cap]), 1e-6)
                if dn_jump > 2.0 * regular:
                    dn = dn_jump
                else:
                    travel = []
            jumps = jumps + 1 if travel else 0
            self.jumps += int(bool(travel))
            last_energy = float(energy[1])
            last_dn = dn
            n1 = min(n + dn, targets[ti])
            if targets[ti] - n1 <= 1e-9 * targets[ti]:
                n1 = targets[ti]
            # -- the side edges, the drop and the equilibrium (17.2 steps 2, 5) over the step in
            # parts in which the raceway's deepest column moves by at most EQUILIBRIUM_STEP:
            # the equilibrium is re-solved at the end of a part when the worn depths have moved
            # by more than the tolerance since the last solve (the profiles' geometry is the
            # step's, which ends early where the side edges' columns are rebuilt or the drop has
            # moved by GEOMETRY_STEP: their rate, which bounds the step, has changed)
            u_step = abs(self.race_curve.col(n1, -1) - self.race_curve.col(n, -1)) * h
            pieces = max(int(math.ceil(u_step / (self.tol * EQUILIBRIUM_STEP))), 1)
            drop_start = drop
            end = n1
            for k in range(pieces):
                na = n + (end - n) * k / pieces
                nb = end if k == pieces - 1 else n + (end - n) * (k + 1) / pieces
                inc = self.side_curve.at(nb)[:2] - self.side_curve.at(na)[:2]
                parts[1:3] += inc
                side_depth += inc * self.Vc / side_area
                side_volume += float(inc.sum()) * self.Vc
                drop = self.geo.drop + float(side_depth.mean())
                u_race = self.race_curve.col(nb, -1) * h
                at_target = k == pieces - 1 and nb >= targets[ti]
                if (
                    abs(u_race - solved[1]) > self.tol * EQUILIBRIUM_STEP
                    or abs(drop - solved[3]) > self.tol * GEOMETRY_STEP
                    or at_target
                ):
                    old_n, old_margin = solved[0], solved[2]
                    margin, end_load, _ = equilibrium(self, nb, drop)
                    if margin <= 0 < old_margin and math.isnan(life):
                        # the groove stopped unloading its ball since the last solve (linear)
                        life = (nb - margin / (margin - old_margin) * (nb - old_n)) / f_p
                    # the time the margin spent at or below zero since the last solve (linear)
                    loaded += _below_zero(old_margin, margin, nb - old_n) / f_p
                    solved = (nb, u_race, margin, drop)
                    loaded_now = margin <= 0
                    if loaded_now != (side_margin <= 0) or (
                        loaded_now
                        and (abs(margin - side_margin) > self.tol * SIDE_REBUILD or at_target)
                    ):
                        # the groove ball is loaded (or unloaded again), or its load has moved:
                        # its side edges carry it (17.2 step 5), rates from the law on their new
                        # columns
                        cols = side_columns(self, self.last_dist)
                        old_curve = self.side_curve
                        self.side_curve = _curve(self.ff, cols, self.n_max, 2)
                        if loaded_now and side_margin <= 0:
                            # both columns the loaded ball's: the wear since the last rebuild
                            # with the rate log-linear between them (the margin is linear in N
                            # and the rate grows as a power of the load), not the old rate
                            i_old = old_curve.at(nb)[:2] - old_curve.at(rebuilt)[:2]
                            i_new = self.side_curve.at(nb)[:2] - self.side_curve.at(rebuilt)[:2]
                            start = life * f_p if not math.isnan(life) else -math.inf
                            inc = _power_mean(i_old, i_new, rebuilt - start, nb - start) - i_old
                            parts[1:3] += inc
                            side_depth += inc * self.Vc / side_area
                            side_volume += float(inc.sum()) * self.Vc
                        side_area = self.side_area()
                        side_margin = margin
                        rebuilt = nb
                        n1 = nb
                if n1 < end or abs(drop - drop_start) > self.tol * GEOMETRY_STEP:
                    n1 = nb
                    break
            last_dn = n1 - n
            # -- rates on this geometry and the update (17.2 steps 3, 4)
            parts[0] += self.race_curve.col(n1, 0) - self.race_curve.col(n, 0)
            joules = self.impact_curve.col(n1, 1) - self.impact_curve.col(n, 1)
            for j, (e, c) in enumerate(zip(self.ends, contacts, strict=True)):
                reach = floor[j] + c.approach
                e.reach = max(e.reach, reach)
                e.local_approach = max(e.local_approach, c.approach)
                qs = self.table.removal(j, r_eq[j], n, n1)
                imp = joules * energy[j]
                parts[3 + j] += qs
                impact[j] += imp
                lo = c.lo
                if j in travel:
                    volume = (qs + (imp if marched[j] else 0.0)) * self.Vc
                    shift, left = translate_front(e, trail[j], volume, reach, kinds[j])
                    lo += shift
                    qs *= left
                    imp = imp * left if marched[j] else imp
                _deposit(e, lo, c.qs_weight, qs * self.Vc, reach, self.geom.d)
                if marched[j]:
                    _deposit(e, lo, c.impact_weight, imp * self.Vc, reach, self.geom.d)
                else:
                    landing += imp
            n = n1
            steps += 1
            history.append((n / f_p, float(parts.sum() + impact.sum())))
            at_target = n >= targets[ti]
            if at_target:
                snaps[outputs[ti]] = Snapshot(
                    cycles=n,
                    parts=parts.copy(),
                    impact=impact.copy(),
                    ends=end_snapshots(self.ends),
                    side_depth=side_depth.copy(),
                    side_volume=side_volume,
                    landing=landing,
                    drop=drop,
                    margin=margin,
                    life=life,
                    loaded=loaded,
                    steps=steps,
                    end_load=end_load,
                    raceway_depth=u_race,
                    history=np.array(history),
                )
                ti += 1
        return snaps

    def _trail_start(self, c: _Contact) -> int:
        return c.lo - 2 * self.spread - 2

    def result(self, snap: Snapshot) -> WearResult:
        """The outputs of docs/model.md 17.3 at a snapshot (``evolution_results``)."""
        return march_result(self, snap)

    def side_area(self) -> float:
        """The side edges' worn track: the groove's length times (pi / 2) the side contact's
        semi-axis across (one edge) [m^2]."""
        b, g = self.params.bearing, self.params.groove
        side = self.ff.envelopes.side
        across = float(np.max(side.semi_x)) if side.semi_x.size else self.geom.d / 2.0
        across = max(across, self.side_across)
        return g.span * (b.pitch_diameter / 2.0 + self.R) * math.pi / 2.0 * across


def _steady(recent: list[np.ndarray]) -> bool:
    """Whether the last STEADY_STEPS regular steps' rates agree to STEADY_TOL (relative to
    their mean; the reach and the drop to a tenth of the geometry step)."""
    if len(recent) < STEADY_STEPS:
        return False
    rows = np.array(recent)
    rates, geometry = rows[:, 1:-3], rows[:, -3:]
    mean = np.abs(rates.mean(axis=0))
    spread = rates.max(axis=0) - rates.min(axis=0)
    if np.any(spread > STEADY_TOL * mean):
        return False
    return bool(np.all(geometry.max(axis=0) - geometry.min(axis=0) <= 0.1 * GEOMETRY_STEP))


def _power_mean(a: np.ndarray, b: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """The mean over [t0, t1] of a rate that is a at t0 and b at t1 and grows as a power of t
    (t counted from where the groove ball became loaded: its side load grows linearly from
    zero there, the law's removal as a power of the load), elementwise; the log-linear mean
    (b - a) / ln(b / a) where t0 is not positive, a where a and b are equal or not positive."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    out = a.copy()
    ok = (a > 0) & (b > 0) & (np.abs(b - a) > 1e-12 * np.maximum(a, b))
    if not ok.any():
        return out
    ratio = np.log(b[ok] / a[ok])
    if t0 > 0 and t1 > t0:
        p = ratio / math.log(t1 / t0)
        out[ok] = (b[ok] * t1 - a[ok] * t0) / ((p + 1.0) * (t1 - t0))
    else:
        out[ok] = (b[ok] - a[ok]) / ratio
    return out


def _drift(recent: list[np.ndarray]) -> float:
    """The passes over which the rates of the last steps (their slope from the first to the
    last, docs/model.md 17.2) would move by STEADY_TOL of their mean: a jump holds them."""
    rows = np.array(recent)
    span = rows[-1, 0] - rows[0, 0]
    rates = rows[:, 1:-3]
    slope = np.abs(rates[-1] - rates[0]) / span if span > 0 else np.zeros(rates.shape[1])
    mean = np.abs(rates.mean(axis=0))
    moving = slope > 0
    if not moving.any():
        return math.inf
    return float(np.min(STEADY_TOL * mean[moving] / slope[moving]))


def _below_zero(m0: float, m1: float, dn: float) -> float:
    """The passes of ``dn`` in which a margin linear from m0 to m1 is at or below zero."""
    if m0 > 0 and m1 > 0:
        return 0.0
    if m0 <= 0 and m1 <= 0:
        return dn
    zero = m0 / (m0 - m1)  # the crossing's fraction of the interval
    return dn * (1.0 - zero) if m0 > 0 else dn * zero


def batch(field: Any, durations: Sequence[float]) -> list[WearResult]:
    """The results of one force field at several durations: one march (docs/model.md 17) with
    ``[model] geometry_evolution``, else the fixed geometry's per duration."""
    if field.params.numerics.geometry_evolution and field.outcome is None:
        return march(field, durations)
    return [field.wear(t) for t in durations]


__all__ = [
    "EvolutionError",
    "Snapshot",
    "batch",
    "fixed_outputs",
    "fixed_wear",
    "march",
    "quasi_static_contact",
    "ring_hardness",
    "shakedown_limit",
]
