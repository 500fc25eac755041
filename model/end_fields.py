"""The groove ends' lattice loading (docs/model.md sections 6, 8, 16.3 and 16.5).

Each end edge, and the entry's landing on the two side edges, is a local patch of the lattice
(:func:`end_sites`): its quasi-static contact along the path over the fillet and its impact,
each field truncated at the ring's hardness (16.2), transferred down the lattice with the
machinery of :mod:`model.envelopes`; each particle keeps its largest force (:func:`end_envelopes`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from groovewear.model import _kernels
from groovewear.model.ends import EndEdge
from groovewear.model.envelopes import (
    Fluctuation,
    _cell_forces_into,
    _full,
    contact_envelopes,
    loaded_window,
    patch_for,
)
from groovewear.model.lattice import HcpGeometry, Patch, transfer_for


def _union_patch(patches) -> Patch:
    """The smallest patch holding patches that are all centred on row 0 and column 0."""
    return Patch(
        rows=max(p.rows for p in patches),
        cols=max(p.cols for p in patches),
        row0=min(p.row0 for p in patches),
        col0=min(p.col0 for p in patches),
    )


@dataclass
class EndFields:
    """Envelopes of the end-edge patches (docs/model.md 6, 8): per end and alignment of the
    lattice with the contact path, the larger of the quasi-static contact's and the impact's
    force of every particle.

    local : (ends x alignments, samples, layers, rows, cols) envelopes, one block of alignments
        per end of ``ends`` (a property: see ``deep``)
    layer_max, q_max : (samples, layers) and (samples,) maxima over them
    weight : ring particles each particle of ``local`` counts, 1 / alignments
    ends : the end ("entry" or "exit") of each block of ``local``
    surface : (end, (alignments, rows, cols) layer-1 field of its quasi-static contact) for the
        surface laws (docs/model.md 11, "Surface columns"); empty for ``threshold``
    deep : None, or for a surface law without fluctuation (which reads layer 1 and the
        layers' maxima only) the call that computes ``local`` when it is first read (the same
        arithmetic: :func:`end_envelopes` for ``threshold``); ``_local`` is then None
    """

    _local: np.ndarray | None
    layer_max: np.ndarray
    q_max: np.ndarray
    weight: float
    ends: tuple[str, ...]
    surface: list[tuple[str, np.ndarray]]
    deep: Callable[[], EndFields] | None = None

    @property
    def local(self) -> np.ndarray:
        if self._local is None:
            self._local = self.deep()._local
            self.deep = None
        return self._local


def end_sites(ends: tuple[EndEdge, EndEdge]) -> list[tuple[str, list[tuple]]]:
    """The local patches of the groove ends (docs/model.md 6, 16.3, 16.5) as (part, contacts),
    each contact (semi_x, semi_y, p0, cap, quasi_static): the entry end edge's quasi-static
    contact; the exit end edge's quasi-static contact and its impact, which load the same
    particles; the entry's landing on each of the two side edges, near the entry (part
    "entry": the entry's outputs are its end edge plus the landing, 16.5)."""
    entry, exit_ = ends
    sites = []
    for end in (entry, exit_):
        contacts = [(end.semi_x, end.semi_y, end.p0, end.cap, True)]
        if end.impact_sites == 1:
            imp = end.impact
            contacts.append((imp.semi_x, imp.semi_y, imp.p0_elastic, imp.cap, False))
        sites.append((end.name, contacts))
    for end in (entry, exit_):
        if end.impact_sites == 2:
            imp = end.impact
            contact = (imp.semi_x, imp.semi_y, imp.p0_elastic, imp.cap, False)
            sites.extend((end.name, [contact]) for _ in range(2))
    return sites


def _ends_together(jobs, loaded, local, geom, layers) -> tuple[np.ndarray, np.ndarray, list]:
    """The jobs of :func:`end_envelopes` without fluctuation, quasi-static ones or impacts (the
    same positions per contact), at once: each job's cell forces on the patch of the whole
    ``local`` block instead of its own (its own is centred in it, so these are the same sites,
    rows and columns, and the same values; the block's margin stays zero), then every job's
    contacts down the lattice in one kernel call through the block's equal shares (interior
    shares are the same on any patch, and force never reaches a patch's edge), each into its
    site's block of ``local`` (docs/model.md 8, 9). Returns (layer_max, q_max, [(site, first
    row of its block in local)])."""
    if not jobs:
        return np.zeros((1, layers)), np.zeros(1), []
    n_align = jobs[0][1][0].size
    block = _union_patch([job[3][2] for job in jobs] + [local_patch(local)])
    n_pos = np.shape(jobs[0][2])[-1]
    q = np.zeros((len(jobs) * n_align, n_pos, block.rows, block.cols))
    target = np.empty(len(jobs) * n_align, dtype=np.int64)
    blocks = []
    for g, (site_index, one, positions, frame, _) in enumerate(jobs):
        patch = frame[2]
        r_in, c_in = loaded_window(frame, geom)
        dr, dc = patch.row0 - block.row0, patch.col0 - block.col0
        k = loaded.index(site_index) * n_align
        target[g * n_align : (g + 1) * n_align] = np.arange(k, k + n_align)
        blocks.append((site_index, k))
        rows = slice(g * n_align, (g + 1) * n_align)
        _cell_forces_into(
            q[rows], *one[:3], positions, None, geom, block, r_in + dr, c_in + dc, one[3]
        )
    shares = transfer_for(block, layers).equal_shares()
    layer_max = np.zeros((shares.shape[0], layers))
    depths = _full(shares.shape[0], layers)
    _kernels.envelopes_to(q, shares, depths, local, target, layer_max)
    # the largest first-layer force: layer 1's maximum, which the kernel takes over every
    # non-zero force from zero (q.max(): forces are non-negative, and q holds zeros)
    return layer_max, layer_max[:, 0].copy(), blocks


