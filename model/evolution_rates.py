"""The march's rates (docs/model.md 17.2, step 3): any damage law's removal against the passes,
the ring's hardness and shakedown limit (16.1, 17.2 step 1), the end edges' quasi-static contact
tabulated over the fillet radius, the raceway's and the side edges' columns for the worn
equilibrium, and that equilibrium (17.2 step 2: the worn raceway's depth under each ball position
as an extra clearance) (``model.evolution``)."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from groovewear.model import damage

#: Shakedown limits of the peak pressure over the hardness (Johnson ch. 9, docs/model.md 17.2):
#: a point contact (b/a = 1) and a line contact (b/a -> 0), linear in b/a between.
SHAKEDOWN_POINT = 0.9
SHAKEDOWN_LINE = 0.77
#: An end edge has blended into the raceway (docs/model.md 17.2, step 1) at the radius where
#: its elastic peak pressure is within this factor of a flat edge's (r -> inf).
BLEND = 1.1


@dataclass
class _Context:
    """What the end-edge table and the side edges' columns need of the march (``_March``)."""

    params: Any
    geo: Any
    geom: Any
    step: float
    positions: np.ndarray
    end_load0: tuple[float, float]


# ---------------------------------------------------------------------------------------------
# the law's removal as a function of the passes, for any law


@dataclass
class _Curve:
    """A law's removal of some columns against the passes N, piecewise linear between the
    tabulated N (exact for a law linear in N: two nodes)."""

    N: np.ndarray
    values: np.ndarray  # (len(N), k)

    def __post_init__(self) -> None:
        self._memo: dict[float, np.ndarray] = {}
        self._col_memo: dict[tuple[float, int], float] = {}
        self._rows: list | None = None
        self._slope_rows: list = []
        self._nodes = [float(v) for v in self.N]
        self._slopes = [
            (self.values[i + 1] - self.values[i]) / (self.N[i + 1] - self.N[i])
            for i in range(self.N.size - 1)
        ]

    def at(self, n: float) -> np.ndarray:
        """The removal after n passes (do not modify the array: the last four are kept)."""
        memo = self._memo
        if n in memo:
            return memo[n]
        value = self._at(n)
        if len(memo) >= 4:
            memo.pop(next(iter(memo)))
        memo[n] = value
        return value

    def _at(self, n: float) -> np.ndarray:
        N = self._nodes
        if n <= N[0]:
            return self.values[0]
        if n >= N[-1]:
            return self.values[-1] + self._slopes[-1] * (n - N[-1])
        i = bisect.bisect_right(N, n) - 1
        t = (n - N[i]) / (N[i + 1] - N[i])
        return self.values[i] + t * (self.values[i + 1] - self.values[i])

    def rate(self, n: float) -> np.ndarray:
        """d values / dN on the segment holding n (per pass)."""
        i = min(max(bisect.bisect_right(self._nodes, n) - 1, 0), len(self._nodes) - 2)
        return self._slopes[i]

    def col(self, n: float, c: int) -> float:
        """``float(self.at(n)[c])`` for one column, in scalars (the same operations, so the
        same value, without the whole row)."""
        key = (n, c)
        got = self._col_memo.get(key)
        if got is not None:
            return got
        self._as_lists()
        N, rows = self._nodes, self._rows
        if n <= N[0]:
            value = rows[0][c]
        elif n >= N[-1]:
            value = rows[-1][c] + self._slope_rows[-1][c] * (n - N[-1])
        else:
            i = bisect.bisect_right(N, n) - 1
            t = (n - N[i]) / (N[i + 1] - N[i])
            value = rows[i][c] + t * (rows[i + 1][c] - rows[i][c])
        if len(self._col_memo) >= 64:
            self._col_memo.clear()
        self._col_memo[key] = value
        return value

    def _as_lists(self) -> None:
        """The values and the slopes as lists of floats, once (the scalar look-ups')."""
        if self._rows is None:
            self._rows = self.values.tolist()
            self._slope_rows = [s.tolist() for s in self._slopes]

    def rate_col(self, n: float, c: int) -> float:
        """``float(self.rate(n)[c])``."""
        self._as_lists()
        i = min(max(bisect.bisect_right(self._nodes, n) - 1, 0), len(self._nodes) - 2)
        return self._slope_rows[i][c]


