"""Every use of Optuna's private attributes, in one adapter.

Optuna's public API does not cover a few things the studies need: a trial's storage id
(``Trial._trial_id``, ``FrozenTrial._trial_id``), the study's storage (``Study._storage``), the
trials' system attributes (where ``Trial.set_constraint`` keeps its values), an RDB storage's
SQLAlchemy engine, and the journal's file-lock base class (``optuna.storages.journal._file``).
They are reached here and nowhere else, so an Optuna upgrade that moves one is fixed in one file.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import optuna
from optuna.exceptions import ExperimentalWarning
from optuna.trial import FrozenTrial, TrialState

try:  # private: pyproject.toml bounds optuna below 6, whose release may move it
    from optuna.storages.journal._file import BaseJournalFileLock
except ImportError as exc:  # pragma: no cover - only with an optuna outside the bounds
    raise ImportError(
        f"groovewear needs optuna's journal lock base class "
        f"optuna.storages.journal._file.BaseJournalFileLock, which optuna {optuna.__version__} "
        "does not have: install a release groovewear supports, pip install 'optuna>=5.0,<6'"
    ) from exc

__all__ = [
    "BaseJournalFileLock",
    "fail_trial",
    "frozen_trial",
    "optuna_warnings_quiet",
    "quiet_optuna",
    "rdb_engine",
    "set_constraint",
    "study_storage",
    "trial_id",
]


F = TypeVar("F", bound=Callable[..., Any])


def optuna_warnings_quiet(func: F) -> F:
    """``func`` with Optuna's ExperimentalWarning (groovewear uses experimental parts on
    purpose: the heartbeat retry callback, some samplers' options) and its heartbeat note
    silenced while it runs, inside :func:`warnings.catch_warnings`: the filters are restored
    when it returns, so the caller's own Optuna calls still warn (no process-wide filter)."""

    @functools.wraps(func)
    def quiet(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=ExperimentalWarning)
            # the ask/tell loop records heartbeats itself (optimise._study._heartbeat)
            warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used")
            return func(*args, **kwargs)

    return quiet  # type: ignore[return-value]


def trial_id(trial: optuna.Trial | FrozenTrial) -> int:
    """The trial's id in its storage (not its number within the study)."""
    return trial._trial_id


def study_storage(study: optuna.Study) -> optuna.storages.BaseStorage:
    """The storage a study reads and writes."""
    return study._storage


def frozen_trial(study: optuna.Study, trial: optuna.Trial | FrozenTrial) -> FrozenTrial:
    """The trial as its storage holds it now."""
    return study_storage(study).get_trial(trial_id(trial))


def fail_trial(study: optuna.Study, trial: FrozenTrial) -> FrozenTrial:
    """Mark a RUNNING trial FAIL in the storage; the trial as stored afterwards.

    Raises
    ------
    optuna.exceptions.UpdateFinishedTrialError
        The trial finished meanwhile.
    """
    study_storage(study).set_trial_state_values(trial_id(trial), state=TrialState.FAIL)
    return frozen_trial(study, trial)


def set_constraint(trial: optuna.Trial, key: str, value: float) -> None:
    """``trial.set_constraint``, except that a retried trial, which starts with its failed
    attempt's system attributes (constraints included), gets its own values: Optuna would keep
    the copied ones and warn."""
    name = f"constraints:{key}"
    tid = trial_id(trial)
    if name in trial.storage.get_trial_system_attrs(tid):
        trial.storage.set_trial_system_attr(tid, name, float(value))
    else:
        trial.set_constraint(key, value)


def rdb_engine(storage: optuna.storages.BaseStorage) -> Any:
    """The SQLAlchemy engine of an :class:`optuna.storages.RDBStorage`."""
    return storage.engine  # type: ignore[attr-defined]


class _NoStorageFallbackWarning:
    """Drops RDBStorage's "Caught an error from sqlalchemy ... Falling back to a slower
    alternative" warning: Optuna logs it for any OperationalError while reading the trials (a
    locked or vanished database too) and then retries; when the retry fails as well, groovewear
    reports the failure in one line, and the warning would be a second, misleading line."""

    def filter(self, record: Any) -> bool:
        return not str(record.getMessage()).startswith("Caught an error from sqlalchemy")


_FILTER = _NoStorageFallbackWarning()


def quiet_optuna() -> None:
    """Optuna's log at WARNING (no per-trial INFO lines), without its storage fallback warning."""
    import logging

    optuna.logging.set_verbosity(logging.WARNING)
    logger = logging.getLogger("optuna.storages._rdb.storage")
    if _FILTER not in logger.filters:
        logger.addFilter(_FILTER)
