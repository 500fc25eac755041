"""Parameters of paper B's groove-edge DEM (docs/dem.md), SI units.

Paper B [B] gives the particle size (d = 0.02 mm), the materials (Table 2: moduli, Poisson's
ratios, densities, restitution 0.56 for the ring and 0.45 for the ball, static friction 0.08,
rolling friction 0.05) and the contact laws B(16) to B(24). It gives no bond parameters (EDEM's
bonding model values are not printed); the bond defaults here are this project's choices and are
documented in docs/dem.md:

- bond modulus E_c = the ring's Young's modulus, so the parallel bond's normal stiffness per area
  is k_n = E_c / L with L the distance of the two particle centres (Potyondy & Cundall 2004, [PC]);
- k_n / k_s = 2.5 ([PC]'s usual ratio);
- tensile and shear strength = docs/model.md 10's bond strength 36.8858 N at d_ref = 0.1 mm over the
  bond area pi (d_ref / 2)^2, i.e. 4.70 GPa, the same equivalent bond stress as the analytic model.

.. [B] Zhou, Zhang, Zhao, Wang (2023). Machines 11(5), 506. doi:10.3390/machines11050506
.. [PC] Potyondy, D. O., Cundall, P. A. (2004). A bonded-particle model for rock.
   Int. J. Rock Mech. Min. Sci. 41(8): 1329-1364. doi:10.1016/j.ijrmms.2004.09.011
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: docs/model.md 10: bond strength at the reference particle diameter [N], [m]
_STRENGTH_REF_N = 36.8858
_D_REF = 0.1e-3
#: equivalent bond stress of docs/model.md 10 over a bond of radius d_ref / 2 [Pa]
DEFAULT_BOND_STRENGTH = _STRENGTH_REF_N / (math.pi * (_D_REF / 2.0) ** 2)


@dataclass(frozen=True)
class DemParams:
    """Inputs of the groove-edge DEM (docs/dem.md).

    The simulated region is one box in the local frame of the groove (x along the rolling
    direction, y axial, z radial toward the bearing axis; x = 0 is the groove's entry end edge):
    the raceway for ``outside_length`` before the entry edge and after the exit edge, the entry
    and exit end zones of ``end_length`` inside the recess, and ``middle_length`` of the groove's
    side edges between them (the rest of the groove's middle is left out: the ball is unloaded
    there and the side-edge contact is steady).

    Attributes
    ----------
    particle_diameter : float
        d [m] (paper B: 0.02 mm).
    outside_length : float
        Raceway length packed before the entry and after the exit end edge [m].
    end_length : float
        Length of each end zone inside the recess, counted to "entry" / "exit" [m].
    middle_length : float
        Simulated length of the groove's middle, counted to "middle" [m].
    half_width : float
        Axial half-width of the packed region [m].
    depth : float
        Depth of the packed shell below the surface [m]; its deepest layer is held fixed.
    bond_radius_ratio : float
        Parallel-bond radius over the smaller particle radius, lambda [-].
    bond_modulus : float or None
        E_c of the parallel bond [Pa]; k_n = E_c / L. None: the ring's Young's modulus.
    stiffness_ratio : float
        k_n / k_s of the parallel bond [-].
    tensile_strength : float
        Parallel-bond tensile strength sigma_c [Pa].
    shear_strength : float
        Parallel-bond shear strength tau_c [Pa].
    strength_scatter : float
        Coefficient of variation of the bond strengths (normal, clipped at 0) [-]; 0: uniform.
    bond_damping : float
        Critical damping ratio of the bonds' viscous dashpots [-].
    friction_ball : float
        Ball-particle sliding friction coefficient [-] (paper B: 0.08).
    friction_particles : float
        Particle-particle sliding friction coefficient [-] (paper B: 0.08).
    rolling_friction : float
        Rolling friction coefficient (constant directional torque) [-] (paper B: 0.05).
    surface_energy : float
        DMT adhesion energy dgamma = gamma_1 + gamma_2 - gamma_12 [J/m^2]; 0 switches adhesion off.
    restitution_ball : float or None
        Ball-particle restitution [-]; None: the ball material's (paper B: 0.45).
    restitution_particles : float or None
        Particle-particle restitution [-]; None: the ring material's (paper B: 0.56).
    time_step_fraction : float
        Time step over the critical one (Gershgorin bound of the bonded lattice) [-].
    mass_scaling : float
        Density scaling of the particles (1: none) [-]; raises the time step by its square root.
        3000: the scaled lattice's wave speed (about 90 m/s) stays 16 times the ball's speed at
        6000 rpm; against 1000, every output of a default pass moves by under 1.1 % and the
        pass takes 42 % fewer steps (docs/dem.md, Speed).
    ramp_time : float
        Time over which the ball's load is raised before it moves, and over which it then
        accelerates to its speed [s].
    settle_time : float
        Time the loaded ball rests (critically damped) before it moves [s].
    ball_damping : float
        Critical damping ratio of the ball's axial and radial motion during the pass, standing
        for the damping of its inner-ring contact [-].
    active_length : float
        Half-length along x of the window around the ball in which particles are integrated,
        and its length ahead of the ball during the pass; the particles beyond it are frozen
        at rest (inf: all move) [m].
    active_length_behind : float or None
        Length of the window behind the ball during the pass [m] (None: ``active_length``).
        The unloaded lattice behind the ball barely moves: 0.25 mm changes the reduced
        preset's damage by under 0.6 % against 0.4 mm, and saves a fifth of the work
        (docs/dem.md, Speed); ahead of the ball the window must stay 0.4 mm.
    pass_bins : int
        Bins of the pass (by the ball's travel) for the broken-bond history [-].
    seed : int
        Seed of the bond-strength scatter.
    max_steps : int
        Refuse to run (status "infeasible") above this many time steps [-].
    """

    particle_diameter: float = 0.02e-3
    outside_length: float = 0.62e-3
    end_length: float = 0.4e-3
    middle_length: float = 0.2e-3
    half_width: float = 1.75e-3
    depth: float = 0.06e-3
    bond_radius_ratio: float = 1.0
    bond_modulus: float | None = None
    stiffness_ratio: float = 2.5
    tensile_strength: float = DEFAULT_BOND_STRENGTH
    shear_strength: float = DEFAULT_BOND_STRENGTH
    strength_scatter: float = 0.0
    bond_damping: float = 0.2
    friction_ball: float = 0.08
    friction_particles: float = 0.08
    rolling_friction: float = 0.05
    surface_energy: float = 0.0
    restitution_ball: float | None = None
    restitution_particles: float | None = None
    time_step_fraction: float = 0.35
    mass_scaling: float = 3000.0
    ramp_time: float = 20.0e-6
    settle_time: float = 10.0e-6
    ball_damping: float = 0.2
    active_length: float = 0.4e-3
    active_length_behind: float | None = 0.25e-3
    pass_bins: int = 20
    seed: int = 0
    max_steps: int = 2_000_000

    def __post_init__(self) -> None:
        positive = (
            "particle_diameter",
            "half_width",
            "depth",
            "bond_radius_ratio",
            "stiffness_ratio",
            "tensile_strength",
            "shear_strength",
            "time_step_fraction",
            "mass_scaling",
            "active_length",
        )
        for name in positive:
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"dem.{name}: must be > 0, got {value!r}")
        for name in (
            "outside_length",
            "end_length",
            "middle_length",
            "bond_damping",
            "friction_ball",
            "friction_particles",
            "rolling_friction",
            "surface_energy",
            "strength_scatter",
            "ramp_time",
            "settle_time",
        ):
            value = getattr(self, name)
            if not value >= 0:
                raise ValueError(f"dem.{name}: must be >= 0, got {value!r}")
        if self.time_step_fraction > 1:
            raise ValueError(
                f"dem.time_step_fraction: must be in (0, 1], got {self.time_step_fraction!r}"
            )
        if self.pass_bins < 1:
            raise ValueError(f"dem.pass_bins: must be >= 1, got {self.pass_bins!r}")
        for name in ("restitution_ball", "restitution_particles"):
            value = getattr(self, name)
            if value is not None and not 0 < value <= 1:
                raise ValueError(f"dem.{name}: must be in (0, 1], got {value!r}")
        if self.active_length_behind is not None and not self.active_length_behind > 0:
            raise ValueError(
                f"dem.active_length_behind: must be > 0, got {self.active_length_behind!r}"
            )
        if self.bond_modulus is not None and not self.bond_modulus > 0:
            raise ValueError(f"dem.bond_modulus: must be > 0, got {self.bond_modulus!r}")


def reduced() -> DemParams:
    """A small region (a few hundred particles) for tests: the same physics, seconds to run."""
    return DemParams(
        particle_diameter=0.04e-3,
        outside_length=0.62e-3,
        end_length=0.35e-3,
        middle_length=0.1e-3,
        half_width=1.7e-3,
        depth=0.1e-3,
        mass_scaling=400.0,
        ramp_time=15.0e-6,
        settle_time=10.0e-6,
        pass_bins=8,
    )
