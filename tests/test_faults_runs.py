"""Runs as a batch system or a user sees them (issue 23): progress wherever a run runs, SIGTERM
and SIGINT, a scheduler without workers, ``--version``, ``evaluate``'s point.

Every case fails without its fix (docs/reliability.md, "Runs: progress, signals, waiting"):
before it, a sweep logged to a file showed no progress, SIGTERM killed a sweep with no resume
hint, Ctrl-C printed the workers' tracebacks, ``--scheduler`` without workers waited forever,
``groovewear --version`` did not exist and ``evaluate`` ignored a config's [sweep] silently.

The sweeps run the stand-in model in subprocesses: one clean run per module (its stderr is a
pipe, so its progress is the plain lines), then each signal case slows the stand-in down
(``GROOVEWEAR_STANDIN_DELAY``) so that the sweep is still running when the signal comes, stops
it, and finishes it with the command the stop message gives.
"""

from __future__ import annotations

import io
import json
import logging
import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from importlib.metadata import version
from pathlib import Path

import pytest
import xarray as xr
from conftest import cli_env, part_files, run_cli, wait_for
from helpers import (
    FAULT_SWEEP,
    PROGRESS_LINE,
    assert_datasets_equal,
    standin_study,
    toml_text,
    without_progress,
)

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

SWEEP = FAULT_SWEEP
N_POINTS, N_BATCHES = 80, 20
LINE = re.compile(
    r"groovewear sweep: (\d+) of 80 points \((\d+) %\)(?:, ([\d.e+]+) points/s, ETA (\d\d:\d\d))?"
)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("runs")
    (folder / "sweep.toml").write_text(SWEEP)
    return folder


@pytest.fixture(scope="module")
def clean(work) -> subprocess.CompletedProcess:
    """One uninterrupted sweep, its stderr a pipe (as under nohup or SLURM): ``clean.nc``."""
    proc = run_cli("sweep", "sweep.toml", "-o", "clean.nc", "--workers", "2", cwd=work)
    assert proc.returncode == 0, proc.stderr
    return proc


def _start(work: Path, *args: str, delay: str = "0.25", env_key: str = "GROOVEWEAR_STANDIN_DELAY"):
    """The command in a process group of its own (as a terminal's job), its stderr read into a
    list by a thread (so that the test can wait for a line without blocking)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "groovewear.sweeps.cli", *args],
        cwd=work,
        env=cli_env(**{env_key: delay}),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    lines: list[str] = []

    def read() -> None:
        for line in proc.stderr:
            lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    return proc, lines, reader


def _stop(proc, sig: signal.Signals, group: bool) -> None:
    """SIGTERM to the process (``kill PID``, a batch scheduler) or SIGINT to its process group
    (Ctrl-C at a terminal reaches the workers too)."""
    if group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)


def _finish(proc, reader) -> None:
    """Wait for the stopped command (and its stderr), killing its group if it hangs."""
    try:
        proc.stdout.read()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    reader.join(timeout=10)


# --------------------------------------------------------------------------------------------
# progress


def test_a_sweep_logged_to_a_file_shows_progress_lines(clean) -> None:
    """stderr not a terminal: one line per 5 % (a batch of 4 points here), with points, rate
    and ETA; before, nothing (the bar was off)."""
    lines = [m for m in map(LINE.fullmatch, clean.stderr.splitlines()) if m]
    done = [int(m.group(1)) for m in lines]
    assert done == list(range(4, 81, 4)), clean.stderr  # every 5 % of 80 points, once
    assert [int(m.group(2)) for m in lines] == list(range(5, 101, 5))
    assert all(m.group(3) and float(m.group(3)) > 0 for m in lines)
    assert lines[-1].group(4) == "00:00"  # nothing left
    assert "Traceback" not in clean.stderr and "distributed" not in clean.stderr


def test_plain_lines_every_5_percent_or_60_seconds_with_rate_and_eta() -> None:
    """sweeps.progress.Lines on a clock the test sets: a line at each 5 % step, and one after
    60 s without a step; the rate is the points done in this run over the time they took."""
    from groovewear.sweeps.progress import Lines

    now = [0.0]
    out = io.StringIO()
    bar = Lines(1000, initial=100, unit="point", label="run", stream=out, clock=lambda: now[0])
    now[0] = 10.0
    bar.update(40)  # 140 of 1000: 14 %, step 2 -> no new 5 % step since 10 %
    assert out.getvalue() == ""
    now[0] = 20.0
    bar.update(10)  # 150: 15 %
    assert out.getvalue().splitlines()[-1] == (
        "run: 150 of 1,000 points (15 %), 2.5 points/s, ETA 05:40"  # 50 in 20 s; 850 left
    )
    now[0] = 79.0
    bar.update(1)  # 59 s after the last line, no step: nothing
    assert len(out.getvalue().splitlines()) == 1
    now[0] = 80.0
    bar.refresh()  # 60 s: a line without a step
    assert out.getvalue().splitlines()[-1].startswith("run: 151 of 1,000 points (15 %), ")
    bar.close()  # the count did not move since the last line: no repeat
    assert len(out.getvalue().splitlines()) == 2


def test_the_kind_of_progress_follows_stderr() -> None:
    from groovewear.sweeps.progress import progress_kind

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert progress_kind(None, Tty()) == "bar"
    assert progress_kind(True, io.StringIO()) == "lines"  # nohup, SLURM, a pipe
    assert progress_kind(False, Tty()) == "off"  # --quiet


def test_a_notebook_gets_tqdm_auto(monkeypatch) -> None:
    """In a Jupyter kernel (an IPython shell run by IPKernelApp) the progress is tqdm.auto's,
    whatever stderr is (a kernel's stderr is not a terminal)."""
    import types

    from groovewear.sweeps import progress as module

    shell = types.SimpleNamespace(config={"IPKernelApp": {}})
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    assert module.progress_kind(True, io.StringIO()) == "notebook"
    assert module.progress_kind(False, io.StringIO()) == "off"
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: None))
    assert module.progress_kind(True, io.StringIO()) == "lines"  # IPython in a terminal


