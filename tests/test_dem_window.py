"""The active window of the DEM pass (docs/dem.md, Simplifications 8): which particles are
integrated, which bonds and pairs evaluated, which forces rebuilt."""

from __future__ import annotations

import numpy as np

from groovewear.model.dem.bonds import BondSpec
from groovewear.model.dem.integrate import advance, compute_forces, particle_system
from groovewear.model.dem.parameters import DemParams

R = 10e-6
D = 2 * R


def _line(n: int = 11):
    pos = [[D * k, 0.0, 0.0] for k in range(n)]
    return particle_system(pos, R, 7810.0, 207e9, 0.3, bonds=BondSpec())


def test_window_behind_and_ahead_of_the_ball():
    system = _line()
    # ball at x = 5 d: 1.5 d behind, 3.5 d ahead -> particles 4..8
    system.activate(5 * D, 1.5 * D, 3.5 * D)
    assert system.free.tolist() == [4, 5, 6, 7, 8]
    # bonds (k, k+1) touching an integrated particle: 3-4 .. 8-9
    b = system.bonds
    assert [(int(b.i[k]), int(b.j[k])) for k in system.active_bonds] == [
        (3, 4),
        (4, 5),
        (5, 6),
        (6, 7),
        (7, 8),
        (8, 9),
    ]
    pairs = system.pairs[system.active_pairs]
    assert ((np.isin(pairs, system.free)).any(axis=1)).all()
    # forces rebuilt: the integrated particles and their neighbours 3 and 9
    assert system.touched.tolist() == [3, 4, 5, 6, 7, 8, 9]
    # symmetric when ahead is not given
    system.activate(5 * D, 1.5 * D)
    assert system.free.tolist() == [4, 5, 6]


def test_frozen_particles_do_not_move_and_keep_their_force():
    system = _line()
    system.pos[:, 0] += np.linspace(0.0, 1e-9, system.n)  # a uniform stretch
    compute_forces(system)
    system.activate(5 * D, 1.5 * D, 3.5 * D)
    before = system.pos.copy()
    advance(system, 50)
    frozen = np.setdiff1d(np.arange(system.n), system.free)
    np.testing.assert_array_equal(system.pos[frozen], before[frozen])
    assert (system.pos[system.free] != before[system.free]).any()
    # particle 0 is beyond the touched ones: its force is the one of the full evaluation
    k = system.bonds.kn[0] * system.bonds.area[0]
    assert abs(system.force[0, 0] - k * 1e-10) < 1e-9 * k * 1e-10


def test_default_window_lengths():
    dem = DemParams()
    assert dem.active_length == 0.4e-3 and dem.active_length_behind == 0.25e-3
