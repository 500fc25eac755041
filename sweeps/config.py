"""TOML configs: loading, ``--set`` overrides, validation, and conversion to model Params.

This is the one place where the configs' unit-suffixed keys (``width_mm``, ``speed_rpm``) become
the SI fields of :mod:`model.parameters`. The design tables ([bearing], [materials], [groove],
[operating], [model]) are validated here; the [sweep] and [optimise] tables by their own packages
(``sweeps.grid``, ``optimise``), which get them raw.
"""

from __future__ import annotations

import copy
import hashlib
import math
import tomllib
from pathlib import Path
from typing import Any, Literal

import tomli_w
from groovewear.model.parameters import (
    MATERIALS,
    Bearing,
    Groove,
    Material,
    Numerics,
    Operating,
    Params,
)
from groovewear.sweeps.errors import ConfigError
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

# bad input raises ConfigError (groovewear.sweeps.errors, re-exported here)


# strict: no strings for numbers or booleans (integers still count as floats)
#: every float finite unless its field says otherwise (fatigue_exponent = inf is paper A's static
#: criterion), and within a physical range (the bounds of each Field; _describe states them)
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class _Table(BaseModel):
    model_config = _STRICT


class BearingTable(_Table):
    pitch_diameter_mm: float = Field(42.5, gt=0, le=10000)
    ball_diameter_mm: float = Field(6.35, gt=0, le=500)
    balls: int = Field(14, ge=3, le=200)
    outer_curvature_mm: float = Field(3.38, gt=0, le=1000)
    inner_curvature_mm: float = Field(3.38, gt=0, le=1000)
    contact_angle_deg: float = Field(15.0, ge=0, lt=60)
    clearance_um: float = Field(0.0, ge=0, le=1000)
    outer_ring_mass_g: float = Field(97.66, gt=0, le=1e7)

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


class MaterialTable(_Table):
    E_GPa: float = Field(gt=0, le=2000)
    nu: float = Field(gt=-1, lt=0.5)
    density_kg_m3: float = Field(gt=0, le=25000)
    restitution: float = Field(0.5, gt=0, le=1)


MaterialName = Literal["bearing-steel", "steel-45", "si3n4"]


class MaterialsTable(_Table):
    ring: MaterialName | MaterialTable = "bearing-steel"
    ball: MaterialName | MaterialTable = "si3n4"


class GrooveTable(_Table):
    span_deg: float = Field(24.0, gt=0, lt=180)
    center_deg: float = Field(0.0, ge=-180, le=180)
    width_mm: float = Field(3.0, gt=0, le=500)
    edge_radius_mm: float = Field(0.2, gt=0, le=100)
    depth_mm: float = Field(0.5, gt=0, le=100)
    slip: float = Field(0.0, ge=0, lt=1)


class OperatingTable(_Table):
    speed_rpm: float = Field(6000.0, gt=0, le=100000)
    radial_load_N: float = Field(2000.0, gt=0, le=1e6)
    duration_h: float = Field(3.0, ge=0, le=1e6)


class ModelTable(_Table):
    particle_diameter_mm: float = Field(0.1, gt=0.005, le=1.0)
    layers: int = Field(12, ge=1, le=64)
    cage_steps: int = Field(36, ge=1, le=720)
    # even, so that the half-spacing offset of alternate rows is a ball position; at least 4
    # (d/4), where halving the step changes the shed count by under 1 %
    position_substeps: int = Field(Numerics.position_substeps, ge=4, le=64, multiple_of=2)
    fluctuation_sigma: float = Field(0.0, ge=0, le=1)
    fluctuation_kind: Literal["normal", "uniform"] = "normal"
    samples: int = Field(1, ge=1, le=1024)
    seed: int = Field(0, ge=0)
    bond_strength_mode: Literal["strength_N", "paper_eq12"] = "strength_N"
    bond_strength_N: float = Field(Numerics.bond_strength, gt=0, le=1e6)
    fatigue_n0: float = Field(Numerics.fatigue_n0, gt=0, le=1e30)
    fatigue_exponent: float = Field(Numerics.fatigue_exponent, gt=0, allow_inf_nan=True)
    # the damage laws of docs/model.md 11 and their parameters; impact_coefficient left out
    # takes the chosen law's calibrated value (filled in below, so that it travels resolved)
    damage_law: Literal["rate-impact", "weibull", "threshold"] = "rate-impact"
    rate_coefficient: float = Field(Numerics.rate_coefficient, gt=0)
    rate_exponent: float = Field(Numerics.rate_exponent, gt=0, le=50)
    impact_coefficient: float | None = Field(None, ge=0)
    weibull_n0: float = Field(Numerics.weibull_n0, gt=0)
    weibull_beta: float = Field(Numerics.weibull_beta, gt=0, le=20)
    weibull_exponent: float = Field(Numerics.weibull_exponent, gt=0, le=50)
    profiles: bool = False
    # "standin": the closed-form stand-in of model.standin, for testing sweeps and studies
    fidelity: Literal["analytic", "dem", "standin"] = "analytic"
    # [model.dem]: paper B's DEM (sweeps.dem_config.DemTable), validated in validate_design so
    # that configs of the analytic model never import the DEM
    dem: dict[str, Any] | None = None

    @model_validator(mode="before")
    @classmethod
    def _law_defaults(cls, data: Any) -> Any:
        """The chosen law's calibrated impact coefficient where none is given (a bad law name
        is reported by the field's own check)."""
        if isinstance(data, dict) and data.get("impact_coefficient") is None:
            law = Numerics(damage_law=data.get("damage_law", "rate-impact"))
            data = {**data, "impact_coefficient": law.impact_coefficient_used}
        return data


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
# loading


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; missing or unparsable files raise ConfigError."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p}: is a folder, expected a TOML config file")
    if not p.is_file():
        raise ConfigError(f"{p}: no such config file")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the config ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file") from None


def parse_override(text: str) -> tuple[str, Any]:
    """``"groove.span_deg=30"`` -> ``("groove.span_deg", 30)``; the value is read as TOML,
    and as a plain string when it is not a TOML value."""
    if "=" not in text:
        raise ConfigError(f"--set {text}: expected PATH=VALUE, e.g. groove.span_deg=30")
    key, _, raw = text.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text}: expected PATH=VALUE, e.g. groove.span_deg=30")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def set_path(raw: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``raw`` with the dotted ``path`` set to ``value``."""
    out = copy.deepcopy(raw)
    node = out
    parts = path.split(".")
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{path}: '{part}' is a value, not a table")
        node = child
    node[parts[-1]] = value
    return out


def get_path(raw: dict[str, Any], path: str, default: Any = None) -> Any:
    node: Any = raw
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def load_config(path: str | Path | None, overrides: list[str] | tuple[str, ...] = ()) -> dict:
    """Read a config (None: the empty config) and apply ``--set`` overrides; check the
    top-level tables and the design tables. Returns the raw (merged) mapping."""
    raw = read_toml(path) if path is not None else {}
    for text in overrides:
        key, value = parse_override(text)
        raw = set_path(raw, key, value)
    source = str(path) if path is not None else "<config>"
    check_tables(raw, source)
    validate_design(raw, source)
    return raw


def check_tables(raw: dict[str, Any], source: str) -> None:
    for key, value in raw.items():
        if key not in ALL_TABLES:
            raise ConfigError(f"{source}: unknown table [{key}]; allowed: {', '.join(ALL_TABLES)}")
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: '{key}' must be a table ([{key}]), got {value!r}")
    if "output" in raw:
        _validate(OutputTable, raw["output"], source, prefix=("output",))
    if "execution" in raw:
        _validate(ExecutionTable, raw["execution"], source, prefix=("execution",))


