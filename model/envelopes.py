"""Envelopes: the largest force of every lattice particle over the ball positions, and what is
computed of them (docs/model.md sections 8, 9 and 11).

A contact's first-layer cell forces (section 8) at every ball position go down the lattice
(section 9), and each particle keeps its largest force over the positions: its envelope.
:class:`UniformSet` holds the contacts whose fields are uniform along the rolling direction
(raceway passes, groove side edges), transferred lazily and only as far as a threshold needs
(exact pruning, "Computing only what can matter" in section 9); :mod:`model.end_fields` the end-edge
patches of section 6 (and 16.3, 16.5); :func:`surface_columns` the layer-1 peak forces the surface damage laws act
on (section 11, "Surface columns"); :class:`Fluctuation` the shares' fluctuation A(29) shared by
the contacts of one set.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from groovewear.model import _kernels, _kernels_chain, damage
from groovewear.model.lattice import HcpGeometry, Patch, _gauss_legendre, patch_around, transfer_for


def _full(shape, value, dtype=None) -> np.ndarray:
    """``np.full(shape, value, dtype)``, the same array (dtype that of ``value`` unless given),
    without np.full's call overhead (these run many times a point)."""
    out = np.empty(shape, dtype=np.asarray(value).dtype if dtype is None else dtype)
    out.fill(value)
    return out


@dataclass
class Envelopes:
    """Largest force of every particle over the ball positions, for every fluctuation sample.

    raceway, side : contacts uniform along the rolling direction (raceway passes, groove side
        edges), their envelopes with a sample axis; each entry stands for ``weight`` particles
        (the arc length of an azimuth sample over d)
    local : (ends x alignments, samples, layers, rows, cols) envelopes of the end-edge patches,
        one per end and alignment of the lattice with the contact path; each particle of one
        counts ``local_weight`` (a property: ``_local`` is the array or an object whose
        ``local`` gives it, as ``model.end_fields.EndFields`` computes it when first read)
    local_layer_max, local_q_max : (samples, layers) and (samples,) of the end edges
    local_ends : the end ("entry" or "exit") of each block of alignments of ``local``
    """

    raceway: UniformSet
    side: UniformSet
    weight: float
    _local: Any
    local_layer_max: np.ndarray
    local_q_max: np.ndarray
    local_weight: float
    local_ends: tuple[str, ...]

    @property
    def local(self) -> np.ndarray:
        if not isinstance(self._local, np.ndarray):
            self._local = self._local.local
        return self._local

    @property
    def samples(self) -> int:
        return self.local_q_max.shape[0]

    @property
    def layer_max(self) -> np.ndarray:
        """(samples, layers)"""
        return np.maximum(
            self.local_layer_max, np.maximum(self.raceway.layer_max, self.side.layer_max)
        )

    @property
    def q_max(self) -> np.ndarray:
        """(samples,)"""
        return np.maximum(self.local_q_max, np.maximum(self.raceway.q_max, self.side.q_max))

    def ensure(self, threshold: float) -> None:
        self.raceway.ensure(threshold)
        self.side.ensure(threshold)


def patch_for(semi_x, semi_y, positions, geom, layers):
    """Half extents of the loaded window and the patch of a group of contacts."""
    half_x = float(np.asarray(semi_x).max()) + geom.row_spacing
    half_y = float(np.asarray(semi_y).max()) + float(np.abs(positions).max()) + geom.d  # any shape
    return half_x, half_y, patch_around(half_x, half_y, layers, geom)


@functools.lru_cache(maxsize=256)  # a few MB at most
def _patch_axes(patch: Patch, geom: HcpGeometry) -> tuple[np.ndarray, ...]:
    """What the envelopes read of a patch's geometry, computed once per patch (the patches of
    a batch's points are few): |x| of its rows and |col| d of its columns (the tests of
    :func:`loaded_window`), and the x and y of its A sites (``Patch.a_positions``). Read-only."""
    x_abs = np.abs((patch.row0 + np.arange(patch.rows)) * geom.row_spacing)
    c_abs = np.abs(np.arange(patch.cols) + patch.col0) * geom.d
    out = (x_abs, c_abs, *patch.a_positions(geom))
    for a in out:
        a.setflags(write=False)
    return out


