"""Compiled kernels of the lattice model (numba, ``cache=True``): first-layer cell forces, the
layer-by-layer transfer with its shares, the envelope over ball positions, and bond counts.

They are the loops of model/lattice.py written once, element by element, in the same order of
arithmetic as the array expressions they replaced, so that results agree with those to rounding
(the reference outputs of tests/test_model_reference.py hold to 1e-9). Conventions (offset
coordinates, parity of rows, the three receivers of a particle) are those of model/lattice.py.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_THIRD = 1.0 / 3.0


# ---------------------------------------------------------------------------------------------
# first-layer forces (docs/model.md 8)


@nb.njit(cache=True)
def _antiderivative(c2: float, c: float, t: float) -> float:
    """G(t) = (t sqrt(c^2 - t^2) + c^2 arcsin(t/c)) / 2 with t clipped to [-c, c]."""
    if t >= c:  # the whole chord: exactly c^2 pi / 4 (sqrt(c2 - c*c) is one rounding, ~1e-8 c)
        return c2 * (math.pi / 4.0)
    if t <= -c:
        return -c2 * (math.pi / 4.0)
    ratio = t / c if c > 0 else 0.0
    return 0.5 * (t * math.sqrt(max(c2 - t * t, 0.0)) + c2 * math.asin(ratio))


@nb.njit(cache=True)
def _chord_edge(c2: float, c: float, t: float, s: float, t_s: float, g_s: float) -> float:
    """Antiderivative of min(sqrt(c^2 - t^2), s) with t clipped to [-c, c]: the chord of the
    truncated Hertz field (docs/model.md 16.2), flat at s for |t| < t_s = sqrt(c^2 - s^2),
    with the chord's constants t_s and g_s = G(t_s) given (:func:`_chord_constants`, read only
    where s < c) so that the kernels compute them once per chord, not once per cell edge. With
    s >= c (no truncation on this chord) it is G itself (model/lattice.py has it in numpy)."""
    if s >= c:
        return _antiderivative(c2, c, t)
    t = min(max(t, -c), c)
    if t <= -t_s:
        return _antiderivative(c2, c, t)
    if t < t_s:
        return -g_s + s * (t + t_s)
    return _antiderivative(c2, c, t) - 2.0 * g_s + 2.0 * s * t_s


@nb.njit(cache=True)
def _chord_constants(c2: float, c: float, s: float) -> tuple[float, float]:
    """(t_s, g_s) of :func:`_chord_edge` for the chord c and the truncation level s; zeros
    where the chord is not truncated (s >= c)."""
    if s >= c:
        return 0.0, 0.0
    t_s = math.sqrt(c2 - s * s)
    return t_s, _antiderivative(c2, c, t_s)


@nb.njit(cache=True)
def _row_chord(sx: float, x: float, row_spacing: float) -> tuple[float, float]:
    """(mid, half) of the part v in [-1/2, 1/2] of a row at x, in row spacings, that lies
    within the contact's semi-axis sx across the rows (half = 0: the row is unloaded)."""
    v_lo = max(-0.5, (-sx - x) / row_spacing)
    v_hi = min(0.5, (sx - x) / row_spacing)
    return (v_hi + v_lo) / 2.0, max(v_hi - v_lo, 0.0) / 2.0


@nb.njit(cache=True)
def _row_nodes(
    x: float,
    sx: float,
    s: float,
    mid: float,
    half: float,
    row_spacing: float,
    t_k: np.ndarray,
    node_v: np.ndarray,
    node_c2: np.ndarray,
    node_c: np.ndarray,
    node_ts: np.ndarray,
    node_gs: np.ndarray,
) -> None:
    """Per Gauss-Legendre node of the row at x (across it, v = mid + half t_k): v, the chord
    c^2 = 1 - (x + v h_r)^2 / sx^2 of the field there, c, and the chord's truncation constants
    (:func:`_chord_constants`), none of which depend on the ball position or the cell offset:
    computed once per row (c is left unset where c^2 = 0)."""
    for k in range(t_k.shape[0]):
        v = mid + half * t_k[k]
        u = (x + v * row_spacing) / sx
        c2 = max(1.0 - u * u, 0.0)
        node_v[k] = v
        node_c2[k] = c2
        if c2 == 0.0:
            continue
        c = math.sqrt(c2)
        node_c[k] = c
        node_ts[k], node_gs[k] = _chord_constants(c2, c, s)


