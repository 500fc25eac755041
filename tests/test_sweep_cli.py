"""``groovewear sweep`` bad input: exit 2, one line naming the key, before any computation."""

from __future__ import annotations

import json
import os

import pytest

from groovewear.sweeps import cluster
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import config_sha256, load_config

GOOD = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = [3000, 6000]
"""


@pytest.fixture
def no_compute(monkeypatch):
    """Fail the test if a sweep gets as far as opening a Dask client."""

    def refuse(*args, **kwargs):
        raise AssertionError("a Dask client was opened: computation started")

    monkeypatch.setattr(cluster, "open_client", refuse)


def run_sweep_cli(capsys, *args):
    code = main(["sweep", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


BAD_CONFIGS = {
    "unknown key": (
        '[model]\nfidelity = "standin"\n[sweep.groove]\nspam_deg = [10, 20]\n',
        r"groove.spam_deg: unknown key; allowed: span_deg",
    ),
    "unknown sweep key": (
        '[model]\nfidelity = "standin"\n[sweep]\nspeed_rpm = [1, 2]\n',
        "sweep.speed_rpm: unknown key; allowed: mode",
    ),
    "empty axis": (
        '[model]\nfidelity = "standin"\n[sweep.operating]\nspeed_rpm = []\n',
        "sweep.operating.speed_rpm: empty axis",
    ),
    "step 0": (
        '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = {start = 10, stop = 30, step = 0}\n',
        "sweep.groove.span_deg.step: must not be 0",
    ),
    "duplicate axis names": (
        "[materials.ring]\nE_GPa = 200\nnu = 0.3\ndensity_kg_m3 = 7800\nhardness_HV = 200\n"
        "[sweep.materials.ring]\nE_GPa = [200, 210]\n[sweep.materials.ball]\nE_GPa = [300, 310]\n",
        "duplicate axis name 'E_GPa'",
    ),
    "value out of range at one point": (
        '[model]\nfidelity = "standin"\n[sweep.operating]\nradial_load_N = [2000, -5]\n',
        "operating.radial_load_N = -5: must be a finite number between 0 and 1e6 (0 excluded) "
        "(sweep point 1: radial_load_N=-5)",
    ),
    "fidelity as an axis": (
        '[sweep.model]\nfidelity = ["standin", "analytic"]\n',
        "sweep.model.fidelity: cannot be swept",
    ),
    "range without num or step": (
        '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = {start = 10, stop = 30}\n',
        "sweep.groove.span_deg: a range needs exactly {start, stop, num} or {start, stop, step}",
    ),
    "sobol over a list": (
        '[model]\nfidelity = "standin"\n[sweep]\nmode = "sobol"\nsamples = 8\n'
        "[sweep.groove]\nspan_deg = [10, 20]\n",
        'sweep.groove.span_deg: mode = "sobol" samples ranges {start, stop}',
    ),
    "unknown mode": (
        '[model]\nfidelity = "standin"\n[sweep]\nmode = "random"\n',
        'sweep.mode: expected one of "grid", "sobol", "lhs", "points", "saltelli", "morris", '
        "got 'random'",
    ),
    "wrong type": (
        '[model]\nfidelity = "standin"\n[sweep.operating]\nspeed_rpm = ["fast", "slow"]\n',
        "operating.speed_rpm: input should be a valid number",
    ),
    "bad execution table": (
        '[model]\nfidelity = "standin"\n[execution]\nworkers = 0\n[sweep.operating]\nspeed_rpm = [1000]\n',
        "execution.workers = 0: must be an integer between 1 and 512",
    ),
}


@pytest.mark.parametrize("case", list(BAD_CONFIGS), ids=list(BAD_CONFIGS))
def test_bad_config_exits_2_with_one_line(case, tmp_path, capsys, no_compute):
    text, expected = BAD_CONFIGS[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    code, out, err = run_sweep_cli(capsys, cfg, "--output", tmp_path / "out.nc")
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("groovewear sweep: ")
    assert expected in err
    assert str(cfg) in err
    assert not (tmp_path / "out.nc").exists() and not (tmp_path / "out.nc.parts").exists()


def test_output_in_a_missing_folder(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    code, out, err = run_sweep_cli(capsys, cfg, "--output", tmp_path / "nowhere" / "out.nc")
    assert code == 2 and err.count("\n") == 1
    assert (
        f"--output {tmp_path / 'nowhere' / 'out.nc'}: folder {tmp_path / 'nowhere'} does not exist"
        in err
    )


def test_output_in_an_unwritable_folder(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    # /proc refuses new files even to root (for whom os.access says yes everywhere)
    code, out, err = run_sweep_cli(capsys, cfg, "--output", "/proc/groovewear-out.nc")
    assert code == 2 and err.count("\n") == 1
    assert "--output /proc/groovewear-out.nc: folder /proc is not writable" in err


def test_existing_output_is_not_overwritten_without_flag(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    out_path = tmp_path / "out.nc"
    out_path.write_bytes(b"precious")
    code, out, err = run_sweep_cli(capsys, cfg, "--output", out_path)
    assert code == 2 and err.count("\n") == 1
    assert "file exists; pass --overwrite to replace it" in err
    assert out_path.read_bytes() == b"precious"


def test_interrupted_parts_need_resume_or_overwrite(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    (tmp_path / "out.nc.parts").mkdir()
    (tmp_path / "out.nc.parts" / "manifest.json").write_text("{}")
    code, out, err = run_sweep_cli(capsys, cfg, "--output", tmp_path / "out.nc")
    assert code == 2 and "out.nc.parts holds an interrupted sweep; pass --resume" in err


def test_resume_with_a_changed_config_is_refused(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    parts = tmp_path / "out.nc.parts"
    parts.mkdir()
    old = load_config(cfg)
    manifest = {"config_sha256": config_sha256(old), "n_points": 2, "batch_size": 1}
    (parts / "manifest.json").write_text(json.dumps(manifest))
    cfg.write_text(GOOD.replace("6000", "7000"))
    code, out, err = run_sweep_cli(capsys, cfg, "--output", tmp_path / "out.nc", "--resume")
    assert code == 2 and err.count("\n") == 1
    assert "the config differs from the interrupted sweep's (config_sha256" in err
    # a changed --set counts as a changed config too
    cfg.write_text(GOOD)
    code, out, err = run_sweep_cli(
        capsys, cfg, "--output", tmp_path / "out.nc", "--resume", "--set", "groove.span_deg=30"
    )
    assert code == 2 and "the config differs" in err


def test_resume_and_overwrite_are_exclusive(tmp_path, capsys, no_compute):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(cfg), "--resume", "--overwrite"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not allowed with argument --resume" in err


def test_unreachable_scheduler_exits_2_quickly(tmp_path, capsys):
    cfg = tmp_path / "good.toml"
    cfg.write_text(GOOD)
    code, out, err = run_sweep_cli(
        capsys, cfg, "--output", tmp_path / "out.nc", "--scheduler", "tcp://127.0.0.1:9"
    )
    assert code == 2 and err.count("\n") == 1
    assert "--scheduler tcp://127.0.0.1:9: no Dask scheduler answers there" in err
    assert not os.path.exists(tmp_path / "out.nc")
    assert not os.path.exists(tmp_path / "out.nc.parts")


def test_default_output_goes_to_a_created_results_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(GOOD + "[execution]\nworkers = 1\n")
    code, out, err = run_sweep_cli(capsys, cfg, "--quiet")
    assert code == 0, err
    assert "wrote results/tiny.nc: 2 points: 2 ok, 0 infeasible, 0 failed" in out
    assert (tmp_path / "results" / "tiny.nc").is_file()
    # the same again: the file exists now
    code, out, err = run_sweep_cli(capsys, cfg)
    assert code == 2 and "results/tiny.nc: file exists" in err
