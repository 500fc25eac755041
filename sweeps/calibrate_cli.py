"""``groovewear calibrate``: fit the cycle threshold to wear tests (MODEL.md 13).

The test CSV has the columns of shared/data/paper_a_tests.csv: test_piece, radial_load_N,
speed_rpm, duration_h, wear_mg (required) and mass_before_g (optional, for the wear rate).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from model.calibration import CalibrationResult, WearTest, calibrate
from sweeps.config import ConfigError, add_set_option, load_config, params_from_raw, to_toml

REQUIRED_COLUMNS = ("test_piece", "radial_load_N", "speed_rpm", "duration_h", "wear_mg")
#: paper A's tests are run on 45 steel rings
PAPER_A_DESIGN = {"materials": {"ring": "steel-45"}}


def default_data() -> Path:
    """Paper A's tests, shipped with the package (a copy of shared/data/paper_a_tests.csv)."""
    return Path(str(resources.files("model") / "data" / "paper_a_tests.csv"))


def read_tests(path: str | Path) -> list[WearTest]:
    """Read a wear-test CSV; bad files raise ConfigError naming the row and column."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such test data file")
    with p.open(newline="", encoding="utf-8") as fh:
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
                if col != "mass_before_g" and not values[col] > 0:
                    raise ConfigError(f"{p}: line {line}, column {col}: must be > 0, got {text}")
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


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="fit the cycle threshold to wear tests",
        description="Fit N_0 and k_b of the cycle threshold (bond strength held) by least "
        "squares on log wear mass; default data: paper A's six tests.",
    )
    p.add_argument("--data", help="test CSV (default: paper A's tests)")
    p.add_argument(
        "--config",
        help="design and numerics of the tests (default: paper A's bearing with 45 steel rings)",
    )
    add_set_option(p)
    p.add_argument("--out", help="write the fitted values as a TOML [model] fragment")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    data = Path(args.data) if args.data else default_data()
    tests = read_tests(data)
    if args.out:
        out = Path(args.out)
        if not out.parent.exists():
            raise ConfigError(f"--out {out}: folder {out.parent} does not exist")
    raw = (
        load_config(args.config, args.overrides)
        if args.config
        else load_config(None, args.overrides)
    )
    if not args.config:
        raw = {**PAPER_A_DESIGN, **raw}
    base = params_from_raw(raw, args.config or "<paper A tests>")
    result = calibrate(base, tests)
    print(report(result, tests, data))
    if args.out:
        Path(args.out).write_text(fragment(result, data), encoding="utf-8")
        print(f"fitted values written to {args.out}", file=sys.stderr)
    return 0


def report(result: CalibrationResult, tests: list[WearTest], data: Path) -> str:
    lines = [
        f"calibration on {data} ({len(tests)} tests), least squares on log wear mass",
        f"  bond_strength_N  = {result.bond_strength:.6g} (held fixed)",
        f"  fatigue_n0       = {result.fatigue_n0:.4g}  (x/ {math.exp(result.n0_log_std):.3g}, "
        f"1 sigma on ln N_0 = {result.n0_log_std:.3g})",
        f"  fatigue_exponent = {result.fatigue_exponent:.4g} +- {result.exponent_std:.3g}",
        f"  determined combination F_b N_0^(1/k_b) = {result.strength_at_one_pass:.4g} N",
        f"  rms of ln(predicted/measured) = {result.rms_log_error:.3f}",
        "",
        f"  {'test':>6} {'load_N':>7} {'speed_rpm':>9} {'passes':>10} {'measured_mg':>11} "
        f"{'predicted_mg':>12} {'error':>8}",
    ]
    for t, n, m, p, e in zip(
        tests, result.cycles, result.measured, result.predicted, result.relative_errors, strict=True
    ):
        lines.append(
            f"  {t.name:>6} {t.radial_load:7.0f} {t.speed:9.0f} {n:10.4g} {m * 1e6:11.3f} "
            f"{p * 1e6:12.3f} {e * 100:7.1f}%"
        )
    within = int(np.sum(np.abs(result.relative_errors) <= 0.30))
    lines.append(f"  {within} of {len(tests)} tests within 30 %")
    lines.append("  optima from the starting points (N_0, k_b, misfit):")
    for n0, kb, f in result.starts[:5]:
        lines.append(f"    {n0:10.4g} {kb:8.4g} {f:10.4g}")
    return "\n".join(lines)


def fragment(result: CalibrationResult, data: Path) -> str:
    header = (
        f"# fitted by groovewear calibrate to {data}\n"
        f"# rms of ln(predicted/measured) = {result.rms_log_error:.3f}; "
        f"only F_b N_0^(1/k_b) = {result.strength_at_one_pass:.4g} N and k_b are determined\n"
    )
    body = to_toml(
        {
            "model": {
                "bond_strength_N": round(result.bond_strength, 6),
                "fatigue_n0": float(f"{result.fatigue_n0:.5g}"),
                "fatigue_exponent": float(f"{result.fatigue_exponent:.5g}"),
            }
        }
    )
    return header + body
