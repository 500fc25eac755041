"""Plots: line plots and heat maps of results datasets, and the one-point figure of evaluate."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from helpers import plot_cli  # noqa: E402
from test_query_data import FAILED, GRID, standin_dataset, write_standin_dataset  # noqa: E402

from groovewear.model.outputs import PSI_DEG, WearResult  # noqa: E402
from groovewear.model.parameters import Numerics, Params  # noqa: E402
from groovewear.model.standin import evaluate_standin  # noqa: E402
from groovewear.sweeps.cli import main  # noqa: E402
from groovewear.sweeps.errors import PlotError  # noqa: E402
from groovewear.sweeps.plot import plot_heatmap, plot_line, plot_point  # noqa: E402


@pytest.fixture(scope="module")
def grid_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("plot") / "grid.nc"
    return write_standin_dataset(path, axes=GRID, failed=FAILED)


def decoded(path: Path, width: int, height: int) -> np.ndarray:
    """Read a PNG back; check its size and that it is not blank."""
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (height, width)
    assert image[..., :3].std() > 0.05
    return image


def test_line_plot_draws_the_dataset_values(grid_file, tmp_path, opened):
    ds = opened(grid_file)
    out = tmp_path / "line.png"
    summary = plot_line(
        ds, "speed_rpm", "wear_mass_mg", out, hue="span_deg", sel={"radial_load_N": 2000}
    )
    decoded(out, 770, 495)
    assert summary.xlabel == "inner ring speed [rpm]"
    assert summary.ylabel == "wear mass (shed particles times particle mass) [mg]"
    assert summary.title == "standin sweep\nradial_load_N = 2000 N"
    assert summary.lines == 7 and summary.points == 26 and summary.excluded == 2
    assert summary.notes == ("note: 2 points not ok are not drawn",)
    lines = summary.figure.axes[0].lines
    plain = xr.load_dataset(grid_file)
    for i, span in enumerate(GRID["span_deg"]):
        expected = plain["wear_mass_mg"].sel(radial_load_N=2000.0, span_deg=span)
        np.testing.assert_array_equal(lines[i].get_xdata(), GRID["speed_rpm"])
        np.testing.assert_array_equal(lines[i].get_ydata(), expected.values)  # NaN where failed
    assert np.isnan(lines[2].get_ydata()[-1])  # 6000 rpm, 20 deg failed: a gap, not a point


def test_per_layer_and_string_axes(grid_file, tmp_path, opened):
    ds = opened(grid_file)
    layers = plot_line(
        ds,
        "layer",
        "max_force_per_layer_N",
        tmp_path / "layer.png",
        hue="radial_load_N",
        sel={"speed_rpm": 6000, "span_deg": 12},
    )
    decoded(tmp_path / "layer.png", 770, 495)
    np.testing.assert_array_equal(
        layers.figure.axes[0].lines[1].get_ydata(), [2000 / 100 / k for k in (1, 2, 3, 4)]
    )
    sides = plot_line(
        ds,
        "side",
        "edge_force_N",
        tmp_path / "side.png",
        sel={"speed_rpm": 3000, "radial_load_N": 2000, "span_deg": 20},
    )
    decoded(tmp_path / "side.png", 770, 495)
    axis = sides.figure.axes[0]
    assert [t.get_text() for t in axis.get_xticklabels()] == ["loaded", "other"]
    np.testing.assert_array_equal(axis.lines[0].get_ydata(), [0.5, 0.25])


def test_scatter_over_a_sampled_parameter(tmp_path):
    ds = standin_dataset(GRID).stack(sample=("speed_rpm", "radial_load_N", "span_deg"))
    ds = ds.reset_index("sample")
    summary = plot_line(ds, "span_deg", "wear_mass_mg", tmp_path / "s.png", hue="speed_rpm")
    decoded(tmp_path / "s.png", 770, 495)
    assert summary.kind == "scatter" and summary.points == 56
    assert summary.xlabel == "groove span angle [degree]"
    offsets = summary.figure.axes[0].collections[0].get_offsets()
    np.testing.assert_array_equal(offsets[:, 0], ds["span_deg"].values)
    np.testing.assert_array_equal(offsets[:, 1], ds["wear_mass_mg"].values)


def test_heat_map(grid_file, tmp_path, opened):
    ds = opened(grid_file)
    out = tmp_path / "heat.png"
    summary = plot_heatmap(
        ds, "span_deg", "speed_rpm", "wear_mass_mg", out, sel={"radial_load_N": 2000}
    )
    image = decoded(out, 770, 550)
    assert summary.points == 26 and summary.excluded == 2
    assert (
        summary.xlabel == "groove span angle [degree]"
        and summary.ylabel == "inner ring speed [rpm]"
    )
    axis = summary.figure.axes[0]
    mesh = axis.collections[0]
    grid = xr.load_dataset(grid_file)["wear_mass_mg"].sel(radial_load_N=2000.0)
    np.testing.assert_array_equal(mesh.get_array().filled(np.nan).reshape(4, 7), grid.values)
    star = axis.lines[0]  # the smallest ok value: 3000 rpm, 20 deg
    assert (star.get_xdata()[0], star.get_ydata()[0]) == (20.0, 3000.0)
    grey = np.isclose(image[..., :3], matplotlib.colors.to_rgb("lightgrey"), atol=0.01).all(axis=-1)
    assert grey.sum() > 1000  # the two failed cells are drawn grey


def test_plot_point_of_the_standin(tmp_path):
    params = Params(numerics=Numerics(layers=12, profiles=True))
    result = evaluate_standin(params)
    out = tmp_path / "point.png"
    plot_point(result, str(out), params=params)
    decoded(out, 1210, 462)
    plot_point(result, str(tmp_path / "no_params.png"))
    decoded(tmp_path / "no_params.png", 1210, 462)
    without = evaluate_standin(Params(numerics=Numerics(profiles=False)))
    with pytest.raises(
        PlotError, match=r"no load profile; evaluate with profiles on \(\[model\] profiles = true\)"
    ):
        plot_point(without, str(tmp_path / "x.png"))
    failed = WearResult.failed("infeasible", "groove width 7 mm >= ball diameter 6.35 mm", 12, True)
    with pytest.raises(PlotError, match=r"the point is infeasible \(groove width 7 mm"):
        plot_point(failed, str(tmp_path / "x.png"))
    with pytest.raises(
        PlotError, match=r"--out .*x.jpg: the file name must end in .png, .pdf, .svg"
    ):
        plot_point(result, str(tmp_path / "x.jpg"))
    assert result.contact_load_N.shape == PSI_DEG.shape


def test_plot_command_writes_png(grid_file, tmp_path, capsys):
    out = tmp_path / "cli.png"
    code = plot_cli(
        grid_file, "--x span_deg --y wear_mass_mg --hue radial_load_N --sel speed_rpm=5000", out
    )
    captured = capsys.readouterr()
    assert code == 0 and captured.err == ""
    assert (
        captured.out
        == f"wrote {out} (line plot of wear_mass_mg over span_deg, 2 lines by radial_load_N, 14 points)\n"
    )
    decoded(out, 770, 495)
    heat = tmp_path / "cli_heat.png"
    code = plot_cli(
        grid_file, "--x speed_rpm --y radial_load_N --z wear_mass_mg --sel span_deg=23", heat
    )
    captured = capsys.readouterr()
    assert (
        code == 0
        and captured.err == "note: span_deg=23 -> nearest 24\nnote: 1 point not ok is shown grey\n"
    )
    decoded(heat, 770, 550)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            "--x speed_rpm --y wear_mass_mg",
            r"wear_mass_mg: dimensions radial_load_N \(2 values\), span_deg \(7 values\) are not fixed; add --sel radial_load_N=VALUE --sel span_deg=VALUE or plot them with --hue$",
        ),
        (
            "--x speed --y wear_mass_mg",
            r"--x speed: not a dimension of wear_mass_mg; valid: speed_rpm, radial_load_N, span_deg$",
        ),
        ("--x speed_rpm --y wear", r"--y wear: unknown variable; valid: wear_mass_mg,"),
        (
            "--x speed_rpm --y wear_mass_mg --hue layer",
            r"--hue layer: not a dimension of wear_mass_mg; valid: radial_load_N, span_deg$",
        ),
        (
            "--x speed_rpm --y span_deg --z wear_mass_mg --sel radial_load_N=9e9",
            r"--sel radial_load_N=9e\+09: out of range; radial_load_N ranges 1000 to 2000 N",
        ),
        (
            "--x speed_rpm --y speed_rpm --z wear_mass_mg",
            r"--x and --y are both speed_rpm",
        ),
        (
            "--x speed_rpm --y span_deg --z wear_mass_mg --hue radial_load_N",
            r"--hue and --z cannot be combined",
        ),
        (
            "--x speed_rpm --y span_deg --z message",
            r"message: not a numeric variable",
        ),
        (
            "--x speed_rpm --y layer --z wear_mass_mg",
            r"--y layer: not a dimension of wear_mass_mg; valid: speed_rpm, radial_load_N, span_deg$",
        ),
    ],
    ids=["unfixed", "x", "y", "hue", "range", "same-xy", "hue-z", "string-z", "heat-y"],
)
def test_plot_bad_input_exits_2(grid_file, tmp_path, capsys, options, message):
    out = tmp_path / "bad.png"
    code = plot_cli(grid_file, options, out)
    captured = capsys.readouterr()
    assert code == 2 and captured.out == "" and captured.err.count("\n") == 1
    assert captured.err.startswith("groovewear plot: ")
    assert re.search(message, captured.err.strip()), captured.err
    assert not out.exists()


def test_plot_refuses_bad_out_and_foreign_files(grid_file, tmp_path, capsys):
    code = plot_cli(grid_file, "--x speed_rpm --y wear_mass_mg", tmp_path / "no" / "p.png")
    assert code == 2 and re.search(
        r"directory .*no does not exist$", capsys.readouterr().err.strip()
    )
    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"status": ("t", [0])}).to_netcdf(foreign)
    code = main(
        ["plot", str(foreign), "--x", "t", "--y", "status", "--out", str(tmp_path / "f.png")]
    )
    err = capsys.readouterr().err
    assert code == 2 and "foreign.nc: not a groovewear dataset (no global attribute source" in err