@nb.njit(cache=True)
def cell_forces_into(
    semi_x: np.ndarray,
    semi_y: np.ndarray,
    p0: np.ndarray,
    cap: np.ndarray,
    x_rows: np.ndarray,
    y_left: np.ndarray,
    row_factor: np.ndarray,
    row_spacing: float,
    d: float,
    t_k: np.ndarray,
    w_k: np.ndarray,
    out: np.ndarray,
    r_off: int,
    c_off: int,
    cols: int,
) -> None:
    """Cell forces of contacts on a window of a patch (see lattice.cell_forces_grid), written
    into ``out`` (n, positions, patch rows, patch cols) at row ``r_off`` and column ``c_off``.

    semi_x, semi_y, p0 : (n,); cap : (n,), the truncation level s = H / p0 of each contact's
    field p0 min(sqrt(1 - x^2/sx^2 - y^2/sy^2), s) (docs/model.md 16.2; >= 1: plain Hertz);
    x_rows : (window rows,); y_left : (1 or n, positions, window rows), the y of each row's
    first cell; row_factor : (window rows,), a factor per row (the
    cosine of the groove surface's inclination, or ones).

    Along y the cell integrals are differences of the antiderivative at the cells' common edges;
    edges beyond the ellipse's chord clip to +-c, where G is the same constant, so only the
    edges within the chord are evaluated.
    """
    n = semi_x.shape[0]
    positions = y_left.shape[1]
    rows = x_rows.shape[0]
    nodes = t_k.shape[0]
    G = np.empty(cols + 1)
    # per Gauss-Legendre node of a row: its chord and that chord's constants, which do not
    # depend on the ball position (computed once per row, not once per position)
    node_v = np.empty(nodes)
    node_c2 = np.empty(nodes)
    node_c = np.empty(nodes)
    node_ts = np.empty(nodes)
    node_gs = np.empty(nodes)
    node_lo = np.empty(nodes)
    node_hi = np.empty(nodes)
    for i in range(n):
        sx = semi_x[i]
        sy = semi_y[i]
        s = cap[i]
        iy = i if y_left.shape[0] > 1 else 0
        for r in range(rows):
            x = x_rows[r]
            mid, half = _row_chord(sx, x, row_spacing)
            if half == 0.0:
                continue
            scale = row_factor[r]
            _row_nodes(
                x, sx, s, mid, half, row_spacing, t_k, node_v, node_c2, node_c, node_ts, node_gs
            )
            for k in range(nodes):
                if node_c2[k] == 0.0:
                    continue
                c2, c = node_c2[k], node_c[k]
                node_lo[k] = _chord_edge(c2, c, -c, s, node_ts[k], node_gs[k])
                node_hi[k] = _chord_edge(c2, c, c, s, node_ts[k], node_gs[k])
            for p in range(positions):
                e0 = y_left[iy, p, r] - d / 2.0
                row_out = out[i, p, r_off + r, c_off : c_off + cols]
                for k in range(nodes):
                    c2 = node_c2[k]
                    if c2 == 0.0:
                        continue
                    v = node_v[k]
                    c = node_c[k]
                    t_s, g_s = node_ts[k], node_gs[k]
                    g_lo, g_hi = node_lo[k], node_hi[k]
                    shift = v * d / 2.0
                    for e in range(cols + 1):
                        t = ((e0 + d * e) + shift) / sy
                        if t <= -c:
                            G[e] = g_lo
                        elif t >= c:
                            G[e] = g_hi
                        else:
                            G[e] = _chord_edge(c2, c, t, s, t_s, g_s)
                    coef = (w_k[k] * half) * sy
                    for e in range(cols):
                        row_out[e] += coef * (G[e + 1] - G[e])
                for e in range(cols):
                    row_out[e] = ((p0[i] * row_out[e]) * row_spacing) * scale


