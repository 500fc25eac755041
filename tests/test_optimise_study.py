"""Studies: exact budgets with several workers, crash recovery, resume, outputs."""

from __future__ import annotations

import re
import subprocess

import numpy as np
import optuna
import pytest
import xarray as xr
from conftest import REPO, cli_env, groovewear_cmd
from helpers import standin_study, toml_text
from optuna.trial import TrialState

from groovewear.optimise import run_optimisation
from groovewear.optimise._study import CRASH_ENV, DELAY_ENV, open_storage

SPACE = {"span_deg": (12, 28), "width_mm": (2.2, 3.4), "edge_radius_mm": (0.15, 0.45)}
CONDITIONS = [
    {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.5},
    {"speed_rpm": 4000, "radial_load_N": 2500, "weight": 0.5},
]


def _text(sampler="tpe", **optimise) -> str:
    """The study's config (``optimise``: more [optimise] keys)."""
    study = standin_study(
        SPACE, CONDITIONS, n_trials=10, sampler=sampler, seed=3, drop_margin_um=1.0, **optimise
    )
    return toml_text(study)


def _config(write_config, sampler="tpe", name="study.toml", **optimise):
    return write_config(_text(sampler, **optimise), name)


def _trials(journal, study="study"):
    return optuna.load_study(study_name=study, storage=open_storage(str(journal))).get_trials()


def _param_sets(trials):
    return [tuple(sorted(t.params.items())) for t in trials]


