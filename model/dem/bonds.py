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

#: columns of the particles' packed rows (model.dem.state.Particles.state): centre, centre at
#: bonding, rotation since bonding, velocity, spin (3 each), radius
S_POS, S_POS0, S_THETA, S_VEL, S_OMEGA, S_R = 0, 3, 6, 9, 12, 15
STATE_SIZE = 16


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
    coef : per bond, what the force kernel reads, one contiguous row of 16 (128 bytes) per
        bond, columns C_*: n0 (3), k_n, k_s, k_n A [N/m], k_s A [N/m], k_n R_b [Pa/rad],
        k_s R_b [Pa/rad], k_n I [N m/rad], k_s J [N m/rad], damp_n, damp_s [N s/m], sigma_c,
        tau_c [Pa]; a copy made by :func:`make_bonds` (change the strengths there)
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
    coef: np.ndarray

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
    bonds = Bonds(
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
        coef=np.zeros((0, COEF_SIZE)),
    )
    return bonds._replace(coef=bond_coefficients(bonds))


#: columns of :attr:`Bonds.coef`
C_N0 = 0  # 0, 1, 2
C_KN, C_KS, C_KA, C_SA, C_KR, C_SR, C_KI, C_SJ, C_DN, C_DS, C_SC, C_TC = range(3, 15)
COEF_SIZE = 16