@nb.njit(cache=True)
def row_peaks_into(
    semi_x: np.ndarray,
    semi_y: np.ndarray,
    p0: np.ndarray,
    cap: np.ndarray,
    x_rows: np.ndarray,
    row_factor: np.ndarray,
    step: float,
    row_spacing: float,
    d: float,
    t_k: np.ndarray,
    w_k: np.ndarray,
    out: np.ndarray,
) -> None:
    """Largest cell force in each row under contacts uniform along the rolling direction, over
    the cell offsets 0, +-step, +-2 step, ... from the contact centre, into ``out`` (n, rows).

    The cell force is the Gauss-Legendre sum over the nodes v across the row of exact
    integrals along y over [offset - d/2 + v d/2, offset + d/2 + v d/2] of a chord that is
    symmetric about y = 0: each term is symmetric about offset -v d/2 and falls away from it,
    so outside the nodes' hull every term falls, and only the grid offsets from the one at or
    below the hull to the one at or above it can hold the largest.

    Rows mirrored about the contact's centre line (x_rows symmetric about 0 with the same row
    factors, as on every patch of model/envelopes.py) carry the same peak: the field is
    symmetric in x and y, and the Gauss-Legendre nodes and weights are symmetric, so row -x at
    offset -o integrates the mirror image of row x at offset o. Only the rows at x >= 0 are
    computed, the others copied (equal to rounding, about 1e-16 relative, to computing them).
    """
    n = semi_x.shape[0]
    rows = x_rows.shape[0]
    nodes = t_k.shape[0]
    first = rows // 2 if rows % 2 == 1 else 0  # rows below it are mirror images of rows above
    for r in range(first):
        if x_rows[r] != -x_rows[rows - 1 - r] or row_factor[r] != row_factor[rows - 1 - r]:
            first = 0
            break
    # per node of a row: v, its chord and the chord's constants, shared by the row's offsets
    # (each offset's sum over the nodes in node order)
    node_v = np.empty(nodes)
    node_c2 = np.empty(nodes)
    node_c = np.empty(nodes)
    node_ts = np.empty(nodes)
    node_gs = np.empty(nodes)
    for i in range(n):
        sx = semi_x[i]
        sy = semi_y[i]
        s = cap[i]
        for r in range(first, rows):
            x = x_rows[r]
            mid, half = _row_chord(sx, x, row_spacing)
            if half == 0.0:
                out[i, r] = 0.0
                continue
            # each node's term peaks at offset -v d/2: the sum peaks within their hull, and
            # falls outside it, so the grid offsets that bracket the hull hold the largest
            k_lo = math.floor(-(mid + half) * d / 2.0 / step + 1e-9)
            k_hi = math.ceil(-(mid - half) * d / 2.0 / step - 1e-9)
            _row_nodes(
                x, sx, s, mid, half, row_spacing, t_k, node_v, node_c2, node_c, node_ts, node_gs
            )
            best = 0.0
            for kk in range(k_lo, k_hi + 1):
                offset = kk * step
                total = 0.0
                for k in range(nodes):
                    c2 = node_c2[k]
                    if c2 == 0.0:
                        continue
                    c = node_c[k]
                    e0 = offset - d / 2.0 + node_v[k] * d / 2.0
                    g_hi = _chord_edge(c2, c, (e0 + d) / sy, s, node_ts[k], node_gs[k])
                    g_lo = _chord_edge(c2, c, e0 / sy, s, node_ts[k], node_gs[k])
                    total += (w_k[k] * half) * sy * (g_hi - g_lo)
                best = max(best, total * row_spacing)
            out[i, r] = (p0[i] * best) * row_factor[r]
        for r in range(first):
            out[i, r] = out[i, rows - 1 - r]


# ---------------------------------------------------------------------------------------------
# transfer (docs/model.md 9, A(28), A(29))


