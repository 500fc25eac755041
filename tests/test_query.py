"""Query of results datasets: the Python API and ``groovewear query`` against plain xarray."""

from __future__ import annotations

import csv
import io
import json
import math
import sys
from pathlib import Path

import dask
import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_query_data import FAILED, GRID, standin_dataset, write_standin_dataset  # noqa: E402

from groovewear.model.parameters import Params  # noqa: E402
from groovewear.model.standin import standin_wear_mg  # noqa: E402
from groovewear.sweeps.cli import main  # noqa: E402
from groovewear.sweeps.errors import DatasetError  # noqa: E402
from groovewear.sweeps.query import (  # noqa: E402
    argmin,
    default_variables,
    open_many,
    open_results,
    select,
)

WIDTH_MM = Params().groove.width * 1e3
EDGE_MM = Params().groove.edge_radius * 1e3


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("query") / "grid.nc"
    return write_standin_dataset(path, axes=GRID, failed=FAILED)


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["query", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def bad_input(capsys, *argv: str) -> str:
    """Run the command, check exit 2 and one line on stderr, return that line."""
    code, out, err = run_cli(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    return err.strip()


# --------------------------------------------------------------------------------------------
# open


def test_open_results_is_lazy_and_checked(grid_file, opened):
    ds = opened(grid_file)
    assert not ds["wear_mass_mg"].variable._in_memory  # read only when used
    assert float(ds["wear_mass_mg"].sel(speed_rpm=4000, radial_load_N=1000, span_deg=32)) == (
        standin_wear_mg(4000, 1000, 32, WIDTH_MM, EDGE_MM)
    )


def test_refuses_files_that_are_not_groovewear_datasets(tmp_path, capsys):
    plain = tmp_path / "plain.nc"
    xr.Dataset({"x": ("t", [1.0, 2.0])}).to_netcdf(plain)
    with pytest.raises(DatasetError, match=r"plain.nc: not a groovewear dataset \(no global"):
        open_results(plain)
    no_status = tmp_path / "nostatus.nc"
    standin_dataset({"speed_rpm": [3000.0]}).drop_vars("status").to_netcdf(no_status)
    with pytest.raises(DatasetError, match=r"nostatus.nc: not a groovewear dataset \(no 'status"):
        open_results(no_status)
    text = tmp_path / "notes.nc"
    text.write_text("not netcdf\n")
    with pytest.raises(DatasetError, match=r"notes.nc: not a readable netCDF file"):
        open_results(text)
    with pytest.raises(DatasetError, match=r"missing.nc: no such file"):
        open_results(tmp_path / "missing.nc")
    line = bad_input(capsys, str(plain))
    assert line.startswith("groovewear query: ") and "plain.nc: not a groovewear dataset" in line


# --------------------------------------------------------------------------------------------
# select


def test_select_exact_nearest_and_strings(grid_file, opened):
    ds = opened(grid_file)
    exact, notes = select(ds, {"speed_rpm": "5000", "span_deg": 28})
    assert notes == []
    xr.testing.assert_identical(exact, ds.sel(speed_rpm=5000.0, span_deg=28.0))
    near, notes = select(ds, {"span_deg": "24.3", "radial_load_N": 1900})
    assert notes == [
        "note: span_deg=24.3 -> nearest 24",
        "note: radial_load_N=1900 -> nearest 2000",
    ]
    xr.testing.assert_identical(near, ds.sel(span_deg=24.0, radial_load_N=2000.0))
    # beyond an end: within the last spacing (4 deg) is nearest, farther is out of range
    assert select(ds, {"span_deg": 39.5})[1] == ["note: span_deg=39.5 -> nearest 36"]
    with pytest.raises(
        DatasetError,
        match=r"span_deg=40.5: out of range; span_deg ranges 12 to 36 degree \(7 values\)",
    ):
        select(ds, {"span_deg": 40.5})
    side, notes = select(ds, {"side": "other"})
    assert notes == [] and side["edge_force_N"].dims == ("speed_rpm", "radial_load_N", "span_deg")
    with pytest.raises(DatasetError, match=r"side=left: unknown value; valid: loaded, other"):
        select(ds, {"side": "left"})
    with pytest.raises(
        DatasetError,
        match=r"--sel load: unknown dimension; valid: speed_rpm, radial_load_N, span_deg, layer, side, end$",
    ):
        select(ds, {"load": 1})
    with pytest.raises(DatasetError, match=r"--sel span_deg=wide: not a number"):
        select(ds, {"span_deg": "wide"})


def test_select_on_a_sampled_parameter():
    ds = standin_dataset(GRID).stack(sample=("speed_rpm", "radial_load_N", "span_deg"))
    ds = ds.reset_index("sample")
    ds = ds.drop_vars([c for c in ("sample",) if c in ds.coords])
    picked, notes = select(ds, {"span_deg": 20, "radial_load_N": 2000})
    assert notes == [] and picked.sizes["sample"] == 4
    np.testing.assert_array_equal(picked["speed_rpm"], GRID["speed_rpm"])
    with pytest.raises(
        DatasetError, match=r"span_deg=21: no point has this value; span_deg ranges 12 to 36"
    ):
        select(ds, {"span_deg": 21})
    few = ds.isel(sample=[0, 1, 2, 3, 4, 5, 6, 55])  # 3000 rpm, 1000 N, every span; one more
    with pytest.raises(DatasetError, match=r"--sel span_deg=20, speed_rpm=6000: no point has all"):
        select(few, {"span_deg": 20, "speed_rpm": 6000})
    assert select(few, {"sample": 2, "span_deg": 20})[0]["wear_mass_mg"].values.tolist() == [0.1875]
    with pytest.raises(DatasetError, match=r"--sel span_deg=20: no point has all these values"):
        select(few, {"sample": 3, "span_deg": 20})
    with pytest.raises(
        DatasetError, match=r"--sel sample=8: out of range; sample is an index 0 to 7"
    ):
        select(few, {"sample": 8})
    best = argmin(ds, "wear_mass_mg", "sample")
    assert float(best["span_deg_at_min"]) == 20.0  # the parameters travel with the sample index
    assert (
        float(best["speed_rpm_at_min"]) == 3000.0 and float(best["radial_load_N_at_min"]) == 1000.0
    )
    assert int(best["sample_at_min"]) == int(np.argmin(ds["wear_mass_mg"].values))


# --------------------------------------------------------------------------------------------
# argmin


def argmin_by_loops(path: Path, var: str, over: str) -> dict[tuple[float, ...], tuple]:
    """The same query with plain xarray and Python loops: combination -> (value, minimum, left out)."""
    ds = xr.load_dataset(path)
    others = [d for d in ds["status"].dims if d != over]
    out = {}
    for combo in np.ndindex(*(ds.sizes[d] for d in others)):
        point = ds.isel(dict(zip(others, combo, strict=True)))
        best, value, left_out = math.inf, math.nan, 0
        for i in range(point.sizes[over]):
            if int(point["status"][i]) != 0:
                left_out += 1
                continue
            v = float(point[var][i])
            if v < best:
                best, value = v, float(point[over][i])
        key = tuple(float(point[d]) for d in others)
        out[key] = (value, best if value == value else math.nan, left_out)
    return out


def test_argmin_equals_the_loop_computation(grid_file, opened):
    ds = opened(grid_file)
    result = argmin(ds, "wear_mass_mg", "span_deg")
    expected = argmin_by_loops(grid_file, "wear_mass_mg", "span_deg")
    for (speed, load), (value, minimum, left_out) in expected.items():
        row = result.sel(speed_rpm=speed, radial_load_N=load)
        assert float(row["span_deg_at_min"]) == value
        assert float(row["wear_mass_mg_min"]) == minimum
        assert int(row["excluded"]) == left_out
    # the stand-in's optimum is 20 deg; where 20 and 24 failed, 16 beats 28
    assert float(result["span_deg_at_min"].sel(speed_rpm=6000, radial_load_N=2000)) == 16.0
    assert float(result["wear_mass_mg_min"].sel(speed_rpm=6000, radial_load_N=2000)) == (
        standin_wear_mg(6000, 2000, 16, WIDTH_MM, EDGE_MM)
    )
    assert result.attrs["excluded_total"] == 3
    assert result["span_deg_at_min"].attrs["units"] == "degree"


def test_argmin_without_any_ok_point_gives_nan(tmp_path, opened):
    failed = tuple({"speed_rpm": 3000.0, "span_deg": s} for s in (12.0, 20.0, 28.0))
    path = write_standin_dataset(
        tmp_path / "f.nc",
        axes={"speed_rpm": [3000.0, 6000.0], "span_deg": [12.0, 20.0, 28.0]},
        failed=failed,
    )
    result = argmin(opened(path), "wear_mass_mg", "span_deg", report=["groove_drop_um"])
    assert math.isnan(float(result["span_deg_at_min"].sel(speed_rpm=3000)))
    assert math.isnan(float(result["wear_mass_mg_min"].sel(speed_rpm=3000)))
    assert math.isnan(float(result["groove_drop_um_at_min"].sel(speed_rpm=3000)))
    assert result["excluded"].values.tolist() == [3, 0]
    assert float(result["span_deg_at_min"].sel(speed_rpm=6000)) == 20.0


def test_argmin_errors(grid_file, opened):
    ds = opened(grid_file)
    with pytest.raises(
        DatasetError, match=r"--argmin wear: unknown variable; valid: wear_mass_mg, "
    ):
        argmin(ds, "wear", "span_deg")
    with pytest.raises(
        DatasetError,
        match=r"--over layer: not a dimension of wear_mass_mg; valid: speed_rpm, radial_load_N, span_deg$",
    ):
        argmin(ds, "wear_mass_mg", "layer")


# --------------------------------------------------------------------------------------------
# open_many


def _rewrite(path: Path) -> None:
    """Open ``path`` for writing: HDF5 refuses (PermissionError) while this process still
    holds the file open for reading."""
    import netCDF4

    netCDF4.Dataset(path, "w").close()


def test_closing_a_dataset_lets_go_of_its_file(tmp_path):
    """``with open_results(...)`` / ``open_many`` close the file (a notebook that overwrites a
    results file it has read); before the fix the relabelled dataset had no closer and the
    file stayed open until the garbage collector came by, on any thread."""

    def write(name: str, speed: float) -> Path:
        # the layout groovewear writes: ``side`` an index with its words in ``side_label``
        ds = standin_dataset(axes=dict(GRID, speed_rpm=[speed]))
        ds = ds.assign_coords(side=[0, 1], side_label=("side", ["loaded", "other"]))
        ds.to_netcdf(tmp_path / name)
        return tmp_path / name

    low, high = write("low.nc", 3000.0), write("high.nc", 6000.0)
    held = open_results(low)
    with pytest.raises(PermissionError):  # the check itself: an open file is refused
        _rewrite(low)
    held.close()
    _rewrite(low)
    for chunks in (None, {}):
        write("low.nc", 3000.0)
        # computed here: a Dask client left as the default scheduler by another test would
        # read the file in its workers, whose own handles this test does not see
        with open_results(low, chunks=chunks) as ds, dask.config.set(scheduler="synchronous"):
            assert ds["side"].values.tolist() == ["loaded", "other"]  # relabelled
            assert "side_label" not in ds.variables
            float(ds["wear_mass_mg"].sum())
        _rewrite(low)
    write("low.nc", 3000.0)
    with open_many([low, high]) as both:
        assert both["speed_rpm"].values.tolist() == [3000.0, 6000.0]
    _rewrite(low)
    _rewrite(high)


def test_two_sweeps_over_disjoint_speeds_combine(tmp_path):
    low = dict(GRID, speed_rpm=[3000.0, 4000.0])
    high = dict(GRID, speed_rpm=[5000.0, 6000.0])
    a = write_standin_dataset(tmp_path / "low.nc", axes=low, config_sha256="a" * 64)
    b = write_standin_dataset(tmp_path / "high.nc", axes=high, config_sha256="b" * 64)
    whole = standin_dataset(GRID)
    with open_many([b, a]) as combined:
        assert combined["speed_rpm"].values.tolist() == GRID["speed_rpm"]
        for name in ("wear_mass_mg", "max_force_per_layer_N", "edge_force_N", "status"):
            np.testing.assert_array_equal(combined[name].values, whole[name].values)
        assert combined.attrs["source_config_sha256"] == ["b" * 64, "a" * 64]
        assert "config_sha256" not in combined.attrs  # they differ: kept per source only
        assert combined.attrs["source_files"] == [str(b), str(a)]
    overlap = write_standin_dataset(
        tmp_path / "mid.nc", axes=dict(GRID, speed_rpm=[4000.0, 5000.0])
    )
    with pytest.raises(DatasetError, match=r"the files overlap in speed_rpm \(at speed_rpm=4000\)"):
        open_many([a, overlap])


def test_query_several_files_on_the_command_line(tmp_path, capsys):
    a = write_standin_dataset(tmp_path / "low.nc", axes=dict(GRID, speed_rpm=[3000.0]))
    b = write_standin_dataset(tmp_path / "high.nc", axes=dict(GRID, speed_rpm=[6000.0]))
    code, out, err = run_cli(
        capsys,
        str(a),
        str(b),
        *"--sel radial_load_N=2000 --argmin wear_mass_mg --over span_deg --format csv".split(),
    )
    assert code == 0 and err == ""
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [float(r["speed_rpm"]) for r in rows] == [3000.0, 6000.0]
    assert [float(r["span_deg_at_min"]) for r in rows] == [20.0, 20.0]


# --------------------------------------------------------------------------------------------
# the command


def test_csv_reads_back_to_the_file_values(grid_file, capsys, opened):
    code, out, err = run_cli(capsys, str(grid_file), "--sel", "speed_rpm=5000", "--format", "csv")
    assert code == 0 and err == ""
    rows = list(csv.DictReader(io.StringIO(out)))
    ds = xr.load_dataset(grid_file).sel(speed_rpm=5000.0)
    assert len(rows) == ds.sizes["radial_load_N"] * ds.sizes["span_deg"]
    assert list(rows[0])[:3] == ["speed_rpm", "radial_load_N", "span_deg"]
    names = default_variables(opened(grid_file))
    assert list(rows[0])[3:] == names and "shed_per_layer" not in names
    for row in rows:
        point = ds.sel(radial_load_N=float(row["radial_load_N"]), span_deg=float(row["span_deg"]))
        assert float(row["speed_rpm"]) == 5000.0
        for name in names[:-1]:
            want = float(point[name])  # exact round trip (NaN: an output the stand-in lacks)
            assert float(row[name]) == want or (math.isnan(want) and row[name] in ("", "nan")), name
        assert row["status"] == "ok"


def test_table_has_units_and_notes_go_to_stderr(grid_file, capsys):
    code, out, err = run_cli(
        capsys,
        str(grid_file),
        *"--sel speed_rpm=6000 --sel span_deg=24.3 --var wear_mass_mg --var status".split(),
    )
    assert code == 0 and err == "note: span_deg=24.3 -> nearest 24\n"
    lines = out.splitlines()
    assert lines[0].split() == [
        "speed_rpm",
        "[rpm]",
        "radial_load_N",
        "[N]",
        "span_deg",
        "[degree]",
        "wear_mass_mg",
        "[mg]",
        "status",
    ]
    assert lines[1].split() == [
        "6000",
        "1000",
        "24",
        f"{standin_wear_mg(6000, 1000, 24, WIDTH_MM, EDGE_MM):.6g}",
        "ok",
    ]
    assert lines[2].split() == ["6000", "2000", "24", "nan", "error"]
    assert len({len(line) for line in lines}) == 1  # aligned


def test_argmin_json_equals_the_api(grid_file, capsys, opened):
    code, out, err = run_cli(
        capsys,
        str(grid_file),
        *"--argmin wear_mass_mg --over span_deg --var groove_drop_um --format json".split(),
    )
    assert code == 0 and err == "note: 3 points not ok were left out\n"
    doc = json.loads(out)
    assert doc["units"]["span_deg_at_min"] == "degree" and doc["units"]["wear_mass_mg_min"] == "mg"
    expected = argmin(opened(grid_file), "wear_mass_mg", "span_deg", report=["groove_drop_um"])
    assert len(doc["rows"]) == 8
    for row in doc["rows"]:
        point = expected.sel(speed_rpm=row["speed_rpm"], radial_load_N=row["radial_load_N"])
        assert row["span_deg_at_min"] == float(point["span_deg_at_min"])
        assert row["wear_mass_mg_min"] == float(point["wear_mass_mg_min"])
        assert row["groove_drop_um_at_min"] == float(point["groove_drop_um_at_min"])
        assert row["excluded"] == int(point["excluded"])


def test_per_layer_variable_gives_one_row_per_layer(grid_file, capsys):
    code, out, _ = run_cli(
        capsys,
        str(grid_file),
        *"--sel speed_rpm=4000 --sel radial_load_N=2000 --sel span_deg=20".split(),
        *"--var max_force_per_layer_N --format csv".split(),
    )
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [int(r["layer"]) for r in rows] == [1, 2, 3, 4]
    assert [float(r["max_force_per_layer_N"]) for r in rows] == [
        2000 / 100 / k for k in (1, 2, 3, 4)
    ]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--sel", "load=1"],
            r"--sel load: unknown dimension; valid: speed_rpm, radial_load_N, span_deg, layer, side, end$",
        ),
        (
            ["--sel", "speed_rpm=9000"],
            r"--sel speed_rpm=9000: out of range; speed_rpm ranges 3000 to 6000 rpm \(4 values\)$",
        ),
        (["--sel", "speed_rpm"], r"--sel speed_rpm: expected DIM=VALUE"),
        (
            ["--sel", "span_deg=20", "--sel", "span_deg=24"],
            r"--sel span_deg: given twice \(20 and 24\)",
        ),
        (
            ["--var", "wear"],
            r"--var wear: unknown variable; valid: wear_mass_mg, wear_mass_raceway_mg,",
        ),
        (["--argmin", "wear_mass_mg"], r"--argmin VAR and --over DIM go together"),
        (
            ["--argmin", "wear_mass_mg", "--over", "span"],
            r"--over span: unknown dimension; valid: speed_rpm,",
        ),
        (
            ["--sel", "span_deg=20", "--argmin", "wear_mass_mg", "--over", "span_deg"],
            r"--over span_deg: already fixed by --sel",
        ),
        (
            ["--var", "shed_per_layer", "--var", "edge_force_N"],
            r"different extra dimensions cannot share a table \(shed_per_layer over layer; edge_force_N over side\)",
        ),
    ],
    ids=[
        "dim",
        "range",
        "syntax",
        "twice",
        "var",
        "over-missing",
        "over-unknown",
        "over-fixed",
        "extra-dims",
    ],
)
def test_bad_input_exits_2_with_one_line(grid_file, capsys, argv, message):
    line = bad_input(capsys, str(grid_file), *argv)
    assert line.startswith("groovewear query: ")
    assert __import__("re").search(message, line), line