def local_patch(local: np.ndarray) -> Patch:
    """The patch of an end-edge block of (rows, cols) (:func:`end_envelopes`): centred on row 0
    and column 0, every patch of its jobs centred in it."""
    rows, cols = local.shape[-2:]
    return Patch(rows=rows, cols=cols, row0=-(rows // 2), col0=-(cols // 2))


def end_envelopes(
    ends: tuple[EndEdge, EndEdge],
    path: np.ndarray,
    alignments: np.ndarray,
    geom: HcpGeometry,
    layers: int,
    rngs: list[np.random.Generator],
    sigma: float,
    kind: str,
    surface_law: bool,
) -> EndFields:
    """Lattice loading of the groove ends (docs/model.md 6, 16): on each local patch of
    :func:`end_sites`, its quasi-static contact at the positions ``alignments[:, None] +
    path[None, :]`` and its impact at the path's start (``alignments``), every contact and
    alignment on one patch centred on the contact, each field truncated at the ring's hardness
    (16.2). The contacts of one patch load the same particles: one realisation of the lattice's
    fluctuation (``sigma``, ``kind``, drawn from ``rngs`` after the uniform sets') per patch, on
    a patch holding all. ``surface_law``: keep layer 1 of the quasi-static contacts apart."""
    n_align = alignments.size
    n_samples = len(rngs)
    sites = end_sites(ends)
    jobs = []  # (site, semi-axes, peak pressure and cap per alignment, positions, frame, static)
    for site_index, (_, contacts) in enumerate(sites):
        for sx, sy, p0, cap, quasi_static in contacts:
            positions = alignments[:, None] + path[None, :] if quasi_static else alignments[:, None]
            if p0 > 0:
                one = tuple(_full(n_align, v) for v in (sx, sy, p0, cap))
                frame = patch_for(sx, sy, positions, geom, layers)  # the alignments' extents
                jobs.append((site_index, one, positions, frame, quasi_static))
    loaded = sorted({job[0] for job in jobs})
    rows = max((job[3][2].rows for job in jobs), default=1)
    cols = max((job[3][2].cols for job in jobs), default=1)
    # the contacts of one patch load the same particles: one realisation of the lattice's
    # fluctuation per patch, on a patch holding them all
    fluctuations = {}
    if sigma > 0:
        for site_index in loaded:
            frames = [job[3] for job in jobs if job[0] == site_index]
            master = _union_patch([frame[2] for frame in frames])
            boxes = []
            for frame in frames:
                r_in, c_in = loaded_window(frame, geom)
                dr, dc = frame[2].row0 - master.row0, frame[2].col0 - master.col0
                boxes.append((r_in[0] + dr, r_in[-1] + 1 + dr, c_in[0] + dc, c_in[-1] + 1 + dc))
            box = np.array(boxes)
            window = (box[:, 0].min(), box[:, 1].max(), box[:, 2].min(), box[:, 3].max())
            fluctuations[site_index] = Fluctuation(master, window, rngs, sigma, kind, layers)
    # per patch and alignment, every contact's patch centred on one shape; each particle
    # keeps its largest force. A surface law without fluctuation reads layer 1 and each
    # layer's maximum only: layer 1 kept (the kernel keeps every layer's maximum), the whole
    # envelope computed if it is read (EndFields.deep)
    lazy = surface_law and not fluctuations and bool(jobs)
    local = np.zeros((len(loaded) * n_align, n_samples, 1 if lazy else layers, rows, cols))
    layer_max = np.zeros((n_samples, layers))
    q_max = np.zeros(n_samples)
    surface = []  # (part, layer-1 field of its quasi-static contact) for the surface laws
    if not fluctuations and jobs:
        for quasi_static in (True, False):
            lm, qm, blocks = _ends_together(
                [job for job in jobs if job[4] == quasi_static], loaded, local, geom, layers
            )
            layer_max = np.maximum(layer_max, lm)
            q_max = np.maximum(q_max, qm)
            if surface_law and quasi_static:
                surface = [(sites[e][0], local[k : k + n_align, 0, 0].copy()) for e, k in blocks]
        jobs = []  # all done
    for site_index, one, positions, frame, quasi_static in jobs:
        patch = frame[2]
        k = loaded.index(site_index) * n_align
        r0, c0 = (rows - patch.rows) // 2, (cols - patch.cols) // 2
        view = local[k : k + n_align, :, :, r0 : r0 + patch.rows, c0 : c0 + patch.cols]
        _, lm, qm = contact_envelopes(
            *one[:3],
            positions,
            None,
            geom,
            layers,
            reduce_cols=False,
            fluctuation=fluctuations.get(site_index),
            out=view,
            frame=frame,
            cap=one[3],
        )
        layer_max = np.maximum(layer_max, lm)
        q_max = np.maximum(q_max, qm)
        if surface_law and quasi_static:
            # a patch's quasi-static contact comes first into its zeroed block: layer 1 of the
            # block is its field alone, the same for every sample
            surface.append((sites[site_index][0], local[k : k + n_align, 0, 0].copy()))
    deep = None
    if lazy:
        args = (ends, path, alignments, geom, layers, rngs, sigma, kind)
        deep = functools.partial(end_envelopes, *args, surface_law=False)
    return EndFields(
        None if lazy else local,
        layer_max=layer_max,
        q_max=q_max,
        weight=1.0 / n_align,
        ends=tuple(sites[e][0] for e in loaded),
        surface=surface,
        deep=deep,
    )


__all__ = ["EndFields", "end_envelopes", "end_sites", "local_patch"]
