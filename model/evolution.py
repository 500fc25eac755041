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
  geometry, the update of the profiles, and the groove's life;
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
from dataclasses import dataclass, replace
from typing import Any

import numba as nb
import numpy as np

from groovewear.model import damage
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
#: Shakedown limits of the peak pressure over the hardness (Johnson ch. 9, docs/model.md 17.2):
#: a point contact (b/a = 1) and a line contact (b/a -> 0), linear in b/a between.
SHAKEDOWN_POINT = 0.9
SHAKEDOWN_LINE = 0.77
#: An end edge has blended into the raceway (docs/model.md 17.2, step 1) at the radius where
#: its elastic peak pressure is within this factor of a flat edge's (r -> inf).
BLEND = 1.1
#: A removal is spread over its contact's footprint along the profile in proportion to the
#: foundation pressure to this power (docs/model.md 17.2, step 4: Archard's wear goes as the
#: pressure; the law's force exponent, 3 to 9, would pile each step's removal into one grid
#: point of a 5 um grid, a twentieth of a particle, and make the front's shape depend on the
#: step).
SPREAD_EXPONENT = 1.0
#: The run-in rounds an end edge again once its equivalent radius has fallen below the shakedown
#: radius by this factor (wear sharpens it a little every step).
RUN_IN_HYSTERESIS = 1.02
#: A loaded groove ball's side-edge columns are rebuilt when the margin has moved by this [m].
SIDE_REBUILD = 0.5e-6
#: Ball positions over an end edge's window at which the foundation contact is solved.
POSITIONS = 24
#: Depth below the raceway that marks a worn or rounded end edge for the recession [m].
RECESSION_DEPTH = 1e-6
#: Vickers hardness of the presets where the material carries none (before docs/model.md 16).
_FALLBACK_HV = {"steel-45": 200.0, "bearing-steel": 750.0, "si3n4": 1500.0}
_HV_TO_PA = 9.807e6


class EvolutionError(ValueError):
    """A point the march cannot run (a law that does not act on surface columns)."""


# ---------------------------------------------------------------------------------------------
# the law's removal as a function of the passes, for any law


@dataclass
class _Curve:
    """A law's removal of some columns against the passes N, piecewise linear between the
    tabulated N (exact for a law linear in N: two nodes)."""

    N: np.ndarray
    values: np.ndarray  # (len(N), k)

    def at(self, n: float) -> np.ndarray:
        N = self.N
        if n <= N[0]:
            return self.values[0]
        if n >= N[-1]:
            slope = (self.values[-1] - self.values[-2]) / (N[-1] - N[-2])
            return self.values[-1] + slope * (n - N[-1])
        i = int(np.searchsorted(N, n, side="right")) - 1
        t = (n - N[i]) / (N[i + 1] - N[i])
        return self.values[i] + t * (self.values[i + 1] - self.values[i])

    def rate(self, n: float) -> np.ndarray:
        """d values / dN on the segment holding n (per pass)."""
        N = self.N
        i = int(np.clip(np.searchsorted(N, n, side="right") - 1, 0, N.size - 2))
        return (self.values[i + 1] - self.values[i]) / (N[i + 1] - N[i])


