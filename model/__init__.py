"""groovewear's wear model (MODEL.md): pure, vectorised numpy/scipy functions in SI units.

The public names are loaded on first use, so that ``import model.parameters`` (configs, the
command line) does not import the whole chain and scipy.
"""

from __future__ import annotations

import importlib
from typing import Any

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
