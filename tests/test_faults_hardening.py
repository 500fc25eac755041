"""Hardening II (issue 23): inputs are never outputs, resume verifies every part against the run,
every parse and read error is one line naming the file, credentials are masked in every URL
form, and every ``[model.dem]`` key has a physical range (docs/reliability.md lists each case).

The module shares one finished stand-in sweep (``clean.nc``, 10 points in 5 batches of 2), the
parts folder of the same sweep stopped after 3 batches, and one of a run with another duration;
resumes run on the session's Dask client (tests/conftest.py ``dask_client``), commands through
``groovewear.sweeps.cli.main`` in this process (bad input is refused before any cluster starts),
and two cases as a ``groovewear`` subprocess, as a user runs them.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import run_cli

from groovewear.sweeps import engine
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import load_config, strip_secrets
from groovewear.sweeps.engine import plan_sweep, run_sweep
from groovewear.sweeps.errors import RunError
from groovewear.sweeps.partfiles import PART_RECORDS, part_name

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

# 5 speeds x 2 spans = 10 points in 5 batches of 2
SWEEP = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = {start = 2000, stop = 6000, step = 1000}
[sweep.groove]
span_deg = [12, 20]
[execution]
batch_size = 2
"""
N_BATCHES = 5
KEPT = 3  # batches written before the injected full disk


# --------------------------------------------------------------------------------------------
# fixtures and helpers


