"""CF conformance of the results file (issue 15): the IOOS compliance-checker (cf:1.10) and
cfchecker run on stand-in sweeps' files, a grid with per-layer, per-side and profile outputs
and a sampled design along ``sample``; the ``history`` attribute; ``side`` as a numeric index
with labels, and the files of an older groovewear (``side`` holding the words) still read.

The checkers are test dependencies (the ``test`` extra), with nothing from the system:
compliance-checker's cf_units bundles the udunits2 library and its XML database in its wheel,
and cfchecker's cfunits, which looks for the library on the system, is loaded on that bundled
copy (:func:`_import_cfunits`). When they are missing these tests fail, they do not skip.
cfchecker cannot fetch its tables here (no network): it gets the CF standard name table that
compliance-checker ships and empty area-type and region tables (the files use no ``area_type``
nor ``region`` standard name).
"""

from __future__ import annotations

import ctypes.util
import json
import os
import re
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import run_cli, run_cli_here
from helpers import assert_datasets_equal

from groovewear.sweeps.engine import plan_sweep, run_sweep
from groovewear.sweeps.query import open_results, select

pytestmark = [
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
    pytest.mark.xdist_group("cf"),  # one process builds the module's files once
]

GRID = """
[model]
fidelity = "standin"
profiles = true
layers = 3
[sweep.operating]
speed_rpm = [3000, 4000, 5000]
[sweep.groove]
span_deg = [16, 24]
"""
SAMPLED = """
model = {fidelity = "standin"}
[sweep]
mode = "sobol"
samples = 8
operating = {speed_rpm = {start = 3000, stop = 6000}}
groove = {span_deg = {start = 12, stop = 36}}
"""
#: cfchecker 4.1.0 knows CF up to 1.8: on a CF-1.10 file its one error is that it does not know
#: the version; anything else it reports fails the test
CFCHECKER_UNKNOWN_VERSION = (
    "(2.6.1): This netCDF file does not appear to contain CF Convention data."
)


def _sweep(folder: Path, text: str, client, name: str) -> Path:
    config = tomllib.loads(text)
    out = folder / name
    run_sweep(plan_sweep(config, name), out, client=client, command=f"groovewear sweep {name}")
    return out


#: a DEM sweep (paper B's fidelity) whose two points stop at once, infeasible (too many time
#: steps): the DEM file's every variable, without the simulation's minute per point
DEM = """
[model]
fidelity = "dem"
[model.dem]
preset = "reduced"
max_steps = 100
[sweep.operating]
speed_rpm = [3000.0, 6000.0]
"""
SALTELLI = """
model = {fidelity = "standin"}
[sweep]
mode = "saltelli"
samples = 8
operating = {speed_rpm = {start = 3000, stop = 6000}}
groove = {span_deg = {start = 12, stop = 36}}
"""
#: every kind of file groovewear writes ("zarr": the Zarr store, as netCDF: _zarr_as_netcdf)
KINDS = ["grid", "sampled", "zarr", "dem", "trials", "indices"]


@pytest.fixture(scope="module")
def files(tmp_path_factory, dask_client) -> dict[str, Path]:
    import groovewear
    from groovewear.sweeps.sensitivity import sensitivity, write_indices

    folder = tmp_path_factory.mktemp("cf")
    out = {
        "grid": _sweep(folder, GRID, dask_client, "grid.nc"),
        "sampled": _sweep(folder, SAMPLED, dask_client, "sampled.nc"),
        "store": _sweep(folder, GRID, dask_client, "grid.zarr"),
        "dem": _sweep(folder, DEM, dask_client, "dem.nc"),
    }
    out["zarr"] = _zarr_as_netcdf(out["store"], folder / "grid-zarr.nc")
    study = {
        "model": {"fidelity": "standin"},
        "optimise": {
            "n_trials": 6,
            "seed": 0,
            "space": {
                "groove": {
                    "span_deg": {"low": 10, "high": 40},
                    "width_mm": {"low": 2.5, "high": 3.6},
                }
            },
            "conditions": [{"speed_rpm": 4000, "radial_load_N": 2000}],
        },
    }
    report = groovewear.run_optimisation(study, output=folder / "trials.nc", echo=lambda line: None)
    out["trials"] = report.paths["netcdf"]
    salt = _sweep(folder, SALTELLI, dask_client, "salt.nc")
    with open_results(salt) as ds:
        indices = sensitivity(ds, ["wear_mass_mg", "wear_mass_impact_mg"], resamples=20)
    out["indices"] = folder / "indices.nc"
    write_indices(indices, out["indices"], command="groovewear sensitivity salt.nc --netcdf ...")
    return out


