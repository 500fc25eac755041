"""``groovewear sweep CONFIG``: run the config's [sweep] and write one netCDF dataset.

Precedence: ``--output`` > ``[output] path`` > ``results/<config stem>.nc`` (the default
``results/`` folder is created when missing; a folder you name must exist); ``--workers`` >
``[execution] workers`` > 2; ``--scheduler`` > ``[execution] scheduler`` > a local cluster;
``--batch-size`` > ``[execution] batch_size`` > chosen by the engine: the rules of
:func:`groovewear.run_sweep`, whose path this command takes (:func:`sweeps.runner.execute_sweep`).

One run writes an output at a time: the run holds ``<output>.lock`` from its first check of the
output to its end, and a second run of the same output (``--overwrite`` and ``--resume``
included) exits 2 naming the holder's pid. A sweep of more than ``[execution] max_points``
points is refused before anything is made (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import sys

from groovewear.sweeps.cli._options import (
    add_cluster_options,
    add_command,
    add_overwrite_option,
    add_set_option,
)

HELP = "run a config's [sweep] grid and write one netCDF file"
DESCRIPTION = """\
Run the grid (or samples, or points) of CONFIG's [sweep] table on Dask and write the results to
one CF netCDF file. One run at a time writes an output (it holds OUTPUT.lock); more points than
[execution] max_points (default 1,000,000) are refused.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``sweep`` subcommand."""
    p = add_command(subparsers, "sweep", run, HELP, DESCRIPTION)
    p.add_argument("config", help="TOML config with a [sweep] table")
    p.add_argument(
        "--output",
        "-o",
        help="netCDF file to write (default: [output] path, else results/<config stem>.nc)",
    )
    add_cluster_options(p, "local worker processes (default 2)")
    p.add_argument("--batch-size", type=int, help="points per batch (default: chosen)")
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--resume",
        action="store_true",
        help="finish an interrupted sweep, computing only missing batches (every part file "
        "is checked against its recorded size and sha256; a damaged one is computed again)",
    )
    add_overwrite_option(group, "replace an existing output (kept until the new file is complete)")
    add_set_option(p)
    p.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="no progress (by default a bar on a terminal, else a line every 5 %% or 60 s)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``groovewear sweep``; returns the exit status (0 when the file was written).

    The defaults, bounds and output rule are :func:`groovewear.sweeps.runner.execute_sweep`'s,
    which :func:`groovewear.run_sweep` runs too (the messages name the options here)."""
    from groovewear.sweeps.runner import CLI_NAMES, execute_sweep

    report, _ = execute_sweep(
        args.config,
        overrides=args.overrides,
        scheduler=args.scheduler,
        output=args.output,
        resume=args.resume,
        overwrite=args.overwrite,
        workers=args.workers,
        batch_size=args.batch_size,
        progress=False if args.quiet else None,
        dask_log=not getattr(args, "debug", False),
        wait_workers=args.wait_workers,
        wait_timeout=args.wait_timeout,
        names=CLI_NAMES,
    )
    print(report.summary())
    if report.failed:
        print(
            f"groovewear sweep: {report.failed} of {report.n_points} points failed "
            "(status error; see the message variable)",
            file=sys.stderr,
        )
    return 0
