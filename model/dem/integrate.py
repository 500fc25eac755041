"""Explicit time integration of the bonded particles and the ball (docs/dem.md).

Velocity Verlet (kick-drift-kick) for the particles' translations and rotations; the ball is
a rigid sphere whose rolling-direction position and spin are prescribed (its trajectory) and
whose axial and radial motion follows its load and the particles' reaction. Forces are found
from a Verlet neighbour list of particle pairs (rebuilt when a particle has moved half the
skin), the ball's candidate particles (refreshed every chunk of steps), and the bonds. The
kernels are numba-compiled with ``cache=True``; a Python loop runs them in chunks.

The time step is ``fraction`` times the critical step 2 / omega_max, with omega_max bounded by
Gershgorin's theorem over the bonded lattice's translational and rotational stiffness
(:func:`critical_time_step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np
from groovewear.model.dem.bonds import Bonds, bond_energy, bond_forces
from groovewear.model.dem.contacts import hertz_mindlin
from scipy.spatial import cKDTree

# indices of the ball-load vector handed to the kernel
L_MODE, L_Q0, L_TRAMP, L_T, L_KI = 0, 1, 2, 3, 4
L_DIR = 5  # 5, 6, 7: unit direction in which the inner ring pushes the ball
L_BODY = 8  # 8, 9, 10: body force on the ball (centrifugal and weight) [N]
L_CBALL, L_VOUT, L_VIN, L_XG0, L_XG1, L_MOVE = 11, 12, 13, 14, 15, 16
L_SIZE = 17
#: ball-load modes: no ball, load ramped by force, inner ring as a Hertz spring
MODE_NONE, MODE_RAMP, MODE_RING = -1.0, 0.0, 1.0


@dataclass
class Ball:
    """The rigid ball and its load.

    Attributes
    ----------
    pos, vel, omega : centre [m], velocity [m/s], spin [rad/s], shape (3,)
    radius : R [m]; mass : m_b [kg]
    E_star, G_star : effective moduli ball-particle [Pa]
    alpha : Tsuji damping coefficient [-]; mu : friction [-]; mu_r : rolling friction [-]
    dgamma : DMT adhesion energy [J/m^2]
    load : the kernel's load vector (see the L_* indices)
    ring_x, ring_s : inner-ring position along the load direction vs the ball's x [m]
    xi : tangential springs of the ball's contacts, per particle [m], shape (N, 3)
    candidates : particles within reach of the ball
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radius: float
    mass: float
    E_star: float
    G_star: float
    alpha: float
    mu: float
    mu_r: float
    dgamma: float
    load: np.ndarray
    ring_x: np.ndarray
    ring_s: np.ndarray
    xi: np.ndarray
    candidates: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


@dataclass
class System:
    """Particles, bonds, contacts and (optionally) the ball.

    Attributes
    ----------
    pos, vel, omega, theta : centres [m], velocities [m/s], spins [rad/s], rotations since
        bonding [rad], shape (N, 3)
    pos0 : centres at bonding [m]
    radius [m], mass [kg], inertia [kg m^2] : per particle
    fixed : particles held fixed
    bonds : the parallel bonds
    E_star, G_star, alpha, mu, mu_r, dgamma : particle-particle contact constants
    dt : time step [s]
    skin : neighbour-list skin [m]
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    theta: np.ndarray
    pos0: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    fixed: np.ndarray
    bonds: Bonds
    E_star: float
    G_star: float
    alpha: float
    mu: float
    mu_r: float
    dgamma: float
    dt: float
    skin: float
    ball: Ball | None = None
    step: int = 0
    time: float = 0.0
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    xi: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pair_bond: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    active_bonds: np.ndarray | None = None
    built_at: np.ndarray | None = None
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    force: np.ndarray | None = None
    moment: np.ndarray | None = None
    ball_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rebuilds: int = 0

    def __post_init__(self) -> None:
        self.free = np.flatnonzero(~self.fixed).astype(np.int64)
        if self.active_bonds is None:
            self.active_bonds = np.arange(self.bonds.count, dtype=np.int64)
        self.vel[self.fixed] = 0.0
        self.omega[self.fixed] = 0.0
        self.rebuild()
        self.force = np.zeros_like(self.pos)
        self.moment = np.zeros_like(self.pos)

    @property
    def n(self) -> int:
        return int(self.pos.shape[0])

    def rebuild(self) -> None:
        """Verlet list of particle pairs within 2 r_max + skin; springs of surviving pairs kept."""
        tree = cKDTree(self.pos)
        cutoff = 2.0 * float(self.radius.max()) + self.skin
        pairs = tree.query_pairs(r=cutoff, output_type="ndarray").astype(np.int64)
        pairs = np.sort(pairs, axis=1) if pairs.size else np.zeros((0, 2), dtype=np.int64)
        keep = ~(self.fixed[pairs[:, 0]] & self.fixed[pairs[:, 1]])
        pairs = pairs[keep]
        key_new = pairs[:, 0] * self.n + pairs[:, 1]
        order = np.argsort(key_new)
        pairs, key_new = pairs[order], key_new[order]
        xi = np.zeros((pairs.shape[0], 3))
        if self.pairs.shape[0]:
            key_old = self.pairs[:, 0] * self.n + self.pairs[:, 1]
            where = np.searchsorted(key_new, key_old)
            where = np.minimum(where, max(key_new.size - 1, 0))
            hit = key_new.size > 0
            if hit:
                same = key_new[where] == key_old
                xi[where[same]] = self.xi[same]
        self.pairs, self.xi = pairs, xi
        # the bond of each pair (-1: none), so the kernel can skip intact bonded pairs
        bkey = self.bonds.i.astype(np.int64) * self.n + self.bonds.j
        border = np.argsort(bkey)
        where = np.searchsorted(bkey[border], key_new)
        where = np.minimum(where, max(bkey.size - 1, 0))
        pair_bond = np.full(key_new.size, -1, dtype=np.int64)
        if bkey.size:
            same = bkey[border][where] == key_new
            pair_bond[same] = border[where[same]]
        self.pair_bond = pair_bond
        self.built_at = self.pos.copy()
        self.rebuilds += 1

    def activate(self, x: float, half_length: float) -> None:
        """Integrate only the free particles whose bonding-time x lies within ``half_length`` of
        ``x`` (and the bonds touching them); the others are frozen at rest."""
        near = np.abs(self.pos0[:, 0] - x) < half_length
        active = near & ~self.fixed
        frozen = ~active
        self.vel[frozen] = 0.0
        self.omega[frozen] = 0.0
        self.free = np.flatnonzero(active).astype(np.int64)
        b = self.bonds
        self.active_bonds = np.flatnonzero(active[b.i] | active[b.j]).astype(np.int64)

    def refresh_ball(self, reach: float) -> None:
        """Candidate particles of the ball contact: centres within R + r_max + reach."""
        ball = self.ball
        if ball is None:
            return
        d = np.linalg.norm(self.pos - ball.pos[None, :], axis=1)
        cand = np.flatnonzero(d < ball.radius + float(self.radius.max()) + reach).astype(np.int64)
        gone = np.setdiff1d(ball.candidates, cand, assume_unique=True)
        ball.xi[gone] = 0.0
        ball.candidates = cand


def critical_time_step(
    mass: np.ndarray, inertia: np.ndarray, radius: np.ndarray, bonds: Bonds
) -> float:
    """Critical step 2 / omega_max of the bonded lattice [s].

    omega_max^2 is bounded (Gershgorin) by the largest row sum over a particle's bonds of the
    translational stiffness 2 max(k_n, k_s) A / m plus the rotational stiffness
    2 (k_s A r_i (r_i + r_j) + max(k_n I, k_s J)) / I_p.

    Parameters
    ----------
    mass : particle masses [kg]; inertia : their moments of inertia [kg m^2]
    radius : radii [m]; bonds : the bonds
    """
    n = mass.size
    kt = np.zeros(n)
    kr = np.zeros(n)
    kA = np.maximum(bonds.kn, bonds.ks) * bonds.area
    ri, rj = radius[bonds.i], radius[bonds.j]
    bend = np.maximum(bonds.kn * bonds.inertia, bonds.ks * bonds.polar)
    np.add.at(kt, bonds.i, kA)
    np.add.at(kt, bonds.j, kA)
    np.add.at(kr, bonds.i, bonds.ks * bonds.area * ri * (ri + rj) + bend)
    np.add.at(kr, bonds.j, bonds.ks * bonds.area * rj * (ri + rj) + bend)
    w2 = 2.0 * kt / mass + 2.0 * kr / inertia
    w2max = float(w2.max()) if w2.size else 0.0
    return 2.0 / math.sqrt(w2max) if w2max > 0 else math.inf


@nb.njit(cache=True, fastmath=True)
def _pair_contacts(
    pos,
    vel,
    omega,
    radius,
    mass,
    inertia,
    pairs,
    pair_bond,
    intact,
    xi,
    E_star,
    G_star,
    alpha,
    mu,
    mu_r,
    dgamma,
    dt,
    force,
    moment,
):
    """Hertz-Mindlin contacts of the listed pairs (docs/dem.md); returns the largest normal
    force [N]."""
    fmax = 0.0
    for p in range(pairs.shape[0]):
        b = pair_bond[p]
        if b >= 0 and intact[b]:
            continue  # the intact parallel bond carries the pair (docs/dem.md)
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        delta = radius[i] + radius[j] - dist
        if delta <= 0.0:
            xi[p, 0] = 0.0
            xi[p, 1] = 0.0
            xi[p, 2] = 0.0
            continue
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        ri = radius[i] - 0.5 * delta
        rj = radius[j] - 0.5 * delta
        vrx = (vel[j, 0] - (omega[j, 1] * nz - omega[j, 2] * ny) * rj) - (
            vel[i, 0] + (omega[i, 1] * nz - omega[i, 2] * ny) * ri
        )
        vry = (vel[j, 1] - (omega[j, 2] * nx - omega[j, 0] * nz) * rj) - (
            vel[i, 1] + (omega[i, 2] * nx - omega[i, 0] * nz) * ri
        )
        vrz = (vel[j, 2] - (omega[j, 0] * ny - omega[j, 1] * nx) * rj) - (
            vel[i, 2] + (omega[i, 0] * ny - omega[i, 1] * nx) * ri
        )
        R_star = radius[i] * radius[j] / (radius[i] + radius[j])
        m_star = mass[i] * mass[j] / (mass[i] + mass[j])
        Fn, fx, fy, fz, x0, x1, x2 = hertz_mindlin(
            delta,
            nx,
            ny,
            nz,
            vrx,
            vry,
            vrz,
            xi[p, 0],
            xi[p, 1],
            xi[p, 2],
            R_star,
            m_star,
            E_star,
            G_star,
            alpha,
            mu,
            dgamma,
            dt,
        )
        xi[p, 0] = x0
        xi[p, 1] = x1
        xi[p, 2] = x2
        if Fn > fmax:
            fmax = Fn
        force[i, 0] += -Fn * nx + fx
        force[i, 1] += -Fn * ny + fy
        force[i, 2] += -Fn * nz + fz
        force[j, 0] -= -Fn * nx + fx
        force[j, 1] -= -Fn * ny + fy
        force[j, 2] -= -Fn * nz + fz
        cx = ny * fz - nz * fy
        cy = nz * fx - nx * fz
        cz = nx * fy - ny * fx
        moment[i, 0] += ri * cx
        moment[i, 1] += ri * cy
        moment[i, 2] += ri * cz
        moment[j, 0] += rj * cx
        moment[j, 1] += rj * cy
        moment[j, 2] += rj * cz
        if mu_r > 0.0 and Fn > 0.0:
            wx = omega[i, 0] - omega[j, 0]
            wy = omega[i, 1] - omega[j, 1]
            wz = omega[i, 2] - omega[j, 2]
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            if w > 0.0:
                tau = mu_r * Fn * R_star
                cap = w / (dt * (1.0 / inertia[i] + 1.0 / inertia[j]))
                if tau > cap:
                    tau = cap
                moment[i, 0] -= tau * wx / w
                moment[i, 1] -= tau * wy / w
                moment[i, 2] -= tau * wz / w
                moment[j, 0] += tau * wx / w
                moment[j, 1] += tau * wy / w
                moment[j, 2] += tau * wz / w
    return fmax


@nb.njit(cache=True, fastmath=True)
def _ball_contacts(
    pos,
    vel,
    omega,
    radius,
    mass,
    inertia,
    cand,
    bpos,
    bvel,
    bomega,
    R,
    E_star,
    G_star,
    alpha,
    mu,
    mu_r,
    dgamma,
    xi,
    dt,
    force,
    moment,
    bforce,
):
    """Contacts of the ball (body i, infinitely heavy in rolling and spin) with its candidate
    particles; adds the particles' reaction to ``bforce``. Returns the largest normal force."""
    fmax = 0.0
    for c in range(cand.size):
        k = cand[c]
        dx = pos[k, 0] - bpos[0]
        dy = pos[k, 1] - bpos[1]
        dz = pos[k, 2] - bpos[2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        delta = R + radius[k] - dist
        if delta <= 0.0:
            xi[k, 0] = 0.0
            xi[k, 1] = 0.0
            xi[k, 2] = 0.0
            continue
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        rb = R - 0.5 * delta
        rk = radius[k] - 0.5 * delta
        vrx = (vel[k, 0] - (omega[k, 1] * nz - omega[k, 2] * ny) * rk) - (
            bvel[0] + (bomega[1] * nz - bomega[2] * ny) * rb
        )
        vry = (vel[k, 1] - (omega[k, 2] * nx - omega[k, 0] * nz) * rk) - (
            bvel[1] + (bomega[2] * nx - bomega[0] * nz) * rb
        )
        vrz = (vel[k, 2] - (omega[k, 0] * ny - omega[k, 1] * nx) * rk) - (
            bvel[2] + (bomega[0] * ny - bomega[1] * nx) * rb
        )
        R_star = R * radius[k] / (R + radius[k])
        Fn, fx, fy, fz, x0, x1, x2 = hertz_mindlin(
            delta,
            nx,
            ny,
            nz,
            vrx,
            vry,
            vrz,
            xi[k, 0],
            xi[k, 1],
            xi[k, 2],
            R_star,
            mass[k],
            E_star,
            G_star,
            alpha,
            mu,
            dgamma,
            dt,
        )
        xi[k, 0] = x0
        xi[k, 1] = x1
        xi[k, 2] = x2
        if Fn > fmax:
            fmax = Fn
        bforce[0] += -Fn * nx + fx
        bforce[1] += -Fn * ny + fy
        bforce[2] += -Fn * nz + fz
        force[k, 0] += Fn * nx - fx
        force[k, 1] += Fn * ny - fy
        force[k, 2] += Fn * nz - fz
        cx = ny * fz - nz * fy
        cy = nz * fx - nx * fz
        cz = nx * fy - ny * fx
        moment[k, 0] += rk * cx
        moment[k, 1] += rk * cy
        moment[k, 2] += rk * cz
        if mu_r > 0.0 and Fn > 0.0:
            wx = omega[k, 0] - bomega[0]
            wy = omega[k, 1] - bomega[1]
            wz = omega[k, 2] - bomega[2]
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            if w > 0.0:
                tau = mu_r * Fn * R_star
                cap = w * inertia[k] / dt
                if tau > cap:
                    tau = cap
                moment[k, 0] -= tau * wx / w
                moment[k, 1] -= tau * wy / w
                moment[k, 2] -= tau * wz / w
    return fmax


@nb.njit(cache=True, fastmath=True)
def _interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    n = xs.size
    if x >= xs[n - 1]:
        return ys[n - 1]
    k = np.searchsorted(xs, x) - 1
    t = (x - xs[k]) / (xs[k + 1] - xs[k])
    return ys[k] + t * (ys[k + 1] - ys[k])


@nb.njit(cache=True, fastmath=True)
def _ball_load(bpos, bvel, load, ring_x, ring_s, out):
    """External force on the ball: its body force, plus the ramped load (mode 0) or the inner
    ring as a Hertz spring Q = K_i max(s_i(x) - s, 0)^(3/2) along the load direction (mode 1).
    Writes the force into ``out``; returns the inner-ring load Q [N]."""
    mode = load[L_MODE]
    dx, dy, dz = load[L_DIR], load[L_DIR + 1], load[L_DIR + 2]
    Q = 0.0
    if mode == 0.0:
        ramp = load[L_T] / load[L_TRAMP] if load[L_TRAMP] > 0.0 else 1.0
        if ramp > 1.0:
            ramp = 1.0
        Q = ramp * load[L_Q0]
    elif mode == 1.0:
        s = bpos[0] * dx + bpos[1] * dy + bpos[2] * dz
        over = _interp(bpos[0], ring_x, ring_s) - s
        if over > 0.0:
            Q = load[L_KI] * over**1.5
    c = load[L_CBALL]
    out[0] = 0.0
    out[1] = Q * dy + load[L_BODY + 1] - c * bvel[1]
    out[2] = Q * dz + load[L_BODY + 2] - c * bvel[2]
    return Q


@nb.njit(cache=True, fastmath=True)
def _forces(
    pos,
    vel,
    omega,
    theta,
    pos0,
    radius,
    mass,
    inertia,
    bi,
    bj,
    bidx,
    n0,
    area,
    binertia,
    polar,
    Rb,
    kn,
    ks,
    sigma_c,
    tau_c,
    damp_n,
    damp_s,
    intact,
    break_step,
    step,
    pairs,
    pair_bond,
    xi,
    E_star,
    G_star,
    alpha,
    mu,
    mu_r,
    dgamma,
    dt,
    has_ball,
    cand,
    bpos,
    bvel,
    bomega,
    bR,
    bE,
    bG,
    balpha,
    bmu,
    bmu_r,
    bdgamma,
    bxi,
    force,
    moment,
    bforce,
    stats,
):
    force[:, :] = 0.0
    moment[:, :] = 0.0
    bforce[:] = 0.0
    broken = bond_forces(
        pos,
        pos0,
        vel,
        omega,
        theta,
        radius,
        bi,
        bj,
        bidx,
        n0,
        area,
        binertia,
        polar,
        Rb,
        kn,
        ks,
        sigma_c,
        tau_c,
        damp_n,
        damp_s,
        intact,
        break_step,
        step,
        force,
        moment,
    )
    fpp = _pair_contacts(
        pos,
        vel,
        omega,
        radius,
        mass,
        inertia,
        pairs,
        pair_bond,
        intact,
        xi,
        E_star,
        G_star,
        alpha,
        mu,
        mu_r,
        dgamma,
        dt,
        force,
        moment,
    )
    fb = 0.0
    if has_ball:
        fb = _ball_contacts(
            pos,
            vel,
            omega,
            radius,
            mass,
            inertia,
            cand,
            bpos,
            bvel,
            bomega,
            bR,
            bE,
            bG,
            balpha,
            bmu,
            bmu_r,
            bdgamma,
            bxi,
            dt,
            force,
            moment,
            bforce,
        )
    if fpp > stats[0]:
        stats[0] = fpp
    if fb > stats[1]:
        stats[1] = fb
    return broken


@nb.njit(cache=True, fastmath=True)
def run_chunk(
    nsteps,
    step0,
    dt,
    free,
    pos,
    vel,
    omega,
    theta,
    pos0,
    radius,
    mass,
    inertia,
    bi,
    bj,
    bidx,
    n0,
    area,
    binertia,
    polar,
    Rb,
    kn,
    ks,
    sigma_c,
    tau_c,
    damp_n,
    damp_s,
    intact,
    break_step,
    pairs,
    pair_bond,
    xi,
    E_star,
    G_star,
    alpha,
    mu,
    mu_r,
    dgamma,
    has_ball,
    cand,
    bpos,
    bvel,
    bomega,
    bmass,
    bR,
    bE,
    bG,
    balpha,
    bmu,
    bmu_r,
    bdgamma,
    bxi,
    load,
    ring_x,
    ring_s,
    force,
    moment,
    bforce,
    stats,
):
    """Advance ``nsteps`` velocity-Verlet steps. ``stats`` (float64, 8) accumulates: 0 largest
    particle-pair normal force, 1 largest ball-particle normal force, 2 largest ball-bed force
    magnitude, 3 largest free-particle speed, 4 smallest ball z, 5 inner-ring load at the end,
    6 largest inner-ring load, 7 bonds broken. Forces must be current on entry."""
    bext = np.zeros(3)
    Q = 0.0
    for s in range(nsteps):
        step = step0 + s + 1
        # kick and drift
        for k in range(free.size):
            i = free[k]
            ai = 0.5 * dt / mass[i]
            bi_ = 0.5 * dt / inertia[i]
            for d in range(3):
                vel[i, d] += ai * force[i, d]
                omega[i, d] += bi_ * moment[i, d]
                pos[i, d] += dt * vel[i, d]
                theta[i, d] += dt * omega[i, d]
        if has_ball:
            Q = _ball_load(bpos, bvel, load, ring_x, ring_s, bext)
            for d in range(1, 3):
                bvel[d] += 0.5 * dt * (bforce[d] + bext[d]) / bmass
                bpos[d] += dt * bvel[d]
            if load[L_MOVE] > 0.0:
                inside = bpos[0] > load[L_XG0] and bpos[0] < load[L_XG1]
                bvel[0] = load[L_VIN] if inside else load[L_VOUT]
                bpos[0] += dt * bvel[0]
            else:
                bvel[0] = 0.0
            load[L_T] += dt
        stats[7] += _forces(
            pos,
            vel,
            omega,
            theta,
            pos0,
            radius,
            mass,
            inertia,
            bi,
            bj,
            bidx,
            n0,
            area,
            binertia,
            polar,
            Rb,
            kn,
            ks,
            sigma_c,
            tau_c,
            damp_n,
            damp_s,
            intact,
            break_step,
            step,
            pairs,
            pair_bond,
            xi,
            E_star,
            G_star,
            alpha,
            mu,
            mu_r,
            dgamma,
            dt,
            has_ball,
            cand,
            bpos,
            bvel,
            bomega,
            bR,
            bE,
            bG,
            balpha,
            bmu,
            bmu_r,
            bdgamma,
            bxi,
            force,
            moment,
            bforce,
            stats,
        )
        # second kick
        for k in range(free.size):
            i = free[k]
            ai = 0.5 * dt / mass[i]
            bi_ = 0.5 * dt / inertia[i]
            v2 = 0.0
            for d in range(3):
                vel[i, d] += ai * force[i, d]
                omega[i, d] += bi_ * moment[i, d]
                v2 += vel[i, d] * vel[i, d]
            if v2 > stats[3] * stats[3]:
                stats[3] = math.sqrt(v2)
        if has_ball:
            Q = _ball_load(bpos, bvel, load, ring_x, ring_s, bext)
            for d in range(1, 3):
                bvel[d] += 0.5 * dt * (bforce[d] + bext[d]) / bmass
            fmag = math.sqrt(bforce[0] ** 2 + bforce[1] ** 2 + bforce[2] ** 2)
            if fmag > stats[2]:
                stats[2] = fmag
            if bpos[2] < stats[4]:
                stats[4] = bpos[2]
            if Q > stats[6]:
                stats[6] = Q
    stats[5] = Q
    return step0 + nsteps


def compute_forces(system: System) -> None:
    """Evaluate the forces of the current state (needed once before the first step)."""
    stats = np.zeros(8)
    stats[4] = np.inf
    _call(system, 0, stats)


def _ball_args(system: System):
    ball = system.ball
    if ball is None:
        z3 = np.zeros(3)
        return (
            False,
            np.zeros(0, dtype=np.int64),
            z3,
            z3.copy(),
            z3.copy(),
            1.0,
            1.0,
            1.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            np.zeros((system.n, 3)),
            np.full(L_SIZE, 0.0) - 0.0,
            np.zeros(2),
            np.zeros(2),
        )
    return (
        True,
        ball.candidates,
        ball.pos,
        ball.vel,
        ball.omega,
        ball.mass,
        ball.radius,
        ball.E_star,
        ball.G_star,
        ball.alpha,
        ball.mu,
        ball.mu_r,
        ball.dgamma,
        ball.xi,
        ball.load,
        ball.ring_x,
        ball.ring_s,
    )


def _call(system: System, nsteps: int, stats: np.ndarray) -> None:
    b = system.bonds
    (
        has_ball,
        cand,
        bpos,
        bvel,
        bomega,
        bmass,
        bR,
        bE,
        bG,
        balpha,
        bmu,
        bmu_r,
        bdgamma,
        bxi,
        load,
        ring_x,
        ring_s,
    ) = _ball_args(system)
    if nsteps == 0:
        stats[7] += _forces(
            system.pos,
            system.vel,
            system.omega,
            system.theta,
            system.pos0,
            system.radius,
            system.mass,
            system.inertia,
            b.i,
            b.j,
            system.active_bonds,
            b.n0,
            b.area,
            b.inertia,
            b.polar,
            b.radius,
            b.kn,
            b.ks,
            b.sigma_c,
            b.tau_c,
            b.damp_n,
            b.damp_s,
            b.intact,
            b.break_step,
            system.step,
            system.pairs,
            system.pair_bond,
            system.xi,
            system.E_star,
            system.G_star,
            system.alpha,
            system.mu,
            system.mu_r,
            system.dgamma,
            system.dt,
            has_ball,
            cand,
            bpos,
            bvel,
            bomega,
            bR,
            bE,
            bG,
            balpha,
            bmu,
            bmu_r,
            bdgamma,
            bxi,
            system.force,
            system.moment,
            system.ball_force,
            stats,
        )
        return
    system.step = run_chunk(
        nsteps,
        system.step,
        system.dt,
        system.free,
        system.pos,
        system.vel,
        system.omega,
        system.theta,
        system.pos0,
        system.radius,
        system.mass,
        system.inertia,
        b.i,
        b.j,
        system.active_bonds,
        b.n0,
        b.area,
        b.inertia,
        b.polar,
        b.radius,
        b.kn,
        b.ks,
        b.sigma_c,
        b.tau_c,
        b.damp_n,
        b.damp_s,
        b.intact,
        b.break_step,
        system.pairs,
        system.pair_bond,
        system.xi,
        system.E_star,
        system.G_star,
        system.alpha,
        system.mu,
        system.mu_r,
        system.dgamma,
        has_ball,
        cand,
        bpos,
        bvel,
        bomega,
        bmass,
        bR,
        bE,
        bG,
        balpha,
        bmu,
        bmu_r,
        bdgamma,
        bxi,
        load,
        ring_x,
        ring_s,
        system.force,
        system.moment,
        system.ball_force,
        stats,
    )
    system.time += nsteps * system.dt


def advance(
    system: System,
    nsteps: int,
    chunk: int = 100,
    stats: np.ndarray | None = None,
    ball_reach: float | None = None,
) -> np.ndarray:
    """Advance ``nsteps`` steps in chunks, keeping the neighbour lists valid.

    Parameters
    ----------
    system : System (forces current, see :func:`compute_forces`)
    nsteps : steps to run [-]
    chunk : steps per compiled call [-]
    stats : accumulator (see :func:`run_chunk`); a new one when None
    ball_reach : extra reach of the ball's candidate list [m]; default the skin

    Returns
    -------
    stats
    """
    if stats is None:
        stats = np.zeros(8)
        stats[4] = np.inf
    reach = system.skin if ball_reach is None else ball_reach
    done = 0
    while done < nsteps:
        n = min(chunk, nsteps - done)
        moved = np.sqrt(((system.pos - system.built_at) ** 2).sum(axis=1)).max()
        if moved > 0.5 * system.skin:
            system.rebuild()
        if system.ball is not None:
            system.refresh_ball(reach)
        _call(system, n, stats)
        done += n
    return stats


def kinetic_energy(system: System) -> float:
    """Translational and rotational kinetic energy of the particles [J]."""
    return float(
        0.5 * (system.mass * (system.vel**2).sum(axis=1)).sum()
        + 0.5 * (system.inertia * (system.omega**2).sum(axis=1)).sum()
    )


def potential_energy(system: System) -> float:
    """Elastic energy of the intact bonds and the Hertz contacts (2/5 K_n delta^(5/2)) [J];
    tangential springs are not included (use friction 0 for energy checks)."""
    b = system.bonds
    e = bond_energy(
        system.pos,
        system.pos0,
        system.theta,
        system.radius,
        b.i,
        b.j,
        b.n0,
        b.area,
        b.inertia,
        b.polar,
        b.kn,
        b.ks,
        b.intact,
    )
    if system.pairs.shape[0]:
        i, j = system.pairs[:, 0], system.pairs[:, 1]
        dist = np.linalg.norm(system.pos[j] - system.pos[i], axis=1)
        delta = np.maximum(system.radius[i] + system.radius[j] - dist, 0.0)
        R_star = system.radius[i] * system.radius[j] / (system.radius[i] + system.radius[j])
        K = 4.0 / 3.0 * system.E_star * np.sqrt(R_star)
        e += float((0.4 * K * delta**2.5).sum())
    return float(e)


def particle_system(
    pos: np.ndarray,
    radius: float,
    density: float,
    E: float,
    nu: float,
    *,
    vel: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    bonded: bool = False,
    restitution: float = 1.0,
    friction: float = 0.0,
    rolling_friction: float = 0.0,
    surface_energy: float = 0.0,
    stiffness_ratio: float = 2.5,
    radius_ratio: float = 1.0,
    tensile_strength: float = math.inf,
    shear_strength: float = math.inf,
    bond_damping: float = 0.0,
    time_step_fraction: float = 0.5,
    dt: float | None = None,
) -> System:
    """A system of equal particles of one material (for verification and small studies).

    Parameters
    ----------
    pos : centres [m], shape (N, 3); radius : particle radius [m]; density : [kg/m^3]
    E, nu : Young's modulus [Pa] and Poisson's ratio [-] (particles and bonds, E_c = E)
    vel : initial velocities [m/s]; fixed : particles held fixed
    bonded : bond every touching pair (parallel bonds)
    restitution, friction, rolling_friction, surface_energy : contact constants [-], [J/m^2]
    stiffness_ratio, radius_ratio, tensile_strength [Pa], shear_strength [Pa], bond_damping :
        bond constants (:func:`model.dem.bonds.make_bonds`)
    time_step_fraction : dt over the critical step (used when ``dt`` is None and bonds exist)
    dt : time step [s]
    """
    from groovewear.model.dem.bonds import bond_pairs, make_bonds
    from groovewear.model.dem.contacts import (
        effective_modulus,
        effective_shear_modulus,
        tsuji_alpha,
    )

    pos = np.array(pos, dtype=float)
    n = pos.shape[0]
    radii = np.full(n, float(radius))
    mass = np.full(n, density * 4.0 / 3.0 * math.pi * radius**3)
    inertia = 0.4 * mass * radius**2
    fixed = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    pairs = bond_pairs(pos, radii) if bonded else np.zeros((0, 2), dtype=np.int64)
    bonds = make_bonds(
        pos,
        radii,
        mass,
        fixed,
        pairs,
        E,
        stiffness_ratio,
        radius_ratio,
        tensile_strength,
        shear_strength,
        bond_damping,
    )
    if dt is None:
        dt = time_step_fraction * critical_time_step(mass, inertia, radii, bonds)
    return System(
        pos=pos,
        vel=np.zeros((n, 3)) if vel is None else np.array(vel, dtype=float),
        omega=np.zeros((n, 3)),
        theta=np.zeros((n, 3)),
        pos0=pos.copy(),
        radius=radii,
        mass=mass,
        inertia=inertia,
        fixed=fixed,
        bonds=bonds,
        E_star=effective_modulus(E, nu, E, nu),
        G_star=effective_shear_modulus(E, nu, E, nu),
        alpha=tsuji_alpha(restitution),
        mu=friction,
        mu_r=rolling_friction,
        dgamma=surface_energy,
        dt=float(dt),
        skin=0.1 * 2.0 * radius,
    )