def _law_values(ff: Any, cols: damage.SurfaceColumns, cycles: float, n_groups: int) -> np.ndarray:
    """(parts by group, impact entry, impact exit, deepest column's layers) of the configured
    law on ``cols`` after
    ``cycles`` passes; ``cols.part`` holds group indices 0..n_groups-1 (the law's per-part sum
    is a bincount over them)."""
    field_ = replace(ff, surface=cols)
    removal = damage.removal(field_, cycles, ff.params.numerics)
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
    """The ring's hardness H [Pa]: ``Material.hardness`` where the material has one, else its
    ``hardness_HV``, else the preset's handbook value (docs/model.md 16.1); inf if none."""
    ring = params.ring
    H = getattr(ring, "hardness", None)
    if H is not None:
        return float(H)
    HV = getattr(ring, "hardness_HV", None) or _FALLBACK_HV.get(ring.name)
    return _HV_TO_PA * float(HV) if HV is not None else math.inf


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
    (the capped semi-axis stays, the other grows by lambda^2). The same arithmetic as
    ``ends.end_edges``'s quasi-static contact."""
    from groovewear.model.groove import end_edge_shape

    shape = end_edge_shape(params)
    a_e, b_e = (float(v) for v in shape.semi_axes(max(load, 0.0)))
    a_cap = min(a_e, params.groove.width / 2.0)
    p0 = 3.0 * load / (2.0 * math.pi * a_cap * b_e) if load > 0 else 0.0
    if math.isfinite(H) and p0 > H:
        cap = H / p0
        lam = math.sqrt(2.0 / (3.0 * cap - cap**3))
    else:
        cap, lam = (H / p0 if p0 > 0 else math.inf), 1.0
    if a_cap < a_e:
        return a_cap, b_e * lam**2, p0, cap
    return a_cap * lam, b_e * lam, p0, cap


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
            return quasi_static_contact(params.with_(groove={"edge_radius": r}), P, math.inf)[2]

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
        self.r_max = float(radii[-1])
        # elastic peak pressure and aspect of every tabulated radius (cheap: Hertz only)
        self.p0 = np.zeros((2, self.radius.size))
        self.aspect = np.zeros((2, self.radius.size))
        self.semi_x = np.zeros((2, self.radius.size))
        for k, r in enumerate(radii):
            pr = params.with_(groove={"edge_radius": r})
            for j in range(2):
                sx, sy, p0, _ = quasi_static_contact(pr, ctx.end_load0[j], math.inf)
                self.p0[j, k], self.aspect[j, k], self.semi_x[j, k] = p0, sy / sx, sx
        self._curves: dict[int, list[_Curve]] = {}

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
            contact = quasi_static_contact(pr, ctx.end_load0[j], self.H)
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
        lr = self.log_r
        if lr.size == 1:
            return 0, 0.0
        x = math.log(min(max(r, self.radius[0]), self.radius[-1]))
        i = min(max(int(np.searchsorted(lr, x, side="right")) - 1, 0), lr.size - 2)
        return i, (x - lr[i]) / (lr[i + 1] - lr[i])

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
        lo = self.curves(i)[end]
        inc_lo = float(lo.at(n1)[0] - lo.at(n0)[0])
        if t <= 0.0:
            return inc_lo
        hi = self.curves(i + 1)[end]
        inc_hi = float(hi.at(n1)[0] - hi.at(n0)[0])
        if inc_lo > 0 and inc_hi > 0:
            return math.exp((1 - t) * math.log(inc_lo) + t * math.log(inc_hi))
        return (1 - t) * inc_lo + t * inc_hi

    def rate(self, end: int, r: float, n: float) -> float:
        """Per pass, the larger of the two bracketing radii's (for the step control)."""
        i, t = self.weights(r)
        rate = float(self.curves(i)[end].rate(n)[0])
        if t > 0.0:
            rate = max(rate, float(self.curves(i + 1)[end].rate(n)[0]))
        return rate

    def radius_at_p0(self, end: int, limit: float) -> float:
        """The radius at which the elastic peak pressure falls to ``limit`` (log-log
        interpolation; r_max if no tabulated radius gets there)."""
        p = self.p0[end]
        if p[0] <= limit:
            return float(self.radius[0])
        if p[-1] > limit:
            return self.r_max
        k = int(np.argmax(p <= limit))
        lr = self.log_r[k - 1 : k + 1]
        lp = np.log(p[k - 1 : k + 1])
        return float(np.exp(lr[0] + (math.log(limit) - lp[0]) * (lr[1] - lr[0]) / (lp[1] - lp[0])))


def _fixed_end_columns(ff: Any) -> list[damage.SurfaceColumns]:
    """The force field's own end-edge columns (its fillet of radius r_e), group 0."""
    cols = ff.surface
    out = []
    for name in ("entry", "exit"):
        sel = cols.part == damage.PARTS.index(name)
        out.append(
            damage.SurfaceColumns(
                cols.force[sel], cols.weight[sel], np.zeros(int(sel.sum()), np.int64), np.zeros(2)
            )
        )
    return out


# ---------------------------------------------------------------------------------------------
# contact on a worn profile (elastic foundation), compiled


@nb.njit(cache=True)
def _winkler_one(gaps: np.ndarray, load: float, k_dx: float) -> float:  # pragma: no cover
    """Penetration delta with k dx sum_i max(delta - gap_i, 0) = load [m]: Newton's method
    from above on that convex, piecewise linear function of delta, delta <- (load / (k dx) +
    sum_{gap_i < delta} gap_i) / #{gap_i < delta}, which falls monotonically to the exact root in
    a few passes (no sort)."""
    L = load / k_dx
    delta = gaps.min() + L  # all the load on the nearest point: an upper bound
    for _ in range(200):
        total = 0.0
        count = 0
        for g in gaps:
            if g < delta:
                total += g
                count += 1
        new = (L + total) / count
        if new >= delta * (1.0 - 1e-15):
            return new
        delta = new
    return delta


