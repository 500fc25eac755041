"""State of the DEM (docs/dem.md): the particles, bonds, contacts and the ball, and the bundles
(NamedTuples of arrays and scalars) in which the numba kernels of :mod:`model.dem.kernels` take
them.

:class:`System` and :class:`Ball` are the Python-side state (neighbour lists, active window,
the ball's candidates); :func:`kernel_state` packs them into the kernels' bundles, which share
the arrays (no copies): the kernels write into them in place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from groovewear.model.dem.bonds import (
    S_OMEGA,
    S_POS,
    S_POS0,
    S_R,
    S_THETA,
    S_VEL,
    STATE_SIZE,
    Bonds,
    BondSpec,
    bond_pairs,
    make_bonds,
)
from groovewear.model.dem.contacts import (
    Contact,
    effective_modulus,
    effective_shear_modulus,
    tsuji_alpha,
)

# indices of the ball-load vector handed to the kernel
L_MODE, L_Q0, L_TRAMP, L_T, L_KI = 0, 1, 2, 3, 4
L_DIR = 5  # 5, 6, 7: unit direction in which the inner ring pushes the ball
L_BODY = 8  # 8, 9, 10: body force on the ball (centrifugal and weight) [N]
L_CBALL, L_VOUT, L_VIN, L_XG0, L_XG1, L_MOVE = 11, 12, 13, 14, 15, 16
L_SIZE = 17
#: ball-load modes: no ball, load ramped by force, inner ring as a Hertz spring
MODE_NONE, MODE_RAMP, MODE_RING = -1.0, 0.0, 1.0

#: length of the statistics vector of :func:`model.dem.kernels.run_chunk` (see there)
STATS_SIZE = 8


def new_stats() -> np.ndarray:
    """A fresh statistics accumulator (maxima at 0, the smallest ball z at +inf)."""
    stats = np.zeros(STATS_SIZE)
    stats[4] = np.inf
    return stats


class Particles(NamedTuple):
    """The particles' arrays, shape (N, 3) or (N,): centres [m], velocities [m/s], spins
    [rad/s], rotations since bonding [rad], centres at bonding [m], radii [m], masses [kg],
    moments of inertia [kg m^2], and the force [N] and moment [N m] accumulators; and the
    packed rows these are views of: ``state`` (N, 16), columns ``bonds.S_*`` (centre, centre
    at bonding, rotation, velocity, spin, radius), and ``fm`` (N, 6), force and moment, so the
    bond kernel reads one row per particle."""

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    theta: np.ndarray
    pos0: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    state: np.ndarray
    fm: np.ndarray


class PairList(NamedTuple):
    """The Verlet list: particle pairs (P, 2), the bond of each pair (-1: none) and the pairs'
    tangential springs (P, 3) [m]."""

    pairs: np.ndarray
    pair_bond: np.ndarray
    xi: np.ndarray


class Active(NamedTuple):
    """The active window (docs/dem.md, Simplifications 8), as indices: the integrated
    particles, the bonds evaluated (those touching an integrated particle), the Verlet pairs
    evaluated (likewise) and the particles whose force is rebuilt each step (the integrated
    ones and every particle of an evaluated bond or pair; a frozen particle beyond them keeps
    its last force, which nothing reads until the window reaches it, one bond later)."""

    free: np.ndarray
    bonds: np.ndarray
    pairs: np.ndarray
    touched: np.ndarray


class BallState(NamedTuple):
    """The ball as the kernels see it: ``present`` False for a system without a ball; centre
    [m], velocity [m/s], spin [rad/s], the particles' force on it [N] (3,); the tangential
    springs per particle [m] (N, 3); candidate particles; the load vector (L_* indices) and
    the inner-ring table (x [m], s_i [m]); mass [kg], radius [m]; contact constants; the
    contact zones' bounds along the particles' bonding-time x [m] (Z - 1 increasing edges) and
    the contact record per zone (Z, WORK_SIZE), see the W_* indices."""

    present: bool
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    xi: np.ndarray
    cand: np.ndarray
    load: np.ndarray
    ring_x: np.ndarray
    ring_s: np.ndarray
    mass: float
    radius: float
    contact: Contact
    zone_x: np.ndarray
    work: np.ndarray


#: columns of the ball's contact record per zone (docs/dem.md, the exit effect): normal
#: impulse sum F_n dt [N s], friction work sum f_t . v_t dt [J], tangential impulse
#: sum |f_t| dt [N s], largest normal force [N]
W_IMPULSE, W_FRICTION, W_TANGENTIAL, W_PEAK = 0, 1, 2, 3
WORK_SIZE = 4


@dataclass
class Ball:
    """The rigid ball and its load.

    Attributes
    ----------
    pos, vel, omega : centre [m], velocity [m/s], spin [rad/s], shape (3,)
    radius : R [m]; mass : m_b [kg]
    contact : ball-particle contact constants (effective moduli, Tsuji alpha, friction,
        rolling friction, DMT adhesion energy)
    load : the kernel's load vector (see the L_* indices)
    ring_x, ring_s : inner-ring position along the load direction vs the ball's x [m]
    xi : tangential springs of the ball's contacts, per particle [m], shape (N, 3)
    candidates : particles within reach of the ball
    zone_x : bounds of the contact zones along the particles' bonding-time x [m]
    work : the contact record per zone (W_* columns), accumulated by the kernels
    """

    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radius: float
    mass: float
    contact: Contact
    load: np.ndarray
    ring_x: np.ndarray
    ring_s: np.ndarray
    xi: np.ndarray
    candidates: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    zone_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    work: np.ndarray = field(default_factory=lambda: np.zeros((1, WORK_SIZE)))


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
    contact : particle-particle contact constants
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
    contact: Contact
    dt: float
    skin: float
    ball: Ball | None = None
    step: int = 0
    time: float = 0.0
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    xi: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    pair_bond: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    active_bonds: np.ndarray | None = None
    active_pairs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    touched: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    built_at: np.ndarray | None = None
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    force: np.ndarray | None = None
    moment: np.ndarray | None = None
    state: np.ndarray | None = None
    fm: np.ndarray | None = None
    ball_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rebuilds: int = 0

    def __post_init__(self) -> None:
        self._pack()
        self.free = np.flatnonzero(~self.fixed).astype(np.int64)
        if self.active_bonds is None:
            self.active_bonds = np.arange(self.bonds.count, dtype=np.int64)
        self._active = ~self.fixed
        self.vel[self.fixed] = 0.0
        self.omega[self.fixed] = 0.0
        self.rebuild()

    def _pack(self) -> None:
        """Copy the per-particle arrays into the packed rows ``state`` and ``fm`` and make the
        attributes views of them (in-place writes to ``pos`` etc. land in ``state``)."""
        n = self.pos.shape[0]
        state = np.zeros((n, STATE_SIZE))
        for column, name in (
            (S_POS, "pos"),
            (S_POS0, "pos0"),
            (S_THETA, "theta"),
            (S_VEL, "vel"),
            (S_OMEGA, "omega"),
        ):
            state[:, column : column + 3] = getattr(self, name)
            setattr(self, name, state[:, column : column + 3])
        state[:, S_R] = self.radius
        self.radius = state[:, S_R]
        self.state = state
        self.fm = np.zeros((n, 6))
        self.force = self.fm[:, 0:3]
        self.moment = self.fm[:, 3:6]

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
        self._window()

    def _window(self) -> None:
        """The pairs and touched particles of the active window (after a rebuild or a move)."""
        active = self._active
        p = self.pairs
        self.active_pairs = np.flatnonzero(active[p[:, 0]] | active[p[:, 1]]).astype(np.int64)
        b = self.bonds
        touched = np.zeros(self.n, dtype=bool)
        touched[self.free] = True
        touched[b.i[self.active_bonds]] = True
        touched[b.j[self.active_bonds]] = True
        touched[p[self.active_pairs].ravel()] = True
        self.touched = np.flatnonzero(touched).astype(np.int64)

    def activate(self, x: float, behind: float, ahead: float | None = None) -> None:
        """Integrate only the free particles whose bonding-time x lies within ``behind`` before
        and ``ahead`` (None: ``behind``) after ``x`` (and the bonds touching them); the others
        are frozen at rest."""
        offset = self.pos0[:, 0] - x
        near = (offset > -behind) & (offset < (behind if ahead is None else ahead))
        active = near & ~self.fixed
        frozen = ~active
        self.vel[frozen] = 0.0
        self.omega[frozen] = 0.0
        self.free = np.flatnonzero(active).astype(np.int64)
        b = self.bonds
        self.active_bonds = np.flatnonzero(active[b.i] | active[b.j]).astype(np.int64)
        self._active = active
        self._window()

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


_NO_CONTACT = Contact(1.0, 1.0, 0.0, 0.0, 0.0, 0.0)


def ball_state(system: System) -> BallState:
    """The ball's bundle for the kernels (a placeholder with ``present`` False without one)."""
    ball = system.ball
    if ball is None:
        z3 = np.zeros(3)
        return BallState(
            False,
            z3,
            z3.copy(),
            z3.copy(),
            system.ball_force,
            np.zeros((system.n, 3)),
            np.zeros(0, dtype=np.int64),
            np.zeros(L_SIZE),
            np.zeros(2),
            np.zeros(2),
            1.0,
            1.0,
            _NO_CONTACT,
            np.zeros(0),
            np.zeros((1, WORK_SIZE)),
        )
    return BallState(
        True,
        ball.pos,
        ball.vel,
        ball.omega,
        system.ball_force,
        ball.xi,
        ball.candidates,
        ball.load,
        ball.ring_x,
        ball.ring_s,
        float(ball.mass),
        float(ball.radius),
        ball.contact,
        ball.zone_x,
        ball.work,
    )