def test_run_sweep_shows_progress_by_default(tmp_path, monkeypatch, capsys, dask_client) -> None:
    """The Python API: progress=True by default (was fixed to False); under pytest stderr is
    not a terminal, so the plain lines."""
    import groovewear

    monkeypatch.chdir(tmp_path)
    config = {"model": {"fidelity": "standin"}, "sweep": {"groove": {"span_deg": [12, 20, 28]}}}
    groovewear.run_sweep(config, client=dask_client, output="p.nc", batch_size=1, echo=None)
    err = capsys.readouterr().err
    assert "groovewear sweep: 3 of 3 points (100 %)" in err, err
    groovewear.run_sweep(
        config, client=dask_client, output="q.nc", batch_size=1, echo=None, progress=False
    )
    assert "points (" not in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# SIGTERM and SIGINT


@pytest.mark.parametrize(
    ("sig", "group", "status"),
    [(signal.SIGTERM, False, 143), (signal.SIGINT, True, 130)],
    ids=["SIGTERM to the process", "SIGINT to its group"],
)
def test_a_signal_stops_a_sweep_cleanly_and_its_hint_resumes_it(
    work, clean, sig, group, status
) -> None:
    """The same clean stop for both: exit 143 / 130, one line with the exact command that
    finishes the run, no traceback (the workers' included: Ctrl-C reaches them) and no Dask
    log line on stderr (they are in the parts folder's dask.log); the command then writes a
    file equal to the clean run's. Before: SIGTERM exited with no hint, Ctrl-C printed about
    70 lines of worker tracebacks."""
    out = f"stopped-{sig.name}.nc"
    proc, lines, reader = _start(work, "sweep", "sweep.toml", "-o", out, "--workers", "2")
    wait_for(
        lambda: part_files(work / out) >= 2 or proc.poll() is not None, "two parts", timeout=120
    )
    assert proc.poll() is None, lines
    _stop(proc, sig, group)
    _finish(proc, reader)
    err = "".join(lines)
    assert proc.returncode == status, err
    assert "Traceback" not in err and "distributed" not in err and "Error" not in err, err
    (stop,) = [ln for ln in without_progress(err) if "stopped" in ln]
    match = re.fullmatch(
        rf"groovewear sweep: stopped by {sig.name}; (\d+) of {N_BATCHES} batches are kept in "
        rf"{re.escape(out)}\.parts; to finish, run: (.*)",
        stop,
    )
    assert match, stop
    kept = int(match.group(1))
    assert 2 <= kept < N_BATCHES and part_files(work / out) == kept
    command = shlex.split(match.group(2))
    assert command == ["groovewear", "sweep", "sweep.toml", "-o", out, "--workers", "2", "--resume"]
    assert (work / f"{out}.parts" / "dask.log").is_file()
    resumed = run_cli(*command[1:], cwd=work)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resume: {kept} of {N_BATCHES} batches done" in resumed.stderr
    assert "Traceback" not in resumed.stderr and "distributed" not in resumed.stderr
    assert_datasets_equal(work / out, work / "clean.nc")
    assert not (work / f"{out}.parts").exists()