def _law_values(ff: Any, cols: damage.SurfaceColumns, cycles: float, n_groups: int) -> np.ndarray:
    """(parts by group, impact entry, impact exit, deepest column's layers) of the configured
    law on ``cols`` after ``cycles`` passes; ``cols.part`` holds group indices 0..n_groups-1
    (the law's per-part sum is as long as a bincount over them, ``damage._Powered``)."""
    removal = damage.removal(replace(ff, surface=cols), cycles, ff.params.numerics)
    parts = np.zeros(max(n_groups, len(damage.PARTS)))
    got = np.asarray(removal.parts, float)
    if got.size < n_groups:  # a law that sums only the named parts: one group at a time
        for g in range(n_groups):
            sel = cols.part == g
            one = damage.SurfaceColumns(
                cols.force[sel],
                cols.weight[sel],
                np.zeros(int(sel.sum()), np.int64),
                cols.impact_energy,
            )
            parts[g] = damage.removal(replace(ff, surface=one), cycles, ff.params.numerics).parts[0]
    else:
        parts[: got.size] = got
    return np.concatenate(
        [parts[:n_groups], np.asarray(removal.impact, float), [float(removal.deepest)]]
    )


def _curve(ff: Any, cols: damage.SurfaceColumns, n_max: float, n_groups: int) -> _Curve:
    """The law's removal of ``cols`` from N = 0 to ``n_max``: nodes 0, 1, n_max when the law is
    linear in N (checked: the removal at n_max is n_max times that at 1), else 48 log-spaced."""
    n_max = max(float(n_max), 4.0)
    full = _law_values(ff, cols, n_max, n_groups)
    one = _law_values(ff, cols, 1.0, n_groups)
    scale = max(float(np.abs(full).max()), 1e-300)
    linear = bool(np.all(np.abs(full - n_max * one) <= 1e-9 * scale))
    if linear:
        return _Curve(np.array([0.0, 1.0, n_max]), np.stack([np.zeros_like(one), one, full]))
    nodes = np.concatenate([[0.0], np.geomspace(1.0, n_max, 48)])
    values = [np.zeros_like(one)] + [_law_values(ff, cols, n, n_groups) for n in nodes[1:]]
    return _Curve(nodes, np.stack(values))


# ---------------------------------------------------------------------------------------------
# materials (docs/model.md 16.1, read defensively)


def ring_hardness(params: Any) -> float:
    """The ring's hardness H [Pa]: ``Material.hardness`` (docs/model.md 16.1)."""
    return float(params.ring.hardness)


def shakedown_limit(H: float, aspect: float) -> float:
    """Shakedown limit of the peak pressure [Pa]: 0.9 H for a point contact (b/a = 1), 0.77 H
    for a line contact (b/a -> 0), linear in b/a between (docs/model.md 17.2, Johnson ch. 9)."""
    a = min(max(aspect, 0.0), 1.0)
    return H * (SHAKEDOWN_LINE + (SHAKEDOWN_POINT - SHAKEDOWN_LINE) * a)


# ---------------------------------------------------------------------------------------------
# end-edge tables over the fillet radius


def quasi_static_contact(params: Any, load: float, H: float) -> tuple[float, float, float, float]:
    """(semi_x, semi_y, p0, cap) of the quasi-static end-edge contact of a fillet of radius
    ``params.groove.edge_radius`` under ``load`` (docs/model.md 6, 16.2): the Hertz ellipse of
    ``groove.end_edge_shape`` capped at a = w/2 with p0 raised to carry the load, truncated at H
    (the capped semi-axis stays, the other grows by lambda^2): ``ends.capped_contact``, the
    arithmetic of ``ends.end_edges``'s quasi-static contact."""
    return _contact_at(params, params.groove.edge_radius, load, H)


def _contact_at(params: Any, r: float, load: float, H: float) -> tuple[float, float, float, float]:
    """:func:`quasi_static_contact` of a fillet of radius ``r``: ``groove.end_edge_shape``'s
    curvatures (1/R, 1/R, 1/r, -1/r_o) straight to ``hertz.contact_shape`` (cached), without a
    copy of the parameters per radius (the same shape, the same arithmetic)."""
    from groovewear.model.ends import capped_contact
    from groovewear.model.hertz import contact_shape

    b = params.bearing
    R = b.ball_diameter / 2.0
    shape = contact_shape(1 / R, 1 / R, 1.0 / r, -1.0 / b.outer_curvature, params.ball, params.ring)
    a_e, b_e = (float(v) for v in shape.semi_axes(max(load, 0.0)))
    return capped_contact(a_e, b_e, load, params.groove.width, H)