@nb.njit(cache=True)
def receivers_valid(mask: np.ndarray, valid: np.ndarray) -> None:
    """Which of each particle's three receivers exist (model/lattice.py's Transfer), into
    ``valid`` (layers - 1, 3, rows, cols) from ``mask`` (layers, rows, cols), which sites exist:
    the sender exists and its receiver lies inside the patch and exists. Receivers (those of
    :func:`step_box`): from an A layer (j, o), (j, o - 1), (j - 1, o - even(j)); from a B
    layer (j, o), (j, o + 1), (j + 1, o + odd(j))."""
    layers, R, C = mask.shape
    for m in range(layers - 1):
        a_layer = m % 2 == 0
        for j in range(R):
            even = 1 if j % 2 == 0 else 0
            for o in range(C):
                for k in range(3):
                    if k == 0:
                        tj, to = j, o
                    elif a_layer:
                        tj, to = (j, o - 1) if k == 1 else (j - 1, o - even)
                    else:
                        tj, to = (j, o + 1) if k == 1 else (j + 1, o + 1 - even)
                    inside = 0 <= tj < R and 0 <= to < C
                    valid[m, k, j, o] = inside and mask[m + 1, tj, to] and mask[m, j, o]


@nb.njit(cache=True)
def shares_into(
    valid: np.ndarray, eps: np.ndarray, has_eps: bool, out: np.ndarray, boxes: np.ndarray
) -> None:
    """Shares f_k = 1/3 + c_k eps (c = (1, 0, -1)), clipped to [0, 1], zero towards receivers
    that do not exist, renormalised to sum 1; equal among the existing receivers where clipping
    left none.

    valid : (layers, 3, rows, cols) bool; eps : (K, layers, rows, cols) (not read unless
    has_eps); out : (K, layers, 3, rows, cols), written inside each layer's box only;
    boxes : (layers, 4) int64, rows r0:r1 and columns c0:c1 of the particles whose shares are
    wanted (those that force can reach)
    """
    K, M = out.shape[0], out.shape[1]
    for k in range(K):
        for m in range(M):
            v = valid[m]
            sh = out[k, m]
            for j in range(boxes[m, 0], boxes[m, 1]):
                for o in range(boxes[m, 2], boxes[m, 3]):
                    e = eps[k, m, j, o] if has_eps else 0.0
                    f0 = min(max(_THIRD + e, 0.0), 1.0) if v[0, j, o] else 0.0
                    f1 = min(max(_THIRD, 0.0), 1.0) if v[1, j, o] else 0.0
                    f2 = min(max(_THIRD - e, 0.0), 1.0) if v[2, j, o] else 0.0
                    total = (f0 + f1) + f2
                    if total > 0.0:
                        sh[0, j, o] = f0 / total
                        sh[1, j, o] = f1 / total
                        sh[2, j, o] = f2 / total
                    else:
                        nv = int(v[0, j, o]) + int(v[1, j, o]) + int(v[2, j, o])
                        q = 1.0 / nv if nv > 0 else 0.0
                        sh[0, j, o] = q if v[0, j, o] else 0.0
                        sh[1, j, o] = q if v[1, j, o] else 0.0
                        sh[2, j, o] = q if v[2, j, o] else 0.0


@nb.njit(cache=True)
def scatter_boxes(flat: np.ndarray, boxes: np.ndarray, out: np.ndarray) -> None:
    """Values drawn for a sequence of boxes, into them: flat (n,) holds the entries of box 0
    (row by row), then of box 1, ...; out (layers, rows, cols), box m being rows
    boxes[m, 0]:boxes[m, 1] and columns boxes[m, 2]:boxes[m, 3] of layer m."""
    k = 0
    for m in range(boxes.shape[0]):
        for j in range(boxes[m, 0], boxes[m, 1]):
            for o in range(boxes[m, 2], boxes[m, 3]):
                out[m, j, o] = flat[k]
                k += 1


#: fields transferred together through one sample's shares (one SIMD-friendly inner loop)
LANES = 8


