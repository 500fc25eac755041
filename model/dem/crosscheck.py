"""The two fidelities side by side (docs/dem.md, Cross-check): the analytic model's expected
removal per ball pass at the groove's end edges and side edges (docs/model.md 11.1, 12) and the
DEM's per-pass bond damage in the same regions (docs/dem.md, Damage), as exit : entry and
loaded : other ratios, with the DEM's own figures (particles, steps, CPU time) and the ball's
contact record at the two end edges (friction work, impulse: paper B's "impact friction").

:func:`crosscheck_rows` runs the cases (one DEM pass each), :func:`format_table` prints them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from groovewear.model.dem.outputs import DemResult
from groovewear.model.dem.parameters import DemParams
from groovewear.model.dem.simulate import evaluate_dem
from groovewear.model.parameters import MATERIALS, Params


@dataclass(frozen=True)
class Case:
    """One operating point of the cross-check.

    Attributes
    ----------
    key : short name (``groovewear crosscheck --case KEY``); name : label
    radial_load : Fr [N]; speed : inner ring speed [rpm]
    ring : ring material's name (model.parameters.MATERIALS)
    center_deg : the groove's centre psi_g from the load line [deg]
    """

    key: str
    name: str
    radial_load: float
    speed: float
    ring: str = "bearing-steel"
    center_deg: float = 0.0

    def params(self, base: Params, dem: DemParams | None) -> Params:
        """``base`` at this case's operating point, ring and groove position."""
        p = base.with_(
            operating={"radial_load": self.radial_load, "speed": self.speed},
            groove={"center": math.radians(self.center_deg)},
        )
        return replace(p, ring=MATERIALS[self.ring], dem=dem)


#: paper A's test 4 (45 steel rings, 2000 N, 6000 rpm) and paper B's loads at 6000 rpm
CASES: tuple[Case, ...] = (
    Case("a4", "paper A test 4", 2000.0, 6000.0, ring="steel-45"),
    Case("b1000", "paper B 1000 N", 1000.0, 6000.0),
    Case("b1500", "paper B 1500 N", 1500.0, 6000.0),
    Case("b2000", "paper B 2000 N", 2000.0, 6000.0),
)
#: the groove off the load line (paper B's 2000 N, 6000 rpm): the two end edges carry
#: different loads (docs/model.md 6)
OFF_LOAD_LINE: tuple[Case, ...] = (
    Case("centre-10", "2000 N, centre -10 deg", 2000.0, 6000.0, center_deg=-10.0),
    Case("centre+10", "2000 N, centre +10 deg", 2000.0, 6000.0, center_deg=10.0),
)

#: the analytic outputs compared (docs/model.md 12)
ANALYTIC_KEYS = (
    "removal_per_pass_entry",
    "removal_per_pass_exit",
    "removal_per_pass_side_loaded",
    "removal_per_pass_side_other",
)


