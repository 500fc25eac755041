"""Studies: storage, samplers, the worker loop, crash recovery and exact trial budgets.

Every worker (the command itself, a Dask task, or another ``groovewear optimise`` process on the
same storage) runs :func:`work`: under the study's lock it counts the finished and running trials
and asks for a new trial only while that count is below ``n_trials``, so several workers together
run exactly ``n_trials`` trials. The lock is a file lock beside a journal or SQLite file, and a
PostgreSQL advisory lock for a PostgreSQL URL. It serialises the workers, it does not keep any
out: a study is meant to be shared. (What one process writes alone, its results file, is locked
for the whole run in optimise._run; a journal's writes are locked record by record and torn
records repaired in optimise._journal.)

A trial left RUNNING by a worker that died (same host, process gone; or, for a database, a
heartbeat older than the grace period) is marked FAIL when a study is opened, and its parameters
are enqueued again (optuna's :class:`~optuna.storages.RetryHeartbeatStaleTrialCallback`), so it is retried
and the failed attempt does not count toward ``n_trials``.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import math
import os
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna
from optuna.storages import RetryHeartbeatStaleTrialCallback
from optuna.trial import FrozenTrial, TrialState

from groovewear.optimise._journal import SafeJournalBackend
from groovewear.optimise._objective import EvaluationError, evaluate_design, evaluator_for
from groovewear.optimise._optuna import (
    fail_trial,
    frozen_trial,
    optuna_warnings_quiet,
    quiet_optuna,
    rdb_engine,
    set_constraint,
    trial_id,
)
from groovewear.optimise._results import best_trials, raw_objectives
from groovewear.optimise._space import OptimiseConfig, suggest
from groovewear.optimise._url import display_storage, is_url, mask_text
from groovewear.sweeps.config import Config, to_toml
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.tables import DESIGN_TABLES

#: seconds between heartbeats of a running trial in a database storage
HEARTBEAT_INTERVAL_S = 10
#: a database trial whose heartbeat is older than this is stale
GRACE_PERIOD_S = 40
#: attempts of one set of parameters before its failure counts
MAX_RETRY = 3
#: test hook: a worker exits abruptly (as if killed) inside the trial with this number
CRASH_ENV = "GROOVEWEAR_OPTIMISE_CRASH_AT_TRIAL"
#: test hook: seconds each trial sleeps (lets tests overlap two worker processes)
DELAY_ENV = "GROOVEWEAR_OPTIMISE_TRIAL_DELAY_S"
#: states that use up the study's budget
COUNTED_STATES = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
#: samplers that read the trials' constraints; the others get a penalised value
CONSTRAINT_AWARE = ("tpe", "nsga2", "gp")
#: samplers that never read the values of an infeasible trial (only its constraints' sum)
RANK_INFEASIBLE_BY_CONSTRAINTS = ("tpe", "nsga2")


def storage_url(cfg: OptimiseConfig, cli_storage: str | None, output: Path) -> str:
    """The storage: ``--storage``, else [optimise] storage, else ``<output stem>.journal``."""
    url = cli_storage or cfg.storage
    if url:
        return url
    return str(output.with_suffix(".journal"))


@optuna_warnings_quiet
def open_storage(storage: str, label: str = "--storage") -> optuna.storages.BaseStorage:
    """An Optuna storage for a database URL or a journal file path (``label``: where the URL
    came from, for messages).

    A journal is checked first (optimise._journal): a torn last record is cut off with a
    warning, a damaged one in the middle is refused; its writes are locked with flock.

    Raises
    ------
    ConfigError
        A damaged journal, or a database that cannot be opened (the message masked).
    OSError
        The journal cannot be read or created (read-only file system, a folder, ...).
    """
    if not is_url(storage):
        path = Path(storage)
        path.parent.mkdir(parents=True, exist_ok=True)
        return optuna.storages.JournalStorage(SafeJournalBackend(str(path)))
    lock = _sqlite_lock_path(storage)
    if lock is not None:  # a read-only folder fails here as an OSError naming it
        lock.parent.mkdir(parents=True, exist_ok=True)
        open(lock, "a").close()
    url = _with_driver(storage)
    try:
        # optuna creates its tables on first use; two workers doing that at once collide, so
        # PostgreSQL workers take an advisory lock around it
        with _schema_lock(url):
            return optuna.storages.RDBStorage(
                url,
                heartbeat_interval=HEARTBEAT_INTERVAL_S,
                grace_period=GRACE_PERIOD_S,
                heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(
                    max_retry=MAX_RETRY
                ),
            )
    except Exception as exc:  # driver errors can quote the URL: never show the password
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        text = mask_text(text, storage)
        raise ConfigError(f"{label} {display_storage(storage)}: cannot open ({text})") from None


_SCHEMA_LOCK_KEY = 0x67726F6F7665  # "groove"


@contextlib.contextmanager
def _schema_lock(url: str) -> Iterator[None]:
    if not url.startswith(("postgresql", "postgres")):
        yield
        return
    from sqlalchemy import create_engine

    engine = create_engine(url, poolclass=None)
    try:
        with _advisory_lock(engine, _SCHEMA_LOCK_KEY):
            yield
    finally:
        engine.dispose()


@contextlib.contextmanager
def _advisory_lock(engine: Any, key: int) -> Iterator[None]:
    """Hold PostgreSQL's session advisory lock ``key`` on a connection of ``engine``."""
    from sqlalchemy import text

    with engine.connect() as conn:
        conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": key})
        conn.commit()
        try:
            yield
        finally:
            conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": key})
            conn.commit()


