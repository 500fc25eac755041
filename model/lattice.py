"""The raceway's hcp particle lattice: geometry, first-layer forces, force transfer and bond
counts (docs/model.md sections 7, 8, 9; paper A eqs. A(24)-A(30)).

Lattice coordinates. Layer 1 (the surface) is an "A" layer, ABAB into the ring. In-plane
rows run along the rolling direction y; row j sits at axial position x = j h_r with
h_r = (sqrt(3)/2) d. Arrays hold a patch in *offset* coordinates ``[row, col]``: particle
(j, o) of an A layer is at x = j h_r, y = (o + (j mod 2)/2) d; a B layer is shifted by
(h_r/3, d/2). Array row 0 is always an even lattice row, so the parity of a row is the parity
of its array index.

Transfer (A(28), A(29)). In skew coordinates (i, j) with position i e1 + j e2,
e1 = (0, d), e2 = (h_r, d/2), a particle A(i, j) rests on nothing and passes its force to the
three B particles under it: B(i, j), B(i - 1, j), B(i, j - 1) (the B sites are the centroids of
the "up" triangles of A sites); a particle B(i, j) passes to A(i, j), A(i + 1, j), A(i, j + 1).
The shares are 1/3 + c_k eps with (c_1, c_2, c_3) = (1, 0, -1) (a + b + c = 0, A(29)).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from groovewear.model import _kernels

SQRT3_2 = math.sqrt(3.0) / 2.0
#: fluctuation coefficients (a, b, c) of A(29), a + b + c = 0
FLUCTUATION_COEFFICIENTS = np.array([1.0, 0.0, -1.0])


@dataclass(frozen=True)
class HcpGeometry:
    """Geometry of the hcp lattice of equal spheres of diameter d (docs/model.md 7).

    Attributes
    ----------
    d : particle diameter, in-plane spacing [m]
    row_spacing : (sqrt(3)/2) d [m]
    layer_spacing : h = d sqrt(2/3) [m]
    cell_area : surface cell area per particle A_p = (sqrt(3)/2) d^2 [m^2]
    cell_volume : Voronoi cell volume V_c = d^3 / sqrt(2) [m^3]
    """

    d: float

    # computed once per geometry (read many times a point); not fields: equality and hash are d's
    @functools.cached_property
    def row_spacing(self) -> float:
        return SQRT3_2 * self.d

    @functools.cached_property
    def layer_spacing(self) -> float:
        return self.d * math.sqrt(2.0 / 3.0)

    @functools.cached_property
    def cell_area(self) -> float:
        return SQRT3_2 * self.d**2

    @property
    def cell_volume(self) -> float:
        return self.d**3 / math.sqrt(2.0)

    def particle_mass(self, density: float) -> float:
        """m_p = rho V_c [kg]."""
        return density * self.cell_volume


# ---------------------------------------------------------------------------------------------
# first-layer forces (docs/model.md 8)


def _antiderivative(c2: np.ndarray, t: np.ndarray) -> np.ndarray:
    """G(t) = (t sqrt(c^2 - t^2) + c^2 arcsin(t/c)) / 2 at t clipped to [-c, c] (c2 = c^2 >= 0):
    G(t2) - G(t1) is the integral of sqrt(c^2 - t^2) over [t1, t2] within the ellipse."""
    c = np.sqrt(c2)
    t = np.minimum(np.maximum(t, -c), c)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(c > 0, t / np.where(c > 0, c, 1.0), 0.0)
    g = 0.5 * (t * np.sqrt(np.maximum(c2 - t * t, 0.0)) + c2 * np.arcsin(ratio))
    # the whole chord exactly: sqrt(c2 - c*c) at the clip is one rounding (~1e-8 c), not 0
    return np.where(t >= c, c2 * (np.pi / 4.0), np.where(t <= -c, -c2 * (np.pi / 4.0), g))


def _truncated_antiderivative(c2: np.ndarray, t: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Antiderivative of min(sqrt(c^2 - t^2), s) at t clipped to [-c, c]: the chord of the
    truncated Hertz field (docs/model.md 16.2), flat at s for |t| < t_s = sqrt(c^2 - s^2)."""
    c = np.sqrt(c2)
    t = np.minimum(np.maximum(t, -c), c)
    t_s = np.sqrt(np.maximum(c2 - s * s, 0.0))
    g_s = _antiderivative(c2, t_s)
    g = _antiderivative(c2, t)
    return np.where(
        t <= -t_s, g, np.where(t < t_s, -g_s + s * (t + t_s), g - 2.0 * g_s + 2.0 * s * t_s)
    )


