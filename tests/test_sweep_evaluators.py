"""The contract of every registered evaluator (sweeps/evaluators.py), as
tests/test_optimise_samplers.py holds every sampler to its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groovewear.sweeps.config import Config
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.evaluators import EVALUATORS, get_evaluator
from groovewear.sweeps.registry import STATUS_CODES, output_specs

#: the DEM on a very coarse reduced region (tests/test_dem_sweep.py's): about a second a point
DEM = {
    "preset": "reduced",
    "particle_diameter_mm": 0.08,
    "depth_mm": 0.17,
    "mass_scaling": 1000.0,
    "pass_bins": 5,
}
#: a point every evaluator computes
OK = {"model": {"layers": 4, "dem": DEM}}
#: the recess (0.01 mm) shallower than the ball's drop into it (25.6 um): infeasible everywhere
INFEASIBLE = {"model": {"layers": 4, "dem": DEM}, "groove": {"depth_mm": 0.01}}
#: outputs that measure the run, not the point (the DEM's timings)
TIMINGS = ("wall_time_s", "cpu_time_s", "particle_steps_per_s")


def _params(fidelity: str, raw: dict):
    raw = {**raw, "model": {**raw["model"], "fidelity": fidelity}}
    return Config.from_raw(raw).params


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


def test_the_registry_holds_the_three_fidelities_of_the_config():
    from groovewear.sweeps.tables import ModelTable

    assert EVALUATORS == ("analytic", "standin", "dem")
    assert set(ModelTable.model_fields["fidelity"].annotation.__args__) == set(EVALUATORS)
    assert [get_evaluator(n).optimise for n in EVALUATORS] == [True, True, False]
    with pytest.raises(ConfigError, match=r'model.fidelity: expected one of "analytic", "standin"'):
        get_evaluator("fem")


@pytest.mark.parametrize("fidelity", EVALUATORS)
def test_evaluator_contract(fidelity):
    evaluator = get_evaluator(fidelity)
    assert evaluator.name == fidelity
    specs = output_specs(profiles=False, result_type=evaluator.result_type)
    assert specs, "an evaluator declares its outputs"
    for spec in specs:  # every output carries its units and long name
        assert spec.units and spec.long_name and spec.dtype in ("f8", "bool"), spec
    ok, bad = _params(fidelity, OK), _params(fidelity, INFEASIBLE)

    # the infeasible point is a status, not an exception
    batch = evaluator.evaluate_batch([ok, bad])
    assert len(batch) == 2
    assert [r.status for r in batch] == ["ok", "infeasible"]
    assert all(r.status in STATUS_CODES for r in batch)
    assert "drop" in batch[1].message or "floor" in batch[1].message
    for result in batch:  # the result type's outputs, and they only
        assert isinstance(result, evaluator.result_type)
        assert all(hasattr(result, s.name) for s in specs)
    assert all(
        math.isnan(getattr(batch[1], s.name)) for s in specs if s.dims == () and s.dtype == "f8"
    )
    finite = [s for s in specs if s.dims == () and s.dtype == "f8"]
    assert any(
        math.isfinite(getattr(batch[0], s.name)) and getattr(batch[0], s.name) > 0 for s in finite
    )

    # a batch equals its points one by one, and the same input gives the same output
    one_by_one = [evaluator.evaluate_batch([p])[0] for p in (ok, bad)]
    for a, b in zip(batch, one_by_one, strict=True):
        assert a.status == b.status and a.message == b.message
        for s in specs:
            if s.name not in TIMINGS:
                assert _same(getattr(a, s.name), getattr(b, s.name)), (fidelity, s.name)
