"""One writer per output: an exclusive lock on ``<output>.lock``, held for the whole run.

:func:`output_lock` takes an advisory ``fcntl.flock`` lock on a file beside the output and
writes the holder's pid into it. The operating system releases the lock when the holder's
process ends in any way (exit, exception, Ctrl-C, ``kill -9``), so a lock is never stale: the
next run takes it at once. A second writer of the same output is refused with exit 2 naming
the output and the holder's pid; it touches nothing (``--overwrite`` and ``--resume`` included).

The lock file is removed when the run ends. A writer that opened the file just before the
holder removed it would lock a file nobody else sees; it checks, after locking, that the path
still names the file it locked, and tries again if not.

``flock`` is per host on most network file systems (and a no-op on some): two runs on different
machines writing one output on a shared folder are not kept apart.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path

from groovewear.sweeps.errors import OutputLocked

__all__ = ["LOCK_SUFFIX", "lock_path_of", "output_lock"]

LOCK_SUFFIX = ".lock"


def lock_path_of(output: Path) -> Path:
    """``results/quick.nc`` -> ``results/quick.nc.lock``."""
    return output.with_name(output.name + LOCK_SUFFIX)


def _holder(fd: int) -> str:
    """The pid written in the lock file by its holder ("unknown" if it has not written it yet:
    it writes right after locking, so a few short waits suffice)."""
    for _ in range(20):
        text = os.pread(fd, 64, 0).decode(errors="replace").strip()
        if text.isdigit():
            return text
        time.sleep(0.01)
    return "unknown"


@contextlib.contextmanager
def output_lock(output: Path, command: str = "sweep") -> Iterator[Path]:
    """Hold the exclusive lock of ``output`` for the ``with`` block.

    Raises
    ------
    OutputLocked
        Another process holds it: ``"<output>: another groovewear process (pid N) is writing
        it; ..."``.
    OSError
        The lock file cannot be created (read-only file system, no permission).
    """
    path = lock_path_of(Path(output))
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = _holder(fd)
            os.close(fd)
            raise OutputLocked(
                f"{output}: another groovewear process (pid {pid}) is writing it; wait for it "
                f"to finish or stop it, then run groovewear {command} again "
                f"(lock file {path.name})"
            ) from None
        except BaseException:
            os.close(fd)
            raise
        try:
            current = os.stat(path).st_ino
        except FileNotFoundError:
            current = None
        if current == os.fstat(fd).st_ino:
            break
        os.close(fd)  # the previous holder removed the file we opened: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        try:
            path.unlink(missing_ok=True)  # while still locked: nobody else holds this file
        except OSError:
            pass
        os.close(fd)
