"""``groovewear optimise``: open (or resume) a study, run its workers, write the results."""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from groovewear.optimise._objective import evaluator_for
from groovewear.optimise._optuna import optuna_warnings_quiet
from groovewear.optimise._results import (
    Report,
    best_trials,
    build_dataset,
    format_best,
    reevaluate,
    write_csv,
    write_plots,
)
from groovewear.optimise._space import OptimiseConfig, parse_optimise
from groovewear.optimise._study import WorkerSpec, counted_trials, open_study, storage_url, work
from groovewear.optimise._url import check_storage, display_storage, is_url, mask_text
from groovewear.sweeps.config import Config, load_config
from groovewear.sweeps.errors import (
    ConfigError,
    OutputLocked,
    RunError,
    describe_os_error,
    one_line,
)
from groovewear.sweeps.locks import output_lock
from groovewear.sweeps.outputs_guard import check_outputs, check_study_name


def output_path(config: Config, study: str, cli_output: str | None) -> Path:
    """``--output``, else [output] path, else ``results/<study>.nc``."""
    path = Path(cli_output or config.output.path or f"results/{study}.nc")
    if path.suffix != ".nc":
        raise ConfigError(f"output path {path}: must end in .nc (netCDF)")
    return path


@optuna_warnings_quiet
def run_optimisation(
    config: str | Path | Config | dict[str, Any] | None,
    *,
    overrides: Sequence[str] = (),
    storage: str | None = None,
    study: str | None = None,
    n_trials: int | None = None,
    timeout: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    output: str | Path | None = None,
    echo: Callable[[str], None] = print,
    client: Any = None,
    overwrite: bool = False,
    progress: bool = True,
    dask_log: bool = True,
    wait_workers: int = 1,
    wait_timeout: float = 600.0,
) -> Report:
    """Run (or resume, or report) the study of a config.

    Parameters
    ----------
    config : path of the TOML config, a loaded :class:`~groovewear.sweeps.config.Config`
        (from :func:`~groovewear.sweeps.config.load_config`) or a dict of its tables
    overrides : ``--set PATH=VALUE`` texts
    storage : database URL or journal path (default: [optimise] storage, else
        ``<output stem>.journal``)
    study : study name (default: [optimise] study, else the config file's stem)
    n_trials : the study's total number of trials, all workers together [-]
    timeout : no new trial starts after this many seconds [s]
    workers : local Dask worker processes (1: run in this process) [-]
    scheduler : address of a running Dask scheduler
    output : netCDF path of the results (CSV and PNG files beside it)
    echo : where progress and the best design are printed
    client : an open ``dask.distributed.Client`` (a LocalCluster's, a dask-jobqueue cluster's,
        any scheduler's) whose workers run the trials, one worker loop per Dask worker (or
        ``workers`` of them); it is used as it is and left open. Not with ``scheduler``.
    overwrite : replace an existing ``output`` (or its CSV) that is not this study's trials
        file (the study's own is rewritten by every run); an input (the config, the journal)
        is never overwritten (sweeps.outputs_guard)
    progress : show the trials done, feasible and the best so far on stderr: a bar on a
        terminal, ``tqdm.auto`` in a notebook, else a line every 5 % or 60 s
        (:mod:`groovewear.sweeps.progress`)
    dask_log : Dask's log lines of a cluster opened here go to ``<output>.dask.log`` (removed
        when the study finishes); False: to stderr (``--debug``)
    wait_workers, wait_timeout : with ``scheduler``, start once ``wait_workers`` workers [-]
        have joined it, and give up after ``wait_timeout`` seconds [s]
        (:func:`groovewear.sweeps.cluster.open_client`)

    Returns
    -------
    Report
    """
    raw = _loaded(config, overrides)
    source = raw.source
    cfg = parse_optimise(raw)
    evaluator_for(raw)  # an unsupported fidelity fails before any trial
    if n_trials is not None:
        if n_trials < 1:
            raise ConfigError(f"--n-trials {n_trials}: must be >= 1")
        cfg = replace(cfg, n_trials=n_trials)
    if timeout is not None and timeout <= 0:
        raise ConfigError(f"--timeout {timeout}: must be > 0 seconds")
    # [execution] workers / scheduler, when the config sets them, stand in for the options
    if client is not None and scheduler is not None:
        raise ConfigError("client and scheduler: give one (the client is already connected)")
    if workers is None and scheduler is None and client is None:
        # (as given: a config that leaves them out runs in this process)
        workers = raw.get_path("execution.workers")
        scheduler = raw.get_path("execution.scheduler")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers {workers}: must be an integer >= 1")
    if study is not None:
        cfg = replace(cfg, study=check_study_name(study, "--study"))
    out = output_path(raw, cfg.study, output)
    url = storage_url(cfg, storage, out)
    label = "--storage" if storage else f"{source}: optimise.storage"
    check_storage(url, label)
    out_label = "--output" if output else f"{source}: output.path ="
    check_outputs(
        "optimise",
        [("config", source), (label, None if is_url(url) else url)],
        [(out_label, out), (f"the CSV of {out_label.rstrip(' =')}", out.with_suffix(".csv"))],
        overwrite,
        replaceable=lambda path: _trials_file_of(path, cfg.study),
    )
    if not is_url(url):
        url = str(Path(url).resolve())  # Dask workers may run elsewhere in the tree
    # the results are written after the trials: fail before them (bad input, as for a sweep)
    _check_file_path(out, "--output" if output else f"{source}: output.path")
    if not is_url(url):
        _check_file_path(Path(url), label)
    out.parent.mkdir(parents=True, exist_ok=True)
    with _results_lock(out), _database_errors(url, label):
        run = _RunOptions(
            progress=progress,
            log=out.with_name(out.name + DASK_LOG_SUFFIX) if dask_log else None,
            wait=(wait_workers, wait_timeout),
        )
        return _optimise(
            raw, source, cfg, url, label, out, timeout, workers, scheduler, echo, client, run
        )


