"""Per-pass fatigue damage of the DEM's bonds (docs/dem.md, Damage): D = (sigma_max / sigma_c)^m
+ (tau_max / tau_c)^m over a stress history, with the rate-impact law's exponent m
(docs/model.md 11.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groovewear.model.dem.bonds import BondSpec
from groovewear.model.dem.integrate import compute_forces, particle_system
from groovewear.model.dem.simulate import bond_damage
from groovewear.model.parameters import Numerics

R = 10e-6
RHO, E, NU = 7810.0, 207e9, 0.30
SIGMA_C, TAU_C = 2.0e9, 1.5e9


def _pair():
    pos = [[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]]
    spec = BondSpec(tensile_strength=SIGMA_C, shear_strength=TAU_C)
    return particle_system(pos, R, RHO, E, NU, fixed=[True, False], bonds=spec)


def test_damage_of_a_hand_computed_bond_history():
    system = _pair()
    b = system.bonds
    # k_n = E_c / L with L = 2R; k_s = k_n / 2.5
    kn, ks = E / (2 * R), E / (2 * R) / 2.5
    assert b.kn[0] == pytest.approx(kn, rel=1e-12) and b.ks[0] == pytest.approx(ks, rel=1e-12)
    # the history: stretch 30 nm, compress 50 nm, shear 40 nm (no rotation), back to rest
    history = [
        (10e-9, 0.0),
        (30e-9, 0.0),
        (20e-9, 0.0),
        (-50e-9, 0.0),
        (0.0, 20e-9),
        (0.0, -40e-9),
        (0.0, 10e-9),
        (0.0, 0.0),
    ]
    for un, us in history:
        system.pos[1] = system.pos0[1] + np.array([un, us, 0.0])
        system.theta[1] = 0.0
        compute_forces(system)
    assert b.intact[0]
    # sigma = k_n d_n (no bending), tau = k_s |d_s| (no twist), their maxima over the history
    sigma_max, tau_max = kn * 30e-9, ks * 40e-9
    assert sigma_max == pytest.approx(310.5e6, rel=1e-12)  # 207e9 / 20e-6 * 30e-9
    assert tau_max == pytest.approx(165.6e6, rel=1e-12)  # 207e9 / 20e-6 / 2.5 * 40e-9
    assert b.sigma_max[0] == pytest.approx(sigma_max, rel=1e-9)
    assert b.tau_max[0] == pytest.approx(tau_max, rel=1e-9)
    m = Numerics().rate_exponent
    D = bond_damage(b.sigma_max, b.tau_max, b.sigma_c, b.tau_c, m)[0]
    expected = (310.5e6 / 2.0e9) ** m + (165.6e6 / 1.5e9) ** m
    assert D == pytest.approx(expected, rel=1e-9)
    # by hand at the shipped m = 9 (docs/model.md 16.6's refit): 0.15525^9 = 5.24e-8,
    # 0.1104^9 = 2.44e-9
    assert m == 9.0
    assert D == pytest.approx(5.48e-8, rel=0.01)


def test_compression_does_no_damage_and_strength_is_one_pass():
    system = _pair()
    b = system.bonds
    system.pos[1] = system.pos0[1] + np.array([-20e-9, 0.0, 0.0])
    compute_forces(system)
    m = 3.0
    assert b.sigma_max[0] == 0.0 and b.tau_max[0] == 0.0
    assert bond_damage(b.sigma_max, b.tau_max, b.sigma_c, b.tau_c, m)[0] == 0.0
    # a bond loaded to its strength has D = 1: one pass to break (the static criterion)
    D = bond_damage(np.array([SIGMA_C]), np.array([0.0]), b.sigma_c, b.tau_c, m)[0]
    assert D == 1.0
    # the maxima keep the stress at the step of breaking (D >= 1 for a broken bond)
    limit = SIGMA_C / b.kn[0]
    system.pos[1] = system.pos0[1] + np.array([1.01 * limit, 0.0, 0.0])
    compute_forces(system)
    assert not b.intact[0]
    assert b.sigma_max[0] == pytest.approx(1.01 * SIGMA_C, rel=1e-9)
    assert bond_damage(b.sigma_max, b.tau_max, b.sigma_c, b.tau_c, m)[0] == pytest.approx(
        1.01**3, rel=1e-9
    )
    assert math.isfinite(b.sigma_max[0])