class _EndTable:
    """The end edges' quasi-static contacts for fillet radii r_e 2^(k/2) up to r_max (where an
    end edge has blended into the raceway, :data:`BLEND`), computed when first needed: the
    contact of :func:`quasi_static_contact` moved along ``ends.contact_path`` over the lattice
    alignments, its layer-1 peak forces from ``envelopes.contact_envelopes`` (section 8) and
    the law's removal of those columns against N. Radius r_e is the force field's own columns."""

    def __init__(self, ff: Any, ctx: _Context, n_max: float, H: float):
        params = ctx.params
        self.ff, self.ctx, self.n_max, self.H = ff, ctx, n_max, H
        r_e = params.groove.edge_radius
        P = max(ctx.end_load0)

        def p0_end(r: float) -> float:
            return _contact_at(params, r, P, math.inf)[2]

        flat = p0_end(1.0)
        r_max = r_e
        if p0_end(r_e) > BLEND * flat:
            lo, hi = r_e, r_e * 2.0
            while p0_end(hi) > BLEND * flat and hi < 1.0:
                lo, hi = hi, hi * 2.0
            for _ in range(30):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if p0_end(mid) > BLEND * flat else (lo, mid)
            r_max = hi
        radii = [r_e]
        while radii[-1] * math.sqrt(2.0) < r_max * 0.999:
            radii.append(radii[-1] * math.sqrt(2.0))
        if r_max > radii[-1] * 1.0001:
            radii.append(r_max)
        self.radius = np.array(radii)
        self.log_r = np.log(self.radius)
        self._log_r = [float(v) for v in self.log_r]
        self._r_lo, self._r_hi = float(self.radius[0]), float(self.radius[-1])
        self.r_max = float(radii[-1])
        # elastic peak pressure and aspect of every tabulated radius (cheap: Hertz only)
        self.p0 = np.zeros((2, self.radius.size))
        self.aspect = np.zeros((2, self.radius.size))
        self.semi_x = np.zeros((2, self.radius.size))
        for k, r in enumerate(radii):
            for j in range(2):
                sx, sy, p0, _ = _contact_at(params, r, ctx.end_load0[j], math.inf)
                self.p0[j, k], self.aspect[j, k], self.semi_x[j, k] = p0, sy / sx, sx
        self._curves: dict[int, list[_Curve]] = {}
        self._p0_rows = self.p0.tolist()
        self._weights: dict[float, tuple[int, float]] = {}
        self._p0_segments: dict[tuple[int, int], tuple] = {}

    def curves(self, k: int) -> list[_Curve]:
        """The law's quasi-static removal of each end's columns at radius k against N."""
        if k not in self._curves:
            ff = self.ff
            if k == 0:
                cols = _fixed_end_columns(ff)
            else:
                cols = self._columns(float(self.radius[k]))
            self._curves[k] = [_curve(ff, c, self.n_max, 1) for c in cols]
        return self._curves[k]

    def _columns(self, r: float) -> list[damage.SurfaceColumns]:
        from groovewear.model.ends import contact_path
        from groovewear.model.envelopes import contact_envelopes

        ctx = self.ctx
        pr = ctx.params.with_(groove={"edge_radius": r})
        path = contact_path(pr, ctx.geo.drop, ctx.step)
        align = ctx.positions
        n = align.size
        out: list[damage.SurfaceColumns] = []
        done: dict[tuple, damage.SurfaceColumns] = {}
        for j in range(2):
            contact = _contact_at(ctx.params, r, ctx.end_load0[j], self.H)
            if contact in done:
                out.append(done[contact])
                continue
            sx, sy, p0, cap = contact
            if p0 <= 0:
                cols = damage.SurfaceColumns(
                    np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros(2)
                )
            else:
                kwargs = {"cap": np.full(n, min(cap, 1.0))} if math.isfinite(self.H) else {}
                env, _, _ = contact_envelopes(
                    np.full(n, sx),
                    np.full(n, sy),
                    np.full(n, p0),
                    align[:, None] + path[None, :],
                    None,
                    ctx.geom,
                    1,
                    reduce_cols=False,
                    **kwargs,
                )
                force = env[:, 0, 0].ravel()
                keep = force > 0
                m = int(keep.sum())
                cols = damage.SurfaceColumns(
                    force[keep], np.full(m, 1.0 / n), np.zeros(m, np.int64), np.zeros(2)
                )
            done[contact] = cols
            out.append(cols)
        return out

    def weights(self, r: float) -> tuple[int, float]:
        """Bracketing index and weight in log r."""
        got = self._weights.get(r)
        if got is not None:  # a step asks for the same radius several times
            return got
        lr = self._log_r
        if len(lr) == 1:
            return 0, 0.0
        x = math.log(min(max(r, self._r_lo), self._r_hi))
        i = min(max(bisect.bisect_right(lr, x) - 1, 0), len(lr) - 2)
        got = i, (x - lr[i]) / (lr[i + 1] - lr[i])
        if len(self._weights) >= 16:
            self._weights.clear()
        self._weights[r] = got
        return got

    def log_interp(self, arr: np.ndarray, r: float) -> float:
        i, t = self.weights(r)
        if arr.size == 1:
            return float(arr[0])
        lo, hi = float(arr[i]), float(arr[i + 1])
        if lo > 0 and hi > 0:
            return math.exp((1 - t) * math.log(lo) + t * math.log(hi))
        return (1 - t) * lo + t * hi

    def removal(self, end: int, r: float, n0: float, n1: float) -> float:
        """The quasi-static removal of an end edge of radius r between N = n0 and n1, log-log
        interpolated between the tabulated radii."""
        i, t = self.weights(r)
        if t >= 1.0:  # on the next tabulated radius (r_max, where a blended edge is pinned)
            i, t = i + 1, 0.0
        lo = self.curves(i)[end]
        inc_lo = lo.col(n1, 0) - lo.col(n0, 0)
        if t <= 0.0:
            return inc_lo
        hi = self.curves(i + 1)[end]
        inc_hi = hi.col(n1, 0) - hi.col(n0, 0)
        if inc_lo > 0 and inc_hi > 0:
            return math.exp((1 - t) * math.log(inc_lo) + t * math.log(inc_hi))
        return (1 - t) * inc_lo + t * inc_hi

    def rate(self, end: int, r: float, n: float) -> float:
        """Per pass, the larger of the two bracketing radii's (for the step control)."""
        i, t = self.weights(r)
        if t >= 1.0:
            i, t = i + 1, 0.0
        rate = self.curves(i)[end].rate_col(n, 0)
        if t > 0.0:
            rate = max(rate, self.curves(i + 1)[end].rate_col(n, 0))
        return rate

    def radius_at_p0(self, end: int, limit: float) -> float:
        """The radius at which the elastic peak pressure falls to ``limit`` (log-log
        interpolation; r_max if no tabulated radius gets there)."""
        p = self._p0_rows[end]
        if p[0] <= limit:
            return float(self.radius[0])
        if p[-1] > limit:
            return self.r_max
        k = next(i for i, v in enumerate(p) if v <= limit)
        key = (end, k)
        if key not in self._p0_segments:  # the bracket's logs, once per bracket
            self._p0_segments[key] = (
                self.log_r[k - 1 : k + 1],
                np.log(self.p0[end][k - 1 : k + 1]),
            )
        lr, lp = self._p0_segments[key]
        return float(np.exp(lr[0] + (math.log(limit) - lp[0]) * (lr[1] - lr[0]) / (lp[1] - lp[0])))


