"""The config's pydantic tables, the DEM's included, and the one-line wording of their errors.

Every table is frozen and strict (no strings for numbers, integers still count as floats); its
defaults are the model's (``model.parameters``' dataclasses, ``model.dem.parameters.DemParams``)
converted to the keys' units, so that a default is defined once. :func:`validate_table` words a
pydantic error as one line naming the key's full path and the allowed values.

This module imports neither ``sweeps.config`` nor ``sweeps.dem_config`` (both import it), and the
DEM's parameters only when a ``[model.dem]`` table is validated: configs of the analytic model
never import the DEM.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from groovewear.model import laws
from groovewear.model.parameters import MATERIALS, Bearing, Groove, Numerics, Operating
from groovewear.sweeps.errors import ConfigError

__all__ = [
    "ALL_TABLES",
    "DEFAULT_MAX_POINTS",
    "DEM_FIELDS",
    "DESIGN_TABLES",
    "BearingTable",
    "DemTable",
    "DesignConfig",
    "ExecutionTable",
    "GrooveTable",
    "MaterialTable",
    "MaterialsTable",
    "ModelTable",
    "OperatingTable",
    "OutputTable",
    "validate_table",
]

# strict: no strings for numbers or booleans (integers still count as floats)
#: every float finite unless its field says otherwise (fatigue_exponent = inf is paper A's static
#: criterion), and within a physical range (the bounds of each Field; _describe states them)
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


def config_units(si_value: float, to_si: float) -> float:
    """An SI default in a key's units (``to_si``: the factor from the key's units to SI),
    rounded to 12 significant digits: ``0.1e-3`` m -> ``0.1`` mm, not ``0.10000000000000002``."""
    return float(f"{si_value / to_si:.12g}")


class _Table(BaseModel):
    model_config = _STRICT


_B, _G, _O, _N = Bearing(), Groove(), Operating(), Numerics()


class BearingTable(_Table):
    pitch_diameter_mm: float = Field(config_units(_B.pitch_diameter, 1e-3), gt=0, le=10000)
    ball_diameter_mm: float = Field(config_units(_B.ball_diameter, 1e-3), gt=0, le=500)
    balls: int = Field(_B.balls, ge=3, le=200)
    outer_curvature_mm: float = Field(config_units(_B.outer_curvature, 1e-3), gt=0, le=1000)
    inner_curvature_mm: float = Field(config_units(_B.inner_curvature, 1e-3), gt=0, le=1000)
    contact_angle_deg: float = Field(config_units(math.degrees(_B.contact_angle), 1.0), ge=0, lt=60)
    clearance_um: float = Field(config_units(_B.clearance, 1e-6), ge=0, le=1000)
    outer_ring_mass_g: float = Field(config_units(_B.outer_ring_mass, 1e-3), gt=0, le=1e7)

    @model_validator(mode="after")
    def _geometry(self) -> BearingTable:
        R = self.ball_diameter_mm / 2
        if self.outer_curvature_mm <= R:
            raise ValueError(
                f"bearing.outer_curvature_mm: must exceed the ball radius ({R:g} mm), "
                f"got {self.outer_curvature_mm:g}"
            )
        if self.inner_curvature_mm <= R:
            raise ValueError(
                f"bearing.inner_curvature_mm: must exceed the ball radius ({R:g} mm), "
                f"got {self.inner_curvature_mm:g}"
            )
        if self.ball_diameter_mm >= self.pitch_diameter_mm:
            raise ValueError(
                "bearing.ball_diameter_mm: must be less than pitch_diameter_mm "
                f"({self.pitch_diameter_mm:g}), got {self.ball_diameter_mm:g}"
            )
        return self


#: restitution of a material given as a table without one. NOT model.parameters.Material's
#: default (0.56, paper B's ring steel, docs/dem.md): configs have always used 0.5 here, and a
#: config-loaded run keeps the value it had (the DEM alone reads it; the analytic model does not).
TABLE_MATERIAL_RESTITUTION = 0.5


#: physical range of a material table's Vickers hardness [HV] (docs/model.md 16.1): from
#: annealed low-carbon steels (about 100 HV) with room below, to engineering ceramics (Si3N4
#: about 1500, alumina about 2000 HV) with room above
HARDNESS_HV_RANGE: tuple[float, float] = (50.0, 3000.0)


class MaterialTable(_Table):
    E_GPa: float = Field(gt=0, le=2000)
    nu: float = Field(gt=-1, lt=0.5)
    density_kg_m3: float = Field(gt=0, le=25000)
    restitution: float = Field(TABLE_MATERIAL_RESTITUTION, gt=0, le=1)
    #: Vickers hardness (docs/model.md 16.1): required for a ring (MaterialsTable checks it);
    #: a ball without it does not flow (Material.hardness_HV = inf)
    hardness_HV: float | None = Field(None, ge=HARDNESS_HV_RANGE[0], le=HARDNESS_HV_RANGE[1])


MaterialName = Literal["bearing-steel", "steel-45", "si3n4"]


class MaterialsTable(_Table):
    ring: MaterialName | MaterialTable = "bearing-steel"
    ball: MaterialName | MaterialTable = "si3n4"

    @model_validator(mode="after")
    def _ring_hardness(self) -> MaterialsTable:
        # the ring's hardness limits its contact pressures and scales the damage laws
        # (docs/model.md 16.2 to 16.4): a custom ring has no default for it
        if isinstance(self.ring, MaterialTable) and self.ring.hardness_HV is None:
            lo, hi = HARDNESS_HV_RANGE
            raise ValueError(
                "materials.ring.hardness_HV: required key missing (a custom ring needs its "
                f"Vickers hardness, a number between {lo:g} and {hi:g} HV)"
            )
        return self


class GrooveTable(_Table):
    span_deg: float = Field(config_units(math.degrees(_G.span), 1.0), gt=0, lt=180)
    center_deg: float = Field(config_units(math.degrees(_G.center), 1.0), ge=-180, le=180)
    width_mm: float = Field(config_units(_G.width, 1e-3), gt=0, le=500)
    edge_radius_mm: float = Field(config_units(_G.edge_radius, 1e-3), gt=0, le=100)
    depth_mm: float = Field(config_units(_G.depth, 1e-3), gt=0, le=100)
    slip: float = Field(_G.slip, ge=0, lt=1)


class OperatingTable(_Table):
    speed_rpm: float = Field(_O.speed, gt=0, le=100000)
    radial_load_N: float = Field(_O.radial_load, gt=0, le=1e6)
    duration_h: float = Field(config_units(_O.duration, 3600.0), ge=0, le=1e6)


#: ``[model.dem]`` key -> (``DemParams`` field, factor from the key's units to SI)
DEM_FIELDS: dict[str, tuple[str, float]] = {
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
    "active_length_behind_mm": ("active_length_behind", 1e-3),
    "pass_bins": ("pass_bins", 1),
    "seed": ("seed", 1),
    "max_steps": ("max_steps", 1),
}

DemPreset = Literal["paper-b", "reduced"]

#: longest finite DEM window [mm]: the region's largest length (2 outside_length_mm +
#: 2 end_length_mm + middle_length_mm, at most 60 mm by those keys' ranges)
DEM_WINDOW_MAX_MM = 60.0


def dem_preset(preset: str) -> Any:
    """The SI :class:`model.dem.parameters.DemParams` of a preset (imports the DEM)."""
    from groovewear.model.dem.parameters import DemParams, reduced

    return reduced() if preset == "reduced" else DemParams()


def dem_default(preset: str, key: str) -> Any:
    """A ``[model.dem]`` key's default: the preset's value in the key's units (None stays
    None: "the material's")."""
    name, to_si = DEM_FIELDS[key]
    value = getattr(dem_preset(preset), name)
    if value is None or to_si == 1:
        return value
    return config_units(value, to_si)


class DemTable(_Table):
    """``[model.dem]`` (docs/dem.md): every key optional; a key left out takes the preset's
    value (``preset = "paper-b"``: ``DemParams()``; ``"reduced"``: ``model.dem.parameters.
    reduced()``), filled in before validation so that the table travels resolved."""

    preset: DemPreset = "paper-b"
    particle_diameter_mm: float = Field(gt=0.001, le=0.5)
    outside_length_mm: float = Field(ge=0, le=10)
    end_length_mm: float = Field(gt=0, le=10)
    middle_length_mm: float = Field(ge=0, le=20)
    half_width_mm: float = Field(gt=0, le=10)
    depth_mm: float = Field(gt=0, le=2)
    bond_radius_ratio: float = Field(gt=0, le=2)
    # the ranges below are physical (docs/dem.md, "Ranges of the [model.dem] keys")
    bond_modulus_GPa: float | None = Field(gt=0, le=2000)
    stiffness_ratio: float = Field(gt=0, le=100)
    tensile_strength_MPa: float = Field(gt=0, le=1e5)
    shear_strength_MPa: float = Field(gt=0, le=1e5)
    strength_scatter: float = Field(ge=0, le=1)
    bond_damping: float = Field(ge=0, le=1)
    friction_ball: float = Field(ge=0, le=5)
    friction_particles: float = Field(ge=0, le=5)
    rolling_friction: float = Field(ge=0, le=1)
    surface_energy_J_m2: float = Field(ge=0, le=10)
    restitution_ball: float | None = Field(gt=0, le=1)
    restitution_particles: float | None = Field(gt=0, le=1)
    time_step_fraction: float = Field(gt=0, le=1)
    mass_scaling: float = Field(ge=1, le=1e5)
    ramp_time_us: float = Field(ge=0, le=1e4)
    settle_time_us: float = Field(ge=0, le=1e4)
    active_length_mm: float = Field(gt=0, allow_inf_nan=True)  # inf: all move
    # behind the ball during the pass (docs/dem.md); None: active_length_mm
    active_length_behind_mm: float | None = Field(gt=0, allow_inf_nan=True)
    pass_bins: int = Field(ge=1, le=1000)
    seed: int = Field(ge=0, le=10**9)
    max_steps: int = Field(ge=1, le=10**9)

    @field_validator("active_length_mm", "active_length_behind_mm")
    @classmethod
    def _window(cls, value: float | None) -> float | None:
        # inf (every particle moves) or a window no longer than the region can be
        if value is not None and math.isfinite(value) and value > DEM_WINDOW_MAX_MM:
            raise ValueError(  # no "." before a ":" here: _describe then names the key
                f"must be inf (every particle moves) or a number between 0 and "
                f"{DEM_WINDOW_MAX_MM:g} (0 excluded)"
            )
        return value

    @model_validator(mode="before")
    @classmethod
    def _preset_defaults(cls, data: Any) -> Any:
        return fill_dem_defaults(data)


def fill_dem_defaults(data: Any) -> Any:
    """A ``[model.dem]`` mapping with every key it leaves out at its preset's value (a bad
    preset is reported by the field's own check, before any default is needed)."""
    if not isinstance(data, dict):
        return data
    preset = data.get("preset", "paper-b")
    if preset not in ("paper-b", "reduced"):
        return data
    missing = [k for k in DEM_FIELDS if k not in data]
    if not missing:
        return data
    return {**data, **{k: dem_default(preset, k) for k in missing}}


