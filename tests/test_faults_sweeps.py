"""Fault injection on the sweep side (issue 13): every case runs ``groovewear`` and checks the
exit status, the one-line message (no traceback) and the data left behind.

The cases about the process itself (the module's clean run, a live sweep attacked by a second
writer, kill -9, the disk-full resume, ``--debug``) run the command in a subprocess with a
local cluster of its own. The others run the same ``main`` in this process
(:func:`conftest.run_cli_here`), a sweep on the session's running cluster (``--scheduler``,
:func:`scheduler`): without a new interpreter and cluster, about 4 s of CPU less a run.

Faults the machine cannot produce on demand (a full disk, a read-only file system, a model that
refuses a point) are injected by :func:`inject` (``INJECT``), which replaces one function: in
a subprocess through ``faults.py``, a small wrapper written into the module's folder that
injects the fault and then runs ``groovewear.sweeps.cli.main`` with the given arguments, in
this process by :func:`here` for the duration of the command (see docs/reliability.md for
the same cases by hand). Sweeps use the stand-in model and one worker; the ones that must
still be running while another command runs slow the stand-in down with
``GROOVEWEAR_STANDIN_DELAY``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import cli_env, kill_9_when, part_files, run_cli, run_cli_here, start_cli, wait_for
from helpers import FAULT_SWEEP, assert_datasets_equal, without_progress

from groovewear.sweeps.partfiles import PART_RECORDS

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

SWEEP = FAULT_SWEEP
N_BATCHES = 20
SUMMARY = re.compile(
    r"wrote .*: (\d+) points: (\d+) ok, (\d+) infeasible, (\d+) failed; "
    r"computed (\d+) batches \((\d+) reused\)"
)

INJECT = '''
import errno
import os


def inject(fault, arg, setattr):
    """Inject FAULT (with its ARG) into this process: one function replaced, by
    setattr(owner, name, value)."""

    def oserror(code, *paths):
        return OSError(code, os.strerror(code), *paths)

    if fault == "enospc-after":  # the disk fills up: every fsync after the first ARG fails
        real_fsync, calls = os.fsync, [0]

        def fsync(fd):
            calls[0] += 1
            if calls[0] > int(arg):
                raise oserror(errno.ENOSPC)
            real_fsync(fd)

        setattr(os, "fsync", fsync)
    elif fault == "oserror-after":  # ARG = CODE:K: creating part files fails after K parts
        import builtins

        code, after = arg.split(":")

        real_open, calls = builtins.open, [0]

        def open_(file, mode="r", *a, **k):
            if str(file).endswith(".tmp") and ".parts" in str(file) and "w" in mode:
                calls[0] += 1
                if calls[0] > int(after):
                    raise oserror(getattr(errno, code), str(file))
            return real_open(file, mode, *a, **k)

        setattr(builtins, "open", open_)
    elif fault == "enospc-assemble":  # the disk fills up while the final file is written
        from groovewear.sweeps import engine

        def assemble(parts, target, *a, **k):
            raise oserror(errno.ENOSPC, str(target))

        setattr(engine, "assemble", assemble)
    elif fault == "erofs-savefig":  # a plot into a read-only file system
        import matplotlib.figure

        def savefig(self, fname, *a, **k):
            raise oserror(errno.EROFS, str(fname))

        setattr(matplotlib.figure.Figure, "savefig", savefig)
    elif fault == "model-refuses":  # a valid point the model cannot compute
        from groovewear.model import standin

        def refuse(params):
            raise ValueError("no ring displacement carries the radial load (all balls in the groove?)")

        setattr(standin, "evaluate_standin", refuse)
    else:
        raise SystemExit(f"unknown fault {fault}")
'''

SHIM = (
    '"""python faults.py FAULT ARG -- GROOVEWEAR ARGS: run groovewear with one fault injected."""'
    + INJECT
    + """

# Dask's worker processes import this file again (as __mp_main__): inject only here
if __name__ == "__main__":
    import sys

    inject(sys.argv[1], sys.argv[2], setattr)

    from groovewear.sweeps.cli import main

    sys.exit(main(sys.argv[4:]))
