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

from typing import Any

#: the notebook API (groovewear.sweeps.api, docs/api.md), imported on first use: ``import
#: groovewear`` stays light for the command
API = ("argmin", "open_many", "open_results", "report", "run_optimisation", "run_sweep", "select")

__all__ = ["__version__", *API]


def _version() -> str:
    """The installed distribution's version (importlib.metadata: read on first use, so that
    ``import groovewear`` stays light for the command's start, groovewear._command)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("groovewear")
    except PackageNotFoundError:  # imported from a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()["__version__"] = value = _version()
        return value
    if name in API:
        from groovewear.sweeps import api

        return getattr(api, name)
    raise AttributeError(f"module 'groovewear' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), "__version__", *API})
