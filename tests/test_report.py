"""``groovewear report`` (sweeps/report.py): one self-contained HTML file from a sweep, a study
(its trials file and its journal) and a sensitivity-indices file. The sections are there, the
numbers in its tables and figures are the datasets' own, the page references no external URL,
and bad inputs are one line, exit 2.

The files are small stand-in runs made once for the module: a 3 x 2 x 3 grid with one failed
point, a 10-trial study, a Saltelli design of 8 base samples over 3 inputs.
"""

from __future__ import annotations

import base64
import html
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from helpers import sampled_sweep, standin_study
from test_query_data import write_standin_dataset

import groovewear
from groovewear.sweeps.cli import main
from groovewear.sweeps.query import open_results
from groovewear.sweeps.report import build_report, report

pytestmark = [
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
    pytest.mark.xdist_group("report"),  # one process builds the module's files once
]

GRID = {
    "speed_rpm": [3000.0, 4500.0, 6000.0],
    "radial_load_N": [1500.0, 2500.0],
    "span_deg": [16.0, 24.0, 32.0],
}
FAILED = ({"speed_rpm": 6000.0, "radial_load_N": 2500.0, "span_deg": 24.0},)


@pytest.fixture(scope="module")
def files(tmp_path_factory, dask_client) -> dict[str, Path]:
    """A grid sweep (one failed point), a study's trials file and journal, and the sensitivity
    indices of a Saltelli sweep."""
    from groovewear.sweeps.engine import plan_sweep, run_sweep
    from groovewear.sweeps.sensitivity import sensitivity, write_indices

    folder = tmp_path_factory.mktemp("report")
    grid = write_standin_dataset(folder / "grid.nc", axes=GRID, failed=FAILED)
    raw = standin_study(
        {"span_deg": (10, 40), "width_mm": (2.5, 3.6)},
        [{"speed_rpm": 4000, "radial_load_N": 2000}, {"speed_rpm": 6000, "radial_load_N": 2500}],
        n_trials=10,
        seed=0,
    )
    study = groovewear.run_optimisation(raw, output=folder / "study.nc", echo=lambda line: None)
    config = {
        "model": {"fidelity": "standin"},
        "sweep": sampled_sweep(
            "saltelli",
            8,
            0,
            "operating",
            speed_rpm=(3000, 6000),
            radial_load_N=(2000, 3000),
        ),
    }
    config["sweep"]["groove"] = {"span_deg": {"start": 10, "stop": 40}}
    salt = folder / "salt.nc"
    run_sweep(plan_sweep(config, "salt.toml"), salt, client=dask_client)
    with open_results(salt) as ds:
        indices = sensitivity(ds, ["wear_mass_mg", "wear_mass_impact_mg"], resamples=50)
    write_indices(indices, folder / "indices.nc")
    return {
        "grid": grid,
        "trials": study.paths["netcdf"],
        "journal": folder / "study.journal",
        "indices": folder / "indices.nc",
    }


@pytest.fixture(scope="module")
def page(files) -> str:
    """The report of all four inputs, with the validation table."""
    return build_report([files["grid"], files["trials"], files["indices"], files["journal"]])


# --------------------------------------------------------------------------------------------
# reading the page back


class _Tables(HTMLParser):
    """Every <table> as (class, rows of cell texts), in page order."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[tuple[str, list[list[str]]]] = []
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append((dict(attrs).get("class", ""), []))
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[-1][1].append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def tables(text: str, cls: str) -> list[list[list[str]]]:
    parser = _Tables()
    parser.feed(text)
    return [rows for c, rows in parser.tables if c == cls]


def figures(text: str) -> dict[str, list[dict]]:
    """Each figure's traces, by its div id, decoded from the Plotly.newPlot calls."""
    decoder = json.JSONDecoder()
    out = {}
    for m in re.finditer(r'Plotly\.newPlot\(\s*"([^"]+)",\s*', text):
        data, _ = decoder.raw_decode(text, m.end())
        out[m.group(1)] = data
    return out


def array(value) -> np.ndarray:
    """A plotly array: a list, or a typed array ``{"dtype", "bdata", "shape"}`` (base64)."""
    if isinstance(value, dict):
        flat = np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"])
        shape = [int(s) for s in str(value.get("shape", flat.size)).split(",")]
        return flat.reshape(shape).astype(float)
    return np.array(value, dtype=float)


def sections(text: str) -> list[str]:
    return [html.unescape(t) for t in re.findall(r"<h2>([^<]*)</h2>", text)]


