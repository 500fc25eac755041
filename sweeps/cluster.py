"""Dask clients for sweeps and optimisation studies.

:func:`open_client` gives a :class:`dask.distributed.Client` either on a fresh
:class:`~dask.distributed.LocalCluster` of single-threaded worker processes, or connected to a
running scheduler (``--scheduler tcp://host:8786``). An address where no scheduler answers raises
:class:`sweeps.errors.ConfigError` within a few seconds instead of hanging, and a scheduler
without workers is waited for ``wait_timeout`` seconds (``--wait-timeout``) until
``wait_workers`` (``--wait-workers``) have joined, then refused in one line (exit 1).

With ``log_file``, Dask's own log lines (the client's, the scheduler's and nannies' of a local
cluster in this process, and every local worker process's stderr, through the preload
:mod:`sweeps.worker_log`) go to that file instead of the user's stderr: nothing Dask prints
while a run's cluster starts, stops or closes after Ctrl-C reaches the terminal. Without it
(``--debug``) they go to stderr, errors only, as Dask prints them.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from groovewear.sweeps.errors import ConfigError, RunError, one_line
from groovewear.sweeps.stops import deferred, sigint_blocked


def worker_environ() -> dict[str, object]:
    """Dask's environment for new worker processes without its MALLOC_TRIM_THRESHOLD_.

    Dask sets MALLOC_TRIM_THRESHOLD_=65536 in every worker to give memory back to the system
    sooner. Setting it also switches off glibc's dynamic mmap threshold, so every array of more
    than 128 KiB is mapped and unmapped afresh: the wear model, which makes many such temporary
    arrays, then runs 1.5 times slower (benchmarks/bench_sweep.py). The one-thread settings for
    the numeric libraries are kept.
    """
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    return environ


#: Dask settings of the client and of a local cluster: Dask's debugging logs keep the last
#: ``low-level-log-length`` (default 1000) messages of every connection, the scheduler's
#: transitions and every worker's stimuli. The compute-task messages among them hold the
#: batches' task specs, so with the default the memory of the client, of the scheduler and of
#: the workers grew with the number of batches, up to 1000 per connection
#: (benchmarks/bench_memory.py). 50 keeps it bounded and small.
BOUNDED_LOGS = {"distributed.admin.low-level-log-length": 50}

#: Dask settings of a local cluster (scheduler, nannies and workers): the background work of an
#: idle 2-worker cluster drops from about a quarter of one core to a few percent, which on a
#: 2-core machine is CPU the workers get back (benchmarks/bench_sweep.py "idle CPU"). The
#: statistical profiler samples every worker thread's stack every 10 ms (it feeds only the
#: dashboard's profile page); the event-loop tick, the system and memory monitors run several
#: times a second in every process; work stealing is not needed since the engine submits at most
#: two batches per worker and the scheduler queues the rest.
QUIET_CLUSTER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.scheduler.work-stealing": False,
    **BOUNDED_LOGS,
}


#: seconds to wait for a remote scheduler to answer before giving up
CONNECT_TIMEOUT_S = 3.0
#: workers a run waits for at a scheduler address (``--wait-workers``)
WAIT_WORKERS = 1
#: seconds a run waits for them (``--wait-timeout``)
WAIT_TIMEOUT_S = 600.0
#: the loggers whose lines go to the log file: Dask's and those of the libraries it runs on
DASK_LOGGERS = ("distributed", "tornado", "bokeh", "asyncio")


@contextlib.contextmanager
def open_client(
    scheduler: str | None,
    workers: int,
    *,
    quiet: bool = False,
    log_file: Path | None = None,
    wait_workers: int = WAIT_WORKERS,
    wait_timeout: float = WAIT_TIMEOUT_S,
) -> Iterator[object]:
    """Open a Dask client for the duration of a ``with`` block.

    Parameters
    ----------
    scheduler
        Address of a running Dask scheduler (``"tcp://127.0.0.1:8786"``), or None for a local
        cluster started (and shut down) here.
    workers
        Number of single-threaded worker processes of the local cluster [-]; ignored when
        ``scheduler`` is given.
    quiet
        Do not print the dashboard address.
    log_file
        Where Dask's log lines go (appended); None: stderr, errors only.
    wait_workers, wait_timeout
        With ``scheduler``: wait up to ``wait_timeout`` seconds [s] until at least
        ``wait_workers`` workers [-] have joined (0: do not wait).

    Yields
    ------
    dask.distributed.Client

    Raises
    ------
    ConfigError
        ``workers`` < 1, or no Dask scheduler answers at ``scheduler`` within
        :data:`CONNECT_TIMEOUT_S`; ``wait_workers`` or ``wait_timeout`` negative.
    RunError
        The local cluster could not start (its worker processes failed to start), or fewer
        than ``wait_workers`` workers joined the scheduler within ``wait_timeout``.
    """
    if log_file is None:
        yield from _open_client(scheduler, workers, quiet, None, wait_workers, wait_timeout)
        return
    with _logs_to(Path(log_file)):
        yield from _open_client(scheduler, workers, quiet, log_file, wait_workers, wait_timeout)


def _open_client(
    scheduler: str | None,
    workers: int,
    quiet: bool,
    log_file: Path | None,
    wait_workers: int,
    wait_timeout: float,
) -> Iterator[object]:
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ConfigError(f"--workers {workers}: must be an integer >= 1")
        environ = worker_environ()
        settings: dict[str, object] = {**QUIET_CLUSTER}
        if log_file is not None:
            from groovewear.sweeps.worker_log import LOG_ENV

            environ[LOG_ENV] = str(Path(log_file).resolve())
            preload = list(dask.config.get("distributed.worker.preload", []) or [])
            settings["distributed.worker.preload"] = [*preload, "groovewear.sweeps.worker_log"]
        settings["distributed.nanny.pre-spawn-environ"] = environ
        try:
            # the workers (started by threads made here) inherit the blocked SIGINT
            with dask.config.set(settings), sigint_blocked():
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    # keep worker chatter off the terminal: errors only, or warnings to the file
                    silence_logs=logging.ERROR if log_file is None else logging.WARNING,
                )
        except (OSError, RuntimeError, TimeoutError) as exc:  # no ports, processes or memory
            cause = exc.__cause__ or exc.__context__
            detail = one_line(exc) + (f": {one_line(cause)}" if cause is not None else "")
            raise RunError(
                f"could not start a local Dask cluster of {workers} worker processes ({detail})"
            ) from exc
        try:
            with dask.config.set(BOUNDED_LOGS):
                client = Client(cluster)
            try:
                _announce(client, quiet)
                yield client
            finally:
                # a stop signal that comes while the cluster closes is raised once it has
                # closed: cut short, the close went on in Dask's thread after the logs were
                # given back to stderr ("distributed.nanny - INFO - Nanny at ... closed.")
                with deferred():
                    client.close()
        finally:
            with deferred():
                cluster.close()
        return

    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ConfigError(f"--scheduler {scheduler!r}: expected an address like tcp://host:8786")
    try:
        with dask.config.set(BOUNDED_LOGS):
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except Exception as exc:  # refused, timed out, bad scheme, or a non-Dask server answering
        from groovewear.sweeps.config import mask_secrets

        shown = mask_secrets(scheduler, [scheduler])  # credentials in no message
        raise ConfigError(
            f"--scheduler {shown}: no Dask scheduler answers there "
            f"({mask_secrets(one_line(exc), [scheduler])})"
        ) from None
    try:
        _announce(client, quiet)
        wait_for_workers(client, scheduler, wait_workers, wait_timeout)
        yield client
    finally:
        client.close()


def wait_for_workers(client: object, scheduler: str, n: int, timeout: float) -> None:
    """Wait until ``n`` workers have joined the scheduler, at most ``timeout`` seconds.

    Raises
    ------
    ConfigError
        ``n`` or ``timeout`` negative.
    RunError
        Fewer than ``n`` workers after ``timeout`` seconds.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ConfigError(f"--wait-workers {n}: must be an integer >= 0")
    if not timeout >= 0:
        raise ConfigError(f"--wait-timeout {timeout}: must be a number of seconds >= 0")
    from groovewear.sweeps.config import mask_secrets

    scheduler = mask_secrets(scheduler, [scheduler])  # only for the messages below
    have = _n_workers(client)
    if have >= n:
        return
    print(
        f"waiting for {n - have} more Dask worker(s) at {scheduler} (up to {timeout:g} s; "
        "--wait-workers N, --wait-timeout S)",
        file=sys.stderr,
        flush=True,
    )
    # a loop of short sleeps rather than client.wait_for_workers, which waits in 10 s steps
    # that a Ctrl-C received by one of Dask's threads does not cut
    deadline = time.monotonic() + timeout
    while have < n and time.monotonic() < deadline:
        time.sleep(min(0.25, max(0.0, deadline - time.monotonic())))
        have = _n_workers(client)
    if have < n:
        raise RunError(
            f"--scheduler {scheduler}: {have} of {n} Dask worker(s) joined within "
            f"{timeout:g} s; start workers for it (dask worker {scheduler}), or wait longer "
            "(--wait-timeout S) or for fewer (--wait-workers N)"
        ) from None


