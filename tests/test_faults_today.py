"""Faults found by trying the code that landed on 2026-12-18 as an adversarial user would
(docs/reliability.md, "Tried on the day's code"): each test fails without its fix."""

from __future__ import annotations

import pytest

import groovewear
from groovewear.sweeps.cli import main
from groovewear.sweeps.errors import ConfigError

TINY = '[model]\nfidelity = "standin"\n[sweep.operating]\nspeed_rpm = [2000, 3000]\n'


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.mark.parametrize(
    ("keywords", "message"),
    [
        ({"workers": "2"}, "workers '2': must be an integer between 1 and 512"),
        ({"workers": True}, "workers True: must be an integer between 1 and 512"),
        ({"workers": 1.5}, "workers 1.5: must be an integer between 1 and 512"),
        ({"batch_size": "x"}, "batch_size 'x': must be an integer >= 0 (0: chosen)"),
        ({"batch_size": 1.5}, "batch_size 1.5: must be an integer >= 0 (0: chosen)"),
        ({"batch_size": True}, "batch_size True: must be an integer >= 0 (0: chosen)"),
        ({"scheduler": 8786}, "scheduler 8786: expected an address like tcp://host:8786"),
        ({"output": 5}, "output 5: expected a file name or a Path"),
        ({"wait_workers": -1}, "wait_workers -1: must be an integer >= 0"),
        ({"wait_timeout": float("nan")}, "wait_timeout nan: must be a number of seconds >= 0"),
        ({"wait_timeout": "5"}, "wait_timeout '5': must be a number of seconds >= 0"),
        ({"client": object()}, "client: expected a dask.distributed.Client, not object"),
        (
            {"overrides": "operating.speed_rpm=2500"},
            "overrides 'operating.speed_rpm=2500': expected a list of PATH=VALUE texts, "
            'e.g. ["groove.span_deg=30"]',
        ),
        ({"resume": True, "overwrite": True}, "resume and overwrite: choose one"),
    ],
    ids=lambda v: "-".join(map(str, v)) if isinstance(v, dict) else "",
)
def test_run_sweep_refuses_odd_keywords_in_one_line(tiny, keywords, message) -> None:
    """Before: workers="2" and batch_size="x" raised TypeError ('<=' not supported ...);
    batch_size=1.5 started a cluster whose workers logged TypeError tracebacks; workers=True
    passed the bound and batch_size=True ran batches of one; the wait keywords and a scheduler
    that is no string were checked (under the option's name, --wait-workers) only once a
    scheduler answered."""
    with pytest.raises(ConfigError) as caught:
        groovewear.run_sweep(tiny, progress=False, echo=None, **keywords)
    assert str(caught.value) == message
    assert not list(tiny.parent.glob("results*"))  # before the default folder is made


def test_sweep_wait_timeout_refused_before_the_scheduler_is_tried(tiny, capsys) -> None:
    """Before: ``--wait-timeout -1 --scheduler tcp://127.0.0.1:1`` tried the address for 3 s and
    exited 2 with 'no Dask scheduler answers there', never naming the bad option."""
    argv = ["sweep", str(tiny), "-o", "x.nc", "--scheduler", "tcp://127.0.0.1:1"]
    assert main([*argv, "--wait-timeout", "-1"]) == 2
    assert capsys.readouterr().err.strip() == (
        "groovewear sweep: --wait-timeout -1.0: must be a number of seconds >= 0"
    )
    assert main(["sweep", str(tiny), "-o", "x.nc", "--wait-timeout", "nan"]) == 2
    assert capsys.readouterr().err.strip() == (
        "groovewear sweep: --wait-timeout nan: must be a number of seconds >= 0"
    )
    assert not (tiny.parent / "x.nc").exists()


