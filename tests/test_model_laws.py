"""The damage laws' registry (issue 21 item 7; model/laws.py, docs/model.md 11 "The laws'
registry"): each law declared once, and the config, the Numerics defaults, the calibration, the
uncertainty draws, the commands and the docs reading it rather than copies of it."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from groovewear.model import Params, calibration, damage, evaluate, laws, parameter_sets
from groovewear.model.calibration import SurfaceTest, fit_surface_tests, predict
from groovewear.model.outputs import output_specs
from groovewear.model.parameters import Numerics
from groovewear.model.uncertainty import draw_values, law_distribution
from groovewear.sweeps.cli import main
from groovewear.sweeps.config import params_from_raw, validate_design
from groovewear.sweeps.errors import ConfigError
from groovewear.sweeps.registry import KEY_LONG_NAMES
from groovewear.sweeps.tables import ModelTable

REPO = Path(__file__).resolve().parent.parent
NAMES = laws.names()
PARAMETERS = [(law, p) for law in NAMES for p in laws.get(law).parameters]
PARAMETER_IDS = [f"{law}-{p.key}" for law, p in PARAMETERS]


def test_the_registry_holds_the_three_laws_of_docs_section_11() -> None:
    assert NAMES == ("rate-impact", "weibull", "threshold")
    assert laws.DEFAULT_LAW == "rate-impact" == Numerics().damage_law
    assert [laws.get(n).section for n in NAMES] == ["11.1", "11.2", "11.3"]
    with pytest.raises(ValueError, match="'archard': not a registered law; allowed: rate-impact"):
        laws.get("archard")


# ---------------------------------------------------------------------------------------------
# each parameter: bounds, fit coordinates, defaults


@pytest.mark.parametrize(("law", "p"), PARAMETERS, ids=PARAMETER_IDS)
def test_every_default_lies_inside_the_fits_bounds_and_the_configs_range(law, p) -> None:
    spec = laws.get(law)
    value = spec.default(p.key)
    lo, hi = p.fit_bounds
    x = p.to_fit(value)
    if lo <= x <= hi:
        pass
    else:
        # weibull's b: the fit drove it to its bound and set it to 0 (docs/model.md 13); it is
        # then held, with no variance, so the draws never see the bound
        assert (law, p.key, value) == ("weibull", "impact_coefficient", 0.0)
        i = spec.keys.index(p.key)
        cov = np.array(spec.covariance["covariance"])
        assert np.all(cov[i] == 0.0) and np.all(cov[:, i] == 0.0)
    v_lo, v_hi = p.valid
    assert (value >= v_lo if p.lower_included else value > v_lo) and value <= v_hi


@pytest.mark.parametrize(("law", "p"), PARAMETERS, ids=PARAMETER_IDS)
def test_fit_coordinates_round_trip(law, p) -> None:
    lo, hi = (max(b, -60.0) if math.isinf(b) and b < 0 else min(b, 60.0) for b in p.fit_bounds)
    for x in np.linspace(lo, hi, 41):
        back = p.to_fit(p.from_fit(x))
        assert back == pytest.approx(x, rel=1e-15, abs=1e-15)
    value = laws.get(law).default(p.key)
    # back to the value: exp carries the rounding of ln v, |ln v| eps relative (4e-15 at N_0 1e7)
    assert p.from_fit(p.to_fit(value)) == pytest.approx(value, rel=1e-14, abs=0.0)
    assert p.coordinate == {"log": "ln_", "inverse": "inv_", "linear": ""}[p.scale] + p.key


def test_a_key_shared_by_laws_is_one_declaration_and_a_key_means_one_thing() -> None:
    seen: dict[str, laws.LawParameter] = {}
    for _, p in PARAMETERS:
        assert seen.setdefault(p.key, p) == p
    assert laws.get("rate-impact").uses_impact and laws.get("weibull").uses_impact
    for law in NAMES:
        spec = laws.get(law)
        assert ("impact_coefficient" in spec.keys) == spec.uses_impact


def test_numerics_and_the_config_take_their_defaults_and_ranges_from_the_registry() -> None:
    n = Numerics()
    table = ModelTable()
    for key in laws.parameter_keys():
        if key == "impact_coefficient":  # None: the chosen law's (below)
            continue
        assert getattr(n, key) == laws.default(key)
        assert getattr(table, key) == laws.default(key)
        fld = ModelTable.model_fields[key]
        p = laws.parameter(key)
        bounds = {
            name: getattr(m, name) for m in fld.metadata for name in ("gt", "ge", "le")
            if getattr(m, name, None) is not None
        }  # fmt: skip
        assert bounds == {
            "ge" if p.lower_included else "gt": p.valid[0],
            **({"le": p.valid[1]} if math.isfinite(p.valid[1]) else {}),
        }
        assert KEY_LONG_NAMES[f"model.{key}"] == p.long_name
    for law in NAMES:
        expected = laws.get(law if laws.get(law).uses_impact else laws.DEFAULT_LAW)
        b = expected.default("impact_coefficient")
        assert Numerics(damage_law=law).impact_coefficient_used == b
        resolved = validate_design({"model": {"damage_law": law}}).model
        assert resolved.impact_coefficient == b
        assert laws.get(law).values(params_from_raw({"model": {"damage_law": law}}).numerics) == (
            tuple(laws.get(law).default(k) for k in laws.get(law).keys)
        )


def test_the_shipped_sets_and_covariances_are_the_registrys() -> None:
    assert laws.get("rate-impact").parameter_set is parameter_sets.PAPER_A_RATE_IMPACT
    assert laws.get("weibull").parameter_set is parameter_sets.PAPER_A_WEIBULL
    assert laws.get("threshold").parameter_set is parameter_sets.PAPER_A_FATIGUE
    for law, shipped in parameter_sets.SHIPPED_COVARIANCE.items():
        spec = laws.get(law)
        assert spec.covariance is shipped
        assert tuple(shipped["coordinates"]) == spec.coordinates
        p = len(spec.keys)
        assert np.array(shipped["covariance"]).shape == (p, p)
    assert {n for n in NAMES if laws.get(n).covariance} == set(parameter_sets.SHIPPED_COVARIANCE)


# ---------------------------------------------------------------------------------------------
# the config and the commands accept exactly the registered names


@pytest.mark.parametrize("law", NAMES)
def test_the_config_accepts_every_registered_law(law: str) -> None:
    assert params_from_raw({"model": {"damage_law": law}}).numerics.damage_law == law


def test_the_config_rejects_any_other_law_in_one_line_naming_the_registered_ones() -> None:
    with pytest.raises(ConfigError) as info:
        params_from_raw({"model": {"damage_law": "archard"}}, "c.toml")
    message = str(info.value)
    assert "\n" not in message and "model.damage_law" in message and "archard" in message
    for name in NAMES:
        assert repr(name) in message


@pytest.mark.parametrize("command", ["calibrate", "validate"])
def test_the_commands_law_choices_are_the_registered_names(capsys, command: str) -> None:
    with pytest.raises(SystemExit) as info:
        main([command, "--law", "archard"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "choose from " + ", ".join(repr(n) for n in NAMES) in err


# ---------------------------------------------------------------------------------------------
# the calibration and the draws read the registry, not copies of it


def _with_bounds(monkeypatch, law: str, key: str, bounds: tuple[float, float]) -> None:
    spec = laws.get(law)
    params = tuple(replace(p, fit_bounds=bounds) if p.key == key else p for p in spec.parameters)
    monkeypatch.setitem(laws.LAWS, law, replace(spec, parameters=params))


def test_the_uncertainty_draws_are_truncated_to_the_registrys_bounds(monkeypatch) -> None:
    # b, a drawn coordinate (m is held, model.laws: no variance): ln b = ln 1.52 +- 0.19
    numerics = Numerics(uncertainty_samples=256)
    spec = laws.get("rate-impact")
    k = spec.keys.index("impact_coefficient")
    assert spec.default("impact_coefficient") < 1.7
    free = draw_values(law_distribution(numerics), 256, seed=1)[:, k]
    assert free.max() > 1.7  # the shipped bounds let b spread past 1.7
    lower = spec.bounds[0][k]
    _with_bounds(monkeypatch, "rate-impact", "impact_coefficient", (lower, math.log(1.7)))
    dist = law_distribution(numerics)
    assert dist.upper[k] == math.log(1.7)
    bounded = draw_values(dist, 256, seed=1)[:, k]
    assert bounded.max() < 1.7 and bounded.min() > 0.0


def _synthetic_tests(values: tuple[float, float, float]) -> tuple[list[SurfaceTest], np.ndarray]:
    """Six tests of made-up surface columns (no force field) and their rate-impact wear."""
    rng = np.random.default_rng(4)
    data = [
        SurfaceTest(
            force=rng.uniform(5.0, 40.0, 300) * s,
            weight=rng.uniform(1.0, 50.0, 300),
            impact_energy=1e-6 * s**2,
            cycles=3e6 * s,
            particle_mass=4e-12,
            F_b=36.8858,
        )
        for s in (0.8, 1.0, 1.2, 1.4, 1.6, 1.9)
    ]
    return data, np.array([predict("rate-impact", values, t) for t in data])


def test_the_calibration_fits_within_the_registrys_bounds(monkeypatch) -> None:
    truth = (5e-8, 3.0, 1.5)
    data, measured = _synthetic_tests(truth)
    free = fit_surface_tests("rate-impact", data, measured, 36.8858, leave_one_out=False)
    assert free.values == pytest.approx(truth, rel=1e-5)  # noise-free: recovered
    _with_bounds(monkeypatch, "rate-impact", "rate_exponent", (0.05, 2.0))
    bounded = fit_surface_tests("rate-impact", data, measured, 36.8858, leave_one_out=False)
    assert bounded.values[1] == pytest.approx(2.0, abs=1e-6)  # held at the registry's bound
    assert bounded.rms_log_error > 1e-3


def test_a_law_added_to_the_registry_alone_reaches_the_calibration_and_the_model(
    monkeypatch,
) -> None:
    """A copy of rate-impact registered as "miner", with no starts of its own: the
    calibration's keys and fit, and the model's laws, see it without any other change."""
    spec = replace(laws.get("rate-impact"), name="miner", starts=None, covariance=None)
    monkeypatch.setitem(laws.LAWS, "miner", spec)
    assert calibration.LAW_PARAMETERS["miner"] == spec.keys
    assert damage.LAWS["miner"] is damage.rate_impact
    truth = (5e-8, 3.0, 1.5)
    data, measured = _synthetic_tests(truth)
    fit = fit_surface_tests("miner", data, measured, 36.8858, leave_one_out=False)
    assert fit.values == pytest.approx(truth, rel=1e-5)
    assert calibration.fit_coordinates("miner") == spec.coordinates
    with pytest.raises(ValueError, match="no calibrated covariance"):
        law_distribution(Numerics(damage_law="miner", uncertainty_samples=4))


# ---------------------------------------------------------------------------------------------
# every law's contract: every output at the default point


@pytest.mark.parametrize("law", NAMES)
def test_every_law_fills_every_output_at_the_default_point(law: str) -> None:
    result = evaluate(Params().with_(numerics={"damage_law": law}))
    assert result.status == "ok"
    for spec in output_specs(profiles=False):
        value = getattr(result, spec.name)
        assert value is not None, spec.name
        if spec.dtype == "bool":
            continue
        array = np.asarray(value, float)
        assert array.ndim == len(spec.dims), spec.name
        assert array.size > 0 and np.all(np.isfinite(array)), spec.name
    spec = laws.get(law)
    # a surface law wears every loaded column; the threshold law may shed nothing (bearing steel)
    assert result.wear_mass_mg > 0 if spec.surface else result.wear_mass_mg >= 0
    assert result.wear_mass_mg == pytest.approx(
        result.wear_mass_raceway_mg + result.wear_mass_groove_mg, rel=1e-12, abs=1e-300
    )
    # the impacts remove material exactly for the laws that declare them, with a b > 0
    b = Numerics(damage_law=law).impact_coefficient_used
    assert (result.wear_mass_impact_mg > 0) == (spec.uses_impact and b > 0)


# ---------------------------------------------------------------------------------------------
# the docs' table


def _docs_table() -> dict[str, list[str]]:
    text = (REPO / "docs" / "model.md").read_text(encoding="utf-8")
    section = text.split("### The laws' registry (`laws.py`)", 1)[1].split("\n### ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    return {
        re.findall(r"`([^`]+)`", r)[0]: [c.strip() for c in r.strip("|").split("|")] for r in rows
    }


def _bound_text(b: float) -> str:
    return "inf" if b == math.inf else "-inf" if b == -math.inf else f"{b:g}"


def test_the_docs_table_of_the_laws_is_the_registry() -> None:
    table = _docs_table()
    assert tuple(table) == NAMES
    for name, (_, section, keys, coords, bounds, impacts, sets) in table.items():
        spec = laws.get(name)
        assert section == spec.section
        assert keys == ", ".join(f"`{p.key}` ({p.symbol}, {p.units})" for p in spec.parameters), (
            name
        )
        assert coords == ", ".join(f"`{c}`" for c in spec.coordinates), name
        assert bounds == ", ".join(
            f"[{_bound_text(p.fit_bounds[0])}, {_bound_text(p.fit_bounds[1])}]"
            for p in spec.parameters
        ), name
        assert impacts == ("yes" if spec.uses_impact else "no")
        named = [getattr(parameter_sets, s) for s in re.findall(r"`([^`]+)`", sets)]
        assert named[0] is spec.parameter_set
        assert (named[1] if len(named) > 1 else None) is spec.covariance
