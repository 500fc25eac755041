"""groovewear's wear model (docs/model.md): pure, vectorised numpy/scipy functions in SI units.

The public names are loaded on first use, so that ``import groovewear.model.parameters`` (configs, the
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
    ``NUMBA_CACHE_DIR``, else the per-user cache directory
    (``~/.cache/groovewear/numba/groovewear.model`` on Linux).

    The last folder is the import name: numba keys a cached kernel by its source file and
    mtime, not by its module, so a checkout that ran under the old bare name ``model`` would
    otherwise load kernels that pickled references to ``model._kernels``.

    Never the installed package: numba's default writes ``__pycache__`` beside the sources,
    pip leaves that folder behind when it uninstalls, and the leftover ``site-packages/model/``
    becomes a namespace package that shadows a later editable install.
    """
    return (
        os.environ.get("GROOVEWEAR_NUMBA_CACHE")
        or os.environ.get("NUMBA_CACHE_DIR")
        or os.path.join(platformdirs.user_cache_dir("groovewear"), "numba", __name__)
    )


# Set before any kernel module is imported: numba reads the variable when it compiles, and picks
# a function's cache locator when the decorator runs (config.CACHE_DIR, set too in case numba was
# imported first).
os.environ["NUMBA_CACHE_DIR"] = _numba_cache_dir()
if "numba" in sys.modules:
    sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

_EXPORTS = {
    "MATERIALS": "groovewear.model.parameters",
    "Bearing": "groovewear.model.parameters",
    "Groove": "groovewear.model.parameters",
    "Material": "groovewear.model.parameters",
    "Numerics": "groovewear.model.parameters",
    "Operating": "groovewear.model.parameters",
    "Params": "groovewear.model.parameters",
    "WearResult": "groovewear.model.outputs",
    "output_specs": "groovewear.model.outputs",
    "ForceField": "groovewear.model.wear",
    "evaluate": "groovewear.model.wear",
    "evaluate_batch": "groovewear.model.wear",
    "force_field": "groovewear.model.wear",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