def test_two_processes_on_one_journal_run_exactly_n_trials(write_config, tmp_path):
    path = _config(write_config)
    journal = tmp_path / "two.journal"
    env = cli_env(**{DELAY_ENV: "0.15"})  # trials long enough for the processes to overlap
    # one study, two processes, each its own results file (one writer per output)
    procs = [
        subprocess.Popen(
            groovewear_cmd(
                "optimise",
                str(path),
                "--n-trials",
                "24",
                "--storage",
                str(journal),
                "--output",
                str(tmp_path / f"two-{i}.nc"),
            ),
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        for i in range(2)
    ]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err.decode()
    for i in range(2):  # both report the whole study
        with xr.open_dataset(tmp_path / f"two-{i}.nc") as ds:
            assert ds.sizes["trial"] == 24
    trials = _trials(journal)
    assert len(trials) == 24
    assert sorted(t.number for t in trials) == list(range(24))
    assert all(t.state == TrialState.COMPLETE for t in trials)
    assert len(set(_param_sets(trials))) == 24  # no duplicates
    pids = {t.user_attrs["worker"]["pid"] for t in trials}
    assert len(pids) == 2  # both processes took part
    assert {t.user_attrs["worker"]["pid"] for t in trials} == {p.pid for p in procs}


def test_dask_workers_share_one_study(write_config, tmp_path, capsys):
    path = _config(write_config)
    out = tmp_path / "dask.nc"
    report = run_optimisation(path, n_trials=12, workers=2, output=str(out))
    trials = _trials(out.with_suffix(".journal"))
    assert len(trials) == 12 and all(t.state == TrialState.COMPLETE for t in trials)
    assert len(set(_param_sets(trials))) == 12
    assert len({t.user_attrs["worker"]["pid"] for t in trials}) >= 1
    assert report.best and report.best[0].number in {t.number for t in trials}


def test_crashed_study_resumes_and_retries_the_lost_trial(write_config, tmp_path):
    path = _config(write_config, sampler="random")
    out = tmp_path / "crash.nc"
    journal = out.with_suffix(".journal")
    cmd = groovewear_cmd("optimise", str(path), "--output", str(out))
    crashed = subprocess.run(
        cmd, cwd=REPO, env=cli_env(**{CRASH_ENV: "5"}), capture_output=True, text=True, timeout=120
    )
    assert crashed.returncode == 3, crashed.stderr  # killed inside trial 5
    before = _trials(journal)
    assert [t.state for t in before] == [TrialState.COMPLETE] * 5 + [TrialState.RUNNING]
    lost = before[5].params

    lines = []
    run_optimisation(path, output=str(out), echo=lines.append)
    assert lines[0] == "failed 1 trial(s) left running by a dead worker and enqueued them again: 5"
    assert lines[1].endswith("5 of 10 trials done, running 5 more (random sampler)")
    after = _trials(journal)
    complete = [t for t in after if t.state == TrialState.COMPLETE]
    assert len(complete) == 10
    assert [t.state for t in after].count(TrialState.FAIL) == 1 and after[
        5
    ].state == TrialState.FAIL
    # the first five are untouched; the retry has the lost trial's parameters
    for old, new in zip(before[:5], after[:5], strict=True):
        assert (old.params, old.datetime_complete) == (new.params, new.datetime_complete)
    (retry,) = [t for t in after if t.system_attrs.get("failed_trial") == 5]
    assert retry.params == lost and retry.state == TrialState.COMPLETE
    assert len(after) == 11  # 5 + the failed one + its retry + 4 new

    # a finished study is reported, not rerun
    lines = []
    run_optimisation(path, output=str(out), echo=lines.append)
    assert "already has 10 of 10 trials: reporting it, running none" in lines[0]
    assert len(_trials(journal)) == 11
    ds = xr.load_dataset(out)
    assert ds.sizes["trial"] == 11
    assert int(ds["retry_of"].sel(trial=retry.number)) == 5
    assert int(ds["state"].sel(trial=5)) == int(TrialState.FAIL.value)


def test_resume_with_a_different_search_is_refused(write_config, tmp_path, capsys):
    from groovewear.sweeps.cli import main

    out = tmp_path / "r.nc"
    path = _config(write_config)
    assert main(["optimise", str(path), "--n-trials", "2", "--output", str(out)]) == 0
    capsys.readouterr()
    changed = write_config(_text("tpe").replace("high = 28", "high = 30"), "study.toml")
    assert main(["optimise", str(changed), "--n-trials", "4", "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(r"study 'study' in .*r\.journal was made by a different search", err)


def test_outputs_netcdf_csv_and_plots(write_config, tmp_path):
    path = _config(write_config)
    out = tmp_path / "res.nc"
    lines = []
    report = run_optimisation(path, n_trials=16, output=str(out), echo=lines.append)
    text = "\n".join(lines)
    (best,) = report.best
    assert f"best design\n  trial {best.number}: groove.span_deg=" in text
    # the best design re-evaluated at both operating points
    assert re.search(r"\n\s+6000\s+2000\s+0\.5\s", text) and re.search(
        r"\n\s+4000\s+2500\s+0\.5\s", text
    )

    ds = xr.load_dataset(out)  # plain xarray, no groovewear import needed to read it
    assert ds.sizes == {"trial": 16, "condition": 2, "best": 1}
    assert ds.attrs["Conventions"] == "CF-1.10"  # the one convention of every groovewear file
    assert ds["span_deg"].attrs["units"] == "degree" and ds["width_mm"].attrs["units"] == "mm"
    assert ds["wear_mass_mg"].attrs["units"] == "mg"
    wear = ds["wear_mass_mg"].values
    by = ds["wear_mass_mg_by_condition"].values
    np.testing.assert_allclose(wear, by @ np.array([0.5, 0.5]), rtol=1e-12)
    feasible = ds["feasible"].values == 1
    assert feasible.any() and (~feasible).any()
    np.testing.assert_array_equal(feasible, ds["constraint_unloaded"].values <= 0)
    best_i = int(np.argmax(ds["is_best"].values))
    assert ds["trial"].values[best_i] == best.number
    assert wear[best_i] == pytest.approx(np.min(wear[feasible]), rel=0)
    np.testing.assert_allclose(ds["best_wear_mass_mg"].values[0], by[best_i], rtol=1e-12)
    assert (ds["best_margin_um"].values >= 1.0).all()
    assert "[optimise.space.groove]" in ds.attrs["config"] or "[optimise]" in ds.attrs["config"]
    rows = out.with_suffix(".csv").read_text().splitlines()
    assert len(rows) == 17 and rows[0].startswith(
        "trial,span_deg,width_mm,edge_radius_mm,wear_mass_mg"
    )
    for name in ("history", "importances"):
        png = tmp_path / f"res_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_pareto_front_of_two_objectives(write_config, tmp_path):
    path = _config(
        write_config,
        "nsga2",
        objectives=["wear_mass_mg", "groove_drop_um"],
        directions=["minimize", "maximize"],
    )
    out = tmp_path / "pareto.nc"
    report = run_optimisation(path, n_trials=30, output=str(out), echo=lambda s: None)
    study = optuna.load_study(
        study_name="study", storage=open_storage(str(out.with_suffix(".journal")))
    )
    # optuna's feasible Pareto front is ours, less repeated designs
    ours = {tuple(sorted(t.params.items())) for t in report.best}
    assert ours == {tuple(sorted(t.params.items())) for t in study.best_trials}
    assert len(ours) == len(report.best)
    assert len(report.best) >= 2
    ds = xr.load_dataset(out)
    assert ds.sizes["best"] == len(report.best)
    assert ds["groove_drop_um"].attrs["direction"] == "maximize"
    assert (tmp_path / "pareto_pareto.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "pareto_history_groove_drop_um.png").is_file()


def test_timeout_stops_early_and_a_rerun_finishes_the_rest(write_config, tmp_path, monkeypatch):
    monkeypatch.setenv(DELAY_ENV, "0.2")
    path = _config(write_config)
    out = tmp_path / "t.nc"
    run_optimisation(path, n_trials=40, timeout=0.5, output=str(out), echo=lambda s: None)
    first = _trials(out.with_suffix(".journal"))
    assert 1 <= len(first) < 40
    monkeypatch.delenv(DELAY_ENV)
    lines = []
    run_optimisation(path, n_trials=40, output=str(out), echo=lines.append)
    assert lines[0].endswith(
        f"{len(first)} of 40 trials done, running {40 - len(first)} more (tpe sampler)"
    )
    after = _trials(out.with_suffix(".journal"))
    assert len(after) == 40 and all(t.state == TrialState.COMPLETE for t in after)
    assert [t.params for t in after[: len(first)]] == [t.params for t in first]


def test_same_seed_same_trials(write_config, tmp_path):
    path = _config(write_config)
    runs = []
    for name in ("a", "b"):
        out = tmp_path / f"{name}.nc"
        run_optimisation(path, n_trials=14, output=str(out), echo=lambda s: None)
        runs.append([t.params for t in _trials(out.with_suffix(".journal"))])
    assert runs[0] == runs[1]


def test_interrupted_trial_is_retried_on_rerun(write_config, tmp_path, monkeypatch):
    import groovewear.optimise._study as study_mod

    path = _config(write_config)
    out = tmp_path / "int.nc"
    real = study_mod.evaluate_design
    calls = []

    def interrupt_fourth(*args, **kw):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(study_mod, "evaluate_design", interrupt_fourth)
    with pytest.raises(KeyboardInterrupt):
        run_optimisation(path, output=str(out), echo=lambda s: None)
    before = _trials(out.with_suffix(".journal"))
    assert [t.state for t in before] == [TrialState.COMPLETE] * 3 + [
        TrialState.FAIL,
        TrialState.WAITING,
    ]
    monkeypatch.setattr(study_mod, "evaluate_design", real)
    run_optimisation(path, output=str(out), echo=lambda s: None)
    after = _trials(out.with_suffix(".journal"))
    assert sum(t.state == TrialState.COMPLETE for t in after) == 10 and len(after) == 11
    assert after[4].system_attrs["failed_trial"] == 3 and after[4].params == before[3].params


def test_scheduler_address_runs_the_study_on_that_cluster(write_config, tmp_path, dask_client):
    path = _config(write_config)
    out = tmp_path / "sched.nc"
    address = dask_client.scheduler.address
    run_optimisation(path, n_trials=8, scheduler=address, output=str(out), echo=lambda s: None)
    trials = _trials(out.with_suffix(".journal"))
    assert len(trials) == 8 and all(t.state == TrialState.COMPLETE for t in trials)
    assert len(set(_param_sets(trials))) == 8
    worker_pids = set(dask_client.run(__import__("os").getpid).values())
    assert {t.user_attrs["worker"]["pid"] for t in trials} <= worker_pids


def test_a_repeated_design_reuses_the_first_result(write_config, tmp_path):
    from groovewear.optimise import open_study, parse_optimise, work
    from groovewear.optimise._study import WorkerSpec
    from groovewear.sweeps.config import load_config

    path = _config(write_config)
    raw = load_config(path)
    cfg = parse_optimise(raw, str(path))
    journal = str(tmp_path / "dup.journal")
    study, _ = open_study(raw, str(path), cfg, journal, "dup")
    design = {"groove.span_deg": 18.0, "groove.width_mm": 3.1, "groove.edge_radius_mm": 0.25}
    study.enqueue_trial(design)
    study.enqueue_trial(design)
    work(WorkerSpec(raw, cfg, journal, "dup", 2, None))
    first, second = study.get_trials()
    assert first.params == second.params == design
    assert second.user_attrs["evaluation"]["reused_from"] == 0
    assert second.values == first.values and second.constraints == first.constraints
    assert "reused_from" not in first.user_attrs["evaluation"]
