"""Calibration of the damage laws (docs/model.md 11, 13; issues 3 and 12) and its commands:
the threshold law's fit, every law's round trip from model-generated wear, the shipped parameter
sets against their fits to paper A, and ``groovewear calibrate`` / ``groovewear validate``."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from groovewear.model import Params, evaluate, laws
from groovewear.model.bonds import fatigue_threshold
from groovewear.model.calibration import (
    LAW_PARAMETERS,
    WearTest,
    fit_law,
    predict,
    surface_tests,
)
from groovewear.model.calibration import test_params as params_at
from groovewear.model.parameter_sets import PAPER_A_FATIGUE, PAPER_A_RATE_IMPACT, PAPER_A_WEIBULL
from groovewear.model.parameters import MATERIALS
from groovewear.model.threshold_fit import WearCurve, calibrate, wear_curves
from groovewear.model.wear import force_field
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import load_config, params_from_raw
from groovewear.sweeps.testdata import default_data, read_tests

LAWS = ("rate-impact", "weibull", "threshold")
STEEL = Params(ring=MATERIALS["steel-45"])  # paper A's tests: 45 steel rings
SHIPPED = {
    "rate-impact": PAPER_A_RATE_IMPACT,
    "weibull": PAPER_A_WEIBULL,
    "threshold": PAPER_A_FATIGUE,
}

# lighter numerics than the defaults: the round trip tests the fit, not the lattice; the
# threshold law's own calibration (calibrate, WearCurve)
BASE = STEEL.with_(numerics={"layers": 8, "damage_law": "threshold"})
# two speeds, eight durations each: passes from 2.7e5 to 1.1e8 (durations share a force field)
SYNTHETIC = [
    WearTest(f"{n:.0f} rpm {h} h", 2000.0, n, h * 3600.0, 1.0)
    for n in (2000.0, 6000.0)
    for h in (0.25, 0.5, 1, 2, 4, 8, 16, 32)
]


@pytest.fixture(scope="module", autouse=True)
def one_threshold_fit_per_input():
    """The threshold law's fit (a fit and a leave-one-out fit per test, ~15 s of CPU on paper
    A's six) made once per input for the module: ``validate --law threshold`` and ``calibrate
    --law threshold`` fit the same tests from the same base, so the second is handed a copy of
    the first's LawFit. The key is every argument, pickled: another base, other tests or
    another leave_one_out are fitted afresh. The function patched is the one the laws registry
    names (its resolved functions are cached: the cache is cleared on both sides)."""
    import copy
    import importlib
    import pickle

    module, _, name = laws.get("threshold").fit.partition(":")
    owner = importlib.import_module(module)
    fit = getattr(owner, name)
    fitted: dict[bytes, object] = {}

    def once(base, tests, measured, leave_one_out):
        key = pickle.dumps((base, list(tests), np.asarray(measured), leave_one_out))
        if key not in fitted:
            fitted[key] = fit(base, tests, measured, leave_one_out)
        return copy.deepcopy(fitted[key])

    patch = pytest.MonkeyPatch()
    patch.setattr(owner, name, once)
    laws._function.cache_clear()
    yield
    patch.undo()
    laws._function.cache_clear()


@pytest.fixture(scope="module")
def synthetic_curves():
    return wear_curves(BASE, SYNTHETIC)


def _capped_force(p: Params) -> float:
    """H A_p, A_p = (sqrt(3)/2) d^2: no particle carries more on contacts truncated at the
    ring's hardness (docs/model.md 16.2); 16.99 N on 45 steel, below F_b = 36.89 N, so a
    threshold law sheds only once its F_th has fallen below it."""
    return p.ring.hardness * math.sqrt(3) / 2 * p.numerics.particle_diameter**2


#: (N_0, k_b) whose thresholds F_b (N / N_0)^(-1/k_b) over SYNTHETIC's passes (1.8e5 to 6.9e7)
#: lie below the capped force (5.8 to 15.5 N), where the transferred forces spread
@pytest.mark.parametrize(("n0", "k_b"), [(1.0e2, 8.0), (1.0e3, 6.0)])
def test_calibration_recovers_the_parameters_of_model_generated_data(synthetic_curves, n0, k_b):
    curves, cycles = synthetic_curves
    F_b = 36.8858
    thresholds = fatigue_threshold(F_b, cycles, n0, k_b)
    assert np.all(thresholds < _capped_force(BASE))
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
    # N_0 = 1 pass: the shipped N_0 is far below one pass (model/parameter_sets.py)
    params = BASE.with_(numerics={"cage_steps": 12, "fatigue_n0": 1.0})
    field = force_field(params)
    curve = WearCurve(field)
    cap = _capped_force(params)
    # above the capped force nothing sheds; below it the count grows as the threshold falls
    thresholds = (18.0, cap * (1 - 1e-6), 16.5, 15.0, 12.0, 8.0)
    counts = []
    for threshold in thresholds:
        field.F_b = threshold  # duration 0 -> no passes: use the threshold as the strength
        # the force field's own count needs at least one pass: one pass at N_0 keeps F_th = F_b
        result = field.wear(1.0 / field.pass_frequency)
        assert result.threshold_N == threshold
        assert curve.exact(threshold) * 1e6 == pytest.approx(result.wear_mass_mg, rel=1e-12)
        counts.append(result.wear_mass_mg)
    assert counts[0] == 0.0 < counts[1]
    assert np.all(np.diff(counts[1:]) > 0)
    # the smoothed curve agrees with the exact count at the sorted forces' midpoints within a step
    forces = curve.forces[:50]
    mids = (forces[1:] + forces[:-1]) / 2
    steps = np.diff(curve.cumulative[:50])
    assert np.all(np.abs(curve.smooth(mids) - curve.exact(mids)) <= steps + 1e-18)


def test_shipped_threshold_set_is_the_fit_to_paper_a() -> None:
    tests = read_tests(default_data())
    result = calibrate(STEEL.with_(numerics={"damage_law": "threshold"}), tests)
    assert result.fatigue_n0 == pytest.approx(PAPER_A_FATIGUE["fatigue_n0"], rel=1e-3)
    assert result.fatigue_exponent == pytest.approx(PAPER_A_FATIGUE["fatigue_exponent"], rel=1e-3)
    assert result.rms_log_error == pytest.approx(PAPER_A_FATIGUE["rms_log_error"], abs=1e-3)
    errors = result.relative_errors
    # degenerate by design (model/parameter_sets.py): on contacts truncated at H every fully
    # plastic particle carries H A_p, so the threshold sheds all of them at once where it falls
    # below that force; the fit matches test 1 (-5 %) and over-predicts the other five 4.5 to
    # 9.2 fold (errors +348 to +822 %)
    assert abs(errors[0]) < 0.1
    assert np.all(errors[1:] > 3.0) and np.all(errors[1:] < 9.0)
    assert result.fatigue_n0 < 1.0  # below one pass: F_th < F_b from the first pass on


def test_shipped_csv_is_paper_a_table_3() -> None:
    tests = read_tests(default_data())
    np.testing.assert_allclose(
        [t.wear_mass * 1e6 for t in tests], [2.00, 3.21, 6.82, 8.61, 3.98, 4.67]
    )
    assert [t.speed for t in tests] == [3000, 4000, 5000, 6000, 4000, 4000]
    assert [t.radial_load for t in tests] == [2000, 2000, 2000, 2000, 2500, 3000]
    assert all(math.isclose(t.duration, 3 * 3600.0) for t in tests)


# ---------------------------------------------------------------------------------------------
# every law: the round trip from model-generated wear (docs/model.md 13)

#: known parameters of each law, away from the shipped ones
TRUE_VALUES = {
    "rate-impact": {"rate_coefficient": 2.0e-8, "rate_exponent": 3.5, "impact_coefficient": 0.8},
    "weibull": {
        "weibull_n0": 5.0e6,
        "weibull_beta": 2.0,
        "weibull_exponent": 1.2,
        "impact_coefficient": 0.5,
    },
    # thresholds below the capped force H A_p = 16.99 N over the round trip's passes (5.4e5 to
    # 2.2e7): 8 to 12.8 N (test_calibration_recovers_the_parameters_of_model_generated_data)
    "threshold": {"fatigue_n0": 1.0e2, "fatigue_exponent": 8.0},
}
LIGHT = STEEL.with_(numerics={"layers": 6, "cage_steps": 12})
HOURS = (0.5, 1.5, 4.0, 10.0)


#: (law, known values): each law at TRUE_VALUES, and rate-impact without impact removal (the fit
#: then holds b at zero)
ROUND_TRIPS = [
    ("rate-impact", TRUE_VALUES["rate-impact"]),
    ("rate-impact", {**TRUE_VALUES["rate-impact"], "impact_coefficient": 0.0}),
    ("weibull", TRUE_VALUES["weibull"]),
    ("threshold", TRUE_VALUES["threshold"]),
]


@pytest.mark.parametrize(
    ("law", "known"),
    ROUND_TRIPS,
    ids=["rate-impact", "rate-impact-no-impacts", "weibull", "threshold"],
)
def test_every_law_recovers_the_parameters_of_model_generated_wear(law: str, known: dict) -> None:
    """Wear from the model itself (ForceField.wear) at known parameters, over two loads, two
    speeds and four durations, is fitted back within 2 % (weibull's shape beta too: several
    durations tell it from the force exponent). rate-impact's m is held by the registry
    (model.laws: on capped forces the tests see a and m only together), at the known value
    configured: a and b are recovered with m held."""
    truth = LIGHT.with_(numerics={"damage_law": law, **known})
    base = LIGHT
    if law == "rate-impact":
        base = LIGHT.with_(numerics={"rate_exponent": known["rate_exponent"]})
    tests = []
    for load in (2000.0, 3000.0):
        for speed in (3000.0, 6000.0):
            field = force_field(truth.with_(operating={"radial_load": load, "speed": speed}))
            for h in HOURS:
                wear = field.wear(h * 3600.0).wear_mass_mg * 1e-6
                assert wear > 0
                tests.append(WearTest(f"{load} N {speed} rpm {h} h", load, speed, h * 3600.0, wear))
    fit = fit_law(law, base, tests, leave_one_out=False)
    assert fit.names == LAW_PARAMETERS[law]
    # every parameter fitted but the registry's held keys, beta included; b held at zero when
    # there is no impact removal
    held = laws.get(law).held
    if known.get("impact_coefficient", 1.0) == 0:
        held = (*held, "impact_coefficient")
    assert fit.held == held
    expected = [known[name] for name in fit.names]
    np.testing.assert_allclose(fit.values, expected, rtol=0.02)
    np.testing.assert_allclose(fit.predicted, fit.measured, rtol=0.02)
    assert fit.bond_strength == pytest.approx(36.8858)
    assert np.all(np.isnan(fit.loo_predicted))  # not asked for


# ---------------------------------------------------------------------------------------------
# the shipped parameter sets are the fits to paper A's tests (issue 12's acceptance)


@pytest.fixture(scope="module")
def paper_a() -> list[WearTest]:
    return read_tests(default_data())


@pytest.fixture(scope="module")
def surface_fits(paper_a) -> dict:
    """The default law's fit with leave-one-out; weibull's without (its leave-one-out costs
    some 30 s on paper A's tests, see the test of its command)."""
    return {
        "rate-impact": fit_law("rate-impact", STEEL, paper_a),
        "weibull": fit_law("weibull", STEEL, paper_a, leave_one_out=False),
    }


def test_default_law_fits_every_test_within_15_and_predicts_every_left_out_within_25(
    surface_fits,
) -> None:
    fit = surface_fits["rate-impact"]
    assert STEEL.numerics.damage_law == "rate-impact"
    assert np.all(np.abs(fit.relative_errors) <= 0.15), fit.relative_errors
    assert np.all(np.abs(fit.loo_errors) <= 0.25), fit.loo_errors
    # the shipped notes (model/parameter_sets.py): every test within 13.5 %, leave-one-out
    # within 18.1 %, with m held at 9
    assert np.abs(fit.relative_errors).max() < 0.14
    assert np.abs(fit.loo_errors).max() < 0.182
    assert fit.held == ("rate_exponent",)


@pytest.mark.parametrize("left_out", [0, 3, 5])
def test_leave_one_out_is_the_fit_to_the_other_tests(paper_a, surface_fits, left_out) -> None:
    fit = surface_fits["rate-impact"]
    rest = [t for i, t in enumerate(paper_a) if i != left_out]
    sub = fit_law("rate-impact", STEEL, rest, leave_one_out=False)
    [test] = surface_tests(STEEL, [paper_a[left_out]])
    assert predict("rate-impact", sub.values, test) == pytest.approx(
        fit.loo_predicted[left_out], rel=1e-6
    )
    # and not the fit to all six
    assert abs(fit.loo_predicted[left_out] / fit.predicted[left_out] - 1) > 0.01


@pytest.mark.parametrize("law", ["rate-impact", "weibull"])
def test_shipped_surface_law_set_is_the_fit_to_paper_a(surface_fits, law: str) -> None:
    fit = surface_fits[law]
    shipped = SHIPPED[law]
    for name, value, sd in zip(fit.names, fit.values, fit.std, strict=True):
        assert value == pytest.approx(shipped[name], rel=1e-3, abs=1e-12), name
        if name not in fit.held:
            assert sd == pytest.approx(shipped[f"{name}_std"], rel=1e-2), name
    assert fit.rms_log_error == pytest.approx(shipped["rms_log_error"], abs=1e-3)
    # rate-impact: m held by the registry (model.laws); weibull: one duration cannot tell beta
    # (held at 2.5), and the fit drops the impacts
    held = {"rate-impact": ("rate_exponent",), "weibull": ("weibull_beta", "impact_coefficient")}
    assert fit.held == held[law]
    assert fit.held[0] in laws.get(law).held + laws.get(law).needs_durations
    if law == "weibull":
        assert np.abs(fit.relative_errors).max() < 0.12


def test_shipped_defaults_predict_every_test_within_15(paper_a, surface_fits) -> None:
    """The model with its shipped defaults (no fit), evaluated at each test's point."""
    fit = surface_fits["rate-impact"]
    for i, test in enumerate(paper_a):
        model = evaluate(params_at(STEEL, test)).wear_mass_mg * 1e-6
        assert abs(model / test.wear_mass - 1) <= 0.15, test.name
        # the shipped values are the fit's, to their 5 digits
        assert model == pytest.approx(fit.predicted[i], rel=1e-3)
        assert abs(fit.loo_predicted[i] / test.wear_mass - 1) <= 0.25, test.name


# ---------------------------------------------------------------------------------------------
# groovewear calibrate


HEADER = "test_piece,radial_load_N,speed_rpm,duration_h,wear_mg\n"


def _model_generated_csv(path: Path, law: str) -> Path:
    """Six tests at one duration (2000 and 3000 N, 3000 to 6000 rpm, 3 h) whose wear is the
    model's at TRUE_VALUES[law], with light numerics."""
    truth = LIGHT.with_(numerics={"damage_law": law, **TRUE_VALUES[law]})
    lines = [HEADER.strip()]
    for i, (load, speed) in enumerate(
        [(F, n) for F in (2000.0, 3000.0) for n in (3000.0, 4500.0, 6000.0)], start=1
    ):
        point = truth.with_(operating={"radial_load": load, "speed": speed})
        lines.append(f"{i},{load:g},{speed:g},3,{evaluate(point).wear_mass_mg!r}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("law", LAWS, ids=LAWS)
def test_calibrate_command_writes_a_config_fragment(tmp_path: Path, capsys, law: str) -> None:
    """rate-impact and threshold on paper A's tests give the shipped sets; weibull (whose
    leave-one-out on paper A's tests is slow) recovers the parameters of model-generated
    tests at one duration, its shape held at the configured value."""
    out = tmp_path / "fit.toml"
    args = ["calibrate", "--law", law, "--out", str(out)]
    expected = SHIPPED[law]
    if law == "weibull":
        data = _model_generated_csv(tmp_path / "tests.csv", law)
        beta = TRUE_VALUES[law]["weibull_beta"]
        args += ["--data", str(data), "--set", "model.layers=6", "--set", "model.cage_steps=12"]
        args += ["--set", f"model.weibull_beta={beta}"]
        expected = TRUE_VALUES[law]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert f"calibration of the {law} law" in printed
    header = next(line for line in printed.splitlines() if "measured_mg" in line).split()
    assert header[-2:] == ["loo_mg", "loo_error"]
    rows = [line.split() for line in printed.splitlines() if re.match(r"\s+\d+\s+\d+ ", line)]
    assert len(rows) == 6
    for row in rows:  # error and leave-one-out error of every test
        assert row[6].endswith("%") and row[8].endswith("%")
        loo = float(row[7])
        assert math.isfinite(loo) and loo >= 0
        assert float(row[8].rstrip("%")) == pytest.approx((loo / float(row[4]) - 1) * 100, abs=0.2)
        # the degenerate threshold fit (model/parameter_sets.py): left out, test 1 (3000 rpm)
        # is predicted nil by the fit to the faster five, whose threshold is above its forces
        assert loo > 0 or (law == "threshold" and row[0] == "1")
    for name in LAW_PARAMETERS[law]:
        assert name in printed
    fragment = tomllib.loads(out.read_text())
    model = fragment["model"]
    assert set(fragment) == {"model"}
    # the surface laws' fragments carry the fit's covariance (docs/model.md 13)
    covariance = ("covariance_coordinates", "covariance", "covariance_dof")
    extra = covariance if law != "threshold" else ()
    assert set(model) == {"damage_law", "bond_strength_N", *LAW_PARAMETERS[law], *extra}
    assert model["damage_law"] == law
    assert model["bond_strength_N"] == pytest.approx(36.8858)
    for name in LAW_PARAMETERS[law]:
        assert model[name] == pytest.approx(expected[name], rel=1e-3, abs=1e-12), name
    # the fragment is a config the commands accept, and it sets the law and its values
    params = params_from_raw(load_config(out), str(out))
    num = params.numerics
    assert num.damage_law == law
    assert num.bond_strength == pytest.approx(36.8858)
    for name in LAW_PARAMETERS[law]:
        assert getattr(num, name) == model[name], name


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            b"test_piece,radial_load_N,speed_rpm,duration_h\n1,2000,3000,3\n",
            "missing column.*wear_mg",
        ),
        (
            (HEADER + "1,2000,fast,3,2\n2,2000,3000,3,2\n").encode(),
            "line 2, column speed_rpm: not a number",
        ),
        (
            (HEADER + "1,2000,3000,3,-2\n2,2000,3000,3,2\n").encode(),
            "line 2, column wear_mg = -2: must be a finite number above 0",
        ),
        ((HEADER + "1,2000,3000,3,2\n").encode(), "at least 2 tests"),
        (
            # rate-impact fits a and b, m held (model.laws)
            (HEADER + "1,2000,3000,3,2\n2,2000,6000,3,8\n").encode(),
            "the rate-impact law fits 2 parameters: it needs at least 3 tests, got 2",
        ),
        (
            (HEADER + "1,2000,3000,3,2\n2,2000,inf,3,2\n3,2500,4000,3,4\n").encode(),
            "line 3, column speed_rpm = inf: must be a finite number",
        ),
        (
            (HEADER + "1,2000,3000,3,nan\n2,2000,3000,3,2\n").encode(),
            "line 2, column wear_mg = nan: must be a finite number",
        ),
        (
            (HEADER + "Prüfling 1,2000,3000,3,2\n2,2000,3000,3,2\n").encode("latin-1"),
            "not UTF-8 text",
        ),
    ],
    ids=[
        "missing-column",
        "not-a-number",
        "negative",
        "one-test",
        "two-tests",
        "inf",
        "nan",
        "latin-1",
    ],
)
def test_bad_test_data_exits_2_with_one_line(tmp_path: Path, capsys, content, message) -> None:
    data = tmp_path / "tests.csv"
    data.write_bytes(content)
    for command in ("calibrate", "validate"):
        assert main([command, "--data", str(data)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1
        assert str(data) in err
        assert re.search(message, err), err


def test_missing_data_file_and_out_folder_exit_2(tmp_path: Path, capsys) -> None:
    assert main(["calibrate", "--data", str(tmp_path / "none.csv")]) == 2
    assert "no such test data file" in capsys.readouterr().err
    assert main(["calibrate", "--out", str(tmp_path / "no" / "fit.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["calibrate", "validate"])
def test_unknown_law_exits_2(capsys, command: str) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--law", "archard"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--law" in err and "invalid choice: 'archard'" in err


# ---------------------------------------------------------------------------------------------
# groovewear validate

TRENDS = (
    "wear rises with speed",
    "wear rises with load",
    "speed matters more than load",
    "contact load highest next to the groove",
    "contact load lowest in the groove",
    "layer maxima fall with depth",
    "groove exit harder than entry",
    "loaded side wears more than the other",
    "wear smooth in load (no step above x1.5)",
)


def _validate(capsys, *args: str) -> tuple[list[list[str]], list[str], str]:
    """(test rows split, trend lines, output) of ``groovewear validate``."""
    assert main(["validate", *args]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    header = next(line for line in lines if "meas_mg" in line).split()
    assert header[:8] == [
        "test",
        "load_N",
        "speed_rpm",
        "meas_mg",
        "model_mg",
        "error",
        "loo_mg",
        "loo_error",
    ]
    # the test table: from its header to its summary (the part split below has rows too)
    start = next(i for i, line in enumerate(lines) if "meas_mg" in line)
    end = next(i for i, line in enumerate(lines) if line.startswith("mean |error|"))
    rows = [line.split() for line in lines[start + 1 : end]]
    trends = [line.strip() for line in lines if line.strip().startswith("[")]
    return rows, trends, out


def _split_rows(out: str) -> list[list[str]]:
    """The rows of validate's part split (docs/model.md 16.6): test, load, speed, the shares of
    the raceway, the entry, the exit and the impacts, and the raceway's plastic ratio."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if "where the predicted wear comes from" in line)
    header = lines[start + 1].split()
    assert header == [
        "test",
        "load_N",
        "speed_rpm",
        "raceway",
        "entry",
        "exit",
        "impacts",
        "yields",
    ]
    return [line.split() for line in lines[start + 2 : start + 8]]


def test_validate_reports_every_test_and_trend(capsys, paper_a) -> None:
    """The default law: every test within 15 %, every left-out test within 25 %, and every
    trend of docs/model.md 13 holds (speed matters more than load, exit harder than entry)."""
    rows, trends, out = _validate(capsys)
    assert "damage law: rate-impact" in out
    assert len(rows) == 6
    for row, test in zip(rows, paper_a, strict=True):
        assert row[0] == test.name
        assert float(row[3]) == pytest.approx(test.wear_mass * 1e6, abs=5e-4)
        error, loo_error = float(row[5].rstrip("%")), float(row[7].rstrip("%"))
        assert abs(error) <= 15.0, row
        assert abs(loo_error) <= 25.0, row
        # the printed errors are those of the printed masses
        assert error == pytest.approx((float(row[4]) / float(row[3]) - 1) * 100, abs=0.1)
        assert loo_error == pytest.approx((float(row[6]) / float(row[3]) - 1) * 100, abs=0.1)
    assert "within 15 %: 6 of 6" in out and "within 25 %: 6 of 6" in out
    assert len(trends) == 9
    assert not any("FAILS" in t for t in trends)
    for trend, claim in zip(trends, TRENDS, strict=True):
        assert trend.startswith(f"[holds] {claim} ("), trend
    exit_entry = next(t for t in trends if "exit harder than entry" in t)
    exit_mg, entry_mg = (
        float(v) for v in re.search(r"exit end edge (\S+) mg, entry (\S+) mg", exit_entry).groups()
    )
    assert exit_mg > entry_mg > 0
    prof = evaluate(STEEL.with_(numerics={"profiles": True}))
    assert exit_mg == pytest.approx(prof.wear_mass_exit_mg, rel=1e-2)
    assert entry_mg == pytest.approx(prof.wear_mass_entry_mg, rel=1e-2)
    # the part split of each test's predicted wear (docs/model.md 16.6), the model's own
    split = _split_rows(out)
    assert [row[0] for row in split] == [t.name for t in paper_a]
    most = []
    for row, test in zip(split, paper_a, strict=True):
        raceway, entry, exit_, impacts = (float(v.rstrip("%")) / 100 for v in row[3:7])
        r = evaluate(params_at(STEEL, test))
        assert raceway == pytest.approx(r.wear_mass_raceway_mg / r.wear_mass_mg, abs=6e-4)
        assert exit_ == pytest.approx(r.wear_mass_exit_mg / r.wear_mass_mg, abs=6e-4)
        assert impacts == pytest.approx(r.wear_mass_impact_mg / r.wear_mass_mg, abs=6e-4)
        assert float(row[7]) == pytest.approx(r.plastic_ratio_raceway, abs=6e-3)
        # the side edges carry next to nothing on 45 steel: the three parts are the wear
        assert raceway + entry + exit_ == pytest.approx(1.0, abs=2e-3)
        assert 0 < impacts <= entry + exit_ + 1e-3
        if r.wear_mass_raceway_mg > 0.5 * r.wear_mass_mg:
            most.append(test.name)
    assert f"the raceway carries most of the wear at {len(most)} of 6 tests" in out


def test_validate_of_the_threshold_law_shows_its_structural_failures(capsys) -> None:
    """docs/model.md 11.3: the threshold law is not a predictor of load effects."""
    rows, trends, out = _validate(capsys, "--law", "threshold")
    assert "damage law: threshold" in out
    assert len(rows) == 6 and len(trends) == 9
    failing = [t for t in trends if t.startswith("[FAILS]")]
    assert any("speed matters more than load" in t for t in failing)
    assert any("wear smooth in load" in t for t in failing)
    # the load tests are over-predicted several fold (test_shipped_threshold_set_is_...)
    assert float(rows[5][5].rstrip("%")) > 500.0