def _fixed_end_columns(ff: Any) -> list[damage.SurfaceColumns]:
    """The force field's own end-edge columns (its fillet of radius r_e), group 0."""
    cols = ff.surface
    return [_subset(cols, cols.part == damage.PARTS.index(name), 0) for name in ("entry", "exit")]


def _subset(cols: damage.SurfaceColumns, sel: np.ndarray, part: Any) -> damage.SurfaceColumns:
    part = np.broadcast_to(np.asarray(part, np.int64), (int(sel.sum()),)).copy()
    return damage.SurfaceColumns(cols.force[sel], cols.weight[sel], part, np.zeros(2))


def raceway_groups(state: Any) -> tuple:
    """Raceway columns grouped by representative contact (an azimuth sample and its mirror
    images) with their rows' layer-1 peak forces (``envelopes.surface_rows``), for the worn
    depth under each raceway ball position."""
    from groovewear.model.envelopes import surface_rows

    ff = state.ff
    race_set = ff.envelopes.raceway
    dist = state.loads.distribution
    psi = dist.psi.ravel()
    inside = dist.inside.ravel()
    P = _outer_loads(dist, state.kin)
    race = (~inside) & (P > 0)
    index = np.nonzero(race)[0]
    n = race_set.semi_x.size
    if n == 0:
        return index, psi[race], None, None, None, 0
    reps = race_set.order
    rows = surface_rows(
        race_set.semi_x[reps],
        race_set.semi_y[reps],
        race_set.p0[reps],
        race_set.args[0],
        race_set.args[1],
        race_set.args[2],
        race_set.frame,
        cap=race_set.cap[reps],
    )
    rank = np.full(n, -1)
    rank[reps] = np.arange(reps.size)
    group = np.repeat(np.arange(reps.size), rows.shape[1])
    force = rows.ravel()
    keep = force > 0
    cols = damage.SurfaceColumns(
        force[keep], np.ones(int(keep.sum())), group[keep].astype(np.int64), np.zeros(2)
    )
    curve = _curve(ff, cols, state.n_max, reps.size)
    loaded_rows = np.maximum((rows > 0).sum(axis=1), 1).astype(float)
    return index, psi[race], rank[race_set.rep_of], curve, loaded_rows, reps.size