def _ratio(a: float, b: float) -> float:
    """a / b; inf for b = 0 < a, nan for 0 / 0 or a missing value."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.nan
    if b == 0.0:
        return math.inf if a > 0 else math.nan
    return a / b


def crosscheck_row(case: Case, base: Params, dem: DemParams | None = None) -> dict[str, Any]:
    """Both fidelities at one case.

    Parameters
    ----------
    case : the operating point
    base : the other parameters (damage law, numerics, bearing)
    dem : the DEM's constants (None: paper B's region, :class:`DemParams`)

    Returns
    -------
    dict: the case, the analytic removal per pass (entry, exit, loaded, other) and its ratios
    and passes per removed particle at each end, the DEM's damage by region and side with
    its ratios and passes to the first break, broken bonds, the end edges' friction work and
    impulse, particles, steps, CPU time, status.
    """
    from groovewear.model.wear import evaluate

    params = case.params(base, dem or base.dem or DemParams())
    a = evaluate(replace(params, dem=None))
    d: DemResult = evaluate_dem(params)
    ana = {k: float(getattr(a, k)) for k in ANALYTIC_KEYS}
    # the quasi-static part of each end's removal (without the impact term b N E, 11.1)
    qs_entry = ana["removal_per_pass_entry"] - float(a.removal_per_pass_impact_entry)
    qs_exit = ana["removal_per_pass_exit"] - float(a.removal_per_pass_impact_exit)
    # the law's most loaded column: n_c per pass = a (F1 / F_b)^m (docs/model.md 11.1)
    rate, m = params.numerics.rate_coefficient, params.numerics.rate_exponent
    f1 = float(a.max_force_per_layer_N[0]) if a.max_force_per_layer_N is not None else math.nan
    column_rate = rate * (f1 / float(a.bond_strength_N)) ** m
    d_max = max(d.damage_max_region[0], d.damage_max_region[2]) if d.status == "ok" else math.nan
    work = d.ball_friction_work_region_J
    imp = d.ball_impulse_region_N_s

    def region(x: Any, k: int) -> float:
        return float(x[k]) if x is not None else math.nan

    row = {
        "key": case.key,
        "case": case.name,
        "radial_load_N": case.radial_load,
        "speed_rpm": case.speed,
        "ring": case.ring,
        "center_deg": case.center_deg,
        "analytic_status": a.status,
        **ana,
        "analytic_exit_entry": _ratio(ana["removal_per_pass_exit"], ana["removal_per_pass_entry"]),
        "analytic_loaded_other": _ratio(
            ana["removal_per_pass_side_loaded"], ana["removal_per_pass_side_other"]
        ),
        "analytic_qs_exit_entry": _ratio(qs_exit, qs_entry),
        "analytic_passes_first_layer": _ratio(1.0, column_rate),
        "analytic_passes_per_particle_entry": _ratio(1.0, ana["removal_per_pass_entry"]),
        "analytic_passes_per_particle_exit": _ratio(1.0, ana["removal_per_pass_exit"]),
        "dem_status": d.status,
        "damage_entry": d.damage_entry,
        "damage_exit": d.damage_exit,
        "damage_loaded": d.damage_loaded,
        "damage_other": d.damage_other,
        "dem_exit_entry": _ratio(d.damage_exit, d.damage_entry),
        "dem_loaded_other": _ratio(d.damage_loaded, d.damage_other),
        "passes_to_break_entry": d.passes_to_break_entry,
        "passes_to_break_exit": d.passes_to_break_exit,
        # the same law's rate coefficient on the DEM's largest end-edge damage: 1 / (a D)
        "dem_passes_first_layer": _ratio(1.0, rate * d_max),
        "broken_bonds_entry": d.broken_bonds_entry,
        "broken_bonds_exit": d.broken_bonds_exit,
        "friction_work_entry_J": region(work, 0),
        "friction_work_exit_J": region(work, 2),
        "impulse_entry_N_s": region(imp, 0),
        "impulse_exit_N_s": region(imp, 2),
        "friction_exit_entry": _ratio(region(work, 2), region(work, 0)),
        "impulse_exit_entry": _ratio(region(imp, 2), region(imp, 0)),
        "inner_ring_load_entry_N": d.inner_ring_load_entry_N,
        "inner_ring_load_exit_N": d.inner_ring_load_exit_N,
        "particles": d.particles,
        "steps": d.steps,
        "cpu_time_s": d.cpu_time_s,
    }
    return {k: v if isinstance(v, str) else float(v) for k, v in row.items()}


def crosscheck_rows(
    base: Params | None = None,
    dem: DemParams | None = None,
    cases: tuple[Case, ...] = CASES + OFF_LOAD_LINE,
) -> list[dict[str, Any]]:
    """:func:`crosscheck_row` for every case (one DEM pass each: minutes at paper B's region)."""
    base = base or Params()
    return [crosscheck_row(case, base, dem) for case in cases]


def _g(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}" if math.isfinite(x) else ("inf" if x == math.inf else "-")


def format_table(rows: list[dict[str, Any]]) -> str:
    """The rows as two text tables: the ratios of both fidelities with the DEM's figures, and
    the end edges' loads, contact record and passes to the first break."""
    head = (
        f"{'case':<24} {'exit:entry':>10} {'':>11} {'':>8} {'loaded:other':>12} {'':>8} "
        f"{'particles':>9} {'steps':>7} {'CPU s':>6}\n"
        f"{'':<24} {'analytic':>10} {'(no impact)':>11} {'DEM':>8} {'analytic':>12} {'DEM':>8}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['case']:<24} {_g(r['analytic_exit_entry']):>10} "
            f"{_g(r['analytic_qs_exit_entry']):>11} {_g(r['dem_exit_entry']):>8} "
            f"{_g(r['analytic_loaded_other']):>12} {_g(r['dem_loaded_other']):>8} "
            f"{r['particles']:>9.0f} {r['steps']:>7.0f} {r['cpu_time_s']:>6.0f}"
        )
    lines.append("")
    lines.append(
        f"{'case':<24} {'Q entry/exit N':>15} {'friction work':>14} {'impulse':>8} "
        f"{'passes to 1st break':>20} {'analytic passes/particle':>25} "
        f"{'passes to 1st layer':>20}"
    )
    lines.append(
        f"{'':<24} {'':>15} {'exit:entry':>14} {'exit:ent':>8} "
        f"{'DEM entry / exit':>20} {'entry / exit':>25} {'analytic / DEM':>20}"
    )
    for r in rows:
        q = f"{r['inner_ring_load_entry_N']:.0f}/{r['inner_ring_load_exit_N']:.0f}"
        dem = f"{_g(r['passes_to_break_entry'])} / {_g(r['passes_to_break_exit'])}"
        ana = (
            f"{_g(r['analytic_passes_per_particle_entry'])} / "
            f"{_g(r['analytic_passes_per_particle_exit'])}"
        )
        layer = f"{_g(r['analytic_passes_first_layer'])} / {_g(r['dem_passes_first_layer'])}"
        lines.append(
            f"{r['case']:<24} {q:>15} {_g(r['friction_exit_entry']):>14} "
            f"{_g(r['impulse_exit_entry']):>8} {dem:>20} {ana:>25} {layer:>20}"
        )
    return "\n".join(lines)