@nb.njit(cache=True)
def _profile_contacts(
    xs: np.ndarray,
    ss: np.ndarray,
    R: float,
    Z0: float,
    avail: float,
    K_n: float,
    body: float,
    impact_force: float,
    k_dx: float,
    exponent: float,
    positions: int,
    qs_out: np.ndarray,
    imp_out: np.ndarray,
) -> tuple:  # pragma: no cover - compiled
    """The ball rolling over a profile ss(xs) (heights above the raceway, x into the ring),
    coming from the groove with its centre at Z0 (docs/model.md 17.2, step 2). It first meets
    the profile at X_0 = min_i [x_i - sqrt(R^2 - (Z0 - s_i)^2)] (the impact); at ``positions``
    ball positions X from there to the window's end its centre height is Zc(X) = max(Z0,
    max_i s_i + sqrt(R^2 - (x_i - X)^2)) (it rests where the profile holds it up; no derivative
    of the grid). At each position resting on the end edge an elastic foundation under the ball
    carries the ball-set load at that descent d = R - Zc, K_n max(avail - d, 0)^(3/2) + body
    (docs/model.md 3: the ball's approach ``avail`` less its descent; penetration delta,
    pressure k (delta - gap)); at the first contact, the impact force. Fills ``qs_out`` and
    ``imp_out`` with the largest foundation pressure to ``exponent`` over the positions (the
    spread of the removals). Returns (the largest quasi-static delta, its support index, the
    largest delta of any contact)."""
    n = xs.size
    dx = xs[1] - xs[0]
    for i in range(n):
        qs_out[i] = 0.0
        imp_out[i] = 0.0
    x_first = 1e30
    for i in range(n):
        dz = Z0 - ss[i]
        if dz < R:
            xf = xs[i] - math.sqrt(R * R - dz * dz)
            if xf < x_first:
                x_first = xf
    if x_first > 1e29:
        return 0.0, 0, 0.0
    # a point farther from the ball's axis than sqrt(2 R relief) cannot hold it above Z0
    relief = max(ss.max() - (Z0 - R), 0.0) + 1e-9
    span = min(math.sqrt(2.0 * R * relief) + 2.0 * dx, R)
    step = max((xs[n - 1] - x_first) / max(positions - 1, 1), dx)
    gaps = np.empty(n)
    d_sharp = 0.0
    s_sharp = 0
    d_max = 0.0
    for k in range(positions):
        X = x_first + k * step
        if X > xs[n - 1]:
            break
        best = Z0
        arg = -1
        i0 = max(int((X - span - xs[0]) / dx), 0)
        for i in range(i0, n):
            d = xs[i] - X
            if d >= span:
                break
            if d > -span:
                z = ss[i] + math.sqrt(R * R - d * d)
                if z > best:
                    best = z
                    arg = i
        if k == 0:
            P = impact_force
        elif arg >= 0 and ss[arg] < -1e-12:
            P = K_n * max(avail - (R - best), 0.0) ** 1.5 + body
        else:
            continue
        if P <= 0:
            continue
        lo_i, hi_i = n, 0
        for i in range(i0, n):
            d = xs[i] - X
            if d >= span:
                break
            if d > -span:
                gaps[i] = max(best - math.sqrt(R * R - d * d) - ss[i], 0.0)
                lo_i = min(lo_i, i)
                hi_i = i + 1
        if hi_i <= lo_i:
            continue
        delta = _winkler_one(gaps[lo_i:hi_i], P, k_dx)
        d_max = max(d_max, delta)
        if k > 0 and delta > d_sharp:
            d_sharp = delta
            s_sharp = arg
        for i in range(lo_i, hi_i):
            p = delta - gaps[i]
            if p > 0:
                w = p**exponent
                if k == 0:
                    if w > imp_out[i]:
                        imp_out[i] = w
                elif w > qs_out[i]:
                    qs_out[i] = w
    return d_sharp, s_sharp, d_max


@nb.njit(cache=True)
def _open_profile(s: np.ndarray, dx: float, r: float, ne: int, wall: float) -> np.ndarray:
    """The profile s rounded by a disc of radius r (a morphological opening of the ring's
    material: every convex corner sharper than r becomes an arc of radius r; the arc is cut at
    ne grid steps, beyond which it lies deeper than the profile's relief); before the first
    point the height ``wall`` (the recess, or the profile's own first height inside the grid)."""  # pragma: no cover - compiled
    n = s.size
    arc = np.empty(2 * ne + 1)
    for k in range(-ne, ne + 1):
        arc[k + ne] = math.sqrt(max(r * r - (k * dx) ** 2, 0.0))
    centre = np.empty(n)
    for c in range(n):
        low = 1e30
        for k in range(-ne, ne + 1):
            i = c + k
            v = (s[i] if i < n else s[n - 1]) if i >= 0 else wall
            v -= arc[k + ne]
            if v < low:
                low = v
        centre[c] = low
    out = np.empty(n)
    for i in range(n):
        high = -1e30
        for k in range(-ne, ne + 1):
            c = i - k
            if c < 0 or c >= n:
                continue
            v = centre[c] + arc[k + ne]
            if v > high:
                high = v
        out[i] = min(high, s[i])
    return out


# ---------------------------------------------------------------------------------------------
# the march


@dataclass
class _Context:
    params: Any
    kin: Any
    geo: Any
    loads: Any
    outer: Any
    geom: Any
    step: float
    positions: np.ndarray
    end_load0: tuple[float, float]


