"""One DEM groove pass: build the region, load the ball, roll it through, count broken bonds
(docs/dem.md). :func:`evaluate_dem` is the fidelity-"dem" evaluator of the sweep engine."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from groovewear.model.dem import state as st
from groovewear.model.dem.bonds import Bonds, BondSpec, bond_pairs, make_bonds
from groovewear.model.dem.integrate import (
    Ball,
    ContactSpec,
    System,
    advance,
    compute_forces,
    critical_time_step,
    new_stats,
)
from groovewear.model.dem.outputs import DemResult
from groovewear.model.dem.packing import Packing, pack_region
from groovewear.model.dem.parameters import DemParams
from groovewear.model.dem.state import W_FRICTION, W_IMPULSE, W_PEAK, W_TANGENTIAL, WORK_SIZE
from groovewear.model.dem.trajectory import Trajectory, first_touch, trajectory
from groovewear.model.outputs import REGIONS
from groovewear.model.parameters import Params

#: steps per compiled call
CHUNK = 100


@dataclass
class Setup:
    """Everything built before the pass: the region, the system and the ball's path."""

    dem: DemParams
    packing: Packing
    system: System
    path: Trajectory
    critical_dt: float
    edge_radius: float
    damage_exponent: float


def groove_length(dem: DemParams) -> float:
    """Simulated recess length L_g = 2 end_length + middle_length [m]."""
    return 2.0 * dem.end_length + dem.middle_length


def build(params: Params, dem: DemParams) -> Setup:
    """Pack the region, bond it, place the ball (not yet loaded)."""
    ring, ball_mat = params.ring, params.ball
    L_g = groove_length(dem)
    path = trajectory(params, L_g, dem.outside_length)
    pack = pack_region(
        dem.particle_diameter,
        params.bearing.outer_curvature,
        params.groove.width,
        params.groove.edge_radius,
        L_g,
        dem.outside_length,
        dem.half_width,
        dem.depth,
    )
    n = pack.count
    r = dem.particle_diameter / 2.0
    radius = np.full(n, r)
    mass = np.full(n, dem.mass_scaling * ring.density * 4.0 / 3.0 * math.pi * r**3)
    inertia = 0.4 * mass * r**2
    pairs = bond_pairs(pack.pos, radius)
    bonds = make_bonds(
        pack.pos,
        radius,
        mass,
        pack.fixed,
        pairs,
        BondSpec(
            modulus=dem.bond_modulus if dem.bond_modulus is not None else ring.E,
            stiffness_ratio=dem.stiffness_ratio,
            radius_ratio=dem.bond_radius_ratio,
            tensile_strength=dem.tensile_strength,
            shear_strength=dem.shear_strength,
            damping=dem.bond_damping,
            strength_scatter=dem.strength_scatter,
            seed=dem.seed,
        ),
    )
    dt_crit = critical_time_step(mass, inertia, radius, bonds)
    e_pp = dem.restitution_particles or ring.restitution
    e_bp = dem.restitution_ball or ball_mat.restitution
    R = params.bearing.ball_diameter / 2.0
    # place the ball just touching the packed raceway along its load direction
    centre = path.nominal_centre.copy()
    near = np.linalg.norm(pack.pos - centre, axis=1) < R + 4 * dem.particle_diameter
    t = first_touch(centre, path.direction, R, pack.pos[near], radius[near])
    if math.isfinite(t):
        centre = centre + t * path.direction
    load = np.zeros(st.L_SIZE)
    load[st.L_MODE] = st.MODE_RAMP
    load[st.L_DIR : st.L_DIR + 3] = path.direction
    load[st.L_BODY : st.L_BODY + 3] = path.body_force
    load[st.L_KI] = path.K_inner
    load[st.L_VOUT] = path.speed_outside
    load[st.L_VIN] = path.speed_inside
    load[st.L_XG0] = 0.0
    load[st.L_XG1] = L_g
    ball = Ball(
        pos=centre,
        vel=np.zeros(3),
        omega=np.zeros(3),
        radius=R,
        mass=path.kin.ball_mass,
        contact=ContactSpec(
            e_bp, dem.friction_ball, dem.rolling_friction, dem.surface_energy
        ).contact(ball_mat.E, ball_mat.nu, ring.E, ring.nu),
        load=load,
        ring_x=path.table_x.copy(),
        ring_s=np.zeros_like(path.table_x),
        xi=np.zeros((n, 3)),
    )
    system = System(
        pos=pack.pos.copy(),
        vel=np.zeros((n, 3)),
        omega=np.zeros((n, 3)),
        theta=np.zeros((n, 3)),
        pos0=pack.pos.copy(),
        radius=radius,
        mass=mass,
        inertia=inertia,
        fixed=pack.fixed.copy(),
        bonds=bonds,
        contact=ContactSpec(
            e_pp, dem.friction_particles, dem.rolling_friction, dem.surface_energy
        ).contact(ring.E, ring.nu, ring.E, ring.nu),
        dt=dem.time_step_fraction * dt_crit,
        skin=0.1 * dem.particle_diameter,
        ball=ball,
    )
    reach = params.groove.edge_radius + dem.particle_diameter
    ball.zone_x = np.array([-reach, dem.end_length, L_g - dem.end_length, L_g + reach])
    ball.work = np.zeros((ball.zone_x.size + 1, WORK_SIZE))
    # m of the default damage law (docs/model.md 11.1) for the per-pass bond damage
    m = params.numerics.rate_exponent
    return Setup(dem, pack, system, path, dt_crit, params.groove.edge_radius, m)