def _trials_file_of(path: Path, study: str) -> bool:
    """Whether the existing ``path`` is what a run of ``study`` writes (and rewrites on every
    run): its trials file (global attribute ``study_name``), or a CSV of trials (header
    ``trial,...``) whose trials file is that or missing."""
    if path.suffix == ".csv":
        try:
            with open(path, encoding="utf-8", errors="replace") as fh:
                ours = fh.readline().startswith("trial,")
        except OSError:
            return False
        nc = path.with_suffix(".nc")
        return ours and (not nc.exists() or _trials_file_of(nc, study))
    from groovewear.sweeps.stores import read_global_attrs

    try:
        return str(read_global_attrs(path).get("study_name")) == study
    except (OSError, ValueError, KeyError, AttributeError, RuntimeError):
        return False


def _loaded(
    config: str | Path | Config | dict[str, Any] | None, overrides: Sequence[str]
) -> Config:
    """The config: a path read (:func:`load_config`), or a loaded Config (or a dict of
    tables) with ``overrides`` set on its tables and validated again."""
    if not isinstance(config, (Config, dict)):
        return load_config(config, list(overrides))
    if isinstance(config, Config) and not overrides:
        return config
    from groovewear.sweeps.config import with_overrides

    return with_overrides(
        config, overrides, config.source if isinstance(config, Config) else "<config>"
    )


@contextlib.contextmanager
def _database_errors(url: str, label: str) -> Iterator[None]:
    """A database that fails during the study (the server gone, the database locked by another
    program) as one line, exit 1, its message masked; what it had committed stays."""
    if not is_url(url):
        yield
        return
    from optuna.exceptions import StorageInternalError
    from sqlalchemy.exc import SQLAlchemyError

    try:
        yield
    except (StorageInternalError, SQLAlchemyError) as exc:
        cause = exc.__cause__ if isinstance(exc, StorageInternalError) and exc.__cause__ else exc
        raise RunError(
            f"{label} {display_storage(url)}: the database failed during the study "
            f"({mask_text(one_line(cause), url)}); every trial it completed is kept: fix the "
            "cause and rerun the same command to resume"
        ) from exc


def _check_file_path(path: Path, label: str) -> None:
    """A file path that is a folder, or under a file: bad input, refused before any trial
    with the option or key that gave it (exit 2, as a sweep's output)."""
    if path.is_dir():
        raise ConfigError(f"{label} {path}: is a folder, expected a file name")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f"{label} {path}: {parent} is a file, not a folder")


@contextlib.contextmanager
def _results_lock(out: Path) -> Iterator[None]:
    """The results file's lock for the whole run (sweeps.locks): one writer per output. The
    study's storage is not locked: several processes may run one study, each its own output."""
    try:
        with output_lock(out, "optimise"):
            yield
    except OutputLocked as exc:
        raise OutputLocked(
            f"{exc}; to run one study from several processes, give each its own --output and "
            "the same --storage"
        ) from None