def _zarr_as_netcdf(store: Path, out: Path) -> Path:
    """The Zarr store's variables and attributes as a netCDF file, for the checkers (they read
    netCDF, and netCDF-C's NCZarr reads no Zarr format 3 store): the values and attributes as
    stored, text as CF char arrays (what the netCDF writer makes of it), and ``flag_values`` in
    its variable's type, which Zarr's JSON attributes cannot carry (CF 3.5 asks for it)."""
    with xr.open_zarr(store, decode_cf=False) as raw:
        z = raw.load()
    variables, encoding = {}, {}
    for name, var in z.variables.items():
        attrs = dict(var.attrs)
        fill = attrs.pop("_FillValue", None)
        values = var.values
        if values.dtype.kind in "OUT":
            values = np.array([str(v) for v in values.ravel()], dtype=str).reshape(values.shape)
            encoding[name] = {
                "dtype": "S1",
                "_Encoding": "utf-8",
                "char_dim_name": f"{name}_strlen",
                "_FillValue": None,
            }
        else:
            encoding[name] = {"_FillValue": fill}
            if "flag_values" in attrs:
                attrs["flag_values"] = np.asarray(attrs["flag_values"], dtype=values.dtype)
        variables[name] = xr.Variable(var.dims, values, attrs)
    coords = {n: variables.pop(n) for n in list(z.coords)}
    xr.Dataset(variables, coords=coords, attrs=z.attrs).to_netcdf(out, encoding=encoding)
    return out


def _compliance(path: Path, out: Path) -> tuple[bool, bool, dict]:
    """(all passed, exceptions in the checks, the cf:1.10 JSON report) of compliance-checker."""
    try:
        from compliance_checker.runner import CheckSuite, ComplianceChecker
    except ImportError as exc:  # the test extra brings it; udunits2 from .ci/run
        pytest.fail(f"compliance-checker is not importable ({exc}): pip install -e '.[test]'")
    CheckSuite.load_all_available_checkers()
    report = out.with_suffix(".cc.json")
    passed, errors = ComplianceChecker.run_checker(
        str(path), ["cf:1.10"], 0, "normal", output_filename=str(report), output_format="json"
    )
    return passed, errors, json.loads(report.read_text())["cf:1.10"]


def _area_and_region_tables(folder: Path) -> tuple[Path, Path]:
    area, region = folder / "area-type-table.xml", folder / "standardized-region-list.xml"
    area.write_text(
        '<?xml version="1.0"?><area_type_table><version_number>0</version_number>'
        "<date>2026-01-01</date></area_type_table>"
    )
    region.write_text(
        '<?xml version="1.0"?><standardized_region_list><version_number>0</version_number>'
        "<date>2026-01-01</date></standardized_region_list>"
    )
    return area, region