def _with_driver(url: str) -> str:
    """``postgresql://`` without a driver: SQLAlchemy >= 2.1 picks psycopg (3); use psycopg2
    (the test extra's psycopg2-binary) when psycopg is not installed. ``postgres`` (Heroku's
    spelling, no longer a SQLAlchemy name) is read as ``postgresql``."""
    import importlib.util

    if url.startswith(("postgres://", "postgres+")):
        url = "postgresql" + url.removeprefix("postgres")
    if url.startswith("postgresql://") and importlib.util.find_spec("psycopg") is None:
        return "postgresql+psycopg2://" + url.removeprefix("postgresql://")
    return url


def _sqlite_lock_path(storage: str) -> Path | None:
    """``<database file>.study-lock`` of a ``sqlite:///`` URL (its query cut off: no secret in a
    file name); None for other storages and an in-memory database."""
    if not storage.startswith("sqlite:///"):
        return None
    database = storage.removeprefix("sqlite:///").split("?", 1)[0]
    if not database or database == ":memory:":
        return None
    return Path(database + ".study-lock")


# ------------------------------------------------------------------------------------------
# the study's lock


@contextlib.contextmanager
def _file_lock(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


class StudyLock:
    """Mutual exclusion of the workers of one study around counting and asking."""

    def __init__(self, storage: str, study: str, backend: optuna.storages.BaseStorage) -> None:
        self._storage = storage
        self._study = study
        self._backend = backend
        self.exact = True
        if not is_url(storage):
            self._path: Path | None = Path(storage + ".study-lock")
        elif _sqlite_lock_path(storage) is not None:
            self._path = _sqlite_lock_path(storage)
        else:
            self._path = None
            self.exact = storage.startswith(("postgresql", "postgres"))

    @contextlib.contextmanager
    def __call__(self) -> Iterator[None]:
        if self._path is not None:
            with _file_lock(self._path):
                yield
            return
        if not self.exact:  # other databases: no lock (a few trials over n_trials possible)
            yield
            return
        key = int.from_bytes(hashlib.sha256(self._study.encode()).digest()[:8], "big", signed=True)
        with _advisory_lock(rdb_engine(self._backend), key):
            yield


# ------------------------------------------------------------------------------------------
# samplers and trial bookkeeping


@optuna_warnings_quiet
def make_sampler(cfg: OptimiseConfig, seed: int) -> optuna.samplers.BaseSampler:
    """The configured sampler, seeded.

    Parameters
    ----------
    cfg : the validated [optimise] table (its ``sampler``)
    seed : the sampler's seed [-] ([optimise] seed plus the worker's index)
    """
    name = cfg.sampler
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10)
    if name == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=20)
    if name == "gp":
        try:
            import torch  # noqa: F401
        except ModuleNotFoundError:
            raise ConfigError(
                "optimise.sampler: 'gp' needs torch (pip install 'groovewear[gp]'); "
                "or use one of tpe, nsga2, cmaes, random"
            ) from None
        return optuna.samplers.GPSampler(
            seed=seed, n_startup_trials=6, deterministic_objective=True
        )
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=5)
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise ConfigError(f"optimise.sampler: unknown sampler {name!r}")  # parse_optimise checks


