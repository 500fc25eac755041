"""The [sweep] table: axes, sampling modes and the expansion of a config into points.

A sweep is a base config (the design tables) plus a [sweep] table whose values become axes::

    [sweep]
    mode = "grid"                      # or "sobol", "lhs" (with samples, seed), or "points",
                                       # or "saltelli", "morris" (sensitivity designs)
    [sweep.operating]
    speed_rpm = [3000, 4000, 5000]     # a list axis
    radial_load_N = {start = 1000, stop = 3000, num = 3}   # numpy.linspace
    [sweep.groove]
    span_deg = {start = 12, stop = 36, step = 4}           # stop included when it lands on it

Each axis is a dimension named by its key (``speed_rpm``), or ``<table>_<key>`` when the key is
also the name of an output variable (``model.bond_strength_N`` -> ``model_bond_strength_N``); the grid is the outer product of the
axes in the order the config gives them (C order: the last axis varies fastest). ``sobol`` and
``lhs`` draw ``samples`` points over the ranges' ``[start, stop]`` (scipy.stats.qmc) along one
dimension ``sample``; ``saltelli`` and ``morris`` draw a sensitivity design over them
(:mod:`sweeps.sensitivity`: Saltelli's N (D + 2) points for Sobol' indices, ``samples = N`` a
power of two; Morris's r (D + 1) points of ``samples = r`` trajectories on ``levels`` levels,
default 4), which ``groovewear sensitivity`` analyses; ``points`` lists the points themselves::

    [sweep]
    mode = "points"
    [[sweep.points]]
    operating.speed_rpm = 3000
    operating.radial_load_N = 2000

along a dimension ``point``. Every point is validated (``Config.apply``, once) before any
computation.

Size guard: a sweep of more points than ``[execution] max_points`` (default
:data:`sweeps.tables.DEFAULT_MAX_POINTS`) is refused from the axes' lengths or ``samples`` alone,
before any value, sample or point is made (:func:`check_size`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from groovewear.sweeps.config import Config, as_config, get_path
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.registry import RESERVED_DIMS, key_attrs, long_name_of, units_of
from groovewear.sweeps.tables import DESIGN_TABLES

__all__ = [
    "Axis",
    "PointsSummary",
    "Sweep",
    "check_size",
    "parse_sweep",
    "validate_points",
]

MODES = ("grid", "sobol", "lhs", "points", "saltelli", "morris")
SWEEP_KEYS = ("mode", "samples", "seed", "levels", "points")
RANGE_NUM = frozenset({"start", "stop", "num"})
RANGE_STEP = frozenset({"start", "stop", "step"})
RANGE_KEYS = frozenset({"start", "stop", "num", "step"})
#: relative tolerance for a stepped range's last value to count as landing on ``stop``
STOP_RTOL = 1e-9
#: config paths that cannot be swept
FIXED_PATHS = ("model.fidelity",)


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its config path, dimension name and values (config units)."""

    path: str
    name: str
    values: tuple[Any, ...]

    @property
    def units(self) -> str:
        return units_of(self.path)

    @property
    def long_name(self) -> str:
        return long_name_of(self.path)

    @property
    def attrs(self) -> dict[str, Any]:
        """CF attributes of the axis's coordinate: units, long name, config path."""
        return key_attrs(self.path)


@dataclass(frozen=True)
class Sweep:
    """The points of a sweep.

    ``dims`` and ``shape`` describe the dataset's sweep dimensions: one per axis for a grid, or
    ``("sample",)`` / ``("point",)``. ``coords`` holds, per axis, the values along its dimension
    (grid) or along the single dimension (other modes).
    """

    mode: str
    axes: tuple[Axis, ...]
    dims: tuple[str, ...]
    shape: tuple[int, ...]
    #: the validated config the points' values are applied to
    base: Config = field(repr=False)
    #: for sample/point modes: per point, {path: value}
    table: tuple[dict[str, Any], ...] = field(default=(), repr=False)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    def coords(self) -> dict[str, np.ndarray]:
        """Coordinate values per axis name: along its own dimension (grid) or along the one
        sweep dimension (sample, point)."""
        if self.mode == "grid":
            return {a.name: np.asarray(a.values) for a in self.axes}
        return {a.name: np.asarray([row[a.path] for row in self.table]) for a in self.axes}

    def point_values(self, index: int) -> dict[str, Any]:
        """{path: value} of the point with flat (C order) ``index``."""
        if self.mode == "grid":
            where = np.unravel_index(index, self.shape) if self.shape else ()
            return {a.path: a.values[int(i)] for a, i in zip(self.axes, where, strict=True)}
        return dict(self.table[index])

    def point_config(self, index: int) -> Config:
        """The config of one point, validated (:meth:`Config.apply`)."""
        return self.base.apply(self.point_values(index))

    def point_checked(self, index: int) -> Config:
        """The config of one point that :func:`validate_points` has validated, built without
        validating again (:meth:`Config.apply_checked`): what the workers use."""
        return self.base.apply_checked(self.point_values(index))

    def avoiding(self, taken: set[str]) -> Sweep:
        """This sweep with every axis whose name is in ``taken`` (an output variable's name,
        e.g. ``bond_strength_N``) renamed ``<table>_<key>`` (``model_bond_strength_N``)."""
        if not any(a.name in taken for a in self.axes):
            return self
        axes = tuple(
            replace(a, name=a.path.replace(".", "_")) if a.name in taken else a for a in self.axes
        )
        dims = tuple(a.name for a in axes) if self.mode == "grid" else self.dims
        return replace(self, axes=axes, dims=dims)