def number(cell: str) -> float:
    return float(cell) if cell else float("nan")


# --------------------------------------------------------------------------------------------
# the sections and their numbers


def test_the_sections_follow_the_inputs_in_the_order_given(page, files):
    assert sections(page) == [
        "run: grid.nc",
        "sweep grid.nc: wear_mass_mg",
        "run: study.nc",
        "study study.nc",
        "run: indices.nc",
        "sensitivity indices.nc",
        f"run: {files['journal']}",
        "study study.journal",
        "model validation (paper A's tests)",
    ]
    names = set(figures(page))
    assert {"heatmap-wear_mass_mg", "facets-wear_mass_mg", "parcoords"} <= names
    for kind in ("history", "slice", "contour", "importances"):
        assert f"{kind}-wear_mass_mg" in names
    assert {"indices-wear_mass_mg", "indices-wear_mass_impact_mg"} <= names


def test_the_run_block_holds_the_config_its_hash_and_the_status_counts(page, files):
    with xr.open_dataset(files["grid"]) as ds:
        attrs = dict(ds.attrs)
    grid_run = tables(page, "run")[0]
    assert ["input", str(files["grid"])] in grid_run and ["kind", "sweep"] in grid_run
    assert ["config_sha256", attrs["config_sha256"]] in grid_run
    assert ["created", attrs["created"]] in grid_run
    blocks = re.findall(r'<pre class="toml">(.*?)</pre>', page, flags=re.S)
    assert html.unescape(blocks[0]) == attrs["config"]
    with xr.open_dataset(files["trials"]) as trials:
        assert html.unescape(blocks[1]) == trials.attrs["config"]
        counts = [int((trials["status"] == v).sum()) for v in (0, 1, 2)]
    # the grid: 18 points, one failed (status error); the study's statuses as in its file
    found = re.findall(r'data-status="(\w+)">(\d+) ', page)
    assert found[:3] == [("ok", "17"), ("infeasible", "0"), ("error", "1")]
    assert found[3:6] == [
        ("ok", str(counts[0])),
        ("infeasible", str(counts[1])),
        ("error", str(counts[2])),
    ]
    assert "groovewear 0.2.0" in page or f"groovewear {groovewear.__version__}" in page


def test_the_heat_map_is_the_output_with_the_failed_point_left_out(page, files):
    heat = figures(page)["heatmap-wear_mass_mg"]
    plain = xr.load_dataset(files["grid"])
    assert len(heat) == 3  # one per speed, the slider's steps
    for trace, speed in zip(heat, GRID["speed_rpm"], strict=True):
        expected = plain["wear_mass_mg"].where(plain["status"] == 0).sel(speed_rpm=speed)
        np.testing.assert_array_equal(array(trace["x"]), GRID["span_deg"])
        np.testing.assert_array_equal(array(trace["y"]), GRID["radial_load_N"])
        np.testing.assert_array_equal(
            array(trace["z"]), expected.transpose("radial_load_N", "span_deg").values
        )
    assert np.isnan(array(heat[2]["z"])[1, 1])  # 6000 rpm, 2500 N, 24 deg failed


def test_the_argmin_table_is_groovewears_argmin(page, files):
    (rows,) = tables(page, "argmin")
    with open_results(files["grid"]) as ds:
        best = groovewear.argmin(ds.load(), "wear_mass_mg", over="span_deg")
    assert rows[0] == [
        "speed_rpm [rpm]",
        "radial_load_N [N]",
        "span_deg [degree] at min",
        "wear_mass_mg [mg] min",
        "points not ok",
    ]
    assert len(rows) == 1 + 6
    for row in rows[1:]:
        speed, load = float(row[0]), float(row[1])
        at = best.sel(speed_rpm=speed, radial_load_N=load)
        assert float(row[2]) == float(at["span_deg_at_min"])
        assert float(row[3]) == pytest.approx(float(at["wear_mass_mg_min"]), rel=1e-5)
        assert int(row[4]) == int(at["excluded"])
    assert [r[4] for r in rows[1:]].count("1") == 1  # the failed point's row


