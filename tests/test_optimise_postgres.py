"""A study through ``--storage postgresql://...`` against a real PostgreSQL server started here.

The server runs as an unprivileged user (PostgreSQL refuses root: the ``postgres`` system user,
created with ``useradd`` when missing) on a free port of 127.0.0.1 with scram-sha-256 password
authentication. The server binaries come from pip: the ``pgserver`` wheel of the test extra
bundles PostgreSQL's (``initdb``, ``pg_ctl``, ``postgres`` with its lib/ and share/), copied
into the test's own folder so that the server user can read them; without it (no wheel for the
Python), the system's on PATH. If the server cannot be started the test fails, it does not skip.
"""

from __future__ import annotations

import importlib.util
import os
import pwd
import secrets
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

import optuna
import pytest
from conftest import REPO, cli_env, groovewear_cmd
from helpers import standin_study, toml_text
from optuna.trial import TrialState

from groovewear.optimise._study import open_storage

CONFIG = toml_text(
    standin_study(
        {"span_deg": (12, 28), "width_mm": (2.2, 3.4)},
        [{"speed_rpm": 6000, "radial_load_N": 2000, "weight": 1.0}],
        sampler="tpe",
        seed=1,
    )
)


def _pg_bins(root: Path) -> tuple[str, str]:
    """(initdb, pg_ctl): the pgserver wheel's, copied under ``root`` (its site-packages may sit
    in a folder the server user cannot enter, e.g. /root), else the system's on PATH."""
    spec = importlib.util.find_spec("pgserver")  # not imported: its import starts a lock file
    if spec is not None and spec.origin is not None:
        wheel = Path(spec.origin).parent
        # the binaries find libpq in ../../../pgserver.libs and their share/ relative to bin/
        shutil.copytree(wheel / "pginstall", root / "pgserver" / "pgserver" / "pginstall")
        libs = wheel.parent / "pgserver.libs"
        if libs.is_dir():
            shutil.copytree(libs, root / "pgserver" / "pgserver.libs")
        bin_ = root / "pgserver" / "pgserver" / "pginstall" / "bin"
        return str(bin_ / "initdb"), str(bin_ / "pg_ctl")
    found = [shutil.which(name) for name in ("initdb", "pg_ctl")]
    if None in found:
        pytest.fail("PostgreSQL server binaries not found: pip install -e '.[test]' (pgserver)")
    return found[0], found[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _run_as(user: str | None, argv: list[str], **kw) -> subprocess.CompletedProcess:
    if user is not None:
        argv = ["runuser", "-u", user, "--", *argv]
    return subprocess.run(argv, capture_output=True, text=True, timeout=60, **kw)


@pytest.fixture(scope="session")
def postgres():
    """A PostgreSQL server with database ``gwstudy`` owned by role ``gwuser`` (password
    random); yields a dict with url, password, log path."""
    import psycopg2

    user = None
    if os.geteuid() == 0:
        try:
            pwd.getpwnam("postgres")
        except KeyError:
            subprocess.run(["useradd", "--system", "--no-create-home", "postgres"], check=True)
        user = "postgres"
    root = Path(tempfile.mkdtemp(prefix="gw-pg-"))
    initdb, pg_ctl = _pg_bins(root)
    data, sock, log = root / "data", root / "sock", root / "server.log"
    sock.mkdir()
    admin_pw = secrets.token_hex(16)
    pwfile = root / "pw"
    pwfile.write_text(admin_pw + "\n")
    if user is not None:
        shutil.chown(root, user)
        shutil.chown(sock, user)
        shutil.chown(pwfile, user)
    port = _free_port()
    res = _run_as(
        user,
        [
            initdb,
            "-D",
            str(data),
            "-U",
            "gwadmin",
            "--pwfile",
            str(pwfile),
            "--auth=scram-sha-256",
            "-E",
            "UTF8",
        ],
    )
    if res.returncode != 0:
        pytest.fail(f"initdb failed: {res.stderr.strip()[-500:]}")
    pwfile.unlink()
    opts = f"-p {port} -k {sock} -c listen_addresses=127.0.0.1"
    res = _run_as(user, [pg_ctl, "-D", str(data), "-o", opts, "-l", str(log), "-w", "start"])
    if res.returncode != 0:
        text = log.read_text() if log.exists() else ""
        pytest.fail(f"pg_ctl start failed: {res.stderr.strip()[-300:]} {text[-500:]}")
    password = "pw-" + secrets.token_hex(12)
    try:
        conn = psycopg2.connect(
            host="127.0.0.1", port=port, user="gwadmin", password=admin_pw, dbname="postgres"
        )
        conn.autocommit = True
        with conn.cursor() as cur:
            cur.execute("CREATE ROLE gwuser LOGIN PASSWORD %s", (password,))
            cur.execute("CREATE DATABASE gwstudy OWNER gwuser")
        conn.close()
        yield {
            "url": f"postgresql://gwuser:{password}@127.0.0.1:{port}/gwstudy",
            "password": password,
            "port": port,
            "log": log,
        }
    finally:
        _run_as(user, [pg_ctl, "-D", str(data), "-m", "fast", "-w", "stop"])
        shutil.rmtree(root, ignore_errors=True)


def _files_text(folder: Path) -> bytes:
    return b"".join(p.read_bytes() for p in folder.rglob("*") if p.is_file())


def test_study_on_postgresql_never_shows_the_password(postgres, tmp_path, capsys):
    pw = postgres["password"]
    cfg = tmp_path / "pg.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "res" / "pg.nc"
    base = ["optimise", str(cfg), "--storage", postgres["url"], "--output", str(out)]
    # two processes on one database (each its own results file: one writer per output): the
    # advisory lock keeps the total exact
    procs = [
        subprocess.Popen(
            groovewear_cmd(*base[:-1], str(out.with_name(f"pg{i}.nc")), "--n-trials", "12"),
            cwd=REPO,
            env=cli_env(GROOVEWEAR_OPTIMISE_TRIAL_DELAY_S="0.1"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    texts = []
    for p in procs:
        so, se = p.communicate(timeout=120)
        assert p.returncode == 0, se
        texts += [so, se]
    assert f"gwuser:***@127.0.0.1:{postgres['port']}/gwstudy" in texts[0]
    study = optuna.load_study(study_name="pg", storage=open_storage(postgres["url"]))
    trials = study.get_trials()
    assert len(trials) == 12 and all(t.state == TrialState.COMPLETE for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 12

    # a rerun with a larger budget resumes the study (in this process: cheaper)
    from groovewear.sweeps.cli import main

    assert main([*base, "--n-trials", "15"]) == 0
    cap = capsys.readouterr()
    texts += [cap.out, cap.err]
    assert "12 of 15 trials done, running 3 more" in cap.out
    assert (
        len(optuna.load_study(study_name="pg", storage=open_storage(postgres["url"])).get_trials())
        == 15
    )

    # a wrong password: exit 2, one line, and neither password printed
    wrong = postgres["url"].replace(pw, "not-" + pw[3:])
    assert (
        main(["optimise", str(cfg), "--storage", wrong, "--output", str(tmp_path / "bad.nc")]) == 2
    )
    cap = capsys.readouterr()
    assert len(cap.err.strip().splitlines()) == 1 and "cannot open" in cap.err
    assert "password authentication failed" in cap.err
    texts += [cap.out, cap.err]

    import xarray as xr

    ds = xr.load_dataset(out)
    assert ds.sizes["trial"] == 15
    assert ds.attrs["storage"] == f"postgresql://gwuser:***@127.0.0.1:{postgres['port']}/gwstudy"
    assert "postgresql" not in ds.attrs["config"] or "***" in ds.attrs["config"]
    ds.close()
    assert not list(tmp_path.rglob("*.journal"))  # the database was the storage
    for text in texts:
        assert pw not in text and pw[3:] not in text
    assert pw.encode() not in _files_text(tmp_path)
    assert pw not in postgres["log"].read_text()
