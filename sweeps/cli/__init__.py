"""The ``groovewear`` command: a thin layer that parses arguments and calls one function.

One module per subcommand in this package; each registers itself through
``add_parser(subparsers)``, which sets ``func`` to a callable taking the parsed arguments and
returning the exit status. Options used by several commands are in :mod:`._options`; the
library logic the commands call lives outside this package. Every command goes through
:func:`main`, which maps what it raises (groovewear.sweeps.errors):

- bad input (:class:`InputError`: ConfigError, DatasetError, PlotError, OutputLocked): one line
  on stderr, exit 2;
- a failure at run time the user can act on (:class:`RunError`, an :class:`OSError` such as a
  full disk, a read-only file system, a path that is a folder, no permission;
  :class:`MemoryError`): one line naming the path and the OS error, exit 1;
- Ctrl-C (SIGINT) and SIGTERM (a batch scheduler's stop): the same clean stop
  (:mod:`groovewear.sweeps.stops`), the command's own line saying how to resume it (a sweep, a
  study) or "interrupted", exit 130 (SIGINT) or 143 (SIGTERM), no traceback.

The traceback is printed only with the global option ``--debug`` (before or after the
command: ``groovewear --debug sweep ...`` or ``groovewear sweep ... --debug``). Anything else
(a bug) raises with its traceback, exit 1.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from groovewear.sweeps import stops
from groovewear.sweeps.errors import GroovewearError, exit_status, one_line
from groovewear.sweeps.stops import exit_status as stop_status
from groovewear.sweeps.stops import signal_of, stop_signals, was_reported

# subcommand -> module defining add_parser(subparsers)
COMMANDS: dict[str, str] = {
    "evaluate": "groovewear.sweeps.cli.evaluate",
    "sweep": "groovewear.sweeps.cli.sweep",
    "query": "groovewear.sweeps.cli.query",
    "plot": "groovewear.sweeps.cli.plot",
    "optimise": "groovewear.sweeps.cli.optimise",
    "calibrate": "groovewear.sweeps.cli.calibrate",
    "validate": "groovewear.sweeps.cli.validate",
    "crosscheck": "groovewear.sweeps.cli.crosscheck",
    "sensitivity": "groovewear.sweeps.cli.sensitivity",
    "init": "groovewear.sweeps.cli.init",
    "report": "groovewear.sweeps.cli.report",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, as for bad config
        self.exit(2, f"{self.prog}: {message}\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; with a known ``command`` only that subcommand's module is imported (each
    pulls in its own libraries: xarray, matplotlib, optuna, dask), so a command starts fast."""
    parser = _Parser(
        prog="groovewear", description="Discrete groove wear of cageless ball bearings"
    )
    parser.add_argument("--debug", action="store_true", help=DEBUG_HELP)
    parser.add_argument("--version", action="version", version=version_line())
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    if command in COMMANDS:
        modules = [COMMANDS[command]]
    else:
        modules = list(dict.fromkeys(COMMANDS.values()))
    for module_name in modules:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:  # a command still being built
            if exc.name != module_name:
                raise
            continue
        module.add_parser(sub)
    for subparser in sub.choices.values():  # --debug also after the command
        subparser.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help=DEBUG_HELP
        )
    return parser


DEBUG_HELP = "on an error, also print the traceback (and Dask's log lines on stderr)"


def version_line() -> str:
    """``groovewear 0.2.0``: what ``groovewear --version`` prints."""
    from groovewear import __version__

    return f"groovewear {__version__}"


def main(argv: list[str] | None = None) -> int:
    """Run one ``groovewear`` command; returns the exit status (0 ok, 1 failed at run time,
    2 bad input, 130 stopped by SIGINT, 143 by SIGTERM)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    if command is None and "--version" in argv:  # without importing every command
        print(version_line())
        return 0
    prefix = f"groovewear {command}" if command in COMMANDS else "groovewear"
    stops.COMMAND_ARGS[:] = argv  # for the resume hints
    with stop_signals():  # from the start: a signal while the command's modules import
        try:
            return _main(argv, command)
        except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM as stops.Terminated
            if not was_reported(exc):
                print(f"{prefix}: interrupted ({signal_of(exc).name})", file=sys.stderr)
            return stop_status(exc)
        finally:
            stops.COMMAND_ARGS.clear()  # a later call from Python gets the Python advice


def _main(argv: list[str], command: str | None) -> int:
    parser = build_parser(command)
    args = parser.parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    prefix = f"groovewear {args.command}"
    try:
        return int(args.func(args) or 0)
    except GroovewearError as exc:
        return _fail(prefix, one_line(exc), exit_status(exc), debug)
    except BrokenPipeError:  # output piped into head & co.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (OSError, MemoryError) as exc:
        return _fail(prefix, one_line(exc), 1, debug)


def _fail(prefix: str, message: str, status: int, debug: bool) -> int:
    """Print the error as one line (after its traceback with --debug); return ``status``.
    Every credential in it is masked: of any URL in the line, and of the URLs on the command
    line (``--storage``, ``--scheduler``) wherever they stand (sweeps.config.mask_secrets)."""
    if debug:
        import traceback

        traceback.print_exc()
    from groovewear.sweeps.config import mask_secrets

    urls = [arg.partition("=")[2] if arg.startswith("--") else arg for arg in sys.argv[1:]]
    message = mask_secrets(message, [u for u in urls if "://" in u])
    print(f"{prefix}: {message}", file=sys.stderr)
    return status
