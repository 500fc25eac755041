"""Packaging (issue 15): what a ``pip install`` from the wheel gives a user who has no clone.

- every package folder is in the wheel, the root package ``groovewear`` (``python -m
  groovewear``) and the example configs (the data package ``groovewear.configs``) included;
- the metadata carry the license, classifiers, keywords and project URLs;
- the wheel, installed in a fresh environment, runs ``groovewear init`` and the README's quick
  sweep from a folder that is not a clone;
- the declared lower bounds are the ones .ci/constraints-lowest.txt pins (the CI installs them and
  runs a smoke subset on them), and the ``test`` extra brings no torch (the ``gp`` extra does);
- the Dask dashboard whose link every sweep prints answers with its page.

The fresh environment sees the current one's dependencies through a ``.pth`` file naming a folder
of links to its site-packages with groovewear's own entries left out, so nothing is downloaded and
the groovewear it imports is the wheel's alone.
"""

from __future__ import annotations

import email
import os
import re
import subprocess
import sys
import sysconfig
import tomllib
import urllib.request
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
SOURCES = ["pyproject.toml", "README.md", "LICENSE", "model", "sweeps", "optimise", "configs"]
CONFIGS = sorted(p.name for p in (REPO / "configs").glob("*.toml"))


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    return env


def _run(argv: list[str | Path], cwd: Path, timeout: float = 600, **extra: str):
    proc = subprocess.run(
        [str(a) for a in argv],
        cwd=cwd,
        env={**_env(), **extra},
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert proc.returncode == 0, f"{argv}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


def _copy_sources(dest: Path) -> Path:
    """The files a wheel is built from, copied so that the build leaves the work tree alone."""
    import shutil

    dest.mkdir()
    for name in SOURCES:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dest / name)
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    src = _copy_sources(tmp / "src")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp / "dist", src], tmp)
    (built,) = (tmp / "dist").glob("groovewear-*.whl")
    return built


def _wheel_metadata(wheel: Path) -> email.message.Message:
    with zipfile.ZipFile(wheel) as zf:
        (name,) = [n for n in zf.namelist() if n.endswith(".dist-info/METADATA")]
        return email.message_from_string(zf.read(name).decode("utf-8"))


def _package_folders() -> dict[str, Path]:
    """Every folder holding an __init__.py, by the import name package-dir gives it."""
    mapping = PYPROJECT["tool"]["setuptools"]["package-dir"]
    found: dict[str, Path] = {}
    for name, folder in mapping.items():
        root = REPO / folder
        found[name] = root
        for init in root.rglob("__init__.py"):
            rel = init.parent.relative_to(root)
            if rel.parts and "__pycache__" not in rel.parts:
                sub = ".".join((name, *rel.parts))
                # a folder that is itself mapped (sweeps/_root -> groovewear) is not a subpackage
                if init.parent not in [REPO / f for f in mapping.values()]:
                    found[sub] = init.parent
    return found


def test_every_package_folder_is_listed_in_pyproject() -> None:
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    assert listed == set(_package_folders())


