"""``groovewear sweep CONFIG``: run the config's [sweep] and write one netCDF dataset.

Precedence: ``--output`` > ``[output] path`` > ``results/<config stem>.nc`` (the default
``results/`` folder is created when missing; a folder you name must exist); ``--workers`` >
``[execution] workers`` > 2; ``--scheduler`` > ``[execution] scheduler`` > a local cluster;
``--batch-size`` > ``[execution] batch_size`` > chosen by the engine.

One run writes an output at a time: the run holds ``<output>.lock`` from its first check of the
output to its end, and a second run of the same output (``--overwrite`` and ``--resume``
included) exits 2 naming the holder's pid. A sweep of more than ``[execution] max_points``
points is refused before anything is made (docs/reliability.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from groovewear.sweeps.cli._options import (
    add_cluster_options,
    add_command,
    add_overwrite_option,
    add_set_option,
)
from groovewear.sweeps.config import get_path, load_config
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.outputs_guard import check_outputs

DEFAULT_WORKERS = 2
#: most local worker processes (as [execution] workers)
MAX_WORKERS = 512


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


def resolve_output(args: argparse.Namespace, raw: dict) -> Path:
    """--output > [output] path > results/<config stem>.nc."""
    return output_and_label(args, raw)[0]


def output_and_label(args: argparse.Namespace, raw: dict) -> tuple[Path, str]:
    """The output path and where it came from, for messages: ``--output``,
    ``<config>: output.path =`` or ``output`` (the default results/<config stem>.nc)."""
    if args.output:
        return Path(args.output), "--output"
    configured = get_path(raw, "output.path")
    if configured:
        return Path(configured), f"{args.config}: output.path ="
    return Path("results") / f"{Path(args.config).stem}.nc", "output"


def run(args: argparse.Namespace) -> int:
    """Run ``groovewear sweep``; returns the exit status (0 when the file was written)."""
    from groovewear.sweeps.engine import plan_sweep, run_sweep

    raw = load_config(args.config, args.overrides)
    source = str(args.config)
    workers = (
        args.workers
        if args.workers is not None
        else get_path(raw, "execution.workers", DEFAULT_WORKERS)
    )
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise ConfigError(
            f"--workers {args.workers}: must be an integer between 1 and {MAX_WORKERS}"
        )
    scheduler = args.scheduler or get_path(raw, "execution.scheduler")
    batch_size = (
        args.batch_size if args.batch_size is not None else get_path(raw, "execution.batch_size", 0)
    )
    if batch_size < 0:
        raise ConfigError(f"--batch-size {batch_size}: must be >= 0 (0: chosen)")
    output, label = output_and_label(args, raw)
    # the output is never the config (sweeps.outputs_guard); an existing output, --resume and
    # --overwrite are the engine's checks (under the output's lock)
    check_outputs("sweep", [("config", args.config)], [(label, output)], overwrite=True)
    if not args.output and not get_path(raw, "output.path") and not output.parent.exists():
        output.parent.mkdir(parents=True)  # the default results/ folder; a given one must exist

    plan = plan_sweep(raw, source)
    report = run_sweep(
        plan,
        output,
        workers=workers,
        scheduler=scheduler,
        resume=args.resume,
        overwrite=args.overwrite,
        batch_size=batch_size,
        title=f"groovewear sweep of {Path(args.config).name}",
        progress=False if args.quiet else None,
        output_label=label,
        dask_log=not getattr(args, "debug", False),
        wait_workers=args.wait_workers,
        wait_timeout=args.wait_timeout,
    )
    print(report.summary())
    if report.failed:
        print(
            f"groovewear sweep: {report.failed} of {report.n_points} points failed "
            "(status error; see the message variable)",
            file=sys.stderr,
        )
    return 0
