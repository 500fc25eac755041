"""Query and plot files written by the real sweep engine (``groovewear sweep``, stand-in model)."""

from __future__ import annotations

import csv
import io
import math

import matplotlib.image
import numpy as np
import pytest
import xarray as xr
from helpers import plot_cli

from groovewear.model.parameters import Params
from groovewear.model.standin import standin_wear_mg
from groovewear.sweeps.cli import main
from groovewear.sweeps.query import open_many, open_results

# width 3.0 mm drops the ball 25.6 um: deeper than the 20 um recess, so infeasible everywhere
CONFIG = """
[model]
fidelity = "standin"
layers = 4
[groove]
depth_mm = 0.02
[sweep.operating]
speed_rpm = {speeds}
[sweep.groove]
span_deg = {{start = 12, stop = 36, step = 4}}
width_mm = [2.0, 3.0]
"""
EDGE_MM = Params().groove.edge_radius * 1e3


def sweep(tmp_path, dask_client, capsys, name: str, speeds: list[int]):
    config = tmp_path / f"{name}.toml"
    config.write_text(CONFIG.format(speeds=speeds))
    out = tmp_path / f"{name}.nc"
    address = dask_client.scheduler.address
    code = main(["sweep", str(config), "--output", str(out), "--scheduler", address, "--quiet"])
    capsys.readouterr()
    assert code == 0 and out.is_file()
    return out


@pytest.fixture
def swept(tmp_path, dask_client, capsys):
    return sweep(tmp_path, dask_client, capsys, "low", [3000, 4000])


def test_query_a_real_sweep_file(swept, capsys):
    code = main(
        ["query", str(swept), "--argmin", "wear_mass_mg", "--over", "span_deg", "--format", "csv"]
    )
    captured = capsys.readouterr()
    assert code == 0 and captured.err == "note: 14 points not ok were left out\n"
    rows = list(csv.DictReader(io.StringIO(captured.out)))
    plain = xr.load_dataset(swept)  # the same computation with xarray directly on the file
    ok = plain["wear_mass_mg"].where(plain["status"] == 0)
    assert len(rows) == 4
    for row in rows:
        point = ok.sel(speed_rpm=float(row["speed_rpm"]), width_mm=float(row["width_mm"]))
        if float(row["width_mm"]) == 3.0:  # no ok point
            assert math.isnan(float(row["span_deg_at_min"])) and row["excluded"] == "7"
            continue
        assert float(row["span_deg_at_min"]) == float(point.idxmin("span_deg")) == 20.0
        assert float(row["wear_mass_mg_min"]) == float(point.min("span_deg"))
        assert float(row["wear_mass_mg_min"]) == pytest.approx(
            standin_wear_mg(float(row["speed_rpm"]), 2000.0, 20.0, 2.0, EDGE_MM), rel=1e-12
        )
        assert row["excluded"] == "0"
    code = main(
        [
            "query",
            str(swept),
            *"--sel span_deg=21 --sel width_mm=2 --var max_force_per_layer_N --format json".split(),
        ]
    )
    captured = capsys.readouterr()
    assert code == 0 and captured.err == "note: span_deg=21 -> nearest 20\n"
    assert '"max_force_per_layer_N": 20.0' in captured.out  # Fr / 100 at layer 1


def test_plot_a_real_sweep_file(swept, tmp_path, capsys):
    out = tmp_path / "wear.png"
    code = plot_cli(swept, "--x span_deg --y wear_mass_mg --hue speed_rpm --sel width_mm=2", out)
    assert code == 0
    assert (
        capsys.readouterr().out
        == f"wrote {out} (line plot of wear_mass_mg over span_deg, 2 lines by speed_rpm, 14 points)\n"
    )
    image = matplotlib.image.imread(out)
    assert image.shape[:2] == (495, 770) and image[..., :3].std() > 0.05


def test_two_real_sweeps_over_disjoint_speeds_combine(swept, tmp_path, dask_client, capsys):
    high = sweep(tmp_path, dask_client, capsys, "high", [5000, 6000])
    with open_many([swept, high]) as combined:
        assert combined["speed_rpm"].values.tolist() == [3000.0, 4000.0, 5000.0, 6000.0]
        assert combined.sizes["span_deg"] == 7 and combined.sizes["width_mm"] == 2
        for path in (swept, high):
            with open_results(path) as part:
                np.testing.assert_array_equal(
                    combined["wear_mass_mg"].sel(speed_rpm=part["speed_rpm"]).values,
                    part["wear_mass_mg"].values,
                )
                assert part.attrs["config_sha256"] in combined.attrs["source_config_sha256"]
        assert len(set(combined.attrs["source_config_sha256"])) == 2
