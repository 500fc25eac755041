"""The notebook API: run a sweep or a study from Python and get the dataset back (docs/api.md).

::

    import groovewear
    ds = groovewear.run_sweep("configs/quick.toml")            # an xarray.Dataset
    best = groovewear.argmin(ds, "wear_mass_mg", over="span_deg")
    report = groovewear.run_optimisation("configs/optimise-groove.toml", n_trials=50)
    trials = groovewear.open_results(report.paths["netcdf"])    # dimension ``trial``

:func:`run_sweep` is what ``groovewear sweep`` does, through the same path
(:func:`groovewear.sweeps.runner.execute_sweep`: the same precedence, bounds and output rule;
the output: ``output=`` > ``[output] path`` > ``results/<config stem>.nc``; the workers:
``workers=`` > ``[execution] workers`` > 2; the scheduler: ``client=`` or ``scheduler=`` >
``[execution] scheduler`` > a local cluster) and the same file, returned as a Dataset. :func:`run_optimisation`,
:func:`open_results`, :func:`open_many`, :func:`select`, :func:`argmin` and :func:`report` (the
HTML report, ``groovewear report``) are re-exported from :mod:`groovewear.optimise`,
:mod:`groovewear.sweeps.query` and :mod:`groovewear.sweeps.report`, :func:`sweep_output` from
:mod:`groovewear.sweeps.runner`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import xarray as xr

from groovewear.optimise import Report, run_optimisation
from groovewear.sweeps.cluster import WAIT_TIMEOUT_S, WAIT_WORKERS
from groovewear.sweeps.config import Config
from groovewear.sweeps.query import argmin, open_many, open_results, select
from groovewear.sweeps.report import report
from groovewear.sweeps.runner import execute_sweep, sweep_output

__all__ = [
    "Report",
    "argmin",
    "open_many",
    "open_results",
    "report",
    "run_optimisation",
    "run_sweep",
    "select",
    "sweep_output",
]


def run_sweep(
    config: str | Path | Config | dict[str, Any],
    *,
    client: Any = None,
    scheduler: str | None = None,
    output: str | Path | None = None,
    overrides: Sequence[str] = (),
    resume: bool = False,
    overwrite: bool = False,
    workers: int | None = None,
    batch_size: int | None = None,
    load: bool = True,
    echo: Callable[[str], None] | None = print,
    progress: bool = True,
    dask_log: bool = True,
    wait_workers: int = WAIT_WORKERS,
    wait_timeout: float = WAIT_TIMEOUT_S,
) -> xr.Dataset:
    """Run a config's [sweep], write its results file, and return the dataset.

    Parameters
    ----------
    config : a TOML file's path, a :class:`~groovewear.sweeps.config.Config` (from
        :func:`~groovewear.sweeps.config.load_config`) or a dict of its tables
    client : an open ``dask.distributed.Client`` to run the batches on (a LocalCluster's, a
        dask-jobqueue cluster's, any scheduler's: docs/clusters.md); used as it is and left
        open. None: ``scheduler``, else ``[execution] scheduler`` if set, else a local
        cluster of ``workers`` processes started and stopped here.
    scheduler : address of a running Dask scheduler (``tcp://host:8786``), as
        ``--scheduler``; not with ``client``
    output : the file to write (default: see :func:`sweep_output`; the default ``results/``
        folder is made when missing, a folder you name must exist)
    overrides : ``"PATH=VALUE"`` texts, as ``--set`` (``"groove.span_deg=30"``)
    resume, overwrite : finish an interrupted sweep / replace an existing file, as ``--resume``
        and ``--overwrite`` (without either an existing file is refused)
    workers : local worker processes [-], 1 to 512 (default ``[execution] workers``, else 2);
        ignored with ``client`` or a scheduler
    batch_size : points per batch [-] (default ``[execution] batch_size``, else chosen)
    load : return the values in memory, the file closed (default); False: opened lazily
        (:func:`open_results`), for a file larger than memory; close it when done
    echo : where the one-line summary is printed (None: nowhere)
    progress : show the progress: ``tqdm.auto``'s bar in a notebook, a tqdm bar when stderr is
        a terminal, else a line on stderr every 5 % or 60 s (:mod:`groovewear.sweeps.progress`)
    dask_log : Dask's log lines of a cluster opened here go to ``<output>.parts/dask.log``;
        False: to stderr (``--debug``)
    wait_workers, wait_timeout : with a scheduler, start once ``wait_workers`` workers [-]
        have joined it, and give up after ``wait_timeout`` seconds [s]
        (:func:`groovewear.sweeps.cluster.open_client`)

    Returns
    -------
    xarray.Dataset
        The results file's dataset (its path in ``ds.encoding["source"]``).

    Raises
    ------
    ConfigError
        Bad config, option or output (the key or option named; exit 2 for the command).
    RunError
        A failure while computing or writing (the parts written stay for a resume).
    """
    report, out = execute_sweep(
        config,
        client=client,
        scheduler=scheduler,
        output=output,
        overrides=overrides,
        resume=resume,
        overwrite=overwrite,
        workers=workers,
        batch_size=batch_size,
        progress=progress,
        dask_log=dask_log,
        wait_workers=wait_workers,
        wait_timeout=wait_timeout,
    )
    if echo is not None:
        echo(report.summary())
    ds = open_results(out)
    if not load:
        return ds
    with ds:
        loaded = ds.load()
    loaded.encoding["source"] = str(out)
    return loaded