def raceway_depth(state: Any, n: float) -> tuple[np.ndarray, np.ndarray]:
    """(flat indices of the raceway ball positions, the worn depth under each after n
    passes): the mean removal over the contact's loaded rows (a rigid ball on an elastic
    foundation moves by the area mean of a small change of the gap) [m]."""
    if state.race_groups is None:
        state.race_groups = raceway_groups(state)
    index, _, group, curve, rows, k = state.race_groups
    if curve is None:
        return index, np.zeros(index.size)
    per_group = curve.at(n)[:k] / rows
    return index, per_group[group] * state.h


def raceway_at_ends(state: Any, n: float) -> float:
    """The raceway's worn depth after n passes under the ball positions nearest the two
    ends' azimuths, the larger [m] (from the raceway's curve, no equilibrium)."""
    if n <= 0:
        return 0.0
    if state.race_groups is None:
        state.race_groups = raceway_groups(state)
    index, _, group, curve, rows, _ = state.race_groups
    if not index.size or curve is None:
        return 0.0
    # raceway_depth's value at those two positions alone (the same arithmetic, per column)
    return float(
        max(
            curve.col(n, int(group[i])) / float(rows[group[i]]) * state.h for i in _near_ends(state)
        )
    )


def _near_ends(state: Any) -> list[int]:
    """The raceway ball positions (indices into ``raceway_groups``' positions) nearest the two
    ends' azimuths, found once per march."""
    if not hasattr(state, "_near_ends"):
        psi_r = state.race_groups[1]
        state._near_ends = [
            int(np.argmin(np.abs((psi_r - p + math.pi) % (2 * math.pi) - math.pi)))
            for p in state.azimuths
        ]
    return state._near_ends


def equilibrium(state: Any, n: float, drop: float) -> tuple[float, tuple, float]:
    """(margin, end loads, raceway depth at the ends) after n passes with the groove's drop
    ``drop``: the ball-set equilibrium (docs/model.md 3, 17.2 step 2) with the worn raceway under every
    raceway ball position as an extra clearance."""
    from groovewear.model.loads import load_distribution

    params = state.params
    b, g = params.bearing, params.groove
    shape = state.loads.distribution.psi.shape
    worn = np.zeros(state.loads.distribution.psi.size)
    at_ends = [0.0, 0.0]
    if n > 0:
        index, u = raceway_depth(state, n)
        worn[index] = u
        if u.size:
            at_ends = [float(u[i]) for i in _near_ends(state)]
    dist = load_distribution(
        params.operating.radial_load,
        b.balls,
        state.loads.K_n,
        b.contact_angle,
        b.clearance,
        g.center,
        g.span,
        drop,
        params.numerics.cage_steps,
        worn=worn.reshape(shape),
    )
    # wear._clearance_margin's arithmetic (not imported: wear imports the march), on the
    # distribution's own cos(psi), not computed again at every solve
    if dist.inside.any():
        approach = dist.delta_r[:, None] * dist.cos_psi - b.clearance / 2.0
        margin = float(drop - approach[dist.inside].max())
    else:
        margin = math.inf
    clearances = [b.clearance + 2.0 * u for u in at_ends]
    loads = end_loads(state.kin, dist, state.loads.K_n, state.azimuths, clearances)
    state.last_dist = dist
    return margin, loads, max(at_ends)


