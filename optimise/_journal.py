"""The journal file storage of a study, safe against kills during a write.

Optuna's :class:`~optuna.storages.journal.JournalFileBackend` appends one JSON record per line
under a lock file that it creates and deletes (``<journal>.lock``). Two things go wrong when a
process is killed (kill -9, out of memory, a node lost) in the middle of an append:

- the lock file stays behind, and every later writer waits for Optuna's 30 s grace period;
- the last line is cut. Optuna skips a cut last line on reading, but the next append lands
  right after it, gluing the fragment to a new record: the line is no longer JSON and every
  later read of the journal fails with ``JSONDecodeError``, so the study is lost.

:class:`SafeJournalBackend` fixes both. Appends are serialised by an ``fcntl.flock`` on
``<journal>.write-lock``: the operating system releases it when its holder dies, so there is
never a stale lock to wait for (a ``<journal>.lock`` left by Optuna's own lock, from an older
groovewear or another Optuna program, is deleted at once). Under that lock no write is in flight,
so a last line without its newline is a torn record of a dead writer: :func:`check_journal`
(when a storage is opened, before anything is written) and every append cut it off, keeping the
cut bytes in ``<journal>.torn-<offset>`` and warning with their count. Any prefix of a journal is
a consistent study (Optuna replays the records in order), so the study resumes with every record
written before the cut. A damaged record with complete records after it (a file edited or
damaged otherwise) cannot be cut off without losing them: it is refused (exit 2) with the fix;
so is a tail that a kill cannot leave (more than one bad line, or one that does not start like a
journal record: a file that is not a journal).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from optuna.storages.journal import JournalFileBackend

from groovewear.optimise._optuna import BaseJournalFileLock
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.stops import deferred

#: suffix of the flock file that serialises the writers of a journal
WRITE_LOCK_SUFFIX = ".write-lock"
#: suffix of Optuna's own lock file (a symlink or a file), stale when groovewear holds its lock
OPTUNA_LOCK_SUFFIX = ".lock"
#: suffix (plus the byte offset of the cut) of the copy of a torn last record
TORN_SUFFIX = ".torn-"
#: how every record of an Optuna journal starts (JournalStorage writes op_code first)
RECORD_START = b'{"op_code":'


def warn(text: str) -> None:
    """One warning line on stderr (the command's, or a Dask worker's log)."""
    print(f"groovewear optimise: warning: {text}", file=sys.stderr, flush=True)


class FlockJournalLock(BaseJournalFileLock):
    """The journal's write lock: ``flock`` on ``<journal>.write-lock``, released by the OS when
    the holding process dies. Each acquisition opens its own file description, so threads of one
    process exclude each other too. Picklable (holds only the path between uses)."""

    def __init__(self, journal: str) -> None:
        self.path = journal + WRITE_LOCK_SUFFIX
        self._fd: int | None = None

    def acquire(self) -> bool:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError as exc:  # a file system without locks (ENOLCK): name the file
            os.close(fd)
            raise OSError(exc.errno, exc.strerror, self.path) from exc
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return True

    def release(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)  # closing the only descriptor releases the flock

    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path, "_fd": None}


@contextlib.contextmanager
def write_locked(journal: str) -> Iterator[None]:
    lock = FlockJournalLock(journal)
    lock.acquire()
    try:
        yield
    finally:
        lock.release()


@dataclass(frozen=True)
class JournalState:
    """What :func:`scan` found.

    Attributes
    ----------
    records : complete records before the first damaged one [-]
    good_bytes : length of those records, newlines included [B]
    size : the file's size [B]
    damaged_line : 1-based line number of the first damaged record (None: none)
    records_after : complete records after the damaged one [-]
    """

    records: int
    good_bytes: int
    size: int
    damaged_line: int | None
    records_after: int

    @property
    def torn_bytes(self) -> int:
        return self.size - self.good_bytes


def _is_record(line: bytes) -> bool:
    try:
        record = json.loads(line)
    except ValueError:  # JSONDecodeError and UnicodeDecodeError
        return False
    return isinstance(record, dict) and "op_code" in record


def scan(data: bytes) -> JournalState:
    """Find the complete records of a journal's bytes and the first damaged one."""
    lines = data.split(b"\n")
    tail = lines.pop()  # the bytes after the last newline: b"" when the file ends with one
    records = good = 0
    damaged: int | None = None
    after = 0
    offset = 0
    for number, line in enumerate(lines, start=1):
        ok = _is_record(line)
        if damaged is None:
            if ok:
                records += 1
                good = offset + len(line) + 1
            else:
                damaged = number
        elif ok:
            after += 1
        offset += len(line) + 1
    if damaged is None and tail:
        damaged = len(lines) + 1
    return JournalState(records, good, len(data), damaged, after)


