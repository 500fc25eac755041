"""Fault injection for ``groovewear optimise``: every case runs the command and checks the exit
status, the one-line message (never a traceback) and the data left behind. The cases about a
process (kill -9, a second writer, a full disk or read-only mount in a private namespace,
credentials in whatever a library logs, ``--debug``) run it in a subprocess; those about the
journal and the study run the same ``main`` in this process (:func:`_here`), as do the ones
refused before a storage is opened (a malformed URL, an output or journal path that cannot be
a file: :func:`_refused`).

Cases: a journal torn by a kill (two forms, and during its first record), a damaged record in
the middle of a journal, Optuna's lock file left by a killed process, kill -9 of a running study,
a torn record left by a dead worker while another runs, a full disk during a study, a second
writer of one results file, malformed storage URLs, credentials in URLs (connection failures and
a successful run), a read-only results or storage folder (a read-only bind mount in a private
mount namespace, ``unshare``), results or storage paths that are folders or under a file, and
``--debug``. The study is the stand-in model's (model/standin.py) with the random sampler, so a
run takes about two seconds.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
from pathlib import Path

import optuna
import pytest
import xarray as xr
from conftest import REPO, cli_env, groovewear_cmd, run_cli, run_cli_here, start_cli, wait_for
from helpers import standin_study, toml_text, without_progress
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from groovewear.optimise._journal import write_locked
from groovewear.optimise._study import DELAY_ENV

#: the study's [optimise] keys (more in each case), its search space and its one condition
OPTIMISE = {"n_trials": 5, "sampler": "random", "seed": 7, "drop_margin_um": 1.0}
SPACE = {"span_deg": (12, 28), "width_mm": (2.2, 3.4), "edge_radius_mm": (0.15, 0.45)}
CONDITIONS = [{"speed_rpm": 6000, "radial_load_N": 2000, "weight": 1.0}]

SECRET = "S3cretPw"
#: in every form: as written, percent-encoded (S3cret%50w), decoded
SECRET_STEM = "S3cret"
#: a torn record: the first bytes of a trial's record, as a kill during the write leaves them
FRAGMENT = b'{"op_code":5,"worker_id":"dead-worker","trial_id":5,"state":1,"val'


# ------------------------------------------------------------------------------------------
# helpers


def _config(tmp_path: Path, **optimise) -> Path:
    """The study's config (``optimise``: more [optimise] keys) as ``fault.toml``."""
    path = tmp_path / "fault.toml"
    path.write_text(toml_text(standin_study(SPACE, CONDITIONS, **OPTIMISE, **optimise)))
    return path


def _run(*args: str, env: dict | None = None, prefix: tuple[str, ...] = ()):
    return run_cli("optimise", *args, env=env, prefix=prefix)


def _here(*args: str):
    """``groovewear optimise ARGS`` in this process (:func:`conftest.run_cli_here`), for a case
    about the journal or the study and what the command prints, not about its process: the
    run of the stand-in study needs no cluster, and skips a new interpreter's 2 s of CPU.
    The cases about credentials stay subprocesses (a secret in any line a library logs would
    show there), as do kill -9, a second writer and the private mounts."""
    return run_cli_here("optimise", *args)


def _refused(*args: str):
    """``groovewear optimise ARGS`` refused before any work starts (no storage opened, no
    Optuna call): in this process (:func:`conftest.run_cli_here`), no new interpreter."""
    return run_cli_here("optimise", *args)


def _error_line(proc: subprocess.CompletedProcess, status: int) -> str:
    """The run exited with ``status`` and printed exactly one line on stderr, no traceback."""
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = without_progress(proc.stderr)  # its progress lines aside
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("groovewear optimise: ")
    return lines[0]


def _complete(proc: subprocess.CompletedProcess) -> None:
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


def _trials(journal: Path, study: str = "fault") -> list:
    """The study's trials read by plain Optuna (not groovewear's backend: an independent
    reader, which never repairs)."""
    storage = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    return optuna.load_study(study_name=study, storage=storage).get_trials()


def _snapshot(trials: list) -> list[tuple]:
    return [
        (t.number, t.state, t.params, t.values, t.user_attrs.get("evaluation"))
        for t in trials
        if t.state == TrialState.COMPLETE
    ]


