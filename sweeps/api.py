"""The notebook API: run a sweep or a study from Python and get the dataset back (docs/api.md).

::

    import groovewear
    ds = groovewear.run_sweep("configs/quick.toml")            # an xarray.Dataset
    best = groovewear.argmin(ds, "wear_mass_mg", over="span_deg")
    report = groovewear.run_optimisation("configs/optimise-groove.toml", n_trials=50)
    trials = groovewear.open_results(report.paths["netcdf"])    # dimension ``trial``

:func:`run_sweep` is what ``groovewear sweep`` does, with the same precedence (the output:
``output=`` > ``[output] path`` > ``results/<config stem>.nc``; the workers: ``workers=`` >
``[execution] workers`` > 2; the scheduler: ``client=`` > ``[execution] scheduler`` > a local
cluster) and the same file, returned as a Dataset. :func:`run_optimisation`,
:func:`open_results`, :func:`open_many`, :func:`select`, :func:`argmin` and :func:`report` (the
HTML report, ``groovewear report``) are re-exported from :mod:`groovewear.optimise`,
:mod:`groovewear.sweeps.query` and :mod:`groovewear.sweeps.report`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import xarray as xr

from groovewear.optimise import Report, run_optimisation
from groovewear.sweeps.config import Config, get_path, load_config, parse_override, set_path
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.query import argmin, open_many, open_results, select
from groovewear.sweeps.report import report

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

#: local worker processes of a sweep without ``workers=`` or [execution] workers
DEFAULT_WORKERS = 2


def sweep_output(config: Config, output: str | Path | None = None) -> Path:
    """Where :func:`run_sweep` writes: ``output``, else the config's ``[output] path``, else
    ``results/<config file stem>.nc`` (``results/sweep.nc`` for a config not read from a
    file), relative to the working directory as for the command."""
    if output is not None:
        return Path(output)
    configured = get_path(config, "output.path")
    if configured:
        return Path(configured)
    source = config.source
    stem = Path(source).stem if source and not source.startswith("<") else "sweep"
    return Path("results") / f"{stem}.nc"


def _config(config: str | Path | Config | dict[str, Any], overrides: Sequence[str]) -> Config:
    if isinstance(config, (str, Path)):
        return load_config(config, list(overrides))
    if isinstance(config, Config):
        if not overrides:
            return config
        raw: dict[str, Any] = dict(config)
        source = config.source
    elif isinstance(config, dict):
        raw, source = dict(config), "<config>"
    else:
        raise ConfigError(
            f"config: expected a TOML file's path, a Config or a dict, not {type(config).__name__}"
        )
    for text in overrides:
        key, value = parse_override(text)
        raw = set_path(raw, key, value)
    return Config.from_raw(raw, source)


def run_sweep(
    config: str | Path | Config | dict[str, Any],
    *,
    client: Any = None,
    output: str | Path | None = None,
    overrides: Sequence[str] = (),
    resume: bool = False,
    overwrite: bool = False,
    workers: int | None = None,
    batch_size: int | None = None,
    load: bool = True,
    echo: Callable[[str], None] | None = print,
    progress: bool = True,
) -> xr.Dataset:
    """Run a config's [sweep], write its results file, and return the dataset.

    Parameters
    ----------
    config : a TOML file's path, a :class:`~groovewear.sweeps.config.Config` (from
        :func:`~groovewear.sweeps.config.load_config`) or a dict of its tables
    client : an open ``dask.distributed.Client`` to run the batches on (a LocalCluster's, a
        dask-jobqueue cluster's, any scheduler's: docs/clusters.md); used as it is and left
        open. None: ``[execution] scheduler`` if set, else a local cluster of ``workers``
        processes started and stopped here.
    output : the file to write (default: see :func:`sweep_output`; the default ``results/``
        folder is made when missing, a folder you name must exist)
    overrides : ``"PATH=VALUE"`` texts, as ``--set`` (``"groove.span_deg=30"``)
    resume, overwrite : finish an interrupted sweep / replace an existing file, as ``--resume``
        and ``--overwrite`` (without either an existing file is refused)
    workers : local worker processes [-] (default ``[execution] workers``, else 2); ignored
        with ``client`` or a scheduler
    batch_size : points per batch [-] (default ``[execution] batch_size``, else chosen)
    load : return the values in memory, the file closed (default); False: opened lazily
        (:func:`open_results`), for a file larger than memory; close it when done
    echo : where the one-line summary is printed (None: nowhere)
    progress : show the progress: ``tqdm.auto``'s bar in a notebook, a tqdm bar when stderr is
        a terminal, else a line on stderr every 5 % or 60 s (:mod:`groovewear.sweeps.progress`)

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
    from groovewear.sweeps.engine import plan_sweep
    from groovewear.sweeps.engine import run_sweep as run_plan

    cfg = _config(config, overrides)
    out = sweep_output(cfg, output)
    if output is None and not get_path(cfg, "output.path") and not out.parent.exists():
        out.parent.mkdir(parents=True)  # the default results/ folder, as the command's
    if batch_size is None:
        batch_size = get_path(cfg, "execution.batch_size", 0)
    if batch_size < 0:
        raise ConfigError(f"batch_size {batch_size}: must be >= 0 (0: chosen)")
    label = "output" if output is not None else f"{cfg.source}: output.path ="
    plan = plan_sweep(cfg, cfg.source)
    report = run_plan(
        plan,
        out,
        workers=get_path(cfg, "execution.workers", DEFAULT_WORKERS) if workers is None else workers,
        scheduler=None if client is not None else get_path(cfg, "execution.scheduler"),
        resume=resume,
        overwrite=overwrite,
        batch_size=batch_size,
        client=client,
        title=f"groovewear sweep of {Path(cfg.source).name}",
        progress=progress,
        output_label=label,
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
