"""[optimise] validation: every bad table exits 2 with one line before any trial runs."""

from __future__ import annotations

import pytest
from helpers import standin_study, toml_text
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

from groovewear.optimise import SAMPLERS, parse_optimise, scalar_outputs
from groovewear.sweeps.cli import main
from groovewear.sweeps.errors import ConfigError

GOOD = toml_text(
    standin_study(
        {
            "span_deg": (12, 36),
            "width_mm": {"low": 2.0, "high": 3.5, "step": 0.1},
            "edge_radius_mm": {"low": 0.1, "high": 0.5, "log": True},
        },
        [
            {"speed_rpm": 6000, "radial_load_N": 2000, "weight": 0.6},
            {"speed_rpm": 3000, "radial_load_N": 3000, "duration_h": 1.5, "weight": 0.4},
        ],
        n_trials=5,
    )
)


def test_good_table_parses_with_defaults(write_config):
    from groovewear.sweeps.config import load_config

    path = write_config(GOOD, "duty.toml")
    cfg = parse_optimise(load_config(path), str(path))
    assert cfg.objectives == ("wear_mass_mg",)
    assert cfg.directions == ("minimize",)
    assert (cfg.sampler, cfg.seed, cfg.n_trials, cfg.storage) == ("tpe", 0, 5, None)
    assert cfg.study == "duty"  # the config file's stem
    assert cfg.drop_margin_um == 2.0
    assert [c.weight for c in cfg.conditions] == [0.6, 0.4]
    assert [c.duration_h for c in cfg.conditions] == [None, 1.5]
    d = cfg.distributions()
    assert d["groove.span_deg"] == FloatDistribution(12.0, 36.0)
    assert d["groove.width_mm"] == FloatDistribution(2.0, 3.5, step=0.1)
    assert d["groove.edge_radius_mm"] == FloatDistribution(0.1, 0.5, log=True)


def test_integer_keys_and_choices(write_config):
    from groovewear.sweeps.config import load_config

    text = GOOD.replace(
        "[[optimise.conditions]]",
        "[optimise.space.bearing]\nballs = {low = 12, high = 16}\n"
        '[optimise.space.materials]\nring = {choices = ["bearing-steel", "steel-45"]}\n'
        "[[optimise.conditions]]",
        1,
    )
    path = write_config(text)
    d = parse_optimise(load_config(path), str(path)).distributions()
    assert d["bearing.balls"] == IntDistribution(12, 16)
    assert d["materials.ring"] == CategoricalDistribution(("bearing-steel", "steel-45"))


def test_scalar_outputs_are_the_float_scalars():
    names = scalar_outputs()
    assert "wear_mass_mg" in names and "groove_drop_um" in names
    assert "shed_per_layer" not in names  # per layer
    assert "ball_unloaded_in_groove" not in names  # bool


BAD = [
    (
        "low > high",
        ("span_deg = {low = 12, high = 36}", "span_deg = {low = 36, high = 12}"),
        r"optimise\.space\.groove\.span_deg: `low <= high` must hold, but got \(low=36, high=12\)",
    ),
    (
        "unknown parameter path",
        ("span_deg = {low", "spam_deg = {low"),
        r"optimise\.space\.groove\.spam_deg: unknown parameter path 'groove\.spam_deg'; "
        r"allowed in \[groove\]: span_deg, center_deg",
    ),
    (
        "unknown table",
        ("[optimise.space.groove]", "[optimise.space.grove]"),
        r"optimise\.space\.grove: unknown table; allowed: bearing, materials, groove",
    ),
    (
        "high outside the allowed range",
        ("high = 3.5, step", "high = 7.0, step"),
        r"optimise\.space\.groove\.width_mm\.high: 7\.0 is not an allowed design value "
        r"\(groove\.width_mm: must be less than bearing\.ball_diameter_mm",
    ),
    (
        "weight zero",
        ("weight = 0.6", "weight = 0"),
        r"optimise\.conditions\[0\]\.weight: must be > 0, got 0",
    ),
    (
        "weight negative",
        ("weight = 0.4", "weight = -1.0"),
        r"optimise\.conditions\[1\]\.weight: must be > 0, got -1\.0",
    ),
    (
        "condition load negative",
        ("radial_load_N = 3000", "radial_load_N = -5"),
        r"optimise\.conditions\[1\]: operating\.radial_load_N = -5: must be a finite number "
        r"between 0 and 1e6 \(0 excluded\)",
    ),
    (
        "condition missing speed",
        ("speed_rpm = 3000\n", ""),
        r"optimise\.conditions\[1\]\.speed_rpm: required key missing",
    ),
    (
        "unknown sampler",
        ("n_trials = 5", 'n_trials = 5\nsampler = "bayes"'),
        r"optimise\.sampler: unknown sampler 'bayes'; allowed: tpe, nsga2, gp, cmaes, random",
    ),
    (
        "unknown objective",
        ("n_trials = 5", 'n_trials = 5\nobjective = "wear_mg"'),
        r"optimise\.objective: unknown objective 'wear_mg'; allowed: the scalar outputs "
        r"wear_mass_mg, wear_mass_raceway_mg, .*, groove_clearance_margin_um, .*groove_life_h, "
        r".*or clearance_margin_um$",
    ),
    (
        "unknown direction",
        ("n_trials = 5", 'n_trials = 5\ndirection = "down"'),
        r"optimise\.direction: unknown direction 'down'; allowed: minimize, maximize",
    ),
    (
        "several objectives with a single-objective sampler",
        (
            "n_trials = 5",
            'n_trials = 5\nsampler = "cmaes"\nobjectives = ["wear_mass_mg", "groove_drop_um"]\n'
            'directions = ["minimize", "maximize"]',
        ),
        r"optimise\.sampler: 'cmaes' searches one objective; with several objectives use one "
        r"of tpe, nsga2, random",
    ),
    (
        "directions of the wrong length",
        ("n_trials = 5", 'n_trials = 5\nobjectives = ["wear_mass_mg"]\ndirections = []'),
        r"optimise\.directions: must be a list of 1 directions, one per objective",
    ),
    (
        "operating key as a design variable",
        (
            "[optimise.space.groove]",
            "[optimise.space.operating]\nspeed_rpm = {low = 1, high = 2}\n[optimise.space.groove]",
        ),
        r"optimise\.space\.operating\.speed_rpm: set by \[\[optimise\.conditions\]\]",
    ),
    (
        "log with low <= 0",
        ("span_deg = {low = 12, high = 36}", "span_deg = {low = 0, high = 36, log = true}"),
        r"optimise\.space\.groove\.span_deg\.log: a log scale needs low > 0, got low=0",
    ),
    (
        "unknown [optimise] key",
        ("n_trials = 5", "n_trials = 5\ntrials = 4"),
        r"optimise\.trials: unknown key; allowed: objective, objectives",
    ),
    (
        "n_trials zero",
        ("n_trials = 5", "n_trials = 0"),
        r"optimise\.n_trials: must be an integer >= 1, got 0",
    ),
]