def kernel_state(system: System) -> tuple[Particles, PairList, Active, BallState]:
    """The bundles of :func:`model.dem.kernels.run_chunk` sharing the system's arrays."""
    particles = Particles(
        system.pos,
        system.vel,
        system.omega,
        system.theta,
        system.pos0,
        system.radius,
        system.mass,
        system.inertia,
        system.force,
        system.moment,
        system.state,
        system.fm,
    )
    pairs = PairList(system.pairs, system.pair_bond, system.xi)
    active = Active(system.free, system.active_bonds, system.active_pairs, system.touched)
    return particles, pairs, active, ball_state(system)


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


@dataclass(frozen=True)
class ContactSpec:
    """Contact constants of one material's particles (docs/dem.md).

    Attributes
    ----------
    restitution : [-] (Tsuji's alpha_d from it); friction, rolling_friction : [-]
    surface_energy : DMT adhesion energy [J/m^2]
    """

    restitution: float = 1.0
    friction: float = 0.0
    rolling_friction: float = 0.0
    surface_energy: float = 0.0

    def contact(self, E1: float, nu1: float, E2: float, nu2: float) -> Contact:
        """The kernels' constants for a contact of materials (E1, nu1) and (E2, nu2)."""
        return Contact(
            effective_modulus(E1, nu1, E2, nu2),
            effective_shear_modulus(E1, nu1, E2, nu2),
            tsuji_alpha(self.restitution),
            self.friction,
            self.rolling_friction,
            self.surface_energy,
        )


