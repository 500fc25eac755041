"""``groovewear calibrate``: fit a damage law to wear tests (docs/model.md 11, 13).

The test CSV has the columns of paper A's tests (model/data/paper_a_tests.csv): test_piece,
radial_load_N, speed_rpm, duration_h, wear_mg (required) and mass_before_g (optional, for the
wear rate).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from importlib import resources
from pathlib import Path

import numpy as np
from groovewear.model.calibration import LAW_PARAMETERS, LawFit, WearTest, fit_law
from groovewear.model.parameter_sets import DAMAGE_LAWS
from groovewear.model.parameters import Params
from groovewear.sweeps.config import (
    ConfigError,
    add_set_option,
    load_config,
    params_from_raw,
    to_toml,
)

REQUIRED_COLUMNS = ("test_piece", "radial_load_N", "speed_rpm", "duration_h", "wear_mg")
#: (above, at most) for each number of a test CSV: the ranges of the config's keys
DATA_RANGES: dict[str, tuple[float, float]] = {
    "radial_load_N": (0.0, 1.0e6),
    "speed_rpm": (0.0, 1.0e5),
    "duration_h": (0.0, 1.0e6),
    "wear_mg": (0.0, 1.0e9),
    "mass_before_g": (0.0, 1.0e9),
}
#: paper A's tests are run on 45 steel rings
PAPER_A_DESIGN = {"materials": {"ring": "steel-45"}}


def default_data() -> Path:
    """Paper A's tests (Tables 1 and 3), shipped with the package."""
    return Path(str(resources.files("model") / "data" / "paper_a_tests.csv"))