@pytest.mark.parametrize("edit, pattern", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_table_raises_one_line(write_config, edit, pattern):
    from groovewear.sweeps.config import load_config

    old, new = edit
    assert old in GOOD
    path = write_config(GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError, match=pattern) as info:
        parse_optimise(load_config(path), str(path))
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(f"{path}: ")


EMPTY_CONDITIONS = GOOD.split("[[optimise.conditions]]")[0]


@pytest.mark.parametrize(
    "text, pattern",
    [
        (
            GOOD.replace("span_deg = {low = 12, high = 36}", "span_deg = {low = 36, high = 12}"),
            "`low <= high` must hold",
        ),
        (
            GOOD.replace("span_deg = {low", "spam_deg = {low"),
            "unknown parameter path 'groove.spam_deg'",
        ),
        (
            EMPTY_CONDITIONS,
            r"optimise\.conditions: empty: give at least one \[\[optimise\.conditions\]\]",
        ),
        (
            GOOD.replace("weight = 0.6", "weight = -0.6"),
            r"optimise\.conditions\[0\]\.weight: must be > 0",
        ),
        (
            GOOD.replace("n_trials = 5", 'n_trials = 5\nsampler = "sobol"'),
            "allowed: " + ", ".join(SAMPLERS),
        ),
        (
            GOOD.replace("n_trials = 5", 'n_trials = 5\nobjective = "x"'),
            "allowed: the scalar outputs wear_mass_mg",
        ),
        ('[model]\nfidelity = "standin"\n', r"\[optimise\]: table missing"),
    ],
    ids=[
        "low>high",
        "unknown path",
        "empty conditions",
        "weight<=0",
        "sampler",
        "objective",
        "no table",
    ],
)
def test_cli_exits_2_with_one_line_before_any_trial(write_config, tmp_path, capsys, text, pattern):
    import re

    path = write_config(text)
    out = tmp_path / "res.nc"
    code = main(["optimise", str(path), "--output", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert re.search(pattern, err), err
    assert err.startswith("groovewear optimise: ")
    assert not list(tmp_path.glob("res*"))  # no storage, no outputs: nothing ran


def test_cli_rejects_bad_options(write_config, tmp_path, capsys):
    path = write_config(GOOD)
    code = main(["optimise", str(path), "--n-trials", "0", "--output", str(tmp_path / "r.nc")])
    assert code == 2
    assert "--n-trials 0: must be >= 1" in capsys.readouterr().err
    code = main(["optimise", str(path), "--output", str(tmp_path / "r.csv")])
    assert code == 2
    assert "must end in .nc" in capsys.readouterr().err


def test_unsupported_fidelity_exits_2(write_config, tmp_path, capsys):
    path = write_config(GOOD.replace('fidelity = "standin"', 'fidelity = "dem"'))
    assert main(["optimise", str(path), "--output", str(tmp_path / "r.nc")]) == 2
    err = capsys.readouterr().err
    assert "model.fidelity: 'dem' is not supported by optimise; allowed: analytic, standin" in err
