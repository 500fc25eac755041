"""Compiled bookkeeping of the chain outside the lattice (numba, ``cache=True``): the ball-set
equilibrium's residual and safeguarded Newton step (model/loads.py, docs/model.md 3), the loaded
windows, groups of equal contacts and their columns (model/envelopes.py), and the surface laws'
sorted powered columns (model/damage.py, docs/model.md 11.1).

Each is the numpy expression it replaced written element by element in the same order of
arithmetic (numpy's pairwise sums where numpy sums), so that results are bitwise those of
before; the lattice's own kernels are in model/_kernels.py.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# ---------------------------------------------------------------------------------------------
# the ball-set equilibrium (docs/model.md 3): the arithmetic of model/loads.py's numpy
# residual and safeguarded Newton step, element by element in the same order, so that the
# iterates are bitwise those of the array expressions (the power delta^(3/2) stays numpy's)


@nb.njit(cache=True)
def _row_sum(a: np.ndarray, i: int) -> float:
    """numpy's sum of row i of a C-contiguous (m, n) array (``a.sum(axis=1)[i]``): its pairwise
    summation, which below 128 terms is eight running sums combined pairwise, then the rest."""
    n = a.shape[1]
    if n < 8:
        res = 0.0
        for j in range(n):
            res += a[i, j]
        return res
    r0, r1, r2, r3 = a[i, 0], a[i, 1], a[i, 2], a[i, 3]
    r4, r5, r6, r7 = a[i, 4], a[i, 5], a[i, 6], a[i, 7]
    j = 8
    while j < n - (n % 8):
        r0 += a[i, j]
        r1 += a[i, j + 1]
        r2 += a[i, j + 2]
        r3 += a[i, j + 3]
        r4 += a[i, j + 4]
        r5 += a[i, j + 5]
        r6 += a[i, j + 6]
        r7 += a[i, j + 7]
        j += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while j < n:
        res += a[i, j]
        j += 1
    return res


@nb.njit(cache=True)
def ball_approach(
    delta_r: np.ndarray, cos_psi: np.ndarray, offset: np.ndarray, pos: np.ndarray
) -> None:
    """pos = max(delta_r[:, None] cos(psi) - offset, 0): each ball's compression
    (docs/model.md 3, delta_j), into ``pos`` (steps, Z)."""
    for i in range(cos_psi.shape[0]):
        for j in range(cos_psi.shape[1]):
            pos[i, j] = max(delta_r[i] * cos_psi[i, j] - offset[i, j], 0.0)


@nb.njit(cache=True)
def load_residual(
    powered: np.ndarray,
    pos: np.ndarray,
    cos_psi: np.ndarray,
    K_n: float,
    cos_a: float,
    radial_load: float,
    r: np.ndarray,
    dr: np.ndarray,
    terms: np.ndarray,
) -> None:
    """The equilibrium's residual sum_j Q_j cos(psi_j) cos(alpha) - Fr and its derivative in
    delta_r per cage angle, into ``r`` and ``dr`` (steps,), from ``powered`` = pos^(3/2) and
    ``pos`` (steps, Z); ``terms`` (steps, Z) is scratch. Q = K_n pos^(3/2), dQ = 1.5 K_n
    sqrt(pos) cos(psi), each sum numpy's (:func:`_row_sum`)."""
    m, n = cos_psi.shape
    for i in range(m):
        for j in range(n):
            terms[i, j] = (K_n * powered[i, j]) * cos_psi[i, j]
    for i in range(m):
        r[i] = _row_sum(terms, i) * cos_a - radial_load
    k = 1.5 * K_n
    for i in range(m):
        for j in range(n):
            terms[i, j] = ((k * math.sqrt(pos[i, j])) * cos_psi[i, j]) * cos_psi[i, j]
    for i in range(m):
        dr[i] = _row_sum(terms, i) * cos_a


