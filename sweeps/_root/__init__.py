"""groovewear: wear of the discrete groove in cageless ball bearings.

The import names are :mod:`groovewear.model` (the physics), :mod:`groovewear.sweeps` (configs,
sweeps on Dask, netCDF results, queries, the ``groovewear`` command) and
:mod:`groovewear.optimise` (Optuna studies over the groove geometry); the example configs are
the data package ``groovewear.configs`` (``groovewear init`` writes them out).
``python -m groovewear`` is the ``groovewear`` command.

This file is installed as ``groovewear/__init__.py``: pyproject.toml maps the package
``groovewear`` to this folder, so that the repository keeps its three top-level folders.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__: str = version("groovewear")
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

#: the notebook API (groovewear.sweeps.api, docs/api.md), imported on first use: ``import
#: groovewear`` stays light for the command
API = ("argmin", "open_many", "open_results", "report", "run_optimisation", "run_sweep", "select")

__all__ = ["__version__", *API]


def __getattr__(name: str) -> Any:
    if name in API:
        from groovewear.sweeps import api

        return getattr(api, name)
    raise AttributeError(f"module 'groovewear' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *API])