def test_the_wheel_holds_every_module_the_configs_and_the_root_package(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {"groovewear/__init__.py", "groovewear/__main__.py"}
    expected |= {f"groovewear/configs/{n}" for n in CONFIGS}
    expected |= {"groovewear/model/data/paper_a_tests.csv"}
    for package, folder in _package_folders().items():
        base = package.replace(".", "/")
        expected |= {f"{base}/{p.name}" for p in folder.glob("*.py")}
    assert expected <= names, sorted(expected - names)
    assert not any(n.startswith("groovewear/sweeps/_root") for n in names)
    assert not any(n.endswith((".pyc", ".nbi", ".nbc")) for n in names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)


def test_the_metadata_carry_license_classifiers_and_urls(wheel: Path) -> None:
    meta = _wheel_metadata(wheel)
    assert meta["Name"] == "groovewear"
    assert meta["License-Expression"] == "MIT"
    assert meta.get_all("License-File") == ["LICENSE"]
    assert (REPO / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    classifiers = meta.get_all("Classifier")
    assert "Programming Language :: Python :: 3.11" in classifiers
    assert "Topic :: Scientific/Engineering :: Physics" in classifiers
    urls = dict(u.split(", ", 1) for u in meta.get_all("Project-URL"))
    assert urls["Homepage"] == "https://github.com/groovewear/groovewear"
    assert urls["Issues"] == "https://github.com/groovewear/groovewear/issues"
    assert "bearing" in meta["Keywords"].split(",")
    assert meta["Requires-Python"] == ">=3.11"
    assert "gp" in meta.get_all("Provides-Extra") and "test" in meta.get_all("Provides-Extra")


def _fresh_env(tmp: Path) -> Path:
    """A new venv that sees this environment's dependencies but none of groovewear's files."""
    env = tmp / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", env], check=True)
    deps = tmp / "deps"
    deps.mkdir()
    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        low = entry.name.lower()
        if low.startswith(("groovewear", "__editable__", "_groovewear")) or low.endswith(".pth"):
            continue
        (deps / entry.name).symlink_to(entry)
    (site,) = (env / "lib").glob("python3*/site-packages")
    (site / "dependencies.pth").write_text(f"{deps}\n")
    return env


@pytest.mark.slow
def test_the_wheel_in_a_fresh_environment_runs_init_and_the_quick_sweep(
    wheel: Path, tmp_path: Path
) -> None:
    env = _fresh_env(tmp_path)
    python = env / "bin" / "python"
    # no groovewear before the wheel is installed: the environment is really fresh
    probe = "import importlib.util as u; print(u.find_spec('groovewear'))"
    assert _run([python, "-c", probe], tmp_path).stdout.strip() == "None"
    _run([python, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel], tmp_path)

    where = tmp_path / "elsewhere"
    where.mkdir()
    code = (
        "import groovewear, groovewear.model, importlib.metadata as m\n"
        "print(groovewear.__version__, m.version('groovewear'), groovewear.model.__file__)\n"
    )
    version, meta_version, model_file = _run([python, "-c", code], where).stdout.split()
    assert version == meta_version == PYPROJECT["project"]["version"]
    assert Path(model_file).is_relative_to(env)  # the wheel's, not the work tree's

    groovewear = env / "bin" / "groovewear"
    out = _run([groovewear, "init"], where).stdout
    assert sorted(p.name for p in (where / "configs").iterdir()) == CONFIGS
    assert out.splitlines()[-1] == "next: groovewear sweep configs/quick.toml"

    cache = str(tmp_path / "numba-cache")
    sweep = [groovewear, "sweep", "configs/quick.toml", "--overwrite", "--workers", "1"]
    _run(sweep, where, GROOVEWEAR_NUMBA_CACHE=cache)
    _check_quick(where / "results" / "quick.nc")

    # python -m groovewear is the same command
    proc = _run([python, "-m", "groovewear", "query", "results/quick.nc", "--format", "csv"], where)
    assert proc.stdout.splitlines()[0].startswith("speed_rpm,radial_load_N,span_deg,")
    assert len(proc.stdout.splitlines()) == 1 + 36


def _check_quick(path: Path) -> None:
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path) as ds:
        assert dict(ds.sizes)["speed_rpm"] == 4
        assert ds["speed_rpm"].values.tolist() == [3000, 4000, 5000, 6000]
        assert ds["radial_load_N"].values.tolist() == [1500, 2000, 2500]
        assert ds["span_deg"].values.tolist() == [16, 24, 32]
        assert int((ds["status"] == 0).sum()) == 36
        wear = ds["wear_mass_mg"].values
        assert np.all(np.isfinite(wear)) and np.all(wear > 0)
        assert ds.attrs["groovewear_version"] == PYPROJECT["project"]["version"]


def test_python_m_groovewear_is_the_command(tmp_path: Path) -> None:
    (tmp_path / "empty.toml").write_text("")
    proc = _run([sys.executable, "-m", "groovewear", "evaluate", "empty.toml", "--json"], tmp_path)
    assert '"wear_mass_mg"' in proc.stdout
    proc = _run([sys.executable, "-m", "groovewear", "--help"], tmp_path)
    assert "init" in proc.stdout and "sweep" in proc.stdout


def _declared() -> list[Requirement]:
    project = PYPROJECT["project"]
    reqs = project["dependencies"] + project["optional-dependencies"]["test"]
    return [Requirement(r) for r in reqs]


def _lower_bound(req: Requirement) -> str:
    (spec,) = [s for s in req.specifier if s.operator == ">="]
    return spec.version


def test_the_lowest_constraints_pin_every_declared_lower_bound() -> None:
    pins: dict[str, str] = {}
    for line in (REPO / ".ci" / "constraints-lowest.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    for req in _declared():
        name = canonicalize_name(req.name)
        assert name in pins, f".ci/constraints-lowest.txt: no pin of {req.name}"
        # the pin is the lowest release the bound admits (a bound 1.26 is pinned 1.26.0)
        assert pins[name].startswith(_lower_bound(req)), f"{req}: pinned {pins[name]}"
        assert req.specifier.contains(pins[name]), f"{req}: pinned {pins[name]}"
    # dask[distributed] brings distributed of the same release
    assert pins["distributed"] == pins["dask"]
    ci = (REPO / ".ci" / "run").read_text()
    assert "-c .ci/constraints-lowest.txt" in ci


def test_optuna_bound_has_trial_set_constraint() -> None:
    optuna = next(r for r in _declared() if r.name == "optuna")
    assert _lower_bound(optuna) == "5.0"  # set_constraint is not in 4.9.0 (issue 15)
    import optuna as installed

    assert hasattr(installed.Trial, "set_constraint")
    assert hasattr(installed.trial.FrozenTrial, "constraints")


def test_the_test_extra_brings_no_torch_and_gp_does() -> None:
    extras = PYPROJECT["project"]["optional-dependencies"]
    test = {canonicalize_name(Requirement(r).name) for r in extras["test"]}
    assert "torch" not in test and not any(n.startswith("nvidia") for n in test)
    assert [Requirement(r).name for r in extras["gp"]] == ["torch"]
    markers = PYPROJECT["tool"]["pytest"]["ini_options"]["markers"]
    assert any(m.startswith("gp:") for m in markers)


def test_the_dashboard_link_a_sweep_prints_serves_the_dashboard(capsys) -> None:
    from groovewear.sweeps.cluster import open_client

    with open_client(None, 1):
        line = capsys.readouterr().err.strip().splitlines()[-1]
        match = re.fullmatch(r"dask dashboard: (http://\S+/status)", line)
        assert match, line
        with urllib.request.urlopen(match.group(1), timeout=30) as response:
            assert response.status == 200
            page = response.read().decode("utf-8", "replace")
    assert "needs bokeh" not in page
    assert "Bokeh" in page  # the page embeds bokeh's document
