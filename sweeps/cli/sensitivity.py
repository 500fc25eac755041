"""``groovewear sensitivity DATASET --var NAME [--var ...]``: Sobol' indices of a saltelli sweep,
or Morris screening of a morris sweep (docs/analysis.md).

The indices go to stdout as a table, CSV or JSON (one row per output and input); ``--netcdf``
writes them as a dataset over ``(output, input)`` and ``--plot`` as a bar chart.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groovewear.sweeps.cli._options import add_command, add_overwrite_option
from groovewear.sweeps.cli.query import FORMATS, columns_of, render
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.outputs_guard import check_folder, check_outputs
from groovewear.sweeps.query import open_results, reading
from groovewear.sweeps.sensitivity import plot_indices, sensitivity, write_indices

HELP = "Sobol' indices (saltelli sweep) or Morris screening (morris sweep) of outputs"
DESCRIPTION = """\
Global sensitivity of the outputs to the swept inputs, from a sweep run with [sweep] mode =
"saltelli" (first-order and total Sobol' indices) or "morris" (mu*, mu, sigma of the elementary
effects), with bootstrap confidence intervals.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(subparsers, "sensitivity", run, HELP, DESCRIPTION)
    p.add_argument("dataset", help="results file of a saltelli or morris sweep")
    p.add_argument(
        "--var", action="append", default=[], metavar="NAME", help="output to analyse; repeatable"
    )
    p.add_argument("--format", choices=FORMATS, default="table", help="output format")
    p.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples (1000)")
    p.add_argument(
        "--confidence", type=float, default=0.95, help="confidence level of the intervals (0.95)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap (0)")
    p.add_argument("--netcdf", metavar="FILE.nc", help="also write the indices to FILE.nc")
    p.add_argument("--plot", metavar="FILE.png", help="also draw the indices as a bar chart")
    add_overwrite_option(p, "replace an existing --netcdf or --plot file")


def run(args: argparse.Namespace) -> int:
    if args.resamples < 2:
        raise ConfigError(f"--resamples {args.resamples}: must be an integer >= 2")
    if not 0.0 < args.confidence < 1.0:
        raise ConfigError(f"--confidence {args.confidence}: must be between 0 and 1")
    for option, value, suffix in (("--netcdf", args.netcdf, ".nc"), ("--plot", args.plot, ".png")):
        if value and not value.lower().endswith(suffix):
            raise ConfigError(f"{option} {value}: the file name must end in {suffix}")
        if value:
            check_folder(option, value)
    check_outputs(
        "sensitivity",
        [("the dataset", args.dataset)],
        [("--netcdf", args.netcdf), ("--plot", args.plot)],
        args.overwrite,
    )
    if args.netcdf and args.plot and Path(args.netcdf) == Path(args.plot):
        raise ConfigError(f"--netcdf and --plot: both {args.netcdf}; give two file names")
    with reading(args.dataset), open_results(args.dataset) as ds:
        indices = sensitivity(
            ds,
            args.var,
            resamples=args.resamples,
            confidence=args.confidence,
            seed=args.seed,
            source=args.dataset,
        )
    keys = ("S1", "S1_conf", "ST", "ST_conf", "mu_star", "mu_star_conf", "mu", "sigma")
    names = [k for k in keys if k in indices]
    sys.stdout.write(render(columns_of(indices, names, ["output", "input"]), args.format))
    if args.netcdf:
        write_indices(indices, args.netcdf)
        print(f"wrote {args.netcdf}", file=sys.stderr)
    if args.plot:
        plot_indices(indices, args.plot)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
