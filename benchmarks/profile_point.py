"""Where a point's CPU time goes (issue 25): exclusive CPU time of each stage of the model chain
and of the engine's packing, by wrapping the stages (nesting-aware: a stage's time excludes the
stages it calls).

    python benchmarks/profile_point.py point [--repeats 300]      the default point
    python benchmarks/profile_point.py uncertainty [--repeats 100] with uncertainty_samples 64
    python benchmarks/profile_point.py batch [--points 256]       points spread over
                                                                  configs/overnight.toml's grid,
                                                                  in batches of 64 as a worker
                                                                  runs them (sweeps.engine.run_batch)

Prints the CPU time per evaluation and each stage's share, largest first. Stages: ``chain.*``
the steps of ``model.wear.force_field`` (loads, Hertz truncation, end edges, ...), ``chain.force_field
(glue)`` its own lines; ``envelopes.*`` the Python of model/envelopes.py; ``kernel.*`` the numba
kernels; ``law.*`` the damage law; ``result.*`` the WearResult's assembly; ``engine.*`` the
packing. The wrappers cost about 1 us a call, so the total is a little above bench_point.py's.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import collections  # noqa: E402
import functools  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from groovewear.model import _kernels, damage, envelopes, outputs, wear  # noqa: E402

try:  # older code (the before of a comparison) may lack it
    from groovewear.model import end_fields  # noqa: E402
except ImportError:
    end_fields = None
from groovewear.sweeps import engine  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CLOCK = time.process_time
TOTALS: collections.Counter = collections.Counter()
CALLS: collections.Counter = collections.Counter()
_STACK: list[float] = []


def _wrap(label: str, fn):
    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        _STACK.append(0.0)
        t0 = CLOCK()
        try:
            return fn(*args, **kwargs)
        finally:
            dt = CLOCK() - t0
            inner = _STACK.pop()
            TOTALS[label] += dt - inner
            CALLS[label] += 1
            if _STACK:
                _STACK[-1] += dt

    return wrapped


def _patch(owner, name: str, label: str) -> None:
    if hasattr(owner, name):  # stages of older code may be missing
        setattr(owner, name, _wrap(label, getattr(owner, name)))


def instrument() -> None:
    """Wrap the stages (once)."""
    chain = [
        "groove_geometry",
        "kinematics",
        "ball_set_loads",
        "truncations",
        "edge_forces",
        "side_edge_shape",
        "end_edges",
        "contact_path",
        "end_envelopes",
        "surface_columns",
        "bond_strength",
        "_bonds_per_row_length",
        "_clearance_margin",
    ]
    for name in chain:
        _patch(wear, name, f"chain.{name}")
    _patch(wear.UniformSet, "__init__", "envelopes.UniformSet.__init__")
    _patch(envelopes.UniformSet, "step", "envelopes.UniformSet.step")
    for name in [
        "contact_envelopes",
        "_cell_forces",
        "_cell_forces_into",
        "surface_rows",
        "patch_for",
        "loaded_window",
    ]:
        _patch(envelopes, name, f"envelopes.{name}")
        _patch(end_fields, name, f"envelopes.{name}")  # the end edges' calls (imported there)
    _patch(end_fields, "_ends_together", "envelopes._ends_together")
    for name in ["cell_forces_into", "row_peaks_into", "envelopes", "envelopes_to", "shed_stats"]:
        _patch(_kernels, name, f"kernel.{name}")
    _patch(damage, "removal", "law.removal")
    _patch(damage, "rate_impact_draws", "law.rate_impact_draws")
    _patch(damage.SurfaceColumns, "powered", "law.powered")
    _patch(wear.ForceField, "_wear_values", "result._wear_values")
    _patch(wear.ForceField, "_bands", "result._bands")
    _patch(wear.ForceField, "wear", "result.wear (assembly)")
    _patch(wear, "force_field", "chain.force_field (glue)")
    _patch(outputs.WearResult, "__init__", "result.WearResult.__init__")
    _patch(engine, "pack_results", "engine.pack_results")


def run_points(uncertainty: bool, repeats: int) -> tuple[int, float]:
    from groovewear.model import Params

    params = Params()
    if uncertainty:
        params = params.with_(numerics={"uncertainty_samples": 64})
    wear.evaluate(params)
    TOTALS.clear()
    CALLS.clear()
    t0 = CLOCK()
    for _ in range(repeats):
        wear.evaluate(params)
    return repeats, CLOCK() - t0


def run_batch(points: int) -> tuple[int, float]:
    from groovewear.sweeps.config import load_config

    plan = engine.plan_sweep(load_config(REPO / "configs" / "overnight.toml"))
    n = int(np.prod(plan.sweep.shape))
    pick = np.linspace(0, n - 1, points).round().astype(int)
    params = [plan.sweep.point_checked(int(i)).params for i in pick]
    evaluate = plan.evaluator.evaluate_batch
    evaluate(params[:2])
    TOTALS.clear()
    CALLS.clear()
    t0 = CLOCK()
    for lo in range(0, len(params), 64):
        engine.run_batch(evaluate, params[lo : lo + 64], plan.layout)
    return len(params), CLOCK() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=["point", "uncertainty", "batch"])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--points", type=int, default=256)
    args = parser.parse_args()
    instrument()
    if args.mode == "batch":
        n, total = run_batch(args.points)
    else:
        n, total = run_points(args.mode == "uncertainty", args.repeats)
    attributed = sum(TOTALS.values())
    print(f"{args.mode}: {n} evaluations, {total / n * 1e6:.0f} us CPU each (wrapped)")
    for label, t in sorted(TOTALS.items(), key=lambda kv: -kv[1]):
        print(
            f"  {label:40s} {t / n * 1e6:8.1f} us  {100 * t / attributed:5.1f} %"
            f"  ({CALLS[label] / n:.1f} calls)"
        )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