@dataclass
class _End:
    """One end edge's state (docs/model.md 17.1): the profile along the groove's centreline."""

    x: np.ndarray
    s0: np.ndarray  # the new groove's profile (fillet, then raceway) [m]
    worn: np.ndarray  # removal depth u(x) [m]
    plastic: np.ndarray  # plastic run-in depth [m]
    width: float  # effective footprint width across, (pi / 2) a: volume = sum u dx width [m]
    lip: float = 0.0  # volume pushed into a lip by the run-in [m^3]
    radius: float = 0.0  # equivalent radius of the sharpest contact [m]
    reach: float = 0.0  # the deepest reach of the ball used so far [m]
    local_approach: float = 0.0  # the largest contact penetration so far [m]

    _surface: np.ndarray | None = None

    @property
    def surface(self) -> np.ndarray:
        """s0 - u - u_p, cached until :meth:`changed` (do not modify the array)."""
        if self._surface is None:
            self._surface = self.s0 - self.worn - self.plastic
        return self._surface

    def changed(self) -> None:
        """The removal or the run-in moved: the surface is computed again when next asked."""
        self._surface = None

    def extend(self, length: float) -> None:
        if self.x[-1] >= length:
            return
        dx = self.x[1] - self.x[0]
        k = int(math.ceil((length - self.x[-1]) / dx)) + 8
        extra = self.x[-1] + dx * np.arange(1, k + 1)
        z = np.zeros(k)
        self.x = np.concatenate([self.x, extra])
        self.s0 = np.concatenate([self.s0, z])
        self.worn = np.concatenate([self.worn, z])
        self.plastic = np.concatenate([self.plastic, z])
        self.changed()


@dataclass
class _Contact:
    lo: int  # window start on the grid
    qs_weight: np.ndarray  # spread of the quasi-static removal over the window
    impact_weight: np.ndarray  # spread of the impact removal
    delta: float  # the sharpest quasi-static contact's penetration [m]
    support: int  # its support point (grid index)
    approach: float  # the largest penetration of any contact [m]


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


def particle_kernel(k: int) -> np.ndarray:
    """The chord of a particle's section, sqrt(1 - (i / (k + 1))^2) for i = -k..k: a removal
    spread over one particle diameter (2 k + 1 grid points) with smooth edges."""
    i = np.arange(-k, k + 1, dtype=float)
    return np.sqrt(np.maximum(1.0 - (i / (k + 1.0)) ** 2, 0.0))


