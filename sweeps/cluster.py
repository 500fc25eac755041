"""Dask clients for sweeps and optimisation studies.

:func:`open_client` gives a :class:`dask.distributed.Client` either on a fresh
:class:`~dask.distributed.LocalCluster` of single-threaded worker processes, or connected to a
running scheduler (``--scheduler tcp://host:8786``). An address where no scheduler answers raises
:class:`sweeps.errors.ConfigError` within a few seconds instead of hanging.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

from groovewear.sweeps.errors import ConfigError, one_line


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


@contextlib.contextmanager
def open_client(scheduler: str | None, workers: int, *, quiet: bool = False) -> Iterator[object]:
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

    Yields
    ------
    dask.distributed.Client

    Raises
    ------
    ConfigError
        ``workers`` < 1, or no Dask scheduler answers at ``scheduler`` within
        :data:`CONNECT_TIMEOUT_S`.
    RunError
        The local cluster could not start (its worker processes failed to start).
    """
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler is None:
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise ConfigError(f"--workers {workers}: must be an integer >= 1")
        settings = {"distributed.nanny.pre-spawn-environ": worker_environ(), **QUIET_CLUSTER}
        try:
            with dask.config.set(settings):
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=40,  # logging.ERROR: keep worker chatter off the terminal
                )
        except (OSError, RuntimeError, TimeoutError) as exc:  # no ports, processes or memory
            from groovewear.sweeps.errors import RunError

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
                client.close()
        finally:
            cluster.close()
        return

    if not isinstance(scheduler, str) or not scheduler.strip():
        raise ConfigError(f"--scheduler {scheduler!r}: expected an address like tcp://host:8786")
    try:
        with dask.config.set(BOUNDED_LOGS):
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except Exception as exc:  # refused, timed out, bad scheme, or a non-Dask server answering
        raise ConfigError(
            f"--scheduler {scheduler}: no Dask scheduler answers there ({one_line(exc)})"
        ) from None
    try:
        _announce(client, quiet)
        yield client
    finally:
        client.close()


def _announce(client: object, quiet: bool) -> None:
    if quiet:
        return
    link = getattr(client, "dashboard_link", None)
    print(f"dask dashboard: {link or 'not available'}", file=sys.stderr)
