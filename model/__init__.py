"""groovewear's wear model (docs/model.md): pure, vectorised numpy/scipy functions in SI units.

The public names are loaded on first use, so that ``import model.parameters`` (configs, the
command line) does not import the whole chain and scipy.
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import Any

import platformdirs


def _numba_cache_dir() -> str:
    """Where numba keeps the compiled kernels: ``GROOVEWEAR_NUMBA_CACHE``, else numba's own
    ``NUMBA_CACHE_DIR``, else the per-user cache directory (``~/.cache/groovewear/numba`` on
    Linux).

    Never the installed package: numba's default writes ``__pycache__`` beside the sources,
    pip leaves that folder behind when it uninstalls, and the leftover ``site-packages/model/``
    becomes a namespace package that shadows a later editable install.
    """
    return (
        os.environ.get("GROOVEWEAR_NUMBA_CACHE")
        or os.environ.get("NUMBA_CACHE_DIR")
        or os.path.join(platformdirs.user_cache_dir("groovewear"), "numba")
    )


# Set before any kernel module is imported: numba reads the variable when it compiles, and picks
# a function's cache locator when the decorator runs (config.CACHE_DIR, set too in case numba was
# imported first).
os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()
if "numba" in sys.modules:
    sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

_EXPORTS = {
    "MATERIALS": "model.parameters",
    "Bearing": "model.parameters",
    "Groove": "model.parameters",
    "Material": "model.parameters",
    "Numerics": "model.parameters",
    "Operating": "model.parameters",
    "Params": "model.parameters",
    "WearResult": "model.outputs",
    "output_specs": "model.outputs",
    "ForceField": "model.wear",
    "evaluate": "model.wear",
    "evaluate_batch": "model.wear",
    "force_field": "model.wear",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'model' has no attribute {name!r}")
