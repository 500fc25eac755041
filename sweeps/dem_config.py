"""The ``[model.dem]`` config table: paper B's groove-edge DEM (docs/dem.md).

Keys carry their units; :func:`to_dem_params` converts to the SI
:class:`model.dem.parameters.DemParams`. ``preset = "reduced"`` starts from the small test
region (:func:`model.dem.parameters.reduced`) instead of paper B's; keys given explicitly
override the preset. Example::

    [model]
    fidelity = "dem"
    [model.dem]
    preset = "reduced"
    mass_scaling = 400
    tensile_strength_MPa = 1500
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from groovewear.model.dem.parameters import DEFAULT_BOND_STRENGTH, DemParams, reduced
from pydantic import BaseModel, ConfigDict, Field

_D = DemParams()


class DemTable(BaseModel):
    """``[model.dem]``: every key optional; defaults are DemParams' (paper B)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    preset: Literal["paper-b", "reduced"] = "paper-b"
    particle_diameter_mm: float = Field(_D.particle_diameter * 1e3, gt=0.001, le=0.5)
    outside_length_mm: float = Field(_D.outside_length * 1e3, ge=0, le=10)
    end_length_mm: float = Field(_D.end_length * 1e3, gt=0, le=10)
    middle_length_mm: float = Field(_D.middle_length * 1e3, ge=0, le=20)
    half_width_mm: float = Field(_D.half_width * 1e3, gt=0, le=10)
    depth_mm: float = Field(_D.depth * 1e3, gt=0, le=2)
    bond_radius_ratio: float = Field(_D.bond_radius_ratio, gt=0, le=2)
    bond_modulus_GPa: float | None = Field(None, gt=0)
    stiffness_ratio: float = Field(_D.stiffness_ratio, gt=0)
    tensile_strength_MPa: float = Field(DEFAULT_BOND_STRENGTH * 1e-6, gt=0)
    shear_strength_MPa: float = Field(DEFAULT_BOND_STRENGTH * 1e-6, gt=0)
    strength_scatter: float = Field(_D.strength_scatter, ge=0, le=1)
    bond_damping: float = Field(_D.bond_damping, ge=0, le=1)
    friction_ball: float = Field(_D.friction_ball, ge=0)
    friction_particles: float = Field(_D.friction_particles, ge=0)
    rolling_friction: float = Field(_D.rolling_friction, ge=0)
    surface_energy_J_m2: float = Field(_D.surface_energy, ge=0)
    restitution_ball: float | None = Field(None, gt=0, le=1)
    restitution_particles: float | None = Field(None, gt=0, le=1)
    time_step_fraction: float = Field(_D.time_step_fraction, gt=0, le=1)
    mass_scaling: float = Field(_D.mass_scaling, ge=1)
    ramp_time_us: float = Field(_D.ramp_time * 1e6, ge=0)
    settle_time_us: float = Field(_D.settle_time * 1e6, ge=0)
    active_length_mm: float = Field(
        _D.active_length * 1e3, gt=0, allow_inf_nan=True
    )  # inf: all move
    pass_bins: int = Field(_D.pass_bins, ge=1, le=1000)
    seed: int = Field(_D.seed, ge=0)
    max_steps: int = Field(_D.max_steps, ge=1)


#: config key -> (DemParams field, factor to SI)
_FIELDS: dict[str, tuple[str, float]] = {
    "particle_diameter_mm": ("particle_diameter", 1e-3),
    "outside_length_mm": ("outside_length", 1e-3),
    "end_length_mm": ("end_length", 1e-3),
    "middle_length_mm": ("middle_length", 1e-3),
    "half_width_mm": ("half_width", 1e-3),
    "depth_mm": ("depth", 1e-3),
    "bond_radius_ratio": ("bond_radius_ratio", 1.0),
    "bond_modulus_GPa": ("bond_modulus", 1e9),
    "stiffness_ratio": ("stiffness_ratio", 1.0),
    "tensile_strength_MPa": ("tensile_strength", 1e6),
    "shear_strength_MPa": ("shear_strength", 1e6),
    "strength_scatter": ("strength_scatter", 1.0),
    "bond_damping": ("bond_damping", 1.0),
    "friction_ball": ("friction_ball", 1.0),
    "friction_particles": ("friction_particles", 1.0),
    "rolling_friction": ("rolling_friction", 1.0),
    "surface_energy_J_m2": ("surface_energy", 1.0),
    "restitution_ball": ("restitution_ball", 1.0),
    "restitution_particles": ("restitution_particles", 1.0),
    "time_step_fraction": ("time_step_fraction", 1.0),
    "mass_scaling": ("mass_scaling", 1.0),
    "ramp_time_us": ("ramp_time", 1e-6),
    "settle_time_us": ("settle_time", 1e-6),
    "active_length_mm": ("active_length", 1e-3),
    "pass_bins": ("pass_bins", 1),
    "seed": ("seed", 1),
    "max_steps": ("max_steps", 1),
}


def to_dem_params(table: DemTable) -> DemParams:
    """Config units -> SI :class:`DemParams`: the preset, with the keys set in the table."""
    base = reduced() if table.preset == "reduced" else DemParams()
    changes: dict[str, Any] = {}
    for key in table.model_fields_set:
        if key == "preset":
            continue
        name, factor = _FIELDS[key]
        value = getattr(table, key)
        if value is not None and factor != 1:
            value = value * factor
        changes[name] = value
    return dataclasses.replace(base, **changes)


def validate_dem_table(data: Any, source: str = "<config>") -> DemTable:
    """Validate a raw ``[model.dem]`` mapping; ConfigError names ``model.dem.<key>``."""
    from groovewear.sweeps.config import _validate

    return _validate(DemTable, data, source, prefix=("model", "dem"))


def dem_params_from_raw(raw: dict[str, Any], source: str = "<config>") -> DemParams | None:
    """DemParams of a raw config's ``[model.dem]`` table (None when the table is absent)."""
    model = raw.get("model", {})
    if not isinstance(model, dict) or "dem" not in model:
        return None
    return to_dem_params(validate_dem_table(model["dem"], source))
