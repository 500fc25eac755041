"""Particle packing of the groove-end and edge region (docs/dem.md).

Local frame of the groove: x along the rolling direction (the raceway unrolled; x = 0 is the
groove's entry end edge and x = L_g its exit end edge), y axial, z radial toward the bearing axis
(up, toward the ball), z = 0 at the groove bottom. The outer raceway groove is the circle of
radius ro about (y, z) = (0, ro); the ring material lies outside it. The recess is the column
0 < x < L_g, |y| < w/2 (deeper than the packed shell). Its four edges are rounded with the fillet
radius r_e by the rounded intersection of the two signed distances (exact for perpendicular
faces; the raceway meets the recess wall at 90 deg minus the groove slope, 26 deg at the
defaults, so the fillet there is approximate).

Particles of diameter d sit on a hexagonal close packed lattice (layers normal to z, ABAB)
wherever they lie wholly inside the solid and within ``depth`` of its surface; those in the
deepest layer and those within one diameter of the region's box faces are held fixed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def raceway_distance(y: np.ndarray, z: np.ndarray, ro: float) -> np.ndarray:
    """Signed distance to the outer raceway groove surface, negative in the ring [m]."""
    return ro - np.hypot(y, z - ro)


def recess_distance(x: np.ndarray, y: np.ndarray, length: float, width: float) -> np.ndarray:
    """Signed distance to the recess column 0 < x < length, |y| < width / 2 (negative inside) [m]."""
    qx = np.abs(x - length / 2.0) - length / 2.0
    qy = np.abs(y) - width / 2.0
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
    return outside + np.minimum(np.maximum(qx, qy), 0.0)


def solid_distance(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    ro: float,
    length: float,
    width: float,
    fillet: float,
) -> np.ndarray:
    """Signed distance to the ring surface with the recess cut out and its edges rounded by
    ``fillet`` (negative inside the ring material) [m]."""
    a = raceway_distance(y, z, ro)
    b = -recess_distance(x, y, length, width)
    ua = np.maximum(fillet + a, 0.0)
    ub = np.maximum(fillet + b, 0.0)
    return np.minimum(-fillet, np.maximum(a, b)) + np.hypot(ua, ub)


@dataclass(frozen=True)
class Packing:
    """The packed particles.

    Attributes
    ----------
    pos : centres [m], shape (N, 3)
    fixed : held fixed (boundary), shape (N,)
    diameter : d [m]
    groove_length : L_g, recess length in the local frame [m]
    box : (x_min, x_max, y_half) of the region [m]
    """

    pos: np.ndarray
    fixed: np.ndarray
    diameter: float
    groove_length: float
    box: tuple[float, float, float]

    @property
    def count(self) -> int:
        return int(self.pos.shape[0])


def hcp_lattice(lo: np.ndarray, hi: np.ndarray, d: float) -> np.ndarray:
    """hcp lattice points (rows along x, ABAB layers along z) filling the box lo..hi [m]."""
    h = d * math.sqrt(2.0 / 3.0)
    row = d * math.sqrt(3.0) / 2.0
    nz = int(math.ceil((hi[2] - lo[2]) / h)) + 1
    ny = int(math.ceil((hi[1] - lo[1]) / row)) + 2
    nx = int(math.ceil((hi[0] - lo[0]) / d)) + 2
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    x = lo[0] + d * (i + 0.5 * (j % 2) + 0.5 * (k % 2))
    y = lo[1] + row * (j + (k % 2) / 3.0)
    z = hi[2] - h * k  # layer 0 at the top
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    inside = np.all((pts >= lo - 1e-12) & (pts <= hi + 1e-12), axis=1)
    return pts[inside]


def pack_region(
    d: float,
    ro: float,
    width: float,
    fillet: float,
    groove_length: float,
    outside_length: float,
    half_width: float,
    depth: float,
) -> Packing:
    """Pack the region x in [-outside, L_g + outside], |y| <= half_width, within ``depth`` of
    the surface.

    Parameters
    ----------
    d : particle diameter [m]; ro : outer groove curvature radius [m]
    width : recess width w [m]; fillet : edge radius r_e [m]
    groove_length : L_g [m]; outside_length : raceway packed beyond each end [m]
    half_width : axial half-width of the region [m]; depth : shell depth [m]
    """
    r = d / 2.0
    x_min, x_max = -outside_length, groove_length + outside_length
    z_top = ro - math.sqrt(max(ro**2 - half_width**2, 0.0))
    lo = np.array([x_min, -half_width, -depth - d])
    hi = np.array([x_max, half_width, z_top])
    pts = hcp_lattice(lo, hi, d)
    sd = solid_distance(pts[:, 0], pts[:, 1], pts[:, 2], ro, groove_length, width, fillet)
    keep = (sd <= -r) & (sd >= -depth)
    pts = pts[keep]
    sd = sd[keep]
    h = d * math.sqrt(2.0 / 3.0)
    fixed = (
        (sd < -(depth - h))
        | (pts[:, 0] < x_min + d)
        | (pts[:, 0] > x_max - d)
        | (np.abs(pts[:, 1]) > half_width - d)
    )
    return Packing(pts, fixed, d, groove_length, (x_min, x_max, half_width))
