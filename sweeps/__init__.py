"""Configs, sweeps on Dask, the results datasets, queries and the ``groovewear`` command.

The notebook API (:mod:`groovewear.sweeps.api`, docs/api.md) is here too, imported on first
use: ``from groovewear.sweeps import run_sweep, open_results, argmin``.
"""

from __future__ import annotations

from typing import Any

API = ("argmin", "open_many", "open_results", "run_optimisation", "run_sweep", "select")

__all__ = list(API)


def __getattr__(name: str) -> Any:
    if name in API:
        from groovewear.sweeps import api

        return getattr(api, name)
    raise AttributeError(f"module 'groovewear.sweeps' has no attribute {name!r}")