def _deposit(
    end: _End, lo: int, weights: np.ndarray, volume: float, floor: float, particle: float
) -> None:
    """Spread ``volume`` [m^3] over the window starting at ``lo`` in proportion to ``weights``
    averaged over one particle diameter (the lattice removes whole particles: no removal is
    narrower than a particle, docs/model.md 17.2 step 4), no point deeper than ``floor`` below
    the raceway (the ball's reach); what does not fit goes to the points with room, nearest the
    footprint first (the receding front)."""
    if volume <= 0 or weights.sum() <= 0:
        return
    dx = end.x[1] - end.x[0]
    k = max(int(round(particle / (2.0 * dx))), 0)
    if k:
        weights = np.convolve(weights, particle_kernel(k), mode="full")
        lo -= k
        if lo < 0:
            weights = weights[-lo:]
            lo = 0
        end.extend(end.x[0] + (lo + weights.size + 1) * dx)
    cell = dx * end.width
    n = weights.size
    room = np.maximum(end.surface[lo : lo + n] + floor, 0.0) * cell
    w = np.where(room > 0, weights, 0.0)
    left = volume
    for _ in range(6):
        total = float(w.sum())
        if total <= 0 or left <= volume * 1e-13:
            break
        put = np.minimum(left * w / total, room)
        end.worn[lo : lo + n] += put / cell
        end.changed()
        room -= put
        left -= float(put.sum())
        w = np.where(room > 0, w, 0.0)
    if left > volume * 1e-13:  # the rest into the front, beyond the footprint
        room_all = np.maximum(end.surface + floor, 0.0) * cell
        centre = lo + float(np.dot(np.arange(n), weights) / weights.sum())
        order = np.argsort(np.abs(np.arange(end.x.size) - centre), kind="stable")
        filled = np.cumsum(room_all[order])
        k = int(np.searchsorted(filled, left))
        take = order[: k + 1]
        put = room_all[take].copy()
        if k < take.size:
            put[-1] -= filled[min(k, filled.size - 1)] - left
        end.worn[take] += np.maximum(put, 0.0) / cell
        end.changed()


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
        from groovewear.model.loads import ball_set_loads, raceway_load_at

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
        end_load0 = tuple(
            raceway_load_at(p, dist, loads.K_n, b.clearance)
            + kin.centrifugal_force
            + kin.weight * math.cos(p)
            for p in self.azimuths
        )
        self.ctx = _Context(params, kin, geo, loads, loads.outer, geom, step, positions, end_load0)
        self.H = ring_hardness(params)
        self.exponent = SPREAD_EXPONENT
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
        self.dx = dx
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
        self.approach_end = [float(self.ctx.outer.approach(max(P, 0.0))) for P in end_load0]

    # -- contacts ----------------------------------------------------------------------------

    def _contacts(self, j: int, e: _End, drop: float) -> _Contact:
        """The ball's contacts with end j's profile (compiled, :func:`_profile_contacts`) on the
        window the ball can reach."""
        s = e.surface
        x = e.x
        dx = x[1] - x[0]
        reach = math.sqrt(2.0 * self.R * (drop + 5e-6))
        below = np.nonzero(s < -1e-9)[0]
        front = int(below[-1]) if below.size else 0
        # the window: from the last point out of the ball's reach from the groove (deeper than
        # its drop) to past the front
        deep = np.nonzero(s[: front + 1] <= -(drop + 0.5e-6))[0]
        lo = max(int(deep[-1]) - 2, 0) if deep.size else 0
        hi = front + int(math.ceil(1.2 * reach / dx)) + 4
        if hi > x.size:
            e.extend(x[-1] + (hi - x.size + 1) * dx + reach)
            s, x = e.surface, e.x
        xs = np.ascontiguousarray(x[lo:hi])
        ss = np.ascontiguousarray(s[lo:hi])
        qs = np.zeros(xs.size)
        imp = np.zeros(xs.size)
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
            self.exponent,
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
                    before = e.surface
                    dx = e.x[1] - e.x[0]
                    relief = float(before.max() - before.min())
                    ne = max(int(math.ceil(math.sqrt(2.0 * target * min(relief, floor)) / dx)), 1)
                    # the run-in acts at the sharpest contact: around its support point
                    lo = max(c.support - 2 * ne, 0)
                    hi = min(c.support + 2 * ne + 1, before.size)
                    seg = np.ascontiguousarray(before[lo:hi])
                    # before the segment, its own first height: the run-in rounds what the ball
                    # presses, not the recess wall's corner out of its reach
                    opened = _open_profile(seg, dx, target, ne, float(seg[0]))
                    after = before.copy()
                    # the ball reaches no deeper than its reach: material below is not touched
                    after[lo:hi] = np.maximum(opened, np.minimum(seg, -floor))
                    flow = np.maximum(before - after, 0.0)
                    e.plastic += flow
                    e.changed()
                    e.lip += float(flow.sum()) * dx * e.width
                    c = self._contacts(j, e, drop)
                    r = max(self._radius(j, c.delta), target)
        e.radius = r
        return c, r

    # -- raceway and the ball-set equilibrium ------------------------------------------------

    def _raceway_setup(self) -> tuple:
        """Raceway columns grouped by representative contact (an azimuth sample and its mirror
        images) with their rows' layer-1 peak forces (``envelopes.surface_rows``), for the worn
        depth under each raceway ball position."""
        from groovewear.model.envelopes import surface_rows

        ff = self.ff
        race_set = ff.envelopes.raceway
        dist = self.loads.distribution
        psi = dist.psi.ravel()
        inside = dist.inside.ravel()
        kin = self.kin
        P = (
            dist.Q.ravel()
            + np.where(inside, kin.centrifugal_force_groove, kin.centrifugal_force)
            + kin.weight * np.cos(psi)
        )
        race = (~inside) & (P > 0)
        index = np.nonzero(race)[0]
        n = race_set.semi_x.size
        if n == 0:
            return index, psi[race], None, None, None, 0
        reps = race_set.order
        kwargs = {"cap": race_set.cap[reps]} if hasattr(race_set, "cap") else {}
        rows = surface_rows(
            race_set.semi_x[reps],
            race_set.semi_y[reps],
            race_set.p0[reps],
            race_set.args[0],
            race_set.args[1],
            race_set.args[2],
            race_set.frame,
            **kwargs,
        )
        rep_of = np.arange(n)
        for r, others in race_set.copies.items():
            rep_of[np.asarray(others, dtype=np.int64)] = r
        rank = np.full(n, -1)
        rank[reps] = np.arange(reps.size)
        group = np.repeat(np.arange(reps.size), rows.shape[1])
        force = rows.ravel()
        keep = force > 0
        cols = damage.SurfaceColumns(
            force[keep], np.ones(int(keep.sum())), group[keep].astype(np.int64), np.zeros(2)
        )
        curve = _curve(ff, cols, self.n_max, reps.size)
        loaded_rows = np.maximum((rows > 0).sum(axis=1), 1).astype(float)
        return index, psi[race], rank[rep_of], curve, loaded_rows, reps.size

    def raceway_depth(self, n: float) -> tuple[np.ndarray, np.ndarray]:
        """(flat indices of the raceway ball positions, the worn depth under each after n
        passes): the mean removal over the contact's loaded rows (a rigid ball on an elastic
        foundation moves by the area mean of a small change of the gap) [m]."""
        if self.race_groups is None:
            self.race_groups = self._raceway_setup()
        index, _, group, curve, rows, k = self.race_groups
        if curve is None:
            return index, np.zeros(index.size)
        per_group = curve.at(n)[:k] / rows
        return index, per_group[group] * self.h

    def equilibrium(self, n: float, drop: float) -> tuple[float, tuple, float]:
        """(margin, end loads, raceway depth at the ends) after n passes with the groove's drop
        ``drop``: the ball-set equilibrium (docs/model.md 3) with the worn raceway under every
        raceway ball position as an extra clearance."""
        from groovewear.model.loads import load_distribution, raceway_load_at

        params = self.params
        b, g = params.bearing, params.groove
        shape = self.loads.distribution.psi.shape
        worn = np.zeros(self.loads.distribution.psi.size)
        at_ends = [0.0, 0.0]
        if n > 0:
            index, u = self.raceway_depth(n)
            worn[index] = u
            psi_r = self.race_groups[1]
            for j, p in enumerate(self.azimuths):
                if u.size:
                    near = int(np.argmin(np.abs((psi_r - p + math.pi) % (2 * math.pi) - math.pi)))
                    at_ends[j] = float(u[near])
        dist = load_distribution(
            params.operating.radial_load,
            b.balls,
            self.loads.K_n,
            b.contact_angle,
            b.clearance,
            g.center,
            g.span,
            drop,
            params.numerics.cage_steps,
            worn=worn.reshape(shape),
        )
        if dist.inside.any():
            approach = dist.delta_r[:, None] * np.cos(dist.psi) - b.clearance / 2.0
            margin = float(drop - approach[dist.inside].max())
        else:
            margin = math.inf
        loads = tuple(
            raceway_load_at(p, dist, self.loads.K_n, b.clearance + 2.0 * at_ends[j])
            + self.kin.centrifugal_force
            + self.kin.weight * math.cos(p)
            for j, p in enumerate(self.azimuths)
        )
        self.last_dist = dist
        return margin, loads, max(at_ends)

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
        margin, end_load, u_end = self.equilibrium(0.0, drop)
        self.margin0 = margin
        life = 0.0 if margin <= 0 else math.nan
        loaded = 0.0
        steps = 0
        solved = (0.0, 0.0, margin, drop)  # passes, raceway depth, margin, drop at the last solve
        margin_rate = 0.0
        side_area = self.side_area()
        per_joule = float(self.impact_curve.rate(0.0)[1])
        last_energy, last_dn = 0.0, 0.0
        side_margin = margin  # the margin the side edges' columns were built at
        ti = 0
        while ti < len(targets):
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
                    self.E0[0] * (drop / self.geo.drop),
                    self.E0[1] * self._pivot(r_eq[1], drop) / self._pivot(self.r_e, self.geo.drop),
                ]
            )
            if not self.landing:
                energy[0] = (
                    self.E0[0] * self._pivot(r_eq[0], drop) / self._pivot(self.r_e, self.geo.drop)
                )
            # -- step control: deepening per pass at the worst point, and the geometry's speed
            deepen = 0.0
            box = particle_kernel(max(int(round(self.geom.d / (2.0 * self.dx))), 0))
            box = box / box.sum()
            for j, (e, c) in enumerate(zip(self.ends, contacts, strict=True)):
                cell = (e.x[1] - e.x[0]) * e.width
                total = np.zeros(c.qs_weight.size + box.size - 1)
                wq = c.qs_weight.sum()
                if wq > 0:
                    rate = self.table.rate(j, r_eq[j], n) / wq
                    total += rate * np.convolve(c.qs_weight, box)
                wi = c.impact_weight.sum()
                if (j == 1 or not self.landing) and wi > 0:
                    rate = per_joule * energy[j] / wi
                    total += rate * np.convolve(c.impact_weight, box)
                deepen = max(deepen, float(total.max(initial=0.0)) * self.Vc / cell)
            race_rate = float(self.race_curve.rate(n)[-1]) * h
            side_rate = float(np.max(self.side_curve.rate(n)[:2])) * self.Vc / side_area
            limits = [targets[ti] - n]
            if deepen > 0:
                limits.append(self.tol * DEEPENING_FRACTION * h / deepen)
            speed = max(race_rate, side_rate, abs(margin_rate))
            if speed > 0:
                limits.append(self.tol * GEOMETRY_STEP / speed)
            # the exit's impact energy moves with the worn profile: no more than
            # ENERGY_STEP of itself per step (its rate from the last step)
            if steps > 0 and last_energy > 0:
                energy_rate = abs(energy[1] - last_energy) / last_energy / max(last_dn, 1e-9)
                if energy_rate > 0:
                    limits.append(self.tol * ENERGY_STEP / energy_rate)
            last_energy = float(energy[1])
            dn = max(min(limits), 1e-6)
            last_dn = dn
            n1 = min(n + dn, targets[ti])
            if targets[ti] - n1 <= 1e-9 * targets[ti]:
                n1 = targets[ti]
            # -- rates on this geometry and the update (17.2 steps 3, 4)
            parts[0] += float(self.race_curve.at(n1)[0] - self.race_curve.at(n)[0])
            inc = self.side_curve.at(n1)[:2] - self.side_curve.at(n)[:2]
            parts[1:3] += inc
            side_depth += inc * self.Vc / side_area
            side_volume += float(inc.sum()) * self.Vc
            joules = float(self.impact_curve.at(n1)[1] - self.impact_curve.at(n)[1])
            for j, (e, c) in enumerate(zip(self.ends, contacts, strict=True)):
                reach = floor[j] + c.approach
                e.reach = max(e.reach, reach)
                e.local_approach = max(e.local_approach, c.approach)
                qs = self.table.removal(j, r_eq[j], n, n1)
                imp = joules * energy[j]
                parts[3 + j] += qs
                impact[j] += imp
                _deposit(e, c.lo, c.qs_weight, qs * self.Vc, reach, self.geom.d)
                if j == 1 or not self.landing:
                    _deposit(e, c.lo, c.impact_weight, imp * self.Vc, reach, self.geom.d)
                else:
                    landing += imp
            if margin <= 0:
                loaded += (n1 - n) / f_p
            n = n1
            steps += 1
            history.append((n / f_p, float(parts.sum() + impact.sum())))
            # -- the geometry for the next step (17.2 step 2): drop, and the equilibrium when
            # the worn depths have moved by more than the step's tolerance
            drop = self.geo.drop + float(side_depth.mean())
            u_race = float(self.race_curve.at(n)[-1]) * h
            moved = max(abs(u_race - solved[1]), abs(drop - solved[3]))
            at_target = n >= targets[ti]
            if moved > self.tol * GEOMETRY_STEP or at_target:
                old_n, old_margin = solved[0], solved[2]
                margin, end_load, u_end = self.equilibrium(n, drop)
                if margin <= 0 < old_margin and math.isnan(life):
                    # the groove stopped unloading its ball since the last solve (linear)
                    life = (n - margin / (margin - old_margin) * (n - old_n)) / f_p
                margin_rate = (margin - old_margin) / (n - old_n) if n > old_n else 0.0
                solved = (n, u_race, margin, drop)
                loaded_now = margin <= 0
                if loaded_now != (side_margin <= 0) or (
                    loaded_now and abs(margin - side_margin) > SIDE_REBUILD
                ):
                    # the groove ball is loaded (or unloaded again), or its load has moved: its
                    # side edges carry it (17.2 step 5), rates from the law on their new columns
                    cols = self.side_columns(self.last_dist)
                    self.side_curve = _curve(self.ff, cols, self.n_max, 2)
                    side_area = self.side_area()
                    side_margin = margin
            if at_target:
                self._side_volume = side_volume
                self._history = np.array(history)
                snaps[outputs[ti]] = self._snapshot(
                    n,
                    parts,
                    impact,
                    side_depth,
                    landing,
                    drop,
                    margin,
                    life,
                    loaded,
                    steps,
                    end_load,
                    u_race,
                )
                ti += 1
        return snaps

    def side_columns(self, dist: Any) -> damage.SurfaceColumns:
        """The side edges' surface columns (groups 0: loaded, 1: other) on a ball-set load
        distribution ``dist``: the contacts of docs/model.md 5 (``groove.edge_forces``,
        ``groove.side_edge_shape``, truncated at H as in 16.2) and their rows' layer-1 peak
        forces (``envelopes.surface_rows``), each row of an azimuth sample standing for
        (arc length / d) particles: the arithmetic of ``wear.force_field``'s side edges, for a
        groove ball the worn raceway has loaded (17.2, step 5)."""
        from groovewear.model.envelopes import patch_for, surface_rows
        from groovewear.model.groove import edge_forces, side_edge_shape

        params, kin, geom = self.params, self.kin, self.geom
        b = params.bearing
        psi = dist.psi.ravel()
        inside = dist.inside.ravel()
        P = (
            dist.Q.ravel()
            + np.where(inside, kin.centrifugal_force_groove, kin.centrifugal_force)
            + kin.weight * np.cos(psi)
        )
        groove_pos = inside & (P > 0)
        N1, N2 = edge_forces(P[groove_pos], self.geo.edge_angle, b.contact_angle)
        N = np.concatenate([N1, N2])
        group = np.concatenate([np.zeros(N1.size, np.int64), np.ones(N2.size, np.int64)])
        keep = N > 0
        N, group = N[keep], group[keep]
        if N.size == 0:
            return damage.SurfaceColumns(
                np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros(2)
            )
        shape = side_edge_shape(params)
        a, bb = shape.semi_axes(N)
        p0 = shape.peak_pressure(N)
        cap = np.ones(N.size)
        lam = np.ones(N.size)
        if math.isfinite(self.H):
            over = p0 > self.H
            cap = np.where(over, self.H / np.where(p0 > 0, p0, 1.0), 1.0)
            lam = np.where(over, np.sqrt(2.0 / (3.0 * cap - cap**3)), 1.0)
        sx, sy = (bb, a) if shape.major_along_rolling else (a, bb)
        sx, sy = sx * lam, sy * lam
        self.side_across = max(self.side_across, float(sx.max()))
        positions = self.ctx.positions
        frame = patch_for(sx, sy, positions, geom, params.numerics.layers)
        kwargs = {"cap": cap} if math.isfinite(self.H) else {}
        rows = surface_rows(sx, sy, p0, positions, None, geom, frame, **kwargs)
        d_psi = 2.0 * math.pi / (b.balls * params.numerics.cage_steps)
        weight_each = (b.pitch_diameter / 2.0 + self.R) * d_psi / geom.d
        force = rows.ravel()
        part = np.repeat(group, rows.shape[1])
        keep = force > 0
        return damage.SurfaceColumns(
            force[keep], np.full(int(keep.sum()), weight_each), part[keep], np.zeros(2)
        )

    def _worn_geometry(self, snap: Snapshot) -> dict:
        return _worn_geometry_of(self, snap)

    def side_area(self) -> float:
        """The side edges' worn track: the groove's length times (pi / 2) the side contact's
        semi-axis across (one edge) [m^2]."""
        b, g = self.params.bearing, self.params.groove
        side = self.ff.envelopes.side
        across = float(np.max(side.semi_x)) if side.semi_x.size else self.geom.d / 2.0
        across = max(across, self.side_across)
        return g.span * (b.pitch_diameter / 2.0 + self.R) * math.pi / 2.0 * across

    def _snapshot(
        self,
        n,
        parts,
        impact,
        side_depth,
        landing,
        drop,
        margin,
        life,
        loaded,
        steps,
        end_load,
        u_race,
    ) -> Snapshot:
        ends = []
        for e in self.ends:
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
                    plastic=e.plastic.copy(),
                    reach=e.reach,
                    local_approach=e.local_approach,
                )
            )
        return Snapshot(
            cycles=n,
            parts=parts.copy(),
            impact=impact.copy(),
            ends=ends,
            side_depth=side_depth.copy(),
            side_volume=self._side_volume,
            landing=landing,
            drop=drop,
            margin=margin,
            life=life,
            loaded=loaded,
            steps=steps,
            end_load=end_load,
            raceway_depth=u_race,
            history=self._history,
        )

    # -- outputs -----------------------------------------------------------------------------

    def result(self, snap: Snapshot) -> WearResult:
        """The outputs of docs/model.md 17.3 at a snapshot: the wear outputs of section 12
        from the march (the depth including every marched removal), the force field's own
        outputs of the new groove, and the geometry's."""
        ff = self.ff
        num = ff.params.numerics
        n = snap.cycles
        duration = n / self.f_p
        m_p_mg = ff.particle_mass * 1e6
        h = self.h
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
            worn_area += float(np.asarray(rem.parts).sum()) / rem.mean_depth * self.geom.cell_area
        edges = np.arange(num.layers + 1) * h
        for e in snap.ends:
            u = e["worn"]
            dx = e["x"][1] - e["x"][0]
            # the profile in columns one particle long (the lattice's columns, section 11.1)
            k = max(int(round(self.geom.d / dx)), 1)
            cols_u = np.pad(u, (0, (-u.size) % k)).reshape(-1, k).mean(axis=1)
            deepest = max(deepest, float(u.max(initial=0.0)))
            worn_area += (
                float(np.count_nonzero(cols_u >= damage.WORN_LAYERS * h)) * k * dx * e["width"]
            )
            band = np.clip(u[:, None] - edges[None, :-1], 0.0, h)
            per_layer += band.sum(axis=0) * dx * e["width"] / self.Vc
        volume = (total - snap.landing) * self.Vc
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
        out["worn_geometry"] = self._worn_geometry(snap)
        # the force field's outputs (docs/model.md 12) are the new groove's (t = 0)
        fixed = fixed_wear(ff, duration)
        return replace(fixed, **{k: v for k, v in out.items() if hasattr(fixed, k)})