def fill_law_defaults(data: Any) -> Any:
    """A ``[model]`` mapping with the chosen law's calibrated impact coefficient where none is
    given, and with ``geometry_evolution = true`` the law's refit through the march
    (docs/model.md 17.4) for every law key not given (a bad law name is reported by the
    field's own check)."""
    if not isinstance(data, dict):
        return data
    law = data.get("damage_law", laws.DEFAULT_LAW)
    spec = laws.LAWS.get(law) if isinstance(law, str) else None
    if spec is None:
        return data
    if data.get("geometry_evolution") is True and spec.marched_set is not None:
        shipped = spec.marched_set
        data = {**data, **{k: float(shipped[k]) for k in spec.keys if data.get(k) is None}}
    if data.get("impact_coefficient") is None:
        data = {**data, "impact_coefficient": laws.impact_default(law)}
    return data


def law_field(key: str) -> Any:
    """The ``[model]`` field of a damage law's parameter (model.laws): the ``Numerics`` default
    and the registry's allowed range."""
    p = laws.parameter(key)
    lo, hi = p.valid
    bounds: dict[str, Any] = {"ge" if p.lower_included else "gt": lo}
    if math.isfinite(hi):
        bounds["le"] = hi
    if p.allow_inf:
        bounds["allow_inf_nan"] = True
    return Field(getattr(_N, key), **bounds)