def end_loads(
    kin: Any, dist: Any, K_n: float, azimuths: tuple, clearances: Sequence[float]
) -> tuple[float, ...]:
    """The outer load of a ball standing on the raceway at each end's azimuth on ``dist``
    (``loads.raceway_load_at``, the largest over the cage angles, with the raceway's clearance
    there) plus its centrifugal force and weight: ``ends.end_edges``'s quasi-static end load
    (docs/model.md 6), on the worn raceway with the larger clearances (17.2, step 2)."""
    from groovewear.model.loads import raceway_load_at

    return tuple(
        raceway_load_at(p, dist, K_n, c) + kin.centrifugal_force + kin.weight * math.cos(p)
        for p, c in zip(azimuths, clearances, strict=True)
    )


def _outer_loads(dist: Any, kin: Any) -> np.ndarray:
    """The outer contact load of every ball position of ``dist`` (flat), A(16), A(17): the
    raceway load plus the centrifugal force (groove balls orbit at omega_cg) and the weight,
    as in ``wear.force_field``."""
    return (
        dist.Q.ravel()
        + np.where(dist.inside.ravel(), kin.centrifugal_force_groove, kin.centrifugal_force)
        + kin.weight * dist.cos_psi.ravel()
    )


def side_columns(state: Any, dist: Any) -> damage.SurfaceColumns:
    """The side edges' surface columns (groups 0: loaded, 1: other) on a ball-set load
    distribution ``dist``: the contacts of docs/model.md 5 (``groove.edge_forces``,
    ``groove.side_edge_shape``, truncated at H as in 16.2) and their rows' layer-1 peak
    forces (``envelopes.surface_rows``), each row of an azimuth sample standing for
    (arc length / d) particles: the arithmetic of ``wear.force_field``'s side edges, for a
    groove ball the worn raceway has loaded (17.2, step 5)."""
    from groovewear.model.envelopes import patch_for, surface_rows
    from groovewear.model.groove import edge_forces, side_edge_shape
    from groovewear.model.hertz import truncations

    params, kin, geom = state.params, state.kin, state.geom
    b = params.bearing
    inside = dist.inside.ravel()
    P = _outer_loads(dist, kin)
    groove_pos = inside & (P > 0)
    N1, N2 = edge_forces(P[groove_pos], state.geo.edge_angle, b.contact_angle)
    N = np.concatenate([N1, N2])
    group = np.concatenate([np.zeros(N1.size, np.int64), np.ones(N2.size, np.int64)])
    keep = N > 0
    N, group = N[keep], group[keep]
    if N.size == 0:
        return damage.SurfaceColumns(np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros(2))
    shape = side_edge_shape(params)
    a, bb = shape.semi_axes(N)
    p0 = shape.peak_pressure(N)
    cap, lam = truncations(p0, state.H)
    sx, sy = (bb, a) if shape.major_along_rolling else (a, bb)
    sx, sy = sx * lam, sy * lam
    state.side_across = max(state.side_across, float(sx.max()))
    positions = state.ctx.positions
    frame = patch_for(sx, sy, positions, geom, params.numerics.layers)
    kwargs = {"cap": cap} if math.isfinite(state.H) else {}
    rows = surface_rows(sx, sy, p0, positions, None, geom, frame, **kwargs)
    d_psi = 2.0 * math.pi / (b.balls * params.numerics.cage_steps)
    weight_each = (b.pitch_diameter / 2.0 + state.R) * d_psi / geom.d
    force = rows.ravel()
    part = np.repeat(group, rows.shape[1])
    keep = force > 0
    return damage.SurfaceColumns(
        force[keep], np.full(int(keep.sum()), weight_each), part[keep], np.zeros(2)
    )


__all__ = [
    "BLEND",
    "SHAKEDOWN_LINE",
    "SHAKEDOWN_POINT",
    "end_loads",
    "equilibrium",
    "quasi_static_contact",
    "raceway_at_ends",
    "raceway_depth",
    "raceway_groups",
    "ring_hardness",
    "shakedown_limit",
    "side_columns",
]
