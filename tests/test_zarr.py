"""Zarr output (issue 15): an output path ending in ``.zarr`` writes a Zarr store chunked
along the sweep dimensions, equal to the netCDF file of the same sweep, with the netCDF
file's checks (no overwrite without --overwrite, resume equal to an uninterrupted run, a resume
with another config refused); query and plot read it."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr
from conftest import run_cli, run_cli_here
from helpers import assert_datasets_equal

from groovewear.sweeps import stores, writers
from groovewear.sweeps.engine import plan_sweep, run_sweep
from groovewear.sweeps.query import open_many, open_results

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

# 4 speeds x 3 spans = 12 points in 3 batches of 4, with per-layer and per-side outputs
SWEEP = """
[model]
fidelity = "standin"
layers = 3
[sweep.operating]
speed_rpm = [3000, 4000, 5000, 6000]
[sweep.groove]
span_deg = [16, 24, 32]
[execution]
batch_size = 4
"""


def test_zarr_chunks_take_points_in_c_order_within_the_budget(monkeypatch):
    monkeypatch.setattr(writers, "ZARR_CHUNK_BYTES", 8 * 6)  # 6 float64 points a chunk
    assert writers.zarr_chunks((4, 3), 2, 8) == (2, 3)
    assert writers.zarr_chunks((4, 3, 2), 2, 8) == (1, 3, 2)  # 2 values a point: 3 points
    assert writers.zarr_chunks((4, 3, 7), 2, 8) == (1, 1, 7)  # a point over budget: one
    assert writers.zarr_chunks((5,), 1, 8) == (5,)
    assert writers.zarr_chunks((13,), 1, 8) == (6,)


def test_the_same_sweep_to_netcdf_and_zarr_gives_equal_datasets(tmp_path, dask_client, monkeypatch):
    monkeypatch.setattr(writers, "ZARR_CHUNK_BYTES", 8 * 6)
    plan = plan_sweep(tomllib.loads(SWEEP), "sweep.toml")
    nc, store = tmp_path / "out.nc", tmp_path / "out.zarr"
    run_sweep(plan, nc, client=dask_client, command="groovewear sweep sweep.toml")
    report = run_sweep(plan, store, client=dask_client, command="groovewear sweep sweep.toml")
    assert (report.ok, report.n_batches) == (12, 3)
    assert stores.is_zarr_store(store) and not list(tmp_path.glob(".out.zarr.*"))
    assert_datasets_equal(nc, store)
    # chunked along the sweep dims (6 points a chunk here), whole along layer and side
    group = zarr.open_group(store, mode="r")
    assert group["wear_mass_mg"].chunks == (2, 3)
    assert group["shed_per_layer"].shape == (4, 3, 3)
    assert group["shed_per_layer"].chunks == (1, 2, 3)  # 3 values a point: 2 points
    assert group["edge_force_N"].chunks == (1, 3, 2)
    attrs = dict(group.attrs)
    with xr.open_dataset(nc) as ds:
        assert attrs == {**ds.attrs, "created": attrs["created"], "history": attrs["history"]}
    # the comparison can fail: one value changed in the store is a difference
    group = zarr.open_group(store, mode="r+")
    group["wear_mass_mg"][1, 2] = 1.0
    with pytest.raises(AssertionError):
        assert_datasets_equal(nc, store)


def test_query_and_plot_read_a_zarr_store(tmp_path, dask_client):
    plan = plan_sweep(tomllib.loads(SWEEP), "sweep.toml")
    nc, store = tmp_path / "out.nc", tmp_path / "out.zarr"
    run_sweep(plan, nc, client=dask_client)
    run_sweep(plan, store, client=dask_client)
    with open_results(store) as ds, open_results(nc) as ref:
        assert ds["side"].values.tolist() == ["loaded", "other"]
        xr.testing.assert_equal(ds["edge_force_N"], ref["edge_force_N"])
    args = ["--sel", "side=other", "--sel", "span_deg=24", "--var", "edge_force_N"]
    # the commands in this process (their output, not their process, is under test)
    from_store = run_cli_here("query", str(store), *args, "--format", "csv")
    from_file = run_cli_here("query", str(nc), *args, "--format", "csv")
    assert from_store.returncode == 0, from_store.stderr
    assert from_store.stdout == from_file.stdout and from_store.stdout.count("\n") == 5
    png = tmp_path / "side.png"
    plotted = run_cli_here(
        "plot", str(store), "--x", "speed_rpm", "--y", "edge_force_N", "--hue", "side",
        "--sel", "span_deg=24", "--out", str(png),
    )  # fmt: skip
    assert plotted.returncode == 0, plotted.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a store and a file over other speeds combine
    other = plan_sweep(
        tomllib.loads(SWEEP.replace("[3000, 4000, 5000, 6000]", "[7000, 8000]")), "b.toml"
    )
    more = tmp_path / "more.nc"
    run_sweep(other, more, client=dask_client)
    with open_many([store, more]) as both:
        assert both["speed_rpm"].values.tolist() == [3000, 4000, 5000, 6000, 7000, 8000]


def _sweep_cli(config: Path, out: Path, *flags: str):
    return run_cli("sweep", str(config), "--output", str(out), "--workers", "1", *flags)


def _sweep_here(config: Path, out: Path, client, *flags: str):
    """:func:`_sweep_cli` in this process on the session's running cluster ``client`` (no new
    interpreter and cluster: about 4 s of CPU less), for a run whose output is under test."""
    address = client.scheduler.address
    return run_cli_here("sweep", str(config), "--output", str(out), "--scheduler", address, *flags)


def _refused(config: Path, out: Path, *flags: str):
    """:func:`_sweep_cli` for a sweep refused before any work starts: in this process."""
    return run_cli_here("sweep", str(config), "--output", str(out), "--workers", "1", *flags)


def test_an_existing_store_is_kept_without_overwrite(tmp_path, write_config, dask_client):
    config = write_config(SWEEP)
    out = tmp_path / "out.zarr"
    assert _sweep_here(config, out, dask_client).returncode == 0
    before = zarr.open_group(out, mode="r").attrs["created"]
    again = _refused(config, out)
    assert again.returncode == 2
    assert again.stderr.strip().splitlines() == [
        f"groovewear sweep: --output {out}: store exists; pass --overwrite to replace it "
        "(or --resume to finish an interrupted sweep)"
    ]
    assert zarr.open_group(out, mode="r").attrs["created"] == before
    replaced = _sweep_here(
        config, out, dask_client, "--overwrite", "--set", "operating.duration_h=2"
    )
    assert replaced.returncode == 0, replaced.stderr
    with open_results(out) as ds:
        assert "duration_h = 2" in ds.attrs["config"]
    assert not list(tmp_path.glob(".out.zarr.*"))
    # a resume into the finished store with another config is refused
    refused = _refused(config, out, "--resume")
    assert refused.returncode == 2
    assert "the store was written from another config" in refused.stderr


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_a_zarr_path_that_is_no_store_is_refused(tmp_path, write_config, kind):
    config = write_config(SWEEP)
    out = tmp_path / "out.zarr"
    if kind == "file":
        out.write_text("not a store")
    else:
        out.mkdir()
        (out / "notes.txt").write_text("keep me")
    result = _refused(config, out, "--overwrite")
    assert result.returncode == 2
    what = "a file" if kind == "file" else "a folder that is not a Zarr store"
    assert result.stderr.strip() == (
        f"groovewear sweep: --output {out}: is {what}; a .zarr output must be a Zarr store or "
        "not exist (move it away or choose another name)"
    )
    assert out.exists() and (kind == "file" or (out / "notes.txt").is_file())


def test_a_resumed_store_equals_an_uninterrupted_one(tmp_path, write_config, dask_client):
    from test_cf import _interrupted_parts

    config = write_config(SWEEP.replace("batch_size = 4", "batch_size = 2"))
    whole, cut = tmp_path / "whole.zarr", tmp_path / "cut.zarr"
    assert _sweep_here(config, whole, dask_client).returncode == 0
    _interrupted_parts(config, cut, cut.with_name(cut.name + ".parts"))
    # another config is refused and the parts are kept
    other = _refused(config, cut, "--resume", "--set", "operating.duration_h=2")
    assert other.returncode == 2
    assert "the config differs from the interrupted sweep's" in other.stderr
    resumed = _sweep_cli(config, cut, "--resume")  # the real command: its history line
    assert resumed.returncode == 0, resumed.stderr
    assert "computed 4 batches (2 reused)" in resumed.stdout
    assert_datasets_equal(whole, cut)
    history = zarr.open_group(cut, mode="r").attrs["history"].split("\n")
    assert len(history) == 2 and history[1].endswith(f"--output {cut} --workers 1 --resume")
    with open_results(cut) as ds:
        np.testing.assert_array_equal(ds["status"].values, np.zeros((4, 3)))