#: ``[model] damage_law``: one of the registered laws (model.laws)
LawName = Literal[laws.names()]  # type: ignore[valid-type]


def fill_model_defaults(data: Any) -> Any:
    """``[model]``'s derived defaults: the law's impact coefficient; an empty DEM table (its
    preset's values) when fidelity is "dem"."""
    data = fill_law_defaults(data)
    if isinstance(data, dict) and data.get("fidelity") == "dem" and data.get("dem") is None:
        data = {**data, "dem": {}}
    return data


class ModelTable(_Table):
    particle_diameter_mm: float = Field(config_units(_N.particle_diameter, 1e-3), gt=0.005, le=1.0)
    layers: int = Field(_N.layers, ge=1, le=64)
    cage_steps: int = Field(_N.cage_steps, ge=1, le=720)
    # even, so that the half-spacing offset of alternate rows is a ball position; at least 4
    # (d/4), where halving the step changes the shed count by under 1 %
    position_substeps: int = Field(_N.position_substeps, ge=4, le=64, multiple_of=2)
    fluctuation_sigma: float = Field(_N.fluctuation_sigma, ge=0, le=1)
    fluctuation_kind: Literal["normal", "uniform"] = _N.fluctuation_kind
    samples: int = Field(_N.samples, ge=1, le=1024)
    seed: int = Field(_N.seed, ge=0)
    bond_strength_mode: Literal["strength_N", "paper_eq12"] = _N.bond_strength_mode
    bond_strength_N: float = Field(_N.bond_strength, gt=0, le=1e6)
    # the damage laws of docs/model.md 11 and their parameters, their defaults and ranges from
    # the registry (model.laws; in the order configs have always stored them: the hash);
    # impact_coefficient left out takes the chosen law's calibrated value (filled in before
    # validation: it travels resolved)
    fatigue_n0: float = law_field("fatigue_n0")
    fatigue_exponent: float = law_field("fatigue_exponent")
    damage_law: LawName = _N.damage_law
    rate_coefficient: float = law_field("rate_coefficient")
    rate_exponent: float = law_field("rate_exponent")
    impact_coefficient: float | None = Field(None, ge=laws.parameter("impact_coefficient").valid[0])
    weibull_n0: float = law_field("weibull_n0")
    weibull_beta: float = law_field("weibull_beta")
    weibull_exponent: float = law_field("weibull_exponent")
    profiles: bool = _N.profiles
    # the calibration's uncertainty (docs/model.md 13): K draws of the damage law's parameters
    # from the multivariate t of the fit; covariance in the law's fit coordinates (None: the
    # shipped fit's, the registry's model.laws.Law.covariance). Left out (None): 0 draws, seed 0,
    # and absent from the resolved config, so that the hash of every config before them stays
    uncertainty_samples: int | None = Field(None, ge=0, le=4096)
    uncertainty_seed: int | None = Field(None, ge=0)
    covariance_coordinates: list[str] | None = None
    covariance: list[list[float]] | None = None
    covariance_dof: int | None = Field(None, ge=1, le=10000)
    # docs/model.md 17: the worn geometry marched over the run; left out (None): false, and
    # absent from the resolved config, so that the hash of every config before it stays
    geometry_evolution: bool | None = None
    # "standin": the closed-form stand-in of model.standin, for testing sweeps and studies;
    # the evaluators are sweeps.evaluators' registry
    fidelity: Literal["analytic", "dem", "standin"] = "analytic"
    # [model.dem]: paper B's DEM; filled in with its preset's values when fidelity = "dem"
    dem: DemTable | None = None

    @model_validator(mode="before")
    @classmethod
    def _defaults(cls, data: Any) -> Any:
        return fill_model_defaults(data)

    @model_validator(mode="after")
    def _uncertainty(self) -> ModelTable:
        check_uncertainty(self)
        check_geometry_evolution(self)
        return self

    @property
    def draws(self) -> int:
        """The parameter draws K of the calibration's uncertainty (``uncertainty_samples``,
        0 when left out)."""
        return self.uncertainty_samples or _N.uncertainty_samples


