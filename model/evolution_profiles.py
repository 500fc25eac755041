"""The end edges' worn profiles (docs/model.md 17.1, 17.2): their state, the ball's contacts on a
profile by an elastic foundation and the plastic run-in's rounding (compiled), the spread of a
removal over its footprint (``model.evolution``; the outputs are in ``evolution_results``)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

# ---------------------------------------------------------------------------------------------
# contact on a worn profile (elastic foundation), compiled


@nb.njit(cache=True)
def _below(gaps: np.ndarray, x: float) -> tuple:  # pragma: no cover - compiled
    """(sum, number) of the gaps below x: the loaded points of a penetration x."""
    total = 0.0
    count = 0
    for g in gaps:
        if g < x:
            total += g
            count += 1
    return total, count


@nb.njit(cache=True)
def _winkler_one(
    gaps: np.ndarray, load: float, k_dx: float, guess: float, g_min: float
) -> float:  # pragma: no cover
    """Penetration delta with k dx sum_i max(delta - gap_i, 0) = load [m]: Newton's method
    from above on that convex, piecewise linear function of delta, delta <- (load / (k dx) +
    sum_{gap_i < delta} gap_i) / #{gap_i < delta}, which falls monotonically to the exact root in
    a few passes (no sort). It starts from one Newton step from ``guess`` where that lies between
    the nearest gap and the bound min(gap) + load / (k dx) (from either side of the root a Newton
    step on a convex function lands at or above it): the same root, in fewer passes. ``g_min``
    is min(gaps) (the caller's, found as it gathers them)."""
    L = load / k_dx
    delta = g_min + L  # all the load on the nearest point: an upper bound
    if g_min < guess < delta:
        total, count = _below(gaps, guess)
        start = (L + total) / count
        if start < delta:
            delta = start
    for _ in range(200):
        total, count = _below(gaps, delta)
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
    cand = np.empty(n)
    root = np.empty(n)  # sqrt(R^2 - (x_i - X)^2) at the current position
    guess = 0.0  # the last position's penetration: the next one's first guess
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
                root[i] = math.sqrt(R * R - d * d)
                z = ss[i] + root[i]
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
                gaps[i] = max(best - root[i] - ss[i], 0.0)
                lo_i = min(lo_i, i)
                hi_i = i + 1
        if hi_i <= lo_i:
            continue
        # only the points nearer than the upper bound min(gap) + P / (k dx) can carry load:
        # Newton's method on them alone is the same arithmetic (docs/model.md 17.6)
        lim = gaps[lo_i]
        for i in range(lo_i, hi_i):
            lim = min(lim, gaps[i])
        lim += P / k_dx
        m = 0
        c_min = lim
        for i in range(lo_i, hi_i):
            if gaps[i] < lim:
                cand[m] = gaps[i]
                c_min = min(c_min, gaps[i])
                m += 1
        delta = _winkler_one(cand[:m], P, k_dx, guess, c_min)
        guess = delta
        d_max = max(d_max, delta)
        if k > 0 and delta > d_sharp:
            d_sharp = delta
            s_sharp = arg
        for i in range(lo_i, hi_i):
            p = delta - gaps[i]
            if p > 0:
                w = p if exponent == 1.0 else p**exponent  # x**1.0 is x exactly
                if k == 0:
                    if w > imp_out[i]:
                        imp_out[i] = w
                elif w > qs_out[i]:
                    qs_out[i] = w
    return d_sharp, s_sharp, d_max


@nb.njit(cache=True)
def _relief(s: np.ndarray) -> float:  # pragma: no cover - compiled
    """max(s) - min(s)."""
    hi = s[0]
    lo = s[0]
    for v in s:
        hi = max(hi, v)
        lo = min(lo, v)
    return hi - lo


@nb.njit(cache=True)
def _window(s: np.ndarray, deep: float) -> tuple:  # pragma: no cover - compiled
    """(the last point below the raceway by 1 nm, the last point up to it at least ``deep``
    below it; 0 for none): the ends of an end edge's contact window (``_March._contacts``)."""
    front = 0
    for i in range(s.size - 1, -1, -1):
        if s[i] < -1e-9:
            front = i
            break
    last = -1
    for i in range(front, -1, -1):
        if s[i] <= -deep:
            last = i
            break
    return front, last


@nb.njit(cache=True)
def _peak_spread(
    qs: np.ndarray, imp: np.ndarray, box: np.ndarray, a: float, b: float
) -> float:  # pragma: no cover - compiled
    """max_i of a (qs * box)_i + b (imp * box)_i (full convolutions): the step control's
    fastest-deepening point of a removal spread over a particle (docs/model.md 17.2)."""
    n, m = qs.size, box.size
    best = 0.0
    # only within m points after a nonzero weight (the sums elsewhere are zero, the terms of
    # zeros add 0: the same maximum; the weights of a wide window are nonzero in patches)
    first, last = n, -1
    for i in range(n):
        if qs[i] != 0.0 or imp[i] != 0.0:
            first = min(first, i)
            last = i
    if last < 0:
        return 0.0
    recent = first  # the last nonzero weight at or before i: none within m points gives 0
    for i in range(first, last + m):
        if i < n and (qs[i] != 0.0 or imp[i] != 0.0):
            recent = i
        if i - recent >= m:
            continue
        sq = 0.0
        si = 0.0
        for k in range(max(0, i - n + 1), min(m, i + 1)):
            sq += qs[i - k] * box[k]
            si += imp[i - k] * box[k]
        v = a * sq + b * si
        if v > best:
            best = v
    return best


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


@nb.njit(cache=True)
def _erode_disc(v: np.ndarray, dx: float, r: float, first: int, count: int) -> np.ndarray:
    """min_p [v_p - sqrt(r^2 - ((q - p) dx)^2)] at q = first .. first + count - 1 (grid
    indices of v): the lowest centre of a disc of radius r under the points (the erosion of a
    morphological opening), exactly, as the lower envelope of the points' lower semicircles
    (translates of one convex function cross at most once: a stack, O(n)). Every point must be
    within r of every query (the caller checks)."""  # pragma: no cover - compiled
    m = v.size
    hull = np.empty(m, np.int64)
    start = np.empty(m)  # the left end of each hull member's interval [grid index units]
    top = -1
    for p in range(m):
        while top >= 0:
            q = hull[top]
            dxp = (p - q) * dx
            dv = v[p] - v[q]
            dist = math.sqrt(dxp * dxp + dv * dv)
            h = math.sqrt(max(r * r - 0.25 * dist * dist, 0.0))
            cross = (0.5 * (p + q) * dx + h * dv / dist) / dx
            if cross <= start[top]:
                top -= 1
            else:
                break
        top += 1
        hull[top] = p
        if top == 0:
            start[top] = -1e300
        else:
            q = hull[top - 1]
            dxp = (p - q) * dx
            dv = v[p] - v[q]
            dist = math.sqrt(dxp * dxp + dv * dv)
            h = math.sqrt(max(r * r - 0.25 * dist * dist, 0.0))
            start[top] = (0.5 * (p + q) * dx + h * dv / dist) / dx
    out = np.empty(count)
    k = 0
    for c in range(count):
        qx = first + c
        while k < top and start[k + 1] <= qx:
            k += 1
        p = hull[k]
        d = (qx - p) * dx
        out[c] = v[p] - math.sqrt(max(r * r - d * d, 0.0))
    return out


@nb.njit(cache=True)
def _open_disc(s: np.ndarray, dx: float, r: float, ne: int, wall: float) -> np.ndarray:
    """:func:`_open_profile` in O(n) by :func:`_erode_disc` on blocks of the profile each
    within r of its points, for a profile whose relief is at most (ne dx)^2 / (2 r) (the
    caller clamps it at the ball's reach): then no point beyond ne steps holds a disc lower
    than the one right under it, nor lifts one higher (sqrt(r^2 - d^2) < r - relief for d >
    ne dx), so the arc's cut changes nothing and the blocks give the opening exactly. Needs
    (2 ne + 1) dx < r."""  # pragma: no cover - compiled
    n = s.size
    v = np.empty(n + 2 * ne)
    for i in range(ne):
        v[i] = wall
        v[n + ne + i] = s[n - 1]
    for i in range(n):
        v[ne + i] = s[i]
    block = max(int(r / dx) - 2 * ne - 1, 1)
    centre = np.empty(n)
    for b0 in range(0, n, block):
        b1 = min(b0 + block, n)
        centre[b0:b1] = _erode_disc(v[b0 : b1 + 2 * ne], dx, r, ne, b1 - b0)
    out = np.empty(n)
    for b0 in range(0, n, block):
        b1 = min(b0 + block, n)
        a0 = max(b0 - ne, 0)
        a1 = min(b1 + ne, n)
        high = _erode_disc(-centre[a0:a1], dx, r, b0 - a0, b1 - b0)
        for i in range(b0, b1):
            out[i] = min(-high[i - b0], s[i])
    return out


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
    _raceway_from: int = -1

    def raceway_from(self) -> int:
        """The first grid point from which the new profile s0 is the raceway (0) to the end:
        s0 never changes and grows only by raceway points (:meth:`extend`), so once."""
        if self._raceway_from < 0:
            nonzero = np.nonzero(self.s0 != 0.0)[0]
            self._raceway_from = int(nonzero[-1]) + 1 if nonzero.size else 0
        return self._raceway_from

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

    def translate(
        self, start: int, k: int, fill_worn: float | np.ndarray, fill_plastic: float | np.ndarray
    ) -> None:
        """Move the profile from grid index ``start`` on by ``k`` points into the ring (a
        travelling front, docs/model.md 17.2): the k points opened at ``start`` take the
        trail's removal ``fill_worn`` and run-in ``fill_plastic`` (numbers, or a rippled
        trail's pattern of points, repeated over the k points). Only where the new profile
        is the raceway (s0 = 0 from ``start`` on)."""
        if k <= 0:
            return
        if isinstance(fill_worn, np.ndarray):
            fill_worn = np.resize(fill_worn, k)
            fill_plastic = np.resize(np.asarray(fill_plastic), k)
        n = self.x.size
        dx = self.x[1] - self.x[0]
        self.extend(self.x[0] + (n + k) * dx)
        m = self.x.size
        for arr, fill in ((self.worn, fill_worn), (self.plastic, fill_plastic)):
            arr[start + k : m] = arr[start : m - k].copy()
            arr[start : start + k] = fill
        self.changed()


#: The trail behind a receding front a jump extends (grid points, at the ball's reach).
TRAIL_POINTS = 20
#: ... and the rippled trail a jump repeats (grid points: several of its ripples, docs/model.md
#: 17.2).
RIPPLE_POINTS = 80


def trail_kind(e: _End, start: int, floor: float, geometry_step: float) -> int:
    """Whether end ``e``'s front recedes at the ball's reach ``floor``: before grid index
    ``start`` (behind the contacts' window and one particle's spread) a trail of TRAIL_POINTS
    points on the new groove's raceway (s0 = 0) worn down to the reach (1: a flat trail, which
    a translation fills at the reach), or else a rippled trail: RIPPLE_POINTS worn points, of
    which the last TRAIL_POINTS reach the floor somewhere and one stands above it by
    ``geometry_step`` or more (2: the steps' deposits and run-in left it rippled; a translation
    repeats its pattern, docs/model.md 17.2); 0 for neither. A trail within ``geometry_step``
    of the floor is a flat one the floor has just passed (the drop moving), not a ripple."""
    lo = start - TRAIL_POINTS
    if lo < 0 or lo < e.raceway_from():
        return 0
    trail = e.surface[lo:start]
    at_reach = trail <= -floor * (1.0 - 1e-9)
    if np.all(e.worn[lo:start] > 0) and np.all(at_reach):
        return 1
    lo = start - RIPPLE_POINTS
    if not at_reach.any() or lo < max(e.raceway_from(), 0):
        return 0
    if float(e.surface[lo:start].max()) < -floor + geometry_step:
        return 0
    return 2 if np.all(e.worn[lo:start] > 0) else 0


def translate_front(
    e: _End, start: int, volume: float, reach: float, kind: int
) -> tuple[int, float]:
    """Translate end ``e``'s profile from grid index ``start`` on by the whole grid points the
    removed ``volume`` [m^3] fills (docs/model.md 17.2, travelling-front jump). On a flat
    trail (``kind`` 1) the opened points are worn down to the ball's ``reach`` (the deposit's
    floor, which the front's overflow completes behind it) under the trail's run-in (the mean
    of its last TRAIL_POINTS points); on a rippled one (2) they repeat its last RIPPLE_POINTS
    points' removal and run-in, as the steps left them. The run-in they carry goes into the
    lip. Returns the shift and the fraction of the removal left to deposit as a step's (less
    than one grid point's)."""
    cell = (e.x[1] - e.x[0]) * e.width
    if kind == 2:
        lo = start - RIPPLE_POINTS
        worn = e.worn[lo:start].copy()
        plastic = e.plastic[lo:start].copy()
        per = float(worn.sum()) * cell
        whole = int(volume / per) if per > 0 else 0
        filled = np.cumsum(worn) * cell + whole * per
        r = int(np.searchsorted(filled, volume, side="right"))  # < RIPPLE_POINTS
        k = whole * RIPPLE_POINTS + r
        got = float(filled[r - 1]) if r else whole * per
        left = (volume - got) / volume if volume > 0 else 1.0
        e.translate(start, k, worn, plastic)
        e.lip += float(np.resize(plastic, k).sum()) * cell
        return k, left
    lo = start - TRAIL_POINTS
    fill_plastic = float(e.plastic[lo:start].mean())
    fill_worn = max(reach - fill_plastic, 0.0)
    k = int(volume / (cell * fill_worn)) if fill_worn > 0 else 0
    left = (volume - k * cell * fill_worn) / volume if volume > 0 else 1.0
    e.translate(start, k, fill_worn, fill_plastic)
    e.lip += k * cell * fill_plastic
    return k, left


@dataclass
class _Contact:
    lo: int  # window start on the grid
    qs_weight: np.ndarray  # spread of the quasi-static removal over the window
    impact_weight: np.ndarray  # spread of the impact removal
    delta: float  # the sharpest quasi-static contact's penetration [m]
    support: int  # its support point (grid index)
    approach: float  # the largest penetration of any contact [m]


@functools.lru_cache(maxsize=16)
def _kernel(k: int) -> np.ndarray:
    i = np.arange(-k, k + 1, dtype=float)
    out = np.sqrt(np.maximum(1.0 - (i / (k + 1.0)) ** 2, 0.0))
    out.flags.writeable = False
    return out


def particle_kernel(k: int) -> np.ndarray:
    """The chord of a particle's section, sqrt(1 - (i / (k + 1))^2) for i = -k..k: a removal
    spread over one particle diameter (2 k + 1 grid points) with smooth edges (one array per
    k, read-only)."""
    return _kernel(int(k))


def _deposit(
    end: _End, lo: int, weights: np.ndarray, volume: float, floor: float, particle: float
) -> None:
    """Spread ``volume`` [m^3] over the window starting at ``lo`` in proportion to ``weights``
    averaged over one particle diameter (the lattice removes whole particles: no removal is
    narrower than a particle, docs/model.md 17.2 step 4), no point deeper than ``floor`` below
    the raceway (the ball's reach); what does not fit goes to the points with room, nearest the
    footprint first (the receding front): :func:`_deposit_into`."""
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
    _deposit_into(end.worn, end.s0, end.plastic, lo, weights, volume, floor, dx * end.width)
    end.changed()


@nb.njit(cache=True)
def _deposit_into(
    worn: np.ndarray,
    s0: np.ndarray,
    plastic: np.ndarray,
    lo: int,
    weights: np.ndarray,
    volume: float,
    floor: float,
    cell: float,
) -> None:  # pragma: no cover - compiled
    """The deposit of :func:`_deposit` into ``worn``: in proportion to ``weights`` over the
    window at ``lo``, each point at most down to ``floor`` below the raceway (six passes
    handing what did not fit to the points with room left), then the rest to the points with
    room nearest the weights' centre (ties to the lower index), the last one in part."""
    n = weights.size
    room = np.empty(n)
    w = np.empty(n)
    for i in range(n):
        room[i] = max(s0[lo + i] - worn[lo + i] - plastic[lo + i] + floor, 0.0) * cell
        w[i] = weights[i] if room[i] > 0 else 0.0
    left = volume
    for _ in range(6):
        total = 0.0
        for i in range(n):
            total += w[i]
        if total <= 0 or left <= volume * 1e-13:
            break
        placed = 0.0
        for i in range(n):
            put = min(left * w[i] / total, room[i])
            worn[lo + i] += put / cell
            room[i] -= put
            placed += put
            if room[i] <= 0:
                w[i] = 0.0
        left -= placed
    if left <= volume * 1e-13:
        return
    # the rest into the front, beyond the footprint: nearest the weights' centre first
    wsum = 0.0
    moment = 0.0
    for i in range(n):
        wsum += weights[i]
        moment += i * weights[i]
    centre = lo + moment / wsum
    size = worn.size
    a = int(math.floor(centre))
    b = a + 1
    filled = 0.0
    while a >= 0 or b < size:
        da = centre - a if a >= 0 else 1e300
        db = b - centre if b < size else 1e300
        if da <= db:
            i = a
            a -= 1
        else:
            i = b
            b += 1
        if i >= size:
            continue
        room_i = max(s0[i] - worn[i] - plastic[i] + floor, 0.0) * cell
        filled += room_i
        if filled >= left:
            worn[i] += max(room_i - (filled - left), 0.0) / cell
            return
        worn[i] += room_i / cell


__all__ = ["particle_kernel", "trail_kind", "translate_front"]
