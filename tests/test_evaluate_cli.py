"""``groovewear evaluate CONFIG [--set PATH=VALUE] [--json]`` (README "Commands", issue 2)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from groovewear.model import MATERIALS, Params, evaluate
from groovewear.model.outputs import output_specs
from groovewear.sweeps.cli import main

# reduced numerics where the test's point is the command, not the numbers
FAST_SET = ["--set", "model.layers=3", "--set", "model.cage_steps=6"]


def write(tmp_path: Path, text: str, name: str = "config.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["evaluate", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_empty_config_prints_every_output_with_its_unit(tmp_path, capsys) -> None:
    code, out, err = run(capsys, str(write(tmp_path, "")))
    assert code == 0, err
    point, lines = out.splitlines()[:2], out.splitlines()[2:]  # the point echoed first
    assert point[0].startswith("point [operating]: speed_rpm = 6000, radial_load_N = 2000")
    assert point[1].startswith("point [groove]: span_deg = 24,")
    assert lines[0] == "status: ok"
    specs = output_specs(profiles=False)
    assert len(lines) == 1 + len(specs)
    expected = evaluate(Params())  # the empty config is the papers' test point
    for spec, line in zip(specs, lines[1:], strict=True):
        name, rest = line.split(maxsplit=1)
        assert name == spec.name
        assert f"[{spec.units}]" in rest
        assert spec.long_name in rest
        if spec.dims == () and spec.dtype == "f8":
            shown = float(rest.split()[0])
            assert shown == pytest.approx(getattr(expected, spec.name), rel=1e-5, abs=1e-12)


def test_json_output_parses_and_matches_the_model(tmp_path, capsys) -> None:
    config = write(tmp_path, "[operating]\nspeed_rpm = 3000\n")
    code, out, err = run(capsys, str(config), "--json", *FAST_SET)
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "ok" and data["message"] == ""
    specs = output_specs(profiles=False)
    assert set(data) == {"point", "status", "message", *(s.name for s in specs)}
    assert data["point"]["operating"]["speed_rpm"] == 3000
    expected = evaluate(
        Params().with_(operating={"speed": 3000.0}, numerics={"layers": 3, "cage_steps": 6})
    )
    for spec in specs:
        entry = data[spec.name]
        assert entry["units"] == spec.units
        assert entry["long_name"] == spec.long_name
        value = getattr(expected, spec.name)
        if spec.dims:
            assert entry["value"] == pytest.approx(list(value), rel=1e-12)
        elif spec.dtype == "bool":
            assert entry["value"] is bool(value)
        else:
            assert entry["value"] == pytest.approx(value, rel=1e-12)


def test_set_overrides_a_config_value(tmp_path, capsys) -> None:
    config = write(tmp_path, "[groove]\nspan_deg = 24\n")
    code, out, _ = run(capsys, str(config), "--json", "--set", "groove.width_mm=2.5", *FAST_SET)
    assert code == 0
    drop = json.loads(out)["groove_drop_um"]["value"]
    R, ro, w = 3.175, 3.38, 2.5
    expected = (R - math.sqrt(R**2 - w**2 / 4) - (ro - math.sqrt(ro**2 - w**2 / 4))) * 1e3
    assert drop == pytest.approx(expected, rel=1e-9)


def test_config_units_become_the_model_si_inputs(tmp_path, capsys) -> None:
    text = (
        "[bearing]\ncontact_angle_deg = 10\nclearance_um = 4\n"
        '[materials]\nring = "steel-45"\n'
        "[groove]\nspan_deg = 30\ncenter_deg = 5\nwidth_mm = 2.8\nedge_radius_mm = 0.3\n"
        "[operating]\nspeed_rpm = 4000\nradial_load_N = 2500\nduration_h = 2\n"
        "[model]\nlayers = 4\ncage_steps = 6\nbond_strength_N = 30\n"
    )
    code, out, err = run(capsys, str(write(tmp_path, text)), "--json")
    assert code == 0, err
    data = json.loads(out)
    expected = evaluate(
        Params(ring=MATERIALS["steel-45"]).with_(
            bearing={"contact_angle": math.radians(10.0), "clearance": 4e-6},
            groove={
                "span": math.radians(30.0),
                "center": math.radians(5.0),
                "width": 2.8e-3,
                "edge_radius": 0.3e-3,
            },
            operating={"speed": 4000.0, "radial_load": 2500.0, "duration": 7200.0},
            numerics={"layers": 4, "cage_steps": 6, "bond_strength": 30.0},
        )
    )
    for name in (
        "wear_mass_mg",
        "cycles",
        "max_contact_load_N",
        "end_edge_load_entry_N",
        "end_edge_load_exit_N",
        "groove_drop_um",
        "bond_strength_N",
        "threshold_N",
    ):
        assert data[name]["value"] == pytest.approx(getattr(expected, name), rel=1e-12), name
    assert data["shed_per_layer"]["value"] == pytest.approx(list(expected.shed_per_layer))


def test_profiles_add_the_profile_outputs(tmp_path, capsys) -> None:
    code, out, _ = run(
        capsys, str(write(tmp_path, "")), "--json", "--set", "model.profiles=true", *FAST_SET
    )
    assert code == 0
    data = json.loads(out)
    assert {s.name for s in output_specs(profiles=True)} <= set(data)
    assert len(data["contact_load_N"]["value"]) == 720


def test_infeasible_design_exits_0_with_the_reason(tmp_path, capsys) -> None:
    # a valid config whose ball reaches the recess floor: a result, not an input error
    code, out, _ = run(capsys, str(write(tmp_path, "[groove]\ndepth_mm = 0.01\n")), *FAST_SET)
    assert code == 0
    assert out.splitlines()[2].startswith("status: infeasible (")  # after the point's 2 lines
    assert "floor" in out.splitlines()[2]


#: a config file's text that evaluate refuses, and its message (a pattern)
BAD_CONFIGS = {
    "unknown table": ("[spam]\nx = 1\n", r"unknown table \[spam\]"),
    "unknown key": (
        "[groove]\nspam_deg = 3\n",
        r"groove\.spam_deg: unknown key; allowed: span_deg",
    ),
    "wrong type": ('[operating]\nspeed_rpm = "fast"\n', r"operating\.speed_rpm: .*number"),
    "negative load": (
        "[operating]\nradial_load_N = -100\n",
        r"operating\.radial_load_N = -100: must be a finite number between 0 and 1e6 \(0 excluded\)",
    ),
    "width >= ball diameter": (
        "[groove]\nwidth_mm = 6.35\n",
        r"groove\.width_mm: must be less than bearing\.ball_diameter_mm",
    ),
    "bad material name": (
        '[materials]\nring = "steel-99"\n',
        r"materials\.ring: expected one of .*steel-45",
    ),
    "material table missing a key": (
        "[materials]\nring = {E_GPa = 200, nu = 0.3}\n",
        r"materials\.ring\.density_kg_m3: required key missing",
    ),
    "layers not integer": ("[model]\nlayers = 2.5\n", r"model\.layers: .*integer"),
    "profiles not bool": ("[model]\nprofiles = 1\n", r"model\.profiles: .*boolean"),
    "table as a value": ("groove = 3\n", "'groove' must be a table"),
    "contact angle out of range": (
        "[bearing]\ncontact_angle_deg = 75\n",
        r"bearing\.contact_angle_deg = 75: must be a finite number between 0 and 60 \(60 excluded\)",
    ),
    "curvature below ball radius": (
        "[bearing]\nouter_curvature_mm = 3.0\n",
        r"bearing\.outer_curvature_mm: must exceed the ball radius",
    ),
    "bad fidelity": ('[model]\nfidelity = "exact"\n', r"model\.fidelity: .*analytic"),
    "negative duration": (
        "[operating]\nduration_h = -1\n",
        r"operating\.duration_h = -1: must be a finite number between 0 and 1e6",
    ),
    "invalid TOML": ("[groove\nwidth_mm = 3\n", "not valid TOML"),
}

#: options that evaluate refuses (with an empty config), and their message
BAD_OPTIONS = {
    "set without =": ("--set groove.span_deg", r"--set groove\.span_deg: expected PATH=VALUE"),
    "set unknown key": ("--set groove.spam=1", r"groove\.spam: unknown key"),
    "set wrong type": ("--set operating.speed_rpm=fast", r"operating\.speed_rpm: .*number"),
    "plot not png": ("--plot out.pdf", r"--plot out\.pdf: the plot file must end in \.png"),
}

#: each case: (the config's text, the options, the message)
BAD_INPUTS = {
    **{case: (text, [], pattern) for case, (text, pattern) in BAD_CONFIGS.items()},
    **{case: ("", options.split(), pattern) for case, (options, pattern) in BAD_OPTIONS.items()},
}


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line_naming_the_key(
    tmp_path, capsys, monkeypatch, case: str
) -> None:
    text, extra, pattern = BAD_INPUTS[case]
    # rejected before any computation: the model is never called
    from groovewear import model

    def refuse(*args, **kwargs):
        raise AssertionError("the model was evaluated for a bad config")

    monkeypatch.setattr(model, "evaluate", refuse)
    config = write(tmp_path, text)
    code, out, err = run(capsys, str(config), *extra)
    assert code == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("groovewear evaluate: ")
    assert re.search(pattern, err), err
    if text and case not in ("invalid TOML",):
        assert str(config) in err  # the message names the file


def test_infeasible_json_reports_missing_values_as_null(tmp_path, capsys) -> None:
    code, out, _ = run(
        capsys, str(write(tmp_path, "[groove]\ndepth_mm = 0.01\n")), "--json", *FAST_SET
    )
    assert code == 0
    data = json.loads(out)
    assert data["status"] == "infeasible"
    assert "floor" in data["message"]
    assert data["wear_mass_mg"]["value"] is None
    assert data["shed_per_layer"]["value"] == [None, None, None]


def test_missing_file_exits_2(tmp_path, capsys) -> None:
    missing = tmp_path / "nope.toml"
    code, out, err = run(capsys, str(missing))
    assert code == 2 and out == ""
    assert err == f"groovewear evaluate: {missing}: no such config file\n"


def test_bad_option_exits_2_with_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["evaluate"])  # no config
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "config" in err


# ---------------------------------------------------------------------------------------------
# the installed command, as a user runs it


def _groovewear(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "groovewear.sweeps.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[1],
    )


def test_subprocess_json(tmp_path) -> None:
    proc = _groovewear("evaluate", str(write(tmp_path, "")), "--json", *FAST_SET)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["status"] == "ok"
    assert data["wear_mass_mg"]["units"] == "mg"
    assert data["wear_mass_mg"]["value"] >= 0.0


def test_subprocess_bad_input(tmp_path) -> None:
    pattern = "groove.width_mm"
    proc = _groovewear("evaluate", str(write(tmp_path, "[groove]\nwidth_mm = 7\n")))
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and pattern in lines[0]
    assert "Traceback" not in proc.stderr