"""
)
_INJECTED: dict = {}
exec(INJECT, _INJECTED)  # the same inject() for commands run in this process


# --------------------------------------------------------------------------------------------
# helpers and fixtures


def run(*args: str, cwd: Path, env: dict | None = None, timeout: float = 120):
    """The command in a subprocess; should it hang, the failure shows what it printed and the
    Dask log of its output's parts folder (its cluster's lines go there)."""
    try:
        return run_cli(*args, cwd=cwd, env=env, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        out = Path(cwd, args[args.index("-o") + 1]) if "-o" in args else None
        log = out.with_name(out.name + ".parts") / "dask.log" if out else None
        logged = log.read_text()[-4000:] if log and log.is_file() else "(no dask.log)"
        raise AssertionError(f"{exc}\nstderr: {exc.stderr}\n{log}:\n{logged}") from exc


@pytest.fixture(scope="module")
def scheduler(dask_client) -> str:
    """The address of the session's running Dask cluster. The runs whose resume, messages or
    data (not their own process or cluster) are under test run ``main`` in this process on it
    (:func:`here`): no new interpreter and cluster each (about 4 s of CPU a run). The module's
    clean run, the live and the killed sweeps, the disk-full resume and the ``--debug`` case
    stay ``groovewear`` subprocesses with a local cluster of their own."""
    return dask_client.scheduler.address


def here_args(work: Path, out: Path, scheduler: str, *extra: str) -> list[str]:
    """:func:`sweep_args` on the running cluster ``scheduler`` instead of a local one."""
    return [
        "sweep",
        str(work / "sweep.toml"),
        "-o",
        str(out),
        "--scheduler",
        scheduler,
        "-q",
        *extra,
    ]


def here(*args: str, cwd: Path, fault: tuple[str, str] | None = None):
    """``groovewear ARGS`` run in this process (:func:`conftest.run_cli_here`), with
    ``fault`` = (FAULT, ARG) injected while it runs (the shim's :func:`inject`, undone after)."""
    if fault is None:
        return run_cli_here(*args, cwd=cwd)
    with pytest.MonkeyPatch.context() as patch:
        _INJECTED["inject"](*fault, patch.setattr)
        return run_cli_here(*args, cwd=cwd)


def error_line(proc: subprocess.CompletedProcess, status: int) -> str:
    """The one error line of a failed command (besides Dask's dashboard note), after checking
    the exit status and that no traceback was printed."""
    assert proc.returncode == status, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = without_progress(proc.stderr)  # its progress lines and Dask's dashboard note aside
    assert len(lines) == 1, proc.stderr
    return lines[0]


def assert_fails(proc, status: int, pattern: str) -> None:
    """Exit ``status`` with exactly one line on stderr matching ``pattern`` (whole line)."""
    line = error_line(proc, status)
    assert re.fullmatch(pattern, line), f"{line!r} does not match {pattern!r}"


def summary(proc) -> tuple[int, ...]:
    assert proc.returncode == 0, proc.stderr
    counts = SUMMARY.search(proc.stdout)
    assert counts, proc.stdout
    return tuple(map(int, counts.groups()))


def parts_of(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """The module's folder: the sweep config (one file, so that every dataset has the same
    title), the fault shim, and the clean run's dataset ``clean.nc``."""
    folder = tmp_path_factory.mktemp("faults")
    (folder / "sweep.toml").write_text(SWEEP)
    (folder / "faults.py").write_text(SHIM)
    proc = run("sweep", "sweep.toml", "-o", "clean.nc", "--workers", "1", "-q", cwd=folder)
    assert summary(proc)[:4] == (80, 80, 0, 0)
    return folder


def shim(work: Path, fault: str, arg: str, *args: str, cwd: Path):
    return subprocess.run(
        [sys.executable, str(work / "faults.py"), fault, arg, "--", *args],
        capture_output=True,
        text=True,
        env=cli_env(),
        cwd=cwd,
        timeout=120,
    )


def sweep_args(work: Path, out: Path, *extra: str) -> list[str]:
    return ["sweep", str(work / "sweep.toml"), "-o", str(out), "--workers", "1", "-q", *extra]


def start_sweep(work: Path, out: Path, delay: float, output) -> subprocess.Popen:
    """Start the sweep of :func:`sweep_args` in a process group of its own, each point taking
    ``delay`` seconds more, its stdout and stderr ``output`` (``subprocess.PIPE``,
    ``subprocess.DEVNULL`` or an open file)."""
    env = cli_env(GROOVEWEAR_STANDIN_DELAY=str(delay))
    return start_cli(*sweep_args(work, out), env=env, cwd=work, output=output, new_session=True)


def assert_equals_clean(work: Path, out: Path) -> None:
    assert_datasets_equal(out, work / "clean.nc")  # every variable and attribute but `created`
    assert not parts_of(out).exists() and not out.with_name(out.name + ".lock").exists()


# --------------------------------------------------------------------------------------------
# one writer per output: attacks on a sweep that is running


@pytest.fixture(scope="module")
def live(work):
    """A slow sweep (0.1 s per point, ~8 s) writing ``live.nc``, running while the tests
    below attack its output; the last of them checks what it wrote. Once its first part is
    written it is stopped (SIGSTOP to its process group: it still holds its lock and its
    parts) until that last test continues it, so that it outlasts the attacks however long a
    loaded machine makes them."""
    out = work / "live.nc"
    proc = start_sweep(work, out, 0.1, subprocess.PIPE)
    try:
        wait_for(lambda: part_files(out) >= 1 or proc.poll() is not None, "the first part")
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGSTOP)
        yield proc, out
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


LOCKED = r"groovewear sweep: {out}: another groovewear process \(pid {pid}\) is writing it; " + (
    r"wait for it to finish or stop it, then run groovewear sweep again \(lock file live\.nc\.lock\)"
)


@pytest.mark.parametrize(
    "extra",
    [
        ["--set", "operating.duration_h=1"],  # the corruption of issue 13: another config
        ["--overwrite"],  # must not delete the live run's parts
        [],  # must not be called "interrupted"
        ["--resume"],
    ],
    ids=["other config", "overwrite", "no flag", "resume"],
)
def test_second_writer_is_refused_while_a_sweep_runs(live, work, extra):
    proc, out = live
    before = sorted(p.name for p in parts_of(out).glob("batch-*.npz"))
    attack = run_cli_here(*sweep_args(work, out, *extra), cwd=work)
    pattern = LOCKED.format(out=re.escape(str(out)), pid=proc.pid)
    assert_fails(attack, 2, pattern)
    assert "interrupted" not in attack.stderr
    after = {p.name for p in parts_of(out).glob("batch-*.npz")}
    assert set(before) <= after  # nothing of the live run deleted
    assert proc.poll() is None, "the live run should outlast the attacks"


def test_live_sweep_finishes_unharmed(live, work):
    proc, out = live
    os.killpg(proc.pid, signal.SIGCONT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert SUMMARY.search(stdout).groups()[:4] == ("80", "80", "0", "0")
    assert_equals_clean(work, out)  # duration 3 h everywhere: no point of the 1 h attacker
    with xr.open_dataset(out) as ds:
        assert "duration_h = 3.0" in ds.attrs["config"]


def test_kill_9_leaves_no_stale_lock_and_resume_equals_a_clean_run(work, scheduler, tmp_path):
    out, log = tmp_path / "killed.nc", tmp_path / "killed.log"
    with open(log, "w") as output:  # what it printed, should it stop before the kill
        proc = start_sweep(work, out, 0.05, output)
        try:
            kill_9_when(proc, lambda: part_files(out) >= 3, "three parts")
        except AssertionError as exc:
            raise AssertionError(log.read_text()) from exc
    done = part_files(out)
    lock = out.with_name("killed.nc.lock")
    assert lock.read_text().strip() == str(proc.pid)  # left behind by kill -9 ...
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)  # ... taken over
    assert summary(resumed) == (80, 80, 0, 0, N_BATCHES - done, done)
    assert f"resume: {done} of {N_BATCHES} batches done" in resumed.stderr
    assert "warning" not in resumed.stderr
    assert_equals_clean(work, out)


# --------------------------------------------------------------------------------------------
# a full disk, a read-only file system, then --resume


DISK_FULL = (
    r"groovewear sweep: {parts}/batch-\d{{6}}\.npz: No space left on device \(ENOSPC\); "
    r"5 of 20 batches are kept in {parts}: fix the cause \(free space, permissions\) and rerun "
    r"with --resume"
)


@pytest.fixture(scope="module")
def interrupted(work) -> Path:
    """The parts folder of a sweep stopped by a full disk after 5 of its 20 batches."""
    out = work / "full.nc"
    proc = shim(work, "enospc-after", "5", *sweep_args(work, out), cwd=work)
    assert_fails(proc, 1, DISK_FULL.format(parts=re.escape(str(parts_of(out)))))
    assert part_files(out) == 5 and not out.exists()
    assert not list(parts_of(out).glob("*.tmp"))  # the failed part's temporary file is gone
    assert not out.with_name("full.nc.lock").exists()
    return parts_of(out)


def test_disk_full_during_a_sweep_resumes_after_space_is_freed(work, interrupted, tmp_path):
    out = tmp_path / "full.nc"
    shutil.copytree(interrupted, parts_of(out))
    resumed = run(*sweep_args(work, out, "--resume"), cwd=work)  # the disk has room again
    assert summary(resumed) == (80, 80, 0, 0, 15, 5)
    assert "resume: 5 of 20 batches done, computing 15" in resumed.stderr
    # the real command with its own cluster: nothing Dask logs while it closes reaches the user
    assert without_progress(resumed.stderr) == ["resume: 5 of 20 batches done, computing 15"]
    assert_equals_clean(work, out)


def test_overwrite_stopped_by_a_full_disk_keeps_the_earlier_output(work, scheduler, tmp_path):
    out = tmp_path / "kept.nc"
    shutil.copyfile(work / "clean.nc", out)
    earlier = out.read_bytes()
    args = here_args(work, out, scheduler, "--overwrite")
    proc = here(*args, cwd=work, fault=("enospc-after", "5"))
    assert_fails(proc, 1, DISK_FULL.format(parts=re.escape(str(parts_of(out)))))
    assert out.read_bytes() == earlier  # replaced only by a complete new file
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(resumed) == (80, 80, 0, 0, 15, 5)
    assert_equals_clean(work, out)


def test_a_run_stopped_before_its_manifest_leaves_nothing_to_resume(work, scheduler, tmp_path):
    """A parts folder without manifest and parts (killed right after creating it) is not
    called an interrupted sweep: the next plain run starts afresh."""
    out = tmp_path / "early.nc"
    parts_of(out).mkdir()
    (parts_of(out) / PART_RECORDS).touch()
    proc = here(*here_args(work, out, scheduler), cwd=work)
    assert summary(proc) == (80, 80, 0, 0, 20, 0)
    assert "interrupted" not in proc.stderr
    assert_equals_clean(work, out)


def test_disk_full_while_assembling_keeps_every_part(work, scheduler, tmp_path):
    out = tmp_path / "asm.nc"
    proc = here(*here_args(work, out, scheduler), cwd=work, fault=("enospc-assemble", "0"))
    tmp = re.escape(str(tmp_path / ".asm.nc.")) + r"\d+\.tmp"
    parts = re.escape(str(parts_of(out)))
    assert_fails(
        proc,
        1,
        rf"groovewear sweep: {tmp}: No space left on device \(ENOSPC\); all 20 batches are kept "
        rf"in {parts}: fix the cause \(free space, permissions\) and rerun with --resume",
    )
    assert part_files(out) == 20 and not out.exists()
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(resumed) == (80, 80, 0, 0, 0, 20)
    assert_equals_clean(work, out)


@pytest.mark.parametrize(
    ("code", "reason"),
    [
        ("EROFS", "Read-only file system"),
        ("EACCES", "Permission denied"),  # PermissionError
        ("EDQUOT", "Disk quota exceeded"),
    ],
)
def test_write_refused_during_a_sweep_then_resume(work, scheduler, tmp_path, code, reason):
    out = tmp_path / "ro.nc"
    proc = here(*here_args(work, out, scheduler), cwd=work, fault=("oserror-after", f"{code}:3"))
    parts = re.escape(str(parts_of(out)))
    assert_fails(
        proc,
        1,
        rf"groovewear sweep: {parts}/\.batch-\d{{6}}\.npz\.\d+\.tmp: {reason} \({code}\); "
        rf"3 of 20 batches are kept in {parts}: fix the cause \(free space, permissions\) and "
        r"rerun with --resume",
    )
    assert part_files(out) == 3
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(resumed) == (80, 80, 0, 0, 17, 3)
    assert_equals_clean(work, out)


def test_debug_prints_the_traceback_then_the_same_line(work, tmp_path):
    out = tmp_path / "dbg.nc"
    proc = shim(work, "enospc-after", "2", "--debug", *sweep_args(work, out), cwd=work)
    assert proc.returncode == 1
    assert proc.stderr.count("Traceback (most recent call last):") >= 1
    assert "OSError: [Errno 28] No space left on device" in proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert re.fullmatch(
        r"groovewear sweep: .*/batch-\d{6}\.npz: No space left on device \(ENOSPC\); 2 of 20 "
        r"batches are kept in .*: fix the cause \(free space, permissions\) and rerun with "
        r"--resume",
        last,
    )


# --------------------------------------------------------------------------------------------
# damaged part files on --resume


def _records(parts: Path) -> dict[str, dict]:
    lines = (parts / PART_RECORDS).read_text().splitlines()
    return {json.loads(line)["part"]: json.loads(line) for line in lines}


def _truncate(part: Path, parts: Path) -> str:
    size = part.stat().st_size
    part.write_bytes(part.read_bytes()[: size // 2])
    return rf"is truncated \({size // 2} of {size} bytes\)"


def _empty(part: Path, parts: Path) -> str:
    part.write_bytes(b"")
    return "is empty"


def _flip_a_byte(part: Path, parts: Path) -> str:
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0xFF
    part.write_bytes(bytes(data))
    return "does not match its recorded sha256"


def _grow(part: Path, parts: Path) -> str:
    size = part.stat().st_size
    with open(part, "ab") as fh:
        fh.write(b"\0" * 10)
    return rf"has {size + 10} bytes, {size} recorded"


def _garbage_without_record(part: Path, parts: Path) -> str:
    records = parts / PART_RECORDS
    kept = [ln for ln in records.read_text().splitlines() if part.name not in ln]
    records.write_text("".join(f"{ln}\n" for ln in kept))
    part.write_bytes(b"not a zip file at all")
    return (
        rf"has no record in {PART_RECORDS} and is unreadable \(BadZipFile: "
        r"File is not a zip file\)"
    )


@pytest.mark.parametrize(
    "damage",
    [_truncate, _empty, _flip_a_byte, _grow, _garbage_without_record],
    ids=["truncated", "empty", "one byte changed", "longer", "garbage without record"],
)
def test_damaged_part_is_recomputed_with_a_warning(work, interrupted, scheduler, tmp_path, damage):
    out = tmp_path / "damaged.nc"
    parts = parts_of(out)
    shutil.copytree(interrupted, parts)
    victim = sorted(parts.glob("batch-*.npz"))[2]
    batch = int(victim.stem.removeprefix("batch-"))
    problem = damage(victim, parts)
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(resumed) == (80, 80, 0, 0, 16, 4)
    warnings = [ln for ln in resumed.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "Traceback" not in resumed.stderr
    assert re.fullmatch(
        rf"groovewear sweep: warning: part {re.escape(str(victim))} {problem}; "
        rf"computing batch {batch} again",
        warnings[0],
    )
    assert "resume: 4 of 20 batches done, computing 16" in resumed.stderr
    assert_equals_clean(work, out)


def test_damaged_manifest_is_rebuilt_from_its_parts(work, interrupted, scheduler, tmp_path):
    """A manifest.json that does not parse is rebuilt from the parts, which carry their batch,
    start, count and config hash (issue 23; before: refused, every part then recomputed with
    --overwrite); the cases it cannot be rebuilt from are in tests/test_faults_hardening.py."""
    out = tmp_path / "manifest.nc"
    parts = parts_of(out)
    shutil.copytree(interrupted, parts)
    (parts / "manifest.json").write_text('{"config_sha256": "ab')
    proc = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(proc) == (80, 80, 0, 0, 15, 5)
    warnings = [ln for ln in proc.stderr.splitlines() if "warning" in ln]
    assert warnings == [
        f"groovewear sweep: warning: {parts / 'manifest.json'} does not parse (JSONDecodeError: "
        "Unterminated string starting at: line 1 column 19 (char 18)); rebuilt from its parts "
        "(batch_size 4, from 5 parts)"
    ]
    assert_equals_clean(work, out)


def test_part_with_a_torn_record_is_kept_when_it_reads_whole(
    work, interrupted, scheduler, tmp_path
):
    """A kill between a part's rename and its record leaves the part unrecorded (here: the
    last record cut mid-line): the part is read back whole and kept, nothing is recomputed."""
    out = tmp_path / "torn.nc"
    parts = parts_of(out)
    shutil.copytree(interrupted, parts)
    records = parts / PART_RECORDS
    text = records.read_text()
    records.write_text(text[: len(text) - 30])  # the last line cut
    assert len(_records_tolerant(parts)) == 4
    resumed = here(*here_args(work, out, scheduler, "--resume"), cwd=work)
    assert summary(resumed) == (80, 80, 0, 0, 15, 5)
    assert "warning" not in resumed.stderr
    assert_equals_clean(work, out)


def _records_tolerant(parts: Path) -> list[str]:
    out = []
    for line in (parts / PART_RECORDS).read_text().splitlines():
        try:
            out.append(json.loads(line)["part"])
        except ValueError:
            continue
    return out


def test_every_part_is_recorded_with_its_size_and_sha256(interrupted):
    import hashlib

    records = _records(interrupted)
    parts = sorted(interrupted.glob("batch-*.npz"))
    assert sorted(records) == [p.name for p in parts] and len(parts) == 5
    for part in parts:
        data = part.read_bytes()
        assert records[part.name]["size"] == len(data)
        assert records[part.name]["sha256"] == hashlib.sha256(data).hexdigest()


# --------------------------------------------------------------------------------------------
# size guard


def refused_by_the_size_guard(tmp_path, text: str, points: str, limit: str, needed: str, *args):
    """``groovewear sweep`` (with ``args``) of the config ``text``, in tmp_path/sweep.toml,
    exits 2 before writing anything: its ``points`` (a pattern) exceed execution.max_points =
    ``limit``, which ``needed`` would raise enough. The config's path."""
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(text)
    proc = run_cli_here("sweep", str(cfg), "-o", str(tmp_path / "sweep.nc"), *args, cwd=tmp_path)
    assert_fails(
        proc,
        2,
        rf"groovewear sweep: {re.escape(str(cfg))}: sweep: {points} exceed "
        rf"execution\.max_points = {limit}; raise it in \[execution\] "
        rf"\(or --set execution\.max_points={needed}\) to run it",
    )
    assert list(tmp_path.iterdir()) == [cfg]
    return cfg


def test_size_guard_refuses_a_billion_point_grid(tmp_path):
    refused_by_the_size_guard(
        tmp_path,
        '[model]\nfidelity = "standin"\n[sweep.operating]\n'
        "speed_rpm = {start = 1000, stop = 6000, num = 1000}\n"
        "radial_load_N = {start = 1000, stop = 3000, num = 1000}\n"
        "[sweep.groove]\nspan_deg = {start = 10, stop = 40, num = 1000}\n",
        r"1,000,000,000 points \(1000 x 1000 x 1000\)",
        "1,000,000",
        "1000000000",
    )


def test_size_guard_refuses_a_billion_sobol_samples(tmp_path):
    refused_by_the_size_guard(
        tmp_path,
        '[model]\nfidelity = "standin"\n[sweep]\nmode = "sobol"\nsamples = 1e9\n'
        "[sweep.operating]\nspeed_rpm = {start = 1000, stop = 6000}\n",
        "1,000,000,000 points",
        "1,000,000",
        "1000000000",
    )


def test_max_points_is_the_key_that_raises_the_guard(scheduler, tmp_path):
    cfg = refused_by_the_size_guard(
        tmp_path,
        '[model]\nfidelity = "standin"\n[execution]\nmax_points = 4\n'
        "[sweep.operating]\nspeed_rpm = [3000, 4000, 5000]\nradial_load_N = [1000, 2000]\n",
        r"6 points \(3 x 2\)",
        "4",
        "6",
        "--workers",
        "1",
    )
    out = tmp_path / "sweep.nc"
    raised = here(
        "sweep", str(cfg), "-o", str(out), "--scheduler", scheduler, "-q",
        "--set", "execution.max_points=6", cwd=tmp_path,
    )  # fmt: skip
    assert summary(raised)[:2] == (6, 6)
    with xr.open_dataset(out) as ds:
        assert ds.sizes["speed_rpm"] == 3 and ds.sizes["radial_load_N"] == 2


# --------------------------------------------------------------------------------------------
# non-finite and absurd inputs


@pytest.mark.parametrize(
    ("command", "config", "sets", "message"),
    [
        (
            "evaluate",
            "[operating]\nradial_load_N = inf\n",
            [],
            r"operating\.radial_load_N = inf: must be a finite number between 0 and 1e6 "
            r"\(0 excluded\)",
        ),
        (
            "evaluate",
            "",
            ["operating.radial_load_N=1e300"],
            r"operating\.radial_load_N = 1e300: must be a finite number between 0 and 1e6 "
            r"\(0 excluded\)",
        ),
        (
            "evaluate",
            "",
            ["operating.speed_rpm=nan"],
            r"operating\.speed_rpm = nan: must be a finite number between 0 and 100000 "
            r"\(0 excluded\)",
        ),
        (
            "evaluate",
            "[operating]\nduration_h = inf\n",
            [],
            r"operating\.duration_h = inf: must be a finite number between 0 and 1e6",
        ),
        (
            "evaluate",
            "[materials.ring]\nE_GPa = inf\nnu = 0.3\ndensity_kg_m3 = 7800\n",
            [],
            r"materials\.ring\.E_GPa = inf: must be a finite number between 0 and 2000 "
            r"\(0 excluded\)",
        ),
        (
            "evaluate",
            "",
            ["model.fatigue_exponent=nan"],
            r"model\.fatigue_exponent = nan: must be a number > 0 \(or inf\)",
        ),
        (
            "sweep",
            '[model]\nfidelity = "standin"\n[sweep.operating]\nspeed_rpm = [3000, inf]\n',
            [],
            r"operating\.speed_rpm = inf: must be a finite number between 0 and 100000 "
            r"\(0 excluded\) \(sweep point 1: speed_rpm=inf\)",
        ),
        (
            "sweep",
            '[model]\nfidelity = "standin"\n[sweep.operating]\n'
            "radial_load_N = {start = 1000, stop = nan, num = 3}\n",
            [],
            r"sweep\.operating\.radial_load_N\.stop: expected a finite number, got nan",
        ),
        (
            "sweep",
            '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = [20, 30]\n',
            ["groove.depth_mm=1e300"],
            r"groove\.depth_mm = 1e300: must be a finite number between 0 and 100 "
            r"\(0 excluded\)",
        ),
        (
            "sweep",
            '[model]\nfidelity = "standin"\n',
            ["sweep.operating.speed_rpm=[3000, nan]"],
            r"operating\.speed_rpm = nan: must be a finite number between 0 and 100000 "
            r"\(0 excluded\) \(sweep point 1: speed_rpm=nan\)",
        ),
    ],
    ids=[
        "load inf",
        "load 1e300 by --set",
        "speed nan",
        "duration inf",
        "material E inf",
        "fatigue exponent nan",
        "sweep axis inf",
        "sweep range with a nan stop",
        "--set of a base value in a sweep",
        "--set of a sweep axis",
    ],
)
def test_non_finite_or_absurd_input_exits_2_naming_key_value_and_range(
    tmp_path, command, config, sets, message
):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(config)
    args = [command, str(cfg), *(a for s in sets for a in ("--set", s))]
    if command == "sweep":
        args += ["-o", str(tmp_path / "bad.nc")]
    proc = run_cli_here(*args, cwd=tmp_path)
    assert_fails(proc, 2, rf"groovewear {command}: {re.escape(str(cfg))}: {message}")
    assert list(tmp_path.iterdir()) == [cfg]


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--workers", "100000"], "--workers 100000: must be an integer between 1 and 512"),
        (["--workers", "0"], "--workers 0: must be an integer between 1 and 512"),
        (["--batch-size", "-1"], r"--batch-size -1: must be >= 0 \(0: chosen\)"),
    ],
    ids=["100000 workers", "zero workers", "negative batch size"],
)
def test_absurd_sweep_option_exits_2_before_any_process_starts(work, tmp_path, option, message):
    out = tmp_path / "opt.nc"
    proc = run_cli_here("sweep", str(work / "sweep.toml"), "-o", str(out), *option, cwd=tmp_path)
    assert_fails(proc, 2, rf"groovewear sweep: {message}")
    assert "dask dashboard" not in proc.stderr and list(tmp_path.iterdir()) == []


def test_fatigue_exponent_inf_is_still_paper_a_static_criterion(tmp_path):
    cfg = tmp_path / "static.toml"
    cfg.write_text('[model]\nfidelity = "standin"\nfatigue_exponent = inf\n')
    proc = here("evaluate", str(cfg), "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    values = json.loads(proc.stdout)
    assert values["status"] == "ok" and values["wear_mass_mg"]["value"] > 0


def test_a_point_the_model_refuses_is_one_line_exit_1(tmp_path):
    cfg = tmp_path / "point.toml"
    cfg.write_text('[model]\nfidelity = "standin"\n')
    proc = here("evaluate", str(cfg), cwd=tmp_path, fault=("model-refuses", "0"))
    assert_fails(
        proc,
        1,
        rf"groovewear evaluate: {re.escape(str(cfg))}: the standin model failed at this point "
        r"\(ValueError: no ring displacement carries the radial load \(all balls in the "
        r"groove\?\)\)",
    )


# --------------------------------------------------------------------------------------------
# paths


def test_config_that_is_a_folder(tmp_path):
    (tmp_path / "cfg.toml").mkdir()
    proc = run_cli_here("sweep", "cfg.toml", cwd=tmp_path)
    assert_fails(proc, 2, r"groovewear sweep: cfg\.toml: is a folder, expected a TOML config file")


def test_output_that_is_a_folder(work, tmp_path):
    (tmp_path / "out.nc").mkdir()
    proc = run_cli_here(*sweep_args(work, tmp_path / "out.nc"), cwd=tmp_path)
    assert_fails(
        proc,
        2,
        rf"groovewear sweep: --output {re.escape(str(tmp_path / 'out.nc'))}: is a folder, "
        "expected a file name",
    )
    assert list((tmp_path / "out.nc").iterdir()) == []


def test_output_path_errors_name_the_config_key(tmp_path):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(
        '[model]\nfidelity = "standin"\n[output]\npath = "nowhere/out.nc"\n'
        "[sweep.operating]\nspeed_rpm = [3000]\n"
    )
    proc = run_cli_here("sweep", "cfg.toml", cwd=tmp_path)
    assert_fails(
        proc,
        2,
        r"groovewear sweep: cfg\.toml: output\.path = nowhere/out\.nc: folder nowhere does not "
        "exist",
    )


def test_plot_into_a_read_only_file_system(work):
    proc = here(
        "plot", "clean.nc", "--x", "speed_rpm", "--y", "wear_mass_mg",
        "--sel", "span_deg=24", "--sel", "width_mm=2.5", "--out", "ro.png",
        cwd=work, fault=("erofs-savefig", "0"),
    )  # fmt: skip
    assert_fails(proc, 1, r"groovewear plot: ro\.png: Read-only file system \(EROFS\)")
    assert not (work / "ro.png").exists()


def test_plot_onto_a_folder(work, tmp_path):
    (tmp_path / "plot.png").mkdir()
    proc = here(
        "plot", str(work / "clean.nc"), "--x", "speed_rpm", "--y", "wear_mass_mg",
        "--sel", "span_deg=24", "--sel", "width_mm=2.5", "--out", "plot.png",
        cwd=tmp_path,
    )  # fmt: skip
    assert_fails(proc, 1, r"groovewear plot: plot\.png: Is a directory \(EISDIR\)")


# --------------------------------------------------------------------------------------------
# queries


def test_query_names_the_config_keys_that_differ(work, tmp_path, dask_client):
    # the two files written in this process (the query, not the sweep, is under test here)
    from groovewear.sweeps.engine import plan_sweep, run_sweep

    low_raw = {
        "model": {"fidelity": "standin"},
        "sweep": {"operating": {"speed_rpm": [3000, 4000]}},
    }
    high_raw = {
        "model": {"fidelity": "standin"},
        "operating": {"duration_h": 1},
        "groove": {"depth_mm": 0.6},
        "sweep": {"operating": {"speed_rpm": [5000, 6000]}},
    }
    low, high = tmp_path / "low.nc", tmp_path / "high.nc"
    for raw, out in ((low_raw, low), (high_raw, high)):
        report = run_sweep(plan_sweep(raw, "low.toml"), out, client=dask_client, progress=False)
        assert (report.n_points, report.ok) == (2, 2)
    proc = here(
        "query", "low.nc", "high.nc", "--var", "wear_mass_mg", "--format", "csv", cwd=tmp_path
    )
    assert proc.returncode == 0
    assert proc.stderr == (
        "note: the 2 files were computed with 2 different configs; they differ in "
        "groove.depth_mm (low.nc: 0.5, high.nc: 0.6); "
        "operating.duration_h (low.nc: 3, high.nc: 1)\n"
    )
    rows = proc.stdout.splitlines()
    assert rows[0] == "speed_rpm,wear_mass_mg" and len(rows) == 5
    with xr.open_dataset(high) as ds:  # the rows are the files' values
        assert float(rows[3].split(",")[1]) == float(ds["wear_mass_mg"].sel(speed_rpm=5000))


def test_query_of_a_sweeps_parts_folder(work, interrupted):
    proc = run_cli_here("query", str(interrupted), cwd=work)
    assert_fails(
        proc,
        2,
        rf"groovewear query: {re.escape(str(interrupted))}: is a folder, the parts of a sweep "
        r"that is running or was stopped; query its output once the sweep \(or its --resume\) "
        r"has finished",
    )


@pytest.fixture(scope="module")
def study(work, scheduler) -> Path:
    cfg = work / "study.toml"
    cfg.write_text(
        '[model]\nfidelity = "standin"\n[optimise]\nobjective = "wear_mass_mg"\nn_trials = 3\n'
        "seed = 0\n[optimise.space.groove]\nspan_deg = {low = 10, high = 40}\n"
        "[[optimise.conditions]]\nspeed_rpm = 3000\nradial_load_N = 2000\n"
    )
    proc = here(
        "optimise", "study.toml", "--output", "study.nc", "--scheduler", scheduler, cwd=work
    )
    assert proc.returncode == 0, proc.stderr
    with xr.open_dataset(work / "study.nc") as ds:
        assert ds.attrs["study_name"] == "study" and ds.sizes["trial"] == 3
    return work / "study.nc"


def test_query_of_the_optimiser_trials_file(study, work):
    """The trials file is a groovewear dataset along ``trial`` (docs/api.md): query reads it."""
    proc = here("query", "study.nc", "--var", "wear_mass_mg", "--format", "csv", cwd=work)
    assert proc.returncode == 0, proc.stderr
    header, *rows = proc.stdout.strip().splitlines()
    assert header.split(",")[0] == "trial" and "wear_mass_mg" in header
    with xr.open_dataset(study) as ds:
        expected = ds["wear_mass_mg"].values
    column = header.split(",").index("wear_mass_mg")
    assert [float(r.split(",")[column]) for r in rows] == expected.tolist()


def test_plot_of_the_optimiser_trials_file(study, work):
    proc = here(
        "plot", "study.nc", "--x", "trial", "--y", "wear_mass_mg", "--out", "t.png", cwd=work
    )
    assert proc.returncode == 0, proc.stderr
    assert (work / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_clean_run_is_complete(work):
    """The reference every resumed file is compared with: 80 ok points, all finite."""
    with xr.open_dataset(work / "clean.nc") as ds:
        assert (ds["status"].values == 0).all()
        assert np.isfinite(ds["wear_mass_mg"].values).all()
        assert ds["wear_mass_mg"].shape == (5, 8, 2)
        assert ds["speed_rpm"].values.tolist() == [2000, 3000, 4000, 5000, 6000]
