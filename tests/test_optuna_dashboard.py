"""A study as optuna-dashboard (0.21, the dashboard extra) sees it, through its own server code
(its WSGI app, requests made in this process): the objectives' names, the flat and sortable
user attributes, the best trial it shows (feasible: under tpe groovewear tells an infeasible
design a penalty), and the constraints it cannot show (docs/clusters.md, "optuna-dashboard").

The stand-in's wear is a bowl whose centre is infeasible, so the trials nearest the centre have
the lowest wear and miss the unloaded-ball constraint: a dashboard that ranked the raw wear
would show one of them as its best.
"""

from __future__ import annotations

import json
import wsgiref.util

import pytest
from helpers import run_study, standin_study

from groovewear.optimise import best_trials
from groovewear.optimise._results import feasible
from groovewear.optimise._study import open_storage

optuna_dashboard = pytest.importorskip("optuna_dashboard")  # the test extra installs it


def _study(tmp_path, sampler: str = "tpe", n_trials: int = 30, **optimise):
    """The study ``dash`` (``optimise``: more [optimise] keys), run: (study, its config, its
    storage)."""
    raw = standin_study(
        {"span_deg": (12, 28), "width_mm": (2.2, 3.2), "edge_radius_mm": (0.15, 0.45)},
        [
            {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.5},
            {"speed_rpm": 4000, "radial_load_N": 2500, "weight": 0.5},
        ],
        sampler=sampler,
        n_trials=n_trials,
        seed=0,
        drop_margin_um=0.0,
        **optimise,
    )
    storage = str(tmp_path / "dash.journal")
    study, cfg = run_study(raw, "dash", storage)
    return study, cfg, storage


def _get(app, path: str) -> dict:
    env: dict = {}
    wsgiref.util.setup_testing_defaults(env)
    env["PATH_INFO"] = path
    status: list[str] = []
    body = b"".join(app(env, lambda s, headers, exc_info=None: status.append(s)))
    assert status == ["200 OK"], (status, body[:200])
    return json.loads(body)


def _detail(storage: str) -> dict:
    app = optuna_dashboard.wsgi(open_storage(storage))
    (summary,) = _get(app, "/api/studies")["study_summaries"]
    assert summary["study_name"] == "dash"
    return _get(app, f"/api/studies/{summary['study_id']}")


def _attrs(serialized: dict) -> dict[str, str]:
    return {a["key"]: a["value"] for a in serialized["user_attrs"]}


def test_the_dashboard_shows_names_attributes_and_a_feasible_best(tmp_path) -> None:
    study, cfg, storage = _study(tmp_path)
    detail = _detail(storage)
    assert detail["objective_names"] == ["wear_mass_mg"]
    sortable = {a["key"]: a["sortable"] for a in detail["union_user_attrs"]}
    for key in (
        "feasible",
        "wear_mass_mg",
        "min_margin_um",
        "margin_um_0",
        "margin_um_1",
        "constraint_geometry",
        "constraint_unloaded",
    ):
        assert sortable[key] is True, key
    trials = {t.number: t for t in study.get_trials()}
    infeasible_lower = 0
    for shown in detail["trials"]:
        t = trials[shown["number"]]
        attrs = _attrs(shown)
        assert attrs["feasible"] == ("1" if feasible(t) else "0")
        assert float(attrs["constraint_unloaded"]) == t.constraints["unloaded"]
        margins = t.user_attrs["evaluation"]["margins_um"]
        assert [float(attrs["margin_um_0"]), float(attrs["margin_um_1"])] == margins
        assert float(attrs["min_margin_um"]) == min(margins)
        wear = t.user_attrs["evaluation"]["objectives"][0]
        assert float(attrs["wear_mass_mg"]) == wear
        if not feasible(t):
            assert shown["values"][0] >= 10.0  # the penalty told, 10x the largest wear seen
        infeasible_lower += (
            not feasible(t) and wear < study.best_trial.user_attrs["evaluation"]["objectives"][0]
        )
    assert infeasible_lower > 0  # trials a raw-wear ranking would have put first
    # the best trial the dashboard shows is groovewear's best, feasible
    (best,) = best_trials(study, cfg)
    (shown_best,) = detail["best_trials"]
    assert shown_best["number"] == best.number and _attrs(shown_best)["feasible"] == "1"
    study_attrs = _attrs(detail)
    assert json.loads(study_attrs["best_feasible_trials"]) == [best.number]
    assert (
        float(study_attrs["best_feasible_wear_mass_mg"])
        == best.user_attrs["evaluation"]["objectives"][0]
    )
    # what 0.21 cannot show: it reads the pre-Optuna-5 constraints list, which is not written
    # (Optuna 5 would then read every constraint twice); the constraint_* attributes stand in
    assert all(shown["constraints"] == [] for shown in detail["trials"])
    assert set(best.constraints) == {"geometry", "unloaded"}


def test_a_pareto_study_shows_names_and_a_feasible_front(tmp_path) -> None:
    study, cfg, storage = _study(
        tmp_path,
        "nsga2",
        40,
        objectives=["wear_mass_mg", "groove_drop_um"],
        directions=["minimize", "maximize"],
    )
    detail = _detail(storage)
    assert detail["objective_names"] == ["wear_mass_mg", "groove_drop_um"]
    front = {t["number"] for t in detail["best_trials"]}
    assert front and all(_attrs(t)["feasible"] == "1" for t in detail["best_trials"])
    numbers = json.loads(_attrs(detail)["best_feasible_trials"])
    assert set(numbers) <= front and numbers == [t.number for t in best_trials(study, cfg)]