def test_the_best_designs_are_the_feasible_trials_by_their_objective(page, files):
    from_file, from_journal = tables(page, "best")
    plain = xr.load_dataset(files["trials"])
    ok = plain.where(plain["feasible"] == 1, drop=True).sortby("wear_mass_mg")
    assert from_file[0] == [
        "trial",
        "groove.span_deg [degree]",
        "groove.width_mm [mm]",
        "wear_mass_mg [mg]",
    ]
    expected = ok.isel(trial=slice(0, 10))
    assert [int(r[0]) for r in from_file[1:]] == expected["trial"].values.tolist()
    for row, i in zip(from_file[1:], range(expected.sizes["trial"]), strict=True):
        assert float(row[1]) == pytest.approx(float(expected["span_deg"][i]), rel=1e-5)
        assert float(row[2]) == pytest.approx(float(expected["width_mm"][i]), rel=1e-5)
        assert float(row[3]) == pytest.approx(float(expected["wear_mass_mg"][i]), rel=1e-5)
    # the journal's study, read by Optuna, gives the same designs
    assert [r[0] for r in from_journal[1:]] == [r[0] for r in from_file[1:]]
    assert [r[3] for r in from_journal[1:]] == [r[3] for r in from_file[1:]]
    (again,) = tables(page, "reevaluated")
    assert [int(r[0]) for r in again[1:]] == [int(plain.attrs["best_trials"])] * 2
    np.testing.assert_allclose(
        [number(r[4]) for r in again[1:]], plain["best_wear_mass_mg"].values[0], rtol=1e-5
    )


def test_the_parallel_coordinates_mark_the_infeasible_trials(page, files):
    (parcoords,) = figures(page)["parcoords"]
    plain = xr.load_dataset(files["trials"])
    colour = array(parcoords["line"]["color"])
    np.testing.assert_array_equal(colour, plain["feasible"].values)
    dims = {d["label"]: d for d in parcoords["dimensions"]}
    np.testing.assert_allclose(array(dims["groove.span_deg"]["values"]), plain["span_deg"].values)
    np.testing.assert_allclose(array(dims["wear_mass_mg"]["values"]), plain["wear_mass_mg"].values)
    assert dims["feasible"]["ticktext"] == ["infeasible", "feasible"]


def test_the_indices_bars_and_table_are_the_files(page, files):
    from groovewear.sweeps.stores import with_labels

    plain = with_labels(xr.load_dataset(files["indices"]))  # the words of output and input
    bars = figures(page)["indices-wear_mass_mg"]
    s1, st = bars
    i = list(plain["output"].values).index("wear_mass_mg")
    np.testing.assert_allclose(array(s1["y"]), plain["S1"].values[i])
    np.testing.assert_allclose(array(s1["error_y"]["array"]), plain["S1_conf"].values[i])
    np.testing.assert_allclose(array(st["y"]), plain["ST"].values[i])
    (rows,) = tables(page, "indices")
    assert rows[0] == ["output", "input", "S1", "S1_conf", "ST", "ST_conf"]
    assert len(rows) == 1 + 2 * 3
    for row in rows[1:]:
        at = plain.sel(output=row[0], input=row[1])
        assert [float(c) for c in row[2:]] == pytest.approx(
            [float(at[k]) for k in ("S1", "S1_conf", "ST", "ST_conf")], rel=1e-5, abs=1e-12
        )


def test_the_validation_table_is_paper_a_against_the_model(page):
    from groovewear.sweeps.testdata import default_data, read_tests, test_design
    from groovewear.sweeps.validation import test_rows

    (rows,) = tables(page, "validation")
    tests = read_tests(default_data())
    expected, summary = test_rows(test_design(None, [], "rate-impact"), tests)
    assert len(rows) == 1 + len(tests) == 7
    for row, test, exp in zip(rows[1:], tests, expected, strict=True):
        assert float(row[1]) == test.radial_load and float(row[2]) == test.speed
        assert float(row[3]) == pytest.approx(test.wear_mass * 1e6, rel=1e-5)  # paper A's mass
        assert float(row[4]) == pytest.approx(exp["model_mg"], rel=1e-5)
        assert float(row[5]) == pytest.approx(100 * exp["error"], rel=1e-4, abs=1e-9)
    assert html.escape(summary) in page and "damage law: <b>rate-impact</b>" in page


# --------------------------------------------------------------------------------------------
# self-contained


def test_the_page_references_no_external_url(page):
    """The one script is plotly.js, inlined verbatim (its bundle names URLs for map tiles and
    licences, which only map traces fetch); outside it there is no URL at all, and nothing is
    loaded from anywhere: no src or href to a URL, no CSS url() or @import."""
    from plotly.offline import get_plotlyjs

    js = get_plotlyjs()
    assert page.count(js) == 1 and len(js) > 1_000_000
    rest = page.replace(js, "")
    assert re.findall(r"https?://|//cdn|www\.", rest, flags=re.I) == []
    assert re.findall(r"<script[^>]*\bsrc\s*=", page, flags=re.I) == []
    assert re.findall(r"<(?:link|img|iframe)\b", rest, flags=re.I) == []
    assert re.findall(r"url\(|@import", rest, flags=re.I) == []
    hrefs = re.findall(r'href="([^"]*)"', rest)
    assert hrefs and all(h.startswith("#") for h in hrefs)  # the page's own contents links