def _optimise(
    raw: Config,
    source: str,
    cfg: OptimiseConfig,
    url: str,
    label: str,
    out: Path,
    timeout: float | None,
    workers: int | None,
    scheduler: str | None,
    echo: Callable[[str], None],
    client: Any = None,
    run: _RunOptions | None = None,
) -> Report:
    run = run or _RunOptions()
    shown = display_storage(url)
    s, failed = open_study(raw, source, cfg, url, cfg.study, label=label)
    if failed:
        echo(
            f"failed {len(failed)} trial(s) left running by a dead worker and enqueued them "
            f"again: {', '.join(map(str, failed))}"
        )
    done, running = counted_trials(s.get_trials(deepcopy=False))
    if done >= cfg.n_trials:
        echo(
            f"study {cfg.study!r} ({shown}) already has {done} of {cfg.n_trials} trials: "
            "reporting it, running none"
        )
    else:
        echo(
            f"study {cfg.study!r} ({shown}): {done} of {cfg.n_trials} trials done, "
            f"running {cfg.n_trials - done} more ({cfg.sampler} sampler)"
        )
        spec = WorkerSpec(
            config=raw,
            cfg=cfg,
            storage=url,
            study=cfg.study,
            n_trials=cfg.n_trials,
            deadline=None if timeout is None else time.time() + timeout,
        )
        try:
            with _trial_progress(s, cfg, done, run.progress):
                _run_workers(spec, workers, scheduler, client, run)
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (sweeps.stops.Terminated)
            _report_stop(exc, s, cfg, shown)
            raise
        _wait_for_running(s, echo)
        if run.log is not None:
            run.log.unlink(missing_ok=True)  # kept only when the run stopped or failed
    return _finish(raw, source, cfg, url, out, echo)


def _wait_for_running(study: Any, echo: Callable[[str], None], limit_s: float = 600.0) -> None:
    """Other workers (another process on the same storage) may still be finishing the last
    trials: wait for them, so that the report covers the whole budget."""
    from optuna.trial import TrialState

    from groovewear.optimise._study import _is_dead

    start = time.time()
    told = False
    while time.time() - start < limit_s:
        running = [
            t
            for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if not _is_dead(t.user_attrs.get("worker"))
        ]
        if not running:
            return
        if not told:
            echo(f"waiting for {len(running)} trial(s) of other workers to finish")
            told = True
        time.sleep(0.2)


def _run_workers(
    spec: WorkerSpec,
    workers: int | None,
    scheduler: str | None,
    client: Any = None,
    run: _RunOptions | None = None,
) -> int:
    run = run or _RunOptions()
    if client is not None:
        return _submit_workers(client, spec, workers)
    if scheduler is None and (workers is None or workers == 1):
        return work(spec)
    from groovewear.sweeps.cluster import open_client

    with open_client(
        scheduler,
        workers or 1,
        log_file=run.log,
        wait_workers=run.wait[0],
        wait_timeout=run.wait[1],
    ) as opened:
        return _submit_workers(opened, spec, workers)


@dataclass(frozen=True)
class _RunOptions:
    """How a study runs beside its search: progress, Dask's log file, the wait for workers."""

    progress: bool = True
    log: Path | None = None
    wait: tuple[int, float] = (1, 600.0)


#: Dask's log of a study's own cluster: ``<output>.dask.log``
DASK_LOG_SUFFIX = ".dask.log"
#: seconds between two looks at the study for the progress
PROGRESS_POLL_S = 0.5


def _tally(study: Any, cfg: OptimiseConfig) -> tuple[int, str]:
    """(trials done, "N feasible, best <objective> V") of the study as it stands."""
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    done, _ = counted_trials(trials)
    feasible = [
        t for t in trials if t.state == TrialState.COMPLETE and t.user_attrs.get("feasible") == 1
    ]
    text = f"{len(feasible)} feasible"
    if len(cfg.objectives) == 1:
        name = cfg.objectives[0]
        values = [float(t.user_attrs[name]) for t in feasible if name in t.user_attrs]
        if values:
            best = min(values) if cfg.directions[0] == "minimize" else max(values)
            text += f", best {name} {best:.4g}"
    elif feasible:
        front = study.user_attrs.get("best_feasible_trials") or []
        text += f", Pareto front {len(front)} trial(s)"
    return done, text


