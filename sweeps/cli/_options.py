"""Options shared by several commands, so that each is spelled and explained once."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from groovewear.model import laws
from groovewear.model.parameters import Params

__all__ = [
    "add_command",
    "add_cluster_options",
    "add_law_option",
    "add_overwrite_option",
    "add_results_options",
    "add_set_option",
    "add_test_data_options",
    "design_for",
]


def add_command(
    subparsers: argparse._SubParsersAction,
    name: str,
    run: Callable[[argparse.Namespace], int],
    help: str,
    description: str,
) -> argparse.ArgumentParser:
    """The subcommand ``name``'s parser, which calls ``run(args)`` (returning the exit status);
    ``help`` is its line in ``groovewear --help``, ``description`` its ``--help`` text."""
    parser = subparsers.add_parser(name, help=help, description=" ".join(description.split()))
    parser.set_defaults(func=run)
    return parser


def add_set_option(parser: argparse.ArgumentParser, example: str = "groove.span_deg=30") -> None:
    """The ``--set PATH=VALUE`` option of every command that reads a config; the values land
    in ``args.overrides`` for :func:`groovewear.sweeps.config.load_config`."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help=f"override one config value, e.g. {example}",
    )


def add_results_options(parser: argparse.ArgumentParser) -> None:
    """The results files (one or more, combined along their coordinates) and ``--sel``."""
    parser.add_argument(
        "dataset", nargs="+", help="results file(s) written by groovewear sweep or optimise"
    )
    parser.add_argument(
        "--sel",
        action="append",
        default=[],
        metavar="DIM=VALUE",
        help="fix a dimension (exact, else nearest within one coordinate spacing); repeatable",
    )


def add_cluster_options(parser: argparse.ArgumentParser, workers_help: str) -> None:
    """``--scheduler ADDRESS`` and ``--workers N`` (a local cluster of N processes), and for a
    scheduler ``--wait-workers N`` and ``--wait-timeout S`` (:func:`sweeps.cluster.open_client`)."""
    from groovewear.sweeps.cluster import WAIT_TIMEOUT_S, WAIT_WORKERS

    parser.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://host:8786)")
    parser.add_argument("--workers", type=int, help=workers_help)
    parser.add_argument(
        "--wait-workers",
        type=int,
        default=WAIT_WORKERS,
        metavar="N",
        help=f"with --scheduler: start once N workers have joined it (default {WAIT_WORKERS})",
    )
    parser.add_argument(
        "--wait-timeout",
        type=float,
        default=WAIT_TIMEOUT_S,
        metavar="S",
        help="with --scheduler: give up (exit 1) when fewer than --wait-workers have joined "
        f"after S seconds (default {WAIT_TIMEOUT_S:g})",
    )


def add_overwrite_option(parser: Any, what: str = "replace an existing output file") -> Any:
    """``--overwrite`` (also spelled ``--force``): the one option with which a command replaces
    an existing file it writes (sweeps.outputs_guard); an input is never overwritten."""
    return parser.add_argument(
        "--overwrite",
        "--force",
        dest="overwrite",
        action="store_true",
        help=f"{what} (--force is the same option; an input file is never overwritten)",
    )


def add_law_option(parser: argparse.ArgumentParser) -> None:
    """``--law NAME``: the damage law of docs/model.md 11."""
    parser.add_argument(
        "--law",
        choices=laws.names(),
        help="damage law (default: the config's [model] damage_law, rate-impact)",
    )


def add_test_data_options(parser: argparse.ArgumentParser) -> None:
    """``--data CSV``, ``--config TOML``, ``--law`` and ``--set``: wear tests and their design."""
    add_law_option(parser)
    parser.add_argument("--data", help="test CSV (default: paper A's tests)")
    parser.add_argument(
        "--config",
        help="design and numerics of the tests (default: paper A's bearing with 45 steel rings)",
    )
    add_set_option(parser)


def design_for(args: argparse.Namespace) -> Params:
    """The tests' design from ``--config``, ``--set`` and ``--law``."""
    # imported here: the test data's module brings the calibration and the whole model, which
    # building the command line does not need (every command's start paid ~0.7 s for it)
    from groovewear.sweeps.testdata import test_design

    return test_design(args.config, args.overrides, args.law)