def particle_system(
    pos: np.ndarray,
    radius: float,
    density: float,
    E: float,
    nu: float,
    *,
    vel: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    bonds: BondSpec | None = None,
    contact: ContactSpec | None = None,
    time_step_fraction: float = 0.5,
    dt: float | None = None,
) -> System:
    """A system of equal particles of one material (for verification and small studies).

    Parameters
    ----------
    pos : centres [m], shape (N, 3); radius : particle radius [m]; density : [kg/m^3]
    E, nu : Young's modulus [Pa] and Poisson's ratio [-] (particles and bonds unless
        ``bonds.modulus`` is set)
    vel : initial velocities [m/s]; fixed : particles held fixed
    bonds : bond every touching pair with these constants (None: no bonds)
    contact : contact constants (None: elastic, frictionless, no adhesion)
    time_step_fraction : dt over the critical step (used when ``dt`` is None and bonds exist)
    dt : time step [s]
    """
    pos = np.array(pos, dtype=float)
    n = pos.shape[0]
    radii = np.full(n, float(radius))
    mass = np.full(n, density * 4.0 / 3.0 * math.pi * radius**3)
    inertia = 0.4 * mass * radius**2
    fixed = np.zeros(n, dtype=bool) if fixed is None else np.asarray(fixed, dtype=bool)
    spec = bonds if bonds is not None else BondSpec()
    if spec.modulus is None:
        spec = BondSpec(**{**spec.__dict__, "modulus": E})
    pairs = bond_pairs(pos, radii) if bonds is not None else np.zeros((0, 2), dtype=np.int64)
    bond_set = make_bonds(pos, radii, mass, fixed, pairs, spec)
    if dt is None:
        dt = time_step_fraction * critical_time_step(mass, inertia, radii, bond_set)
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
        bonds=bond_set,
        contact=(contact or ContactSpec()).contact(E, nu, E, nu),
        dt=float(dt),
        skin=0.1 * 2.0 * radius,
    )