def read_tests(path: str | Path) -> list[WearTest]:
    """Read a wear-test CSV; bad files raise ConfigError naming the row and column."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p}: is a folder, not a test data file")
    if not p.is_file():
        raise ConfigError(f"{p}: no such test data file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: not UTF-8 text (byte {exc.start}); save the CSV as UTF-8"
        ) from None
    import io

    with io.StringIO(text, newline="") as fh:
        reader = csv.DictReader(fh)
        columns = reader.fieldnames or []
        missing = [c for c in REQUIRED_COLUMNS if c not in columns]
        if missing:
            raise ConfigError(
                f"{p}: missing column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}"
            )
        tests = []
        for line, row in enumerate(reader, start=2):
            values = {}
            for col in (*REQUIRED_COLUMNS[1:], "mass_before_g"):
                text = (row.get(col) or "").strip()
                if col == "mass_before_g" and not text:
                    values[col] = math.nan
                    continue
                try:
                    values[col] = float(text)
                except ValueError:
                    raise ConfigError(
                        f"{p}: line {line}, column {col}: not a number ({text!r})"
                    ) from None
                low, high = DATA_RANGES[col]
                if not (math.isfinite(values[col]) and low < values[col] <= high):
                    raise ConfigError(
                        f"{p}: line {line}, column {col} = {text}: must be a finite number "
                        f"above {low:g} and at most {high:g}"
                    )
            tests.append(
                WearTest(
                    name=row["test_piece"],
                    radial_load=values["radial_load_N"],
                    speed=values["speed_rpm"],
                    duration=values["duration_h"] * 3600.0,
                    wear_mass=values["wear_mg"] * 1e-6,
                    ring_mass=values["mass_before_g"] * 1e-3,
                )
            )
    if len(tests) < 2:
        raise ConfigError(f"{p}: need at least 2 tests to fit 2 parameters, got {len(tests)}")
    return tests


def check_enough_tests(tests: list[WearTest], law: str, data: Path) -> None:
    """A fit needs more tests than parameters (and one more for leave-one-out)."""
    n_free = len(LAW_PARAMETERS[law]) - (
        1 if law == "weibull" and len({t.duration for t in tests}) == 1 else 0
    )
    if len(tests) <= n_free:
        raise ConfigError(
            f"{data}: the {law} law fits {n_free} parameters: it needs at least {n_free + 1} "
            f"tests, got {len(tests)}"
        )


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="fit a damage law to wear tests",
        description="Fit the chosen damage law's parameters (bond strength held) by least "
        "squares on log wear mass from several starting points, with standard errors, "
        "correlations and the leave-one-out error of every test; default data: paper A's "
        "six tests.",
    )
    add_law_option(p)
    p.add_argument("--data", help="test CSV (default: paper A's tests)")
    p.add_argument(
        "--config",
        help="design and numerics of the tests (default: paper A's bearing with 45 steel rings)",
    )
    add_set_option(p)
    p.add_argument("--out", help="write the fitted values as a TOML [model] fragment")
    p.set_defaults(func=run)


def add_law_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--law",
        choices=DAMAGE_LAWS,
        help="damage law (default: the config's [model] damage_law, rate-impact)",
    )


def design_for(args: argparse.Namespace) -> Params:
    """The tests' design and numerics: --config and --set (default: paper A's bearing with 45
    steel rings), with --law as the damage law."""
    raw = load_config(args.config, args.overrides)
    if not args.config:
        raw = {**PAPER_A_DESIGN, **raw}
    if args.law:
        raw = {**raw, "model": {**raw.get("model", {}), "damage_law": args.law}}
    return params_from_raw(raw, args.config or "<paper A tests>")


def run(args: argparse.Namespace) -> int:
    data = Path(args.data) if args.data else default_data()
    tests = read_tests(data)
    if args.out:
        out = Path(args.out)
        if out.is_dir():
            raise ConfigError(f"--out {out}: is a folder; give a file name, e.g. {out}/fit.toml")
        if not out.parent.exists():
            raise ConfigError(f"--out {out}: folder {out.parent} does not exist")
    base = design_for(args)
    law = base.numerics.damage_law
    check_enough_tests(tests, law, data)
    result = fit_law(law, base, tests)
    bad = [n for n, v in zip(result.names, result.values, strict=True) if not np.isfinite(v)]
    if bad:
        raise RuntimeError(f"the {law} fit gave no finite value for {', '.join(bad)}")
    print(report(result, tests, data))
    if args.out:
        Path(args.out).write_text(fragment(result, data), encoding="utf-8")
        print(f"fitted values written to {args.out}", file=sys.stderr)
    return 0


def report(result: LawFit, tests: list[WearTest], data: Path) -> str:
    """The fit: values with standard errors, correlations, and per test the error and the
    leave-one-out error."""
    lines = [
        f"calibration of the {result.law} law (docs/model.md 11) on {data} ({len(tests)} tests),",
        "least squares on log wear mass",
        f"  {'bond_strength_N':<20} = {result.bond_strength:.6g} (held)",
    ]
    for name, value, sd in zip(result.names, result.values, result.std, strict=True):
        if name == "weibull_beta" and name in result.held:
            lines.append(f"  {name:<20} = {value:.4g} (held: one test duration cannot tell it)")
        elif name in result.held:
            lines.append(f"  {name:<20} = {value:.4g} (at its bound: the fit has no use for it)")
        else:
            lines.append(f"  {name:<20} = {value:.4g} +- {sd:.3g}")
    free = [i for i, n in enumerate(result.names) if n not in result.held]
    if len(free) > 1:
        lines.append("  correlations:")
        for i in free:
            row = " ".join(f"{result.correlation[i, j]:6.2f}" for j in free)
            lines.append(f"    {result.names[i]:<20} {row}")
    lines += [
        f"  rms of ln(predicted/measured) = {result.rms_log_error:.3f}",
        "",
        f"  {'test':>6} {'load_N':>7} {'speed_rpm':>9} {'passes':>10} {'measured_mg':>11} "
        f"{'predicted_mg':>12} {'error':>7} {'loo_mg':>8} {'loo_error':>9}",
    ]
    for i, t in enumerate(tests):
        lines.append(
            f"  {t.name:>6} {t.radial_load:7.0f} {t.speed:9.0f} {result.cycles[i]:10.4g} "
            f"{result.measured[i] * 1e6:11.3f} {result.predicted[i] * 1e6:12.3f} "
            f"{result.relative_errors[i] * 100:6.1f}% {result.loo_predicted[i] * 1e6:8.3f} "
            f"{result.loo_errors[i] * 100:8.1f}%"
        )
    err, loo = np.abs(result.relative_errors), np.abs(result.loo_errors)
    lines.append(
        f"  within 15 %: {int(np.sum(err <= 0.15))} of {len(tests)} (worst "
        f"{err.max() * 100:.1f} %); leave-one-out within 25 %: {int(np.sum(loo <= 0.25))} "
        f"of {len(tests)} (worst {loo.max() * 100:.1f} %)"
    )
    lines.append("  optima from the starting points (values, misfit):")
    for values, misfit in result.starts[:5]:
        lines.append("    " + " ".join(f"{v:10.4g}" for v in values) + f"  {misfit:10.4g}")
    return "\n".join(lines)


def fragment(result: LawFit, data: Path) -> str:
    header = (
        f"# fitted by groovewear calibrate --law {result.law} to {data}\n"
        f"# rms of ln(predicted/measured) = {result.rms_log_error:.3f}; worst error "
        f"{np.abs(result.relative_errors).max() * 100:.1f} %, worst leave-one-out error "
        f"{np.abs(result.loo_errors).max() * 100:.1f} %\n"
    )
    return header + to_toml({"model": result.model_table()})
