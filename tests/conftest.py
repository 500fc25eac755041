"""Shared fixtures: a small Dask cluster, running the CLI in a subprocess, writing configs."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def cli_env(**extra: str) -> dict[str, str]:
    """The environment for a ``python -m groovewear.sweeps.cli`` subprocess (groovewear installed,
    editable or not), plus ``extra`` variables."""
    env = dict(os.environ)
    env.update(extra)
    return env


def groovewear_cmd(*args: str) -> list[str]:
    """argv running the groovewear command with this interpreter."""
    return [sys.executable, "-m", "groovewear.sweeps.cli", *args]


def run_cli(
    *args: str,
    cwd: Path = REPO,
    env: dict | None = None,
    timeout: float = 120,
    prefix: tuple[str, ...] = (),
) -> subprocess.CompletedProcess:
    """Run the groovewear command (after ``prefix``, e.g. an ``unshare`` wrapper) in a
    subprocess, capturing text output."""
    return subprocess.run(
        [*prefix, *groovewear_cmd(*args)],
        capture_output=True,
        text=True,
        env=env or cli_env(),
        cwd=cwd,
        timeout=timeout,
    )


def start_cli(
    *args: str,
    env: dict | None = None,
    cwd: Path = REPO,
    output: int = subprocess.PIPE,
    new_session: bool = False,
) -> subprocess.Popen:
    """Start the groovewear command in a subprocess, its stdout and stderr ``output``
    (``subprocess.PIPE``, as text, or ``subprocess.DEVNULL``); with ``new_session``, in a
    process group of its own (:func:`kill_9_when`)."""
    return subprocess.Popen(
        groovewear_cmd(*args),
        cwd=cwd,
        env=env or cli_env(),
        stdout=output,
        stderr=output,
        text=True,
        start_new_session=new_session,
    )


def wait_for(predicate, what: str, timeout: float = 90) -> None:
    """Poll until ``predicate()`` holds (a guard against a hung child, not a measurement)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def kill_9_when(proc: subprocess.Popen, ready, what: str, timeout: float = 90) -> None:
    """Wait until ``ready()`` with ``proc`` still running, then SIGKILL its process group (it
    was started with ``start_new_session=True``, so its workers go too); kill it in any case
    if the wait fails."""
    try:
        wait_for(lambda: ready() or proc.poll() is not None, what, timeout)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def impact_speeds(params) -> tuple[float, float]:
    """(v_in, v_out) of the ball at the groove's entry and exit end edges, docs/model.md 6
    [m/s], from the kinematics and the groove geometry (the tests' own copy of the formulas)."""
    from groovewear.model.groove import groove_geometry
    from groovewear.model.kinematics import kinematics
    from groovewear.model.parameters import GRAVITY

    geo = groove_geometry(params)
    kin = kinematics(params)
    R = params.bearing.ball_diameter / 2
    v_out = kin.v_c * math.sqrt(1 - ((R - geo.drop) / R) ** 2)
    b, g = params.bearing, params.groove
    a_c = kin.omega_c**2 * b.pitch_diameter / 2 + GRAVITY * math.cos(g.center)
    return math.sqrt(2 * a_c * geo.drop), v_out


def part_files(out: Path) -> int:
    """The number of finished batches in a sweep's ``<output>.parts/`` folder."""
    folder = out.with_name(out.name + ".parts")
    return len(list(folder.glob("batch-*.npz"))) if folder.exists() else 0


@pytest.fixture(autouse=True)
def no_netcdf_file_left_open():
    """Fail a test that leaves a file open through xarray (``xr.open_dataset`` without ``with``
    or ``.close()``; ``xr.load_dataset`` closes). A dataset caught in a reference cycle is
    closed whenever the garbage collector runs, on whichever thread, and HDF5 crashes when a
    second thread is inside it (sweeps.stores.netcdf_lock): the file must be closed here."""
    yield
    if "xarray" not in sys.modules:
        return
    from groovewear.sweeps.stores import netcdf_lock
    from xarray.backends.file_manager import FILE_CACHE

    with netcdf_lock():
        left = [str(key[1][0]) for key in list(FILE_CACHE.keys())]  # (opener, (path,), ...)
        for key in list(FILE_CACHE.keys()):
            FILE_CACHE.pop(key).close()
    assert not left, f"the test left {len(left)} file(s) open: {left}"


@pytest.fixture(scope="session")
def dask_client():
    """A Dask client on a LocalCluster of two single-threaded worker processes, shared by the
    session's tests (starting one costs ~1.5 s)."""
    from groovewear.sweeps.cluster import open_client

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
        return run_cli(*args, env=env, timeout=timeout)

    return run


@pytest.fixture
def opened():
    """open_results, with every file closed at teardown (also when the test fails)."""
    from groovewear.sweeps.query import open_results

    handles = []

    def open_(path: Path):
        handles.append(open_results(path))
        return handles[-1]

    yield open_
    for ds in handles:
        ds.close()
