"""Parallel bonds (Potyondy & Cundall 2004) between the groove particles (docs/dem.md).

A bond between particles i and j is a cylinder of radius R_b = lambda min(r_i, r_j) acting in
parallel with their contact, with area A = pi R_b^2, moment of inertia I = pi R_b^4 / 4 and polar
moment J = 2 I, normal and shear stiffness per area k_n = E_c / L and k_s = k_n / ratio ([PC] 2.2).

This implementation uses the small-displacement *total* form of the bond ([PC] eqs. 7-12 written
for the displacement and rotation since bonding, rather than their increments): with
u = x - x_0 and theta the particle rotation since bonding,

    Delta  = (u_j + theta_j x (-r_j n0)) - (u_i + theta_i x (r_i n0))   relative displacement
    d_n = Delta . n0,  d_s = Delta - d_n n0                             normal and shear parts
    F_n = k_n A d_n n0,  F_s = k_s A d_s                                 on i (-: on j)
    dth = theta_j - theta_i,  th_n = dth . n0,  th_s = dth - th_n n0
    M_i = k_n I th_s + k_s J th_n n0 + (r_i n0) x F_s                     on i
    sigma = k_n d_n + k_n R_b |th_s|,  tau = k_s |d_s| + k_s R_b |th_n|   ([PC] eq. 13)

so the bond is an exact quadratic potential (energy conserving under velocity Verlet) and breaks
once for all when sigma > sigma_c or tau > tau_c. The total form is valid while the rotations
stay small, which holds until the bonds break (strains of order 1e-2). Viscous dashpots with
critical ratio zeta damp the bond in parallel (c = 2 zeta sqrt(m_eff k A)).

.. [PC] Potyondy, D. O., Cundall, P. A. (2004). Int. J. Rock Mech. Min. Sci. 41(8): 1329-1364.
   doi:10.1016/j.ijrmms.2004.09.011
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np
from scipy.spatial import cKDTree


class Bonds(NamedTuple):
    """Bond arrays (one entry per bond, each bond once); a NamedTuple, so the numba kernels take
    it as one argument.

    Attributes
    ----------
    i, j : particle indices [-]
    n0 : unit vector i -> j at bonding [-], shape (B, 3)
    area, inertia, polar : A [m^2], I [m^4], J [m^4]
    radius : R_b [m]
    kn, ks : normal and shear stiffness per area [Pa/m]
    sigma_c, tau_c : tensile and shear strength [Pa]
    damp_n, damp_s : dashpot coefficients [N s/m]
    intact : bond still holds
    break_step : step at which it broke (-1: intact)
    sigma_max, tau_max : largest tensile and shear stress since the last reset [Pa] (the
        per-pass fatigue damage of docs/dem.md, Damage)
    """

    i: np.ndarray
    j: np.ndarray
    n0: np.ndarray
    area: np.ndarray
    inertia: np.ndarray
    polar: np.ndarray
    radius: np.ndarray
    kn: np.ndarray
    ks: np.ndarray
    sigma_c: np.ndarray
    tau_c: np.ndarray
    damp_n: np.ndarray
    damp_s: np.ndarray
    intact: np.ndarray
    break_step: np.ndarray
    sigma_max: np.ndarray
    tau_max: np.ndarray

    @property
    def count(self) -> int:
        return int(self.i.size)


def bond_pairs(pos: np.ndarray, radius: np.ndarray, tolerance: float = 1e-3) -> np.ndarray:
    """Pairs of particles touching within ``tolerance`` (relative) at bonding, shape (B, 2)."""
    tree = cKDTree(pos)
    pairs = tree.query_pairs(r=2.0 * float(radius.max()) * (1.0 + tolerance), output_type="ndarray")
    if pairs.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    dist = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1)
    gap = dist - radius[pairs[:, 0]] - radius[pairs[:, 1]]
    keep = gap <= tolerance * (radius[pairs[:, 0]] + radius[pairs[:, 1]])
    return np.sort(pairs[keep].astype(np.int64), axis=1)


@dataclass(frozen=True)
class BondSpec:
    """Constants of the parallel bonds ([PC] 2.2; defaults of docs/dem.md in
    :class:`model.dem.parameters.DemParams`).

    Attributes
    ----------
    modulus : bond modulus E_c [Pa]; k_n = E_c / L. None: the particles' Young's modulus
    stiffness_ratio : k_n / k_s [-]
    radius_ratio : lambda [-]
    tensile_strength, shear_strength : sigma_c, tau_c [Pa]
    damping : critical damping ratio of the bond dashpots [-]
    strength_scatter : coefficient of variation of the strengths [-]
    seed : seed of the scatter
    """

    modulus: float | None = None
    stiffness_ratio: float = 2.5
    radius_ratio: float = 1.0
    tensile_strength: float = math.inf
    shear_strength: float = math.inf
    damping: float = 0.0
    strength_scatter: float = 0.0
    seed: int = 0


def make_bonds(
    pos: np.ndarray,
    radius: np.ndarray,
    mass: np.ndarray,
    fixed: np.ndarray,
    pairs: np.ndarray,
    spec: BondSpec,
) -> Bonds:
    """Parallel bonds on the given pairs (bonds between two fixed particles are left out).

    Parameters
    ----------
    pos : particle centres [m], radius : radii [m], mass : masses [kg], fixed : held fixed
    pairs : (B, 2) particle indices
    spec : the bonds' constants (``spec.modulus`` must be set)
    """
    if spec.modulus is None:
        raise ValueError("make_bonds: spec.modulus must be set")
    modulus, damping = spec.modulus, spec.damping
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    keep = ~(fixed[pairs[:, 0]] & fixed[pairs[:, 1]])
    pairs = pairs[keep]
    i, j = pairs[:, 0].copy(), pairs[:, 1].copy()
    d = pos[j] - pos[i]
    L = np.linalg.norm(d, axis=1)
    n0 = d / L[:, None]
    Rb = spec.radius_ratio * np.minimum(radius[i], radius[j])
    area = np.pi * Rb**2
    inertia = np.pi * Rb**4 / 4.0
    kn = modulus / L
    ks = kn / spec.stiffness_ratio
    m_eff = np.where(
        fixed[i], mass[j], np.where(fixed[j], mass[i], mass[i] * mass[j] / (mass[i] + mass[j]))
    )
    damp_n = 2.0 * damping * np.sqrt(m_eff * kn * area)
    damp_s = 2.0 * damping * np.sqrt(m_eff * ks * area)
    rng = np.random.default_rng(spec.seed)
    if spec.strength_scatter > 0:
        scale_t = np.clip(rng.normal(1.0, spec.strength_scatter, i.size), 0.0, None)
        scale_s = np.clip(rng.normal(1.0, spec.strength_scatter, i.size), 0.0, None)
    else:
        scale_t = scale_s = np.ones(i.size)
    return Bonds(
        i=i,
        j=j,
        n0=n0,
        area=area,
        inertia=inertia,
        polar=2.0 * inertia,
        radius=Rb,
        kn=kn,
        ks=ks,
        sigma_c=spec.tensile_strength * scale_t,
        tau_c=spec.shear_strength * scale_s,
        damp_n=damp_n,
        damp_s=damp_s,
        intact=np.ones(i.size, dtype=np.bool_),
        break_step=np.full(i.size, -1, dtype=np.int64),
        sigma_max=np.zeros(i.size),
        tau_max=np.zeros(i.size),
    )


@nb.njit(cache=True, fastmath=True)
def _bond_deformation(b, pos, pos0, theta, radius, bi, bj, n0):
    """Bond b's relative displacement of its two contact points (dx, dy, dz), its normal part dn
    (along the bond's axis n0) and the relative rotation (wx, wy, wz) of its particles.

    The contact points sit at c_i = r_i n0 from particle i and c_j = -r_j n0 from j; each moves
    with its particle's displacement from its bonded position plus theta x c."""
    i = bi[b]
    j = bj[b]
    nx, ny, nz = n0[b, 0], n0[b, 1], n0[b, 2]
    ri = radius[i]
    rj = radius[j]
    tix, tiy, tiz = theta[i, 0], theta[i, 1], theta[i, 2]
    tjx, tjy, tjz = theta[j, 0], theta[j, 1], theta[j, 2]
    rix = (tiy * nz - tiz * ny) * ri
    riy = (tiz * nx - tix * nz) * ri
    riz = (tix * ny - tiy * nx) * ri
    rjx = -(tjy * nz - tjz * ny) * rj
    rjy = -(tjz * nx - tjx * nz) * rj
    rjz = -(tjx * ny - tjy * nx) * rj
    dx = (pos[j, 0] - pos0[j, 0] + rjx) - (pos[i, 0] - pos0[i, 0] + rix)
    dy = (pos[j, 1] - pos0[j, 1] + rjy) - (pos[i, 1] - pos0[i, 1] + riy)
    dz = (pos[j, 2] - pos0[j, 2] + rjz) - (pos[i, 2] - pos0[i, 2] + riz)
    dn = dx * nx + dy * ny + dz * nz
    return dx, dy, dz, dn, tjx - tix, tjy - tiy, tjz - tiz


@nb.njit(cache=True, fastmath=True)
def bond_forces(p, bonds, bidx, step):
    """Add the forces and moments of the intact bonds listed in ``bidx`` to ``p.force`` /
    ``p.moment``; break the bonds whose stress exceeds their strength ([PC] eq. 13). ``p`` is
    the particles' bundle (:class:`model.dem.state.Particles`), ``bonds`` the :class:`Bonds`.
    Returns the number broken in this call."""
    pos, pos0, vel, omega, theta, radius = p.pos, p.pos0, p.vel, p.omega, p.theta, p.radius
    force, moment = p.force, p.moment
    bi, bj, n0, Rb, kn, ks = bonds.i, bonds.j, bonds.n0, bonds.radius, bonds.kn, bonds.ks
    area, inertia, polar = bonds.area, bonds.inertia, bonds.polar
    sigma_c, tau_c, damp_n, damp_s = bonds.sigma_c, bonds.tau_c, bonds.damp_n, bonds.damp_s
    intact, break_step = bonds.intact, bonds.break_step
    sigma_max, tau_max = bonds.sigma_max, bonds.tau_max
    broken = 0
    for kb in range(bidx.size):
        b = bidx[kb]
        if not intact[b]:
            continue
        i = bi[b]
        j = bj[b]
        nx, ny, nz = n0[b, 0], n0[b, 1], n0[b, 2]
        ri = radius[i]
        rj = radius[j]
        dx, dy, dz, dn, wx, wy, wz = _bond_deformation(b, pos, pos0, theta, radius, bi, bj, n0)
        sx = dx - dn * nx
        sy = dy - dn * ny
        sz = dz - dn * nz
        th_n = wx * nx + wy * ny + wz * nz
        bx = wx - th_n * nx
        by = wy - th_n * ny
        bz = wz - th_n * nz
        th_b = math.sqrt(bx * bx + by * by + bz * bz)
        s_mag = math.sqrt(sx * sx + sy * sy + sz * sz)
        sigma = kn[b] * dn + kn[b] * Rb[b] * th_b  # [PC] eq. 13, tension positive
        tau = ks[b] * s_mag + ks[b] * Rb[b] * abs(th_n)
        # the stress history's maxima, for the per-pass damage (docs/dem.md, Damage)
        if sigma > sigma_max[b]:
            sigma_max[b] = sigma
        if tau > tau_max[b]:
            tau_max[b] = tau
        if sigma > sigma_c[b] or tau > tau_c[b]:
            intact[b] = False
            break_step[b] = step
            broken += 1
            continue
        # relative velocity of the contact points (dashpots)
        wix, wiy, wiz = omega[i, 0], omega[i, 1], omega[i, 2]
        wjx, wjy, wjz = omega[j, 0], omega[j, 1], omega[j, 2]
        vix = vel[i, 0] + (wiy * nz - wiz * ny) * ri
        viy = vel[i, 1] + (wiz * nx - wix * nz) * ri
        viz = vel[i, 2] + (wix * ny - wiy * nx) * ri
        vjx = vel[j, 0] - (wjy * nz - wjz * ny) * rj
        vjy = vel[j, 1] - (wjz * nx - wjx * nz) * rj
        vjz = vel[j, 2] - (wjx * ny - wjy * nx) * rj
        ux, uy, uz = vjx - vix, vjy - viy, vjz - viz
        un = ux * nx + uy * ny + uz * nz
        kA = kn[b] * area[b]
        sA = ks[b] * area[b]
        fn = kA * dn + damp_n[b] * un
        fsx = sA * sx + damp_s[b] * (ux - un * nx)
        fsy = sA * sy + damp_s[b] * (uy - un * ny)
        fsz = sA * sz + damp_s[b] * (uz - un * nz)
        fx = fn * nx + fsx
        fy = fn * ny + fsy
        fz = fn * nz + fsz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        # moments: bending and twisting, plus the shear force's lever (r n0 x F_s)
        kI = kn[b] * inertia[b]
        sJ = ks[b] * polar[b] * th_n
        mbx = kI * bx + sJ * nx
        mby = kI * by + sJ * ny
        mbz = kI * bz + sJ * nz
        cx = ny * fsz - nz * fsy
        cy = nz * fsx - nx * fsz
        cz = nx * fsy - ny * fsx
        moment[i, 0] += mbx + ri * cx
        moment[i, 1] += mby + ri * cy
        moment[i, 2] += mbz + ri * cz
        moment[j, 0] += -mbx + rj * cx
        moment[j, 1] += -mby + rj * cy
        moment[j, 2] += -mbz + rj * cz
    return broken


@nb.njit(cache=True, fastmath=True)
def bond_energy(pos, pos0, theta, radius, bonds):
    """Elastic energy stored in the intact bonds [J] (``bonds``: :class:`Bonds`)."""
    bi, bj, n0, kn, ks = bonds.i, bonds.j, bonds.n0, bonds.kn, bonds.ks
    area, inertia, polar, intact = bonds.area, bonds.inertia, bonds.polar, bonds.intact
    e = 0.0
    for b in range(bi.size):
        if not intact[b]:
            continue
        nx, ny, nz = n0[b, 0], n0[b, 1], n0[b, 2]
        dx, dy, dz, dn, wx, wy, wz = _bond_deformation(b, pos, pos0, theta, radius, bi, bj, n0)
        s2 = dx * dx + dy * dy + dz * dz - dn * dn
        th_n = wx * nx + wy * ny + wz * nz
        b2 = wx * wx + wy * wy + wz * wz - th_n * th_n
        e += 0.5 * area[b] * (kn[b] * dn * dn + ks[b] * s2)
        e += 0.5 * (kn[b] * inertia[b] * b2 + ks[b] * polar[b] * th_n * th_n)
    return e