def test_bad_format_is_refused_by_the_parser(grid_file, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["query", str(grid_file), "--format", "xml"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'xml'" in capsys.readouterr().err


def sampled(axes: dict[str, list[float]], sha: str) -> xr.Dataset:
    """A results dataset of sampled points (``sample`` numbered 0..n-1, parameters along it)."""
    ds = standin_dataset(axes, config_sha256=sha).stack(sample=tuple(axes)).reset_index("sample")
    ds = ds.drop_vars([c for c in ("sample",) if c in ds.coords])
    return ds.assign_coords(sample=("sample", np.arange(ds.sizes["sample"])))


def test_sampled_files_are_appended_and_renumbered(tmp_path, capsys):
    a = tmp_path / "a.nc"
    b = tmp_path / "b.nc"
    sampled(dict(GRID, speed_rpm=[3000.0]), "a" * 64).to_netcdf(a)
    sampled(dict(GRID, speed_rpm=[6000.0], radial_load_N=[2000.0]), "b" * 64).to_netcdf(b)
    with open_many([a, b]) as ds:
        assert ds["sample"].values.tolist() == list(range(14 + 7))
        assert ds["source_index"].values.tolist() == [0] * 14 + [1] * 7
        assert ds["speed_rpm"].values.tolist() == [3000.0] * 14 + [6000.0] * 7
        expected = [
            standin_wear_mg(s, f, t, WIDTH_MM, EDGE_MM)
            for s, f, t in zip(
                ds["speed_rpm"].values,
                ds["radial_load_N"].values,
                ds["span_deg"].values,
                strict=True,
            )
        ]
        np.testing.assert_allclose(ds["wear_mass_mg"].values, expected, rtol=1e-15)
    code, out, err = run_cli(
        capsys, str(a), str(b), *"--sel speed_rpm=6000 --var wear_mass_mg --format csv".split()
    )
    assert code == 0
    assert (
        err
        == "note: the 2 files were computed with 2 different configs (attribute source_config_sha256)\n"
    )
    rows = list(csv.DictReader(io.StringIO(out)))
    assert [int(r["sample"]) for r in rows] == list(range(14, 21))
    assert [float(r["span_deg"]) for r in rows] == GRID["span_deg"]
    assert [int(r["source_index"]) for r in rows] == [1] * 7


def test_combining_files_that_do_not_tile(tmp_path, capsys):
    a = write_standin_dataset(tmp_path / "a.nc", axes=dict(GRID, speed_rpm=[3000.0]))
    b = write_standin_dataset(
        tmp_path / "b.nc", axes=dict(GRID, speed_rpm=[6000.0], radial_load_N=[1000.0])
    )
    code, out, err = run_cli(
        capsys, str(a), str(b), "--sel", "span_deg=20", "--var", "wear_mass_mg", "--var", "status"
    )
    assert code == 0 and err == ""
    rows = [line.split() for line in out.splitlines()[1:]]
    assert rows[3] == ["6000", "2000", "20", "nan", "missing"]  # in neither file
    assert rows[2][:3] == ["6000", "1000", "20"] and rows[2][4] == "ok"
    with open_many([a, b]) as both:
        result = argmin(both, "wear_mass_mg", "span_deg")
        assert math.isnan(float(result["span_deg_at_min"].sel(speed_rpm=6000, radial_load_N=2000)))
        assert int(result["excluded"].sel(speed_rpm=6000, radial_load_N=2000)) == 7
    c = write_standin_dataset(tmp_path / "c.nc", axes={"speed_rpm": [5000.0]})
    line = bad_input(capsys, str(a), str(c))
    assert line == (
        "groovewear query: cannot combine files with different sweep axes (a.nc: speed_rpm, "
        "radial_load_N, span_deg; c.nc: speed_rpm); combine sweeps over the same axes"
    )


def test_non_finite_selection_is_refused(grid_file):
    with open_results(grid_file) as ds:
        with pytest.raises(DatasetError, match=r"--sel span_deg=nan: not a finite number"):
            select(ds, {"span_deg": "nan"})


def test_more_bad_input(tmp_path, grid_file, opened):
    with pytest.raises(DatasetError, match=r"^no results file given$"):
        open_many([])
    same = write_standin_dataset(tmp_path / "same.nc", axes=GRID)
    with pytest.raises(
        DatasetError, match=r"same.nc, .*grid.nc: cannot combine along the coordinates \("
    ):
        open_many([same, grid_file])  # the same grid twice: nothing to concatenate along
    ds = opened(grid_file)
    with pytest.raises(DatasetError, match=r"--argmin message: not a numeric variable"):
        argmin(ds, "message", "span_deg")
    few = ds.drop_vars("span_deg")  # a dimension without coordinate takes an index
    with pytest.raises(DatasetError, match=r"--sel span_deg=2.5: not an integer index"):
        select(few, {"span_deg": "2.5"})
    assert (
        float(
            select(few, {"span_deg": 2, "speed_rpm": 3000, "radial_load_N": 1000})[0][
                "wear_mass_mg"
            ]
        )
        == 0.1875
    )