@nb.njit(cache=True)
def step_box(
    F: np.ndarray, sh: np.ndarray, a_layer: bool, out: np.ndarray, box: np.ndarray
) -> None:
    """One layer of A(28) for LANES fields at once: the fields of the next layer from fields F
    (rows, cols, LANES) through one set of shares sh (3, rows, cols), into ``out``.

    A -> B: particle (j, o) passes to (j, o), (j, o - 1) and (j - 1, o - even(j));
    B -> A: to (j, o), (j, o + 1) and (j + 1, o + odd(j)). Each receiver sums, in this order,
    its own share, the second and the third direction's.

    ``box`` = (r0, r1, c0, c1): F is zero outside rows r0:r1 and columns c0:c1 (the rest of F
    is not read). On return ``out`` holds the next fields on the grown box, which ``box`` is
    updated to (outside it, ``out`` is not written and the next fields are zero).
    """
    R, C = F.shape[0], F.shape[1]
    r0, r1, c0, c1 = box[0], box[1], box[2], box[3]
    if a_layer:
        n0, n1, m0, m1 = max(r0 - 1, 0), r1, max(c0 - 1, 0), c1
    else:
        n0, n1, m0, m1 = r0, min(r1 + 1, R), c0, min(c1 + 1, C)
    # second direction: from (j, o + d2); third: from row j + d3, column o + (odd or even)
    d2 = 1 if a_layer else -1
    d3 = 1 if a_layer else -1
    for j in range(n0, n1):
        for o in range(m0, m1):
            for lane in range(LANES):
                out[j, o, lane] = 0.0
        if r0 <= j < r1:
            for o in range(max(m0, c0), min(m1, c1)):
                f = sh[0, j, o]
                for lane in range(LANES):
                    out[j, o, lane] += F[j, o, lane] * f
            for o in range(max(m0, c0 - d2), min(m1, c1 - d2)):
                f = sh[1, j, o + d2]
                for lane in range(LANES):
                    out[j, o, lane] += F[j, o + d2, lane] * f
        js = j + d3
        if r0 <= js < r1:
            if a_layer:
                k = 1 if js % 2 == 0 else 0  # even sender: column o + 1
            else:
                k = 0 if js % 2 == 0 else -1  # odd sender: column o - 1
            for o in range(max(m0, c0 - k), min(m1, c1 - k)):
                f = sh[2, js, o + k]
                for lane in range(LANES):
                    out[j, o, lane] += F[js, o + k, lane] * f
    box[0], box[1], box[2], box[3] = n0, n1, m0, m1


@nb.njit(cache=True)
def step_batch(F: np.ndarray, sh: np.ndarray, a_layer: bool, out: np.ndarray) -> None:
    """:func:`step_box` on whole fields over a batch, each with its own shares: F, out
    (K, rows, cols), sh (3, K, rows, cols)."""
    K, R, C = F.shape
    box = np.empty(4, dtype=np.int64)
    A = np.zeros((R, C, LANES))
    B = np.zeros((R, C, LANES))
    for k in range(K):
        A[:, :, 0] = F[k]
        box[0], box[1], box[2], box[3] = 0, R, 0, C
        step_box(A, sh[:, k], a_layer, B, box)
        out[k] = B[:, :, 0]


@nb.njit(cache=True)
def envelopes(
    q: np.ndarray, shares: np.ndarray, depths: np.ndarray, env: np.ndarray, layer_max: np.ndarray
) -> None:
    """:func:`envelopes_to` with each contact's envelope at its own index of ``env``."""
    envelopes_to(q, shares, depths, env, np.arange(q.shape[0]), layer_max)