# --------------------------------------------------------------------------------------------
# parsing


def parse_sweep(config: Config | dict[str, Any], source: str | None = None) -> Sweep:
    """Read the [sweep] table of a config (without validating the points; a raw mapping is
    validated into a Config first). ``source`` names the config in messages (default: the
    Config's).

    Raises
    ------
    ConfigError
        Unknown key, empty axis, bad range, duplicate axis name, unknown mode, ...
    """
    config = as_config(config, source or "<config>")
    source = source or config.source
    table = config.get("sweep", {})
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: 'sweep' must be a table ([sweep]), got {table!r}")
    base = config
    allowed = (*SWEEP_KEYS, *DESIGN_TABLES)
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{source}: sweep.{key}: unknown key; allowed: {', '.join(allowed)}")
    mode = table.get("mode", "grid")
    if mode not in MODES:
        allowed_modes = ", ".join(f'"{m}"' for m in MODES)
        raise ConfigError(f"{source}: sweep.mode: expected one of {allowed_modes}, got {mode!r}")
    if mode in ("grid", "points"):
        for key in ("samples", "seed"):
            if key in table:
                raise ConfigError(
                    f'{source}: sweep.{key}: only used with mode = "sobol", "lhs", "saltelli" '
                    f'or "morris" (mode is {mode!r})'
                )
    if mode != "morris" and "levels" in table:
        raise ConfigError(f'{source}: sweep.levels: only used with mode = "morris"')
    if mode != "points" and "points" in table:
        raise ConfigError(f'{source}: sweep.points: only used with mode = "points"')

    specs = []  # (path, spec) in config order
    for key, value in table.items():
        if key in DESIGN_TABLES:
            if not isinstance(value, dict):
                raise ConfigError(
                    f"{source}: sweep.{key}: must be a table ([sweep.{key}]), got {value!r}"
                )
            specs.extend(_collect(value, key, source))

    max_points = config.execution.max_points
    if mode == "points":
        if specs:
            raise ConfigError(
                f'{source}: sweep.{specs[0][0]}: axes are not used with mode = "points"; '
                "give the values in [[sweep.points]]"
            )
        points = table.get("points")
        if isinstance(points, list):
            check_size(len(points), [], max_points, source)
        return _points_sweep(points, base, source)

    names: dict[str, str] = {}
    for path, _ in specs:
        _check_path(path, source)
        name = path.rsplit(".", 1)[-1]
        if name in names:
            raise ConfigError(
                f"{source}: sweep.{path}: duplicate axis name '{name}' (also sweep.{names[name]})"
            )
        if name in RESERVED_DIMS:
            raise ConfigError(f"{source}: sweep.{path}: '{name}' is a reserved dimension name")
        names[name] = path

    if mode == "grid":
        lengths = [_axis_length(spec) for _, spec in specs]
        check_size(math.prod(lengths), lengths, max_points, source)
        axes = tuple(
            Axis(path, path.rsplit(".", 1)[-1], _grid_values(spec, path, source))
            for path, spec in specs
        )
        return Sweep(
            mode="grid",
            axes=axes,
            dims=tuple(a.name for a in axes),
            shape=tuple(len(a.values) for a in axes),
            base=base,
        )
    return _sampled_sweep(mode, table, specs, base, source, max_points)