def _records(data: bytes) -> list[dict]:
    """Every line of a journal is a complete JSON record (raises otherwise)."""
    assert data.endswith(b"\n")
    return [json.loads(line) for line in data.splitlines()]


def _start(*args: str, delay: float, output: int) -> subprocess.Popen:
    """Start ``groovewear optimise args``, each trial taking ``delay`` seconds more, its stdout
    and stderr ``output`` (subprocess.PIPE, as text, or subprocess.DEVNULL)."""
    return start_cli("optimise", *args, env=cli_env(**{DELAY_ENV: str(delay)}), output=output)


def _study_command(tmp_path: Path, *args: str) -> str:
    """The shell command running the study (:func:`_config`) with ``args``."""
    return " ".join(groovewear_cmd("optimise", str(_config(tmp_path)), *args))


def _run_on_a_full_disk(tmp_path: Path, script: str) -> subprocess.CompletedProcess:
    """Run ``script`` in a private mount namespace: it ran to its end, and its run of the study
    on the full disk exited 1 (the status it wrote to ``full.rc``)."""
    proc = _in_private_mounts(script)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "full.rc").read_text().strip() == "1"
    return proc


def _in_private_mounts(script: str) -> subprocess.CompletedProcess:
    """Run a shell script as root of a private mount namespace (``unshare``), where it may
    mount a tiny tmpfs: a real full disk, also for root."""
    return subprocess.run(
        ["unshare", "--map-root-user", "--mount", "sh", "-c", script],
        capture_output=True,
        text=True,
        env=cli_env(),
        cwd=REPO,
        timeout=120,
    )


def _read_only(folder: Path) -> tuple[str, ...]:
    """argv prefix running a command with ``folder`` bind-mounted read-only in a private mount
    namespace (a real EROFS, also for root)."""
    script = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" "$0" && exec "$@"'
    return ("unshare", "--map-root-user", "--mount", "sh", "-c", script, str(folder))


def _complete_count(journal: Path) -> int:
    if not journal.exists():
        return 0
    try:
        return sum(t.state == TrialState.COMPLETE for t in _trials(journal))
    except Exception:  # the study not created yet, or a record being written
        return 0


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 5-trial study: (config text, journal bytes, results bytes)."""
    root = tmp_path_factory.mktemp("finished")
    cfg = _config(root)
    out = root / "fault.nc"
    _complete(_run(str(cfg), "--output", str(out)))
    return cfg.read_text(), out.with_suffix(".journal").read_bytes(), out.read_bytes()


@pytest.fixture
def study(tmp_path, finished):
    """A copy of the finished study in tmp_path: (config, results path, journal path)."""
    text, journal_bytes, results_bytes = finished
    cfg = tmp_path / "fault.toml"
    cfg.write_text(text)
    out = tmp_path / "fault.nc"
    out.write_bytes(results_bytes)
    journal = out.with_suffix(".journal")
    journal.write_bytes(journal_bytes)
    return cfg, out, journal


def _no_secret_anywhere(folder: Path, *texts: str) -> None:
    """The secret is in none of the texts, and in no file name or file under ``folder`` but
    the test's own config."""
    for text in texts:
        assert SECRET_STEM not in text
    for path in folder.rglob("*"):
        assert SECRET_STEM not in path.name
        if path.is_file() and path.name != "fault.toml":
            assert SECRET_STEM.encode() not in path.read_bytes(), path


# ------------------------------------------------------------------------------------------
# the journal


@pytest.mark.parametrize("form", ["cut", "glued"])
def test_torn_last_record_is_cut_off_and_the_study_resumes(study, form):
    cfg, out, journal = study
    before = _trials(journal)
    intact = journal.read_bytes()
    # cut: a kill in the middle of a write; glued: an older groovewear then appended a record
    # right after the fragment, making the last line invalid JSON
    torn = FRAGMENT if form == "cut" else FRAGMENT + intact.splitlines(keepends=True)[-1]
    journal.write_bytes(intact + torn)

    proc = _here(str(cfg), "--output", str(out), "--n-trials", "8")
    _complete(proc)
    backup = Path(f"{journal}.torn-{len(intact)}")
    assert (
        f"warning: journal {journal}: dropped its last {len(torn)} bytes, a record cut by a "
        f"kill or a full disk during a write (saved to {backup}); the study resumes from its "
        f"{len(intact.splitlines())} complete records"
    ) in proc.stderr
    assert backup.read_bytes() == torn
    data = journal.read_bytes()
    assert data.startswith(intact)  # nothing complete was lost
    _records(data)
    after = _trials(journal)
    assert _snapshot(after)[:5] == _snapshot(before)
    assert [t.state for t in after] == [TrialState.COMPLETE] * 8
    with xr.open_dataset(out) as ds:
        assert ds.sizes["trial"] == 8