def planned_steps(setup: Setup) -> tuple[int, int]:
    """(load steps, pass steps) of the run."""
    dt = setup.system.dt
    load_steps = int(math.ceil((setup.dem.ramp_time + setup.dem.settle_time) / dt))
    return load_steps, int(math.ceil((setup.path.duration + 0.5 * setup.dem.ramp_time) / dt))


def evaluate_dem(params: Params) -> DemResult:
    """Simulate one ball pass through the groove with paper B's bonded DEM (docs/dem.md).

    Parameters
    ----------
    params : model.parameters.Params; ``params.dem`` (a DemParams, None for its defaults)
        sizes the region and sets the DEM's constants.

    Returns
    -------
    DemResult; status "infeasible" (never an exception) when the groove geometry cannot work
    or the run would exceed ``dem.max_steps``.
    """
    dem = params.dem if params.dem is not None else DemParams()
    path = trajectory(params, groove_length(dem), dem.outside_length)
    if not path.geometry.feasible:
        return DemResult.failed("infeasible", path.geometry.reason, params)
    need = params.groove.edge_radius + 2.5 * path.contact_half_length
    if dem.outside_length < need:
        return DemResult.failed(
            "infeasible",
            f"dem.outside_length ({dem.outside_length * 1e3:g} mm) must be at least the edge "
            f"radius plus the raceway contact length ({need * 1e3:.3g} mm) so the ball starts "
            "and ends on the packed raceway",
            params,
        )
    start = time.perf_counter()
    cpu_start = time.process_time()
    setup = build(params, dem)
    load_steps, pass_steps = planned_steps(setup)
    if load_steps + pass_steps > dem.max_steps:
        return DemResult.failed(
            "infeasible",
            f"the pass needs {load_steps + pass_steps} time steps, above dem.max_steps "
            f"({dem.max_steps}); raise dem.mass_scaling or shrink the region",
            params,
        )
    result = _run(setup, load_steps, pass_steps)
    if result is None:
        return DemResult.failed("error", "the integration diverged (non-finite state)", params)
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    steps = result["steps"]
    return DemResult(
        **{
            **result,
            "wall_time_s": wall,
            "cpu_time_s": cpu,
            "particle_steps_per_s": setup.packing.count * steps / max(cpu, 1e-9),
        }
    )


