"""The numba kernels of the DEM (docs/dem.md): particle-pair and ball contacts, the ball's
load, the force evaluation and the velocity-Verlet chunk.

Every kernel takes the bundles of :mod:`model.dem.state` (``p``: :class:`Particles`,
``bonds``: :class:`model.dem.bonds.Bonds`, ``pl``: :class:`PairList`, ``c``:
:class:`model.dem.contacts.Contact`, ``ball``: :class:`BallState`, ``active``:
:class:`Active`) and writes into their arrays in place. ``njit(cache=True, fastmath=True)``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from groovewear.model.dem.bonds import bond_forces
from groovewear.model.dem.contacts import hertz_mindlin
from groovewear.model.dem.state import (
    L_BODY,
    L_CBALL,
    L_DIR,
    L_KI,
    L_MODE,
    L_MOVE,
    L_Q0,
    L_T,
    L_TRAMP,
    L_VIN,
    L_VOUT,
    L_XG0,
    L_XG1,
)


@nb.njit(cache=True, fastmath=True)
def _pair_contacts(p, pl, active, intact, c, dt):
    """Hertz-Mindlin contacts of the listed pairs (docs/dem.md); returns the largest normal
    force [N]."""
    pos, vel, omega, radius, mass, inertia = p.pos, p.vel, p.omega, p.radius, p.mass, p.inertia
    force, moment = p.force, p.moment
    pairs, pair_bond, xi = pl.pairs, pl.pair_bond, pl.xi
    mu_r = c.mu_r
    fmax = 0.0
    for kq in range(active.size):
        q = active[kq]
        b = pair_bond[q]
        if b >= 0 and intact[b]:
            continue  # the intact parallel bond carries the pair (docs/dem.md)
        i = pairs[q, 0]
        j = pairs[q, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        delta = radius[i] + radius[j] - dist
        if delta <= 0.0:
            xi[q, 0] = 0.0
            xi[q, 1] = 0.0
            xi[q, 2] = 0.0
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
            (nx, ny, nz),
            (vrx, vry, vrz),
            (xi[q, 0], xi[q, 1], xi[q, 2]),
            R_star,
            m_star,
            c,
            dt,
        )
        xi[q, 0] = x0
        xi[q, 1] = x1
        xi[q, 2] = x2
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
def _record_contact(work, zone_x, x0, Fn, f, n, vr, dt):
    """Add one ball contact's step to the record of its particle's zone (by the particle's
    bonding-time x): normal impulse, friction work f_t . v_t dt (the energy the tangential
    force takes from the relative motion: dissipated by sliding and damping, or stored in the
    Mindlin spring), tangential impulse, largest normal force (model.dem.state.W_*)."""
    z = 0
    while z < zone_x.size and x0 > zone_x[z]:
        z += 1
    fx, fy, fz = f
    nx, ny, nz = n
    vrx, vry, vrz = vr
    vn = vrx * nx + vry * ny + vrz * nz
    if Fn > 0.0:
        work[z, 0] += Fn * dt
    work[z, 1] += (fx * (vrx - vn * nx) + fy * (vry - vn * ny) + fz * (vrz - vn * nz)) * dt
    work[z, 2] += math.sqrt(fx * fx + fy * fy + fz * fz) * dt
    if Fn > work[z, 3]:
        work[z, 3] = Fn


@nb.njit(cache=True, fastmath=True)
def _ball_contacts(p, ball, dt):
    """Contacts of the ball (body i, infinitely heavy in rolling and spin) with its candidate
    particles; adds the particles' reaction to ``bforce``. Returns the largest normal force."""
    pos, vel, omega, radius, mass, inertia = p.pos, p.vel, p.omega, p.radius, p.mass, p.inertia
    force, moment = p.force, p.moment
    cand, bpos, bvel, bomega, bforce, xi = (
        ball.cand,
        ball.pos,
        ball.vel,
        ball.omega,
        ball.force,
        ball.xi,
    )
    R = ball.radius
    c = ball.contact
    mu_r = c.mu_r
    pos0, zone_x, work = p.pos0, ball.zone_x, ball.work
    fmax = 0.0
    for kc in range(cand.size):
        k = cand[kc]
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
            (nx, ny, nz),
            (vrx, vry, vrz),
            (xi[k, 0], xi[k, 1], xi[k, 2]),
            R_star,
            mass[k],
            c,
            dt,
        )
        xi[k, 0] = x0
        xi[k, 1] = x1
        xi[k, 2] = x2
        if Fn > fmax:
            fmax = Fn
        _record_contact(
            work, zone_x, pos0[k, 0], Fn, (fx, fy, fz), (nx, ny, nz), (vrx, vry, vrz), dt
        )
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
def _ball_load(ball, out):
    """External force on the ball: its body force, plus the ramped load (mode 0) or the inner
    ring as a Hertz spring Q = K_i max(s_i(x) - s, 0)^(3/2) along the load direction (mode 1).
    Writes the force into ``out``; returns the inner-ring load Q [N]."""
    bpos, bvel, load, ring_x, ring_s = ball.pos, ball.vel, ball.load, ball.ring_x, ball.ring_s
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
def _forces(p, bonds, active, pl, c, ball, step, dt, stats):
    """All forces of the current state in the active window (``active``): bonds, particle
    pairs, the ball's contacts. Updates stats[0] (largest pair normal force) and stats[1]
    (largest ball-particle normal force); returns the bonds broken."""
    fm = p.fm
    touched = active.touched
    for k in range(touched.size):
        i = touched[k]
        for d in range(6):
            fm[i, d] = 0.0
    cand = ball.cand
    for k in range(cand.size):
        i = cand[k]
        for d in range(6):
            fm[i, d] = 0.0
    ball.force[:] = 0.0
    broken = bond_forces(p, bonds, active.bonds, step)
    fpp = _pair_contacts(p, pl, active.pairs, bonds.intact, c, dt)
    fb = 0.0
    if ball.present:
        fb = _ball_contacts(p, ball, dt)
    if fpp > stats[0]:
        stats[0] = fpp
    if fb > stats[1]:
        stats[1] = fb
    return broken


@nb.njit(cache=True, fastmath=True)
def run_chunk(nsteps, step0, dt, active, p, bonds, pl, c, ball, stats):
    """Advance ``nsteps`` velocity-Verlet steps of the particles ``p`` (the ``active.free``
    ones) and the ball, with the bonds ``bonds`` (``active.bonds`` evaluated), the Verlet list
    ``pl`` and the particle contact constants ``c``. ``stats`` (float64, 8) accumulates: 0 largest
    particle-pair normal force, 1 largest ball-particle normal force, 2 largest ball-bed force
    magnitude, 3 largest free-particle speed, 4 smallest ball z, 5 inner-ring load at the end,
    6 largest inner-ring load, 7 bonds broken. Forces must be current on entry."""
    free = active.free
    pos, vel, omega, theta, mass, inertia = p.pos, p.vel, p.omega, p.theta, p.mass, p.inertia
    force, moment = p.force, p.moment
    has_ball = ball.present
    bpos, bvel, bforce, load, bmass = ball.pos, ball.vel, ball.force, ball.load, ball.mass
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
            Q = _ball_load(ball, bext)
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
        stats[7] += _forces(p, bonds, active, pl, c, ball, step, dt, stats)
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
            Q = _ball_load(ball, bext)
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