def counted_trials(trials: list[FrozenTrial]) -> tuple[int, int]:
    """(trials that used up the budget, trials running). A failed trial that was enqueued again
    (retried) does not count; its retry does."""
    retried = {RetryHeartbeatStaleTrialCallback.retried_trial_number(t) for t in trials}
    done = sum(
        1
        for t in trials
        if t.state in COUNTED_STATES and not (t.state == TrialState.FAIL and t.number in retried)
    )
    running = sum(1 for t in trials if t.state == TrialState.RUNNING)
    return done, running


def _process_start(pid: int) -> str | None:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _worker_record() -> dict[str, Any]:
    pid = os.getpid()
    return {"host": socket.gethostname(), "pid": pid, "start": _process_start(pid)}


def _is_dead(record: Any) -> bool:
    """A RUNNING trial's worker is known to be gone (only decidable on this host)."""
    if not isinstance(record, dict):
        return True  # every trial gets its record under the lock right after it is created
    if record.get("host") != socket.gethostname():
        return False
    start = _process_start(int(record.get("pid", -1)))
    return start is None or start != record.get("start")


def recover_stale(study: optuna.Study) -> list[int]:
    """Fail the RUNNING trials whose worker died and enqueue their parameters again.
    Call under the study's lock. Returns the numbers of the trials failed here."""
    optuna.storages.fail_stale_trials(study)  # databases: heartbeat older than the grace period
    failed = []
    retry = RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
    for t in study.get_trials(deepcopy=True, states=(TrialState.RUNNING,)):
        if not _is_dead(t.user_attrs.get("worker")):
            continue
        try:
            t = fail_trial(study, t)
        except optuna.exceptions.UpdateFinishedTrialError:
            continue
        failed.append(t.number)
        retry(study, t)
    return failed


@contextlib.contextmanager
def _heartbeat(storage: optuna.storages.BaseStorage, trial_id: int) -> Iterator[None]:
    record = getattr(storage, "record_heartbeat", None)
    if record is None or not isinstance(storage, optuna.storages.RDBStorage):
        yield
        return
    stop = threading.Event()

    def beat() -> None:
        while not stop.is_set():
            with contextlib.suppress(Exception):
                record(trial_id)
            stop.wait(HEARTBEAT_INTERVAL_S)

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


# ------------------------------------------------------------------------------------------
# the worker loop


@dataclass(frozen=True)
class WorkerSpec:
    """What a worker needs (picklable, for Dask)."""

    config: Config
    cfg: OptimiseConfig
    storage: str
    study: str
    n_trials: int
    deadline: float | None  # time.time() after which no new trial starts
    #: a Dask Event (by name) that, once set, stops the loop before its next trial: the
    #: command's stop on Ctrl-C or SIGTERM (optimise._run._submit_workers)
    stop_event: str | None = None

    @property
    def source(self) -> str:
        return self.config.source

    def __repr__(self) -> str:  # Dask logs a failed task's arguments: no credentials there
        return (
            f"WorkerSpec(source={self.source!r}, storage={display_storage(self.storage)!r}, "
            f"study={self.study!r}, n_trials={self.n_trials}, deadline={self.deadline})"
        )


def _objective_values(ev: Any, cfg: OptimiseConfig, study: optuna.Study) -> list[float]:
    """The values told to Optuna. Feasible designs: the objectives. Infeasible geometry (no
    objective), and any infeasible design under tpe or nsga2: 10x the largest magnitude seen so
    far, in the bad direction (those two samplers rank an infeasible trial by its constraints
    alone, and optuna-dashboard, which picks its "best trial" by the values told, then shows a
    feasible one). gp models the objective of every trial and gets the objective; samplers that
    ignore constraints (cmaes, random) get the objective plus a penalty growing with the
    violation."""
    signs = [1.0 if d == "minimize" else -1.0 for d in cfg.directions]
    if ev.geometry_violation > 0 or (
        ev.unloaded_violation > 0 and cfg.sampler in RANK_INFEASIBLE_BY_CONSTRAINTS
    ):
        worst = [1.0] * len(signs)
        for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
            raw = t.user_attrs.get("evaluation", {}).get("objectives")
            if raw:
                worst = [
                    max(w, abs(v)) for w, v in zip(worst, raw, strict=True) if math.isfinite(v)
                ] or worst
        return [s * 10.0 * w for s, w in zip(signs, worst, strict=True)]
    if cfg.sampler in CONSTRAINT_AWARE or ev.unloaded_violation <= 0:
        return list(ev.objectives)
    return [
        v + s * max(abs(v), 1.0) * ev.unloaded_violation
        for v, s in zip(ev.objectives, signs, strict=True)
    ]