def validate_design(raw: dict[str, Any], source: str = "<config>") -> DesignConfig:
    """Validate the design tables of a raw config; ConfigError names the key on failure."""
    design = {k: raw[k] for k in DESIGN_TABLES if k in raw}
    validated = _validate(DesignConfig, design, source)
    dem = design.get("model", {}).get("dem") if isinstance(design.get("model"), dict) else None
    if dem is not None:
        from groovewear.sweeps.dem_config import validate_dem_table

        validate_dem_table(dem, source)
    return validated


def _validate(model: type[BaseModel], data: Any, source: str, prefix: tuple = ()) -> Any:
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
                return f"{name}: required key missing (a material table needs E_GPa, nu, density_kg_m3)"
            if err["type"] == "extra_forbidden":
                return f"{name}: unknown key; allowed: {', '.join(MaterialTable.model_fields)}"
            if err["type"] in _RANGE_ERRORS and sub and sub[0] in MaterialTable.model_fields:
                return _describe_range(name, err.get("input"), MaterialTable.model_fields[sub[0]])
            return f"{name}: {err['msg'][:1].lower()}{err['msg'][1:]} (got {err.get('input')!r})"
    bad = exc.errors(include_url=False)[0].get("input")
    return f"{key}: expected one of {names} or a table {{E_GPa, nu, density_kg_m3}} (got {bad!r})"


def _allowed_keys(model: type[BaseModel], loc: tuple[str, ...]) -> list[str]:
    current: Any = model
    for part in loc:
        fld = getattr(current, "model_fields", {}).get(part)
        if fld is None:
            break
        current = _table_of(fld) or current
    return list(getattr(current, "model_fields", {}))


# --------------------------------------------------------------------------------------------
# conversion to the model's SI parameters


def _material(spec: str | MaterialTable, name: str) -> Material:
    if isinstance(spec, str):
        return MATERIALS[spec]
    return Material(name, spec.E_GPa * 1e9, spec.nu, spec.density_kg_m3, spec.restitution)


def to_params(design: DesignConfig) -> Params:
    """Config units -> SI :class:`model.parameters.Params`."""
    b, g, o, m = design.bearing, design.groove, design.operating, design.model
    return Params(
        bearing=Bearing(
            pitch_diameter=b.pitch_diameter_mm * 1e-3,
            ball_diameter=b.ball_diameter_mm * 1e-3,
            balls=b.balls,
            outer_curvature=b.outer_curvature_mm * 1e-3,
            inner_curvature=b.inner_curvature_mm * 1e-3,
            contact_angle=math.radians(b.contact_angle_deg),
            clearance=b.clearance_um * 1e-6,
            outer_ring_mass=b.outer_ring_mass_g * 1e-3,
        ),
        ring=_material(design.materials.ring, "ring"),
        ball=_material(design.materials.ball, "ball"),
        groove=Groove(
            span=math.radians(g.span_deg),
            center=math.radians(g.center_deg),
            width=g.width_mm * 1e-3,
            edge_radius=g.edge_radius_mm * 1e-3,
            depth=g.depth_mm * 1e-3,
            slip=g.slip,
        ),
        operating=Operating(
            speed=o.speed_rpm, radial_load=o.radial_load_N, duration=o.duration_h * 3600.0
        ),
        numerics=Numerics(
            particle_diameter=m.particle_diameter_mm * 1e-3,
            layers=m.layers,
            cage_steps=m.cage_steps,
            position_substeps=m.position_substeps,
            fluctuation_sigma=m.fluctuation_sigma,
            fluctuation_kind=m.fluctuation_kind,
            samples=m.samples,
            seed=m.seed,
            bond_strength_mode=m.bond_strength_mode,
            bond_strength=m.bond_strength_N,
            fatigue_n0=m.fatigue_n0,
            fatigue_exponent=m.fatigue_exponent,
            damage_law=m.damage_law,
            rate_coefficient=m.rate_coefficient,
            rate_exponent=m.rate_exponent,
            impact_coefficient=m.impact_coefficient,
            weibull_n0=m.weibull_n0,
            weibull_beta=m.weibull_beta,
            weibull_exponent=m.weibull_exponent,
            profiles=m.profiles,
        ),
        dem=_dem_params(m.dem),
    )


