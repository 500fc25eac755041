"""The notebook API (sweeps/api.py): docs/api.md's examples, run as they are, and its edges.

Every fenced ``python`` block of docs/api.md runs, in order and in one namespace, in an empty
folder: the documentation cannot drift from the API.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "api.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_the_doc_has_examples_of_every_function() -> None:
    code = "\n".join(python_blocks(DOC.read_text()))
    for name in ("run_sweep", "run_optimisation", "open_results", "argmin", "select", "client="):
        assert f"{name}" in code, name


def test_the_docs_examples_run(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__main__"}  # as a script run with python (the guard)
    blocks = python_blocks(DOC.read_text())
    # every block that starts a sweep, a study or a cluster runs under the guard a script needs
    starts = ("run_sweep(", "run_optimisation(", "LocalCluster(")
    for block in blocks:
        if any(s in block for s in starts):
            assert 'if __name__ == "__main__":' in block, block
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/api.md block {i + 1}", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "tiny.nc {'speed_rpm': 2, 'span_deg': 3" in printed
    assert (tmp_path / "tiny.nc").is_file() and (tmp_path / "from-config.nc").is_file()
    assert (tmp_path / "study.nc").is_file() and (tmp_path / "study.csv").is_file()
    ds = namespace["ds"]
    assert ds.sizes["span_deg"] == 2 and "speed_rpm" not in ds.dims


def _tiny() -> dict:
    return {
        "model": {"fidelity": "standin"},
        "sweep": {"groove": {"span_deg": [12, 30]}},
    }


def test_run_sweep_returns_the_file_it_wrote(tmp_path, monkeypatch) -> None:
    import xarray as xr

    import groovewear

    monkeypatch.chdir(tmp_path)
    lines: list[str] = []
    ds = groovewear.run_sweep(_tiny(), workers=1, echo=lines.append)
    out = tmp_path / "results" / "sweep.nc"  # the default for a config not read from a file
    assert ds.encoding["source"] == str(Path("results") / "sweep.nc") and out.is_file()
    assert lines == [lines[0]] and lines[0].startswith("wrote results/sweep.nc: 2 points: 2 ok")
    with xr.open_dataset(out) as disk:
        assert ds["wear_mass_mg"].values.tolist() == disk["wear_mass_mg"].values.tolist()
    assert ds["wear_mass_mg"].values[0] != ds["wear_mass_mg"].values[1]
    # like the command, an existing file is refused unless asked
    from groovewear.sweeps.errors import ConfigError

    with pytest.raises(ConfigError, match="results/sweep.nc"):
        groovewear.run_sweep(_tiny(), workers=1, echo=None)
    lazy = groovewear.run_sweep(_tiny(), workers=1, overwrite=True, load=False, echo=None)
    try:
        assert lazy["wear_mass_mg"].values.tolist() == ds["wear_mass_mg"].values.tolist()
    finally:
        lazy.close()


def test_run_sweep_bad_input_names_the_key(tmp_path, monkeypatch) -> None:
    import groovewear
    from groovewear.sweeps.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"groove\.width_mm"):
        groovewear.run_sweep(_tiny(), overrides=["groove.width_mm=-1"], output="x.nc")
    with pytest.raises(ConfigError, match="^config: expected a TOML file's path"):
        groovewear.run_sweep(42)  # type: ignore[arg-type]
    assert not (tmp_path / "x.nc").exists()


def test_run_sweep_and_the_command_share_the_bounds_and_the_output_rule(
    tmp_path, monkeypatch, capsys
) -> None:
    """run_sweep and ``groovewear sweep`` take one path (sweeps.runner.execute_sweep): the
    workers' bound, the default output's wording and the config-is-the-output refusal are the
    command's for the API too, in its keywords' names, before any work."""
    import groovewear
    from groovewear.sweeps.cli import main
    from groovewear.sweeps.config import load_config
    from groovewear.sweeps.errors import ConfigError

    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"^workers 0: must be an integer between 1 and 512$"):
        groovewear.run_sweep(_tiny(), workers=0, echo=None)
    with pytest.raises(ConfigError, match=r"^batch_size -1: must be >= 0 \(0: chosen\)$"):
        groovewear.run_sweep(_tiny(), batch_size=-1, echo=None)
    with pytest.raises(ConfigError, match=r"^client and scheduler: give one"):
        groovewear.run_sweep(_tiny(), client=object(), scheduler="tcp://h:8786", echo=None)
    assert not (tmp_path / "results").exists()  # refused before the default folder is made
    config = tmp_path / "tiny.toml"
    config.write_text('[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = [12, 30]\n')
    # the config as its own output: refused by the API as by the command
    with pytest.raises(ConfigError, match=r"is config .*tiny\.toml, an input of this command"):
        groovewear.run_sweep(load_config(config), output=config, overwrite=True, echo=None)
    assert main(["sweep", str(config), "--workers", "0"]) == 2
    assert capsys.readouterr().err.strip() == (
        "groovewear sweep: --workers 0: must be an integer between 1 and 512"
    )
    # the default output is worded "output ..." by both (not "<config>: output.path =")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "sweep.nc").write_text("not mine")
    with pytest.raises(ConfigError, match=r"^output results/sweep\.nc: "):
        groovewear.run_sweep(_tiny(), workers=1, echo=None)


def test_the_sweep_command_runs_through_the_shared_path(tmp_path, monkeypatch, capsys) -> None:
    """``groovewear sweep`` hands its options to sweeps.runner.execute_sweep, named as options."""
    from types import SimpleNamespace

    from groovewear.sweeps import runner
    from groovewear.sweeps.cli import main

    calls = []

    def execute_sweep(config, **options):
        calls.append((config, options))
        return SimpleNamespace(summary=lambda: "wrote x", failed=0, n_points=2), Path("x.nc")

    monkeypatch.setattr(runner, "execute_sweep", execute_sweep)
    argv = ["sweep", "c.toml", "--workers", "3", "--batch-size", "4", "-o", "o.nc", "--quiet"]
    assert main([*argv, "--set", "groove.span_deg=30"]) == 0
    assert capsys.readouterr().out == "wrote x\n"
    ((config, options),) = calls
    assert config == "c.toml" and options["names"] == runner.CLI_NAMES
    assert (options["workers"], options["batch_size"], options["output"]) == (3, 4, "o.nc")
    assert options["overrides"] == ["groove.span_deg=30"] and options["progress"] is False


def test_run_optimisation_uses_the_given_client(tmp_path, monkeypatch) -> None:
    """The trials run on the client's workers (one worker loop each); the client stays open."""
    from dask.distributed import Client, LocalCluster

    import groovewear

    monkeypatch.chdir(tmp_path)
    config = {
        "model": {"fidelity": "standin"},
        "optimise": {
            "n_trials": 6,
            "seed": 0,
            "space": {"groove": {"span_deg": {"low": 12, "high": 28}}},
            "conditions": [{"speed_rpm": 6000, "radial_load_N": 2000}],
        },
    }
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False) as cluster:
        with Client(cluster) as client:
            report = groovewear.run_optimisation(
                config, client=client, output="c.nc", echo=lambda line: None
            )
            assert client.status == "running"
    import optuna

    from groovewear.optimise._study import open_storage

    study = optuna.load_study(study_name="groovewear", storage=open_storage("c.journal"))
    assert len(study.trials) == 6 and study.user_attrs["workers_started"] == 2
    assert report.paths["netcdf"] == Path("c.nc")
    from groovewear.sweeps.errors import ConfigError

    with pytest.raises(ConfigError, match="^client and scheduler: give one"):
        groovewear.run_optimisation(config, client=object(), scheduler="tcp://x:1")