def run_trial(
    trial: optuna.Trial, study: optuna.Study, spec: WorkerSpec, cfg: OptimiseConfig
) -> list[float]:
    """Suggest a design, evaluate it over the duty cycle, record constraints and attributes."""
    evaluator = evaluator_for(spec.config)
    values = suggest(trial, cfg.space)
    if os.environ.get(CRASH_ENV) == str(trial.number):
        os._exit(3)  # simulate a killed worker: the trial stays RUNNING
    if os.environ.get(DELAY_ENV):
        time.sleep(float(os.environ[DELAY_ENV]))
    # the model is deterministic: a design the sampler proposes again is not recomputed
    twin = _same_design(study, trial)
    if twin is not None:
        record = {**twin.user_attrs["evaluation"], "reused_from": twin.number}
        trial.set_user_attr("evaluation", record)
        for key, value in twin.constraints.items():
            set_constraint(trial, key, value)
        set_flat_attrs(trial, flat_attrs(cfg, record, twin.constraints))
        return list(twin.values)
    ev = evaluate_design(spec.config, values, cfg, evaluator)
    # one attribute, one journal write
    record = {
        "objectives": ev.objectives,
        "per_condition": ev.per_condition,
        "margins_um": ev.margins_um,
        "min_margin_um": min(ev.margins_um),
        "status": ev.status,
        "feasible": ev.feasible,
    }
    trial.set_user_attr("evaluation", record)
    for key, value in ev.constraints.items():
        set_constraint(trial, key, value)
    set_flat_attrs(trial, flat_attrs(cfg, record, ev.constraints))
    return _objective_values(ev, cfg, study)


def flat_attrs(
    cfg: OptimiseConfig, record: dict[str, Any], constraints: dict[str, float]
) -> dict[str, float | int]:
    """The trial's flat, numeric user attributes, for optuna-dashboard's trial table (it sorts
    and filters numbers only; a bool or a dict is shown as text): ``feasible`` (1 or 0), each
    objective's raw value under its name (the value told to Optuna may carry a penalty), the
    smallest margin and the margin at each operating point ``margin_um_<k>`` [um], and each
    constraint ``constraint_<key>`` (<= 0 met). Non-finite values are left out."""
    out: dict[str, float | int] = {"feasible": int(bool(record.get("feasible")))}
    for name, value in zip(cfg.objectives, record.get("objectives") or (), strict=False):
        out[name] = float(value)
    out["min_margin_um"] = float(record.get("min_margin_um", math.nan))
    for k, value in enumerate(record.get("margins_um") or ()):
        out[f"margin_um_{k}"] = float(value)
    for key, value in constraints.items():
        out[f"constraint_{key}"] = float(value)
    return {k: v for k, v in out.items() if math.isfinite(v)}


def set_flat_attrs(trial: optuna.Trial, attrs: dict[str, float | int]) -> None:
    for key, value in attrs.items():
        trial.set_user_attr(key, value)


def _same_design(study: optuna.Study, trial: optuna.Trial) -> FrozenTrial | None:
    """A complete trial with exactly this trial's parameters, if any."""
    params = trial.params
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        if t.params == params and "objectives" in t.user_attrs.get("evaluation", {}):
            return t
    return None


@optuna_warnings_quiet
def work(spec: WorkerSpec) -> int:
    """Run trials on the shared study until it holds ``n_trials`` (or the deadline passes).

    Returns
    -------
    int : trials this worker finished
    """
    quiet_optuna()  # the heartbeat note and ExperimentalWarning: optuna_warnings_quiet
    cfg = spec.cfg
    storage = open_storage(spec.storage)
    lock = StudyLock(spec.storage, spec.study, storage)
    with lock():
        probe = optuna.load_study(study_name=spec.study, storage=storage)
        index = int(probe.user_attrs.get("workers_started", 0))
        probe.set_user_attr("workers_started", index + 1)
        # a Dask task restarted after its worker died picks up that worker's lost trial
        recover_stale(probe)
    # each worker its own stream, reproducible for a given history
    sampler = make_sampler(cfg, seed=cfg.seed + index)
    study = optuna.load_study(study_name=spec.study, storage=storage, sampler=sampler)
    finished = 0
    stop = None
    if spec.stop_event is not None:
        from distributed import Event

        stop = Event(spec.stop_event)
    while spec.deadline is None or time.time() < spec.deadline:
        if stop is not None and stop.is_set():
            break
        with lock():
            done, running = counted_trials(study.get_trials(deepcopy=False))
            if done + running >= spec.n_trials:
                break
            trial = study.ask()
            trial.set_user_attr("worker", _worker_record())
        with _heartbeat(storage, trial_id(trial)):
            try:
                values = run_trial(trial, study, spec, cfg)
            except EvaluationError as exc:
                trial.set_user_attr("evaluation", {"error": str(exc)})
                trial.set_user_attr("feasible", 0)
                study.tell(trial, state=TrialState.FAIL)
            except BaseException:  # interrupted or a bug: fail it, and retry it next time
                study.tell(trial, state=TrialState.FAIL)
                with lock():
                    frozen = frozen_trial(study, trial)
                    RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)(study, frozen)
                raise
            else:
                study.tell(trial, values)
        with lock():
            record_best(study, cfg)
        finished += 1
    return finished


