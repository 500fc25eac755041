"""Outputs of the groove-edge DEM (docs/dem.md), declared like :class:`model.outputs.WearResult`
so the sweep engine stores them (units, long names, dims from the field metadata).

Dimensions: ``region`` (entry, middle, exit), ``side`` (loaded, other) and ``pass_bin``
(1..n, equal bins of the ball's travel through the simulated region, n = ``DemParams.pass_bins``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from groovewear.model.outputs import (
    DIM_COORDS,
    REGIONS,
    SIDES,
    missing_arrays,
    output_field,
    output_specs,
)

#: bins of the pass: coordinate 1..n
DIM_COORDS["pass_bin"] = None


@dataclass(frozen=True)
class DemResult:
    """One DEM groove pass. Arrays over ``region``, ``side`` and ``pass_bin``; broken bonds
    are counted during the pass only (the initial loading of the ball is reported apart).
    ``broken_bonds`` counts the whole region; the regions and sides count the groove zone
    (the recess's edges and its end fillets, x in [-r_e - d, L_g + r_e + d]), the rest of
    the raceway is ``broken_bonds_raceway``."""

    status: str = "ok"
    message: str = ""
    broken_bonds: float = output_field("1", "bonds broken during the groove pass")
    broken_bonds_region: Any = output_field(
        "1", "bonds broken during the pass by groove region", ("region",)
    )
    broken_bonds_side: Any = output_field(
        "1", "bonds broken during the pass by groove side", ("side",)
    )
    broken_bonds_pass: Any = output_field(
        "1", "bonds broken per bin of the ball's travel", ("pass_bin",)
    )
    broken_bonds_entry: float = output_field("1", "bonds broken at the groove entry end")
    broken_bonds_middle: float = output_field("1", "bonds broken along the groove middle")
    broken_bonds_exit: float = output_field("1", "bonds broken at the groove exit end")
    broken_bonds_loaded: float = output_field(
        "1", "bonds broken on the side the contact angle loads"
    )
    broken_bonds_other: float = output_field("1", "bonds broken on the other side")
    broken_bonds_raceway: float = output_field(
        "1", "bonds broken on the raceway before and after the groove (not in any region)"
    )
    broken_bonds_settle: float = output_field(
        "1", "bonds broken while the ball's load was applied before the pass"
    )
    broken_bond_fraction: float = output_field("1", "bonds broken during the pass over all bonds")
    # per-pass fatigue damage of the bonds (docs/dem.md, Damage): D = (sigma_max / sigma_c)^m
    # + (tau_max / tau_c)^m over the pass, m the rate-impact law's exponent (docs/model.md 11.1)
    damage_exponent: float = output_field(
        "1", "exponent m of the per-pass bond damage (the rate-impact law's, docs/model.md 11.1)"
    )
    damage_region: Any = output_field(
        "1", "summed per-pass bond damage by groove region", ("region",)
    )
    damage_side: Any = output_field("1", "summed per-pass bond damage by groove side", ("side",))
    damage_max_region: Any = output_field(
        "1", "largest per-pass damage of one bond by groove region", ("region",)
    )
    damage_max_side: Any = output_field(
        "1", "largest per-pass damage of one bond by groove side", ("side",)
    )
    passes_to_break_region: Any = output_field(
        "1", "passes to the first bond break by groove region (1 / largest damage)", ("region",)
    )
    passes_to_break_side: Any = output_field(
        "1", "passes to the first bond break by groove side (1 / largest damage)", ("side",)
    )
    damage_entry: float = output_field("1", "summed per-pass bond damage at the groove entry end")
    damage_middle: float = output_field("1", "summed per-pass bond damage along the groove middle")
    damage_exit: float = output_field("1", "summed per-pass bond damage at the groove exit end")
    damage_loaded: float = output_field(
        "1", "summed per-pass bond damage on the side the contact angle loads"
    )
    damage_other: float = output_field("1", "summed per-pass bond damage on the other side")
    damage_raceway: float = output_field(
        "1", "summed per-pass bond damage on the raceway before and after the groove"
    )
    passes_to_break_entry: float = output_field(
        "1", "passes to the first bond break at the groove entry end (1 / largest damage)"
    )
    passes_to_break_exit: float = output_field(
        "1", "passes to the first bond break at the groove exit end (1 / largest damage)"
    )
    passes_to_break_loaded: float = output_field(
        "1", "passes to the first bond break on the loaded side (1 / largest damage)"
    )
    passes_to_break_other: float = output_field(
        "1", "passes to the first bond break on the other side (1 / largest damage)"
    )
    # the ball's contacts with the particles of each region (docs/dem.md, the exit effect)
    ball_impulse_region_N_s: Any = output_field(
        "N s", "normal impulse of the ball's contacts with the region's particles", ("region",)
    )
    ball_friction_work_region_J: Any = output_field(
        "J",
        "friction work of the ball's contacts with the region's particles (f_t . v_t dt)",
        ("region",),
    )
    ball_tangential_impulse_region_N_s: Any = output_field(
        "N s", "tangential impulse of the ball's contacts with the region's particles", ("region",)
    )
    ball_peak_contact_force_region_N: Any = output_field(
        "N", "largest ball-particle normal force on the region's particles", ("region",)
    )
    peak_ball_force_region_N: Any = output_field(
        "N", "largest total particle force on the ball by region of the ball", ("region",)
    )
    peak_contact_force_N: float = output_field(
        "N", "largest single ball-particle normal contact force"
    )
    peak_particle_contact_force_N: float = output_field(
        "N", "largest particle-particle normal contact force"
    )
    peak_particle_speed_m_s: float = output_field("m s-1", "largest particle speed")
    inner_ring_load_entry_N: float = output_field(
        "N", "quasi-static ball load at the groove entry end (docs/model.md 3)"
    )
    inner_ring_load_exit_N: float = output_field(
        "N", "quasi-static ball load at the groove exit end (docs/model.md 3)"
    )
    ball_drop_um: float = output_field("um", "largest radial drop of the ball during the pass")
    time_step_s: float = output_field("s", "integration time step")
    critical_time_step_s: float = output_field("s", "critical time step (Gershgorin bound)")
    steps: float = output_field("1", "time steps")
    simulated_time_s: float = output_field("s", "simulated time including the load ramp")
    mass_scaling: float = output_field("1", "particle density scaling factor used (1: none)")
    particles: float = output_field("1", "particles")
    fixed_particles: float = output_field("1", "particles held fixed")
    bonds: float = output_field("1", "parallel bonds at the start")
    wall_time_s: float = output_field("s", "wall-clock time of the simulation")
    cpu_time_s: float = output_field("s", "CPU time of the simulation (one core)")
    particle_steps_per_s: float = output_field(
        "s-1", "particle steps per second of CPU time (one core)"
    )

    @classmethod
    def failed(cls, status: str, message: str, params: Any = None) -> DemResult:
        """A result with every output missing (NaN), for an infeasible or failed point.

        Parameters
        ----------
        status : "infeasible" or "error"
        message : the reason
        params : model.parameters.Params whose ``dem`` sets the ``pass_bin`` length (None:
            the defaults)
        """
        from groovewear.model.dem.parameters import DemParams

        dem = getattr(params, "dem", None) or DemParams()
        sizes = {"region": len(REGIONS), "side": len(SIDES), "pass_bin": dem.pass_bins}
        return cls(status=status, message=message, **missing_arrays(cls, sizes))

    def to_dict(self) -> dict[str, Any]:
        """Outputs by name, status and message included."""
        out: dict[str, Any] = {"status": self.status, "message": self.message}
        for spec in output_specs(result_type=type(self)):
            out[spec.name] = getattr(self, spec.name)
        return out
