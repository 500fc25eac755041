"""groovewear's one error hierarchy, and the one formatter that words an error as one line.

    GroovewearError                 every error groovewear raises on purpose
    +-- InputError (ValueError)     bad input: the command exits 2, no traceback
    |   +-- ConfigError             a config file, a --set value, a test-data file, an option
    |   +-- DatasetError            a results file, or a query or selection on it
    |   +-- PlotError               a plot that cannot be drawn from the given input
    |   +-- OutputLocked            another process writes the same output (sweeps/locks.py)
    +-- RunError (RuntimeError)     a failure at run time, worded for the user: exit 1

An :class:`OSError` (a full disk, a read-only file system, a path that is a folder, no
permission) is worded by :func:`describe_os_error`. ``groovewear`` (groovewear.sweeps.cli
``main``, which every command goes through) prints :func:`one_line` of the error and exits
with the class's ``exit_status``; the traceback only with ``groovewear --debug``.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

__all__ = [
    "ConfigError",
    "DatasetError",
    "GroovewearError",
    "InputError",
    "OutputLocked",
    "PlotError",
    "RunError",
    "describe_os_error",
    "existing_file",
    "exit_status",
    "one_line",
]


class GroovewearError(Exception):
    """An error groovewear raises on purpose, already worded for the user."""

    exit_status = 1


class InputError(GroovewearError, ValueError):
    """Bad input: a one-line message naming the file, the key and what is wrong (exit 2)."""

    exit_status = 2


class ConfigError(InputError):
    """A config file, a ``--set`` value, a test-data file or a command-line option is bad."""


class DatasetError(InputError):
    """A results file, or a query or a selection on it, is bad: names the file or the key."""


class PlotError(InputError):
    """A plot that cannot be drawn from the given input."""


class OutputLocked(InputError):
    """Another process holds the output's lock."""


class RunError(GroovewearError, RuntimeError):
    """A failure at run time, already worded as one line for the user (exit 1)."""


def describe_os_error(exc: OSError) -> str:
    """``"/data/out.nc.parts/batch-000003.npz: No space left on device (ENOSPC)"``.

    The path (both for a rename), the system's message and the errno's symbolic name; an
    OSError raised without a path (a write on an open file) gives just the message.
    """
    reason = exc.strerror or str(exc) or type(exc).__name__
    if exc.errno is not None and exc.errno in errno.errorcode:
        reason += f" ({errno.errorcode[exc.errno]})"
    paths = [os.fsdecode(p) for p in (exc.filename, exc.filename2) if p is not None]
    if not paths:
        return reason
    return f"{' -> '.join(paths)}: {reason}"


def existing_file(path: str | os.PathLike[str], noun: str, expected: str | None = None) -> Path:
    """``path`` as a Path if it is a file; else ConfigError "<path>: no such <noun>" or
    "<path>: is a folder, expected a <expected or noun>"."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p}: is a folder, expected a {expected or noun}")
    if not p.is_file():
        raise ConfigError(f"{p}: no such {noun}")
    return p


def one_line(exc: BaseException, *, with_type: bool = False) -> str:
    """The error as one line: its message's first line (an OSError worded by
    :func:`describe_os_error`; ``"out of memory"`` for a MemoryError), else its type's name.
    ``with_type`` prefixes the type's name when the error is not groovewear's own (the
    ``message`` of a failed point: ``"ValueError: no ring displacement carries the load"``)."""
    if isinstance(exc, OSError) and (exc.strerror or exc.filename):
        text = describe_os_error(exc)
    elif isinstance(exc, MemoryError):
        text = "out of memory"
    else:
        lines = str(exc).strip().splitlines()
        text = lines[0] if lines else ""
    if not text:
        return type(exc).__name__
    if with_type and not isinstance(exc, GroovewearError):
        return f"{type(exc).__name__}: {text}"
    return text


def exit_status(exc: BaseException) -> int:
    """2 for bad input, 1 for anything else."""
    return getattr(exc, "exit_status", 1) if isinstance(exc, GroovewearError) else 1