def _dem_params(table: dict[str, Any] | None) -> Any:
    if table is None:
        return None
    from groovewear.sweeps.dem_config import DemTable, to_dem_params

    return to_dem_params(DemTable.model_validate(table))


def params_from_raw(raw: dict[str, Any], source: str = "<config>") -> Params:
    """Validate the design tables of a raw config and convert them to Params."""
    return to_params(validate_design(raw, source))


def resolved_config(raw: dict[str, Any]) -> dict[str, Any]:
    """The config with every design default filled in (what travels with a dataset)."""
    design = validate_design(raw).model_dump(mode="json")
    out = {**design, **{k: copy.deepcopy(v) for k, v in raw.items() if k not in DESIGN_TABLES}}
    return strip_secrets(out)


def strip_secrets(raw: dict[str, Any]) -> dict[str, Any]:
    """Mask the credentials of every URL in the strings of a config mapping (nested tables and
    lists included), as ``***``: the password of ``user:password@`` and the value of every query
    parameter that carries a secret (``password``, ``passfile``, ``sslpassword``, tokens,
    keys), in any scheme (``postgresql://``, ``postgresql+psycopg2://``, ``mysql://``,
    ``sqlite:///``). A URL inside a longer text (an error message) is masked too. Never raises:
    a malformed URL (a port ``abc``, an unclosed IPv6 bracket) is masked all the same.

    The password ends at the last ``@`` of the URL, so one that contains ``@``, ``/`` or ``?``
    unencoded is masked whole however a driver would split it.
    """
    import re

    url_pattern = re.compile(r"[A-Za-z][A-Za-z0-9+.\-]*://[^\s'\"<>]*")
    secret_key = re.compile(r"pass|pwd|secret|token|key|credential|auth", re.IGNORECASE)

    def mask_query(query: str) -> str:
        items = re.split(r"([&;])", query)
        for i in range(0, len(items), 2):
            key, sep, value = items[i].partition("=")
            if sep and value and secret_key.search(key):
                items[i] = f"{key}=***"
        return "".join(items)

    def mask_url(match: re.Match[str]) -> str:
        scheme, _, rest = match.group(0).partition("://")
        userinfo = re.match(r"([^:/]*):(.*)@", rest, re.DOTALL)  # greedy: the last "@"
        if userinfo is not None and userinfo.group(2):
            rest = f"{userinfo.group(1)}:***@{rest[userinfo.end() :]}"
        path, sep, query = rest.partition("?")
        return f"{scheme}://{path}{sep}{mask_query(query) if sep else ''}"

    def clean(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, list):
            return [clean(v) for v in value]
        if isinstance(value, str) and "://" in value:
            return url_pattern.sub(mask_url, value)
        return value

    return clean(raw)


def to_toml(raw: dict[str, Any]) -> str:
    """Serialise a config mapping as TOML (None values dropped: TOML has no null)."""

    def drop_none(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: drop_none(v) for k, v in value.items() if v is not None}
        if isinstance(value, list):
            return [drop_none(v) for v in value]
        return value

    return tomli_w.dumps(drop_none(raw))


def config_sha256(raw: dict[str, Any]) -> str:
    """Hash of the resolved config without [output] and [execution]: two configs that compute
    the same results hash the same, wherever they write and however many workers they use."""
    resolved = {k: v for k, v in resolved_config(raw).items() if k not in ("output", "execution")}
    return hashlib.sha256(to_toml(resolved).encode()).hexdigest()
