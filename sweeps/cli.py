"""The ``groovewear`` command: a thin layer that parses arguments and calls one function.

Each subcommand lives in the module that owns it and registers itself through
``add_parser(subparsers)``, which sets ``func`` to a callable taking the parsed arguments and
returning the exit status. Known bad input (:class:`sweeps.config.ConfigError`) exits 2 with one
line on stderr and no traceback; anything else raised at run time exits 1.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from sweeps.config import ConfigError

# subcommand -> module defining add_parser(subparsers)
COMMANDS: dict[str, str] = {
    "evaluate": "sweeps.evaluate_cli",
    "sweep": "sweeps.sweep_cli",
    "query": "sweeps.query_cli",
    "plot": "sweeps.plot_cli",
    "optimise": "optimise.cli",
    "calibrate": "sweeps.calibrate_cli",
    "validate": "sweeps.validate_cli",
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
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"groovewear {args.command}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into head & co.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"groovewear {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
