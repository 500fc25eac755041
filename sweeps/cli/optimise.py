"""``groovewear optimise CONFIG``: an Optuna search over the config's [optimise] space."""

from __future__ import annotations

import argparse

from groovewear.optimise import run_optimisation
from groovewear.sweeps.cli._options import (
    add_cluster_options,
    add_command,
    add_overwrite_option,
    add_set_option,
)

HELP = "Optuna search of the groove geometry over a duty cycle"
DESCRIPTION = """\
Search the groove geometry of CONFIG's [optimise] space that minimises the duty-cycle objective
with the ball unloaded in the groove. Rerunning resumes the study.
"""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``optimise`` subcommand."""
    p = add_command(subparsers, "optimise", run, HELP, DESCRIPTION)
    p.add_argument("config", help="TOML config with an [optimise] table")
    p.add_argument(
        "--storage",
        help="database URL (postgresql://user:pw@host/db; credentials are never printed or "
        "saved) or journal file; default the journal <output stem>.journal",
    )
    p.add_argument("--study", help="study name (default: [optimise] study or the config's stem)")
    p.add_argument("--n-trials", type=int, help="the study's total trials, all workers together")
    p.add_argument("--timeout", type=float, help="start no new trial after S seconds")
    add_cluster_options(p, "local Dask worker processes (default 1: in-process)")
    p.add_argument(
        "--output",
        help="results netCDF path (default [output] path or results/<study>.nc); one run "
        "writes it at a time: to run one study from several processes, give each its own "
        "--output and the same --storage",
    )
    add_set_option(p, "groove.depth_mm=0.6")
    p.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="no progress (trials done, feasible, best so far: a bar on a terminal, else a "
        "line every 5 %% or 60 s)",
    )
    add_overwrite_option(p, "replace an existing --output (or its CSV) of another study or program")
    return p


def run(args: argparse.Namespace) -> int:
    """Run the study; 0 on success (bad input -> exit 2 in groovewear.sweeps.cli)."""
    run_optimisation(
        args.config,
        overrides=args.overrides,
        storage=args.storage,
        study=args.study,
        n_trials=args.n_trials,
        timeout=args.timeout,
        workers=args.workers,
        scheduler=args.scheduler,
        output=args.output,
        overwrite=args.overwrite,
        progress=not args.quiet,
        dask_log=not getattr(args, "debug", False),
        wait_workers=args.wait_workers,
        wait_timeout=args.wait_timeout,
    )
    return 0