def test_journal_cut_during_its_first_record_starts_afresh(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "fault.nc"
    journal = out.with_suffix(".journal")
    journal.write_bytes(b'{"op_code":0,"worker_id":"w","study_na')
    proc = _here(str(cfg), "--output", str(out))
    _complete(proc)
    assert "dropped its last 38 bytes" in proc.stderr
    assert "resumes from its 0 complete records" in proc.stderr
    assert [t.state for t in _trials(journal)] == [TrialState.COMPLETE] * 5


def test_damaged_record_in_the_middle_is_refused_with_the_fix(study):
    cfg, out, journal = study
    lines = journal.read_bytes().splitlines(keepends=True)
    lines[9] = b'{"op_code":4,"worker_id":"x","trial_id":2,"#@!\n'
    damaged = b"".join(lines)
    journal.write_bytes(damaged)
    results = out.read_bytes()

    line = _error_line(_here(str(cfg), "--output", str(out), "--n-trials", "8"), 2)
    assert f"journal {journal}: line 10 is not a journal record and {len(lines) - 10} " in line
    assert "restore the file from a backup" in line
    assert journal.read_bytes() == damaged  # refused before anything was written
    assert out.read_bytes() == results
    assert not list(journal.parent.glob("*.torn-*"))

    # the fix it gives keeps the records before the damage, and the study runs on
    fix = re.search(r"`(head -n 9 .*)`", line).group(1)
    subprocess.run(fix, shell=True, check=True)
    fixed = Path(f"{journal}.fixed")
    assert fixed.read_bytes() == b"".join(lines[:9])
    proc = _here(str(cfg), "--output", str(out), "--storage", str(fixed), "--n-trials", "8")
    _complete(proc)
    assert sum(t.state == TrialState.COMPLETE for t in _trials(fixed)) == 8


def test_file_that_is_not_a_journal_is_refused_untouched(study):
    cfg, out, _ = study
    data = out.read_bytes()  # the results netCDF given as the journal by mistake
    other = out.with_name("other.nc")
    line = _error_line(_here(str(cfg), "--output", str(other), "--storage", str(out)), 2)
    assert line == (
        f"groovewear optimise: journal {out}: is not an Optuna journal from line 1 on "
        f"({len(data)} bytes that are not journal records, more than a write cut by a kill "
        "leaves); give the study's journal (--storage) or restore this one from a backup"
    )
    assert out.read_bytes() == data
    assert not list(out.parent.glob("*.torn-*")) and not other.exists()


def test_optuna_lock_file_left_by_a_killed_process_is_taken_over(study):
    cfg, out, journal = study
    stale = Path(f"{journal}.lock")
    stale.symlink_to(journal)  # what JournalFileSymlinkLock leaves after kill -9
    proc = _here(str(cfg), "--output", str(out), "--n-trials", "7")
    _complete(proc)
    assert f"warning: deleted {stale}, a journal lock left by a process killed" in proc.stderr
    assert "taking longer" not in proc.stderr and "Forcibly" not in proc.stderr
    assert not os.path.lexists(stale)
    assert [t.state for t in _trials(journal)] == [TrialState.COMPLETE] * 7


def test_kill_9_during_a_study_loses_no_complete_trial(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "fault.nc"
    journal = out.with_suffix(".journal")
    args = (str(cfg), "--output", str(out), "--n-trials", "40")
    proc = _start(*args, delay=0.3, output=subprocess.DEVNULL)
    wait_for(lambda: _complete_count(journal) >= 3, "three complete trials")
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL
    before = _snapshot(_trials(journal))
    assert len(before) >= 3
    assert Path(f"{out}.lock").exists()  # left behind, but no longer locked

    rerun = _here(*args[:-1], str(len(before) + 2))
    _complete(rerun)
    assert "another groovewear process" not in rerun.stderr
    assert "taking longer" not in rerun.stderr
    after = _trials(journal)
    assert _snapshot(after)[: len(before)] == before
    assert sum(t.state == TrialState.COMPLETE for t in after) == len(before) + 2
    _records(journal.read_bytes())
    with xr.open_dataset(out) as ds:
        assert ds.sizes["trial"] == len(after)


def test_torn_record_of_a_dead_worker_is_healed_by_a_running_one(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "fault.nc"
    journal = out.with_suffix(".journal")
    proc = _start(
        str(cfg), "--output", str(out), "--n-trials", "6", delay=0.5, output=subprocess.PIPE
    )
    wait_for(lambda: _complete_count(journal) >= 1, "a complete trial")
    with write_locked(str(journal)):  # a second worker that died in the middle of its write
        size = journal.stat().st_size
        with open(journal, "ab") as fh:
            fh.write(FRAGMENT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"dropped its last {len(FRAGMENT)} bytes" in err
    assert Path(f"{journal}.torn-{size}").read_bytes() == FRAGMENT
    _records(journal.read_bytes())
    assert [t.state for t in _trials(journal)] == [TrialState.COMPLETE] * 6


def test_full_disk_during_a_study_resumes_after_space_is_freed(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    copy = tmp_path / "after-full.journal"
    cmd = _study_command(
        tmp_path,
        "--output",
        str(tmp_path / "fault.nc"),
        "--n-trials",
        "8",
        "--storage",
        f"{disk}/fault.journal",
    )
    # a 32 KiB file system, 20 KiB of it taken: the journal fills it after a few trials
    script = (
        f'mount -t tmpfs -o size=32k tmpfs "{disk}" && '
        f'head -c 20480 /dev/zero > "{disk}/filler" && '
        f'{{ {cmd} 2> "{tmp_path}/full.err"; echo $? > "{tmp_path}/full.rc"; }} ; '
        f'cp "{disk}/fault.journal" "{tmp_path}/full.journal" && '
        f'rm "{disk}/filler" && {cmd} && cp "{disk}/fault.journal" "{copy}"'
    )
    proc = _run_on_a_full_disk(tmp_path, script)
    assert "Traceback" not in proc.stderr and "Warning" not in proc.stderr  # the rerun
    full_err = (tmp_path / "full.err").read_text()
    assert without_progress(full_err) == [
        f"groovewear optimise: {disk}/fault.journal: No space left on device (ENOSPC)"
    ]
    full = (tmp_path / "full.journal").read_bytes()
    _records(full)  # the failed append was cut back: the file ends in a complete record
    before = _snapshot(_trials(tmp_path / "full.journal"))
    assert 1 <= len(before) < 8
    after = _trials(copy)
    assert _snapshot(after)[: len(before)] == before
    assert sum(t.state == TrialState.COMPLETE for t in after) == 8
    assert copy.read_bytes().startswith(full)


def test_full_disk_while_writing_the_results_keeps_the_earlier_ones(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    journal = tmp_path / "fault.journal"
    cmd = _study_command(tmp_path, "--output", f"{disk}/fault.nc", "--storage", str(journal))
    # a 256 KiB file system: the first run's results fit, then a filler leaves 8 KiB
    script = (
        f'mount -t tmpfs -o size=256k tmpfs "{disk}" && {cmd} > /dev/null && '
        f'cp "{disk}/fault.nc" "{tmp_path}/first.nc" && '
        f'avail=$(df -k --output=avail "{disk}" | tail -1) && '
        f'head -c $(( (avail - 8) * 1024 )) /dev/zero > "{disk}/filler" && '
        f'{{ {cmd} --n-trials 8 > /dev/null 2> "{tmp_path}/full.err"; '
        f'echo $? > "{tmp_path}/full.rc"; }} ; '
        f'cp "{disk}/fault.nc" "{tmp_path}/kept.nc" && ls -a "{disk}" > "{tmp_path}/files" && '
        f'rm "{disk}/filler" && {cmd} --n-trials 8 && cp "{disk}/fault.nc" "{tmp_path}/last.nc"'
    )
    proc = _run_on_a_full_disk(tmp_path, script)
    (line,) = without_progress((tmp_path / "full.err").read_text())
    assert re.fullmatch(
        rf"groovewear optimise: {disk}/fault\.nc: writing the results failed \(NetCDF: HDF "
        rf"error; \d+ KiB free on its file system\); the study is intact in {journal} and any "
        r"earlier fault\.nc is kept: fix the cause \(free space, permissions\) and rerun the "
        r"same command to write the results \(it runs no trial twice\)",
        line,
    )
    assert (tmp_path / "kept.nc").read_bytes() == (tmp_path / "first.nc").read_bytes()
    left = (tmp_path / "files").read_text().split()
    assert not [name for name in left if name.endswith(".tmp")]  # no partial file left
    assert "already has 8 of 8 trials: reporting it, running none" in proc.stdout
    with xr.open_dataset(tmp_path / "last.nc") as ds:
        assert ds.sizes["trial"] == 8
    assert [t.state for t in _trials(journal)] == [TrialState.COMPLETE] * 8


# ------------------------------------------------------------------------------------------
# the results file's lock


def test_second_writer_of_one_results_file_exits_2_naming_the_holder(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "fault.nc"
    args = (str(cfg), "--output", str(out))
    first = _start(*args, delay=0.4, output=subprocess.PIPE)
    lock = Path(f"{out}.lock")
    wait_for(lambda: lock.exists() and lock.read_text().strip() == str(first.pid), "the lock")
    line = _error_line(_run(*args), 2)
    assert line == (
        f"groovewear optimise: {out}: another groovewear process (pid {first.pid}) is writing "
        "it; wait for it to finish or stop it, then run groovewear optimise again (lock file "
        "fault.nc.lock); to run one study from several processes, give each its own --output "
        "and the same --storage"
    )
    _, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    trials = _trials(out.with_suffix(".journal"))
    assert [t.state for t in trials] == [TrialState.COMPLETE] * 5
    assert {t.user_attrs["worker"]["pid"] for t in trials} == {first.pid}  # the second: none
    with xr.open_dataset(out) as ds:
        assert ds.sizes["trial"] == 5
    assert not lock.exists()


# ------------------------------------------------------------------------------------------
# storage URLs: malformed, and credentials


@pytest.mark.parametrize(
    ("where", "url", "problem"),
    [
        (
            "--storage",
            f"postgresql://gw:{SECRET}@db.example:abc/gw",
            "port 'abc' is not a number between 1 and 65535",
        ),
        (
            "--storage",
            f"postgresql+psycopg2://gw:{SECRET}@127.0.0.1:99999/gw",
            "port '99999' is not a number between 1 and 65535",
        ),
        (
            "--storage",
            f"postgresql://[::1/gw?password={SECRET}",
            "IPv6 host '[::1' has no closing ']' (write [::1]:5432)",
        ),
        (
            "--storage",
            f"mysql://gw:{SECRET}@::1/gw",
            "host '::1': an IPv6 address must be in brackets ([::1]:5432)",
        ),
        (
            "optimise.storage",
            f"postgresql://gw:{SECRET}@db.example:abc/gw?passfile=/home/gw/{SECRET}.pgpass",
            "port 'abc' is not a number between 1 and 65535",
        ),
        (
            "--storage",
            f"foo://gw:{SECRET}@db.example/gw",
            "unknown database 'foo'; allowed: sqlite, postgresql, mysql (each with an optional "
            "+driver), or a journal file path",
        ),
        (
            "--storage",
            f"sqlite://study.db?password={SECRET}",
            "a SQLite URL is sqlite:///relative/path.db or sqlite:////absolute/path.db",
        ),
    ],
    ids=[
        "port-abc",
        "port-99999",
        "ipv6-unclosed",
        "ipv6-unbracketed",
        "config-port-abc",
        "unknown-scheme",
        "sqlite-two-slashes",
    ],
)
def test_malformed_storage_url_exits_2_naming_its_option(tmp_path, where, url, problem):
    if where == "--storage":
        cfg = _config(tmp_path)
        proc = _refused(str(cfg), "--output", str(tmp_path / "res/fault.nc"), "--storage", url)
        label = "--storage "
    else:
        cfg = _config(tmp_path, storage=url)
        proc = _refused(str(cfg), "--output", str(tmp_path / "res/fault.nc"))
        label = f"{cfg}: optimise.storage "
    line = _error_line(proc, 2)
    assert line.startswith(f"groovewear optimise: {label}")
    assert line.endswith(f": {problem}")
    assert "***" in line
    assert not (tmp_path / "res").exists()  # refused before anything was created
    _no_secret_anywhere(tmp_path, proc.stdout, proc.stderr)


@pytest.mark.parametrize(
    ("url", "shown", "reason"),
    [
        (
            f"postgresql://gw:{SECRET}@127.0.0.1:1/gw?password={SECRET}&passfile=/x/{SECRET}",
            "postgresql://gw:***@127.0.0.1:1/gw?password=***&passfile=***",
            'connection to server at "127.0.0.1", port 1 failed: Connection refused',
        ),
        (
            f"postgresql+psycopg2://gw:{SECRET.replace('P', '%50')}@127.0.0.1:1/gw",
            "postgresql+psycopg2://gw:***@127.0.0.1:1/gw",
            'connection to server at "127.0.0.1", port 1 failed: Connection refused',
        ),
        (
            f"mysql://gw:{SECRET}@127.0.0.1:1/gw?ssl_key=/x/{SECRET}.pem",
            "mysql://gw:***@127.0.0.1:1/gw?ssl_key=***",
            "Failed to import DB access module",
        ),
    ],
    ids=["pg-refused", "pg-psycopg2-encoded", "mysql-no-driver"],
)
def test_database_that_cannot_be_opened_never_shows_a_credential(tmp_path, url, shown, reason):
    cfg = _config(tmp_path)
    proc = _run(str(cfg), "--output", str(tmp_path / "res/fault.nc"), "--storage", url)
    line = _error_line(proc, 2)
    assert line.startswith(f"groovewear optimise: --storage {shown}: cannot open (")
    assert reason in line
    _no_secret_anywhere(tmp_path, proc.stdout, proc.stderr)


@pytest.mark.parametrize("where", ["--storage", "optimise.storage"])
def test_credentials_in_a_working_storage_url_are_masked_everywhere(tmp_path, where):
    url = f"sqlite:///{tmp_path}/db/fault.db?password={SECRET}&sslpassword={SECRET}"
    shown = f"sqlite:///{tmp_path}/db/fault.db?password=***&sslpassword=***"
    (tmp_path / "db").mkdir()
    out = tmp_path / "res" / "fault.nc"
    if where == "--storage":
        proc = _run(str(_config(tmp_path)), "--output", str(out), "--storage", url)
    else:
        proc = _run(str(_config(tmp_path, storage=url)), "--output", str(out))
    _complete(proc)
    assert f"study 'fault' ({shown}): 0 of 5 trials done" in proc.stdout
    with xr.open_dataset(out) as ds:
        assert ds.sizes["trial"] == 5
        assert ds.attrs["storage"] == shown
        if where == "optimise.storage":
            assert f'storage = "{shown}"' in ds.attrs["config"]
    storage = optuna.storages.RDBStorage(url.split("?")[0])
    assert len(optuna.load_study(study_name="fault", storage=storage).get_trials()) == 5
    storage.engine.dispose()
    _no_secret_anywhere(tmp_path, proc.stdout, proc.stderr)
    assert sorted(p.name for p in (tmp_path / "db").iterdir()) == [
        "fault.db",
        "fault.db.study-lock",
    ]


def test_database_locked_by_another_program_during_a_study_exits_1(tmp_path):
    import sqlite3

    cfg = _config(tmp_path)
    db = tmp_path / "study.db"
    url = f"sqlite:///{db}?timeout=1"  # SQLite waits 1 s for a lock (default 5 s)
    args = (str(cfg), "--output", str(tmp_path / "fault.nc"), "--storage", url)
    proc = _start(*args, "--n-trials", "40", delay=0.3, output=subprocess.PIPE)

    def completed() -> list:
        try:
            storage = optuna.storages.RDBStorage(f"sqlite:///{db}")
            trials = optuna.load_study(study_name="fault", storage=storage).get_trials()
            storage.engine.dispose()
        except Exception:  # the study not created yet
            return []
        return _snapshot(trials)

    wait_for(lambda: len(completed()) >= 2, "two complete trials")
    holder = sqlite3.connect(db, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")  # another program locks the whole database
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    assert without_progress(err) == [
        f"groovewear optimise: --storage {url}: the database failed during the study "
        "((sqlite3.OperationalError) database is locked); every trial it completed is kept: "
        "fix the cause and rerun the same command to resume"
    ]
    before = completed()
    assert 2 <= len(before) < 40
    rerun = _here(*args, "--n-trials", str(len(before) + 2))
    _complete(rerun)
    after = completed()
    assert after[: len(before)] == before
    assert len(after) == len(before) + 2


# ------------------------------------------------------------------------------------------
# run-time I/O failures


def test_read_only_results_folder_exits_1_naming_the_path(tmp_path):
    cfg = _config(tmp_path)
    res = tmp_path / "res"
    res.mkdir()
    journal = tmp_path / "store" / "fault.journal"
    proc = _run(
        str(cfg),
        "--output",
        str(res / "fault.nc"),
        "--storage",
        str(journal),
        prefix=_read_only(res),
    )
    line = _error_line(proc, 1)
    assert line == f"groovewear optimise: {res}/fault.nc.lock: Read-only file system (EROFS)"
    assert not journal.exists()  # nothing ran
    assert list(res.iterdir()) == []


def test_read_only_storage_folder_exits_1_and_leaves_the_journal_as_it_was(study):
    cfg, out, journal = study
    store = journal.parent / "store"
    store.mkdir()
    kept = store / journal.name
    shutil.move(journal, kept)
    data = kept.read_bytes()
    res = journal.parent / "res"
    proc = _run(
        str(cfg),
        "--output",
        str(res / "fault.nc"),
        "--storage",
        str(kept),
        "--n-trials",
        "8",
        prefix=_read_only(store),
    )
    line = _error_line(proc, 1)
    assert line == f"groovewear optimise: {kept}.write-lock: Read-only file system (EROFS)"
    assert kept.read_bytes() == data
    assert list(res.iterdir()) == []  # the results lock was released and removed


def test_results_path_that_is_a_folder_exits_2(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "fault.nc"
    out.mkdir()
    line = _error_line(_refused(str(cfg), "--output", str(out)), 2)
    assert line == f"groovewear optimise: --output {out}: is a folder, expected a file name"
    assert not out.with_suffix(".journal").exists()


def test_results_path_under_a_file_exits_2(tmp_path):
    cfg = _config(tmp_path)
    (tmp_path / "res").write_text("a file, not a folder")
    out = tmp_path / "res" / "fault.nc"
    line = _error_line(_refused(str(cfg), "--output", str(out)), 2)
    assert line == (f"groovewear optimise: --output {out}: {tmp_path}/res is a file, not a folder")


@pytest.mark.parametrize("fault", ["folder", "under-a-file"])
def test_journal_path_that_cannot_be_a_file_exits_2(tmp_path, fault):
    cfg = _config(tmp_path)
    if fault == "folder":
        journal = tmp_path / "store.journal"
        journal.mkdir()
        expected = f"--storage {journal}: is a folder, expected a file name"
    else:
        (tmp_path / "store").write_text("a file, not a folder")
        journal = tmp_path / "store" / "fault.journal"
        expected = f"--storage {journal}: {tmp_path}/store is a file, not a folder"
    out = tmp_path / "fault.nc"
    line = _error_line(_refused(str(cfg), "--output", str(out), "--storage", str(journal)), 2)
    assert line == f"groovewear optimise: {expected}"
    assert not out.exists()
    assert not Path(f"{out}.lock").exists()


def test_debug_prints_the_traceback_then_the_line(tmp_path):
    # a failure at run time: the results file's folder is read-only
    cfg = _config(tmp_path)
    res = tmp_path / "res"
    res.mkdir()
    out = res / "fault.nc"
    journal = tmp_path / "store" / "fault.journal"
    proc = _run(
        str(cfg), "--output", str(out), "--storage", str(journal), "--debug", prefix=_read_only(res)
    )
    assert proc.returncode == 1
    assert proc.stderr.startswith("Traceback (most recent call last):")
    assert "OSError" in proc.stderr or "Read-only" in proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"groovewear optimise: {res}/fault.nc.lock: Read-only file system (EROFS)"
    )