def bond_coefficients(bonds: Bonds) -> np.ndarray:
    """The rows of :attr:`Bonds.coef` from the bond arrays (the polar moment is ``polar``)."""
    coef = np.zeros((bonds.i.size, COEF_SIZE))
    coef[:, C_N0 : C_N0 + 3] = bonds.n0
    columns = {
        C_KN: bonds.kn,
        C_KS: bonds.ks,
        C_KA: bonds.kn * bonds.area,
        C_SA: bonds.ks * bonds.area,
        C_KR: bonds.kn * bonds.radius,
        C_SR: bonds.ks * bonds.radius,
        C_KI: bonds.kn * bonds.inertia,
        C_SJ: bonds.ks * bonds.polar,
        C_DN: bonds.damp_n,
        C_DS: bonds.damp_s,
        C_SC: bonds.sigma_c,
        C_TC: bonds.tau_c,
    }
    for column, values in columns.items():
        coef[:, column] = values
    return coef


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
    """Add the forces and moments of the intact bonds listed in ``bidx`` to the particles'
    force and moment (``p.fm``); break the bonds whose stress exceeds their strength ([PC] eq.
    13). ``p`` is the particles' bundle (:class:`model.dem.state.Particles`; the kernel reads
    its packed rows ``p.state``), ``bonds`` the :class:`Bonds` (their rows ``coef``). Returns
    the number broken in this call."""
    st, fm, bd = p.state, p.fm, bonds.coef
    bi, bj, intact, break_step = bonds.i, bonds.j, bonds.intact, bonds.break_step
    sigma_max, tau_max = bonds.sigma_max, bonds.tau_max
    broken = 0
    for kb in range(bidx.size):
        b = nb.uint64(bidx[kb])  # unsigned: no negative-index wraparound in the indexing
        if not intact[b]:
            continue
        i = nb.uint64(bi[b])
        j = nb.uint64(bj[b])
        nx, ny, nz = bd[b, C_N0], bd[b, C_N0 + 1], bd[b, C_N0 + 2]
        ri = st[i, S_R]
        rj = st[j, S_R]
        tix, tiy, tiz = st[i, S_THETA], st[i, S_THETA + 1], st[i, S_THETA + 2]
        tjx, tjy, tjz = st[j, S_THETA], st[j, S_THETA + 1], st[j, S_THETA + 2]
        # relative displacement of the contact points, Delta = (u_j - u_i) - t x n0 with
        # t = r_i theta_i + r_j theta_j (the module docstring's Delta, one cross product)
        tx = ri * tix + rj * tjx
        ty = ri * tiy + rj * tjy
        tz = ri * tiz + rj * tjz
        dx = (st[j, S_POS] - st[j, S_POS0]) - (st[i, S_POS] - st[i, S_POS0]) - (ty * nz - tz * ny)
        dy = (
            (st[j, S_POS + 1] - st[j, S_POS0 + 1])
            - (st[i, S_POS + 1] - st[i, S_POS0 + 1])
            - (tz * nx - tx * nz)
        )
        dz = (
            (st[j, S_POS + 2] - st[j, S_POS0 + 2])
            - (st[i, S_POS + 2] - st[i, S_POS0 + 2])
            - (tx * ny - ty * nx)
        )
        dn = dx * nx + dy * ny + dz * nz
        wx, wy, wz = tjx - tix, tjy - tiy, tjz - tiz
        sx = dx - dn * nx
        sy = dy - dn * ny
        sz = dz - dn * nz
        th_n = wx * nx + wy * ny + wz * nz
        bx = wx - th_n * nx
        by = wy - th_n * ny
        bz = wz - th_n * nz
        th_b = math.sqrt(bx * bx + by * by + bz * bz)
        s_mag = math.sqrt(sx * sx + sy * sy + sz * sz)
        sigma = bd[b, C_KN] * dn + bd[b, C_KR] * th_b  # [PC] eq. 13, tension positive
        tau = bd[b, C_KS] * s_mag + bd[b, C_SR] * abs(th_n)
        # the stress history's maxima, for the per-pass damage (docs/dem.md, Damage)
        if sigma > sigma_max[b]:
            sigma_max[b] = sigma
        if tau > tau_max[b]:
            tau_max[b] = tau
        if sigma > bd[b, C_SC] or tau > bd[b, C_TC]:
            intact[b] = False
            break_step[b] = step
            broken += 1
            continue
        # relative velocity of the contact points (dashpots), the same form
        ox = ri * st[i, S_OMEGA] + rj * st[j, S_OMEGA]
        oy = ri * st[i, S_OMEGA + 1] + rj * st[j, S_OMEGA + 1]
        oz = ri * st[i, S_OMEGA + 2] + rj * st[j, S_OMEGA + 2]
        ux = st[j, S_VEL] - st[i, S_VEL] - (oy * nz - oz * ny)
        uy = st[j, S_VEL + 1] - st[i, S_VEL + 1] - (oz * nx - ox * nz)
        uz = st[j, S_VEL + 2] - st[i, S_VEL + 2] - (ox * ny - oy * nx)
        un = ux * nx + uy * ny + uz * nz
        kA = bd[b, C_KA]
        sA = bd[b, C_SA]
        dn_ = bd[b, C_DN]
        ds_ = bd[b, C_DS]
        fn = kA * dn + dn_ * un
        fsx = sA * sx + ds_ * (ux - un * nx)
        fsy = sA * sy + ds_ * (uy - un * ny)
        fsz = sA * sz + ds_ * (uz - un * nz)
        fx = fn * nx + fsx
        fy = fn * ny + fsy
        fz = fn * nz + fsz
        fm[i, 0] += fx
        fm[i, 1] += fy
        fm[i, 2] += fz
        fm[j, 0] -= fx
        fm[j, 1] -= fy
        fm[j, 2] -= fz
        # moments: bending and twisting, plus the shear force's lever (r n0 x F_s)
        kI = bd[b, C_KI]
        sJ = bd[b, C_SJ] * th_n
        mbx = kI * bx + sJ * nx
        mby = kI * by + sJ * ny
        mbz = kI * bz + sJ * nz
        cx = ny * fsz - nz * fsy
        cy = nz * fsx - nx * fsz
        cz = nx * fsy - ny * fsx
        fm[i, 3] += mbx + ri * cx
        fm[i, 4] += mby + ri * cy
        fm[i, 5] += mbz + ri * cz
        fm[j, 3] += -mbx + rj * cx
        fm[j, 4] += -mby + rj * cy
        fm[j, 5] += -mbz + rj * cz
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
