"""The model against wear tests and the papers' trends (docs/model.md 13), for
``groovewear validate``: the test-by-test table with leave-one-out predictions, and each
trend's claim, source, whether it holds and the numbers that show it."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from groovewear.model import evaluate as _evaluate
from groovewear.model.calibration import WearTest, fit_law, test_params
from groovewear.model.outputs import PSI_DEG
from groovewear.model.parameters import Params

# the tests and the trends share operating points: evaluate each design once (Params hash)
evaluate = functools.lru_cache(maxsize=64)(_evaluate)


@dataclass(frozen=True)
class Trend:
    claim: str
    source: str
    holds: bool
    evidence: str


def test_rows(base: Params, tests: list[WearTest]) -> tuple[list[dict[str, float | str]], str]:
    """Per test: measured and model wear mass [mg] with the relative error, the leave-one-out
    prediction (the law fitted to the other tests) with its error, and the wear rates
    (``meas_rate``, ``model_rate``: wear mass over the ring's mass); and the summary line."""
    loo = fit_law(base.numerics.damage_law, base, tests).loo_predicted * 1e6
    rows: list[dict[str, float | str]] = []
    for t, loo_mg in zip(tests, loo, strict=True):
        r = evaluate(test_params(base, t))
        meas_rate = t.wear_mass / t.ring_mass if np.isfinite(t.ring_mass) else np.nan
        # paper A's wear rate is wear mass over the ring's own mass before the test
        ring = t.ring_mass if np.isfinite(t.ring_mass) else base.bearing.outer_ring_mass
        rows.append(
            {
                "test": t.name,
                "load_N": float(t.radial_load),
                "speed_rpm": float(t.speed),
                "measured_mg": float(t.wear_mass * 1e6),
                "model_mg": float(r.wear_mass_mg),
                "error": float(r.wear_mass_mg / (t.wear_mass * 1e6) - 1.0),
                "loo_mg": float(loo_mg),
                "loo_error": float(loo_mg / (t.wear_mass * 1e6) - 1.0),
                "meas_rate": float(meas_rate),
                "model_rate": float(r.wear_mass_mg * 1e-6 / ring),
            }
        )
    errors = np.abs([row["error"] for row in rows])
    loo_errors = np.abs([row["loo_error"] for row in rows])
    summary = (
        f"mean |error| {np.mean(errors) * 100:.1f} %, worst {np.max(errors) * 100:.1f} %, "
        f"within 15 %: {int(np.sum(errors <= 0.15))} of {errors.size}; leave-one-out worst "
        f"{np.max(loo_errors) * 100:.1f} %, within 25 %: {int(np.sum(loo_errors <= 0.25))} "
        f"of {errors.size}"
    )
    return rows, summary


#: The parts of a test's predicted wear in the part split, as (column, output) pairs.
SPLIT_PARTS: tuple[tuple[str, str], ...] = (
    ("raceway", "wear_mass_raceway_mg"),
    ("entry", "wear_mass_entry_mg"),
    ("exit", "wear_mass_exit_mg"),
    ("impacts", "wear_mass_impact_mg"),
)


def part_split(base: Params, tests: list[WearTest]) -> tuple[list[dict[str, float | str]], str]:
    """Per test, the share of the predicted wear of each part (:data:`SPLIT_PARTS`; the entry
    is its end edge plus the landing on the side edges, docs/model.md 16.5; the impacts are part
    of the entry and the exit), and what that says beside paper A's statement that the loaded
    raceway wears most (docs/model.md 16.6)."""
    rows: list[dict[str, float | str]] = []
    for t in tests:
        r = evaluate(test_params(base, t))
        row: dict[str, float | str] = {"test": t.name, "load_N": float(t.radial_load)}
        row["speed_rpm"] = float(t.speed)
        for name, output in SPLIT_PARTS:
            row[name] = float(getattr(r, output) / r.wear_mass_mg)
        row["yields"] = float(r.plastic_ratio_raceway)
        rows.append(row)
    most = [r for r in rows if float(r["raceway"]) > 0.5]
    where = ", ".join(f"{r['test']}" for r in most) or "none"
    statement = (
        f"paper A: the loaded raceway wears most. The model: the raceway carries most of the wear "
        f"at {len(most)} of {len(rows)} tests (tests {where}); elsewhere the groove ends carry "
        "more (the exit end edge with its impact most, whose energy grows with speed squared). "
        "On a ring whose raceway yields (its "
        "elastic peak over the onset of flow, column 'yields', > 1) the truncated field spreads "
        "the load over a plastic plateau of area P / H, so the raceway's wear grows with load "
        "(docs/model.md 16.2, 16.6); paper A does not split its measured wear by location."
    )
    return rows, statement


def part_split_table(base: Params, tests: list[WearTest]) -> str:
    """:func:`part_split` as text."""
    rows, statement = part_split(base, tests)
    names = [name for name, _ in SPLIT_PARTS]
    lines = [
        f"{'test':>5} {'load_N':>7} {'speed_rpm':>9} "
        + " ".join(f"{n:>8}" for n in names)
        + f" {'yields':>7}"
    ]
    for r in rows:
        lines.append(
            f"{r['test']:>5} {r['load_N']:7.0f} {r['speed_rpm']:9.0f} "
            + " ".join(f"{float(r[n]) * 100:7.1f}%" for n in names)
            + f" {float(r['yields']):7.2f}"
        )
    lines.append(statement)
    return "\n".join(lines)


def test_table(base: Params, tests: list[WearTest]) -> str:
    """Per test: measured and model wear mass with the error, the leave-one-out prediction
    with its error, and the wear rates (:func:`test_rows` as text)."""
    rows, summary = test_rows(base, tests)
    lines = [
        f"{'test':>5} {'load_N':>7} {'speed_rpm':>9} {'meas_mg':>8} {'model_mg':>9} "
        f"{'error':>7} {'loo_mg':>8} {'loo_error':>9} {'meas_rate':>10} {'model_rate':>10}"
    ]
    for r in rows:
        lines.append(
            f"{r['test']:>5} {r['load_N']:7.0f} {r['speed_rpm']:9.0f} {r['measured_mg']:8.3f} "
            f"{r['model_mg']:9.3f} {r['error'] * 100:6.1f}% {r['loo_mg']:8.3f} "
            f"{r['loo_error'] * 100:8.1f}% {r['meas_rate']:10.4e} {r['model_rate']:10.4e}"
        )
    lines.append(summary)
    return "\n".join(lines)


def trends(base: Params) -> list[Trend]:
    """The trends of docs/model.md 13, each evaluated on the model."""

    def at(load: float, speed: float, **changes) -> object:
        p = base.with_(operating={"radial_load": load, "speed": speed}, **changes)
        return evaluate(p)

    def rises(what: str, where: str, wear: list[float]) -> Trend:
        evidence = f"{where}: " + ", ".join(f"{w:.3g}" for w in wear) + " mg"
        return Trend(
            f"wear rises with {what}", "paper A", bool(np.all(np.diff(wear) > 0)), evidence
        )

    w_speed = [at(2000.0, n).wear_mass_mg for n in (3000.0, 4000.0, 5000.0, 6000.0)]
    w_load = [at(F, 4000.0).wear_mass_mg for F in (2000.0, 2500.0, 3000.0)]
    out = [
        rises("speed", "2000 N, 3000..6000 rpm", w_speed),
        rises("load", "4000 rpm, 2000..3000 N", w_load),
    ]
    # the same relative change (x1.5) of speed and of load, from 2000 N and 4000 rpm
    ratio_speed = at(2000.0, 6000.0).wear_mass_mg / w_load[0]
    ratio_load = w_load[2] / w_load[0]
    out.append(
        Trend(
            "speed matters more than load",
            "paper A",
            bool(ratio_speed > ratio_load),
            f"x1.5 speed (4000->6000 rpm): wear x{ratio_speed:.3g}; "
            f"x1.5 load (2000->3000 N): wear x{ratio_load:.3g} (tests: x2.68 and x1.45)",
        )
    )
    prof = evaluate(base.with_(numerics={"profiles": True}))
    load = prof.contact_load_N
    g = base.groove
    half = np.degrees(g.span) / 2.0
    rel = (PSI_DEG - np.degrees(g.center) + 180.0) % 360.0 - 180.0
    # profile points a full degree inside the groove ends (the profile is sampled at ball
    # positions, nearest neighbour), and the load zone |psi| < 80 deg outside the groove
    inside = np.abs(rel) < half - 1.0
    near = (np.abs(rel) >= half) & (np.abs(rel) < half + 360.0 / base.bearing.balls)
    loaded = (np.abs(PSI_DEG) < 80.0) & (np.abs(rel) >= half)
    peak_near = float(np.max(load[near]))
    peak_far = float(np.max(load[loaded & ~near & ~inside], initial=0.0))
    out.append(
        Trend(
            "contact load highest next to the groove",
            "paper A, Fig. 8",
            peak_near > peak_far,
            f"within one ball pitch of the groove ends {peak_near:.4g} N, elsewhere in "
            f"the load zone {peak_far:.4g} N",
        )
    )
    out.append(
        Trend(
            "contact load lowest in the groove",
            "paper A, Fig. 8",
            float(np.max(load[inside])) < float(np.min(load[loaded & ~inside])),
            f"in the groove at most {np.max(load[inside]):.3g} N, load zone at least "
            f"{np.min(load[loaded & ~inside]):.3g} N",
        )
    )
    layer_max = prof.max_force_per_layer_N
    out.append(
        Trend(
            "layer maxima fall with depth",
            "paper A, Fig. 12",
            bool(np.all(np.diff(layer_max) <= 1e-12)),
            "largest particle force per layer "
            + ", ".join(f"{v:.3g}" for v in layer_max[:5])
            + " ... N",
        )
    )
    out.append(
        Trend(
            "groove exit harder than entry",
            "paper B",
            prof.wear_mass_exit_mg > prof.wear_mass_entry_mg,
            f"wear of the exit end edge {prof.wear_mass_exit_mg:.3g} mg, entry "
            f"{prof.wear_mass_entry_mg:.3g} mg (impact peak force exit "
            f"{prof.impact_force_exit_N:.3g} N, entry {prof.impact_force_entry_N:.3g} N)",
        )
    )
    side, force = prof.wear_mass_side_mg, prof.edge_force_N
    out.append(
        Trend(
            "loaded side wears more than the other",
            "paper B",
            bool(side[0] > side[1]),
            f"side-edge wear {side[0]:.3g} mg (loaded) vs {side[1]:.3g} mg, forces "
            f"{force[0]:.3g} N vs {force[1]:.3g} N at contact angle "
            f"{np.degrees(base.bearing.contact_angle):.3g} deg",
        )
    )
    # not a paper's claim but the model's own: no cliff in load (docs/model.md 11)
    sweep = [at(F, 4000.0).wear_mass_mg for F in np.arange(1000.0, 3501.0, 250.0)]
    steps = np.asarray(sweep[1:]) / np.maximum(np.asarray(sweep[:-1]), 1e-300)
    out.append(
        Trend(
            "wear smooth in load (no step above x1.5)",
            "docs/model.md 11",
            bool(np.all(steps <= 1.5) and np.all(steps >= 1.0)),
            f"4000 rpm, 1000..3500 N in 250 N steps: {sweep[0]:.3g} .. {sweep[-1]:.3g} mg, "
            f"largest step x{float(np.max(steps)):.3g}",
        )
    )
    return out
