"""TOML configs: loading, ``--set`` overrides, the frozen :class:`Config`, and Params.

:func:`load_config` reads a file, applies ``--set`` overrides and validates the design tables
([bearing], [materials], [groove], [operating], [model], :mod:`sweeps.tables`) once. It returns
a :class:`Config`: frozen, typed (``config.design``, ``config.output``, ``config.execution``), and
carrying its resolved form (``config.resolved``: every default filled in, secrets masked), its
TOML (``config.toml``) and its one hash (``config.sha256``). Sweeps and studies apply a point's or
a trial's values with :meth:`Config.apply`, the one place that validates again; the [sweep] and
[optimise] tables are read by their own packages (``sweeps.grid``, ``optimise``) from the Config.

This is the one place where the configs' unit-suffixed keys (``width_mm``, ``speed_rpm``) become
the SI fields of :mod:`model.parameters` (:func:`to_params`).
"""

from __future__ import annotations

import copy
import hashlib
import math
import tomllib
from collections.abc import Iterable, Iterator, Mapping
from functools import cached_property
from pathlib import Path
from typing import Any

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
from groovewear.sweeps.dem_config import to_dem_params
from groovewear.sweeps.errors import ConfigError, existing_file
from groovewear.sweeps.tables import (
    ALL_TABLES,
    DESIGN_TABLES,
    DesignConfig,
    ExecutionTable,
    MaterialTable,
    OutputTable,
    construct_checked,
    validate_table,
)

__all__ = [
    "Config",
    "config_sha256",
    "get_path",
    "load_config",
    "mask_secrets",
    "params_from_raw",
    "resolved_config",
    "set_path",
    "strip_secrets",
    "to_params",
    "to_toml",
    "validate_design",
    "with_overrides",
]

#: tables left out of the hash: where a run writes and how many workers it uses
UNHASHED_TABLES = ("output", "execution")


# --------------------------------------------------------------------------------------------
# the Config