@nb.njit(cache=True, error_model="numpy")
def newton_step(
    x: np.ndarray,
    r: np.ndarray,
    dr: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x_new: np.ndarray,
) -> bool:
    """One safeguarded Newton step per cage angle (model/loads.py): the bracket [lo, hi]
    narrowed to x by the residual's sign (in place), the Newton iterate where it falls inside
    it and dr > 0, the bracket's midpoint otherwise, into ``x_new``. True when every step is
    within 1e-15 + 1e-13 |x|."""
    done = True
    for i in range(x.shape[0]):
        if r[i] < 0:
            lo[i] = x[i]
        if r[i] > 0:
            hi[i] = x[i]
        newton = x[i] - r[i] / dr[i]
        if dr[i] > 0 and newton > lo[i] and newton < hi[i]:
            x_new[i] = newton
        else:
            x_new[i] = 0.5 * (lo[i] + hi[i])
        if not abs(x_new[i] - x[i]) <= 1e-15 + 1e-13 * abs(x[i]):
            done = False
    return done


@nb.njit(cache=True)
def record_steps(
    idx: np.ndarray,
    depths: np.ndarray,
    env: np.ndarray,
    slot: np.ndarray,
    store: np.ndarray,
    peak: np.ndarray,
    depth: np.ndarray,
    used: int,
    copy_of: np.ndarray,
    copy_rep: np.ndarray,
) -> int:
    """A uniform set's bookkeeping after a transfer (model/envelopes.py's UniformSet.step):
    contacts ``idx`` without a row get the next rows of ``store`` in order (from ``used``);
    for each sample s with depths[s] > 0 each contact's row takes its envelope env[k, s] (env
    (len(idx), samples or 1, layers, width)), its peak the envelope's largest value (NaN if it
    holds one, as np.max) and its depth depths[s]; the copies (copy_of) of the stepped
    representatives (copy_rep) share their row, peak and depth. Returns the rows used."""
    n_idx = idx.shape[0]
    samples = store.shape[1]
    for k in range(n_idx):
        if slot[idx[k]] < 0:
            slot[idx[k]] = used
            used += 1
    for k in range(n_idx):
        c = idx[k]
        r = slot[c]
        for s in range(samples):
            if depths[s] <= 0:
                continue
            es = s if env.shape[1] > 1 else 0
            top = env[k, es, 0, 0]
            for m in range(env.shape[2]):
                for w in range(env.shape[3]):
                    v = env[k, es, m, w]
                    store[r, s, m, w] = v
                    if v > top or v != v:  # NaN stays (v > NaN is false)
                        top = v
            peak[c, s] = top
            depth[c, s] = depths[s]
    if copy_of.shape[0]:
        stepped = np.zeros(slot.shape[0], dtype=np.bool_)
        for k in range(n_idx):
            stepped[idx[k]] = True
        for t in range(copy_of.shape[0]):
            rep = copy_rep[t]
            if stepped[rep]:
                o = copy_of[t]
                slot[o] = slot[rep]
                for s in range(peak.shape[1]):
                    peak[o, s] = peak[rep, s]
                    depth[o, s] = depth[rep, s]
    return used


# ---------------------------------------------------------------------------------------------
# loaded windows (model/envelopes.py's loaded_window)


@nb.njit(cache=True)
def within(values: np.ndarray, limit: float) -> tuple[int, int]:
    """(lo, hi) with ``np.nonzero(values <= limit)[0] == arange(lo, hi)`` for values that fall
    then rise (|row| or |column| distances from a patch's centre: the places within a limit
    are one run); (0, 0) for none."""
    n = values.shape[0]
    lo = 0
    while lo < n and not values[lo] <= limit:
        lo += 1
    hi = lo
    while hi < n and values[hi] <= limit:
        hi += 1
    return lo, hi


# ---------------------------------------------------------------------------------------------
# groups of equal contacts (model/envelopes.py's UniformSet)


