"""`groovewear sweep` over 4 DEM points on 2 workers (docs/dem.md; configs/dem-speed.toml)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from groovewear.sweeps.cli import main

#: a very coarse region (d = 0.08 mm): the plumbing, not the physics, is under test
TINY_SWEEP = """
[model]
fidelity = "dem"

[model.dem]
preset = "reduced"
particle_diameter_mm = 0.08
depth_mm = 0.17
mass_scaling = 1000.0
pass_bins = 5
tensile_strength_MPa = 1000.0
shear_strength_MPa = 1000.0

[sweep.operating]
speed_rpm = [3000.0, 4000.0, 5000.0, 6000.0]
"""


def test_sweep_writes_four_ok_dem_points(tmp_path: Path, capsys, dask_client):
    config = tmp_path / "dem.toml"
    config.write_text(TINY_SWEEP)
    out = tmp_path / "dem.nc"
    # on the session's running cluster of 2 workers (no cluster started for this test)
    address = dask_client.scheduler.address
    code = main(["sweep", str(config), "--output", str(out), "--scheduler", address])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    with xr.open_dataset(out) as ds:
        assert list(ds["speed_rpm"].values) == [3000.0, 4000.0, 5000.0, 6000.0]
        assert (ds["status"].values == 0).all()
        assert ds["broken_bonds_pass"].dims == ("speed_rpm", "pass_bin")
        assert list(ds["pass_bin"].values) == [1, 2, 3, 4, 5]
        # region is stored as an index with its words in region_label (CF string coordinates)
        assert list(ds["region"].values) == [0, 1, 2]
        labels = ds["region_label"].values
        words = [w.decode() if isinstance(w, bytes) else str(w) for w in labels]
        assert [w.strip() for w in words] == ["entry", "middle", "exit"]
        assert ds["broken_bonds"].attrs["units"] == "1"
        assert (ds["mass_scaling"].values == 1000.0).all()
        np.testing.assert_array_equal(
            ds["broken_bonds_pass"].sum("pass_bin").values, ds["broken_bonds"].values
        )
        # every point simulated its own speed: the ball's pass takes longer when slower
        steps = ds["steps"].values
        assert np.all(np.diff(steps) < 0)
