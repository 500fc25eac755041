"""Explicit time integration of the bonded particles and the ball (docs/dem.md).

Velocity Verlet (kick-drift-kick) for the particles' translations and rotations; the ball is
a rigid sphere whose rolling-direction position and spin are prescribed (its trajectory) and
whose axial and radial motion follows its load and the particles' reaction. Forces are found
from a Verlet neighbour list of particle pairs (rebuilt when a particle has moved half the
skin), the ball's candidate particles (refreshed every chunk of steps), and the bonds. The
kernels (:mod:`model.dem.kernels`) are numba-compiled with ``cache=True``; :func:`advance`
runs them in chunks. The state and its bundles are in :mod:`model.dem.state`.

The time step is ``fraction`` times the critical step 2 / omega_max, with omega_max bounded by
Gershgorin's theorem over the bonded lattice's translational and rotational stiffness
(:func:`critical_time_step`).
"""

from __future__ import annotations

import numpy as np

from groovewear.model.dem.bonds import bond_energy
from groovewear.model.dem.kernels import _forces, run_chunk
from groovewear.model.dem.state import (
    Ball,
    ContactSpec,
    System,
    critical_time_step,
    kernel_state,
    new_stats,
    particle_system,
)

__all__ = [
    "Ball",
    "ContactSpec",
    "System",
    "advance",
    "compute_forces",
    "critical_time_step",
    "kinetic_energy",
    "new_stats",
    "particle_system",
    "potential_energy",
]


def compute_forces(system: System) -> None:
    """Evaluate the forces of the current state (needed once before the first step)."""
    _call(system, 0, new_stats())


def _call(system: System, nsteps: int, stats: np.ndarray) -> None:
    particles, pairs, active, ball = kernel_state(system)
    if nsteps == 0:
        stats[7] += _forces(
            particles,
            system.bonds,
            active,
            pairs,
            system.contact,
            ball,
            system.step,
            system.dt,
            stats,
        )
        return
    system.step = run_chunk(
        nsteps,
        system.step,
        system.dt,
        active,
        particles,
        system.bonds,
        pairs,
        system.contact,
        ball,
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
    stats : accumulator (see :func:`model.dem.kernels.run_chunk`); a new one when None
    ball_reach : extra reach of the ball's candidate list [m]; default the skin

    Returns
    -------
    stats
    """
    if stats is None:
        stats = new_stats()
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
    e = bond_energy(system.pos, system.pos0, system.theta, system.radius, system.bonds)
    if system.pairs.shape[0]:
        i, j = system.pairs[:, 0], system.pairs[:, 1]
        dist = np.linalg.norm(system.pos[j] - system.pos[i], axis=1)
        delta = np.maximum(system.radius[i] + system.radius[j] - dist, 0.0)
        R_star = system.radius[i] * system.radius[j] / (system.radius[i] + system.radius[j])
        K = 4.0 / 3.0 * system.contact.E_star * np.sqrt(R_star)
        e += float((0.4 * K * delta**2.5).sum())
    return float(e)