def _run(setup: Setup, load_steps: int, pass_steps: int) -> dict | None:
    system, ball, path, dem = setup.system, setup.system.ball, setup.path, setup.dem
    assert ball is not None
    dt = system.dt
    # 1. load the resting ball: ramp its inner-ring load to Q(psi_entry), damped
    Q0 = path.load_entry
    ball.load[st.L_Q0] = Q0
    ball.load[st.L_TRAMP] = dem.ramp_time
    # linear stiffness of the ball on its outer contact at Q0: dQ/ddelta = 1.5 K^(2/3) Q^(1/3)
    k_eff = 1.5 * path.K_outer ** (2.0 / 3.0) * max(Q0, 1.0) ** (1.0 / 3.0)
    c_crit = 2.0 * math.sqrt(ball.mass * k_eff)
    ball.load[st.L_CBALL] = c_crit
    system.activate(float(ball.pos[0]), dem.active_length)
    compute_forces(system)
    advance(system, load_steps, CHUNK)
    settle_broken = int((~system.bonds.intact).sum())
    # 2. switch to the inner ring as a spring calibrated at the settled position, and roll
    s0 = float(ball.pos @ path.direction)
    ball.ring_s = s0 + (Q0 / path.K_inner) ** (2.0 / 3.0) + path.table_delta
    ball.load[st.L_MODE] = st.MODE_RING
    ball.load[st.L_CBALL] = dem.ball_damping * c_crit
    ball.load[st.L_MOVE] = 1.0
    ball.vel[:] = 0.0
    # the pass's stress history and contact record start here (docs/dem.md, Damage)
    system.bonds.sigma_max[:] = 0.0
    system.bonds.tau_max[:] = 0.0
    ball.work[:] = 0.0
    z0 = float(ball.pos[2])
    stats_all = new_stats()
    peak_region = np.zeros(len(REGIONS))
    L_g = path.groove_length
    log_step, log_x = [system.step], [float(ball.pos[0])]
    done = 0
    x_active = float(ball.pos[0])
    # the window during the pass: active_length ahead of the ball, less behind it
    behind = dem.active_length if dem.active_length_behind is None else dem.active_length_behind
    while done < pass_steps and ball.pos[0] < path.x_end:
        n = min(CHUNK, pass_steps - done)
        # the ball accelerates to its speed (rolling, spin with it) over ramp_time
        f = min(1.0, (done + 0.5 * n) * dt / dem.ramp_time) if dem.ramp_time > 0 else 1.0
        ball.load[st.L_VOUT] = f * path.speed_outside
        ball.load[st.L_VIN] = f * path.speed_inside
        ball.omega[:] = f * path.spin
        stats = new_stats()
        x_before = float(ball.pos[0])
        if abs(x_before - x_active) > 0.5 * dem.particle_diameter:
            system.activate(x_before, behind, dem.active_length)
            x_active = x_before
        advance(system, n, CHUNK, stats, ball_reach=system.skin + 2 * n * dt * path.speed_outside)
        region = _region_of(np.array([0.5 * (x_before + ball.pos[0])]), L_g, dem.end_length)[0]
        peak_region[region] = max(peak_region[region], stats[2])
        for k in (0, 1, 3, 2, 6):
            stats_all[k] = max(stats_all[k], stats[k])
        stats_all[4] = min(stats_all[4], stats[4])
        done += n
        log_step.append(system.step)
        log_x.append(float(ball.pos[0]))
        if not np.isfinite(ball.pos).all() or not np.isfinite(stats[3]):
            return None
    b = system.bonds
    broke = (~b.intact) & (b.break_step > log_step[0])
    mid = 0.5 * (system.pos0[b.i] + system.pos0[b.j])
    region = _region_of(mid[:, 0], L_g, dem.end_length)
    # the groove zone: the recess's side edges and its end edges with their fillets
    reach = setup.edge_radius + dem.particle_diameter
    groove = broke & (mid[:, 0] >= -reach) & (mid[:, 0] <= L_g + reach)
    loaded = mid[:, 1] >= 0.0
    by_region = np.array([np.sum(groove & (region == k)) for k in range(len(REGIONS))], float)
    by_side = np.array([np.sum(groove & loaded), np.sum(groove & ~loaded)], float)
    # pass bins by the ball's travel at the step of breaking
    x_at = np.interp(b.break_step[broke], np.array(log_step), np.array(log_x))
    frac = (x_at - path.x_start) / (path.x_end - path.x_start)
    bins = np.clip((frac * dem.pass_bins).astype(int), 0, dem.pass_bins - 1)
    by_bin = np.bincount(bins, minlength=dem.pass_bins).astype(float)
    total = float(broke.sum())
    steps = system.step
    in_groove = (mid[:, 0] >= -reach) & (mid[:, 0] <= L_g + reach)
    damage = _damage_outputs(b, setup.damage_exponent, in_groove, region, loaded)
    contact = _contact_outputs(ball.work)
    return {
        "status": "ok",
        "message": (
            f"mass scaling {dem.mass_scaling:g}; loads from {path.load_source}"
            if dem.mass_scaling != 1
            else f"loads from {path.load_source}"
        ),
        "broken_bonds": total,
        "broken_bonds_region": by_region,
        "broken_bonds_side": by_side,
        "broken_bonds_pass": by_bin,
        "broken_bonds_entry": by_region[0],
        "broken_bonds_middle": by_region[1],
        "broken_bonds_exit": by_region[2],
        "broken_bonds_loaded": by_side[0],
        "broken_bonds_other": by_side[1],
        "broken_bonds_settle": float(settle_broken),
        "broken_bonds_raceway": total - float(groove.sum()),
        "broken_bond_fraction": total / max(b.count, 1),
        **damage,
        **contact,
        "peak_ball_force_region_N": peak_region,
        "peak_contact_force_N": stats_all[1],
        "peak_particle_contact_force_N": stats_all[0],
        "peak_particle_speed_m_s": stats_all[3],
        "inner_ring_load_entry_N": path.load_entry,
        "inner_ring_load_exit_N": path.load_exit,
        "ball_drop_um": max(0.0, (z0 - stats_all[4]) * 1e6),
        "time_step_s": dt,
        "critical_time_step_s": setup.critical_dt,
        "steps": float(steps),
        "simulated_time_s": system.time,
        "mass_scaling": dem.mass_scaling,
        "particles": float(system.n),
        "fixed_particles": float(system.fixed.sum()),
        "bonds": float(b.count),
    }


