"""The evaluators: ``[model] fidelity`` -> how a batch of points is evaluated.

======== ============================================ =================== =========
fidelity batch function (runs on the workers)         result type         optimise
======== ============================================ =================== =========
analytic ``model.evaluate_batch``                     ``WearResult``      yes
standin  ``model.standin.evaluate_standin`` per point ``WearResult``      yes
dem      ``model.dem.evaluate_dem`` per point         ``DemResult``       no
======== ============================================ =================== =========

Every evaluator maps a list of :class:`model.parameters.Params` to as many results, each with a
``status`` ("ok", "infeasible", "error"; an infeasible design is a status, not an exception),
a ``message`` and the output fields its result type declares (``model.outputs.output_field``:
units, long name, dims). The sweep engine and the optimiser pick one with
:func:`get_evaluator`; tests/test_sweep_evaluators.py holds every registered one to that contract.

Environment variable ``GROOVEWEAR_STANDIN_DELAY`` (seconds, default 0) makes the stand-in sleep
that long per point, read on the worker: it makes the cheap stand-in slow enough for tests that
kill processes mid-run and for benchmarks.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from groovewear.sweeps.errors import ConfigError

__all__ = [
    "EVALUATORS",
    "STANDIN_DELAY_ENV",
    "Evaluator",
    "get_evaluator",
    "standin_delay",
]

STANDIN_DELAY_ENV = "GROOVEWEAR_STANDIN_DELAY"


def _batch_analytic(points: Sequence[Any]) -> list[Any]:
    from groovewear.model import evaluate_batch

    return list(evaluate_batch(list(points)))


def standin_delay() -> float:
    """Seconds per point the stand-in sleeps (``GROOVEWEAR_STANDIN_DELAY``, default 0)."""
    text = os.environ.get(STANDIN_DELAY_ENV, "").strip()
    if not text:
        return 0.0
    try:
        delay = float(text)
    except ValueError:
        raise ConfigError(f"{STANDIN_DELAY_ENV}={text!r}: expected seconds (a number)") from None
    if not math.isfinite(delay) or delay < 0:
        raise ConfigError(f"{STANDIN_DELAY_ENV}={text!r}: expected seconds >= 0")
    return delay


def _batch_standin(points: Sequence[Any]) -> list[Any]:
    from groovewear.model.standin import evaluate_standin

    delay = standin_delay()
    out = []
    for params in points:
        if delay:
            time.sleep(delay)
        out.append(evaluate_standin(params))
    return out


def _batch_dem(points: Sequence[Any]) -> list[Any]:
    from groovewear.model.dem import evaluate_dem

    return [evaluate_dem(params) for params in points]


def _wear_result() -> type:
    from groovewear.model.outputs import WearResult

    return WearResult


def _analytic_result() -> type:
    from groovewear.model import evaluate_batch  # noqa: F401  (the model must import)

    return _wear_result()


def _standin_result() -> type:
    standin_delay()  # a bad delay is bad input, reported before any computation
    return _wear_result()


def _dem_result() -> type:
    from groovewear.model.dem import DemResult, evaluate_dem  # noqa: F401

    return DemResult


@dataclass(frozen=True)
class Evaluator:
    """A batch evaluator.

    Attributes
    ----------
    name : the fidelity
    evaluate_batch : ``list[Params] -> list[result]``, a picklable module-level function run
        on the workers
    result_type : the result dataclass whose output fields become the dataset's variables
    optimise : whether ``groovewear optimise`` may use it (its results carry the groove's
        clearance margin and ``ball_unloaded_in_groove``)
    one_point_batches : a point costs seconds or more: the engine batches points one by one
    """

    name: str
    evaluate_batch: Callable[[Sequence[Any]], list[Any]]
    result_type: type
    optimise: bool = True
    one_point_batches: bool = False


#: fidelity -> (the function that imports the model and gives the result type, its options)
_REGISTRY: dict[str, tuple[Callable[[Sequence[Any]], list[Any]], Callable[[], type], dict]] = {
    "analytic": (_batch_analytic, _analytic_result, {}),
    "standin": (_batch_standin, _standin_result, {}),
    "dem": (_batch_dem, _dem_result, {"optimise": False, "one_point_batches": True}),
}
#: the registered fidelities, in order
EVALUATORS: tuple[str, ...] = tuple(_REGISTRY)


def get_evaluator(fidelity: str) -> Evaluator:
    """The evaluator of ``[model] fidelity``; its model is imported here, on the client, so a
    missing model is reported before any computation.

    Raises
    ------
    ConfigError
        Unknown fidelity, or its model cannot be imported.
    """
    if fidelity not in _REGISTRY:
        allowed = ", ".join(f'"{name}"' for name in _REGISTRY)
        raise ConfigError(f"model.fidelity: expected one of {allowed}, got {fidelity!r}")
    batch, result_type, options = _REGISTRY[fidelity]
    try:
        result = result_type()
    except ImportError as exc:
        raise ConfigError(
            f'model.fidelity = "{fidelity}": its model is not available ({exc})'
        ) from None
    return Evaluator(fidelity, batch, result, **options)
