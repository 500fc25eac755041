"""Verification of the parallel bonds and the integrator (docs/dem.md, Potyondy & Cundall 2004)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groovewear.model.dem.bonds import BondSpec, bond_pairs
from groovewear.model.dem.integrate import (
    ContactSpec,
    advance,
    compute_forces,
    kinetic_energy,
    particle_system,
    potential_energy,
)
from groovewear.model.dem.packing import hcp_lattice
from groovewear.model.dem.parameters import DemParams

R = 10e-6
RHO, E, NU = 7810.0, 207e9, 0.30


def _chain(n: int, fixed=None, time_step_fraction=0.5, **bond):
    pos = [[2 * R * k, 0.0, 0.0] for k in range(n)]
    return particle_system(
        pos,
        R,
        RHO,
        E,
        NU,
        fixed=fixed,
        bonds=BondSpec(**bond),
        time_step_fraction=time_step_fraction,
    )


def test_bonded_chain_axial_stiffness():
    n = 6
    system = _chain(n)
    b = system.bonds
    assert b.count == n - 1
    k_bond = E / (2 * R) * math.pi * R**2  # k_n A with k_n = E_c / L, A = pi R_b^2
    assert b.kn[0] * b.area[0] == pytest.approx(k_bond, rel=1e-12)
    # uniform stretch: the chain of n - 1 bonds in series has stiffness k_bond / (n - 1)
    elongation = 1e-9
    system.pos[:, 0] += np.arange(n) * elongation / (n - 1)
    compute_forces(system)
    assert system.force[-1, 0] == pytest.approx(-k_bond / (n - 1) * elongation, rel=1e-9)
    assert system.force[0, 0] == pytest.approx(k_bond / (n - 1) * elongation, rel=1e-9)
    np.testing.assert_allclose(system.force[1:-1], 0.0, atol=1e-9 * k_bond * elongation)


def test_two_particle_bond_oscillates_at_its_frequency():
    system = _chain(2, fixed=[True, False], time_step_fraction=0.05)
    k = system.bonds.kn[0] * system.bonds.area[0]
    m = system.mass[1]
    system.pos[1, 0] += 1e-9
    compute_forces(system)
    x = []
    for _ in range(40):
        advance(system, 25)
        x.append(system.pos[1, 0] - 2 * R)
    x = np.array(x)
    t = np.arange(1, 41) * 25 * system.dt
    # zero crossings give the period 2 pi sqrt(m / k)
    s = np.sign(x)
    cross = np.flatnonzero(s[1:] != s[:-1])
    t_cross = t[cross] - x[cross] * (t[cross + 1] - t[cross]) / (x[cross + 1] - x[cross])
    period = 2 * np.mean(np.diff(t_cross))
    assert period == pytest.approx(2 * math.pi * math.sqrt(m / k), rel=0.01)


@pytest.mark.parametrize("mode", ["tension", "shear"])
def test_bond_breaks_at_its_strength_and_not_before(mode):
    sigma_c, tau_c = 2.0e9, 1.5e9
    system = _chain(2, fixed=[True, False], tensile_strength=sigma_c, shear_strength=tau_c)
    b = system.bonds
    kn, ks = b.kn[0], b.ks[0]
    direction = np.array([1.0, 0.0, 0.0]) if mode == "tension" else np.array([0.0, 1.0, 0.0])
    limit = sigma_c / kn if mode == "tension" else tau_c / ks  # displacement at the strength
    steps = 400
    broke_at = None
    for k in range(1, steps + 1):
        u = 1.5 * limit * k / steps
        system.pos[1] = system.pos0[1] + u * direction
        if mode == "shear":  # keep the particle's rotation from adding bending
            system.theta[1] = 0.0
        compute_forces(system)
        if not b.intact[0]:
            broke_at = u
            break
        # while it holds, the bond force is the elastic one
        f = system.force[0] @ direction
        expected = (kn if mode == "tension" else ks) * b.area[0] * u
        assert f == pytest.approx(expected, rel=1e-9)
        assert u <= limit * (1 + 1e-12)
    assert broke_at is not None
    assert limit < broke_at <= limit + 1.5 * limit / steps
    # once broken, no force and it stays broken
    compute_forces(system)
    np.testing.assert_allclose(system.force, 0.0)


def test_bending_adds_to_the_tensile_stress():
    system = _chain(2, fixed=[True, False], tensile_strength=1e9, shear_strength=1e30)
    b = system.bonds
    limit = b.sigma_c[0] / (b.kn[0] * b.radius[0])  # sigma = k_n R_b |theta_s|
    system.theta[1] = [0.0, 0.0, 0.99 * limit]
    compute_forces(system)
    assert b.intact[0]
    # bending k_n I theta plus the shear of the contact point's lever: k_s A r^2 theta
    theta = 0.99 * limit
    M = (b.kn[0] * b.inertia[0] + b.ks[0] * b.area[0] * R**2) * theta
    assert system.moment[1, 2] == pytest.approx(-M, rel=1e-9)
    system.theta[1] = [0.0, 0.0, 1.01 * limit]
    compute_forces(system)
    assert not b.intact[0]


def test_energy_drift_over_10000_undamped_steps():
    """At the default time-step fraction the total energy stays within 0.5 % of its start at
    every sampled step (not only on average)."""
    rng = np.random.default_rng(7)
    pts = hcp_lattice(np.zeros(3), np.array([5, 4, 3]) * 2 * R, 2 * R)
    vel = rng.normal(scale=0.05, size=pts.shape)
    vel -= vel.mean(axis=0)
    system = particle_system(
        pts,
        R,
        RHO,
        E,
        NU,
        vel=vel,
        bonds=BondSpec(),
        time_step_fraction=DemParams().time_step_fraction,
    )
    system.omega[:] = rng.normal(scale=2e3, size=pts.shape)
    assert system.bonds.count >= 3 * len(pts)
    compute_forces(system)
    e0 = kinetic_energy(system) + potential_energy(system)
    energies = []
    for _ in range(100):
        advance(system, 100)
        energies.append(kinetic_energy(system) + potential_energy(system))
    drift = np.max(np.abs(np.array(energies) - e0)) / e0
    assert system.step == 10_000
    assert drift < 0.005
    # and energy really moved between kinetic and potential (the check is not vacuous)
    assert potential_energy(system) > 0.05 * e0


def test_bond_pairs_of_an_hcp_lattice_have_twelve_neighbours_inside():
    pts = hcp_lattice(np.zeros(3), np.array([8, 8, 8]) * 2 * R, 2 * R)
    pairs = bond_pairs(pts, np.full(len(pts), R))
    counts = np.bincount(pairs.ravel(), minlength=len(pts))
    assert counts.max() == 12
    centre = np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1))
    assert counts[centre] == 12


def test_runs_are_reproducible_bit_for_bit():
    def run():
        rng = np.random.default_rng(3)
        pts = hcp_lattice(np.zeros(3), np.array([4, 4, 3]) * 2 * R, 2 * R)
        vel = rng.normal(scale=2.0, size=pts.shape)
        system = particle_system(
            pts,
            R,
            RHO,
            E,
            NU,
            vel=vel,
            bonds=BondSpec(tensile_strength=3e7, shear_strength=3e7, damping=0.1),
            contact=ContactSpec(restitution=0.56, friction=0.08, rolling_friction=0.05),
        )
        compute_forces(system)
        advance(system, 3000)
        return system

    a, b = run(), run()
    assert (~a.bonds.intact).sum() > 0  # bonds broke, contacts formed
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.omega, b.omega)
    np.testing.assert_array_equal(a.bonds.break_step, b.bonds.break_step)