def check_size(n_points: int, lengths: list[int], max_points: int, source: str) -> None:
    """Refuse a sweep of more than ``max_points`` points, naming the count and the key.

    Raises
    ------
    ConfigError
        ``n_points > max_points``.
    """
    if n_points <= max_points:
        return
    shape = f" ({' x '.join(str(n) for n in lengths)})" if len(lengths) > 1 else ""
    raise ConfigError(
        f"{source}: sweep: {n_points:,} points{shape} exceed execution.max_points = "
        f"{max_points:,}; raise it in [execution] (or --set execution.max_points={n_points}) "
        "to run it"
    )


def _axis_length(spec: Any) -> int:
    """The number of values of a grid axis, computed from its spec without making them (1 for
    a malformed spec, which :func:`_grid_values` then reports)."""
    if isinstance(spec, list):
        return max(1, len(spec))
    if not isinstance(spec, dict):
        return 1
    if set(spec) == RANGE_NUM:
        num = _integral(spec["num"])
        return num if num is not None and num >= 1 else 1
    if set(spec) == RANGE_STEP and all(_number(v) and math.isfinite(v) for v in spec.values()):
        start, stop, step = spec["start"], spec["stop"], spec["step"]
        if step == 0:
            return 1
        q = (stop - start) / step
        if not math.isfinite(q) or q < -STOP_RTOL:
            return 1 if math.isfinite(q) else 2**63
        return math.floor(q + STOP_RTOL * max(1.0, abs(q))) + 1
    return 1


