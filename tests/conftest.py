"""Shared fixtures: a small Dask cluster, running the CLI in a subprocess, writing configs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def cli_env(**extra: str) -> dict[str, str]:
    """The environment for a ``python -m sweeps.cli`` subprocess: the repository importable
    (installed or not), plus ``extra`` variables."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    env.update(extra)
    return env


def groovewear_cmd(*args: str) -> list[str]:
    """argv running the groovewear command with this interpreter."""
    return [sys.executable, "-m", "sweeps.cli", *args]


@pytest.fixture(scope="session")
def dask_client():
    """A Dask client on a LocalCluster of two single-threaded worker processes, shared by the
    session's tests (starting one costs ~1.5 s)."""
    from sweeps.cluster import open_client

    with open_client(None, 2, quiet=True) as client:
        yield client


@pytest.fixture
def write_config(tmp_path):
    """``write_config(text, name="sweep.toml") -> Path``: a TOML config in tmp_path."""

    def write(text: str, name: str = "sweep.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write


@pytest.fixture
def run_groovewear():
    """``run_groovewear(*args, env=None, timeout=120) -> CompletedProcess``: run the command in a
    subprocess, capturing text output."""

    def run(
        *args: str, env: dict | None = None, timeout: float = 120
    ) -> subprocess.CompletedProcess:
        return subprocess.run(
            groovewear_cmd(*args),
            capture_output=True,
            text=True,
            env=env or cli_env(),
            timeout=timeout,
            cwd=REPO,
        )

    return run


@pytest.fixture
def opened():
    """open_results, with every file closed at teardown (also when the test fails)."""
    from sweeps.query import open_results

    handles = []

    def open_(path: Path):
        handles.append(open_results(path))
        return handles[-1]

    yield open_
    for ds in handles:
        ds.close()