STUDY = standin_study(
    {"span_deg": (12, 28)}, [{"speed_rpm": 6000, "radial_load_N": 2000}], n_trials=24, seed=0
)


@pytest.mark.parametrize(
    ("sig", "group", "workers", "status"),
    [(signal.SIGTERM, False, "1", 143), (signal.SIGINT, True, "2", 130)],
    ids=["SIGTERM in-process", "SIGINT to the group with 2 Dask workers"],
)
def test_a_signal_stops_a_study_cleanly_and_the_rerun_completes(
    work, sig, group, workers, status
) -> None:
    """optimise: progress lines (trials done, feasible, best so far), then the signal: exit
    143 / 130, the stop line with the command to rerun, no traceback; the rerun meets the
    budget and its last progress line's best is the trials file's best."""
    name = f"study-{sig.name}"
    (work / f"{name}.toml").write_text(toml_text(STUDY))
    args = ("optimise", f"{name}.toml", "--output", f"{name}.nc", "--workers", workers)
    proc, lines, reader = _start(
        work, *args, delay="0.3", env_key="GROOVEWEAR_OPTIMISE_TRIAL_DELAY_S"
    )
    wait_for(
        lambda: any(" of 24 trials (" in ln for ln in lines) or proc.poll() is not None,
        "a progress line",
        timeout=120,
    )
    assert proc.poll() is None, lines
    _stop(proc, sig, group)
    _finish(proc, reader)
    err = "".join(lines)
    assert proc.returncode == status, err
    assert "Traceback" not in err and "distributed" not in err, err
    (stop,) = [ln for ln in without_progress(err) if "stopped" in ln]
    match = re.fullmatch(
        rf"groovewear optimise: stopped by {sig.name}; (\d+) of 24 trials are kept in "
        rf".*{re.escape(name)}\.journal; to resume, run: (.*)",
        stop,
    )
    assert match, stop
    assert int(match.group(1)) < 24
    assert shlex.split(match.group(2)) == ["groovewear", *args]
    rerun = run_cli(*args, cwd=work)
    assert rerun.returncode == 0, rerun.stderr
    assert "Traceback" not in rerun.stderr
    last = [ln for ln in rerun.stderr.splitlines() if PROGRESS_LINE.fullmatch(ln)][-1]
    found = re.match(
        r"groovewear optimise: 24 of 24 trials \(100 %\), (\d+) feasible, best wear_mass_mg "
        r"([\d.]+)",
        last,
    )
    assert found, last
    with xr.open_dataset(work / f"{name}.nc") as trials:
        ok = trials["status"] == 0
        assert int(ok.sum()) == int(found.group(1))
        assert float(found.group(2)) == pytest.approx(
            float(trials["wear_mass_mg"].where(ok).min()), rel=1e-3
        )
    assert not (work / f"{name}.nc.dask.log").exists()  # kept only while the run is unfinished


def test_dask_log_lines_of_a_runs_own_cluster_go_to_its_log_file(tmp_path, capfd) -> None:
    """What a worker process prints (a heartbeat that fails while the cluster closes logs a
    traceback from there) and what Dask logs in this process go to the log file, not to the
    user's stderr (the flaky `Traceback` of test_damaged_part_is_recomputed_with_a_warning)."""
    from groovewear.sweeps.cluster import open_client

    def worker_says() -> None:
        logging.getLogger("distributed.worker").error("worker log line")
        print("Traceback (most recent call last): worker stderr", file=sys.stderr, flush=True)

    log = tmp_path / "dask.log"
    with open_client(None, 1, quiet=True, log_file=log) as client:
        client.run(worker_says)
        logging.getLogger("distributed.client").error("client log line")
    err = capfd.readouterr().err
    assert "log line" not in err and "Traceback" not in err, err
    text = log.read_text()
    assert "worker log line" in text and "worker stderr" in text and "client log line" in text
    # afterwards Dask's loggers write where they did before
    assert not any(
        isinstance(h, logging.FileHandler) for h in logging.getLogger("distributed").handlers
    )


# --------------------------------------------------------------------------------------------
# a scheduler without workers


@pytest.fixture(scope="module")
def empty_scheduler():
    """A Dask scheduler with no worker (in this process)."""
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", dashboard_address=":0"
    ) as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("command", ["sweep", "optimise"])
def test_a_scheduler_without_workers_is_given_up_after_wait_timeout(
    work, empty_scheduler, command
) -> None:
    """Exit 1 with one line naming both options (before: "no workers yet; waiting", forever);
    nothing is left behind."""
    if command == "sweep":
        args = ("sweep", "sweep.toml", "-o", "waited.nc")
    else:
        (work / "wait-study.toml").write_text(toml_text(STUDY))
        args = ("optimise", "wait-study.toml", "--output", "waited-study.nc")
    proc = run_cli(*args, "--scheduler", empty_scheduler, "--wait-timeout", "1", cwd=work)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in without_progress(proc.stderr) if not ln.startswith("waiting for")]
    assert lines == [
        f"groovewear {command}: --scheduler {empty_scheduler}: 0 of 1 Dask worker(s) joined "
        f"within 1 s; start workers for it (dask worker {empty_scheduler}), or wait longer "
        "(--wait-timeout S) or for fewer (--wait-workers N)"
    ]
    assert not (work / "waited.nc").exists() and not (work / "waited.nc.parts").exists()
    assert not (work / "waited-study.nc").exists()