class Config(Mapping[str, Any]):
    """A validated config, frozen.

    A read-only mapping of the config's tables as given (``config["sweep"]`` is a copy), with
    the validated tables as attributes. Build it with :func:`load_config` or
    :meth:`Config.from_raw`; derive a point's or a trial's with :meth:`apply`.

    Attributes
    ----------
    source : the config file's name, for messages ("<config>" without a file)
    design : the validated design tables (config units)
    output, execution : the validated [output] and [execution] tables
    """

    __slots__ = ("__dict__", "_raw", "design", "execution", "output", "source")

    def __init__(
        self,
        raw: Mapping[str, Any],
        design: DesignConfig,
        source: str = "<config>",
        output: OutputTable | None = None,
        execution: ExecutionTable | None = None,
    ) -> None:
        sets = object.__setattr__
        sets(self, "_raw", copy.deepcopy(dict(raw)))
        sets(self, "design", design)
        sets(self, "source", source)
        sets(self, "output", output if output is not None else OutputTable())
        sets(self, "execution", execution if execution is not None else ExecutionTable())

    @classmethod
    def from_raw(cls, raw: Mapping[str, Any], source: str = "<config>") -> Config:
        """Check the top-level tables of a raw mapping and validate its design tables (once).

        Raises
        ------
        ConfigError
            Unknown table, a table that is a value, or a bad key anywhere (named in full).
        """
        raw = dict(raw)
        output, execution = check_tables(raw, source)
        return cls(raw, validate_design(raw, source), source, output, execution)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"Config is frozen: cannot set {name!r}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"Config is frozen: cannot delete {name!r}")

    def __getstate__(self) -> dict[str, Any]:
        # the cached properties are rebuilt where they are used (a worker needs few of them)
        return {k: getattr(self, k) for k in ("_raw", "design", "source", "output", "execution")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)

    # the mapping of the tables as given ------------------------------------------------------

    def __getitem__(self, name: str) -> Any:
        return copy.deepcopy(self._raw[name])

    def __iter__(self) -> Iterator[str]:
        return iter(self._raw)

    def __len__(self) -> int:
        return len(self._raw)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Config):
            return self.source == other.source and self._raw == other._raw
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Config(source={self.source!r}, sha256={self.sha256[:12]}...)"

    def get_path(self, path: str, default: Any = None) -> Any:
        """The value at a dotted path of the tables as given (a copy), else ``default``."""
        return get_path(self._raw, path, default)

    # derived, computed once --------------------------------------------------------------------

    @property
    def fidelity(self) -> str:
        """``[model] fidelity``: the evaluator's name (sweeps.evaluators)."""
        return self.design.model.fidelity

    @cached_property
    def resolved(self) -> dict[str, Any]:
        """The config with every design default filled in, the DEM table's included, and every
        URL's credentials masked: what travels with a dataset (a fresh copy each time is not
        needed: treat it as read-only)."""
        design = self.design.model_dump(mode="json")
        rest = {k: copy.deepcopy(v) for k, v in self._raw.items() if k not in DESIGN_TABLES}
        return strip_secrets({**design, **rest})

    @cached_property
    def toml(self) -> str:
        """:attr:`resolved` as TOML: the datasets' ``config`` attribute."""
        return to_toml(self.resolved)

    @cached_property
    def sha256(self) -> str:
        """Hash of :attr:`resolved` without [output] and [execution]: two configs that compute
        the same results hash the same, wherever they write and however many workers they use.
        The datasets' ``config_sha256``; a resume compares it."""
        hashed = {k: v for k, v in self.resolved.items() if k not in UNHASHED_TABLES}
        return hashlib.sha256(to_toml(hashed).encode()).hexdigest()

    @cached_property
    def params(self) -> Params:
        """The model's SI inputs (:func:`to_params`)."""
        return to_params(self.design)

    # applying values ---------------------------------------------------------------------------

    def _raw_with(self, values: Mapping[str, Any]) -> dict[str, Any]:
        raw = copy.deepcopy(self._raw)
        for path, value in values.items():
            node = raw
            parts = path.split(".")
            for part in parts[:-1]:
                child = node.setdefault(part, {})
                if not isinstance(child, dict):  # materials.ring = "steel-45", then .E_GPa
                    raise ConfigError(f"{self.source}: {path}: '{part}' is a value, not a table")
                node = child
            node[parts[-1]] = copy.deepcopy(value)
        return raw

    def apply(self, values: Mapping[str, Any]) -> Config:
        """This config with design values set (``{"groove.span_deg": 30}``), validated: the
        one place that validates after loading.

        Raises
        ------
        ConfigError
            A value outside its range, or a design that does not fit (named in full).
        """
        raw = self._raw_with(values)
        return Config(
            raw, validate_design(raw, self.source), self.source, self.output, self.execution
        )

    def apply_checked(self, values: Mapping[str, Any]) -> Config:
        """:meth:`apply` for values already applied to this config once (by the sweep's plan on
        the client, or a trial's design with one of the duty cycle's checked operating points):
        the same Config, built without validating again (sweeps.tables.construct_checked).
        """
        raw = self._raw_with(values)
        design = {k: raw[k] for k in DESIGN_TABLES if k in raw}
        built = construct_checked(DesignConfig, design)
        return Config(raw, built, self.source, self.output, self.execution)


def load_config(path: str | Path | None, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Read a config (None: the empty config), apply ``--set`` overrides, check the top-level
    tables and validate the design tables, once.

    Raises
    ------
    ConfigError
        A missing or unreadable file, bad TOML, a bad override or a bad key (named in full).
    """
    raw = read_toml(path) if path is not None else {}
    return with_overrides(raw, overrides, str(path) if path is not None else "<config>")


def with_overrides(
    raw: Mapping[str, Any], overrides: Iterable[str], source: str = "<config>"
) -> Config:
    """``raw``'s tables (a mapping, or a :class:`Config`'s) with each ``--set`` text
    (``"groove.span_deg=30"``) set in turn, checked and validated into a Config (once).

    Raises
    ------
    ConfigError
        A bad override or a bad key (named in full).
    """
    data: dict[str, Any] = dict(raw)  # a Config is a Mapping: deep copies of its tables
    for text in overrides:
        key, value = parse_override(text)
        data = set_path(data, key, value)
    return Config.from_raw(data, source)


def as_config(config: Config | Mapping[str, Any], source: str = "<config>") -> Config:
    """A Config as it is; a raw mapping validated into one (for callers that build configs as
    dicts: tests, benchmarks)."""
    return config if isinstance(config, Config) else Config.from_raw(config, source)


# --------------------------------------------------------------------------------------------
# loading


#: deepest nesting of arrays and tables a config may have: groovewear's own go 4 deep
#: (``[sweep.operating] speed_rpm = {start = ...}``); beyond a few hundred the TOML parser and
#: the validation would run out of recursion (a traceback)
MAX_NESTING = 32


def nesting_depth(value: Any) -> int:
    """How deep arrays and tables nest in ``value`` (a scalar 0, ``[1]`` 1), counted without
    recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, Mapping):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list | tuple):
            stack.extend((v, depth + 1) for v in node)
        else:
            deepest = max(deepest, depth)
            continue
        deepest = max(deepest, depth + 1)
    return deepest


