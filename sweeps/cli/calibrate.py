"""``groovewear calibrate``: fit a damage law to wear tests (docs/model.md 11, 13); the test
data are read by :mod:`groovewear.sweeps.testdata`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from groovewear.model import laws
from groovewear.sweeps.cli._options import (
    add_command,
    add_overwrite_option,
    add_test_data_options,
    design_for,
)
from groovewear.sweeps.config import to_toml
from groovewear.sweeps.errors import ConfigError, RunError
from groovewear.sweeps.outputs_guard import check_folder, check_outputs

if TYPE_CHECKING:
    from groovewear.model.calibration import LawFit, WearTest

HELP = "fit a damage law to wear tests"
DESCRIPTION = """\
Fit the chosen damage law's parameters (bond strength held) by least squares on log wear mass
from several starting points, with standard errors, correlations and the leave-one-out error of
every test; default data: paper A's six tests.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "calibrate", run, HELP, DESCRIPTION)
    add_test_data_options(p)
    p.add_argument("--out", help="write the fitted values as a TOML [model] fragment")
    add_overwrite_option(p, "replace an existing --out file")


def run(args: argparse.Namespace) -> int:
    # the calibration and the test data bring the whole model: imported when the command runs,
    # not when the command line is built
    from groovewear.model.calibration import fit_law
    from groovewear.sweeps.testdata import check_enough_tests, default_data, read_tests

    data = Path(args.data) if args.data else default_data()
    if args.out:
        out = Path(args.out)
        if out.is_dir():
            raise ConfigError(f"--out {out}: is a folder; give a file name, e.g. {out}/fit.toml")
        check_folder("--out", out)
        check_outputs(
            "calibrate",
            [("--data", data), ("--config", args.config)],
            [("--out", out)],
            args.overwrite,
        )
    tests = read_tests(data)
    base = design_for(args)
    law = base.numerics.damage_law
    check_enough_tests(tests, law, data)
    result = fit_law(law, base, tests)
    bad = [n for n, v in zip(result.names, result.values, strict=True) if not np.isfinite(v)]
    if bad:
        raise RunError(f"the {law} fit gave no finite value for {', '.join(bad)}")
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
        if name in laws.get(result.law).needs_durations and name in result.held:
            lines.append(f"  {name:<20} = {value:.4g} (held: one test duration cannot tell it)")
        elif name in laws.get(result.law).held:
            lines.append(
                f"  {name:<20} = {value:.4g} (held: the tests' forces cannot tell it from the "
                "coefficient, docs/model.md 16.4)"
            )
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
    if result.covariance is not None:
        header += (
            "# covariance: of the fit coordinates, s^2 (J^T J)^-1 with the residual variance on\n"
            f"# {result.dof} degrees of freedom; uncertainty_samples draws from the multivariate\n"
            "# t with those degrees of freedom (docs/model.md 13)\n"
        )
    table = result.model_table()
    # the covariance one row a line (to_toml would put every number on a line of its own)
    matrix = table.pop("covariance", None)
    text = header + to_toml({"model": table})
    if matrix is not None:
        rows = ",\n".join("    [" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in matrix)
        note = "# in the coordinates above (docs/model.md 13)"
        text = text.rstrip("\n") + f"\n{note}\ncovariance = [\n{rows},\n]\n"
    return text