def check_geometry_evolution(m: ModelTable) -> None:
    """``[model] geometry_evolution`` (docs/model.md 17) marches the surface laws' columns and
    the analytic model's geometry. Raises ValueError naming the key."""
    if not m.geometry_evolution:
        return
    if not laws.get(m.damage_law).surface:
        surface = [name for name in laws.names() if laws.get(name).surface]
        raise ValueError(
            f"model.geometry_evolution: the {m.damage_law} law does not act on the surface "
            f"columns the march updates; use damage_law {' or '.join(map(repr, surface))}, "
            "or geometry_evolution = false"
        )
    if m.fidelity != "analytic":
        raise ValueError(
            "model.geometry_evolution: the march is the analytic model's; "
            f"fidelity {m.fidelity!r} needs geometry_evolution = false"
        )


def check_uncertainty(m: ModelTable) -> None:
    """``[model]``'s uncertainty keys (docs/model.md 13): draws only of a law with a covariance
    and of the analytic model; a covariance named by the law's fit coordinates, square,
    symmetric and positive semi-definite. Raises ValueError naming the key."""
    law = m.damage_law
    drawable = [name for name, spec in laws.LAWS.items() if spec.covariance is not None]
    if m.draws > 0:
        if law not in drawable:
            raise ValueError(
                f"model.uncertainty_samples: the {law} law has no calibrated covariance to draw "
                f"from; use damage_law {' or '.join(repr(k) for k in drawable)}, or 0"
            )
        if m.fidelity != "analytic":
            raise ValueError(
                "model.uncertainty_samples: the draws are of the analytic model's damage law; "
                f"fidelity {m.fidelity!r} needs uncertainty_samples = 0"
            )
    if m.covariance is None and m.covariance_coordinates is None:
        return
    if m.covariance is None or m.covariance_coordinates is None:
        given, missing = (
            ("covariance", "covariance_coordinates")
            if m.covariance is not None
            else ("covariance_coordinates", "covariance")
        )
        raise ValueError(f"model.{missing}: required with model.{given}")
    if law not in drawable:
        raise ValueError(f"model.covariance: the {law} law has no fit covariance")
    expected = list(laws.get(law).coordinates)
    if list(m.covariance_coordinates) != expected:
        raise ValueError(
            f"model.covariance_coordinates: must be {expected} for the {law} law "
            f"(in this order), got {list(m.covariance_coordinates)}"
        )
    p = len(expected)
    if len(m.covariance) != p or any(len(row) != p for row in m.covariance):
        raise ValueError(f"model.covariance: must be {p} rows of {p} numbers for the {law} law")
    import numpy as np

    cov = np.array(m.covariance, float)
    scale = max(float(np.abs(cov).max()), 1e-300)
    if not np.allclose(cov, cov.T, rtol=1e-6, atol=1e-9 * scale):
        raise ValueError("model.covariance: must be symmetric")
    if float(np.linalg.eigvalsh(cov).min()) < -1e-9 * scale:
        raise ValueError("model.covariance: must be positive semi-definite")