def _too_deep(where: str) -> ConfigError:
    return ConfigError(
        f"{where}: arrays or tables nested more than {MAX_NESTING} levels deep; a groovewear "
        "config nests at most a few levels"
    )


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; missing or unparsable files, and arrays or tables nested more than
    :data:`MAX_NESTING` deep, raise ConfigError."""
    p = existing_file(path, "config file", "TOML config file")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the config ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a text file") from None
    except RecursionError:
        raise _too_deep(str(p)) from None
    if nesting_depth(data) > MAX_NESTING:
        raise _too_deep(str(p))
    return data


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
    except RecursionError:
        raise _too_deep(f"--set {key}") from None
    if nesting_depth(value) > MAX_NESTING:
        raise _too_deep(f"--set {key}")
    return key, value


def set_path(raw: Mapping[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``raw`` with the dotted ``path`` set to ``value``."""
    out = copy.deepcopy(dict(raw))
    node = out
    parts = path.split(".")
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"{path}: '{part}' is a value, not a table")
        node = child
    node[parts[-1]] = value
    return out


def get_path(raw: Mapping[str, Any], path: str, default: Any = None) -> Any:
    """The value at a dotted path of a raw mapping or a :class:`Config` (as given), else
    ``default``."""
    if isinstance(raw, Config):
        return raw.get_path(path, default)
    node: Any = raw
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


def check_tables(raw: Mapping[str, Any], source: str) -> tuple[OutputTable, ExecutionTable]:
    """Check the top-level tables' names and kinds; validate [output] and [execution]."""
    for key, value in raw.items():
        if key not in ALL_TABLES:
            raise ConfigError(f"{source}: unknown table [{key}]; allowed: {', '.join(ALL_TABLES)}")
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: '{key}' must be a table ([{key}]), got {value!r}")
    output = validate_table(OutputTable, raw.get("output", {}), source, prefix=("output",))
    execution = validate_table(
        ExecutionTable, raw.get("execution", {}), source, prefix=("execution",)
    )
    return output, execution


def validate_design(raw: Mapping[str, Any], source: str = "<config>") -> DesignConfig:
    """Validate the design tables of a raw config (the [model.dem] table included);
    ConfigError names the key on failure. Every validation of a design goes through here."""
    design = {k: raw[k] for k in DESIGN_TABLES if k in raw}
    return validate_table(DesignConfig, design, source)


# --------------------------------------------------------------------------------------------
# conversion to the model's SI parameters


def _material(spec: str | MaterialTable, name: str) -> Material:
    if isinstance(spec, str):
        return MATERIALS[spec]
    # a table without hardness_HV is a ball (a ring must give it, MaterialsTable checks):
    # treated as a material that does not flow (docs/model.md 16.1)
    hardness = math.inf if spec.hardness_HV is None else spec.hardness_HV
    return Material(name, spec.E_GPa * 1e9, spec.nu, spec.density_kg_m3, spec.restitution, hardness)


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
            uncertainty_samples=m.draws,
            uncertainty_seed=m.uncertainty_seed or 0,
            covariance=None
            if m.covariance is None
            else tuple(tuple(float(v) for v in row) for row in m.covariance),
            covariance_dof=m.covariance_dof,
            geometry_evolution=bool(m.geometry_evolution),
        ),
        dem=None if m.dem is None else to_dem_params(m.dem),
    )


def params_from_raw(raw: Config | Mapping[str, Any], source: str = "<config>") -> Params:
    """The Params of a Config, or of a raw config's design tables (validated)."""
    if isinstance(raw, Config):
        return raw.params
    return to_params(validate_design(raw, source))


def resolved_config(raw: Config | Mapping[str, Any]) -> dict[str, Any]:
    """The resolved form of a config (:attr:`Config.resolved`)."""
    return as_config(raw).resolved