@nb.njit(cache=True)
def envelopes_to(
    q: np.ndarray,
    shares: np.ndarray,
    depths: np.ndarray,
    env: np.ndarray,
    target: np.ndarray,
    layer_max: np.ndarray,
) -> None:
    """Transfer first-layer fields down ``depths[s]`` layers for each sample s and keep each
    particle's largest force over the ball positions (docs/model.md 8, 9).

    q : (n, positions, rows, cols) first-layer forces; shares : (samples, layers - 1, 3, rows,
    cols); env : (targets, samples, layers, rows, 1 or cols), the envelopes so far (zeros, or
    values to keep where larger), contact i's at index target[i] (int64, (n,); contacts may
    share one: each particle keeps the largest force of them all); with one column the envelope is also the maximum along each row
    (fields uniform along the rolling direction); env may keep fewer layers than ``depths``
    reach (the first ones: below them only layer_max is kept); layer_max : (samples, layers),
    each layer's largest force over all contacts (updated).

    The n x positions fields go LANES at a time through a sample's shares, over the bounding box
    of their non-zero forces. Forces are non-negative, so the zeros outside a field's support and
    in unused lanes never raise a maximum.
    """
    n, P, R, C = q.shape
    samples = shares.shape[0]
    reduce_cols = env.shape[4] == 1
    kept = env.shape[2]
    fields = n * P
    F = np.zeros((R, C, LANES))
    G = np.zeros((R, C, LANES))
    row_max = np.empty(LANES)
    box = np.empty(4, dtype=np.int64)
    lane_i = np.zeros(LANES, dtype=np.int64)  # the envelope of each lane's field
    for f0 in range(0, fields, LANES):
        used = min(LANES, fields - f0)
        for lane in range(used):
            lane_i[lane] = target[(f0 + lane) // P]
        r0, r1, c0, c1 = R, 0, C, 0  # the fields' joint support
        for lane in range(used):
            i, p = (f0 + lane) // P, (f0 + lane) % P
            for j in range(R):
                for o in range(C):
                    if q[i, p, j, o] != 0.0:
                        r0, r1 = min(r0, j), max(r1, j + 1)
                        c0, c1 = min(c0, o), max(c1, o + 1)
        if r1 <= r0:
            continue
        for s in range(samples):
            depth = depths[s]
            if depth == 0:
                continue
            box[0], box[1], box[2], box[3] = r0, r1, c0, c1
            F[:] = 0.0
            for lane in range(used):
                i, p = (f0 + lane) // P, (f0 + lane) % P
                for j in range(r0, r1):
                    for o in range(c0, c1):
                        F[j, o, lane] = q[i, p, j, o]
            for m in range(depth):
                top = layer_max[s, m]
                for j in range(box[0], box[1]):
                    if m >= kept:  # below the layers env keeps: the layer's maximum only
                        for lane in range(used):
                            for o in range(box[2], box[3]):
                                v = F[j, o, lane]
                                if v > top:
                                    top = v
                    elif reduce_cols:
                        for lane in range(LANES):
                            row_max[lane] = 0.0
                        for o in range(box[2], box[3]):
                            for lane in range(LANES):
                                row_max[lane] = max(row_max[lane], F[j, o, lane])
                        for lane in range(used):
                            i = lane_i[lane]
                            v = row_max[lane]
                            if v > env[i, s, m, j, 0]:
                                env[i, s, m, j, 0] = v
                            if v > top:
                                top = v
                    else:
                        for lane in range(used):  # maxima: any order, the same values
                            i = lane_i[lane]
                            for o in range(box[2], box[3]):
                                v = F[j, o, lane]
                                if v > env[i, s, m, j, o]:
                                    env[i, s, m, j, o] = v
                                if v > top:
                                    top = v
                layer_max[s, m] = top
                if m == depth - 1:
                    break
                step_box(F, shares[s, m], m % 2 == 0, G, box)
                F, G = G, F


# ---------------------------------------------------------------------------------------------
# bonds (docs/model.md 12)


@nb.njit(cache=True)
def _col(o: int, k: int, C: int, periodic: bool) -> int:
    """Column o + k, wrapped when periodic; -1 when it falls outside."""
    t = o + k
    if periodic:
        return t % C
    return t if 0 <= t < C else -1


@nb.njit(cache=True)
def _counts(V, k, s, m, j, o, C, periodic, thr, forward):
    """Whether a bond to site (m, j, o) counts: the site must exist (its column wrapped when
    periodic); for a forward bond that is all, for a backward one its origin, this site, must
    not be shed (value above thr)."""
    L, J = V.shape[2], V.shape[3]
    if m < 0 or m >= L or j < 0 or j >= J:
        return 0
    t = _col(o, 0, C, periodic)
    if t < 0:
        return 0
    if forward:
        return 1
    return 0 if V[k, s, m, j, t] > thr else 1


@nb.njit(cache=True)
def shed_stats(
    V: np.ndarray,
    idx: np.ndarray,
    thr: float,
    depth: np.ndarray,
    periodic: bool,
    per_layer: np.ndarray,
    bonds: np.ndarray,
) -> None:
    """Shed particles per layer and bonds with at least one shed end (the threshold law,
    docs/model.md 11.3, 12).

    V : (n, samples, layers, rows, cols) envelopes; a particle is shed where V > thr. Only
    V[idx[k], s, :depth[s]] is searched for shed particles (nothing deeper may be shed).
    per_layer : (len(idx), samples, layers) and bonds : (len(idx), samples), int64, zeros on
    entry.

    Each bond is counted once, from its origin in one of six forward directions: in-plane e1
    (j, o)-(j, o + 1); to the next row, skew e2 and e2 - e1, (j + 1, o + odd(j)) and
    (j + 1, o + odd(j) - 1); three to the layer below (A(i,j) -> B(i,j), B(i-1,j), B(i,j-1);
    B(i,j) -> A(i,j), A(i+1,j), A(i,j+1)). Only shed particles are visited: each counts its
    forward bonds, and the backward ones whose origin is not shed (a shed origin counts its
    own).
    """
    samples, J, C = V.shape[1], V.shape[3], V.shape[4]
    for kk in range(idx.shape[0]):
        k = idx[kk]
        for s in range(samples):
            total = 0
            for m in range(depth[s]):
                count = 0
                for j in range(J):
                    odd = j % 2
                    up = 1 - odd  # odd(j - 1)
                    for o in range(C):
                        if not V[k, s, m, j, o] > thr:
                            continue
                        count += 1
                        a = (V, k, s)
                        # forward: in-plane, next row, layer below
                        total += _counts(*a, m, j, o + 1, C, periodic, thr, True)
                        total += _counts(*a, m, j + 1, o + odd, C, periodic, thr, True)
                        total += _counts(*a, m, j + 1, o + odd - 1, C, periodic, thr, True)
                        if m % 2 == 0:  # A layer
                            total += _counts(*a, m + 1, j, o, C, periodic, thr, True)
                            total += _counts(*a, m + 1, j, o - 1, C, periodic, thr, True)
                            total += _counts(*a, m + 1, j - 1, o - up, C, periodic, thr, True)
                        else:
                            total += _counts(*a, m + 1, j, o, C, periodic, thr, True)
                            total += _counts(*a, m + 1, j, o + 1, C, periodic, thr, True)
                            total += _counts(*a, m + 1, j + 1, o + odd, C, periodic, thr, True)
                        # backward, from origins that are not shed
                        total += _counts(*a, m, j, o - 1, C, periodic, thr, False)
                        total += _counts(*a, m, j - 1, o - up, C, periodic, thr, False)
                        total += _counts(*a, m, j - 1, o - up + 1, C, periodic, thr, False)
                        if m >= 1:
                            if (m - 1) % 2 == 0:  # from the A layer above
                                total += _counts(*a, m - 1, j, o, C, periodic, thr, False)
                                total += _counts(*a, m - 1, j, o + 1, C, periodic, thr, False)
                                total += _counts(*a, m - 1, j + 1, o + odd, C, periodic, thr, False)
                            else:  # from the B layer above
                                total += _counts(*a, m - 1, j, o, C, periodic, thr, False)
                                total += _counts(*a, m - 1, j, o - 1, C, periodic, thr, False)
                                total += _counts(*a, m - 1, j - 1, o - up, C, periodic, thr, False)
                per_layer[kk, s, m] = count
            bonds[kk, s] = total