def fails(code: int, capsys) -> str:
    """The one stderr line of a command that exited ``code`` (checked: no traceback)."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if not ln.startswith("dask dashboard:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def stopped_parts(cfg: Path, out: Path, client, overrides: list[str] | None = None) -> Path:
    """The parts folder of ``cfg``'s sweep holding batches 0 to :data:`KEPT` - 1, as a run
    stopped there leaves it: the sweep run whole with its parts folder kept (the engine's
    final ``shutil.rmtree`` made a no-op), then its output and later parts removed (which
    batches a stopped run has written first depends on the workers' order)."""
    plan = plan_sweep(load_config(cfg, overrides or []), str(cfg))
    parts = out.with_name(out.name + ".parts")
    real = engine.shutil.rmtree

    def rmtree(path, *args, **kwargs):
        if Path(path) != parts:
            real(path, *args, **kwargs)

    engine.shutil.rmtree = rmtree
    try:
        run_sweep(plan, out, client=client, progress=False, batch_size=2)
    finally:
        engine.shutil.rmtree = real
    out.unlink()
    for batch in range(KEPT, N_BATCHES):
        (parts / part_name(batch)).unlink()
    assert sorted(p.name for p in parts.glob("batch-*.npz")) == [part_name(b) for b in range(KEPT)]
    return parts


@pytest.fixture(scope="module")
def work(tmp_path_factory, dask_client) -> Path:
    """The module's folder: ``sweep.toml``, its clean run ``clean.nc`` and ``clean.zarr``, the
    parts of the same sweep stopped after 3 batches (``stopped.nc.parts``) and of a run with
    ``operating.duration_h = 1`` (``hour.nc.parts``)."""
    folder = tmp_path_factory.mktemp("hardening")
    cfg = folder / "sweep.toml"
    cfg.write_text(SWEEP)
    plan = plan_sweep(load_config(cfg), str(cfg))
    for name in ("clean.nc", "clean.zarr"):
        report = run_sweep(plan, folder / name, client=dask_client, progress=False, batch_size=2)
        assert (report.n_points, report.ok, report.n_batches) == (10, 10, N_BATCHES)
    stopped_parts(cfg, folder / "stopped.nc", dask_client)
    stopped_parts(cfg, folder / "hour.nc", dask_client, ["operating.duration_h=1"])
    return folder


def same_results(a: Path, b: Path) -> None:
    """Every variable and coordinate of two results files equal (NaN equal to NaN)."""
    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        assert set(x.variables) == set(y.variables)
        for name in x.variables:
            np.testing.assert_array_equal(x[name].values, y[name].values, err_msg=name)
        assert x.attrs["config_sha256"] == y.attrs["config_sha256"]


def resume(work: Path, out: Path, client, capsys) -> tuple[engine.SweepReport, list[str]]:
    """Resume ``out`` (its parts folder prepared by the test) on the shared client; the report
    and the warning lines."""
    capsys.readouterr()
    plan = plan_sweep(load_config(work / "sweep.toml"), str(work / "sweep.toml"))
    report = run_sweep(plan, out, client=client, resume=True, progress=False)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return report, [ln for ln in err.splitlines() if "warning" in ln]


def copy_parts(work: Path, tmp_path: Path, name: str = "stopped.nc") -> tuple[Path, Path]:
    out = tmp_path / "out.nc"
    parts = out.with_name("out.nc.parts")
    shutil.copytree(work / f"{name}.parts", parts)
    return out, parts


def edit_manifest(parts: Path, **changes) -> None:
    manifest = json.loads((parts / "manifest.json").read_text())
    manifest.update(changes)
    (parts / "manifest.json").write_text(json.dumps(manifest))


def rewrite_part(parts: Path, batch: int, change) -> None:
    """Rewrite a part's members through ``change(dict)`` and record the new file as the
    sweep's own (its size and sha256 in manifest-parts.jsonl), as a copy made by hand would
    be if its record were copied too: only the part's own stamp can tell."""
    path = parts / part_name(batch)
    with np.load(path) as part:
        data = {k: part[k] for k in part.files}
    change(data)
    buffer = io.BytesIO()
    np.savez(buffer, **data)
    path.write_bytes(buffer.getvalue())
    record(parts, path)


def record(parts: Path, path: Path) -> None:
    payload = path.read_bytes()
    line = {"part": path.name, "size": len(payload), "sha256": hashlib.sha256(payload).hexdigest()}
    with open(parts / PART_RECORDS, "a") as fh:
        fh.write(json.dumps(line) + "\n")


# --------------------------------------------------------------------------------------------
# 1. inputs are never outputs


def test_sweep_output_that_is_its_config_is_refused_even_with_overwrite(work, tmp_path):
    """As a user runs it (a subprocess): the config stays a config (issue 23: replaced by
    netCDF)."""
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(SWEEP)
    proc = run_cli("sweep", "cfg.toml", "-o", "cfg.toml", "--overwrite", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == (
        "groovewear sweep: --output cfg.toml: is config cfg.toml, an input of this command; "
        "give another file name (an input is never overwritten, --overwrite included)\n"
    )
    assert cfg.read_text() == SWEEP
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.toml"]  # no lock, no parts


@pytest.mark.parametrize("link", ["symlink", "hard link", "dot-dot path", "output.path key"])
def test_sweep_output_that_is_the_config_by_another_name_is_refused(tmp_path, capsys, link):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(SWEEP)
    other = tmp_path / "other.toml"
    if link == "symlink":
        other.symlink_to(cfg)
    elif link == "hard link":
        os.link(cfg, other)
    elif link == "dot-dot path":
        (tmp_path / "sub").mkdir()
        other = tmp_path / "sub" / ".." / "cfg.toml"
    args = ["sweep", str(cfg), "-o", str(other), "--force"]  # --force: --overwrite's alias
    if link == "output.path key":
        cfg.write_text(SWEEP + f'[output]\npath = "{cfg}"\n')
        args = ["sweep", str(cfg), "--overwrite"]
    before = cfg.read_text()
    assert main(args) == 2
    line = fails(2, capsys)
    label = f"{cfg}: output.path =" if link == "output.path key" else "--output"
    shown = cfg if link == "output.path key" else other
    assert line == (
        f"groovewear sweep: {label} {shown}: is config {cfg}, an input of this command; give "
        "another file name (an input is never overwritten, --overwrite included)"
    )
    assert cfg.read_text() == before


def test_api_run_sweep_never_writes_over_its_config(tmp_path):
    """The rule lives in the engine too: ``groovewear.run_sweep`` from Python."""
    from groovewear.sweeps.errors import ConfigError

    cfg = tmp_path / "cfg.toml"
    cfg.write_text(SWEEP)
    plan = plan_sweep(load_config(cfg), str(cfg))
    with pytest.raises(ConfigError, match=r"is config .*cfg\.toml, an input of this command"):
        run_sweep(plan, cfg, overwrite=True)
    assert cfg.read_text() == SWEEP


def test_engine_run_sweep_never_removes_its_config_with_its_own_files(tmp_path):
    """The engine refuses a config that is the output's lock file or lies in its parts
    folder for every caller, not only ``groovewear sweep`` and ``groovewear.run_sweep``."""
    from groovewear.sweeps.errors import ConfigError

    lock = tmp_path / "o.nc.lock"
    lock.write_text(SWEEP)
    plan = plan_sweep(load_config(lock), str(lock))
    with pytest.raises(ConfigError, match=r"^--output .*o\.nc: its lock file .*: is config "):
        run_sweep(plan, tmp_path / "o.nc")
    (tmp_path / "p.nc.parts").mkdir()
    inside = tmp_path / "p.nc.parts" / "c.toml"
    inside.write_text(SWEEP)
    plan = plan_sweep(load_config(inside), str(inside))
    with pytest.raises(ConfigError, match=r"^--output .*p\.nc: its parts folder .*: holds "):
        run_sweep(plan, tmp_path / "p.nc", overwrite=True)
    assert lock.read_text() == inside.read_text() == SWEEP
    assert not (tmp_path / "o.nc").exists() and not (tmp_path / "p.nc").exists()


@pytest.mark.parametrize("option", ["--netcdf", "--plot"])
@pytest.mark.parametrize("how", ["same path", "symlink", "hard link"])
def test_sensitivity_never_writes_over_the_dataset_it_reads(work, tmp_path, capsys, option, how):
    """issue 23: ``sensitivity salt.nc --netcdf salt.nc`` overwrote the sweep it read."""
    data = tmp_path / "salt.nc"
    shutil.copyfile(work / "clean.nc", data)
    before = data.read_bytes()
    target = data
    suffix = ".nc" if option == "--netcdf" else ".png"
    if how == "symlink":
        target = tmp_path / f"link{suffix}"
        target.symlink_to(data)
    elif how == "hard link":
        target = tmp_path / f"hard{suffix}"
        os.link(data, target)
    if option == "--plot" and how == "same path":
        data = tmp_path / "salt.png"  # a dataset named .png: the suffix check passes
        shutil.copyfile(work / "clean.nc", data)
        target, before = data, data.read_bytes()
    code = main(["sensitivity", str(data), "--var", "wear_mass_mg", option, str(target)])
    assert code == 2
    assert fails(2, capsys) == (
        f"groovewear sensitivity: {option} {target}: is the dataset {data}, an input of this "
        "command; give another file name (an input is never overwritten, --overwrite included)"
    )
    assert data.read_bytes() == before


def test_sensitivity_refuses_an_existing_output_without_overwrite(work, tmp_path, capsys):
    mine = tmp_path / "indices.nc"
    mine.write_text("my notes")
    code = main(
        ["sensitivity", str(work / "clean.nc"), "--var", "wear_mass_mg", "--netcdf", str(mine)]
    )
    assert code == 2
    assert fails(2, capsys) == (
        f"groovewear sensitivity: --netcdf {mine}: file exists; pass --overwrite to replace it"
    )
    assert mine.read_text() == "my notes"
    # with --overwrite the guard lets it through: the command goes on to read the dataset
    code = main(
        ["sensitivity", str(work / "clean.nc"), "--var", "wear_mass_mg", "--netcdf", str(mine)]
        + ["--overwrite"]
    )
    assert code == 2
    assert "file exists" not in fails(2, capsys)  # refused for the grid sweep it is, instead


def test_calibrate_out_refuses_an_existing_file_and_its_own_data(tmp_path, capsys):
    """issue 23: ``calibrate --out existing.toml`` overwrote silently."""
    fit = tmp_path / "fit.toml"
    fit.write_text("# my fit\n")
    assert main(["calibrate", "--out", str(fit)]) == 2
    assert fails(2, capsys) == (
        f"groovewear calibrate: --out {fit}: file exists; pass --overwrite to replace it"
    )
    assert fit.read_text() == "# my fit\n"
    data = tmp_path / "tests.csv"
    data.write_text("name,radial_load_N\n")
    assert main(["calibrate", "--data", str(data), "--out", str(data), "--overwrite"]) == 2
    assert fails(2, capsys) == (
        f"groovewear calibrate: --out {data}: is --data {data}, an input of this command; give "
        "another file name (an input is never overwritten, --overwrite included)"
    )
    assert data.read_text() == "name,radial_load_N\n"


def test_calibrate_fit_without_a_finite_value_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    """A fit that gives a non-finite parameter is a run error (one line, exit 1, nothing
    written), not a RuntimeError's traceback."""
    from types import SimpleNamespace

    from groovewear.model import calibration

    def fit_law(law, base, tests):
        return SimpleNamespace(names=("wear_coefficient", "rate_exponent"), values=[1.0, np.nan])

    # the command imports the calibration when it runs, not with the command line
    monkeypatch.setattr(calibration, "fit_law", fit_law)
    out = tmp_path / "fit.toml"
    assert main(["calibrate", "--out", str(out)]) == 1
    assert re.fullmatch(
        r"groovewear calibrate: the [\w-]+ fit gave no finite value for rate_exponent",
        fails(1, capsys),
    )
    assert not out.exists()


def test_init_takes_overwrite_and_force_as_one_option(tmp_path, capsys):
    assert main(["init", str(tmp_path)]) == 0
    quick = tmp_path / "configs" / "quick.toml"
    shipped = quick.read_text()
    quick.write_text("# edited\n")
    capsys.readouterr()
    assert main(["init", str(tmp_path)]) == 2
    assert re.fullmatch(
        rf"groovewear init: {re.escape(str(tmp_path / 'configs'))}/[\w.-]+\.toml: file exists; "
        r"pass --overwrite to replace it",
        fails(2, capsys),
    )
    assert quick.read_text() == "# edited\n"
    for word in ("--overwrite", "--force"):
        quick.write_text("# edited\n")
        assert main(["init", str(tmp_path), word]) == 0
        assert quick.read_text() == shipped


def test_plot_out_is_never_a_dataset_and_never_an_existing_file_unasked(work, tmp_path, capsys):
    data = tmp_path / "w.png"  # a results file under an image's name
    shutil.copyfile(work / "clean.nc", data)
    before = data.read_bytes()
    base = ["plot", "--x", "speed_rpm", "--y", "wear_mass_mg", "--sel", "span_deg=12"]
    assert main([*base, str(data), "--out", str(data), "--overwrite"]) == 2
    assert fails(2, capsys) == (
        f"groovewear plot: --out {data}: is dataset {data}, an input of this command; give "
        "another file name (an input is never overwritten, --overwrite included)"
    )
    assert data.read_bytes() == before
    image = tmp_path / "plot.png"
    image.write_bytes(b"mine")
    assert main([*base, str(work / "clean.nc"), "--out", str(image)]) == 2
    assert fails(2, capsys) == (
        f"groovewear plot: --out {image}: file exists; pass --overwrite to replace it"
    )
    assert image.read_bytes() == b"mine"
    assert main([*base, str(work / "clean.nc"), "--out", str(image), "--overwrite"]) == 0
    assert image.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_evaluate_plot_refuses_an_existing_image(tmp_path, capsys):
    cfg = tmp_path / "point.toml"
    cfg.write_text('[model]\nfidelity = "standin"\n')
    image = tmp_path / "point.png"
    image.write_bytes(b"mine")
    assert main(["evaluate", str(cfg), "--plot", str(image)]) == 2
    assert fails(2, capsys) == (
        f"groovewear evaluate: --plot {image}: file exists; pass --overwrite to replace it"
    )
    assert image.read_bytes() == b"mine"


STUDY = """
[model]
fidelity = "standin"
[optimise]
n_trials = 2
sampler = "random"
seed = 7
[optimise.space.groove]
span_deg = {low = 12, high = 28}
[[optimise.conditions]]
speed_rpm = 6000
radial_load_N = 2000
weight = 1.0
"""


@pytest.mark.parametrize(
    ("args", "label", "name"),
    [
        (["--study", "../../x"], "--study", "'../../x'"),
        (["--study", ""], "--study", "''"),
        (["--study", "/tmp/abs"], "--study", "'/tmp/abs'"),
        (["--study", ".."], "--study", "'..'"),
        (["--set", "optimise.study=../x"], "{cfg}: optimise.study =", "'../x'"),
    ],
    ids=["dot-dot", "empty", "absolute", "parent", "config key"],
)
def test_optimise_study_name_that_leaves_results_is_refused(
    tmp_path, capsys, monkeypatch, args, label, name
):
    """issue 23: ``optimise --study ../../x`` wrote outside results/."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(STUDY)
    monkeypatch.chdir(tmp_path)  # the default output: results/<study>.nc here
    assert main(["optimise", str(cfg), *args]) == 2
    assert fails(2, capsys) == (
        f"groovewear optimise: {label.format(cfg=cfg)} {name}: a study name must be a plain name "
        "(no '/', not empty, not '..'), not a path: it names results/<study>.nc and its journal"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.toml"]  # nothing written


def test_optimise_output_is_not_its_journal_nor_another_file_but_its_own(work, tmp_path, capsys):
    cfg = tmp_path / "study.toml"
    cfg.write_text(STUDY)
    out = tmp_path / "study.nc"
    run = ["optimise", str(cfg), "--output", str(out)]
    assert main([*run, "--storage", str(out)]) == 2
    assert fails(2, capsys) == (
        f"groovewear optimise: --output {out}: is --storage {out}, an input of this command; "
        "give another file name (an input is never overwritten, --overwrite included)"
    )
    sweep = tmp_path / "sweep.nc"  # a sweep's results under the study's output name
    shutil.copyfile(work / "clean.nc", sweep)
    assert main(["optimise", str(cfg), "--output", str(sweep)]) == 2
    assert fails(2, capsys) == (
        f"groovewear optimise: --output {sweep}: file exists; pass --overwrite to replace it"
    )
    assert sweep.read_bytes() == (work / "clean.nc").read_bytes()
    # the study's own results are rewritten by every run, without --overwrite
    assert main(run) == 0
    assert main([*run, "--n-trials", "3"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["study_name"] == "study" and ds.sizes["trial"] == 3


# --------------------------------------------------------------------------------------------
# 2. resume verifies every part against the run


def test_parts_carry_their_stamp(work, tmp_path):
    _, parts = copy_parts(work, tmp_path)
    with np.load(parts / part_name(1)) as part:
        assert (int(part["batch"]), int(part["start"]), int(part["count"])) == (1, 2, 2)
        with xr.open_dataset(work / "clean.nc") as ds:
            assert str(part["config_sha256"]) == ds.attrs["config_sha256"]
        assert len(str(part["points_sha256"])) == len(str(part["content_sha256"])) == 64


MANIFEST_EDITS = {
    # the 4 -> 8: the batch size edited, n_batches left
    "batch_size 2 -> 4": (
        {"batch_size": 4},
        "n_batches 5 does not follow from batch_size 4 and 10 points",
    ),
    "batch_size and n_batches edited": (
        {"batch_size": 4, "n_batches": 3},
        "says batch_size 4, its parts were computed with 2",
    ),
    "batch_size x": ({"batch_size": "x"}, "batch_size 'x' is not a positive integer"),
    "batch_size 0": ({"batch_size": 0}, "batch_size 0 is not a positive integer"),
}


@pytest.mark.parametrize("case", list(MANIFEST_EDITS))
def test_manifest_that_disagrees_with_its_parts_is_rebuilt_from_them(
    work, tmp_path, capsys, dask_client, case
):
    """issue 23: ``batch_size`` edited 4 -> 8 gave "60 ok" with status values -90, 45, 97;
    "x" or 0 a traceback."""
    changes, reason = MANIFEST_EDITS[case]
    out, parts = copy_parts(work, tmp_path)
    edit_manifest(parts, **changes)
    report, warnings = resume(work, out, dask_client, capsys)
    assert warnings == [
        f"groovewear sweep: warning: {parts / 'manifest.json'} {reason}; rebuilt from its parts "
        f"(batch_size 2, from {KEPT} parts)"
    ]
    assert (report.batch_size, report.reused_batches, report.computed_batches) == (2, 3, 2)
    same_results(out, work / "clean.nc")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("[1, 2]", "is a JSON list, not an object"),
        ('{"config_sha256": "ab', "does not parse (JSONDecodeError: Unterminated string"),
        ("[" * 100_000 + "]" * 100_000, "does not parse (RecursionError: maximum recursion"),
        ("", "does not parse (JSONDecodeError: Expecting value"),
    ],
    ids=["a JSON list", "cut", "nested 100000 deep", "empty"],
)
def test_manifest_that_does_not_parse_is_rebuilt_from_the_parts(
    work, tmp_path, capsys, dask_client, text, reason
):
    out, parts = copy_parts(work, tmp_path)
    (parts / "manifest.json").write_text(text)
    report, warnings = resume(work, out, dask_client, capsys)
    assert len(warnings) == 1
    assert warnings[0].startswith(f"groovewear sweep: warning: {parts / 'manifest.json'} {reason}")
    assert warnings[0].endswith(f"; rebuilt from its parts (batch_size 2, from {KEPT} parts)")
    assert report.reused_batches == KEPT
    same_results(out, work / "clean.nc")


def test_manifest_that_cannot_be_rebuilt_is_refused_in_one_line(work, tmp_path, capsys):
    out, parts = copy_parts(work, tmp_path)
    (parts / "manifest.json").write_text("[")
    for part in parts.glob("batch-*.npz"):
        part.unlink()
    cfg = str(work / "sweep.toml")
    assert main(["sweep", cfg, "-o", str(out), "--resume"]) == 2
    assert fails(2, capsys) == (
        f"groovewear sweep: --resume {out}: {parts / 'manifest.json'} does not parse "
        "(JSONDecodeError: Expecting value: line 1 column 2 (char 1)), and no part of this "
        "config tells the batch size: rerun with --overwrite to start again"
    )
    assert parts.is_dir()  # nothing removed


def test_manifest_lost_among_another_configs_parts_is_refused(work, tmp_path, capsys):
    out, parts = copy_parts(work, tmp_path, "hour.nc")
    (parts / "manifest.json").write_text("[")
    assert main(["sweep", str(work / "sweep.toml"), "-o", str(out), "--resume"]) == 2
    line = fails(2, capsys)
    assert re.fullmatch(
        rf"groovewear sweep: --resume {re.escape(str(out))}: .*manifest\.json does not parse "
        r"\(.*\), and no part of this config tells the batch size \(its parts are of another "
        r"config, config_sha256 [0-9a-f]{12}\.\.\.\): rerun with --overwrite to start again",
        line,
    )
    assert len(list(parts.glob("batch-*.npz"))) == KEPT  # another run's parts are kept


def _other_batch(parts: Path) -> str:
    """Batch 2's part copied over batch 1's, its record copied with it."""
    shutil.copyfile(parts / part_name(2), parts / part_name(1))
    record(parts, parts / part_name(1))
    return "holds batch 2 (points 4 to 5), not batch 1 (points 2 to 3)"


def _other_duration(parts: Path, work: Path) -> str:
    """Batch 1's part of the 1-hour run copied in, with its record."""
    shutil.copyfile(work / "hour.nc.parts" / part_name(1), parts / part_name(1))
    record(parts, parts / part_name(1))
    return r"was computed from another config \(config_sha256 [0-9a-f]{12}\.\.\. vs [0-9a-f]{12}\.\.\.\)"


def _other_points(parts: Path) -> str:
    rewrite_part(parts, 1, lambda d: d.update(points_sha256=np.array("0" * 64)))
    return re.escape("covers other points than this sweep's batch (points_sha256 differs)")


def _edited_data(parts: Path) -> str:
    rewrite_part(parts, 1, lambda d: d.update(status=np.array([0, 2], dtype=np.int8)))
    return "does not match its own content_sha256"


def _no_stamp(parts: Path) -> str:
    def strip(d):
        for key in ("count", "config_sha256", "points_sha256", "content_sha256"):
            d.pop(key)

    rewrite_part(parts, 1, strip)
    return re.escape("has no run stamp (written by an older groovewear), so it cannot be checked")


@pytest.mark.parametrize(
    "damage",
    ["another batch", "another duration", "other points", "edited data", "no stamp"],
)
def test_part_that_is_not_this_runs_batch_is_recomputed_with_a_warning(
    work, tmp_path, capsys, dask_client, damage
):
    """issue 23: a part copied from another batch, or from a run with another duration, was
    reused with no warning and the file mixed results."""
    out, parts = copy_parts(work, tmp_path)
    problem = {
        "another batch": lambda: re.escape(_other_batch(parts)),
        "another duration": lambda: _other_duration(parts, work),
        "other points": lambda: _other_points(parts),
        "edited data": lambda: _edited_data(parts),
        "no stamp": lambda: _no_stamp(parts),
    }[damage]()
    report, warnings = resume(work, out, dask_client, capsys)
    assert len(warnings) == 1, warnings
    victim = re.escape(str(parts / part_name(1)))
    assert re.fullmatch(
        rf"groovewear sweep: warning: part {victim} {problem}; computing batch 1 again",
        warnings[0],
    )
    assert (report.reused_batches, report.computed_batches) == (KEPT - 1, N_BATCHES - KEPT + 1)
    same_results(out, work / "clean.nc")


def test_resume_by_the_command_line_rebuilds_an_edited_manifest(work, tmp_path):
    """The issue's case as a user runs it: ``--resume`` after batch_size was edited."""
    out, parts = copy_parts(work, tmp_path)
    edit_manifest(parts, batch_size=4, n_batches=3)
    proc = run_cli(
        "sweep",
        str(work / "sweep.toml"),
        "-o",
        str(out),
        "--resume",
        "--workers",
        "1",
        "-q",
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (
        f"groovewear sweep: warning: {parts / 'manifest.json'} says batch_size 4, its parts were "
        f"computed with 2; rebuilt from its parts (batch_size 2, from {KEPT} parts)"
    ) in proc.stderr
    assert (
        f"wrote {out}: 10 points: 10 ok, 0 infeasible, 0 failed; computed 2 batches (3 reused)"
        in proc.stdout
    )
    same_results(out, work / "clean.nc")


def test_assembly_names_a_part_that_does_not_read(work, tmp_path):
    """A part damaged after it was checked: one line naming it, never a BadZipFile traceback."""
    from groovewear.sweeps.writers import assemble, read_parts_index

    out, parts = copy_parts(work, tmp_path)
    plan = plan_sweep(load_config(work / "sweep.toml"), str(work / "sweep.toml"))
    (parts / part_name(0)).write_bytes(b"junk")
    with pytest.raises(RunError) as info:  # the run's one-line error (exit 1), issue 23
        read_parts_index(parts, plan.sweep, plan.layout, KEPT, 2)
    assert re.fullmatch(
        rf"{re.escape(str(parts / part_name(0)))}: unreadable part \(\w+: [^\n]+\); rerun "
        r"with --resume to compute it again",
        str(info.value),
    )
    shutil.copyfile(parts / part_name(2), parts / part_name(0))  # 2 points, batch 0 ...
    with pytest.raises(RunError, match=r"batch-000000\.npz: holds 2 points, batch 0 has 3"):
        # ... read as batches of 3: never a file with uninitialised status values
        assemble(parts, tmp_path / "x.nc", plan.sweep, plan.layout, 2, 3, {})


# --------------------------------------------------------------------------------------------
# 3. every parse and read error is one line naming the file


@pytest.mark.parametrize(
    "text",
    [
        '[model]\nfidelity = "standin"\n[operating]\nx = ' + "[" * 2000 + "]" * 2000 + "\n",
        '[model]\nfidelity = "standin"\n[operating]\nx = ' + "[" * 300 + "]" * 300 + "\n",
        "[" + ".".join(["a"] * 1500) + "]\n",
        "x = " + "{a = " * 500 + "1" + "}" * 500 + "\n",
    ],
    ids=["2000 arrays", "300 arrays", "tables 1500 deep", "inline tables 500 deep"],
)
@pytest.mark.parametrize("command", ["evaluate", "sweep", "optimise"])
def test_config_nested_too_deep_is_one_line(tmp_path, capsys, text, command):
    """issue 23: a config nested 2000 arrays deep gave a RecursionError traceback."""
    cfg = tmp_path / "deep.toml"
    cfg.write_text(text)
    assert main([command, str(cfg)]) == 2
    assert fails(2, capsys) == (
        f"groovewear {command}: {cfg}: arrays or tables nested more than 32 levels deep; a "
        "groovewear config nests at most a few levels"
    )


def test_set_value_nested_too_deep_is_one_line(tmp_path, capsys):
    cfg = tmp_path / "empty.toml"
    cfg.write_text("")
    deep = "[" * 2000 + "]" * 2000
    assert main(["evaluate", str(cfg), "--set", f"operating.speed_rpm={deep}"]) == 2
    assert fails(2, capsys) == (
        "groovewear evaluate: --set operating.speed_rpm: arrays or tables nested more than 32 "
        "levels deep; a groovewear config nests at most a few levels"
    )


def _corrupt_chunk(store: Path) -> None:
    for chunk in (store / "wear_mass_mg" / "c").rglob("*"):
        if chunk.is_file():
            chunk.write_bytes(b"garbage")


def _cut_chunk(store: Path) -> None:
    for chunk in (store / "wear_mass_mg" / "c").rglob("*"):
        if chunk.is_file():
            chunk.write_bytes(chunk.read_bytes()[: len(chunk.read_bytes()) // 2])


@pytest.mark.parametrize("damage", [_corrupt_chunk, _cut_chunk], ids=["garbage", "cut"])
@pytest.mark.parametrize("command", ["query", "plot", "sensitivity", "report"])
def test_corrupt_zarr_chunk_is_one_line_naming_the_store(work, tmp_path, capsys, damage, command):
    """issue 23: a corrupted Zarr chunk under ``query`` and ``plot`` gave a traceback."""
    store = tmp_path / "bad.zarr"
    shutil.copytree(work / "clean.zarr", store)
    damage(store)
    args = {
        "query": ["query", str(store), "--var", "wear_mass_mg"],
        "plot": ["plot", str(store), "--x", "speed_rpm", "--y", "wear_mass_mg"]
        + ["--sel", "span_deg=12", "--out", str(tmp_path / "w.png")],
        "sensitivity": ["sensitivity", str(store), "--var", "wear_mass_mg"],
        "report": ["report", str(store), "-o", str(tmp_path / "w.html"), "--no-validation"],
    }[command]
    code = main(args)
    line = fails(code, capsys)
    if command == "sensitivity":  # refused before any value is read: a grid, not saltelli
        assert code == 2 and "saltelli" in line
        return
    assert code == 2
    assert re.fullmatch(
        rf"groovewear {command}: {re.escape(str(store))}: damaged data: reading it failed "
        r"\(\w+: .+\); restore the file, or rerun the sweep that wrote it",
        line,
    ), line
    assert not (tmp_path / "w.png").exists() and not (tmp_path / "w.html").exists()


@pytest.mark.parametrize("command", ["query", "plot", "sensitivity"])
def test_truncated_netcdf_is_one_line_naming_the_file(work, tmp_path, capsys, command):
    cut = tmp_path / "cut.nc"
    cut.write_bytes((work / "clean.nc").read_bytes()[:20_000])
    args = {
        "query": ["query", str(cut)],
        "plot": ["plot", str(cut), "--x", "speed_rpm", "--y", "wear_mass_mg", "--out"]
        + [str(tmp_path / "w.png")],
        "sensitivity": ["sensitivity", str(cut), "--var", "wear_mass_mg"],
    }[command]
    assert main(args) == 2
    line = fails(2, capsys)
    assert line.startswith(f"groovewear {command}: {cut}: not a readable netCDF file (")


# --------------------------------------------------------------------------------------------
# 4. credentials masked in every URL form


SECRETS = ("S3 cret", "S3@cret", "S3%40cret", "S3%20cret", "cret", "S3cret")
STORAGES = {
    "space in the password": "postgresql://gw:S3 cret@127.0.0.1:1/gw",
    "@ in the password": "postgresql://gw:S3@cret@127.0.0.1:1/gw",
    "%-encoded @": "postgresql://gw:S3%40cret@127.0.0.1:1/gw",
    "%-encoded space": "postgresql+psycopg2://gw:S3%20cret@127.0.0.1:1/gw",
    "?password= with a space": "postgresql://gw@127.0.0.1:1/gw?password=S3 cret",
    "?password=": "postgresql://gw@127.0.0.1:1/gw?sslmode=disable&password=S3cret",
}


@pytest.mark.parametrize("form", list(STORAGES))
def test_storage_credentials_are_masked_in_every_form(tmp_path, capsys, form):
    """issue 23: ``--storage 'postgresql://gw:S3 cret@host/gw'`` was printed in clear."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(STUDY)
    code = main(
        ["optimise", str(cfg), "--output", str(tmp_path / "s.nc"), "--storage", STORAGES[form]]
    )
    line = fails(code, capsys)
    assert code == 2
    assert line.startswith("groovewear optimise: --storage postgresql")
    assert "***" in line
    for secret in SECRETS:
        assert secret not in line, (secret, line)


@pytest.mark.parametrize(
    "address",
    [
        "tcp://gw:S3 cret@127.0.0.1:1",
        "tcp://gw:S3@cret@127.0.0.1:1",
        "tcp://gw:S3%20cret@127.0.0.1:1",
    ],
    ids=["space", "@", "%-encoded"],
)
def test_scheduler_credentials_are_masked(work, capsys, address):
    code = main(
        ["sweep", str(work / "sweep.toml"), "-o", str(work / "sch.nc"), "--scheduler", address]
    )
    line = fails(code, capsys)
    assert code == 2 and line.startswith("groovewear sweep: --scheduler tcp://gw:***@")
    for secret in SECRETS:
        assert secret not in line, (secret, line)


@pytest.mark.parametrize(
    ("url", "shown"),
    [
        ("postgresql://gw:S3 cret@host/gw", "postgresql://gw:***@host/gw"),
        ("postgresql://gw:S3@cret@host/gw", "postgresql://gw:***@host/gw"),
        ("postgresql://gw:S3%40cret@host/gw", "postgresql://gw:***@host/gw"),
        (
            "postgresql://gw@host/gw?password=S3 cret&x=1",
            "postgresql://gw@host/gw?password=***&x=1",
        ),
        ("tcp://gw:S3 cret@host:8786", "tcp://gw:***@host:8786"),
    ],
)
def test_stored_values_and_free_text_are_masked(url, shown):
    """What is saved (the config attribute, the storage attribute: strip_secrets of a value)
    and what is printed (a driver's message quoting the URL's pieces: mask_secrets)."""
    from groovewear.sweeps.config import mask_secrets

    assert strip_secrets({"optimise": {"storage": url}}) == {"optimise": {"storage": shown}}
    rest = url.split("://", 1)[1]
    text = mask_secrets(
        f"cannot open {url} (invalid address {rest!r}; host {rest.split('@')[-1]})", [url]
    )
    for secret in SECRETS:
        assert secret not in text, (secret, text)


def test_history_and_config_attributes_hold_no_credentials(tmp_path):
    """What the engine writes as the dataset's global attributes (sweeps.dataset
    ``global_attributes`` of the config and the ``history_line`` of the command)."""
    from groovewear.sweeps.dataset import global_attributes, history_line

    url = "tcp://gw:S3 cret@127.0.0.1:8786"
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(SWEEP + f'scheduler = "{url}"\n')  # in [execution]
    plan = plan_sweep(load_config(cfg), str(cfg))
    command = (
        f"groovewear sweep sweep.toml --scheduler '{url}' --storage=postgresql://u:S3cret@h/db"
    )
    attrs = global_attributes(plan.config, "t", [history_line(command)])
    assert "tcp://gw:***@127.0.0.1:8786" in attrs["history"]
    assert "postgresql://u:***@h/db" in attrs["history"]
    assert 'scheduler = "tcp://gw:***@127.0.0.1:8786"' in attrs["config"]
    for value in attrs.values():
        for secret in SECRETS:
            assert secret not in str(value)


# --------------------------------------------------------------------------------------------
# 5. physical ranges for every [model.dem] key


DEM_BAD = {
    "mass_scaling=1e300": "model.dem.mass_scaling = 1e300: must be a finite number between 1 and 100000",
    "bond_modulus_GPa=1e300": (
        "model.dem.bond_modulus_GPa = 1e300: must be a finite number between 0 and 2000 (0 excluded)"
    ),
    "stiffness_ratio=1e300": (
        "model.dem.stiffness_ratio = 1e300: must be a finite number between 0 and 100 (0 excluded)"
    ),
    "tensile_strength_MPa=1e9": (
        "model.dem.tensile_strength_MPa = 1e9: must be a finite number between 0 and 100000 "
        "(0 excluded)"
    ),
    "shear_strength_MPa=inf": (
        "model.dem.shear_strength_MPa = inf: must be a finite number between 0 and 100000 "
        "(0 excluded)"
    ),
    "friction_ball=7": "model.dem.friction_ball = 7: must be a finite number between 0 and 5",
    "friction_particles=1e300": (
        "model.dem.friction_particles = 1e300: must be a finite number between 0 and 5"
    ),
    "rolling_friction=2": "model.dem.rolling_friction = 2: must be a finite number between 0 and 1",
    "surface_energy_J_m2=nan": (
        "model.dem.surface_energy_J_m2 = nan: must be a finite number between 0 and 10"
    ),
    "ramp_time_us=1e300": "model.dem.ramp_time_us = 1e300: must be a finite number between 0 and 10000",
    "settle_time_us=1e5": "model.dem.settle_time_us = 100000: must be a finite number between 0 and 10000",
    "active_length_mm=1e300": (
        "model.dem.active_length_mm: must be inf (every particle moves) or a number between 0 "
        "and 60 (0 excluded)"
    ),
    "active_length_behind_mm=100": (
        "model.dem.active_length_behind_mm: must be inf (every particle moves) or a number "
        "between 0 and 60 (0 excluded)"
    ),
    "seed=2000000000": "model.dem.seed = 2e9: must be an integer between 0 and 1e9",
    "max_steps=10000000000": "model.dem.max_steps = 1e10: must be an integer between 1 and 1e9",
}


@pytest.mark.parametrize("setting", list(DEM_BAD))
def test_dem_key_outside_its_physical_range_is_refused(tmp_path, capsys, setting):
    """issue 23: ``mass_scaling = 1e300`` was accepted (a time step of 2.4e140 s, status ok)."""
    cfg = tmp_path / "dem.toml"
    cfg.write_text('[model]\nfidelity = "dem"\n[model.dem]\npreset = "reduced"\n')
    assert main(["evaluate", str(cfg), "--set", f"model.dem.{setting}"]) == 2
    assert fails(2, capsys) == f"groovewear evaluate: {cfg}: {DEM_BAD[setting]}"


@pytest.mark.parametrize("preset", ["paper-b", "reduced"])
def test_the_presets_lie_inside_the_ranges(preset):
    from groovewear.sweeps.config import Config

    cfg = Config.from_raw({"model": {"fidelity": "dem", "dem": {"preset": preset}}}, "t")
    assert 1 <= cfg.params.dem.mass_scaling <= 1e5
    dem = {"preset": preset, "active_length_mm": float("inf")}
    inf = Config.from_raw({"model": {"fidelity": "dem", "dem": dem}}, "t")
    assert inf.params.dem.active_length == float("inf")