@functools.lru_cache(maxsize=256)
def _window_rows(
    patch: Patch, geom: HcpGeometry, r_lo: int, r_hi: int, incline_radius: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """x of rows r_lo:r_hi of a patch and their :func:`_row_factor`, once per patch, window
    and inclination. Read-only."""
    x_rows = np.ascontiguousarray(_patch_axes(patch, geom)[2][r_lo:r_hi, 0])
    factor = _row_factor(x_rows, incline_radius)
    for a in (x_rows, factor):
        a.setflags(write=False)
    return x_rows, factor


def loaded_window(frame, geom) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a patch where the pressure of contacts within half extents
    (half_x, half_y) can act (docs/model.md 8); the rest of the patch is transfer margin."""
    half_x, half_y, patch = frame
    x_abs, c_abs = _patch_axes(patch, geom)[:2]
    # |x| and |col| d fall then rise across the patch: the window is one run of each
    r_in = np.arange(*_kernels_chain.within(x_abs, half_x + geom.row_spacing))
    c_in = np.arange(*_kernels_chain.within(c_abs, half_y + geom.d))
    return r_in, c_in


def reach_boxes(window: tuple[int, int, int, int], patch, layers: int) -> np.ndarray:
    """(layers - 1, 4): rows r0:r1 and columns c0:c1 of layer m, m = 0 .. layers - 2, that force
    from a ``window`` of layer 1 can reach. A step from an A layer reaches one row and one column
    up and left, from a B layer one down and right (lattice.Transfer), so layer m is the window
    grown by ceil(m/2) up and left and floor(m/2) down and right (the boxes of
    ``_kernels.step_box``)."""
    r0, r1, c0, c1 = window
    m = np.arange(layers - 1)
    up, down = (m + 1) // 2, m // 2
    boxes = [
        np.maximum(r0 - up, 0),
        np.minimum(r1 + down, patch.rows),
        np.maximum(c0 - up, 0),
        np.minimum(c1 + down, patch.cols),
    ]
    return np.stack(boxes, axis=1).astype(np.int64)


class Fluctuation:
    """One realisation per sample of the shares' fluctuation (docs/model.md 9, A(29)) on a master
    patch, shared by every contact transferred with it, and its shares.

    eps is drawn only for the particles that force from the loaded ``window`` (r0, r1, c0, c1
    of the master's rows and columns) can reach (:func:`reach_boxes`): per sample, layer by layer,
    row by row, from that sample's generator. No force reaches the other particles, and neither
    their eps nor their shares are set.
    """

    def __init__(self, master, window, rngs, sigma: float, kind: str, layers: int):
        self.master = master
        self.boxes = reach_boxes(window, master, layers)
        sizes = (self.boxes[:, 1] - self.boxes[:, 0]) * (self.boxes[:, 3] - self.boxes[:, 2])
        n = int(sizes.sum())
        draws = np.empty((len(rngs), layers - 1, master.rows, master.cols))
        for rng, out in zip(rngs, draws, strict=True):
            flat = rng.normal(0.0, sigma, n) if kind == "normal" else rng.uniform(-sigma, sigma, n)
            _kernels.scatter_boxes(flat, self.boxes, out)
        self.draws = draws
        self.master_shares = transfer_for(master, layers).shares_all(draws, self.boxes)

    @property
    def samples(self) -> int:
        return self.draws.shape[0]

    def shares(self, transfer) -> np.ndarray:
        """(samples, layers - 1, 3, rows, cols) on the transfer's patch, a concentric part of
        the master (both are centred on row 0 and column 0, and both first rows are even): the
        same particles' shares. Force from a contact reaches neither its patch's edge nor the
        particles outside the master's boxes, so the master's shares serve for both."""
        patch = transfer.patch
        r = patch.row0 - self.master.row0
        c = patch.col0 - self.master.col0
        return self.master_shares[:, :, :, r : r + patch.rows, c : c + patch.cols]


def _row_factor(x_rows: np.ndarray, incline_radius: float | None) -> np.ndarray:
    """cos(chi_k), chi_k = arcsin(x_k / ro): the groove surface's inclination (A(30)); ones on
    flat patches (``incline_radius`` None)."""
    if incline_radius is None:
        return np.ones(x_rows.size)
    return np.cos(np.arcsin(np.clip(x_rows / incline_radius, -1.0, 1.0)))


def _caps(cap, n: int) -> np.ndarray:
    """The truncation level s = H / p0 of each of n contacts (docs/model.md 16.2); None: none
    (s = 1, the Hertz field)."""
    if cap is None:
        return np.ones(n)
    cap = np.asarray(cap, float).reshape(-1)
    if cap.size == n:
        return np.ascontiguousarray(cap)
    if cap.size == 1:
        return _full(n, cap[0])
    return np.ascontiguousarray(np.broadcast_to(cap, (n,)))  # raises: the sizes do not fit


def _cell_forces(semi_x, semi_y, p0, positions, incline_radius, geom, patch, r_in, c_in, cap=None):
    """First-layer cell forces (docs/model.md 8, A(24)-A(27)) of contacts centred at x = 0 and
    at y = each of ``positions``, over rows ``r_in`` and columns ``c_in`` of ``patch`` (both
    contiguous ranges): (n, positions, patch rows, patch cols), zero outside the window.
    ``cap``: each contact's truncation level s (docs/model.md 16.2), the field p0 min(sqrt(1 -
    x^2/sx^2 - y^2/sy^2), s) on the enlarged semi-axes; None: Hertz."""
    n = np.size(semi_x)
    q = np.zeros((n, np.shape(positions)[-1], patch.rows, patch.cols))
    _cell_forces_into(
        q, semi_x, semi_y, p0, positions, incline_radius, geom, patch, r_in, c_in, cap
    )
    return q


def _cell_forces_into(
    q, semi_x, semi_y, p0, positions, incline_radius, geom, patch, r_in, c_in, cap=None
) -> None:
    """:func:`_cell_forces` into ``q`` (n, positions, patch rows, patch cols), zeros on entry."""
    semi_x = np.ascontiguousarray(semi_x, dtype=float)
    n = semi_x.size
    y = _patch_axes(patch, geom)[3]
    # ball positions along y: one list for all contacts, or one row per contact
    pos = np.asarray(positions, float)
    pos = pos.reshape(-1, pos.shape[-1]) if pos.ndim == 2 else pos.reshape(1, -1)
    x_rows, factor = _window_rows(patch, geom, int(r_in[0]), int(r_in[-1]) + 1, incline_radius)
    y_left = np.ascontiguousarray(y[r_in, c_in[0]][None, None, :] - pos[:, :, None])
    t_k, w_k = _gauss_legendre(8)
    _kernels.cell_forces_into(
        semi_x,
        np.ascontiguousarray(semi_y, dtype=float),
        np.ascontiguousarray(p0, dtype=float),
        _caps(cap, n),
        x_rows,
        y_left,
        factor,
        geom.row_spacing,
        geom.d,
        t_k,
        w_k,
        q,
        int(r_in[0]),
        int(c_in[0]),
        int(c_in.size),
    )  # A(24)-A(27), A(30)


def surface_rows(
    semi_x, semi_y, p0, positions, incline_radius, geom, frame, cap=None
) -> np.ndarray:
    """(n, rows of the window): the layer-1 peak force of each row of particles under contacts
    uniform along the rolling direction, over the ball ``positions`` (docs/model.md 8).

    A particle of a row sits at y = o d (o d + d/2 on odd rows) and the ball at each of the
    positions (a multiple of the step, the row's half-spacing among them), so the offsets of the
    row's cells from the contact centre are all the multiples of the step, and only those that
    bracket [-d/4, d/4] can hold the row's largest force (``_kernels.row_peaks_into``): the
    same value as the layer-1 envelope of the whole field, for three cells a row at the default
    step."""
    r_in, _ = loaded_window(frame, geom)
    x_rows, factor = _window_rows(frame[2], geom, int(r_in[0]), int(r_in[-1]) + 1, incline_radius)
    step = float(positions[1] - positions[0]) if len(positions) > 1 else geom.d
    t_k, w_k = _gauss_legendre(8)
    semi_x = np.ascontiguousarray(semi_x, dtype=float)
    out = np.empty((semi_x.size, r_in.size))
    _kernels.row_peaks_into(
        semi_x,
        np.ascontiguousarray(semi_y, dtype=float),
        np.ascontiguousarray(p0, dtype=float),
        _caps(cap, semi_x.size),
        x_rows,
        factor,
        step,
        geom.row_spacing,
        geom.d,
        t_k,
        w_k,
        out,
    )
    return out


def surface_columns(
    raceway, side, positions, end_fields, weight_each, local_weight, impact_energy, geom
) -> damage.SurfaceColumns:
    """Every surface column of the loaded patches with its layer-1 peak force and weight
    (docs/model.md 11.1): raceway azimuth samples by rows, groove side edges likewise, and the
    end edges' particles along their quasi-static path, per alignment."""
    blocks = []  # (rows, count of each row, weight of one, part)
    for uniform, first_other in ((raceway, None), (side, side.loaded)):
        if uniform.semi_x.size:
            # one of each set of equal contacts (mirror images), weighted by their number
            reps = uniform.order
            rows = surface_rows(
                uniform.semi_x[reps],
                uniform.semi_y[reps],
                uniform.p0[reps],
                positions,
                uniform.args[1],
                geom,
                uniform.frame,
                cap=uniform.cap[reps],
            )
            if first_other is None:
                blocks.append((rows, uniform.members(), weight_each, "raceway"))
            else:  # a side-edge contact and its copies may lie on either edge
                counts = uniform.members(first_other)
                blocks.append((rows, counts[:, 0], weight_each, "side-loaded"))
                blocks.append((rows, counts[:, 1], weight_each, "side-other"))
    one = np.ones(1)
    for part, field in end_fields:
        blocks.append((field.reshape(1, -1), one, local_weight, part))
    # the columns of rows with a positive count, those with a positive force, block by block
    # and row by row (kernels.columns_into)
    size = sum(rows.size for rows, *_ in blocks)
    force, weight, parts = np.empty(size), np.empty(size), np.empty(size, dtype=np.int64)
    k = 0
    for rows, counts, w, part in blocks:
        rows = np.ascontiguousarray(rows, dtype=float)
        k = _kernels_chain.columns_into(
            rows, counts, float(w), damage.PARTS.index(part), force, weight, parts, k
        )
    return damage.SurfaceColumns(
        force=force[:k],
        weight=weight[:k],
        part=parts[:k],
        impact_energy=np.asarray(impact_energy, dtype=float),
    )


def contact_envelopes(
    semi_x,
    semi_y,
    p0,
    positions,
    incline_radius,
    geom,
    layers,
    reduce_cols,
    depth=None,
    fluctuation=None,
    out=None,
    frame=None,
    cap=None,
):
    """Envelopes of contacts centred at x = 0 and at y = each of ``positions``, down to layer
    ``depth`` (default: all; deeper envelopes are left at zero), or for each sample down to
    ``depth[s]`` (0: not transferred).

    ``fluctuation``: a :class:`Fluctuation` whose samples' shares are used (every contact is
    transferred once per sample); None: equal shares, one sample.

    Returns (envelopes, layer_max, q_max): envelopes (n, samples, layers, rows) when
    ``reduce_cols`` (max over the row: fields uniform along the rolling direction) or
    (n, samples, layers, rows, cols) otherwise; layer_max (samples, layers); q_max (samples,).
    ``out``: an array of that shape (not reduced) that receives the envelopes instead, each
    entry the larger of its value and the envelope. ``frame``: (half_x, half_y, patch) of a
    larger set of contacts to use instead of these contacts' own (:func:`patch_for`).
    ``cap``: the contacts' truncation levels (docs/model.md 16.2), see :func:`_cell_forces`.
    """
    frame = frame or patch_for(semi_x, semi_y, positions, geom, layers)
    patch = frame[2]
    r_in, c_in = loaded_window(frame, geom)
    q = _cell_forces(semi_x, semi_y, p0, positions, incline_radius, geom, patch, r_in, c_in, cap)
    transfer = transfer_for(patch, layers)
    shares = transfer.equal_shares() if fluctuation is None else fluctuation.shares(transfer)
    samples = shares.shape[0]
    q_max = _full(samples, float(q.max()) if q.size else 0.0)
    if out is None:
        out = np.zeros((q.shape[0], samples, layers, patch.rows, 1 if reduce_cols else patch.cols))
    layer_max = np.zeros((samples, layers))
    # the largest force over the ball positions, taken per instantaneous field (docs/model.md 8),
    # layer by layer down the lattice (A(28), A(29))
    depths = _full(samples, layers) if depth is None else np.asarray(depth, dtype=np.int64)
    _kernels.envelopes(q, shares, depths, out, layer_max)
    return (out[..., 0] if reduce_cols else out), layer_max, q_max


class UniformSet:
    """Contacts of one shape (one ContactShape, so a, b, p0 all grow with the load) whose fields
    are uniform along the rolling direction (raceway passes, groove side edges), with their
    envelopes (n, layers, width) computed lazily.

    Exact pruning. The pressure of such a contact grows with its load at every point, and so do
    its cell forces; the transfer is linear with non-negative shares, and every contact of the
    set is transferred through the same shares (with fluctuation: one realisation of the lattice
    per sample, shared by the set's contacts, docs/model.md 9). So a contact's envelope is pointwise
    at least that of any contact with a smaller load. Contacts are transferred in descending
    load; once one contact's envelope stays at or below a threshold, no contact after it sheds
    anything; the first contact alone gives every layer's maximum, and below the deepest layer
    where that maximum exceeds the threshold nothing can shed, so nothing deeper is transferred.
    Deterministically no particle force exceeds p0 times the cell area either, which stops the
    list without any transfer when even the largest contact cannot reach the threshold.
    """

    def __init__(
        self,
        semi_x,
        semi_y,
        p0,
        positions,
        incline_radius,
        geom,
        layers,
        rngs,
        sigma,
        kind,
        cap=None,
    ):
        self.semi_x = np.asarray(semi_x, float)
        self.semi_y = np.asarray(semi_y, float)
        # contacts [0, loaded) belong to the groove's loaded side edge (side-edge sets)
        self.loaded = self.semi_x.size
        self.p0 = np.asarray(p0, float)
        # truncation levels s = H / p0 (docs/model.md 16.2): semi-axes are the enlarged ones
        self.cap = _caps(cap, self.semi_x.size)
        self.layers = layers
        # no cell carries more than the carried peak min(p0, H) over its area (16.2)
        self.bound = self.p0 * np.minimum(self.cap, 1.0) * geom.cell_area
        self.random = sigma > 0
        n = self.semi_x.size
        # contacts equal to 1e-12 (the mirror images of a groove centred on the load line) have
        # one envelope: transfer one of each
        # (descending p0, ties by index: a fast sort and its runs of ties in index order)
        minus_p0 = -self.p0
        desc = np.argsort(minus_p0)
        _kernels_chain.stable_ties(desc, minus_p0)
        # each contact's representative; the copies (contacts that are not their own) and theirs,
        # for step() to hand a representative's transfer to its copies without a Python loop
        group, self.order, rep_of, self._copy_of, self._copy_rep = _kernels_chain.equal_groups(
            desc, self.p0, self.semi_x, self.semi_y
        )
        self._groups = (desc, group)  # every contact (descending) and its representative's rank
        #: (n,) each contact's representative (itself for one of :attr:`order`): the array form
        #: of :attr:`copies`
        self.rep_of = rep_of
        self._copies: dict[int, np.ndarray] | None = None
        # one patch for all: that of the largest contact (forces never reach a patch's edge,
        # so a larger patch changes nothing), with the shared realisation of the shares'
        # fluctuation on it
        self.frame = patch_for(self.semi_x, self.semi_y, positions, geom, layers) if n else None
        width = self.frame[2].rows if n else 0
        self.fluctuation = None
        if self.random and n:
            r_in, c_in = loaded_window(self.frame, geom)
            window = (r_in[0], r_in[-1] + 1, c_in[0], c_in[-1] + 1)
            self.fluctuation = Fluctuation(self.frame[2], window, rngs, sigma, kind, layers)
        samples = len(rngs)
        self.args = (positions, incline_radius, geom, layers)
        # envelopes of the contacts transferred so far, one row each (a contact and its copies
        # share one), grown as needed: most contacts of a set are never transferred
        self.rows = np.zeros((min(n, 16), samples, layers, width))
        self.slot = _full(n, -1, dtype=np.int64)
        self.used = 0
        self.layer_max = np.zeros((samples, layers))
        self.q_max = np.zeros(samples)
        self.depth = np.zeros((n, samples), dtype=np.int64)  # layers computed per contact
        self.peak = _full((n, samples), np.inf)  # largest envelope value per contact
        if n:
            # the most loaded contact, to full depth: every layer's maximum over the set
            self.step(self.order[:1], _full(samples, layers))

    def step(self, idx: np.ndarray, depths: np.ndarray) -> None:
        """Transfer the contacts ``idx`` down to layer ``depths[s]`` for each sample s (0: leave
        that sample as it is)."""
        depths = np.asarray(depths, dtype=np.int64)
        if self.fluctuation is None:  # one realisation: every sample is the same
            depths = _full(depths.shape, depths.max())
        env, lm, qm = contact_envelopes(
            self.semi_x[idx],
            self.semi_y[idx],
            self.p0[idx],
            *self.args,
            reduce_cols=True,
            depth=depths if self.fluctuation is not None else depths[:1],
            fluctuation=self.fluctuation,
            frame=self.frame,
            cap=self.cap[idx],
        )
        if env.shape[1] != self.rows.shape[1]:  # one realisation: env's one sample for all
            lm = np.broadcast_to(lm, self.layer_max.shape)
            qm = np.broadcast_to(qm, self.q_max.shape)
        new = int(np.count_nonzero(self.slot[idx] < 0))
        if self.used + new > self.rows.shape[0]:
            grown = np.zeros((max(2 * self.rows.shape[0], self.used + new), *self.rows.shape[1:]))
            grown[: self.used] = self.rows[: self.used]
            self.rows = grown
        self.layer_max = np.maximum(self.layer_max, lm)
        self.q_max = np.maximum(self.q_max, qm)
        # new contacts' rows, the transferred samples' envelopes (all on the set's patch), peaks
        # and depths, and the copies of the transferred representatives sharing their row
        self.used = _kernels_chain.record_steps(
            np.ascontiguousarray(idx, dtype=np.int64),
            depths,
            env,
            self.slot,
            self.rows,
            self.peak,
            self.depth,
            self.used,
            self._copy_of,
            self._copy_rep,
        )

    @property
    def copies(self) -> dict[int, np.ndarray]:
        """Representative -> the other contacts equal to it (1e-12), in descending load; only
        representatives with copies. Each group is a run of the descending order."""
        if self._copies is None:
            desc, group = self._groups
            counts = np.bincount(group, minlength=1) if group.size else np.zeros(0, np.int64)
            ends = np.cumsum(counts)
            self._copies = {
                int(desc[end - count]): desc[end - count + 1 : end]
                for count, end in zip(counts.tolist(), ends.tolist(), strict=True)
                if count > 1
            }
        return self._copies

    def members(self, first_other: int | None = None) -> np.ndarray:
        """Contacts each representative of :attr:`order` stands for: (n_order,) counts, or with
        ``first_other`` (n_order, 2) counts of contacts below it and at or above it."""
        desc, group = self._groups
        total = np.bincount(group, minlength=self.order.size)
        if first_other is None:
            return total
        below = np.bincount(group, weights=desc < first_other, minlength=self.order.size)
        return np.stack([below, total - below], axis=1)

    def computed(self) -> np.ndarray:
        """Indices of the contacts transferred so far (the others have zero envelopes)."""
        return np.nonzero((self.depth > 0).any(axis=1))[0]

    @property
    def env(self) -> np.ndarray:
        """(n, samples, layers, width): every contact's envelope, zeros where not transferred."""
        out = np.zeros((self.slot.size, *self.rows.shape[1:]))
        done = self.slot >= 0
        out[done] = self.rows[self.slot[done]]
        return out

    def ensure(self, floor: float) -> None:
        """Transfer, as deep as needed, every contact whose envelope can exceed ``floor``.

        Per sample (each has its own realisation, and dominance holds within one): layers
        below the deepest where the sample's maximum exceeds the floor are not transferred, and
        contacts after the first whose envelope stays at or below it are not either."""
        if self.order.size == 0:
            return
        above = self.layer_max > floor  # (samples, layers)
        needed = np.where(above.any(axis=1), self.layers - np.argmax(above[:, ::-1], axis=1), 0)
        active = needed > 0
        if not active.any():
            return
        # first guess of how far down the order envelopes exceed the floor: the peak-to-bound
        # ratio of the most loaded contact, a little optimistic; then small blocks to the end
        first = self.order[0]
        top = float(self.peak[first].max())
        ratio = top / self.bound[first] if self.bound[first] > 0 else 1.0
        guess = int(np.count_nonzero(self.bound[self.order] * ratio * 0.99 > floor))
        k, chunk = 0, max(guess, 1)
        while k < self.order.size:
            head = self.order[k]
            active &= ~(self.peak[head] <= floor)
            if not active.any() or (not self.random and self.bound[head] <= floor):
                return
            # with several samples each contact is a stack of fields: smaller blocks
            block = self.order[k : k + (min(chunk, 16) if self.random else chunk)]
            short = (self.depth[block] < needed) & active  # (block, samples)
            todo = block[short.any(axis=1)]
            if todo.size:
                # never shallower than what is there already
                depths = np.where(short.any(axis=0), needed, 0)
                depths = np.where(depths > 0, np.maximum(depths, self.depth[todo].max(axis=0)), 0)
                self.step(todo, depths)
            active &= ~(self.peak[block[-1]] <= floor)  # dominance: the rest stay below too
            if not active.any():
                return
            k += block.size
            chunk = 4


__all__ = [
    "Envelopes",
    "Fluctuation",
    "UniformSet",
    "contact_envelopes",
    "loaded_window",
    "patch_for",
    "reach_boxes",
    "surface_columns",
    "surface_rows",
]