def _import_cfunits() -> None:
    """Import cfunits (cfchecker's units) on the udunits2 that cf_units' wheel bundles: cfunits
    finds the library by ``ctypes.util.find_library("udunits2")``, which sees only the system's
    (none on a machine with only Python and pip), and reads the database from
    ``UDUNITS2_XML_PATH`` at import; both are set for that import only."""
    if "cfunits" in sys.modules:
        return
    import cf_units

    site = Path(cf_units.__file__).resolve().parent.parent
    # auditwheel's cf_units.libs/ (Linux), delocate's cf_units/.dylibs/ (macOS)
    libs = sorted(site.glob("cf_units.libs/libudunits2*")) + sorted(
        site.glob("cf_units/.dylibs/libudunits2*")
    )
    xml = site / "cf_units" / "etc" / "share" / "udunits2.xml"
    if not libs or not xml.is_file():
        pytest.fail(f"cf_units has no bundled udunits2 under {site}: pip install -e '.[test]'")
    find_library = ctypes.util.find_library
    saved = os.environ.get("UDUNITS2_XML_PATH")
    os.environ["UDUNITS2_XML_PATH"] = str(xml)
    ctypes.util.find_library = lambda name: (
        str(libs[0]) if name == "udunits2" else find_library(name)
    )
    try:
        import cfunits  # noqa: F401
    finally:
        ctypes.util.find_library = find_library
        if saved is None:
            del os.environ["UDUNITS2_XML_PATH"]
        else:
            os.environ["UDUNITS2_XML_PATH"] = saved


def _cfchecker(path: Path, folder: Path) -> tuple[list[str], list[str]]:
    """(errors, warnings) of cfchecker, global and per variable (``name: message``)."""
    try:
        import compliance_checker

        _import_cfunits()
        from cfchecker.cfchecks import CFChecker
    except ImportError as exc:
        pytest.fail(f"cfchecker is not importable ({exc}): pip install -e '.[test]'")
    names = Path(compliance_checker.__file__).parent / "data" / "cf-standard-name-table.xml"
    area, region = _area_and_region_tables(folder)
    checker = CFChecker(
        cfStandardNamesXML=str(names),
        cfAreaTypesXML=str(area),
        cfRegionNamesXML=str(region),
        silent=True,
    )
    results = checker.checker(str(path))
    errors = [f"global: {m}" for m in results["global"]["FATAL"] + results["global"]["ERROR"]]
    warnings = [f"global: {m}" for m in results["global"]["WARN"]]
    for name, res in results["variables"].items():
        errors += [f"{name}: {m}" for m in res["FATAL"] + res["ERROR"]]
        warnings += [f"{name}: {m}" for m in res["WARN"]]
    return errors, warnings


@pytest.mark.parametrize("which", KINDS)
def test_compliance_checker_cf_1_10_passes_every_check(files, which, tmp_path):
    passed, exceptions, report = _compliance(files[which], tmp_path / which)
    problems = [p for p in report["all_priorities"] if p["value"][0] != p["value"][1]]
    assert (passed, exceptions) == (True, False), problems
    assert (report["high_count"], report["medium_count"], report["low_count"]) == (0, 0, 0)
    assert report["scored_points"] == report["possible_points"] > 150


@pytest.mark.parametrize("which", KINDS)
def test_cfchecker_finds_no_error_and_no_warning(files, which, tmp_path):
    errors, warnings = _cfchecker(files[which], tmp_path)
    assert errors == [f"global: {CFCHECKER_UNKNOWN_VERSION}"]
    assert warnings == []


def test_the_checkers_catch_the_old_string_side(files, tmp_path):
    """The tests above can fail: the layout before issue 15 (``side`` holding the words, text
    as netCDF strings, no history) crashes compliance-checker's monotonicity test and gives
    cfchecker errors."""
    old = _old_layout(files["grid"], tmp_path / "old.nc")
    passed, exceptions, report = _compliance(old, tmp_path / "old")
    assert exceptions is True and passed is False
    with pytest.raises(TypeError, match="unsupported operand"):  # cfchecker's crash
        _cfchecker(old, tmp_path)


