"""The one path from a config to a written sweep, which :func:`groovewear.run_sweep` and
``groovewear sweep`` both take (:func:`execute_sweep`): the config loaded (``--set`` applied),
the output (``output=`` / ``--output`` > ``[output] path`` > ``results/<config stem>.nc``, the
default ``results/`` folder made when missing, never the config itself:
:mod:`sweeps.outputs_guard`), the workers (> ``[execution] workers`` > 2, at most
:data:`MAX_WORKERS`), the scheduler (> ``[execution] scheduler`` > a local cluster) and the
batch size (> ``[execution] batch_size`` > chosen), then the engine's plan and run. Each default
and bound is here once; the messages name the keywords or the options (:data:`API_NAMES`,
:data:`CLI_NAMES`).

Light to import (the command imports it; the engine is imported when a sweep runs).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from groovewear.sweeps.cluster import WAIT_TIMEOUT_S, WAIT_WORKERS
from groovewear.sweeps.config import Config, get_path, load_config, with_overrides
from groovewear.sweeps.errors import ConfigError

if TYPE_CHECKING:
    from groovewear.sweeps.engine import SweepReport

__all__ = [
    "API_NAMES",
    "CLI_NAMES",
    "DEFAULT_WORKERS",
    "MAX_WORKERS",
    "check_arguments",
    "execute_sweep",
    "sweep_output",
]

#: local worker processes of a sweep without ``workers=`` or [execution] workers
DEFAULT_WORKERS = 2
#: most local worker processes (as [execution] workers)
MAX_WORKERS = 512

#: how the arguments are named in messages: :func:`run_sweep`'s keywords, ...
API_NAMES = {
    "output": "output",
    "workers": "workers",
    "batch_size": "batch_size",
    "scheduler": "scheduler",
    "wait_workers": "wait_workers",
    "wait_timeout": "wait_timeout",
    "resume": "resume",
    "overwrite": "overwrite",
    "client": "client",
    "overrides": "overrides",
}
#: ... and ``groovewear sweep``'s options (the command calls :func:`execute_sweep` with these)
CLI_NAMES = {
    "output": "--output",
    "workers": "--workers",
    "batch_size": "--batch-size",
    "scheduler": "--scheduler",
    "wait_workers": "--wait-workers",
    "wait_timeout": "--wait-timeout",
    "resume": "--resume",
    "overwrite": "--overwrite",
    "client": "client",
    "overrides": "--set",
}


def _shown(value: object) -> str:
    """A value as a message shows it: numbers as written, anything else (``'2'``) as its repr."""
    return str(value) if isinstance(value, (int, float)) else repr(value)


def _is_integer(value: object) -> bool:
    """An int that is not a bool (``workers=True`` is no worker count)."""
    return isinstance(value, int) and not isinstance(value, bool)


def check_arguments(
    names: dict[str, str],
    *,
    workers: object = None,
    batch_size: object = None,
    scheduler: object = None,
    output: object = None,
    wait_workers: object = 0,
    wait_timeout: object = 0.0,
    resume: object = False,
    overwrite: object = False,
    client: object = None,
    overrides: object = (),
) -> None:
    """Refuse, before the config is read or any process starts, an argument of the wrong type or
    out of its bounds (``workers="2"``, ``workers=True``, ``batch_size=1.5``,
    ``wait_timeout=-1``), in one line naming the keyword or the option (``names``).

    Raises
    ------
    ConfigError
        ``"workers '2': must be an integer between 1 and 512"``.
    """
    if workers is not None and not (_is_integer(workers) and 1 <= workers <= MAX_WORKERS):
        raise ConfigError(
            f"{names['workers']} {_shown(workers)}: must be an integer between 1 and {MAX_WORKERS}"
        )
    if batch_size is not None and not (_is_integer(batch_size) and batch_size >= 0):
        raise ConfigError(
            f"{names['batch_size']} {_shown(batch_size)}: must be an integer >= 0 (0: chosen)"
            if not _is_integer(batch_size)
            else f"{names['batch_size']} {batch_size}: must be >= 0 (0: chosen)"
        )
    if scheduler is not None and not isinstance(scheduler, str):
        raise ConfigError(
            f"{names['scheduler']} {_shown(scheduler)}: expected an address like tcp://host:8786"
        )
    if output is not None and not isinstance(output, (str, os.PathLike)):
        raise ConfigError(f"{names['output']} {_shown(output)}: expected a file name or a Path")
    if resume and overwrite:
        raise ConfigError(f"{names['resume']} and {names['overwrite']}: choose one")
    if isinstance(overrides, (str, bytes)) or not isinstance(overrides, Sequence):
        raise ConfigError(
            f"{names['overrides']} {_shown(overrides)}: expected a list of PATH=VALUE texts, "
            'e.g. ["groove.span_deg=30"]'
        )
    if client is not None and scheduler is not None:
        raise ConfigError("client and scheduler: give one (the client is already connected)")
    if client is not None:
        from distributed import Client  # the caller has imported it to make the client

        if not isinstance(client, Client):
            raise ConfigError(
                f"{names['client']}: expected a dask.distributed.Client, not "
                f"{type(client).__name__}"
            )
    if not (_is_integer(wait_workers) and wait_workers >= 0):
        raise ConfigError(
            f"{names['wait_workers']} {_shown(wait_workers)}: must be an integer >= 0"
        )
    if not (
        isinstance(wait_timeout, (int, float))
        and not isinstance(wait_timeout, bool)
        and wait_timeout >= 0  # nan is not; inf waits as long as it takes
    ):
        raise ConfigError(
            f"{names['wait_timeout']} {_shown(wait_timeout)}: must be a number of seconds >= 0"
        )


def sweep_output(config: Config, output: str | Path | None = None) -> Path:
    """Where :func:`groovewear.run_sweep` writes: ``output``, else the config's ``[output] path``, else
    ``results/<config file stem>.nc`` (``results/sweep.nc`` for a config not read from a
    file), relative to the working directory as for the command."""
    return _output_and_label(config, output, API_NAMES)[0]


def _output_and_label(
    config: Config, output: str | Path | None, names: dict[str, str]
) -> tuple[Path, str, bool]:
    """The output path, where it came from for messages (the output option ``--output``,
    ``<config>: output.path =``, or ``output`` for the default) and whether it is the default
    ``results/<config stem>.nc``."""
    if output is not None and str(output) != "":
        return Path(_file_name(output, names["output"])), names["output"], False
    configured = get_path(config, "output.path")
    if configured:
        label = f"{config.source}: output.path ="
        return Path(_file_name(configured, label)), label, False
    source = config.source
    stem = Path(source).stem if source and not source.startswith("<") else "sweep"
    return Path("results") / f"{stem}.nc", "output", True


def _file_name(output: str | os.PathLike[str], label: str) -> str | os.PathLike[str]:
    """``output`` unless it is written as a folder (``results/``: ``Path`` drops the slash, and
    the sweep would be written as a file of the folder's name)."""
    text = os.fspath(output)
    if isinstance(text, str) and text.endswith(("/", os.sep)):
        raise ConfigError(
            f"{label} {text}: ends in '/', a folder; give a file name "
            f"({text}sweep.nc, or {text}sweep.zarr for a Zarr store)"
        )
    return output


def _config(config: str | Path | Config | dict[str, Any], overrides: Sequence[str]) -> Config:
    if isinstance(config, (str, Path)):
        return load_config(config, list(overrides))
    if isinstance(config, Config):
        return with_overrides(config, overrides, config.source) if overrides else config
    if isinstance(config, dict):
        return with_overrides(config, overrides)
    raise ConfigError(
        f"config: expected a TOML file's path, a Config or a dict, not {type(config).__name__}"
    )


def execute_sweep(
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
    progress: bool | None = True,
    dask_log: bool = True,
    wait_workers: int = WAIT_WORKERS,
    wait_timeout: float = WAIT_TIMEOUT_S,
    names: dict[str, str] = API_NAMES,
) -> tuple[SweepReport, Path]:
    """What :func:`groovewear.run_sweep` and ``groovewear sweep`` both do: resolve the config, the
    output, the workers, the scheduler and the batch size (each default and bound here, once),
    make the default ``results/`` folder, plan and run the sweep (the engine refuses an output
    that is the config: :mod:`sweeps.outputs_guard`). ``names`` words the messages: the keywords
    (:data:`API_NAMES`) or the command's options (:data:`CLI_NAMES`). Returns the engine's
    report and the path written."""
    from groovewear.sweeps.engine import plan_sweep
    from groovewear.sweeps.engine import run_sweep as run_plan

    check_arguments(
        names,
        workers=workers,
        batch_size=batch_size,
        scheduler=scheduler,
        output=output,
        wait_workers=wait_workers,
        wait_timeout=wait_timeout,
        resume=resume,
        overwrite=overwrite,
        client=client,
        overrides=overrides,
    )
    cfg = _config(config, overrides)
    source = cfg.source
    if workers is None:
        workers = get_path(cfg, "execution.workers", DEFAULT_WORKERS)
    if not scheduler and client is None:
        scheduler = get_path(cfg, "execution.scheduler")
    if batch_size is None:
        batch_size = get_path(cfg, "execution.batch_size", 0)
    out, label, default = _output_and_label(cfg, output, names)
    # the output's checks (a folder, the config or one of the run's own files, an existing
    # output, resume and overwrite) are the engine's (sweeps.engine.run_sweep)
    if default and not out.parent.exists():
        out.parent.mkdir(parents=True)  # the default results/ folder; a given one must exist
    plan = plan_sweep(cfg, source)
    report = run_plan(
        plan,
        out,
        workers=workers,
        scheduler=scheduler,
        resume=resume,
        overwrite=overwrite,
        batch_size=batch_size,
        client=client,
        title=f"groovewear sweep of {Path(source).name}",
        progress=progress,
        output_label=label,
        dask_log=dask_log,
        wait_workers=wait_workers,
        wait_timeout=wait_timeout,
    )
    return report, out