def _segment_integral(
    c2: np.ndarray, t1: np.ndarray, t2: np.ndarray, s: np.ndarray | float = 1.0
) -> np.ndarray:
    """Integral of min(sqrt(c^2 - t^2), s) over [t1, t2] clipped to [-c, c] (c2 = c^2 >= 0)."""
    return _truncated_antiderivative(c2, t2, s) - _truncated_antiderivative(c2, t1, s)


def cell_forces(
    semi_x: np.ndarray,
    semi_y: np.ndarray,
    p0: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    row_spacing: float,
    d: float,
    nodes: int = 8,
    cap: np.ndarray | float = 1.0,
) -> np.ndarray:
    """Integral of the Hertz pressure over each particle's surface cell, q_k (docs/model.md 8, A(26)).

    With ``cap`` = s < 1 the field is the truncated Hertz field p0 min(sqrt(1 - x^2/sx^2 -
    y^2/sy^2), s) of docs/model.md 16.2 (pass the enlarged semi-axes).

    The cell is the parallelogram spanned by e1 = (0, d) and e2 = (h_r, d/2) centred on the
    particle (same area as the hexagonal Voronoi cell, and it tiles the plane, so the cell forces
    add up to the contact load). Along y the pressure is integrated exactly; across x,
    Gauss-Legendre with ``nodes`` nodes over the part of the cell that the ellipse covers, so that
    a contact much narrower than a cell is integrated as accurately as a wide one.

    Parameters
    ----------
    semi_x, semi_y : semi-axes of the contact ellipse along x (across) and y (rolling) [m],
        broadcastable against x, y
    p0 : peak pressure [Pa]
    x, y : particle centres relative to the contact centre [m]
    row_spacing : h_r [m]
    d : particle diameter [m]
    nodes : Gauss-Legendre nodes across the cell [-]

    Returns
    -------
    q : force on each particle [N], the broadcast shape of the inputs
    """
    t_k, w_k = np.polynomial.legendre.leggauss(nodes)
    # cell coordinate v in [-1/2, 1/2] across x, clipped to the ellipse's extent |x| < semi_x
    v_lo = np.maximum(-0.5, (-semi_x - x) / row_spacing)
    v_hi = np.minimum(0.5, (semi_x - x) / row_spacing)
    half = np.maximum(v_hi - v_lo, 0.0) / 2.0
    mid = (v_hi + v_lo) / 2.0
    total = 0.0
    for t, w in zip(t_k, w_k, strict=True):
        v = mid + half * t
        xs = x + v * row_spacing
        c2 = np.maximum(1.0 - (xs / semi_x) ** 2, 0.0)
        yc = y + v * d / 2.0
        t1 = (yc - d / 2.0) / semi_y
        t2 = (yc + d / 2.0) / semi_y
        # p = p0 sqrt(c^2 - t^2) with t = y / semi_y: integral dy = semi_y * integral dt
        total = total + (w * half) * semi_y * _segment_integral(c2, t1, t2, cap)
    return p0 * total * row_spacing


