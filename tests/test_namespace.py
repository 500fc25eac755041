"""The import names live under one package, groovewear (docs/architecture.md).

A notebook folder often holds its own ``model.py``; with the old top-level names ``model``,
``sweeps`` and ``optimise`` it shadowed ours ("'model' is not a package"). These tests run the
command and the imports from a folder that holds all three.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHADOWS = {
    "model.py": "raise ImportError('the user model.py was imported')\n",
    "sweeps.py": "raise ImportError('the user sweeps.py was imported')\n",
    "optimise.py": "raise ImportError('the user optimise.py was imported')\n",
}


@pytest.fixture
def user_folder(tmp_path: Path) -> Path:
    for name, text in SHADOWS.items():
        (tmp_path / name).write_text(text)
    return tmp_path


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def _groovewear() -> str:
    script = Path(sys.executable).with_name("groovewear")
    return str(script) if script.exists() else shutil.which("groovewear") or "groovewear"


def test_the_imports_work_beside_a_users_model_sweeps_and_optimise(user_folder: Path) -> None:
    code = (
        "from groovewear.sweeps.query import open_results\n"
        "from groovewear.model import evaluate, Params\n"
        "import groovewear.optimise\n"
        "import groovewear.model, groovewear.sweeps\n"
        "print(evaluate(Params()).wear_mass_mg > 0, groovewear.model.__file__)\n"
    )
    proc = _run([sys.executable, "-c", code], user_folder)
    assert proc.returncode == 0, proc.stderr
    ok, where = proc.stdout.split()
    assert ok == "True"
    assert Path(where).resolve().parent.name == "model"  # ours, not the folder's model.py
    assert Path(where).resolve().parent != user_folder.resolve()


def test_the_command_works_beside_a_users_model_sweeps_and_optimise(user_folder: Path) -> None:
    (user_folder / "empty.toml").write_text("")
    proc = _run([_groovewear(), "evaluate", "empty.toml", "--json"], user_folder)
    assert proc.returncode == 0, proc.stderr
    assert '"wear_mass_mg"' in proc.stdout
    proc = _run([_groovewear(), "--help"], user_folder)
    assert proc.returncode == 0, proc.stderr
    assert "sweep" in proc.stdout and "optimise" in proc.stdout


def test_the_bare_names_are_not_installed(tmp_path: Path) -> None:
    code = (
        "import importlib.util\n"
        "print([n for n in ('model', 'sweeps', 'optimise') if importlib.util.find_spec(n)])\n"
    )
    proc = _run([sys.executable, "-c", code], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
