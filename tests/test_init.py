"""``groovewear init [DIR]``: the example configs are package data and init writes them out.

A wheel install has no configs/ folder beside it; ``groovewear init`` writes the shipped
configs to DIR/configs/ and makes DIR/results/, where their paths point, so that the README's
``groovewear sweep configs/quick.toml`` runs from DIR. The end-to-end check from a wheel in a
fresh environment is tests/test_packaging.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from groovewear.sweeps.cli import main
from groovewear.sweeps.cli.init import example_configs, write_examples
from groovewear.sweeps.config import get_path, load_config
from groovewear.sweeps.errors import ConfigError

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted(p.name for p in (REPO / "configs").glob("*.toml"))


def test_the_package_data_are_the_repositorys_configs() -> None:
    configs = example_configs()
    assert list(configs) == SHIPPED
    assert {"quick.toml", "paper-a-tests.toml", "overnight.toml", "optimise-groove.toml"} <= set(
        configs
    )
    for name, text in configs.items():
        assert text == (REPO / "configs" / name).read_text(encoding="utf-8"), name


def test_init_writes_the_configs_and_the_results_folder(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "project"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    written = sorted(p.name for p in (tmp_path / "project" / "configs").iterdir())
    assert written == SHIPPED
    for name in SHIPPED:
        text = (tmp_path / "project" / "configs" / name).read_text(encoding="utf-8")
        assert text == (REPO / "configs" / name).read_text(encoding="utf-8")
    assert (tmp_path / "project" / "results").is_dir()
    lines = out.splitlines()
    assert lines[: len(SHIPPED)] == [f"wrote {Path('project') / 'configs' / n}" for n in SHIPPED]
    assert lines[-1] == "next: cd project && groovewear sweep configs/quick.toml"


def test_init_defaults_to_the_current_folder(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["init"]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "configs" / "quick.toml").is_file()
    assert out.splitlines()[-1] == "next: groovewear sweep configs/quick.toml"


def test_every_written_config_loads_and_its_output_folder_exists_from_dir(
    tmp_path: Path, monkeypatch
) -> None:
    write_examples(tmp_path)
    monkeypatch.chdir(tmp_path)  # the configs' paths are relative to where the command runs
    for name in SHIPPED:
        raw = load_config(Path("configs") / name)
        output = Path(get_path(raw, "output.path") or Path("results") / f"{Path(name).stem}.nc")
        assert output.parent.is_dir(), f"{name}: {output.parent} does not exist"


def test_an_existing_file_is_refused_naming_it_and_nothing_is_written(
    tmp_path: Path, capsys
) -> None:
    target = tmp_path / "configs"
    target.mkdir()
    mine = target / SHIPPED[-1]
    mine.write_text("# my own config\n")
    code = main(["init", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"groovewear init: {mine}: file exists; pass --overwrite to replace it\n"
    assert mine.read_text() == "# my own config\n"
    assert sorted(p.name for p in target.iterdir()) == [SHIPPED[-1]]  # none of the others


def test_force_overwrites(tmp_path: Path, capsys) -> None:
    write_examples(tmp_path)
    quick = tmp_path / "configs" / "quick.toml"
    quick.write_text("# edited\n")
    assert main(["init", str(tmp_path), "--force"]) == 0
    assert quick.read_text(encoding="utf-8") == (REPO / "configs" / "quick.toml").read_text(
        encoding="utf-8"
    )


@pytest.mark.parametrize("where", ["", "configs", "results"])
def test_a_file_in_the_way_is_refused_naming_it(tmp_path: Path, where: str) -> None:
    directory = tmp_path / "dir"
    if where:
        directory.mkdir()
    blocker = directory / where if where else directory
    blocker.write_text("a file\n")
    with pytest.raises(ConfigError, match=f"^{blocker}: exists and is not a folder$"):
        write_examples(directory)
    assert blocker.read_text() == "a file\n"