def test_evaluate_plot_into_a_missing_folder_is_refused_before_the_point(tiny, capsys) -> None:
    """Before: the point was computed and printed, then exit 2 with the plot module's
    '--out nodir/x.png: directory nodir does not exist' (an option evaluate does not have)."""
    one = tiny.parent / "one.toml"
    one.write_text('[model]\nfidelity = "standin"\n')
    assert main(["evaluate", str(one), "--plot", "nodir/x.png"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing computed
    assert captured.err.strip() == (
        "groovewear evaluate: --plot nodir/x.png: folder nodir does not exist"
    )


def test_a_stop_while_the_cluster_closes_lets_it_close(tmp_path, monkeypatch, capfd) -> None:
    """Ctrl-C just as a sweep's own cluster closes (its batches all done): before, the
    KeyboardInterrupt cut LocalCluster.close short, the logs went back to stderr and Dask's
    thread went on closing: ``...the --resume2026-12-18 18:21:38,291 - distributed.nanny -
    INFO - Nanny at 'tcp://127.0.0.1:33649' closed.`` after the resume hint (2 of 4 tries).
    Now the close runs to its end and the stop is raised after it."""
    import os
    import signal

    from distributed import LocalCluster

    from groovewear.sweeps.cluster import open_client
    from groovewear.sweeps.stops import stop_signals

    closed: list[str] = []
    original = LocalCluster.close

    def close(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C as the close starts
        result = original(self, *args, **kwargs)
        closed.append(self.status.name)
        return result

    monkeypatch.setattr(LocalCluster, "close", close)
    with pytest.raises(KeyboardInterrupt), stop_signals():
        with open_client(None, 1, quiet=True, log_file=tmp_path / "dask.log") as client:
            assert client.submit(sum, [1, 2]).result() == 3
    assert closed == ["closed"]
    assert "distributed" not in capfd.readouterr().err


def _sweep_refused(argv: list[str], capsys) -> str:
    assert main(["sweep", *argv, "-q"]) == 2
    return capsys.readouterr().err.strip()


def test_a_sweep_never_removes_its_config_with_its_own_files(tiny, capsys) -> None:
    """Before, each of these ran (exit 0) and deleted the config at its end or start: a config
    named ``<output>.lock`` (the lock file is removed when the run ends), a config inside
    ``<output>.parts/`` (removed once the file is written) and a config inside the Zarr store
    it replaces with ``--overwrite`` (also through a symbolic link)."""
    work = tiny.parent
    lock = work / "lk.nc.lock"
    lock.write_text(TINY)
    assert _sweep_refused([str(lock), "-o", "lk.nc"], capsys) == (
        f"groovewear sweep: --output lk.nc: its lock file lk.nc.lock: is config {lock}, an "
        "input of this command; give another file name (an input is never overwritten, "
        "--overwrite included)"
    )
    (work / "pp.nc.parts").mkdir()
    inside = work / "pp.nc.parts" / "c.toml"
    inside.write_text(TINY)
    assert _sweep_refused([str(inside), "-o", "pp.nc"], capsys) == (
        f"groovewear sweep: --output pp.nc: its parts folder pp.nc.parts: holds config "
        f"{inside}, an input of this command; give another name or move the input out (a "
        "folder the command writes is replaced or removed whole, --overwrite included)"
    )
    store = work / "in.zarr"
    store.mkdir()
    (store / "zarr.json").write_text('{"zarr_format": 3, "node_type": "group"}')
    config = store / "cfg.toml"
    config.write_text(TINY)
    (work / "link.toml").symlink_to(config)
    for given in (str(config), "link.toml"):
        assert _sweep_refused([given, "-o", "in.zarr", "--overwrite"], capsys) == (
            f"groovewear sweep: --output in.zarr: holds config {given}, an input of this "
            "command; give another name or move the input out (a folder the command writes "
            "is replaced or removed whole, --overwrite included)"
        )
    assert lock.read_text() == inside.read_text() == config.read_text() == TINY
    assert not (work / "lk.nc").exists() and not (work / "pp.nc").exists()


def test_an_output_written_as_a_folder_is_refused(tiny, capsys) -> None:
    """Before: ``-o nodir/`` (or ``[output] path = "res/"``) wrote the sweep as a netCDF file
    named ``nodir`` (exit 0)."""
    assert _sweep_refused([str(tiny), "-o", "nodir/"], capsys) == (
        "groovewear sweep: --output nodir/: ends in '/', a folder; give a file name "
        "(nodir/sweep.nc, or nodir/sweep.zarr for a Zarr store)"
    )
    configured = tiny.parent / "op.toml"
    configured.write_text(TINY + '[output]\npath = "res/"\n')
    assert _sweep_refused([str(configured)], capsys) == (
        f"groovewear sweep: {configured}: output.path = res/: ends in '/', a folder; give a "
        "file name (res/sweep.nc, or res/sweep.zarr for a Zarr store)"
    )
    with pytest.raises(ConfigError, match=r"^output results/: ends in '/', a folder"):
        groovewear.run_sweep(tiny, output="results/", progress=False, echo=None)
    assert not list(tiny.parent.glob("nodir*")) and not list(tiny.parent.glob("res*"))


@pytest.mark.parametrize("output", [".", ".."])
def test_an_existing_folder_as_the_output_is_a_folder_not_a_traceback(tiny, capsys, output):
    """The config-inside-the-output check (3780f46) took the parts folder of ``-o .``:
    ``ValueError: PosixPath('.') has an empty name``, a traceback; a folder holding the config
    was called 'holds config ...' rather than a folder."""
    assert _sweep_refused([str(tiny), "-o", output], capsys) == (
        f"groovewear sweep: --output {output}: is a folder, expected a file name"
    )
    assert _sweep_refused([str(tiny), "-o", str(tiny.parent)], capsys) == (
        f"groovewear sweep: --output {tiny.parent}: is a folder, expected a file name"
    )


def test_every_one_file_output_checks_its_folder_the_same_way(tmp_path, monkeypatch, capsys):
    """calibrate, evaluate, sensitivity and report refuse an output whose folder is not a
    folder through one check (outputs_guard.check_folder): before, calibrate let a file stand
    as the folder (exists()) and report and sensitivity let missing/../x through (resolve())."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    assert main(["calibrate", "--out", "afile/fit.toml"]) == 2
    assert capsys.readouterr().err.strip() == (
        "groovewear calibrate: --out afile/fit.toml: folder afile does not exist"
    )
    (tmp_path / "r.nc").write_text("not read: the output is checked first")
    assert main(["report", "r.nc", "-o", "missing/../report.html"]) == 2
    assert capsys.readouterr().err.strip() == (
        "groovewear report: -o missing/../report.html: folder missing/.. does not exist"
    )