class DesignConfig(_Table):
    """The model's inputs as a config gives them (units in the key names)."""

    bearing: BearingTable = BearingTable()
    materials: MaterialsTable = MaterialsTable()
    groove: GrooveTable = GrooveTable()
    operating: OperatingTable = OperatingTable()
    model: ModelTable = ModelTable()

    @model_validator(mode="after")
    def _groove_fits(self) -> DesignConfig:
        Dw = self.bearing.ball_diameter_mm
        if self.groove.width_mm >= Dw:
            raise ValueError(
                f"groove.width_mm: must be less than bearing.ball_diameter_mm ({Dw:g}), "
                f"got {self.groove.width_mm:g}"
            )
        if self.groove.width_mm >= 2 * self.bearing.outer_curvature_mm:
            raise ValueError(
                "groove.width_mm: must be less than twice bearing.outer_curvature_mm "
                f"({2 * self.bearing.outer_curvature_mm:g}), got {self.groove.width_mm:g}"
            )
        return self


class OutputTable(_Table):
    # None: results/<config file stem>.nc (sweeps) or results/<study>.nc (studies)
    path: str | None = None


#: [execution] max_points: the most points a sweep may have unless the config raises it
#: (docs/reliability.md "Size guard": about 25 overnight sweeps, 63-71 min of the analytic model
#: on two workers; the client's peak 446 MiB for a million sampled points)
DEFAULT_MAX_POINTS = 1_000_000


