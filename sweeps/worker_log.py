"""Dask worker preload of a local cluster: the worker's stderr to the run's log file.

A local cluster's worker processes inherit groovewear's stderr, so whatever they print (Dask's
log lines: a heartbeat that fails while the cluster closes, a worker restarted; a traceback)
would reach the user. :func:`sweeps.cluster.open_client` names this module as the workers'
preload (``distributed.worker.preload``) with the log file in the environment variable
:data:`LOG_ENV`; :func:`dask_setup` points the worker process's file descriptor 2 at that file
(appending) and ignores SIGINT there (groovewear stops its workers itself).
"""

from __future__ import annotations

import os
import signal
from typing import Any

#: the environment variable that names the workers' log file
LOG_ENV = "GROOVEWEAR_DASK_LOG"


def dask_setup(worker: Any = None) -> None:
    """Redirect this worker process's stderr to ``$GROOVEWEAR_DASK_LOG``; ignore SIGINT."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the process's main thread
        pass
    path = os.environ.get(LOG_ENV)
    if not path:
        return
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    except OSError:
        return  # the folder is gone (the run has ended): keep the inherited stderr
    os.dup2(fd, 2)
    os.close(fd)