@functools.lru_cache(maxsize=8)
def _gauss_legendre(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(nodes)


def cell_forces_grid(
    semi_x: np.ndarray,
    semi_y: np.ndarray,
    p0: np.ndarray,
    x_rows: np.ndarray,
    y_left: np.ndarray,
    cols: int,
    row_spacing: float,
    d: float,
    nodes: int = 8,
    cap: np.ndarray | float = 1.0,
) -> np.ndarray:
    """:func:`cell_forces` on a patch: rows of ``cols`` adjacent cells, so that the exact
    y-integrals share the antiderivative at the cells' common edges (compiled:
    model._kernels.cell_forces_into).

    Parameters
    ----------
    semi_x, semi_y, p0 : as :func:`cell_forces`, shape (n, 1, 1, 1)
    x_rows : particle x of each row relative to the contact centre, shape (1, 1, rows, 1) [m]
    y_left : y of column 0's particle relative to the contact centre, (1 or n, positions,
        rows, 1) [m]
    cols : cells per row [-]

    Returns
    -------
    q : (n, positions, rows, cols) [N]
    """
    semi_x = np.ascontiguousarray(semi_x, dtype=float).reshape(-1)
    x_rows = np.ascontiguousarray(x_rows, dtype=float).reshape(-1)
    y_left = np.asarray(y_left, dtype=float)
    y_left = np.ascontiguousarray(y_left.reshape(y_left.shape[:3]))
    n, positions, rows = semi_x.size, y_left.shape[1], x_rows.size
    out = np.zeros((n, positions, rows, cols))
    t_k, w_k = _gauss_legendre(nodes)
    _kernels.cell_forces_into(
        semi_x,
        np.ascontiguousarray(semi_y, dtype=float).reshape(-1),
        np.ascontiguousarray(p0, dtype=float).reshape(-1),
        np.ascontiguousarray(np.broadcast_to(np.asarray(cap, float).reshape(-1), (n,))),
        x_rows,
        y_left,
        np.ones(rows),
        row_spacing,
        d,
        t_k,
        w_k,
        out,
        0,
        0,
        cols,
    )
    return out


# ---------------------------------------------------------------------------------------------
# transfer down the lattice (docs/model.md 9, A(28), A(29))


@dataclass(frozen=True)
class Patch:  # hashable: Transfer objects are cached per patch
    """A rectangular patch of lattice sites in offset coordinates around a contact.

    Attributes
    ----------
    rows, cols : array shape [-]
    row0 : lattice row of array row 0 (even) [-]
    col0 : column of array column 0 [-]
    """

    rows: int
    cols: int
    row0: int
    col0: int

    def a_positions(self, geom: HcpGeometry) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the A-layer sites, each of shape (rows, cols) [m]."""
        j = self.row0 + np.arange(self.rows)[:, None]
        o = self.col0 + np.arange(self.cols)[None, :]
        x = j * geom.row_spacing + 0.0 * o
        y = (o + (j % 2) / 2.0) * geom.d
        return x, y


def patch_around(half_x: float, half_y: float, layers: int, geom: HcpGeometry) -> Patch:
    """The patch holding a contact within |x| <= half_x, |y| <= half_y plus the spread of the
    transfer through ``layers`` layers (one row and one column per two layers, and one more),
    so that no force reaches the patch boundary."""
    pad = layers // 2 + 2
    jmax = math.ceil(half_x / geom.row_spacing) + pad
    jmax += jmax % 2  # row0 = -jmax is even
    omax = math.ceil(half_y / geom.d) + pad
    return _patch(2 * jmax + 1, 2 * omax + 1, -jmax, -omax)


@functools.lru_cache(maxsize=1024)
def _patch(rows: int, cols: int, row0: int, col0: int) -> Patch:
    """One Patch object per size (the per-patch caches find it by identity)."""
    return Patch(rows=rows, cols=cols, row0=row0, col0=col0)


@functools.lru_cache(maxsize=256)
def transfer_for(patch: Patch, layers: int) -> Transfer:
    """A cached :class:`Transfer` on a full (unmasked) patch."""
    return Transfer(patch, layers)


class Transfer:
    """Layer-by-layer force transfer on a patch (docs/model.md 9).

    Each particle of layer m passes its force to the three particles beneath it with shares
    f_k = 1/3 + c_k eps (A(29)), clipped to [0, 1] and renormalised over the receiving particles
    that exist: at the lattice boundary a particle passes its whole force to the one neighbour
    left. Force is conserved exactly on every layer.

    Parameters
    ----------
    patch : Patch
    mask : optional boolean array (layers, rows, cols): which sites exist (default: all)
    """

    def __init__(self, patch: Patch, layers: int, mask: np.ndarray | None = None):
        self.patch = patch
        self.layers = layers
        shape = (patch.rows, patch.cols)
        self.mask = np.ones((layers, *shape), dtype=bool) if mask is None else mask.astype(bool)
        self._equal: np.ndarray | None = None
        #: (layers - 1, 3, rows, cols): which receivers exist, per layer m -> m + 1
        #: (``_kernels.receivers_valid``, which lists the receivers)
        self.valid = np.empty((max(layers - 1, 0), 3, *shape), dtype=bool)
        _kernels.receivers_valid(np.ascontiguousarray(self.mask), self.valid)

    def shares(self, m: int, eps: np.ndarray | None) -> np.ndarray:
        """Shares (3, ..., rows, cols) of layer m's particles to their three receivers; eps is
        None (equal shares) or an array (..., rows, cols) of fluctuations."""
        if eps is None:
            return self.equal_shares()[0, m]
        eps = np.asarray(eps, dtype=float)
        flat = np.ascontiguousarray(eps).reshape(-1, 1, *eps.shape[-2:])
        out = np.empty((flat.shape[0], 1, 3, *eps.shape[-2:]))
        _kernels.shares_into(self.valid[m : m + 1], flat, True, out, self.whole()[:1])
        return np.moveaxis(out[:, 0], 1, 0).reshape(3, *eps.shape)

    def equal_shares(self) -> np.ndarray:
        """:meth:`shares_all` without fluctuation, computed once."""
        if self._equal is None:
            self._equal = self.shares_all(None)
        return self._equal

    def whole(self) -> np.ndarray:
        """(layers - 1, 4) boxes (r0, r1, c0, c1), each the whole patch."""
        box = [0, self.patch.rows, 0, self.patch.cols]
        return np.array([box] * max(self.layers - 1, 1), dtype=np.int64)

    def shares_all(self, eps: np.ndarray | None, boxes: np.ndarray | None = None) -> np.ndarray:
        """Shares of every layer, (samples, layers - 1, 3, rows, cols), for fluctuations eps
        (samples, layers - 1, rows, cols) or None (one sample of equal shares). With ``boxes``
        (layers - 1, 4), only inside layer m's box (r0, r1, c0, c1): the rest is left unset,
        for particles that no force reaches."""
        shape = (self.layers - 1, self.patch.rows, self.patch.cols)
        has_eps = eps is not None
        eps = np.ascontiguousarray(eps, dtype=float) if has_eps else np.zeros((1, *shape))
        out = (np.zeros if boxes is None else np.empty)((eps.shape[0], shape[0], 3, *shape[1:]))
        boxes = self.whole() if boxes is None else np.ascontiguousarray(boxes, dtype=np.int64)
        _kernels.shares_into(self.valid, eps, has_eps, out, boxes)
        return out

    def step(self, F: np.ndarray, m: int, shares: np.ndarray) -> np.ndarray:
        """Forces of layer m + 1 from layer m's forces F (..., rows, cols), A(28); shares
        (3, ..., rows, cols) may lack leading axes of F. Shares to receivers outside the patch
        are zero (see :meth:`shares`), so nothing is dropped."""
        F = np.asarray(F, dtype=float)
        missing = F.ndim + 1 - shares.ndim
        sh = shares.reshape(3, *([1] * missing), *shares.shape[1:])
        sh = np.broadcast_to(sh, (3, *F.shape)).reshape(3, -1, *F.shape[-2:])
        flat = np.ascontiguousarray(F).reshape(-1, *F.shape[-2:])
        out = np.empty_like(flat)
        _kernels.step_batch(flat, np.ascontiguousarray(sh), m % 2 == 0, out)
        return out.reshape(F.shape)


# ---------------------------------------------------------------------------------------------
# bonds (for the broken-bond fraction, docs/model.md 12)


def bonds_touching(shed: np.ndarray, periodic_cols: bool = False) -> np.ndarray:
    """Number of bonds with at least one shed end, per leading index (compiled:
    model._kernels.shed_stats).

    Parameters
    ----------
    shed : boolean array (..., layers, rows, cols) in offset coordinates
    periodic_cols : treat the column axis as periodic (a field uniform along the rolling
        direction is stored as one column: every bond along a row then joins two particles of
        the same state)

    Each bond is counted once: three in-plane directions (e1, e2, e2 - e1) and three bonds from
    each particle to the layer below (none below the last layer: the lattice ends there).
    """
    S = np.asarray(shed, dtype=bool)
    lead, layers = S.shape[:-3], S.shape[-3]
    V = np.ascontiguousarray(S.reshape(-1, 1, *S.shape[-3:]), dtype=float)
    per_layer = np.zeros((V.shape[0], 1, layers), dtype=np.int64)
    bonds = np.zeros((V.shape[0], 1), dtype=np.int64)
    everything = np.arange(V.shape[0])
    _kernels.shed_stats(V, everything, 0.5, np.array([layers]), periodic_cols, per_layer, bonds)
    return bonds[:, 0].reshape(lead)