def _n_workers(client: object) -> int:
    """The workers the client's scheduler has now."""
    return len(client.nthreads())  # type: ignore[attr-defined]  (scheduler_info truncates)


@contextlib.contextmanager
def _logs_to(path: Path) -> Iterator[None]:
    """Every handler of Dask's loggers in this process (:data:`DASK_LOGGERS` and the loggers
    under them that Dask gives their own handlers, e.g. ``distributed.client``) that writes to
    a stream is replaced by one that writes to ``path``, for the block."""
    import distributed  # noqa: F401  (its import installs the handlers replaced here)

    handler = logging.FileHandler(path, encoding="utf-8")
    handler.setFormatter(
        logging.Formatter("%(asctime)s %(process)d %(name)s %(levelname)s: %(message)s")
    )
    names = {
        name
        for name in logging.Logger.manager.loggerDict
        if any(name == top or name.startswith(top + ".") for top in DASK_LOGGERS)
    }
    saved = []
    for name in sorted(names | set(DASK_LOGGERS)):
        logger = logging.getLogger(name)
        streams = [h for h in logger.handlers if type(h) is logging.StreamHandler]
        if name not in DASK_LOGGERS and not streams:
            continue
        saved.append((logger, logger.handlers[:], logger.propagate))
        logger.handlers = [h for h in logger.handlers if h not in streams] + [handler]
        logger.propagate = False
    try:
        yield
    finally:
        for logger, handlers, propagate in saved:
            logger.handlers = handlers
            logger.propagate = propagate
        handler.close()


def _announce(client: object, quiet: bool) -> None:
    if quiet:
        return
    link = getattr(client, "dashboard_link", None)
    print(f"dask dashboard: {link or 'not available'}", file=sys.stderr)