def bond_damage(
    sigma_max: np.ndarray,
    tau_max: np.ndarray,
    sigma_c: np.ndarray,
    tau_c: np.ndarray,
    m: float,
) -> np.ndarray:
    """Per-pass fatigue damage of each bond (docs/dem.md, Damage):
    D = (max(sigma_max, 0) / sigma_c)^m + (tau_max / tau_c)^m, Miner's sum for one pass on a
    Basquin curve through the static strength at one cycle, with the exponent m of the
    rate-impact law (docs/model.md 11.1). Compression (sigma < 0) does no damage.

    Parameters
    ----------
    sigma_max, tau_max : largest tensile and shear stress of each bond over the pass [Pa]
    sigma_c, tau_c : the bonds' tensile and shear strengths [Pa]
    m : exponent [-]
    """
    return (np.maximum(sigma_max, 0.0) / sigma_c) ** m + (tau_max / tau_c) ** m


def _damage_outputs(
    b: Bonds, m: float, in_groove: np.ndarray, region: np.ndarray, loaded: np.ndarray
) -> dict:
    """Summed and largest damage and passes to the first break by region and side."""
    D = bond_damage(b.sigma_max, b.tau_max, b.sigma_c, b.tau_c, m)
    masks_r = [in_groove & (region == k) for k in range(len(REGIONS))]
    masks_s = [in_groove & loaded, in_groove & ~loaded]

    def agg(masks: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        total = np.array([D[k].sum() for k in masks])
        largest = np.array([D[k].max() if k.any() else 0.0 for k in masks])
        with np.errstate(divide="ignore"):
            passes = np.where(largest > 0, 1.0 / np.maximum(largest, 1e-300), np.inf)
        return total, largest, passes

    tr, mr, pr = agg(masks_r)
    ts, ms, ps = agg(masks_s)
    return {
        "damage_exponent": m,
        "damage_region": tr,
        "damage_side": ts,
        "damage_max_region": mr,
        "damage_max_side": ms,
        "passes_to_break_region": pr,
        "passes_to_break_side": ps,
        "damage_entry": tr[0],
        "damage_middle": tr[1],
        "damage_exit": tr[2],
        "damage_loaded": ts[0],
        "damage_other": ts[1],
        "damage_raceway": float(D[~in_groove].sum()),
        "passes_to_break_entry": pr[0],
        "passes_to_break_exit": pr[2],
        "passes_to_break_loaded": ps[0],
        "passes_to_break_other": ps[1],
    }


def _contact_outputs(work: np.ndarray) -> dict:
    """The ball's contact record of the groove zones entry, middle, exit (zones 1..3 of
    ``Ball.zone_x``; 0 and 4 are the raceway before and after)."""
    w = work[1:4]
    return {
        "ball_impulse_region_N_s": w[:, W_IMPULSE].copy(),
        "ball_friction_work_region_J": w[:, W_FRICTION].copy(),
        "ball_tangential_impulse_region_N_s": w[:, W_TANGENTIAL].copy(),
        "ball_peak_contact_force_region_N": w[:, W_PEAK].copy(),
    }


def _region_of(x: np.ndarray, L_g: float, end_length: float) -> np.ndarray:
    """0 entry (x < end_length), 2 exit (x > L_g - end_length), 1 middle (by x [m])."""
    return np.where(x < end_length, 0, np.where(x > L_g - end_length, 2, 1))