@contextlib.contextmanager
def _trial_progress(study: Any, cfg: OptimiseConfig, initial: int, enabled: bool) -> Iterator[None]:
    """The study's progress (:mod:`groovewear.sweeps.progress`) while the block runs the
    trials: a thread looks at the study every :data:`PROGRESS_POLL_S` (the trials may run in
    this process, in Dask workers or in other processes on the same storage)."""
    import threading

    from groovewear.sweeps.progress import progress

    if not enabled:
        yield
        return
    bar = progress(
        cfg.n_trials, initial=initial, unit="trial", label="groovewear optimise", enabled=True
    )
    shown = [initial]
    stop = threading.Event()

    def look() -> None:
        try:
            done, text = _tally(study, cfg)
        except Exception:  # a storage busy or gone: the next look, or the run's own error
            return
        bar.set_postfix_str(text)
        done = min(done, cfg.n_trials)
        if done > shown[0]:
            bar.update(done - shown[0])
            shown[0] = done
        else:
            bar.refresh()

    def poll() -> None:
        while not stop.wait(PROGRESS_POLL_S):
            look()

    thread = threading.Thread(target=poll, name="groovewear-progress", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join(timeout=5)
        look()
        bar.close()


def _report_stop(exc: KeyboardInterrupt, study: Any, cfg: OptimiseConfig, shown: str) -> None:
    """The line of a study stopped by a signal: the trials kept and the command that resumes
    it (a rerun retries the trial that was running)."""
    from groovewear.sweeps.stops import mark_reported, rerun_command, signal_of

    try:
        done, _ = counted_trials(study.get_trials(deepcopy=False))
        kept = f"{done} of {cfg.n_trials} trials are kept in {shown}"
    except Exception:
        kept = f"the study is kept in {shown}"
    again = rerun_command() or "run_optimisation again with the same arguments"
    print(
        f"groovewear optimise: stopped by {signal_of(exc).name}; {kept}; to resume, run: {again}",
        file=sys.stderr,
        flush=True,
    )
    mark_reported(exc)


def _submit_workers(client: Any, spec: WorkerSpec, workers: int | None) -> int:
    """One worker loop (:func:`work`) per Dask worker of ``client`` (or ``workers`` of them);
    the trials they finished."""
    from dask.distributed import Event, as_completed

    n = workers or len(client.scheduler_info()["workers"]) or 1
    stop = f"groovewear-stop-{spec.study}-{os.getpid()}-{time.time_ns()}"
    spec = replace(spec, stop_event=stop)
    futures = [
        client.submit(work, spec, pure=False, key=f"optimise-{spec.study}-{i}-{time.time_ns()}")
        for i in range(n)
    ]
    try:
        # as_completed looks every 0.1 s: a Ctrl-C or SIGTERM is raised at once (client.gather
        # waits in 10 s steps when the signal went to one of Dask's threads)
        return sum(future.result() for future in as_completed(futures))
    except KeyboardInterrupt:  # the worker loops start no new trial (they finish the one
        with contextlib.suppress(Exception):  # they run, or the cluster's close stops it)
            Event(stop, client=client).set()
        raise


def _finish(
    raw: Config,
    source: str,
    cfg: OptimiseConfig,
    url: str,
    out: Path,
    echo: Callable[[str], None],
) -> Report:
    import optuna

    from groovewear.optimise._study import open_storage

    s = optuna.load_study(study_name=cfg.study, storage=open_storage(url))
    trials = s.get_trials(deepcopy=False)
    states: dict[str, int] = {}
    for t in trials:
        states[t.state.name] = states.get(t.state.name, 0) + 1
    feasible_n = sum(
        1
        for t in trials
        if t.state.name == "COMPLETE" and all(v <= 0 for v in t.constraints.values())
    )
    echo(
        f"{len(trials)} trials: "
        + ", ".join(f"{v} {k.lower()}" for k, v in sorted(states.items()))
        + f"; {feasible_n} feasible"
    )
    best = best_trials(s, cfg)
    evaluations = reevaluate(raw, cfg, best)
    echo(format_best(cfg, best, evaluations))
    out.parent.mkdir(parents=True, exist_ok=True)
    ds = build_dataset(s, raw, cfg, best, evaluations, display_storage(url))
    # written aside and renamed: a reader never sees half a file, a failure (a full disk)
    # leaves the previous one
    csv_path = out.with_suffix(".csv")
    shown = display_storage(url)
    try:
        _write_aside(out, ds.to_netcdf)
        _write_aside(csv_path, lambda tmp: write_csv(ds, tmp))
        plots, notes = write_plots(s, cfg, out.with_suffix(""))
    except OSError as exc:
        raise RunError(f"{describe_os_error(exc)}; {_kept(shown, out)}") from exc
    except RuntimeError as exc:  # the netCDF library's own errors (a full disk among them)
        raise RunError(
            f"{out}: writing the results failed ({one_line(exc)}{_free_space(out)}); "
            f"{_kept(shown, out)}"
        ) from exc
    paths = {"netcdf": out, "csv": csv_path}
    paths.update(plots)
    for note in notes:
        echo(note)
    echo("wrote " + ", ".join(str(p) for p in paths.values()))
    return Report(best=best, evaluations=evaluations, paths=paths)


def _kept(shown: str, out: Path) -> str:
    return (
        f"the study is intact in {shown} and any earlier {out.name} is kept: fix the cause "
        "(free space, permissions) and rerun the same command to write the results (it runs "
        "no trial twice)"
    )


def _free_space(path: Path) -> str:
    """``"; 0 KiB free on its file system"`` (the netCDF library does not say "disk full")."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return ""
    return f"; {free // 1024} KiB free on its file system"


def _write_aside(path: Path, write: Callable[[Path], Any]) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``; the
    temporary file removed if anything fails."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise
