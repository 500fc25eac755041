"""The two fidelities side by side (docs/dem.md, Cross-check): model/dem/crosscheck.py and
``groovewear crosscheck``, on a tiny DEM region (seconds a pass)."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from conftest import run_cli_here

from groovewear.model.dem import reduced
from groovewear.model.dem.crosscheck import CASES, OFF_LOAD_LINE, crosscheck_row, format_table
from groovewear.model.parameters import MATERIALS, Params
from groovewear.model.wear import evaluate

#: coarse particles and heavy mass scaling, the default (static) bond strength
TINY = dataclasses.replace(
    reduced(), particle_diameter=50e-6, depth=0.11e-3, mass_scaling=1000.0, pass_bins=5
)
TINY_SET = (
    "--set",
    "model.dem.preset=reduced",
    "--set",
    "model.dem.particle_diameter_mm=0.05",
    "--set",
    "model.dem.depth_mm=0.11",
    "--set",
    "model.dem.mass_scaling=1000",
)


@pytest.fixture(scope="module")
def row_b2000() -> dict:
    case = next(c for c in CASES if c.key == "b2000")
    return crosscheck_row(case, Params(), TINY)


def test_the_cases_are_paper_a_test_4_and_paper_b_loads():
    assert [(c.radial_load, c.speed, c.ring) for c in CASES] == [
        (2000.0, 6000.0, "steel-45"),
        (1000.0, 6000.0, "bearing-steel"),
        (1500.0, 6000.0, "bearing-steel"),
        (2000.0, 6000.0, "bearing-steel"),
    ]
    assert [c.center_deg for c in OFF_LOAD_LINE] == [-10.0, 10.0]
    p = CASES[0].params(Params(), TINY)
    assert p.ring == MATERIALS["steel-45"] and p.operating.radial_load == 2000.0
    assert OFF_LOAD_LINE[1].params(Params(), None).groove.center == pytest.approx(
        math.radians(10.0)
    )


def test_row_holds_both_fidelities_on_the_same_footing(row_b2000):
    r = row_b2000
    assert r["dem_status"] == "ok" and r["analytic_status"] == "ok"
    # the analytic side is model.evaluate's removal per pass (docs/model.md 11.1)
    a = evaluate(Params())
    assert r["removal_per_pass_exit"] == a.removal_per_pass_exit
    assert r["analytic_exit_entry"] == pytest.approx(
        a.removal_per_pass_exit / a.removal_per_pass_entry, rel=1e-12
    )
    assert r["analytic_passes_per_particle_entry"] == pytest.approx(
        1.0 / a.removal_per_pass_entry, rel=1e-12
    )
    # without the impact term the two end edges remove alike (both carry Q(psi_g -+ theta/2))
    qs_exit = a.removal_per_pass_exit - a.removal_per_pass_impact_exit
    qs_entry = a.removal_per_pass_entry - a.removal_per_pass_impact_entry
    assert r["analytic_qs_exit_entry"] == pytest.approx(qs_exit / qs_entry, rel=1e-12)
    assert r["analytic_qs_exit_entry"] == pytest.approx(1.0, rel=0.05)
    # the most loaded column of the law: 1 / (a (F1 / F_b)^m) passes per layer (11.1)
    n = Params().numerics
    f1 = a.max_force_per_layer_N[0]
    expected = 1.0 / (n.rate_coefficient * (f1 / a.bond_strength_N) ** n.rate_exponent)
    assert r["analytic_passes_first_layer"] == pytest.approx(expected, rel=1e-12)
    # 1e7 to 1e8 passes at the defaults (the bearing-steel ring's bond, docs/model.md 16.4)
    assert 1e6 < r["analytic_passes_first_layer"] < 1e9
    # the DEM side: damage positive where the ball touches the end edges, loaded side first
    assert r["damage_entry"] > 0 and r["damage_exit"] > 0
    assert r["damage_loaded"] > r["damage_other"]
    assert r["dem_exit_entry"] == pytest.approx(r["damage_exit"] / r["damage_entry"], rel=1e-12)
    assert r["passes_to_break_entry"] * r["damage_entry"] >= 1.0  # sum >= largest
    assert r["friction_work_entry_J"] > 0 and r["impulse_exit_N_s"] > 0
    assert r["particles"] > 0 and r["steps"] > 0 and r["cpu_time_s"] > 0
    table = format_table([r])
    assert "paper B 2000 N" in table and f"{r['dem_exit_entry']:.3g}" in table


def test_crosscheck_command_prints_json_rows():
    # in this process (its output, not its process, is under test; no numba reload)
    proc = run_cli_here("crosscheck", *TINY_SET, "--case", "b2000", "--json")
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(proc.stdout)
    assert row["key"] == "b2000"
    assert row["particles"] < 10_000  # the tiny region (5.8k), not paper B's (53.7k)
    assert row["damage_entry"] > 0 and row["analytic_exit_entry"] > 1.0
