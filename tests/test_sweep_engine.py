"""The sweep engine end to end on the stand-in (exact values) and on a small real grid."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr
from conftest import part_files, wait_for
from helpers import assert_datasets_equal

from groovewear.model.outputs import PSI_DEG, WearResult, output_specs
from groovewear.model.standin import evaluate_standin
from groovewear.sweeps.config import (
    config_sha256,
    load_config,
    params_from_raw,
    resolved_config,
    to_toml,
)
from groovewear.sweeps.engine import plan_sweep, run_batch, run_sweep
from groovewear.sweeps.evaluators import Evaluator, _batch_standin

STANDIN_GRID = """
[model]
fidelity = "standin"
[groove]
depth_mm = 0.05
[sweep.operating]
speed_rpm = [3000, 6000]
radial_load_N = {start = 1500, stop = 2500, num = 3}
[sweep.groove]
span_deg = {start = 20, stop = 30, step = 10}
width_mm = [1.0, 3.0, 5.0]
"""


def failing_batch(points):
    """The stand-in, except that a 30 degree span raises (a point whose evaluation fails)."""
    for p in points:
        if math.isclose(math.degrees(p.groove.span), 30.0):
            raise ValueError("span 30 is cursed\nsecond line")
    return _batch_standin(points)


CONFIGS = Path(__file__).resolve().parent.parent / "configs"
FAILING = Evaluator("failing", failing_batch, WearResult)


def _sweep(tmp_path, text, dask_client, name="out.nc", evaluator=None, **kw):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(text)
    raw = load_config(cfg)
    plan = plan_sweep(raw, str(cfg), evaluator=evaluator)
    out = tmp_path / name
    report = run_sweep(plan, out, client=dask_client, progress=False, **kw)
    return raw, plan, out, report


def _model_axis_sweep(tmp_path, dask_client, axis: str) -> xr.Dataset:
    """The results of a stand-in sweep over one [sweep.model] ``axis`` (its TOML line)."""
    text = f'[model]\nfidelity = "standin"\n[sweep.model]\n{axis}\n'
    return xr.load_dataset(_sweep(tmp_path, text, dask_client)[2])


def test_every_value_equals_the_standin_at_that_point(tmp_path, dask_client):
    raw, plan, out, report = _sweep(tmp_path, STANDIN_GRID, dask_client, batch_size=5)
    assert (report.n_points, report.n_batches) == (36, 8)
    # width 5 mm: the ball reaches the recess floor (infeasible) at every speed, load, span
    assert (report.ok, report.infeasible, report.failed) == (24, 12, 0)
    assert not (tmp_path / "out.nc.parts").exists()
    ds = xr.load_dataset(out)
    assert ds["wear_mass_mg"].dims == ("speed_rpm", "radial_load_N", "span_deg", "width_mm")
    assert ds["shed_per_layer"].dims[-1] == "layer" and ds["edge_force_N"].dims[-1] == "side"
    assert ds["radial_load_N"].values.tolist() == [1500, 2000, 2500]
    specs = output_specs(profiles=False)
    for n in (3000, 6000):
        for fr in (1500, 2000, 2500):
            for span in (20, 30):
                for w in (1.0, 3.0, 5.0):
                    point = dict(speed_rpm=n, radial_load_N=fr, span_deg=span, width_mm=w)
                    sel = ds.sel(point)
                    p = params_from_raw(
                        {
                            "model": {"fidelity": "standin"},
                            "groove": {"depth_mm": 0.05, "span_deg": span, "width_mm": w},
                            "operating": {"speed_rpm": n, "radial_load_N": fr},
                        }
                    )
                    expected = evaluate_standin(p)
                    assert int(sel["status"]) == (0 if expected.status == "ok" else 1)
                    assert str(sel["message"].values) == expected.message
                    for spec in specs:
                        got = sel[spec.name].values
                        want = np.asarray(getattr(expected, spec.name), dtype=float)
                        np.testing.assert_array_equal(got, want, err_msg=f"{spec.name} {point}")
    assert int(ds["status"].sel(width_mm=5.0).min()) == 1
    assert "recess floor" in str(ds["message"].sel(width_mm=5.0).values.flat[0])


def test_file_layout_read_with_the_netcdf4_library(tmp_path, dask_client):
    raw, plan, out, report = _sweep(tmp_path, STANDIN_GRID, dask_client)
    with netCDF4.Dataset(out) as nc:
        assert nc.data_model == "NETCDF4"
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        assert attrs["Conventions"] == "CF-1.10"
        assert attrs["source"] == "groovewear"
        assert attrs["config_sha256"] == config_sha256(raw)
        assert tomllib.loads(attrs["config"]) == tomllib.loads(to_toml(resolved_config(raw)))
        assert attrs["created"].endswith("Z") and attrs["title"]
        assert attrs["groovewear_version"]
        # text (message, side_label) is CF char arrays over a <name>_strlen dimension
        dims = {k: len(v) for k, v in nc.dimensions.items() if not k.endswith("_strlen")}
        assert dims == {
            "speed_rpm": 2,
            "radial_load_N": 3,
            "span_deg": 2,
            "width_mm": 3,
            "layer": 12,
            "side": 2,
            "end": 2,
        }
        speed = nc["speed_rpm"]
        assert speed.units == "rpm"
        assert speed.long_name == "inner ring speed, revolutions per minute"
        assert speed.config_path == "operating.speed_rpm"
        assert nc["span_deg"].units == "degree" and nc["width_mm"].units == "mm"
        assert nc["radial_load_N"].units == "N"
        status = nc["status"]
        assert status.dtype == np.int8
        assert status.flag_values.tolist() == [0, 1, 2]
        assert status.flag_meanings == "ok infeasible error"
        flag = nc["ball_unloaded_in_groove"]
        assert flag.dtype == np.int8 and flag.flag_meanings == "false true"
        assert flag.flag_values.tolist() == [0, 1]
        assert nc["message"].dtype == "S1" and nc["message"].dimensions[-1] == "message_strlen"
        assert nc["message"]._Encoding == "utf-8"
        for spec in output_specs(profiles=False):
            var = nc[spec.name]
            assert var.units == spec.units and var.long_name == spec.long_name
            assert var.filters()["zlib"] is True
        assert nc["layer"][:].tolist() == list(range(1, 13))
        # side: a numeric index with the words in its label variable (CF string-valued coords)
        assert nc["side"][:].tolist() == [0, 1] and nc["side"].units == "1"
        assert nc["side_label"][:].tolist() == ["loaded", "other"]  # _Encoding: decoded
        assert nc["edge_force_N"].coordinates == "side_label"


def test_a_point_that_raises_is_an_error_and_the_sweep_goes_on(tmp_path, dask_client):
    raw, plan, out, report = _sweep(
        tmp_path, STANDIN_GRID, dask_client, evaluator=FAILING, batch_size=4
    )
    # span 30: 18 points raise; of the others the 6 with width 5 mm are infeasible
    assert (report.ok, report.infeasible, report.failed) == (12, 6, 18)
    ds = xr.load_dataset(out)
    bad = ds.sel(span_deg=30)
    assert (bad["status"] == 2).all()
    assert set(np.unique(bad["message"].values)) == {"ValueError: span 30 is cursed"}
    assert np.isnan(bad["wear_mass_mg"]).all() and np.isnan(bad["shed_per_layer"]).all()
    good = ds.sel(span_deg=20, width_mm=1.0)
    assert (good["status"] == 0).all() and np.isfinite(good["wear_mass_mg"]).all()


def test_layers_axis_pads_per_layer_outputs_with_nan(tmp_path, dask_client):
    ds = _model_axis_sweep(tmp_path, dask_client, "layers = [4, 8]")
    assert ds.sizes["layer"] == 8
    four = ds["shed_per_layer"].sel(layers=4).values
    assert np.isfinite(four[:4]).all() and np.isnan(four[4:]).all()
    expected = evaluate_standin(params_from_raw({"model": {"layers": 4}})).shed_per_layer
    np.testing.assert_array_equal(four[:4], expected)


def test_sobol_samples_and_profiles_are_stored_along_sample(tmp_path, dask_client):
    text = """
