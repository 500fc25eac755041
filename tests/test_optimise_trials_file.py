"""The optimiser's trials file is a groovewear dataset over the dimension ``trial``:
``groovewear query`` and ``groovewear plot`` read it like a sweep's results, its ``status``
saying which trials are ok (complete and feasible)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import xarray as xr
from conftest import run_cli_here
from helpers import standin_study, toml_text

from groovewear.optimise import run_optimisation
from groovewear.sweeps.query import open_results

CONFIG = toml_text(
    standin_study(
        {"span_deg": (12, 28), "width_mm": (2.2, 3.2)},
        [{"speed_rpm": 6000, "radial_load_N": 2000}],
        sampler="tpe",
        n_trials=20,
        seed=0,
        drop_margin_um=0.0,
    )
)


@pytest.fixture(scope="module")
def trials_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trials")
    (folder / "study.toml").write_text(CONFIG)
    report = run_optimisation(
        str(folder / "study.toml"), output=str(folder / "study.nc"), echo=lambda s: None
    )
    return folder, folder / "study.nc", report


def test_the_trials_file_has_a_status_per_trial(trials_file) -> None:
    _, path, report = trials_file
    with open_results(path) as ds:  # accepted as a groovewear dataset
        status = ds["status"].values
        assert ds["status"].attrs["flag_meanings"] == "ok infeasible error"
        np.testing.assert_array_equal(status == 0, ds["feasible"].values == 1)
        assert (status == 1).any() and (status == 0).any()  # both kinds among 20 trials
        infeasible = ds["message"].values[status == 1]
        assert all(m.startswith("constraint not met: unloaded = ") for m in infeasible)
        assert all(m == "" for m in ds["message"].values[status == 0])
    rows = list(csv.DictReader(open(path.with_suffix(".csv"))))
    assert {r["status"] for r in rows} == {"ok", "infeasible"}


def test_query_reads_the_trials_file(trials_file) -> None:
    folder, path, report = trials_file
    proc = run_cli_here("query", str(path), "--var", "wear_mass_mg", "--format", "json", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["units"] == {"trial": "1", "wear_mass_mg": "mg"}  # trial: an index, units 1 (CF)
    with xr.open_dataset(path) as ds:
        assert [r["trial"] for r in doc["rows"]] == ds["trial"].values.tolist()
        assert [r["wear_mass_mg"] for r in doc["rows"]] == ds["wear_mass_mg"].values.tolist()
    # the best feasible trial, as the optimiser reported it
    proc = run_cli_here(
        "query", str(path), "--argmin", "wear_mass_mg", "--over", "trial", "--var", "span_deg",
        "--format", "csv", cwd=folder,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    header, row = proc.stdout.splitlines()
    assert header == "trial_at_min,wear_mass_mg_min,span_deg_at_min,excluded"
    (best,) = report.best
    values = row.split(",")
    assert float(values[0]) == best.number  # a float: NaN where no trial is ok
    assert float(values[1]) == best.user_attrs["evaluation"]["objectives"][0]
    assert float(values[2]) == best.params["groove.span_deg"]
    with xr.open_dataset(path) as ds:
        assert int(values[3]) == int((ds["status"] != 0).sum()) > 0
    assert "points not ok were left out" in proc.stderr


def test_plot_reads_the_trials_file(trials_file) -> None:
    folder, path, _ = trials_file
    out = folder / "history.png"
    proc = run_cli_here(
        "plot", str(path), "--x", "trial", "--y", "wear_mass_mg", "--out", str(out), cwd=folder
    )
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with xr.open_dataset(path) as ds:
        ok = int((ds["status"] == 0).sum())
    assert f"line plot of wear_mass_mg over trial, {ok} points" in proc.stdout


def test_query_names_a_trial_variable_it_lacks(trials_file) -> None:
    folder, path, _ = trials_file
    proc = run_cli_here("query", str(path), "--var", "speed_rpm", cwd=folder)
    assert proc.returncode == 2
    assert proc.stderr.startswith("groovewear query: --var speed_rpm: unknown variable; valid: ")
    assert proc.stderr.count("\n") == 1


def test_an_older_trials_file_is_refused_with_what_to_do(trials_file, tmp_path) -> None:
    folder, path, _ = trials_file
    old = tmp_path / "old.nc"
    with xr.open_dataset(path) as ds:
        ds.drop_vars(["status", "message"]).to_netcdf(old)
    proc = run_cli_here("query", str(old), cwd=folder)
    assert proc.returncode == 2
    assert proc.stderr == (
        f"groovewear query: {old}: the trials file of the optimisation study 'study' written "
        "by a groovewear optimise before trials files had a status variable; rerun the same "
        "groovewear optimise command to rewrite it (it runs no trial twice), or read it with "
        f"xarray.open_dataset or as {old.with_suffix('')}.csv\n"
    )