class ExecutionTable(_Table):
    workers: int = Field(2, ge=1, le=512)
    scheduler: str | None = None
    batch_size: int = Field(0, ge=0)  # 0: chosen by the engine
    max_points: int = Field(DEFAULT_MAX_POINTS, ge=1)  # the size guard of sweeps.grid


DESIGN_TABLES = ("bearing", "materials", "groove", "operating", "model")
ALL_TABLES = (*DESIGN_TABLES, "sweep", "output", "execution", "optimise")


# --------------------------------------------------------------------------------------------
# one-line errors


def validate_table(model: type[BaseModel], data: Any, source: str, prefix: tuple = ()) -> Any:
    """``model.model_validate(data)``; a failure as ConfigError naming ``source`` and the key's
    full path (``prefix``: the table's path, e.g. ``("model", "dem")``)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: {_describe(exc, model, prefix)}") from None


def _describe(exc: ValidationError, model: type[BaseModel], prefix: tuple) -> str:
    err = exc.errors(include_url=False)[0]
    loc = tuple(str(p) for p in (*prefix, *err["loc"]))
    # pydantic names union members in the location (e.g. "MaterialTable"); drop them
    loc = tuple(p for p in loc if not p[:1].isupper() and not p.startswith("literal["))
    key = ".".join(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        allowed = _allowed_keys(model, loc[len(prefix) : -1])
        return f"{key}: unknown key; allowed: {', '.join(allowed)}"
    if kind == "value_error":
        msg = str(err["msg"]).removeprefix("Value error, ")
        return msg if msg.split(":")[0].count(".") else f"{key}: {msg}"
    if "materials" in loc[:1] and len(loc) >= 2:
        return _describe_material(exc, loc[:2])
    if kind == "missing":
        return f"{key}: required key missing"
    if kind in _RANGE_ERRORS:
        owner, fld = _field_info(model, loc[len(prefix) :])
        if fld is not None:
            finite = owner.model_config.get("allow_inf_nan", True) is False
            return _describe_range(key, err.get("input"), fld, finite)
    return f"{key}: {err['msg'][:1].lower()}{err['msg'][1:]} (got {err.get('input')!r})"


#: pydantic error types of a number outside its field's bounds or not finite
_RANGE_ERRORS = frozenset(
    {"finite_number", "greater_than", "greater_than_equal", "less_than", "less_than_equal"}
)


def _number_text(value: Any) -> str:
    """``1e+06`` -> ``"1e6"``, ``inf`` -> ``"inf"``, ``-5`` -> ``"-5"``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return repr(value)
    if isinstance(value, int):
        return str(value) if abs(value) < 10**6 else _number_text(float(value))
    text = f"{value:g}"
    if "e" in text:
        mantissa, _, exponent = text.partition("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def _describe_range(key: str, value: Any, fld: Any, finite: bool = True) -> str:
    """``operating.radial_load_N = inf: must be a finite number between 0 and 1e6 (0
    excluded)``: the key, the value and the field's allowed range (``finite``: the table
    refuses inf and nan unless the field allows them)."""
    import annotated_types as at

    lo = hi = None
    lo_open = hi_open = False
    allow_inf = False
    for meta in fld.metadata:
        if isinstance(meta, at.Gt):
            lo, lo_open = meta.gt, True
        elif isinstance(meta, at.Ge):
            lo = meta.ge
        elif isinstance(meta, at.Lt):
            hi, hi_open = meta.lt, True
        elif isinstance(meta, at.Le):
            hi = meta.le
        elif getattr(meta, "allow_inf_nan", False):
            allow_inf = True
    what = "an integer" if fld.annotation is int else "a finite number"
    if allow_inf or (not finite and fld.annotation is not int):
        what = "a number"
    if lo is not None and hi is not None:
        excluded = [_number_text(b) for b, o in ((lo, lo_open), (hi, hi_open)) if o]
        rule = f"between {_number_text(lo)} and {_number_text(hi)}"
        if len(excluded) == 2:
            rule += " (both excluded)"
        elif excluded:
            rule += f" ({excluded[0]} excluded)"
    elif lo is not None:
        rule = f"{'>' if lo_open else '>='} {_number_text(lo)}"
    elif hi is not None:
        rule = f"{'<' if hi_open else '<='} {_number_text(hi)}"
    else:
        rule = ""
    if allow_inf:
        rule += " (or inf)"
    return f"{key} = {_number_text(value)}: must be {what} {rule}".rstrip()


def _table_of(fld: Any) -> Any:
    """The table (pydantic model) a field holds, directly or as a member of a union; None for
    a plain value."""
    ann = fld.annotation
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for arg in getattr(ann, "__args__", ()):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg
    return None


def _field_info(model: type[BaseModel], loc: tuple[str, ...]) -> tuple[Any, Any]:
    """(the table, its pydantic FieldInfo) at ``loc`` below ``model`` ((None, None) when the
    path leaves it)."""
    current: Any = model
    owner, fld = None, None
    for part in loc:
        fields = getattr(current, "model_fields", None)
        if not fields or part not in fields:
            return None, None
        owner, fld = current, fields[part]
        current = _table_of(fld)
    return owner, fld


def _describe_material(exc: ValidationError, loc: tuple[str, ...]) -> str:
    """A material is a preset name or a table: report the error of the form the user chose."""
    key = ".".join(loc)
    names = ", ".join(f'"{n}"' for n in MATERIALS)
    for err in exc.errors(include_url=False):
        where = [str(p) for p in err["loc"]]
        if "MaterialTable" in where:
            sub = where[where.index("MaterialTable") + 1 :]
            if err["type"] == "model_type":
                continue
            name = ".".join([*loc, *sub])
            if err["type"] == "missing":
                return (
                    f"{name}: required key missing (a material table needs E_GPa, nu, "
                    "density_kg_m3, and hardness_HV for a ring)"
                )
            if err["type"] == "extra_forbidden":
                return f"{name}: unknown key; allowed: {', '.join(MaterialTable.model_fields)}"
            if err["type"] in _RANGE_ERRORS and sub and sub[0] in MaterialTable.model_fields:
                return _describe_range(name, err.get("input"), MaterialTable.model_fields[sub[0]])
            return f"{name}: {err['msg'][:1].lower()}{err['msg'][1:]} (got {err.get('input')!r})"
    bad = exc.errors(include_url=False)[0].get("input")
    return (
        f"{key}: expected one of {names} or a table {{E_GPa, nu, density_kg_m3, hardness_HV}} "
        f"(got {bad!r})"
    )


def _allowed_keys(model: type[BaseModel], loc: tuple[str, ...]) -> list[str]:
    current: Any = model
    for part in loc:
        fld = getattr(current, "model_fields", {}).get(part)
        if fld is None:
            break
        current = _table_of(fld) or current
    return list(getattr(current, "model_fields", {}))


# --------------------------------------------------------------------------------------------
# building checked tables without validating again


def _takes_float(annotation: Any) -> bool:
    return annotation is float or float in getattr(annotation, "__args__", ())


#: the tables whose defaults depend on other keys: the fill-in their validation runs first
_FILLS: dict[type, Any] = {}


def construct_checked(model: type[BaseModel], data: Any) -> Any:
    """The table ``model.model_validate(data)`` gives, built without validating: for data that
    has been validated once already (a sweep's point on the worker, after the plan validated it
    on the client). The same derived defaults are filled in, integers become floats where the
    field is a float, and the fields set are the same (``DemTable``'s conversion reads them).
    tests/test_sweep_config_object.py checks the two agree.
    """
    fill = _FILLS.get(model)
    if fill is not None:
        data = fill(data)
    values: dict[str, Any] = {}
    for name, fld in model.model_fields.items():
        if name not in data:
            values[name] = fld.get_default(call_default_factory=True)
            continue
        value = data[name]
        table = _table_of(fld)
        if isinstance(value, dict) and table is not None:
            value = construct_checked(table, value)
        elif (
            isinstance(value, int) and not isinstance(value, bool) and _takes_float(fld.annotation)
        ):
            value = float(value)
        values[name] = value
    return model.model_construct(_fields_set=set(data) & set(model.model_fields), **values)


_FILLS.update({ModelTable: fill_model_defaults, DemTable: fill_dem_defaults})