def test_wait_workers_negative_is_bad_input(work, empty_scheduler) -> None:
    proc = run_cli(
        "sweep", "sweep.toml", "-o", "neg.nc", "--scheduler", empty_scheduler,
        "--wait-workers", "-1", cwd=work,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert without_progress(proc.stderr) == [
        "groovewear sweep: --wait-workers -1: must be an integer >= 0"
    ]


# --------------------------------------------------------------------------------------------
# --version


@pytest.mark.parametrize("module", ["groovewear", "groovewear.sweeps.cli"])
def test_version(module) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", module, "--version"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"groovewear {version('groovewear')}\n"


def test_version_in_help_and_in_process(capsys) -> None:
    from groovewear.sweeps.cli import main

    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"groovewear {version('groovewear')}\n"


# --------------------------------------------------------------------------------------------
# a stop signal while the command starts (Python still importing)


def test_the_console_entry_catches_sigterm_before_the_command_imports(tmp_path) -> None:
    """The console script's module (groovewear._command, pyproject's [project.scripts]) takes
    SIGTERM from its first lines: a SIGTERM after it loaded, before groovewear.sweeps.cli and
    its command's modules import, is the clean stop (one line, exit 143, nothing written).
    Before, only main() installed the handling, after those imports: killed outright."""
    (tmp_path / "c.toml").write_text(
        '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = [12, 30]\n'
    )
    code = (
        "import os, signal, sys\n"
        "sys.argv[1:] = ['sweep', 'c.toml', '-o', 'x.nc']\n"
        "import groovewear._command as entry\n"
        "assert 'groovewear.sweeps.cli' not in sys.modules  # nothing heavy imported yet\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "sys.exit(entry.main())\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 143, proc.stderr
    assert proc.stderr == "groovewear sweep: interrupted (SIGTERM)\n"
    assert proc.stdout == "" and sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


@pytest.mark.parametrize("delay_ms", [0, 30, 60, 100])
def test_sigterm_right_after_start_is_a_clean_stop_or_nothing(tmp_path, delay_ms) -> None:
    """SIGTERM a few ms after ``python -m groovewear sweep`` starts: either Python had not yet
    run a line of groovewear (killed by the signal, -15: nothing written, nothing printed) or
    the stop is clean (exit 143, its one line, no traceback); never a file or a parts folder.
    (Which of the two depends on the machine's speed: both are accepted.)"""
    (tmp_path / "c.toml").write_text(
        '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = [12, 30]\n'
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "groovewear", "sweep", "c.toml", "-o", "x.nc", "--workers", "1"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay_ms / 1000)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode in (-signal.SIGTERM, 143), err
    if proc.returncode == 143:
        assert err == "groovewear sweep: interrupted (SIGTERM)\n"
    else:
        assert err == ""
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


# --------------------------------------------------------------------------------------------
# evaluate: the point it evaluated


def _evaluate(capsys, *argv: str) -> tuple[int, str, str]:
    from groovewear.sweeps.cli import main

    code = main(["evaluate", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_evaluate_echoes_its_point(tmp_path, capsys) -> None:
    cfg = tmp_path / "one.toml"
    cfg.write_text('[model]\nfidelity = "standin"\n[groove]\nspan_deg = 30\n')
    code, out, err = _evaluate(capsys, str(cfg), "--set", "operating.speed_rpm=4500")
    assert code == 0, err
    first, second = out.splitlines()[:2]
    assert first == "point [operating]: speed_rpm = 4500, radial_load_N = 2000, duration_h = 3"
    assert second.startswith("point [groove]: span_deg = 30, center_deg = 0, width_mm = ")
    code, out, err = _evaluate(capsys, str(cfg), "--json", "--set", "operating.speed_rpm=4500")
    point = json.loads(out)["point"]
    assert point["operating"] == {"speed_rpm": 4500.0, "radial_load_N": 2000.0, "duration_h": 3.0}
    assert point["groove"]["span_deg"] == 30.0 and "sweep_index" not in point


def test_evaluate_refuses_a_sweep_unless_told_which_point(work, capsys) -> None:
    """Before, the [sweep] table was ignored without a word; now exit 2 naming --point, and
    --point N evaluates the sweep's point N: the same outputs as a config with its values."""
    cfg = str(work / "sweep.toml")
    code, out, err = _evaluate(capsys, cfg)
    assert code == 2 and out == ""
    assert err == (
        f"groovewear evaluate: {cfg}: has a [sweep] table (80 points), which evaluate does not "
        "run; pass --point N (0 to 79) to evaluate one of its points, or --point base for the "
        "config without its sweep (groovewear sweep runs them all)\n"
    )
    code, out, err = _evaluate(capsys, cfg, "--point", "19", "--json")
    assert code == 0, err
    data = json.loads(out)
    # point 19 = 1 x 16 + 1 x 2 + 1 (C order over 5 speeds x 8 spans x 2 widths): speed 3000,
    # span 16, width 2.5
    assert data["point"]["sweep_index"] == 19 and data["point"]["sweep_points"] == 80
    assert data["point"]["operating"]["speed_rpm"] == 3000.0
    assert data["point"]["groove"]["span_deg"] == 16.0
    assert data["point"]["groove"]["width_mm"] == 2.5
    same = work / "point19.toml"
    same.write_text(
        '[model]\nfidelity = "standin"\n[operating]\nspeed_rpm = 3000\n'
        "[groove]\nspan_deg = 16\nwidth_mm = 2.5\n"
    )
    code, out, _ = _evaluate(capsys, str(same), "--json")
    assert json.loads(out)["wear_mass_mg"] == data["wear_mass_mg"]
    code, out, _ = _evaluate(capsys, cfg, "--point", "19")
    assert out.splitlines()[0] == (
        "point 19 of 80 of [sweep] [operating]: speed_rpm = 3000, radial_load_N = 2000, "
        "duration_h = 3"
    )
    code, out, _ = _evaluate(capsys, cfg, "--point", "base", "--json")
    assert code == 0 and json.loads(out)["point"]["operating"]["speed_rpm"] == 6000.0


@pytest.mark.parametrize(
    ("config", "point", "message"),
    [
        ("sweep.toml", "80", "--point 80: must be an index 0 to 79 into {cfg}'s [sweep] or 'base'"),
        ("sweep.toml", "x", "--point x: must be an index 0 to 79 into {cfg}'s [sweep] or 'base'"),
        ("plain.toml", "0", "--point 0: {cfg} has no [sweep] table to choose from"),
    ],
)
def test_evaluate_point_bad_input(work, capsys, config, point, message) -> None:
    (work / "plain.toml").write_text('[model]\nfidelity = "standin"\n')
    cfg = str(work / config)
    code, out, err = _evaluate(capsys, cfg, "--point", point)
    assert code == 2 and out == ""
    assert err == f"groovewear evaluate: {message.format(cfg=cfg)}\n"
