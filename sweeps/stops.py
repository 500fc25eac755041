"""SIGTERM and SIGINT: one clean stop for every command.

A batch scheduler stops a job with SIGTERM (SLURM's ``scancel``, a time limit), a user with
Ctrl-C (SIGINT). :func:`stop_signals` makes both raise in the main thread, SIGTERM as
:class:`Terminated` (a ``KeyboardInterrupt``), so that the same code runs for both: the sweep
keeps its finished parts, the study fails and re-enqueues its running trial, each prints how to
resume, and the command exits 130 (SIGINT) or 143 (SIGTERM), as a shell reports a process
killed by them. A second signal while the first one's stop runs is ignored, so that a second
Ctrl-C cannot cut the clean-up short (``kill -9`` still stops anything).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any


class Terminated(KeyboardInterrupt):
    """SIGTERM received (raised in the main thread by :func:`stop_signals`)."""

    signum = signal.SIGTERM


#: the arguments of the ``groovewear`` command running in this process (set by
#: :func:`groovewear.sweeps.cli.main`; empty when groovewear is called from Python)
COMMAND_ARGS: list[str] = []


def rerun_command(drop: tuple[str, ...] = (), add: tuple[str, ...] = ()) -> str | None:
    """The ``groovewear`` command line that runs this process's command again, without the
    options ``drop`` and with ``add`` (``--resume``), or None when the process is not running
    the command."""
    import shlex

    if not COMMAND_ARGS:
        return None
    args = [a for a in COMMAND_ARGS if a not in drop]
    return shlex.join(["groovewear", *args, *(a for a in add if a not in args)])


def signal_of(exc: BaseException) -> signal.Signals:
    """The signal behind an interrupt: SIGTERM for :class:`Terminated`, else SIGINT."""
    return signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT


def exit_status(exc: BaseException) -> int:
    """128 + the signal's number: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + int(signal_of(exc))


def mark_reported(exc: BaseException) -> None:
    """Note that the stop message (with its resume hint) was printed for ``exc``."""
    with contextlib.suppress(AttributeError):
        exc.groovewear_reported = True  # type: ignore[attr-defined]


def was_reported(exc: BaseException) -> bool:
    return bool(getattr(exc, "groovewear_reported", False))


#: signals received inside :func:`deferred` blocks, raised when the outermost one ends
_pending: list[int] = []
#: depth of nested :func:`deferred` blocks (main thread)
_deferring = [0]


def _stop(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A block that a stop signal does not cut: a SIGINT or SIGTERM received inside it is
    raised when it ends (for writes that must be whole, e.g. a journal record and its fsync)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _deferring[0] += 1
    try:
        yield
    finally:
        _deferring[0] -= 1
    if not _deferring[0] and _pending:
        raise _stop(_pending.pop())


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`Terminated` in the main thread for
    the duration of the block (at the end of a :func:`deferred` block, when one runs); a repeat
    of either after the first is ignored. Outside the main thread nothing is installed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stopping: list[int] = []

    def handler(signum: int, frame: Any) -> None:
        if stopping:
            return  # the first stop's clean-up is running
        stopping.append(signum)
        if _deferring[0]:
            _pending.append(signum)
            return
        raise _stop(signum)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
        _pending.clear()


@contextlib.contextmanager
def sigint_blocked() -> Iterator[None]:
    """SIGINT blocked in this thread (and in the threads and processes it starts) for the
    block: Dask's worker processes started here inherit the blocked signal, so that a Ctrl-C
    at the terminal (sent to the whole process group) reaches only groovewear, which stops the
    workers itself. A SIGINT that arrives meanwhile is delivered when the block ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
