"""Contract test: every sampler finds the stand-in's known constrained optimum.

The stand-in's wear is a quadratic bowl centred at span 20 deg, width 2.5 mm, edge radius
0.3 mm; the unloaded-ball constraint (drop >= approach at 2000 N) cuts it at width w* = 2.7001 mm,
so the constrained optimum (model.standin.constrained_optimum) sits on the constraint, with wear
f* = 1 + (w* - 2.5)^2 = 1.04005 mg.

Tolerance (one for all samplers, random search included): the best trial is feasible, its
wear is within 7 % of f*, and |span - 20| <= 2.5 deg, |width - w*| <= 0.05 mm,
|edge radius - 0.3| <= 0.04 mm. Infeasible trials are recorded, never best.
"""

from __future__ import annotations

import importlib.util
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers import run_study, standin_study

from groovewear.model.standin import constrained_optimum, standin_wear_mg
from groovewear.optimise import SAMPLERS, best_trials, parse_optimise
from groovewear.sweeps.config import Config

TRIALS = {"tpe": 120, "nsga2": 200, "cmaes": 150, "random": 600, "gp": 14}


@pytest.fixture
def fast_dir():
    """A scratch folder in memory when the machine has /dev/shm (the journal fsyncs every
    write; on a disk that dominates a study of the stand-in)."""
    base = "/dev/shm" if Path("/dev/shm").is_dir() else None
    path = Path(tempfile.mkdtemp(prefix="gw-optimise-", dir=base))
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _raw(sampler: str) -> dict:
    return standin_study(
        {"span_deg": (12, 28), "width_mm": (2.2, 3.2), "edge_radius_mm": (0.15, 0.45)},
        [{"speed_rpm": 6000, "radial_load_N": 2000, "weight": 1.0}],
        sampler=sampler,
        n_trials=TRIALS[sampler],
        seed=0,
        drop_margin_um=0.0,
    )


def test_trial_budgets_cover_every_sampler():
    assert set(TRIALS) == set(SAMPLERS)


# optuna's GPSampler needs torch, which only the gp extra installs; .ci/run runs the gp case in
# its own step with that extra, where a skip fails the run
NEEDS_TORCH = pytest.mark.skipif(
    importlib.util.find_spec("torch") is None, reason="needs torch: pip install -e '.[gp]'"
)
CASES = [
    pytest.param(s, id=s, marks=[pytest.mark.gp, NEEDS_TORCH]) if s == "gp" else s for s in SAMPLERS
]


@pytest.mark.parametrize("sampler", CASES)
def test_sampler_finds_the_constrained_optimum(sampler, fast_dir):
    study, cfg = run_study(_raw(sampler), "contract", str(fast_dir / "study.journal"))

    trials = study.get_trials()
    assert len(trials) == cfg.n_trials
    (best,) = best_trials(study, cfg)
    assert all(v <= 0 for v in best.constraints.values())
    opt = constrained_optimum()
    f_star = standin_wear_mg(6000, 2000, **opt)
    assert f_star == pytest.approx(1.04005, abs=1e-5)
    wear = best.user_attrs["evaluation"]["objectives"][0]
    assert f_star - 1e-9 <= wear <= 1.07 * f_star
    p = best.params
    assert abs(p["groove.span_deg"] - opt["span_deg"]) <= 2.5
    assert abs(p["groove.width_mm"] - opt["width_mm"]) <= 0.05
    assert abs(p["groove.edge_radius_mm"] - opt["edge_radius_mm"]) <= 0.04
    # optuna's own notion of the best agrees (it too skips infeasible trials)
    assert study.best_trial.number == best.number
    # infeasible trials are recorded with their constraint values, and none is the best
    infeasible = [t for t in trials if t.constraints["unloaded"] > 0]
    assert infeasible
    assert all(t.user_attrs["evaluation"]["feasible"] is False for t in infeasible)
    assert best.number not in {t.number for t in infeasible}


def test_the_constraint_is_active_at_the_optimum():
    """The bowl's centre (width 2.5 mm) is infeasible, so a sampler that ignored the
    constraint would report it instead of w*."""
    from groovewear.optimise import evaluate_design
    from groovewear.optimise._objective import evaluator_for

    raw = Config.from_raw(_raw("tpe"))
    cfg = parse_optimise(raw)
    evaluator = evaluator_for(raw)
    centre = {"groove.span_deg": 20.0, "groove.width_mm": 2.5, "groove.edge_radius_mm": 0.3}
    ev = evaluate_design(raw, centre, cfg, evaluator)
    assert ev.objectives[0] == pytest.approx(1.0, rel=1e-12)
    assert ev.unloaded_violation > 0
    at_opt = evaluate_design(
        raw, {f"groove.{k}": v for k, v in constrained_optimum().items()}, cfg, evaluator
    )
    assert at_opt.unloaded_violation == pytest.approx(0.0, abs=1e-6)
