"""Run-time failures as one line: :class:`RunError` and the wording of operating-system errors.

Bad input raises :class:`sweeps.config.ConfigError` (exit 2). A failure at run time that the
user can act on (a full disk, a read-only file system, a path that is a folder, no permission)
raises :class:`RunError` or is an :class:`OSError`; ``groovewear`` (sweeps/cli.py ``main``, which
every command goes through) prints it as one line naming the path and the OS error and exits 1,
with the traceback only under ``groovewear --debug``.
"""

from __future__ import annotations

import errno
import os

__all__ = ["RunError", "describe_os_error"]


class RunError(RuntimeError):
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