def record_best(study: optuna.Study, cfg: OptimiseConfig) -> list[int]:
    """Write the numbers of the best feasible trial(s) (:func:`optimise._results.best_trials`:
    by the raw objectives, never an infeasible trial) as the study's user attribute
    ``best_feasible_trials``, and with one objective its value as ``best_feasible_<objective>``:
    optuna-dashboard picks its own "best trial" by the values told, ignoring constraints
    (docs/clusters.md, "optuna-dashboard"), and shows these attributes beside it. Call under
    the study's lock. Returns the numbers."""
    best = best_trials(study, cfg)
    numbers = [t.number for t in best]
    if study.user_attrs.get("best_feasible_trials") != numbers:
        study.set_user_attr("best_feasible_trials", numbers)
        if len(cfg.objectives) == 1 and best:
            value = raw_objectives(best[0], 1)[0]
            study.set_user_attr(f"best_feasible_{cfg.objectives[0]}", value)
    return numbers


# ------------------------------------------------------------------------------------------
# opening and running a study


def config_fingerprint(config: Config, cfg: OptimiseConfig) -> str:
    """What must not change between runs of one study: the resolved design tables and the
    search ([optimise] without n_trials, storage, study and seed)."""
    design = {k: v for k, v in config.resolved.items() if k in DESIGN_TABLES}
    search = {
        k: v
        for k, v in config["optimise"].items()
        if k not in ("n_trials", "storage", "study", "seed")
    }
    text = to_toml({"design": design, "search": search})
    return hashlib.sha256(text.encode()).hexdigest()


@optuna_warnings_quiet
def open_study(
    config: Config,
    source: str,
    cfg: OptimiseConfig,
    storage: str,
    study: str,
    *,
    label: str = "--storage",
) -> tuple[optuna.Study, list[int]]:
    """Create or load the study; refuse a study made by a different search; recover trials of
    dead workers.

    Parameters
    ----------
    config, source : the loaded config and its file name (for messages)
    cfg : the validated [optimise] table
    storage : database URL or journal file path
    study : study name
    label : where the storage came from, for messages (``--storage`` or ``optimise.storage``)

    Returns
    -------
    (optuna.Study, list[int]) : the study, and the numbers of the trials failed and re-enqueued

    Raises
    ------
    ConfigError
        The study exists with another search (design tables, space, objectives, conditions)
        or other directions.
    """
    quiet_optuna()
    backend = open_storage(storage, label)
    lock = StudyLock(storage, study, backend)
    fingerprint = config_fingerprint(config, cfg)
    with lock():
        s = optuna.create_study(
            study_name=study,
            storage=backend,
            directions=list(cfg.directions),
            load_if_exists=True,
        )
        if "config_fingerprint" not in s.user_attrs:
            s.set_user_attr("config_fingerprint", fingerprint)
            s.set_user_attr("objectives", list(cfg.objectives))
        elif s.user_attrs["config_fingerprint"] != fingerprint:
            raise ConfigError(
                f"{source}: study {study!r} in {display_storage(storage)} was made by a different "
                "search (design tables or [optimise] space/objectives/conditions changed); give "
                "another study name (--study) or storage"
            )
        directions = [d.name.lower() for d in s.directions]
        if directions != list(cfg.directions):
            raise ConfigError(
                f"{source}: study {study!r} has directions {directions}, the config "
                f"{list(cfg.directions)}"
            )
        if s.metric_names != list(cfg.objectives):  # optuna-dashboard's objective names
            s.set_metric_names(list(cfg.objectives))
        failed = recover_stale(s)
    return s, failed