def test_the_checkers_catch_the_old_trials_and_indices_layouts(files, tmp_path):
    """The tests above can fail on the trials and indices files too: the trials file as
    before issue 24 (``message`` a netCDF string, no units on ``trial``, no history) gives
    cfchecker an error and warnings and compliance-checker a finding; the indices with their
    words as string coordinates crash compliance-checker's monotonicity test."""
    from groovewear.sweeps.stores import with_labels

    with xr.open_dataset(files["trials"]) as ds:
        trials = ds.load()
    del trials.attrs["history"]
    del trials["trial"].attrs["units"]
    trials["message"].encoding = {}
    trials.to_netcdf(tmp_path / "old-trials.nc", encoding={"message": {"dtype": str}})
    errors, warnings = _cfchecker(tmp_path / "old-trials.nc", tmp_path)
    assert any(e.startswith("message: (2.2): Invalid variable type") for e in errors), errors
    assert "trial: (3.1): units attribute should be present" in warnings
    passed, _, report = _compliance(tmp_path / "old-trials.nc", tmp_path / "old-trials")
    assert passed is False and report["medium_count"] == 1  # the history
    with xr.open_dataset(files["indices"]) as ds:
        words = with_labels(ds.load())
    assert words["input"].values.tolist() == ["speed_rpm", "span_deg"]
    for name in words.variables:
        words[name].encoding = {}
    words.to_netcdf(tmp_path / "old-indices.nc")
    _, exceptions, _ = _compliance(tmp_path / "old-indices.nc", tmp_path / "old-indices")
    assert exceptions is True


def test_the_trials_and_indices_files_have_a_history_and_read_back(files):
    with xr.open_dataset(files["trials"]) as ds:
        (line,) = ds.attrs["history"].split("\n")
        assert HISTORY_LINE.match(line)
        assert ds["message"].dtype == object and ds["trial"].attrs["units"] == "1"
        assert ds["best_trial"].attrs["units"] == ds["condition"].attrs["units"] == "1"
    with xr.open_dataset(files["indices"]) as ds:
        (line,) = ds.attrs["history"].split("\n")
        assert HISTORY_LINE.match(line).group(1) == "groovewear sensitivity salt.nc --netcdf ..."
        assert ds["input"].values.tolist() == [0, 1]
        assert ds["input_label"].values.tolist() == ["speed_rpm", "span_deg"]
        assert ds["output_label"].values.tolist() == ["wear_mass_mg", "wear_mass_impact_mg"]
        assert ds["input_low"].attrs["long_name"].startswith("lower bound")
        assert ds["input_low"].values.tolist() == [3000.0, 12.0]


def _old_layout(path: Path, out: Path) -> Path:
    """A file as groovewear 0.2.0 wrote it: ``side`` a string coordinate, ``message`` a netCDF
    string variable, no ``history``."""
    with xr.open_dataset(path) as ds:
        old = ds.load()
    old = old.drop_vars("side_label").assign_coords(
        side=(
            "side",
            np.array(["loaded", "other"], dtype=object),
            {"long_name": "groove side edge"},
        )
    )
    del old.attrs["history"]
    encoding = {name: {"_FillValue": None} for name in old.coords}
    encoding["message"] = {"dtype": str}
    old.to_netcdf(out, encoding=encoding)
    return out


def test_side_is_an_index_with_labels_and_query_selects_by_label(files):
    with xr.open_dataset(files["grid"]) as plain:  # plain xarray: the CF layout
        assert plain["side"].values.tolist() == [0, 1]
        assert plain["side"].attrs == {
            "units": "1",
            "long_name": "groove side edge (index of side_label)",
        }
        assert plain["side_label"].values.tolist() == ["loaded", "other"]
        assert plain["side_label"].attrs == {"long_name": "groove side edge"}
        other = plain["edge_force_N"].isel(side=1).values
    with open_results(files["grid"]) as ds:  # groovewear: the words are the coordinate
        assert ds["side"].values.tolist() == ["loaded", "other"]
        assert "side_label" not in ds.variables
        picked, notes = select(ds, {"side": "other"})
        assert notes == []
        np.testing.assert_array_equal(picked["edge_force_N"].values, other)