[model]
fidelity = "standin"
profiles = true
[sweep]
mode = "sobol"
samples = 6
seed = 7
[sweep.groove]
span_deg = {start = 12, stop = 36}
width_mm = {start = 1.0, stop = 3.0}
"""
    raw, plan, out, report = _sweep(tmp_path, text, dask_client)
    ds = xr.load_dataset(out)
    assert ds["wear_mass_mg"].dims == ("sample",)
    assert ds["contact_load_N"].dims == ("sample", "psi_deg")
    np.testing.assert_array_equal(ds["psi_deg"].values, PSI_DEG)
    assert set(ds.coords) >= {"sample", "span_deg", "width_mm"}
    assert ds["span_deg"].attrs["units"] == "degree"
    for i in range(6):
        span, width = float(ds["span_deg"][i]), float(ds["width_mm"][i])
        p = params_from_raw(
            {"model": {"profiles": True}, "groove": {"span_deg": span, "width_mm": width}}
        )
        expected = evaluate_standin(p)
        assert float(ds["wear_mass_mg"][i]) == expected.wear_mass_mg
        np.testing.assert_array_equal(ds["contact_load_N"][i].values, expected.contact_load_N)


def test_points_mode_paper_a_config_on_the_standin(tmp_path, dask_client):
    raw = load_config(CONFIGS / "paper-a-tests.toml", ["model.fidelity=standin"])
    plan = plan_sweep(raw, "paper-a-tests.toml")
    out = tmp_path / "pa.nc"
    report = run_sweep(plan, out, client=dask_client, progress=False)
    assert report.n_points == 6 and report.ok == 6
    ds = xr.load_dataset(out)
    assert ds["speed_rpm"].values.tolist() == [3000, 4000, 5000, 6000, 4000, 4000]
    assert ds["radial_load_N"].values.tolist() == [2000, 2000, 2000, 2000, 2500, 3000]
    assert "steel-45" in ds.attrs["config"]
    for i in range(6):
        p = params_from_raw(
            {
                "materials": {"ring": "steel-45"},
                "operating": {
                    "speed_rpm": int(ds["speed_rpm"][i]),
                    "radial_load_N": int(ds["radial_load_N"][i]),
                    "duration_h": 3.0,
                },
            }
        )
        assert float(ds["wear_mass_mg"][i]) == evaluate_standin(p).wear_mass_mg


def test_overwrite_replaces_and_resume_of_a_complete_file_does_nothing(tmp_path, dask_client):
    raw, plan, out, report = _sweep(tmp_path, STANDIN_GRID, dask_client)
    first = xr.load_dataset(out)
    again = run_sweep(plan, out, client=dask_client, overwrite=True, progress=False)
    assert again.computed_batches == again.n_batches
    assert_datasets_equal(first, out)
    done = run_sweep(plan, out, client=dask_client, resume=True, progress=False)
    assert done.already_complete and "nothing to do" in done.summary()


def test_datasets_equality_helper_sees_one_changed_value(tmp_path, dask_client):
    raw, plan, out, report = _sweep(tmp_path, STANDIN_GRID, dask_client)
    a = xr.load_dataset(out)
    b = a.copy(deep=True)
    b.attrs["created"] = "another time"
    assert_datasets_equal(a, b)
    b["wear_mass_mg"][0, 0, 0, 0] += 1e-12
    with pytest.raises(AssertionError):
        assert_datasets_equal(a, b)


def test_the_assembly_waits_for_xarrays_netcdf_lock(tmp_path, dask_client):
    """groovewear's own netCDF4 calls (the assembly, the attributes ``--resume`` reads) take
    the lock xarray holds around its own (sweeps.stores.netcdf_lock): the HDF5 of the wheels is
    not thread-safe, and a dataset the garbage collector closes on another thread (a Dask
    client's event loop) must not be inside HDF5 while the assembly writes. Here the test holds
    the lock: the sweep computes its batches, then waits before it writes a byte of netCDF."""
    import threading

    from groovewear.sweeps.stores import netcdf_lock, read_global_attrs

    cfg = tmp_path / "cfg.toml"
    cfg.write_text(STANDIN_GRID)
    plan = plan_sweep(load_config(cfg), str(cfg))
    out = tmp_path / "out.nc"
    outcome: list = []

    def sweep() -> None:
        try:
            outcome.append(run_sweep(plan, out, client=dask_client, progress=False, batch_size=6))
        except BaseException as exc:  # reported by the assertion below
            outcome.append(exc)

    lock = netcdf_lock()
    with lock:
        thread = threading.Thread(target=sweep, daemon=True)
        thread.start()
        wait_for(lambda: part_files(out) == 6 or not thread.is_alive(), "the six batches")
        thread.join(timeout=1.0)  # the assembly, unlocked, takes milliseconds
        assert thread.is_alive() and not outcome, outcome
        assert not list(tmp_path.glob("*out.nc*tmp")) and not out.exists()
    thread.join(timeout=60)
    assert not thread.is_alive() and outcome[0].n_points == 36 and out.is_file(), outcome
    with lock:
        reader = threading.Thread(target=lambda: outcome.append(read_global_attrs(out)))
        reader.start()
        reader.join(timeout=1.0)
        assert reader.is_alive() and len(outcome) == 1
    reader.join(timeout=60)
    assert outcome[1]["config_sha256"] == plan.sha256
    assert lock.acquire(blocking=False)  # let go (xarray 2025.12's locked() is always True)
    lock.release()


def test_run_batch_isolates_the_failing_point():
    plan = plan_sweep(load_config(None, ["model.fidelity=standin"]))
    ok = params_from_raw({"groove": {"span_deg": 20}})
    bad = params_from_raw({"groove": {"span_deg": 30}})
    arrays = run_batch(failing_batch, [ok, bad, ok], plan.layout)
    assert arrays["status"].tolist() == [0, 2, 0]
    assert arrays["message"] == ["", "ValueError: span 30 is cursed", ""]
    assert arrays["wear_mass_mg"][0] == evaluate_standin(ok).wear_mass_mg
    assert np.isnan(arrays["wear_mass_mg"][1])


def test_small_real_grid_equals_model_evaluate(tmp_path, dask_client):
    """The analytic model (model.evaluate_batch on the workers) against model.evaluate."""
    from groovewear.model import evaluate

    text = """
[sweep.operating]
speed_rpm = [3000, 6000]
[sweep.groove]
span_deg = [16, 32]
"""
    raw, plan, out, report = _sweep(tmp_path, text, dask_client)
    assert plan.evaluator.name == "analytic"
    assert report.ok == 4
    ds = xr.load_dataset(out)
    for n in (3000, 6000):
        for span in (16, 32):
            expected = evaluate(
                params_from_raw({"operating": {"speed_rpm": n}, "groove": {"span_deg": span}})
            )
            sel = ds.sel(speed_rpm=n, span_deg=span)
            for spec in output_specs(profiles=False):
                want = np.asarray(getattr(expected, spec.name), dtype=float)
                np.testing.assert_array_equal(sel[spec.name].values, want, err_msg=spec.name)


def test_damage_law_axis_puts_the_laws_side_by_side(tmp_path, dask_client):
    """A string axis over [model] damage_law: each law's values equal model.evaluate's."""
    from groovewear.model import evaluate

    text = """
[model]
layers = 6
cage_steps = 6
[sweep.model]
damage_law = ["rate-impact", "weibull", "threshold"]
[sweep.operating]
radial_load_N = [1500, 2500]
"""
    raw, plan, out, report = _sweep(tmp_path, text, dask_client)
    assert report.ok == 6
    ds = xr.load_dataset(out)
    assert list(ds["damage_law"].values) == ["rate-impact", "weibull", "threshold"]
    for law in ("rate-impact", "weibull", "threshold"):
        for load in (1500, 2500):
            point = {"model": {"layers": 6, "cage_steps": 6, "damage_law": law}}
            expected = evaluate(params_from_raw({**point, "operating": {"radial_load_N": load}}))
            got = ds.sel(damage_law=law, radial_load_N=load)
            for name in ("wear_mass_mg", "wear_mass_exit_mg", "wear_depth_mean_um"):
                assert float(got[name]) == getattr(expected, name), (law, load, name)
    # the laws differ: the threshold law's cliff in load against the surface laws' smooth rise
    ratio = ds["wear_mass_mg"].sel(radial_load_N=2500) / ds["wear_mass_mg"].sel(radial_load_N=1500)
    assert float(ratio.sel(damage_law="threshold")) > 10 * float(
        ratio.sel(damage_law="rate-impact")
    )


def test_axis_named_like_an_output_is_renamed_table_key(tmp_path, dask_client):
    ds = _model_axis_sweep(tmp_path, dask_client, "bond_strength_N = [30.0, 40.0]")
    assert ds["wear_mass_mg"].dims == ("model_bond_strength_N",)
    assert ds["model_bond_strength_N"].attrs["config_path"] == "model.bond_strength_N"
    # the output keeps its name: the stand-in reports the bond strength it was given
    assert ds["bond_strength_N"].values.tolist() == [30.0, 40.0]


def test_a_config_without_sweep_is_one_point(tmp_path, dask_client):
    raw, plan, out, report = _sweep(tmp_path, '[model]\nfidelity = "standin"\n', dask_client)
    ds = xr.load_dataset(out)
    assert report.n_points == 1 and ds["wear_mass_mg"].dims == ()
    assert float(ds["wear_mass_mg"]) == evaluate_standin(params_from_raw({})).wear_mass_mg


def fake_dem_batch(points):
    """DemResult-shaped outputs with known values: exercises the ``region`` and ``pass_bin``
    dims (the latter of a length only the results know) without running the DEM."""
    from groovewear.model.dem import DemResult

    out = []
    for p in points:
        n = p.operating.speed
        if n > 5000:
            out.append(DemResult.failed("infeasible", "too fast for the test", p))
            continue
        out.append(
            DemResult(
                broken_bonds=n,
                broken_bonds_region=np.array([1.0, 2.0, 3.0]) * n,
                broken_bonds_pass=np.arange(1.0, 6.0) * n,
            )
        )
    return out


def test_result_types_with_other_dims_store_them(tmp_path, dask_client):
    from groovewear.model.dem import DemParams, DemResult

    text = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = [3000, 4000, 6000]
"""
    dem = Evaluator("fake-dem", fake_dem_batch, DemResult)
    raw, plan, out, report = _sweep(tmp_path, text, dask_client, evaluator=dem, batch_size=1)
    assert (report.ok, report.infeasible) == (2, 1)
    ds = xr.load_dataset(out)
    # a word-valued dim is an index with a label variable (sweeps.dataset.coordinate_variables)
    assert ds["region"].values.tolist() == [0, 1, 2]
    assert ds["region_label"].values.tolist() == ["entry", "middle", "exit"]
    # the infeasible point's NaN row has the default pass_bins; ok points give 5
    bins = max(5, DemParams().pass_bins)
    assert ds.sizes["pass_bin"] == bins
    assert ds["pass_bin"].values.tolist() == list(range(1, bins + 1))
    row = ds["broken_bonds_pass"].sel(speed_rpm=4000).values
    np.testing.assert_array_equal(row[:5], np.arange(1.0, 6.0) * 4000)
    assert np.isnan(row[5:]).all()
    np.testing.assert_array_equal(
        ds["broken_bonds_region"].sel(speed_rpm=3000).values, [3000.0, 6000.0, 9000.0]
    )
    assert str(ds["message"].sel(speed_rpm=6000).values) == "too fast for the test"
    assert ds["peak_particle_speed_m_s"].attrs["units"] == "m s-1"


def dying_batch(points):
    """Kills its worker process at a 30 degree span (a segfault, an OOM kill)."""
    import os

    if any(math.isclose(math.degrees(p.groove.span), 30.0) for p in points):
        os._exit(1)
    return _batch_standin(points)


def test_a_batch_that_keeps_killing_workers_is_recorded_as_error(tmp_path):
    import dask

    from groovewear.sweeps.cluster import open_client

    # the batch at 30 degrees kills its worker; the one at 20 degrees shares the batch
    text = '[model]\nfidelity = "standin"\n[sweep.groove]\nspan_deg = [20, 30]\n'
    dying = Evaluator("dying", dying_batch, WearResult)
    # give up on a task after its first worker death (the default allows 3)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with open_client(None, 1, quiet=True) as client:
            raw, plan, out, report = _sweep(tmp_path, text, client, evaluator=dying, batch_size=2)
    assert (report.n_batches, report.ok, report.failed) == (1, 0, 2)
    ds = xr.load_dataset(out)
    assert ds["status"].values.tolist() == [2, 2]
    for message in ds["message"].values:
        assert str(message).startswith("batch lost: KilledWorker: Attempted to run task")
    assert np.isnan(ds["wear_mass_mg"]).all()
