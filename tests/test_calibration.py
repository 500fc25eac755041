"""Calibration of the cycle threshold (MODEL.md 11, 13; issue 3) and its commands."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from model import Params
from model.bonds import fatigue_threshold
from model.calibration import WearCurve, WearTest, calibrate, wear_curves
from model.parameter_sets import PAPER_A_FATIGUE
from model.parameters import MATERIALS
from model.wear import force_field
from sweeps.calibrate_cli import default_data, read_tests
from sweeps.cli import main

# lighter numerics than the defaults: the round trip tests the fit, not the lattice
BASE = Params(ring=MATERIALS["steel-45"]).with_(numerics={"layers": 8})
# two speeds, eight durations each: passes from 2.7e5 to 1.1e8 (durations share a force field)
SYNTHETIC = [
    WearTest(f"{n:.0f} rpm {h} h", 2000.0, n, h * 3600.0, 1.0)
    for n in (2000.0, 6000.0)
    for h in (0.25, 0.5, 1, 2, 4, 8, 16, 32)
]


@pytest.fixture(scope="module")
def synthetic_curves():
    return wear_curves(BASE, SYNTHETIC)


@pytest.mark.parametrize(("n0", "k_b"), [(2.0e4, 12.0), (1.0e5, 8.0)])
def test_calibration_recovers_the_parameters_of_model_generated_data(synthetic_curves, n0, k_b):
    curves, cycles = synthetic_curves
    F_b = 36.8858
    thresholds = fatigue_threshold(F_b, cycles, n0, k_b)
    measured = [c.exact(t) for c, t in zip(curves, thresholds, strict=True)]
    assert min(measured) > 0
    tests = [
        WearTest(t.name, t.radial_load, t.speed, t.duration, m)
        for t, m in zip(SYNTHETIC, measured, strict=True)
    ]
    result = calibrate(BASE, tests, curves, cycles)
    assert result.bond_strength == pytest.approx(F_b)
    assert result.fatigue_n0 == pytest.approx(n0, rel=0.02)
    assert result.fatigue_exponent == pytest.approx(k_b, rel=0.02)
    # the fitted parameters reproduce the data
    np.testing.assert_allclose(result.predicted, measured, rtol=0.02)


def test_wear_curve_equals_the_force_fields_own_count() -> None:
    params = BASE.with_(numerics={"cage_steps": 12})
    field = force_field(params)
    curve = WearCurve(field)
    for threshold in (40.0, 30.0, 25.0, 22.0, 18.0):
        field.F_b = threshold  # duration 0 -> no passes: use the threshold as the strength
        # the force field's own count needs at least one pass: one pass at N_0 keeps F_th = F_b
        result = field.wear(1.0 / field.pass_frequency)
        assert curve.exact(threshold) * 1e6 == pytest.approx(result.wear_mass_mg, rel=1e-12)
    # the smoothed curve agrees with the exact count at the sorted forces' midpoints within a step
    forces = curve.forces[:50]
    mids = (forces[1:] + forces[:-1]) / 2
    steps = np.diff(curve.cumulative[:50])
    assert np.all(np.abs(curve.smooth(mids) - curve.exact(mids)) <= steps + 1e-18)


def test_shipped_defaults_are_the_fit_to_paper_a() -> None:
    tests = read_tests(default_data())
    result = calibrate(Params(ring=MATERIALS["steel-45"]), tests)
    assert result.fatigue_n0 == pytest.approx(PAPER_A_FATIGUE["fatigue_n0"], rel=1e-3)
    assert result.fatigue_exponent == pytest.approx(PAPER_A_FATIGUE["fatigue_exponent"], rel=1e-3)
    assert result.rms_log_error == pytest.approx(PAPER_A_FATIGUE["rms_log_error"], abs=1e-3)
    errors = result.relative_errors
    # the speed tests (2000 N) are matched within about a third, the load tests are not
    assert np.all(np.abs(errors[:4]) < 0.35)
    assert errors[4] > 2.0 and errors[5] > 5.0


def test_shipped_csv_is_paper_a_table_3() -> None:
    tests = read_tests(default_data())
    np.testing.assert_allclose(
        [t.wear_mass * 1e6 for t in tests], [2.00, 3.21, 6.82, 8.61, 3.98, 4.67]
    )
    assert [t.speed for t in tests] == [3000, 4000, 5000, 6000, 4000, 4000]
    assert [t.radial_load for t in tests] == [2000, 2000, 2000, 2000, 2500, 3000]
    assert all(math.isclose(t.duration, 3 * 3600.0) for t in tests)


def test_calibrate_command_writes_a_config_fragment(tmp_path: Path, capsys) -> None:
    out = tmp_path / "fit.toml"
    assert main(["calibrate", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "fatigue_exponent" in printed and "error" in printed
    assert printed.count("%") >= 6
    fragment = tomllib.loads(out.read_text())
    assert fragment["model"]["fatigue_n0"] == pytest.approx(PAPER_A_FATIGUE["fatigue_n0"], rel=1e-3)
    assert fragment["model"]["bond_strength_N"] == pytest.approx(36.8858)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            "test_piece,radial_load_N,speed_rpm,duration_h\n1,2000,3000,3\n",
            "missing column.*wear_mg",
        ),
        (
            "test_piece,radial_load_N,speed_rpm,duration_h,wear_mg\n1,2000,fast,3,2\n2,2000,3000,3,2\n",
            "line 2, column speed_rpm: not a number",
        ),
        (
            "test_piece,radial_load_N,speed_rpm,duration_h,wear_mg\n1,2000,3000,3,-2\n2,2000,3000,3,2\n",
            "line 2, column wear_mg: must be > 0",
        ),
        (
            "test_piece,radial_load_N,speed_rpm,duration_h,wear_mg\n1,2000,3000,3,2\n",
            "at least 2 tests",
        ),
    ],
)
def test_bad_test_data_exits_2_with_one_line(tmp_path: Path, capsys, content, message) -> None:
    data = tmp_path / "tests.csv"
    data.write_text(content)
    assert main(["calibrate", "--data", str(data)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(data) in err
    import re

    assert re.search(message, err)


def test_missing_data_file_and_out_folder_exit_2(tmp_path: Path, capsys) -> None:
    assert main(["calibrate", "--data", str(tmp_path / "none.csv")]) == 2
    assert "no such test data file" in capsys.readouterr().err
    assert main(["calibrate", "--out", str(tmp_path / "no" / "fit.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_validate_reports_every_test_and_trend(capsys) -> None:
    assert main(["validate"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    # six tests, each with measured and model wear mass and rate
    assert sum(1 for line in lines if line.strip()[:1].isdigit() and "%" in line) == 6
    trends = [line for line in lines if line.strip().startswith("[")]
    assert len(trends) == 8
    # the one structural failure (docs/model.md section 13) and a trend that holds
    assert any("FAILS" in t and "speed matters more than load" in t for t in trends)
    assert any("holds" in t and "groove exit harder than entry" in t for t in trends)
