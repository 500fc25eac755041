"""Global sensitivity analysis (docs/analysis.md): Sobol' indices of the Ishigami function
against their closed form, Morris screening of a linear function, the stored design checked,
and the command's outputs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import tomli_w
import xarray as xr

from groovewear.sweeps.cli import main
from groovewear.sweeps.errors import ConfigError, DatasetError
from groovewear.sweeps.sensitivity import (
    Design,
    check_design,
    design,
    design_of,
    morris_indices,
    sobol_indices,
)

A, B = 7.0, 0.1  # Ishigami's constants (Ishigami & Homma 1990; Sobol' & Levitan 1999)


def ishigami_indices() -> tuple[np.ndarray, np.ndarray]:
    """Closed-form first-order and total indices of f = sin x1 + a sin^2 x2 + b x3^4 sin x1 on
    [-pi, pi]^3."""
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)  # = 8 b^2 pi^8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def ishigami(x: np.ndarray) -> np.ndarray:
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def results_file(path, sweep: dict, f) -> xr.Dataset:
    """A results file of the design of ``sweep`` (a [sweep] table) with the output ``y = f(X)``,
    as groovewear sweep writes one (status, config, inputs along sample)."""
    d = design_of(sweep, "test")
    x = design(d)
    y = f(x)
    coords = {"sample": np.arange(len(x))}
    coords.update({name: ("sample", x[:, j]) for j, name in enumerate(d.names)})
    ds = xr.Dataset(
        {
            "y": ("sample", y, {"units": "mg", "long_name": "test output"}),
            "status": ("sample", np.zeros(len(x), np.int8)),
            "message": ("sample", np.array([""] * len(x))),
        },
        coords=coords,
        attrs={
            "Conventions": "CF-1.10",
            "title": "test",
            "source": "groovewear",
            "config": tomli_w.dumps({"sweep": sweep}),
            "config_sha256": "0" * 64,
        },
    )
    ds.to_netcdf(path)
    return ds


def ishigami_sweep(n: int, seed: int = 1) -> dict:
    r = {"start": -math.pi, "stop": math.pi}
    return {"mode": "saltelli", "samples": n, "seed": seed, "test": {"x1": r, "x2": r, "x3": r}}


def test_sobol_indices_of_ishigami_are_within_0_02_of_the_closed_form(tmp_path) -> None:
    ds = results_file(tmp_path / "ishigami.nc", ishigami_sweep(2**12), ishigami)
    assert ds.sizes["sample"] == 2**12 * (3 + 2)  # Saltelli: N (D + 2)
    s = sobol_indices(ds, ["y"], resamples=200, seed=3).sel(output="y")
    s1, st = ishigami_indices()
    np.testing.assert_allclose(s["S1"].values, s1, atol=0.02)
    np.testing.assert_allclose(s["ST"].values, st, atol=0.02)
    # the intervals are bootstrap half-widths: positive, and of the estimator's error's order
    assert np.all(s["S1_conf"].values > 0) and np.all(s["S1_conf"].values < 0.06)
    assert list(s["input"].values) == ["x1", "x2", "x3"]
    assert list(s["input_path"].values) == ["test.x1", "test.x2", "test.x3"]


def test_morris_screening_of_a_linear_function_gives_its_slopes_times_the_ranges(
    tmp_path,
) -> None:
    sweep = {
        "mode": "morris",
        "samples": 20,
        "seed": 5,
        "levels": 4,
        "test": {
            "x1": {"start": 0.0, "stop": 1.0},
            "x2": {"start": 0.0, "stop": 2.0},
            "x3": {"start": 10.0, "stop": 20.0},
        },
    }
    ds = results_file(tmp_path / "linear.nc", sweep, lambda x: 3 * x[:, 0] - 2 * x[:, 1])
    assert ds.sizes["sample"] == 20 * (3 + 1)  # r (D + 1)
    m = morris_indices(ds, ["y"], resamples=100).sel(output="y")
    # elementary effects are per unit of the scaled [0, 1] input: slope x range, exactly
    np.testing.assert_allclose(m["mu"].values, [3.0, -4.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(m["mu_star"].values, [3.0, 4.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(m["sigma"].values, [0.0, 0.0, 0.0], atol=1e-9)


def test_the_design_is_the_same_for_the_same_seed_and_other_for_another() -> None:
    d = design_of(ishigami_sweep(8, seed=4), "t")
    assert np.array_equal(design(d), design(d))
    other = design(design_of(ishigami_sweep(8, seed=5), "t"))
    assert not np.array_equal(design(d), other)
    assert isinstance(d, Design) and d.n_points == 8 * 5


def test_a_file_whose_inputs_are_not_its_designs_is_refused(tmp_path) -> None:
    ds = results_file(tmp_path / "a.nc", ishigami_sweep(16), ishigami)
    moved = ds.assign_coords(x2=("sample", ds["x2"].values + 1e-3))
    with pytest.raises(DatasetError, match=r"the stored x2 is not the saltelli design's"):
        sobol_indices(moved, ["y"])
    other = ds.assign_attrs(config=tomli_w.dumps({"sweep": ishigami_sweep(16, seed=9)}))
    with pytest.raises(DatasetError, match=r"is not the saltelli design's"):
        sobol_indices(other, ["y"])


def test_failed_points_and_unknown_outputs_are_one_line_errors(tmp_path) -> None:
    ds = results_file(tmp_path / "a.nc", ishigami_sweep(16), ishigami)
    failed = ds.copy()
    failed["status"] = ("sample", np.where(np.arange(ds.sizes["sample"]) == 3, 1, 0))
    with pytest.raises(DatasetError, match=r"1 of 80 points have no finite y \(status not ok\)"):
        sobol_indices(failed, ["y"])
    with pytest.raises(DatasetError, match=r"--var wear: unknown variable; valid: y, status"):
        sobol_indices(ds, ["wear"])
    with pytest.raises(DatasetError, match=r"Morris screening needs a morris design"):
        morris_indices(ds, ["y"])


@pytest.mark.parametrize(
    ("mode", "samples", "levels", "message"),
    [
        ("saltelli", 100, 4, r"needs a power of two >= 2 .* got 100"),
        ("saltelli", 1, 4, r"needs a power of two >= 2"),
        ("morris", 10, 3, r"sweep.levels: .* even number of levels >= 2, e.g. 4; got 3"),
    ],
)
def test_designs_sampled_badly_are_refused(mode, samples, levels, message) -> None:
    with pytest.raises(ConfigError, match=message):
        check_design(mode, samples, levels, "s.toml")


def test_the_command_prints_writes_and_plots_the_indices(tmp_path, capsys) -> None:
    path = tmp_path / "ishigami.nc"
    results_file(path, ishigami_sweep(2**10), ishigami)
    out_nc, out_png = tmp_path / "idx.nc", tmp_path / "idx.png"
    argv = ["sensitivity", str(path), "--var", "y", "--format", "json", "--resamples", "100"]
    code = main([*argv, "--netcdf", str(out_nc), "--plot", str(out_png)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    rows = json.loads(captured.out)["rows"]
    assert [r["input"] for r in rows] == ["x1", "x2", "x3"]
    with xr.open_dataset(out_nc) as back:
        for r, i in zip(rows, range(3), strict=True):
            assert r["ST"] == pytest.approx(float(back["ST"].values[0, i]), rel=1e-12)
        assert json.loads(back.attrs["design"]) == {
            "mode": "saltelli",
            "samples": 1024,
            "seed": 1,
            "levels": 4,
        }
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code = main(["sensitivity", str(path), "--var", "y", "--plot", str(tmp_path / "x.jpg")])
    assert code == 2
    assert capsys.readouterr().err.strip().endswith("the file name must end in .png")


# ---------------------------------------------------------------------------------------------
# through the sweep engine: a saltelli sweep of a test evaluator with Ishigami's indices

ISHIGAMI_RANGES = {
    "operating.speed_rpm": (1000.0, 7000.0),
    "operating.radial_load_N": (500.0, 3500.0),
    "groove.span_deg": (10.0, 40.0),
}


def ishigami_batch(points: list) -> list:
    """The stand-in's results with wear_mass_mg replaced by Ishigami's function of the three
    swept inputs, each mapped linearly from its range onto [-pi, pi]."""
    from groovewear.model.standin import evaluate_standin

    out = []
    for params in points:
        values = (
            params.operating.speed,
            params.operating.radial_load,
            math.degrees(params.groove.span),
        )
        x = np.array(
            [
                [
                    -math.pi + 2 * math.pi * (v - lo) / (hi - lo)
                    for v, (lo, hi) in zip(values, ISHIGAMI_RANGES.values(), strict=True)
                ]
            ]
        )
        result = evaluate_standin(params)
        out.append(dataclasses.replace(result, wear_mass_mg=float(ishigami(x)[0])))
    return out


def test_a_saltelli_sweep_through_the_engine_gives_ishigamis_indices(tmp_path) -> None:
    from dask.distributed import Client

    from groovewear.model.outputs import WearResult
    from groovewear.sweeps.config import Config
    from groovewear.sweeps.engine import plan_sweep, run_sweep
    from groovewear.sweeps.evaluators import Evaluator

    sweep: dict = {"mode": "saltelli", "samples": 2**12, "seed": 2}
    for path, (lo, hi) in ISHIGAMI_RANGES.items():
        table, key = path.split(".")
        sweep.setdefault(table, {})[key] = {"start": lo, "stop": hi}
    raw = {"model": {"fidelity": "standin"}, "execution": {"batch_size": 4096}, "sweep": sweep}
    evaluator = Evaluator("ishigami", ishigami_batch, WearResult)
    plan = plan_sweep(Config.from_raw(raw, "ishigami.toml"), evaluator=evaluator)
    assert plan.sweep.shape == (2**12 * 5,)
    out = tmp_path / "ishigami.nc"
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        # batches of 4096 (run_sweep's own choice would be 320 of 64: a part file each, the
        # results the same, tests/test_sweep_engine_bounds.py)
        run_sweep(plan, out, client=c, progress=False, batch_size=4096)
    with xr.open_dataset(out) as ds:
        s = sobol_indices(ds, ["wear_mass_mg"], resamples=100).sel(output="wear_mass_mg")
    s1, st = ishigami_indices()
    np.testing.assert_allclose(s["S1"].values, s1, atol=0.02)
    np.testing.assert_allclose(s["ST"].values, st, atol=0.02)
    assert list(s["input_path"].values) == list(ISHIGAMI_RANGES)


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        ({"mode": "saltelli", "samples": 48}, r"s.toml: sweep.samples: .*power of two"),
        ({"mode": "saltelli", "samples": 8, "levels": 4}, r"sweep.levels: only used with .*morris"),
        ({"mode": "morris", "samples": 8, "levels": 5}, r"sweep.levels: .*even number"),
        ({"mode": "saltelli", "samples": 2**17}, r"more than|max_points|points"),
    ],
)
def test_sensitivity_modes_are_checked_before_any_point(sweep: dict, message: str) -> None:
    from groovewear.sweeps.config import Config
    from groovewear.sweeps.engine import plan_sweep

    sweep = {**sweep, "operating": {"speed_rpm": {"start": 3000, "stop": 6000}}}
    raw = {"model": {"fidelity": "standin"}, "sweep": sweep, "execution": {"max_points": 10**5}}
    with pytest.raises(ConfigError, match=message):
        plan_sweep(Config.from_raw(raw, "s.toml"))


def test_a_morris_sweep_stores_floats_on_the_levels_grid() -> None:
    from helpers import sampled_sweep

    from groovewear.sweeps.config import Config
    from groovewear.sweeps.engine import plan_sweep

    sweep = sampled_sweep(
        "morris", 6, 1, "operating", speed_rpm=(3000, 6000), radial_load_N=(1000, 2500)
    )
    plan = plan_sweep(Config.from_raw({"model": {"fidelity": "standin"}, "sweep": sweep}, "m"))
    assert plan.sweep.shape == (6 * 3,)
    speeds = np.array(plan.sweep.axes[0].values)
    # 4 levels: 3000 + 1000 k, and each trajectory moves one input at a time
    np.testing.assert_allclose(np.sort(np.unique(speeds)), [3000.0, 4000.0, 5000.0, 6000.0])