def _cut(journal: str, state: JournalState, data: bytes | None = None) -> None:
    """Truncate a journal to its complete records, keeping the cut bytes beside it (under the
    write lock)."""
    backup = f"{journal}{TORN_SUFFIX}{state.good_bytes}"
    if data is None:
        with open(journal, "rb") as fh:
            fh.seek(state.good_bytes)
            torn = fh.read()
    else:
        torn = data[state.good_bytes :]
    saved = f"saved to {backup}"
    try:
        with open(backup, "wb") as fh:
            fh.write(torn)
    except OSError as exc:  # the copy is a courtesy: the repair must not depend on it
        saved = f"not saved ({exc.strerror})"
    os.truncate(journal, state.good_bytes)
    warn(
        f"journal {journal}: dropped its last {state.torn_bytes} bytes, a record cut by a kill "
        f"or a full disk during a write ({saved}); the study resumes from its {state.records} "
        "complete records"
    )


def check_journal(journal: str) -> JournalState | None:
    """Before a journal is used: repair a torn last record, refuse a damaged record that complete
    records follow, and delete a stale Optuna lock file. None when the file does not exist.

    Raises
    ------
    ConfigError
        A damaged record with complete records after it (exit 2, with the fix), or a file whose
        end is not what a cut write leaves (not a journal: it is never cut).
    OSError
        The journal or its lock file cannot be read or created.
    """
    if not os.path.lexists(journal):
        return None
    with write_locked(journal):
        data = Path(journal).read_bytes()
        state = scan(data)
        if state.damaged_line is not None and state.records_after:
            keep = state.damaged_line - 1
            raise ConfigError(
                f"journal {journal}: line {state.damaged_line} is not a journal record and "
                f"{state.records_after} complete records follow it, so cutting it off would lose "
                f"them; restore the file from a backup, or keep the {keep} records before it "
                f"(`head -n {keep} {journal} > {journal}.fixed`) and rerun with "
                f"--storage {journal}.fixed"
            )
        if state.torn_bytes:
            torn = data[state.good_bytes :]
            # a kill tears one record, the last (an older groovewear may have glued one more
            # record to it on the same line); anything else is not a torn journal: refuse it
            # rather than cut a file that is not a journal at all
            if torn.count(b"\n") > 1 or not torn.startswith(RECORD_START):
                raise ConfigError(
                    f"journal {journal}: is not an Optuna journal from line "
                    f"{state.damaged_line} on ({state.torn_bytes} bytes that are not journal "
                    "records, more than a write cut by a kill leaves); give the study's journal "
                    "(--storage) or restore this one from a backup"
                )
            _cut(journal, state, data)
        stale = journal + OPTUNA_LOCK_SUFFIX
        if os.path.lexists(stale):
            os.unlink(stale)
            warn(
                f"deleted {stale}, a journal lock left by a process killed during a write "
                f"(groovewear locks journal writes with {journal}{WRITE_LOCK_SUFFIX}, which the "
                "system releases when its holder dies)"
            )
    return state


class SafeJournalBackend(JournalFileBackend):
    """A :class:`JournalFileBackend` with an flock write lock, that checks the journal when it is
    opened and heals a torn last record of a dead writer before every append; an append that
    fails (a full disk) is cut off again, so the file never ends in a partial record."""

    def __init__(self, file_path: str) -> None:
        check_journal(file_path)
        super().__init__(file_path, lock_obj=FlockJournalLock(file_path))

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        text = "\n".join(json.dumps(log, separators=(",", ":")) for log in logs) + "\n"
        payload = text.encode("utf-8")
        # a Ctrl-C or SIGTERM waits for the record and its fsync (sweeps.stops.deferred):
        # raised between them, it would cut a complete record off again
        with deferred(), write_locked(self._file_path):
            fd = os.open(self._file_path, os.O_RDWR | os.O_APPEND)
            try:
                size = os.fstat(fd).st_size
                if size and os.pread(fd, 1, size - 1) != b"\n":
                    # a writer died in the middle of its append: cut only its partial line
                    data = Path(self._file_path).read_bytes()
                    good = data.rfind(b"\n") + 1
                    lines = data.count(b"\n")
                    _cut(self._file_path, JournalState(lines, good, len(data), lines + 1, 0), data)
                    size = good
                try:
                    view = memoryview(payload)
                    while view:
                        view = view[os.write(fd, view) :]
                    os.fsync(fd)
                except BaseException as exc:
                    with contextlib.suppress(OSError):
                        os.ftruncate(fd, size)  # never leave a partial record (a full disk)
                    if isinstance(exc, OSError) and exc.filename is None:
                        raise OSError(exc.errno, exc.strerror, self._file_path) from exc
                    raise
            finally:
                os.close(fd)