def _integral(value: Any) -> int | None:
    """An integer count: ``1000`` or ``1e9`` (a float without fraction); None otherwise."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and math.isfinite(value) and value == int(value):
        return int(value)
    return None


def _collect(node: dict[str, Any], prefix: str, source: str) -> list[tuple[str, Any]]:
    """(path, spec) of every axis under a [sweep.<table>] (sub-tables give longer paths)."""
    out: list[tuple[str, Any]] = []
    for key, value in node.items():
        path = f"{prefix}.{key}"
        if isinstance(value, dict) and not (set(value) & RANGE_KEYS):
            if not value:
                raise ConfigError(f"{source}: sweep.{path}: empty axis")
            out.extend(_collect(value, path, source))
        else:
            out.append((path, value))
    return out


def _check_path(path: str, source: str) -> None:
    if path in FIXED_PATHS:
        raise ConfigError(
            f"{source}: sweep.{path}: cannot be swept (one evaluator per sweep); "
            f"set [{path.split('.')[0]}] {path.split('.')[-1]} instead"
        )


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _grid_values(spec: Any, path: str, source: str) -> tuple[Any, ...]:
    where = f"{source}: sweep.{path}"
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"{where}: empty axis")
        if all(_number(v) for v in spec):
            values = tuple(spec)
        elif all(isinstance(v, str) for v in spec):
            values = tuple(spec)
        elif all(isinstance(v, bool) for v in spec):
            values = tuple(spec)
        else:
            raise ConfigError(
                f"{where}: axis values must be all numbers, all strings or all booleans, "
                f"got {spec!r}"
            )
        if len(set(values)) != len(values):
            raise ConfigError(f"{where}: duplicate values in axis {spec!r}")
        return values
    if isinstance(spec, dict):
        return _range_values(spec, where)
    raise ConfigError(
        f"{where}: expected a list of values or a range {{start, stop, num}} or "
        f"{{start, stop, step}}, got {spec!r}"
    )


def _range_values(spec: dict[str, Any], where: str) -> tuple[Any, ...]:
    keys = set(spec)
    if keys not in (RANGE_NUM, RANGE_STEP):
        raise ConfigError(
            f"{where}: a range needs exactly {{start, stop, num}} or {{start, stop, step}}, "
            f"got keys {sorted(keys)}"
        )
    for key, value in spec.items():
        if not _number(value) or not math.isfinite(value):
            raise ConfigError(f"{where}.{key}: expected a finite number, got {value!r}")
    start, stop = spec["start"], spec["stop"]
    integral = isinstance(start, int) and isinstance(stop, int)
    if "num" in spec:
        num = _integral(spec["num"])
        if num is None or num < 1:
            raise ConfigError(f"{where}.num: expected an integer >= 1, got {spec['num']!r}")
        if num > 1 and start == stop:
            raise ConfigError(f"{where}: start equals stop ({start!r}) with num = {num}")
        values = np.linspace(start, stop, num)
    else:
        step = spec["step"]
        if step == 0:
            raise ConfigError(f"{where}.step: must not be 0")
        q = (stop - start) / step
        if q < -STOP_RTOL:
            raise ConfigError(
                f"{where}.step: {step!r} goes away from stop ({start!r} -> {stop!r}); "
                "the range would be empty"
            )
        k = math.floor(q + STOP_RTOL * max(1.0, abs(q)))
        values = start + step * np.arange(k + 1, dtype=float)
        if abs(values[-1] - stop) <= STOP_RTOL * max(abs(stop), abs(step)):
            values[-1] = stop
        integral = integral and isinstance(step, int)
    if integral and np.all(values == np.round(values)):
        return tuple(int(round(v)) for v in values)
    if "num" in spec:
        return tuple(float(v) for v in values)  # exactly numpy.linspace
    # start + k step: drop the float noise of the products (0.1 + 2 * 0.2 -> 0.5)
    return tuple(float(f"{v:.12g}") for v in values)


def _sampled_sweep(
    mode: str,
    table: dict[str, Any],
    specs: list[tuple[str, Any]],
    base: Config,
    source: str,
    max_points: int,
) -> Sweep:
    from scipy.stats import qmc

    samples = _integral(table.get("samples"))
    if samples is None or samples < 1:
        raise ConfigError(
            f'{source}: sweep.samples: mode = "{mode}" needs samples = N (an integer >= 1), '
            f"got {table.get('samples')!r}"
        )
    check_size(samples, [], max_points, source)
    seed = table.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigError(f"{source}: sweep.seed: expected an integer >= 0, got {seed!r}")
    if not specs:
        raise ConfigError(f'{source}: sweep: mode = "{mode}" needs at least one range axis')
    bounds = []
    for path, spec in specs:
        where = f"{source}: sweep.{path}"
        if not isinstance(spec, dict) or set(spec) != {"start", "stop"}:
            raise ConfigError(
                f'{where}: mode = "{mode}" samples ranges {{start, stop}}; got {spec!r}'
            )
        for key in ("start", "stop"):
            if not _number(spec[key]) or not math.isfinite(spec[key]):
                raise ConfigError(f"{where}.{key}: expected a finite number, got {spec[key]!r}")
        if spec["start"] >= spec["stop"]:
            raise ConfigError(
                f"{where}: start must be less than stop, got {spec['start']!r} >= {spec['stop']!r}"
            )
        bounds.append((spec["start"], spec["stop"]))
    d = len(specs)
    # a sensitivity design's values stay floats: the analysis reads the design exactly
    rounded = mode not in ("saltelli", "morris")
    if not rounded:
        scaled = _sensitivity_points(mode, table, specs, bounds, seed, source, max_points)
    elif mode == "sobol":
        sampler = qmc.Sobol(d, scramble=True, rng=np.random.default_rng(seed))
        import warnings

        with warnings.catch_warnings():  # non-powers of two are fine for a sweep
            warnings.simplefilter("ignore", UserWarning)
            unit = sampler.random(samples)
    else:
        unit = qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(samples)
    if rounded:
        lo = np.array([b[0] for b in bounds], dtype=float)
        hi = np.array([b[1] for b in bounds], dtype=float)
        scaled = qmc.scale(unit, lo, hi)
    rows = []
    for sample in scaled:
        row = {}
        for (path, _), (start, stop), v in zip(specs, bounds, sample, strict=True):
            integral = rounded and isinstance(start, int) and isinstance(stop, int)
            row[path] = int(round(v)) if integral else float(v)
        rows.append(row)
    axes = tuple(
        Axis(path, path.rsplit(".", 1)[-1], tuple(r[path] for r in rows)) for path, _ in specs
    )
    return Sweep(
        mode=mode, axes=axes, dims=("sample",), shape=(len(rows),), base=base, table=tuple(rows)
    )


def _sensitivity_points(
    mode: str,
    table: dict[str, Any],
    specs: list[tuple[str, Any]],
    bounds: list[tuple[Any, Any]],
    seed: int,
    source: str,
    max_points: int,
) -> np.ndarray:
    """The points of a Saltelli or Morris design (sweeps.sensitivity), (n_points, inputs),
    checked (samples, levels, the design's size) before they are drawn."""
    from groovewear.sweeps.sensitivity import DEFAULT_LEVELS, Design, check_design, design

    levels = _integral(table.get("levels", DEFAULT_LEVELS))
    if levels is None:
        raise ConfigError(f"{source}: sweep.levels: expected an integer, got {table['levels']!r}")
    samples = _integral(table.get("samples"))
    check_design(mode, samples, levels, source)
    plan = Design(
        mode=mode,
        samples=samples,
        seed=seed,
        levels=levels,
        paths=tuple(p for p, _ in specs),
        names=tuple(p.rsplit(".", 1)[-1] for p, _ in specs),
        bounds=tuple((float(lo), float(hi)) for lo, hi in bounds),
    )
    check_size(plan.n_points, [], max_points, source)
    return design(plan)


def _flatten(point: dict[str, Any]) -> dict[str, Any]:
    """``{operating = {speed_rpm = 3000}}`` or ``{"operating.speed_rpm" = 3000}`` ->
    ``{"operating.speed_rpm": 3000}``; a value under ``table.key`` stays whole (a material table)."""
    out: dict[str, Any] = {}
    for key, value in point.items():
        if "." in key or not isinstance(value, dict):
            out[key] = value
            continue
        for sub, inner in value.items():
            out[f"{key}.{sub}"] = inner
    return out


def _points_sweep(points: Any, base: Config, source: str) -> Sweep:
    where = f"{source}: sweep.points"
    if not isinstance(points, list) or not points:
        raise ConfigError(f'{where}: mode = "points" needs one or more [[sweep.points]] tables')
    rows: list[dict[str, Any]] = []
    for i, point in enumerate(points):
        if not isinstance(point, dict) or not point:
            raise ConfigError(f"{where}[{i}]: expected a table of path = value, got {point!r}")
        row = _flatten(point)
        for path in row:
            if path.split(".")[0] not in DESIGN_TABLES:
                raise ConfigError(
                    f"{where}[{i}].{path}: not a design key; paths start with one of "
                    f"{', '.join(DESIGN_TABLES)}"
                )
            _check_path(path, source)
        rows.append(row)
    paths: list[str] = []
    for row in rows:
        paths.extend(p for p in row if p not in paths)
    names: dict[str, str] = {}
    for path in paths:
        name = path.rsplit(".", 1)[-1]
        if name in names:
            raise ConfigError(f"{where}: duplicate axis name '{name}' ({names[name]} and {path})")
        if name in RESERVED_DIMS:
            raise ConfigError(f"{where}: {path}: '{name}' is a reserved dimension name")
        names[name] = path
    # a point that leaves a path out takes the base config's value there
    resolved = base.resolved
    full_rows = []
    for row in rows:
        full = {}
        for path in paths:
            full[path] = row[path] if path in row else get_path(resolved, path)
        full_rows.append(full)
    for path in paths:
        kinds = {type(r[path]) if not _number(r[path]) else float for r in full_rows}
        if len(kinds) > 1:
            raise ConfigError(f"{where}: {path}: values must all be numbers or all strings")
    axes = tuple(
        Axis(path, path.rsplit(".", 1)[-1], tuple(r[path] for r in full_rows)) for path in paths
    )
    return Sweep(
        mode="points",
        axes=axes,
        dims=("point",),
        shape=(len(full_rows),),
        base=base,
        table=tuple(full_rows),
    )


# --------------------------------------------------------------------------------------------
# validation of every point


@dataclass(frozen=True)
class PointsSummary:
    """What the engine needs to know about all points: the largest layer count, whether any
    point asks for profiles, and the (common) fidelity."""

    n_points: int
    max_layers: int
    profiles: bool
    fidelity: str
    bands: bool = False  # some point draws the damage law's parameters (uncertainty_samples)


def validate_points(sweep: Sweep, source: str | None = None) -> PointsSummary:
    """Validate every point of a sweep (:meth:`Config.apply`, once per point), before any
    computation; the first bad point is reported with its key and its axis values.

    Raises
    ------
    ConfigError
        The first invalid point.
    """
    max_layers, profiles, fidelity, bands = 0, False, sweep.base.fidelity, False
    for i in range(sweep.n_points):
        try:
            design = sweep.point_config(i).design
        except ConfigError as exc:
            values = ", ".join(
                f"{p.rsplit('.', 1)[-1]}={v!r}" for p, v in sweep.point_values(i).items()
            )
            raise ConfigError(f"{exc} (sweep point {i}: {values})") from None
        max_layers = max(max_layers, design.model.layers)
        profiles = profiles or design.model.profiles
        bands = bands or design.model.draws > 0
        fidelity = design.model.fidelity
    return PointsSummary(sweep.n_points, max_layers, profiles, fidelity, bands)
