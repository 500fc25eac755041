"""The duty-cycle objective and the constraints, against closed forms of the stand-in."""

from __future__ import annotations

import math

import pytest

from groovewear.model.groove import groove_geometry
from groovewear.model.parameters import Params
from groovewear.model.standin import approach_um, standin_wear_mg
from groovewear.optimise import clearance_margin_um, evaluate_design, parse_optimise
from groovewear.optimise._objective import evaluator_for
from groovewear.sweeps.config import Config

RAW = {
    "model": {"fidelity": "standin"},
    "operating": {"duration_h": 3.0},
    "optimise": {
        "drop_margin_um": 2.0,
        "objectives": ["wear_mass_mg", "groove_drop_um"],
        "directions": ["minimize", "maximize"],
        "space": {
            "groove": {"span_deg": {"low": 12, "high": 36}, "width_mm": {"low": 2, "high": 3.5}}
        },
        "conditions": [
            {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.25},
            {"speed_rpm": 3000, "radial_load_N": 3000, "weight": 0.75, "duration_h": 1.5},
        ],
    },
}


def _evaluate(raw, values):
    config = Config.from_raw(raw)
    cfg = parse_optimise(config)
    return evaluate_design(config, values, cfg, evaluator_for(config))


def test_objective_is_the_weighted_sum_over_the_duty_cycle():
    ev = _evaluate(RAW, {"groove.span_deg": 18.0, "groove.width_mm": 3.2})
    w1 = standin_wear_mg(6000, 2000, 18.0, 3.2, 0.2)  # 3 h
    w2 = standin_wear_mg(3000, 3000, 18.0, 3.2, 0.2) * 1.5 / 3.0  # duration_h = 1.5
    assert ev.per_condition["wear_mass_mg"] == pytest.approx([w1, w2], rel=1e-12)
    assert ev.objectives[0] == pytest.approx(0.25 * w1 + 0.75 * w2, rel=1e-12)
    drop_um = groove_geometry(Params().with_(groove={"width": 3.2e-3})).drop * 1e6
    assert ev.objectives[1] == pytest.approx(drop_um, rel=1e-12)  # weights sum to 1


def test_unloaded_constraint_is_margin_minus_the_worst_clearance():
    ev = _evaluate(RAW, {"groove.span_deg": 18.0, "groove.width_mm": 3.2})
    drop_um = groove_geometry(Params().with_(groove={"width": 3.2e-3})).drop * 1e6
    margins = [drop_um - approach_um(2000), drop_um - approach_um(3000)]
    assert ev.margins_um == pytest.approx(margins, rel=1e-12)
    assert ev.unloaded_violation == pytest.approx(2.0 - min(margins), rel=1e-12)
    assert ev.geometry_violation == 0.0
    assert ev.feasible == (min(margins) >= 2.0)


def test_ball_loaded_in_the_groove_is_infeasible():
    ev = _evaluate(RAW, {"groove.span_deg": 18.0, "groove.width_mm": 2.2})
    assert not any(r.ball_unloaded_in_groove for r in ev.results)
    assert ev.unloaded_violation > 2.0  # margin negative
    assert not ev.feasible


def test_infeasible_geometry_has_geometry_violation_one():
    raw = {**RAW, "groove": {"depth_mm": 0.01}}  # the ball reaches the recess floor
    ev = _evaluate(raw, {"groove.span_deg": 18.0, "groove.width_mm": 3.2})
    assert ev.status == ["infeasible", "infeasible"]
    assert ev.constraints == {"geometry": 1.0, "unloaded": 1.0}
    assert all(math.isnan(v) for v in ev.objectives)


@pytest.mark.parametrize(
    "width_mm, load_N", [(2.5, 2000.0), (3.0, 2000.0), (3.0, 3000.0), (3.3, 3000.0)]
)
def test_analytic_margin_sign_matches_the_model(width_mm, load_N):
    """The continuous margin computed for the analytic model says 'unloaded' exactly when
    model.evaluate does (docs/model.md section 3)."""
    from groovewear.model import evaluate

    p = Params().with_(groove={"width": width_mm * 1e-3}, operating={"radial_load": load_N})
    p = p.with_(numerics={"layers": 2, "cage_steps": 12})
    margin = clearance_margin_um(p, "analytic")
    assert math.isfinite(margin) and abs(margin) > 0.1
    assert (margin > 0) == evaluate(p).ball_unloaded_in_groove
    # the margin falls with load (a larger approach) and rises with width (a larger drop)
    heavier = clearance_margin_um(p.with_(operating={"radial_load": load_N * 1.2}), "analytic")
    wider = clearance_margin_um(p.with_(groove={"width": (width_mm + 0.1) * 1e-3}), "analytic")
    assert heavier < margin < wider


def test_margin_objective_is_the_smallest_margin():
    raw = {
        **RAW,
        "optimise": {**RAW["optimise"], "objectives": ["wear_mass_mg", "clearance_margin_um"]},
    }
    ev = _evaluate(raw, {"groove.span_deg": 18.0, "groove.width_mm": 3.2})
    drop_um = groove_geometry(Params().with_(groove={"width": 3.2e-3})).drop * 1e6
    assert ev.objectives[1] == pytest.approx(drop_um - approach_um(3000), rel=1e-12)
    assert ev.per_condition["clearance_margin_um"] == ev.margins_um