def test_a_file_of_an_older_groovewear_with_string_side_still_queries(files, tmp_path):
    old = _old_layout(files["grid"], tmp_path / "old.nc")
    with open_results(old) as before, open_results(files["grid"]) as now:
        assert before["side"].values.tolist() == ["loaded", "other"]
        xr.testing.assert_equal(before["edge_force_N"], now["edge_force_N"])
        assert select(before, {"side": "loaded"})[0]["edge_force_N"].shape == (3, 2)
    # the command in this process (its output, not its process, is under test)
    result = run_cli_here("query", str(old), "--sel", "side=other", "--var", "edge_force_N")
    assert result.returncode == 0, result.stderr
    grid = str(files["grid"])
    fresh = run_cli_here("query", grid, "--sel", "side=other", "--var", "edge_force_N")
    assert fresh.returncode == 0, fresh.stderr
    assert result.stdout == fresh.stdout and "edge_force_N" in result.stdout


HISTORY_LINE = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ: (.*)$")


def test_history_is_a_line_of_time_and_command(files):
    with xr.open_dataset(files["sampled"]) as ds:
        lines = ds.attrs["history"].split("\n")
    assert [HISTORY_LINE.match(line).group(1) for line in lines] == ["groovewear sweep sampled.nc"]


def test_a_resume_appends_its_line_and_equals_an_uninterrupted_run(
    tmp_path, write_config, dask_client
):
    """The command line goes into history; a resume appends its own, and the resumed file is
    the uninterrupted one but for created and history (the uninterrupted one written in this
    process, on the session's cluster; the resume is the real command, whose line is
    recorded)."""
    config = write_config(GRID.replace("[model]", "[execution]\nbatch_size = 2\n[model]"))
    whole, cut = tmp_path / "whole.nc", tmp_path / "cut.nc"
    address = dask_client.scheduler.address
    run = run_cli_here("sweep", str(config), "--output", str(whole), "--scheduler", address)
    assert run.returncode == 0, run.stderr
    _interrupted_parts(config, cut, cut.with_name(cut.name + ".parts"))
    resumed = run_cli("sweep", str(config), "--output", str(cut), "--resume", "--workers", "1")
    assert resumed.returncode == 0, resumed.stderr
    assert "(2 reused)" in resumed.stdout
    with xr.open_dataset(cut) as ds:
        lines = ds.attrs["history"].split("\n")
    commands = [HISTORY_LINE.match(line).group(1) for line in lines]
    assert commands == [
        f"groovewear sweep {config} --output {cut} --workers 1 (interrupted)",
        f"groovewear sweep {config} --output {cut} --resume --workers 1",
    ]
    assert_datasets_equal(whole, cut)


def _interrupted_parts(config: Path, out: Path, parts: Path) -> None:
    """The parts folder of a run of ``config`` to ``out`` stopped after 2 batches of 2 points:
    the sweep's own parts writer, in process, with the last batch left out."""
    from groovewear.sweeps import engine
    from groovewear.sweeps.parts import add_history, start_parts

    plan = plan_sweep(tomllib.loads(config.read_text()), str(config))
    start_parts(
        parts,
        {
            "config_sha256": plan.sha256,
            "n_points": plan.sweep.n_points,
            "batch_size": 2,
            "n_batches": -(-plan.sweep.n_points // 2),
            "fidelity": plan.evaluator.name,
        },
    )
    add_history(
        parts,
        engine.history_line(f"groovewear sweep {config} --output {out} --workers 1 (interrupted)"),
    )
    for batch in (0, 1):
        lo, hi = 2 * batch, 2 * batch + 2
        arrays = engine.run_sweep_batch(
            plan.evaluator.evaluate_batch, *engine.batch_of(plan.sweep, lo, hi), plan.layout
        )
        # stamped as the engine stamps it (a resume recomputes a part without a stamp)
        stamp = engine.PartStamp(plan.sha256, engine.points_sha256(plan.sweep, lo, hi))
        part = engine.write_part(parts, batch, lo, arrays, plan.layout, stamp)
        engine.append_record(parts, part)