def _worn_geometry_of(state: _March, snap: Snapshot) -> dict:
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


def fixed_wear(ff: Any, duration: float) -> WearResult:
    """The fixed geometry's result (docs/model.md 11, 12) of a force field, whatever its
    ``geometry_evolution``."""
    num = ff.params.numerics
    if getattr(num, "geometry_evolution", False):
        ff = replace(ff, params=replace(ff.params, numerics=replace(num, geometry_evolution=False)))
    return ff.wear(duration)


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


def batch(field: Any, durations: Sequence[float]) -> list[WearResult]:
    """The results of one force field at several durations: one march (docs/model.md 17) with
    ``[model] geometry_evolution``, else the fixed geometry's per duration."""
    if getattr(field.params.numerics, "geometry_evolution", False) and field.outcome is None:
        return march(field, durations)
    return [field.wear(t) for t in durations]


def evolution_outputs(snap: Snapshot, duration: float) -> dict:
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


def _recession(x: np.ndarray, s: np.ndarray) -> float:
    """Position of the end edge: the farthest point below the raceway by RECESSION_DEPTH [m]."""
    below = np.nonzero(s < -RECESSION_DEPTH)[0]
    return float(x[below[-1]]) if below.size else 0.0


def _subset(cols: damage.SurfaceColumns, sel: np.ndarray, part: Any) -> damage.SurfaceColumns:
    part = np.broadcast_to(np.asarray(part, np.int64), (int(sel.sum()),)).copy()
    return damage.SurfaceColumns(cols.force[sel], cols.weight[sel], part, np.zeros(2))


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