def strip_secrets(raw: dict[str, Any]) -> dict[str, Any]:
    """Mask the credentials of every URL in the strings of a config mapping (nested tables and
    lists included), as ``***``: the password of ``user:password@`` and the value of every query
    parameter that carries a secret (``password``, ``passfile``, ``sslpassword``, tokens,
    keys), in any scheme (``postgresql://``, ``postgresql+psycopg2://``, ``mysql://``,
    ``sqlite:///``). A URL inside a longer text (an error message) is masked too. Never raises:
    a malformed URL (a port ``abc``, an unclosed IPv6 bracket) is masked all the same.

    The password ends at the last ``@`` of the URL, so one that contains ``@``, ``/`` or ``?``
    unencoded is masked whole however a driver would split it. A string that is a URL as a
    whole (an option's or a key's value) is masked as one, white space included
    (``postgresql://gw:S3 cret@host/gw``, ``?password=a b``); in a longer text a password with
    white space is masked up to the line's last ``@`` before a quote.
    """
    import re

    scheme = r"[A-Za-z][A-Za-z0-9+.\-]*://"
    # user:password@ with white space in the password, or a URL without white space
    url_pattern = re.compile(scheme + r"(?:[^\s:/@'\"<>]*:[^\n'\"<>]*@)?[^\s'\"<>]*")
    whole_url = re.compile(r"\s*" + scheme + r"[^\n]*\s*")
    secret_key = re.compile(r"pass|pwd|secret|token|key|credential|auth", re.IGNORECASE)

    def mask_query(query: str) -> str:
        items = re.split(r"([&;])", query)
        for i in range(0, len(items), 2):
            key, sep, value = items[i].partition("=")
            if sep and value and secret_key.search(key):
                # the punctuation after a URL in a sentence ("...?password=x: cannot open") stays
                tail = re.search(r"[:,.)\]]*$", value).group(0) if value != "***" else ""
                items[i] = f"{key}=***{tail}"
        return "".join(items)

    def mask_url(match: re.Match[str]) -> str:
        return mask_one(match.group(0))

    def mask_one(url: str) -> str:
        scheme, _, rest = url.partition("://")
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
            if whole_url.fullmatch(value):
                return mask_one(value)
            return url_pattern.sub(mask_url, value)
        return value

    return clean(raw)


def url_secrets(url: str) -> set[str]:
    """The credentials of a URL (the password of ``user:password@``, the values of the query
    parameters that carry a secret), as written and percent-decoded: what
    :func:`mask_secrets` masks in free text."""
    import re
    from urllib.parse import unquote

    _, sep, rest = url.partition("://")
    if not sep:
        return set()
    found: set[str] = set()
    userinfo = re.match(r"([^:/]*):(.*)@", rest, re.DOTALL)
    if userinfo is not None and userinfo.group(2):
        found.add(userinfo.group(2))
        rest = rest[userinfo.end() :]
    _, sep, query = rest.partition("?")
    secret_key = re.compile(r"pass|pwd|secret|token|key|credential|auth", re.IGNORECASE)
    for item in re.split(r"[&;]", query) if sep else ():
        key, eq, value = item.partition("=")
        if eq and value and secret_key.search(key):
            found.add(value)
    found |= {unquote(v) for v in found}
    # a driver that splits an unencoded "@" or ":" in a password shows the pieces
    return found | {piece for v in found for piece in re.split(r"[@:]", v) if piece}


def mask_secrets(text: str, urls: Iterable[str] = ()) -> str:
    """``text`` (a message, a log line, a command line) with the credentials of every URL in
    it masked (:func:`strip_secrets`) and every credential of ``urls`` (the command's
    ``--storage``, ``--scheduler``) replaced by ``***`` wherever it stands, encoded or not."""
    secrets = {v for url in urls if isinstance(url, str) for v in url_secrets(url)}
    for secret in sorted(secrets, key=len, reverse=True):
        if len(secret) >= 3:  # shorter ones only where they stand in a URL
            text = text.replace(secret, "***")
    return strip_secrets({"s": text})["s"]


def to_toml(raw: Mapping[str, Any]) -> str:
    """Serialise a config mapping as TOML (None values dropped: TOML has no null)."""

    def drop_none(value: Any) -> Any:
        if isinstance(value, Mapping):
            return {k: drop_none(v) for k, v in value.items() if v is not None}
        if isinstance(value, list):
            return [drop_none(v) for v in value]
        return value

    return tomli_w.dumps(drop_none(raw))


def config_sha256(raw: Config | Mapping[str, Any]) -> str:
    """:attr:`Config.sha256` of a config."""
    return as_config(raw).sha256