def test_the_external_url_check_can_fail(page):
    """A CDN script, as plotly's include_plotlyjs="cdn" writes it, is caught."""
    bad = page.replace("<head>", '<head><script src="https://cdn.plot.ly/plotly-3.0.1.min.js">', 1)
    assert re.findall(r"<script[^>]*\bsrc\s*=", bad, flags=re.I) != []


# --------------------------------------------------------------------------------------------
# the command and the API


def test_the_command_writes_the_report_and_refuses_to_overwrite_it(files, tmp_path, capsys):
    out = tmp_path / "r.html"
    args = ["report", str(files["indices"]), "-o", str(out), "--no-validation"]
    assert main(args) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert sections(out.read_text()) == ["run: indices.nc", "sensitivity indices.nc"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"groovewear report: -o {out}: file exists; pass --overwrite to replace it"
    assert main([*args, "--overwrite"]) == 0


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d / "missing.nc", "{p}: no such file"),
        (lambda d: d / "missing.journal", "{p}: no such study journal"),
        (
            lambda d: (d / "notes.nc").write_text("not netCDF") and d / "notes.nc",
            "{p}: not a readable netCDF file or Zarr store, nor a study journal",
        ),
        (lambda d: d, "{p}: is a folder, expected a results file or a Zarr store"),
        (lambda d: f"sqlite:///{d}/new/study.db", "{p}: no such study database"),
    ],
)
def test_a_bad_input_is_one_line_naming_it_exit_2(make, message, tmp_path, capsys, files):
    path = make(tmp_path)
    out = tmp_path / "r.html"
    assert main(["report", str(files["grid"]), str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("groovewear report: " + message.format(p=path))
    assert not out.exists() and not (tmp_path / "new").exists()  # nothing written


def test_bad_options_are_one_line_exit_2(files, tmp_path, capsys):
    assert main(["report", str(files["grid"]), "-o", str(tmp_path / "r.png")]) == 2
    assert capsys.readouterr().err == (
        f"groovewear report: -o {tmp_path / 'r.png'}: the file name must end in .html\n"
    )
    out = tmp_path / "r.html"
    assert main(["report", str(files["grid"]), "-o", str(out), "--var", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"groovewear report: --var nope: not an output of {files['grid']}")
    assert err.count("\n") == 1 and not out.exists()


def test_the_python_api_writes_the_same_report(files, tmp_path):
    out = groovewear.report(
        [files["grid"]], tmp_path / "api.html", validation=False, var="wear_rate"
    )
    assert out == tmp_path / "api.html"
    text = out.read_text()
    assert sections(text) == ["run: grid.nc", "sweep grid.nc: wear_rate"]
    assert report is groovewear.report


def test_the_uncertainty_band_is_shaded_around_each_line(files, tmp_path):
    """A file with ``<var>_band`` (over ``quantile``: an analytic sweep with uncertainty_samples)
    gets the 5-95 % band around each line of the facets."""
    plain = xr.load_dataset(files["grid"])
    wear = plain["wear_mass_mg"]
    band = xr.concat([0.9 * wear, wear, 1.2 * wear], dim="quantile").transpose(..., "quantile")
    plain["wear_mass_mg_band"] = band.assign_coords(quantile=[0.05, 0.5, 0.95])
    path = tmp_path / "band.nc"
    plain.to_netcdf(path)
    page = build_report([path], validation=False)
    assert "shaded: the uncertainty band wear_mass_mg_band" in page
    traces = figures(page)["facets-wear_mass_mg"]
    assert len(traces) == 2 * 2 * 3  # a band and a line per load, in each span's facet
    shade, line = traces[0], traces[1]  # 1500 N at 16 degrees
    assert shade["name"] == "radial_load_N = 1500 N: 0.05-0.95 band" and shade["fill"] == "toself"
    at = plain.sel(radial_load_N=1500.0, span_deg=16.0)
    hi, lo = 1.2 * at["wear_mass_mg"].values, 0.9 * at["wear_mass_mg"].values
    np.testing.assert_allclose(array(shade["y"]), np.concatenate([hi, lo[::-1]]))
    np.testing.assert_allclose(array(line["y"]), at["wear_mass_mg"].values)
