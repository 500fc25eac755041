"""groovewear silences Optuna's ExperimentalWarning only inside its own calls
(optimise._optuna.optuna_warnings_quiet, warnings.catch_warnings): importing groovewear.optimise
leaves the process's warning filters as they were, a study leaves them as they were, and the
user's own use of an experimental Optuna API still warns."""

from __future__ import annotations

import subprocess
import sys
import warnings

import optuna
import pytest
from optuna.exceptions import ExperimentalWarning

import groovewear

IMPORTS = (
    "groovewear.optimise",
    "groovewear.optimise._study",
    "groovewear.optimise._run",
    "groovewear.optimise._optuna",
    "groovewear.sweeps.cli.optimise",
    "groovewear.sweeps.report",
)


#: imported first: the libraries groovewear uses add filters of their own when imported
LIBRARIES = (
    "numpy",
    "scipy",
    "scipy.stats",
    "scipy.optimize",
    "pandas",
    "xarray",
    "netCDF4",
    "zarr",
    "numba",
    "dask",
    "distributed",
    "matplotlib",
    "optuna",
    "SALib",
    "plotly",
)


def test_importing_groovewear_optimise_leaves_the_warning_filters_unchanged():
    code = (
        "import warnings, importlib\n"
        f"for name in {LIBRARIES!r}:\n"
        "    importlib.import_module(name)\n"
        "before = list(warnings.filters)\n"
        f"for name in {IMPORTS!r}:\n"
        "    importlib.import_module(name)\n"
        "added = [f for f in warnings.filters if f not in before]\n"
        "print(len(before), added)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    count, added = done.stdout.split(" ", 1)
    assert int(count) > 0 and added.strip() == "[]"


def test_a_study_leaves_the_filters_and_the_users_optuna_still_warns(tmp_path):
    config = {
        "model": {"fidelity": "standin"},
        "optimise": {
            "n_trials": 3,
            "seed": 0,
            "space": {"groove": {"span_deg": {"low": 12, "high": 28}}},
            "conditions": [{"speed_rpm": 6000, "radial_load_N": 2000}],
        },
    }
    with warnings.catch_warnings():
        # an ExperimentalWarning from groovewear's own Optuna calls would raise here
        warnings.simplefilter("error", ExperimentalWarning)
        before = list(warnings.filters)
        report = groovewear.run_optimisation(
            config, output=tmp_path / "study.nc", echo=lambda line: None
        )
        assert warnings.filters == before
    assert len(report.best) == 1
    with pytest.warns(ExperimentalWarning):  # the user's own experimental Optuna call
        optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1)


def test_the_journal_lock_is_optunas_base_class():
    """The one private Optuna import (optimise/_optuna.py) resolves on the installed Optuna,
    inside the bounds pyproject.toml declares (>= 5.0, < 6)."""
    from optuna.storages.journal._file import BaseJournalFileLock as private

    from groovewear.optimise._journal import FlockJournalLock
    from groovewear.optimise._optuna import BaseJournalFileLock

    assert BaseJournalFileLock is private and issubclass(FlockJournalLock, private)
    major = int(optuna.__version__.split(".")[0])
    assert major == 5
