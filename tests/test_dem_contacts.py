"""Verification of the DEM contact laws (docs/dem.md, paper B B(16) to B(24))."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groovewear.model.dem.contacts import (
    Contact,
    effective_modulus,
    effective_shear_modulus,
    hertz_collision,
    hertz_mindlin,
    tsuji_alpha,
)
from groovewear.model.dem.integrate import ContactSpec, advance, compute_forces, particle_system

R = 10e-6  # particle radius [m]
RHO, E, NU = 7810.0, 207e9, 0.30  # bearing steel, paper B Table 2


def _collide(v0: float, restitution: float, steps_per_contact: int = 1000):
    """Head-on collision of two equal free spheres; returns (contact time [s], peak normal
    force [N], restitution [-]) measured by the integrator."""
    gap = 1e-9
    pos = [[0.0, 0.0, 0.0], [2 * R + gap, 0.0, 0.0]]
    vel = [[v0 / 2, 0.0, 0.0], [-v0 / 2, 0.0, 0.0]]
    m = RHO * 4 / 3 * math.pi * R**3
    t_c, _ = hertz_collision(m / 2, R / 2, effective_modulus(E, NU, E, NU), v0)
    system = particle_system(
        pos, R, RHO, E, NU, vel=vel, contact=ContactSpec(restitution), dt=t_c / steps_per_contact
    )
    compute_forces(system)
    stats = np.zeros(8)
    stats[4] = np.inf
    touching = 0
    for _ in range(10 * steps_per_contact):
        advance(system, 1, stats=stats)
        if np.linalg.norm(system.pos[1] - system.pos[0]) < 2 * R:
            touching += 1
        elif touching:
            break
    e = (system.vel[1, 0] - system.vel[0, 0]) / v0
    return touching * system.dt, stats[0], e


@pytest.mark.parametrize("v0", [0.05, 1.0])
def test_head_on_hertz_collision_matches_closed_form(v0):
    m = RHO * 4 / 3 * math.pi * R**3
    t_ref, f_ref = hertz_collision(m / 2, R / 2, effective_modulus(E, NU, E, NU), v0)
    t_c, f_max, e = _collide(v0, restitution=1.0)
    assert t_c == pytest.approx(t_ref, rel=0.02)
    assert f_max == pytest.approx(f_ref, rel=0.02)
    assert e == pytest.approx(1.0, abs=1e-3)


def test_hertz_closed_form_reference_numbers():
    # Johnson (1985) 11.2: t_c = 2.9432 delta_max / v0 for the Hertz impact
    m_star, R_star, E_star, v0 = 1e-6, 1e-3, 1e11, 1.0
    t_c, f_max = hertz_collision(m_star, R_star, E_star, v0)
    d_max = (15 * m_star * v0**2 / (16 * E_star * math.sqrt(R_star))) ** 0.4
    assert t_c == pytest.approx(2.9432 * d_max / v0, rel=1e-4)
    assert f_max == pytest.approx(4 / 3 * E_star * math.sqrt(R_star) * d_max**1.5, rel=1e-12)


@pytest.mark.parametrize("target", [0.56, 0.45])
@pytest.mark.parametrize("v0", [0.1, 2.0])
def test_tsuji_damping_gives_the_target_restitution(target, v0):
    _, _, e = _collide(v0, restitution=target)
    assert e == pytest.approx(target, rel=0.02)


def test_tsuji_alpha_values_and_errors():
    assert tsuji_alpha(1.0) == 0.0
    # alpha rises as the restitution falls
    assert tsuji_alpha(0.45) > tsuji_alpha(0.56) > tsuji_alpha(0.9) > 0.0
    with pytest.raises(ValueError, match=r"restitution: must be in \(0, 1\]"):
        tsuji_alpha(0.0)
    with pytest.raises(ValueError, match="restitution"):
        tsuji_alpha(1.5)


def test_effective_moduli_reference():
    # steel on steel: E* = E / (2 (1 - nu^2)), G* = G / (2 (2 - nu))
    assert effective_modulus(E, NU, E, NU) == pytest.approx(E / (2 * (1 - NU**2)), rel=1e-12)
    G = E / (2 * (1 + NU))
    assert effective_shear_modulus(E, NU, E, NU) == pytest.approx(G / (2 * (2 - NU)), rel=1e-12)


def test_tangential_force_never_exceeds_coulomb():
    rng = np.random.default_rng(42)
    E_star = effective_modulus(E, NU, E, NU)
    G_star = effective_shear_modulus(E, NU, E, NU)
    alpha = tsuji_alpha(0.56)
    mu = 0.08
    checked = 0
    for _ in range(2000):
        delta = 10 ** rng.uniform(-10, -7)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        vr = rng.normal(scale=rng.choice([1e-3, 1.0, 10.0]), size=3)
        xi = rng.normal(scale=10 ** rng.uniform(-10, -6), size=3)
        dgamma = rng.choice([0.0, 0.5])
        c = Contact(E_star, G_star, alpha, mu, 0.0, dgamma)
        Fn, fx, fy, fz, *_ = hertz_mindlin(
            delta, tuple(n), tuple(vr), tuple(xi), R / 2, 1e-11, c, 1e-9
        )
        F_adh = 2 * math.pi * (R / 2) * dgamma
        ft = math.sqrt(fx * fx + fy * fy + fz * fz)
        assert ft <= mu * (Fn + F_adh) * (1 + 1e-12) + 1e-300
        # the tangential force lies in the tangent plane
        assert abs(fx * n[0] + fy * n[1] + fz * n[2]) <= 1e-9 * max(ft, 1e-300) + 1e-300
        checked += ft > 0
    assert checked > 1000


def test_mindlin_stiffness_below_the_coulomb_limit():
    E_star = effective_modulus(E, NU, E, NU)
    G_star = effective_shear_modulus(E, NU, E, NU)
    delta, R_star, dt = 1e-8, R / 2, 1e-9
    # a small tangential velocity for one step, no damping: f = k_t v dt, k_t = 8 G* sqrt(R* d)
    c = Contact(E_star, G_star, 0.0, 0.5, 0.0, 0.0)
    _, fx, fy, fz, xix, _, _ = hertz_mindlin(
        delta, (0.0, 0.0, 1.0), (1e-3, 0.0, 0.0), (0.0, 0.0, 0.0), R_star, 1e-11, c, dt
    )
    k_t = 8 * G_star * math.sqrt(R_star * delta)
    assert xix == pytest.approx(1e-3 * dt, rel=1e-12)
    assert fx == pytest.approx(k_t * 1e-3 * dt, rel=1e-9)
    assert fy == 0.0 and fz == 0.0


def test_dmt_adhesion_lowers_the_normal_force():
    E_star = effective_modulus(E, NU, E, NU)
    G_star = effective_shear_modulus(E, NU, E, NU)
    z3 = (0.0, 0.0, 0.0)
    c0 = Contact(E_star, G_star, 0.0, 0.1, 0.0, 0.0)
    c1 = c0._replace(dgamma=0.05)
    Fn0 = hertz_mindlin(1e-8, (0.0, 0.0, 1.0), z3, z3, R / 2, 1e-11, c0, 1e-9)[0]
    Fn1 = hertz_mindlin(1e-8, (0.0, 0.0, 1.0), z3, z3, R / 2, 1e-11, c1, 1e-9)[0]
    assert Fn0 == pytest.approx(4 / 3 * E_star * math.sqrt(R / 2) * 1e-12, rel=1e-9)
    assert Fn0 - Fn1 == pytest.approx(2 * math.pi * (R / 2) * 0.05, rel=1e-12)  # B(19)
