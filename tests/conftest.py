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


def run_cli_here(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    """Run the groovewear command in this process (``main(args)`` in ``cwd``), its stdout and
    stderr captured as text, like :func:`run_cli` without the new interpreter (about 2 s of CPU
    each): for a command refused before any work starts, whose exit status and message are
    under test. An exception that escapes ``main`` propagates (a traceback a user would see)."""
    import contextlib
    import io

    from groovewear.sweeps.cli import main

    out, err = io.StringIO(), io.StringIO()
    before = os.getcwd()
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(args))
    finally:
        os.chdir(before)
    return subprocess.CompletedProcess(
        ["groovewear", *args], code, stdout=out.getvalue(), stderr=err.getvalue()
    )


def start_cli(
    *args: str,
    env: dict | None = None,
    cwd: Path = REPO,
    output=subprocess.PIPE,
    new_session: bool = False,
) -> subprocess.Popen:
    """Start the groovewear command in a subprocess, its stdout and stderr ``output``
    (``subprocess.PIPE``, as text, ``subprocess.DEVNULL`` or an open file); with ``new_session``, in a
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


def entry_approach(params) -> tuple[float, float, float, float]:
    """(Delta, A, u_i, u_f) at the groove's entry (docs/model.md 3, 16.5) [m]: the drop, the
    ball's elastic approach delta_r cos(psi_entry) - Pd/2 there (the largest over the cage
    angles), and the inner-ring and end-fillet contacts' own approaches under the load of a ball
    standing on the raceway at the entry (Q_end on the inner ring, Q_end + F_c + G cos(psi)
    on the fillet), whose ratio splits A. The unloading margin at the entry is Delta - A."""
    from groovewear.model.groove import end_edge_shape, groove_geometry
    from groovewear.model.kinematics import kinematics
    from groovewear.model.loads import ball_set_loads

    geo = groove_geometry(params)
    kin = kinematics(params)
    loads = ball_set_loads(params, geo.drop)
    b, g = params.bearing, params.groove
    psi = g.center - g.span / 2
    delta = loads.distribution.delta_r * math.cos(psi) - b.clearance / 2
    A = float(delta.max())
    Q = loads.K_n * max(A, 0.0) ** 1.5  # K_n of the ball's two contacts in series
    P = Q + kin.centrifugal_force + kin.weight * math.cos(psi)
    u_i = float(loads.inner.approach(Q))
    u_f = float(end_edge_shape(params).approach(P))
    return geo.drop, A, u_i, u_f


def impact_speeds(params) -> tuple[float, float]:
    """(v_in, v_out) of the ball's two impacts per groove pass, docs/model.md 16.5 [m/s], from
    the kinematics, the groove geometry and the ball-set loads (the tests' own copy of the
    formulas).

    Exit: the climb about the fillet's centre, v_out = v_c sqrt(1 - ((R + r_e - Delta) /
    (R + r_e))^2). Entry: the ball follows the fillet down at f = u_i / (u_i + u_f) of the
    pivot's rate until its contacts unload at a pivot descent delta_s = A (its approach), then
    falls the margin Delta - A under a_c = omega_c^2 dm/2 + g cos(psi_g) onto the side edges:
    v_in = sqrt((f v_c sin phi_s)^2 + 2 a_c (Delta - delta_s)), cos phi_s = (R + r_e -
    delta_s) / (R + r_e). With no margin (A >= Delta) the ball meets the side edges while still
    pressed onto the fillet: u_i and u_f are taken as the shares f A and (1 - f) A of its
    approach, so its lowest point, (1 - f) A + f h below the raceway for a pivot descent h,
    reaches Delta at h_l = (Delta - (1 - f) A) / f, where it moves at its descent speed
    f v_c sin phi_l (model/ends.py::entry_path, the limit of the landing as the margin
    closes)."""
    from groovewear.model.constants import GRAVITY
    from groovewear.model.kinematics import kinematics

    kin = kinematics(params)
    b, g = params.bearing, params.groove
    pivot = b.ball_diameter / 2 + g.edge_radius
    drop, A, u_i, u_f = entry_approach(params)
    v_out = kin.v_c * math.sqrt(1 - ((pivot - drop) / pivot) ** 2)
    f = u_i / (u_i + u_f)
    if A >= drop:
        h_l = (drop - (1 - f) * A) / f
        return f * kin.v_c * math.sqrt(1 - ((pivot - h_l) / pivot) ** 2), v_out
    a_c = kin.omega_c**2 * b.pitch_diameter / 2 + GRAVITY * math.cos(g.center)
    sin_s = math.sqrt(1 - ((pivot - A) / pivot) ** 2)
    return math.sqrt((f * kin.v_c * sin_s) ** 2 + 2 * a_c * (drop - A)), v_out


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
    from xarray.backends.file_manager import FILE_CACHE

    from groovewear.sweeps.stores import netcdf_lock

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
