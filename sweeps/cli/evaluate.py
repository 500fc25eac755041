"""``groovewear evaluate CONFIG``: one design at one operating point (docs/model.md section 12).

A point the model cannot compute (it raises) is reported as one line, exit 1 (the traceback with
``groovewear --debug``); a sweep stores such a point with status error instead.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from groovewear.model.outputs import output_specs
from groovewear.sweeps.cli._options import add_command, add_overwrite_option, add_set_option
from groovewear.sweeps.config import load_config
from groovewear.sweeps.errors import ConfigError, GroovewearError, RunError, one_line
from groovewear.sweeps.outputs_guard import check_folder, check_outputs

HELP = "one design at one operating point"
DESCRIPTION = """\
Evaluate the wear model for one design at one operating point and print the point (its
[operating] and [groove] values) and every output with its unit. A config with a [sweep] table
is refused unless --point says which point: an index into the sweep (0 is its first point, in
the order of the dataset's points) or "base", the config's own tables without the sweep.
"""
#: ``--point`` value for the config's tables without its [sweep]
BASE = "base"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "evaluate", run, HELP, DESCRIPTION)
    p.add_argument("config", help="TOML config (an empty file is the papers' test point)")
    add_set_option(p)
    p.add_argument("--json", action="store_true", help="print the outputs as JSON")
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="also plot the contact load around the raceway and the largest particle "
        "force per layer (turns profiles on)",
    )
    add_overwrite_option(p, "replace an existing --plot file")
    p.add_argument(
        "--point",
        metavar="N|base",
        help="for a config with a [sweep] table (required there): evaluate its point N (0 to "
        "the number of points - 1; a --set of a key the sweep varies is overridden by the "
        "point's value), or 'base' for the config's own tables without the sweep",
    )


def run(args: argparse.Namespace) -> int:
    overrides = list(args.overrides)
    if args.plot:
        if not args.plot.lower().endswith(".png"):
            raise ConfigError(f"--plot {args.plot}: the plot file must end in .png")
        check_folder("--plot", args.plot)  # before the point is computed
        check_outputs(
            "evaluate", [("config", args.config)], [("--plot", args.plot)], args.overwrite
        )
        overrides.append("model.profiles=true")
    config = load_config(args.config, overrides)
    config, where = chosen_point(config, args.config, args.point)
    params = config.params
    fidelity = config.fidelity
    try:
        result = evaluate_fidelity(params, fidelity)
    except (GroovewearError, MemoryError, KeyboardInterrupt):
        raise
    except Exception as exc:  # the model's own refusal of a valid but impossible point
        raise RunError(
            f"{args.config}: the {fidelity} model failed at this point "
            f"({one_line(exc, with_type=True)})"
        ) from exc
    values = result.to_dict()
    specs = output_specs(profiles=params.numerics.profiles, result_type=type(result), bands=True)
    values, specs = band_columns(values, specs)
    point = point_values(config)
    if args.json:
        print(json.dumps({"point": {**where, **point}, **_as_json(values, specs)}, indent=2))
    else:
        print(format_point(where, point))
        print(format_table(values, specs))
    if args.plot:
        from groovewear.sweeps.plot import plot_point

        plot_point(result, args.plot, params=params)
        print(f"plot written to {args.plot}", file=sys.stderr)
    return 0


def chosen_point(config: Any, source: str, point: str | None) -> tuple[Any, dict[str, Any]]:
    """The config to evaluate and where it came from (``{"sweep_index": i, "sweep_points": n}``
    for a point of the [sweep], ``{}`` otherwise).

    Raises
    ------
    ConfigError
        A [sweep] table without ``--point``, ``--point`` out of range or not a number, or
        ``--point`` for a config without a [sweep].
    """
    sweep_table = config.get("sweep")
    if not sweep_table:
        if point is not None and point != BASE:
            raise ConfigError(f"--point {point}: {source} has no [sweep] table to choose from")
        return config, {}
    if point == BASE:
        return config, {}
    from groovewear.sweeps.grid import parse_sweep

    sweep = parse_sweep(config, source)
    n = sweep.n_points
    if point is None:
        raise ConfigError(
            f"{source}: has a [sweep] table ({n} points), which evaluate does not run; pass "
            f"--point N (0 to {n - 1}) to evaluate one of its points, or --point {BASE} for the "
            "config without its sweep (groovewear sweep runs them all)"
        )
    try:
        index = int(point)
    except ValueError:
        index = -1
    if not 0 <= index < n:
        raise ConfigError(
            f"--point {point}: must be an index 0 to {n - 1} into {source}'s [sweep] or '{BASE}'"
        )
    return sweep.point_config(index), {"sweep_index": index, "sweep_points": n}


def point_values(config: Any) -> dict[str, dict[str, Any]]:
    """The evaluated point: the resolved [operating] and [groove] tables (user units)."""
    resolved = config.resolved
    return {table: dict(resolved.get(table, {})) for table in ("operating", "groove")}


def format_point(where: dict[str, Any], point: dict[str, dict[str, Any]]) -> str:
    """One line per table: ``point 3 of 36 of [sweep]`` (or ``point``), then its values."""
    head = (
        f"point {where['sweep_index']} of {where['sweep_points']} of [sweep]" if where else "point"
    )
    lines = []
    for table, values in point.items():
        items = ", ".join(f"{key} = {_fmt(value)}" for key, value in values.items())
        lines.append(f"{head} [{table}]: {items}")
    return "\n".join(lines)


#: the suffixes of an uncertainty band's values, by the quantile (model.outputs.QUANTILES)
BAND_SUFFIXES: dict[float, str] = {0.05: "_p05", 0.5: "_p50", 0.95: "_p95"}


def band_columns(values: dict, specs: list) -> tuple[dict, list]:
    """Each uncertainty band ``<name>_band`` (over ``quantile``, docs/model.md 13) as three
    outputs ``<name>_p05``, ``<name>_p50``, ``<name>_p95``, listed after the point value's
    output; bands absent from ``values`` are left out."""
    from dataclasses import replace

    from groovewear.model.outputs import QUANTILES

    out_values = {k: v for k, v in values.items() if not k.endswith("_band")}
    bands = {s.name: s for s in specs if s.band and s.name in values}
    out_specs = []
    for spec in specs:
        if spec.band:
            continue
        out_specs.append(spec)
        band = bands.get(f"{spec.name}_band")
        if band is None:
            continue
        data = np.asarray(values[band.name], float)
        for k, q in enumerate(QUANTILES):
            name = spec.name + BAND_SUFFIXES[q]
            out_values[name] = data[..., k] if data.ndim > 1 else float(data[k])
            out_specs.append(
                replace(
                    spec,
                    name=name,
                    long_name=f"{q:.0%} quantile of {spec.name} over the parameter draws",
                )
            )
    return out_values, out_specs


def evaluate_fidelity(params: Any, fidelity: str) -> Any:
    """Evaluate with the model that ``[model] fidelity`` names (sweeps.evaluators)."""
    from groovewear.sweeps.evaluators import get_evaluator

    (result,) = get_evaluator(fidelity).evaluate_batch([params])
    return result


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def _as_json(values: dict, specs: list) -> dict:
    out: dict[str, Any] = {"status": values["status"], "message": values["message"]}
    for spec in specs:
        if spec.name in values:
            out[spec.name] = {
                "value": _plain(values[spec.name]),
                "units": spec.units,
                "long_name": spec.long_name,
            }
    return out


def _fmt(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, np.ndarray):
        if value.size > 16:
            if not np.any(np.isfinite(value)):
                return f"[{value.size} values, all missing]"
            return f"[{value.size} values, min {np.nanmin(value):.4g}, max {np.nanmax(value):.4g}]"
        return "[" + ", ".join(f"{v:.4g}" for v in value.tolist()) + "]"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def format_table(values: dict, specs: list) -> str:
    """Outputs as aligned text: name, value, unit, description."""
    lines = [
        f"status: {values['status']}" + (f" ({values['message']})" if values["message"] else "")
    ]
    width = max(len(s.name) for s in specs)
    for spec in specs:
        if spec.name not in values:
            continue
        dims = f" over {', '.join(spec.dims)}" if spec.dims else ""
        lines.append(
            f"{spec.name:<{width}}  {_fmt(values[spec.name]):>14}  "
            f"[{spec.units}]  {spec.long_name}{dims}"
        )
    return "\n".join(lines)