@nb.njit(cache=True)
def equal_groups(
    desc: np.ndarray, p0: np.ndarray, semi_x: np.ndarray, semi_y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Runs of equal contacts in the descending order ``desc``: contact desc[i] starts a new
    group unless its p0, semi_x and semi_y each differ from desc[i - 1]'s by at most 1e-12 of
    its own value. Returns (group, order, rep_of, copy_of, copy_rep): each contact's group in
    ``desc`` order, the first contact of every group (its representative), every contact's
    representative, the contacts that are not their own, and their representatives."""
    n = desc.shape[0]
    group = np.empty(n, dtype=np.int64)
    starts = np.empty(n, dtype=np.int64)
    groups = 0
    for i in range(n):
        new = True
        if i > 0:
            a, b = desc[i - 1], desc[i]
            new = not (
                abs(p0[b] - p0[a]) <= 1e-12 * abs(p0[b])
                and abs(semi_x[b] - semi_x[a]) <= 1e-12 * abs(semi_x[b])
                and abs(semi_y[b] - semi_y[a]) <= 1e-12 * abs(semi_y[b])
            )
        if new:
            starts[groups] = desc[i]
            groups += 1
        group[i] = groups - 1
    order = starts[:groups].copy()
    rep_of = np.empty(n, dtype=np.int64)
    copies = 0
    for i in range(n):
        rep_of[desc[i]] = order[group[i]]
    for c in range(n):
        if rep_of[c] != c:
            copies += 1
    copy_of = np.empty(copies, dtype=np.int64)
    copy_rep = np.empty(copies, dtype=np.int64)
    k = 0
    for c in range(n):
        if rep_of[c] != c:
            copy_of[k] = c
            copy_rep[k] = rep_of[c]
            k += 1
    return group, order, rep_of, copy_of, copy_rep


@nb.njit(cache=True)
def columns_into(
    rows: np.ndarray,
    counts: np.ndarray,
    weight: float,
    part: int,
    force: np.ndarray,
    weights: np.ndarray,
    parts: np.ndarray,
    k: int,
) -> int:
    """Surface columns (model/envelopes.py's surface_columns) appended at index k of force,
    weights and parts: every entry of ``rows`` (n, m) whose row's count is positive and whose
    force is, with weight counts[i] * weight and part ``part``, row by row. Returns the new
    end."""
    for i in range(rows.shape[0]):
        if not counts[i] > 0:
            continue
        w = counts[i] * weight
        for j in range(rows.shape[1]):
            f = rows[i, j]
            if f > 0:
                force[k] = f
                weights[k] = w
                parts[k] = part
                k += 1
    return k


# ---------------------------------------------------------------------------------------------
# the surface laws' powered columns (docs/model.md 11.1, model/damage.py's _Powered)


@nb.njit(cache=True)
def stable_ties(order: np.ndarray, values: np.ndarray) -> None:
    """Make ``order``, a permutation that sorts ``values`` ascending (any sort), the stable one:
    the indices of each run of equal values ascending (in place), so that it equals
    ``np.argsort(values, kind="stable")``."""
    n = order.shape[0]
    i = 0
    while i < n:
        j = i + 1
        while j < n and values[order[j]] == values[order[i]]:
            j += 1
        for a in range(i + 1, j):  # insertion sort of the run (runs are short)
            key = order[a]
            b = a - 1
            while b >= i and order[b] > key:
                order[b + 1] = order[b]
                b -= 1
            order[b + 1] = key
        i = j


@nb.njit(cache=True)
def powered_sums(
    g: np.ndarray,
    weight: np.ndarray,
    part: np.ndarray,
    order: np.ndarray,
    g_sorted: np.ndarray,
    w_sorted: np.ndarray,
    part_sorted: np.ndarray,
    sw: np.ndarray,
    swg: np.ndarray,
    part_sums: np.ndarray,
) -> None:
    """The columns g, weight, part in ``order`` (into g_sorted, w_sorted, part_sorted), the
    suffix sums sw_i = sum_{c >= i} w_c and swg_i of w_c g_c over them (n + 1, a zero past the
    end) and each part's sum of g w in the columns' own order (into part_sums, zeros on
    entry, longer than the largest part index: the caller sizes it as np.bincount would): the
    arithmetic of numpy's reversed cumulative sums and weighted bincount, term by term in their
    order."""
    n = g.shape[0]
    for i in range(n):
        k = order[i]
        g_sorted[i] = g[k]
        w_sorted[i] = weight[k]
        part_sorted[i] = part[k]
    sw[n] = 0.0
    swg[n] = 0.0
    if n:
        total_w = w_sorted[n - 1]
        total_wg = w_sorted[n - 1] * g_sorted[n - 1]
        sw[n - 1] = total_w
        swg[n - 1] = total_wg
        for i in range(n - 2, -1, -1):
            total_w += w_sorted[i]
            total_wg += w_sorted[i] * g_sorted[i]
            sw[i] = total_w
            swg[i] = total_wg
    for i in range(n):
        part_sums[part[i]] += g[i] * weight[i]
