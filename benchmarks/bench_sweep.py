"""Sweep engine throughput: points per second with 1 and 2 workers, and the engine's overhead.

Two workloads:

- the stand-in with a fixed per-point delay (``GROOVEWEAR_STANDIN_DELAY``), so the cost per
  point is known and the rest is the engine (batching, Dask, packing, part files, assembly);
- small real grids (configs/quick.toml, 36 points, and the same with 9 spans, 108 points; the
  analytic model).

For each: the time to evaluate the same points directly in this process (no Dask, no files),
then ``run_sweep`` on an already-open LocalCluster of 1 and of 2 workers (cluster start-up is
timed separately; workers warmed on one point first; best of --repeat runs). Overhead = engine time with 1 worker minus direct time, per point.

    python benchmarks/bench_sweep.py [--delay 0.01] [--points 200]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


def _standin_raw(n_points: int) -> dict:
    speeds = n_points // 10
    return {
        "model": {"fidelity": "standin"},
        "sweep": {
            "operating": {
                "speed_rpm": {"start": 1000, "stop": 1000 + 100 * (speeds - 1), "num": speeds}
            },
            "groove": {"span_deg": {"start": 10, "stop": 28, "num": 10}},
        },
    }


def _points(plan) -> list:
    from sweeps.config import to_params
    from sweeps.engine import _design

    return [to_params(_design(plan.sweep, i)) for i in range(plan.sweep.n_points)]


def _direct(plan, repeat: int) -> tuple[float, float]:
    """(first, best) seconds to evaluate every point of a plan in this process, as a worker
    would, after one warm-up point. The first pass pays the model's per-process caches (the
    analytic model caches transfer objects per contact patch); the best of ``repeat`` reuses
    them."""
    points = _points(plan)
    plan.evaluator.evaluate_batch(points[:1])
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        plan.evaluator.evaluate_batch(points)
        times.append(time.perf_counter() - t0)
    return times[0], min(times)


def _engine(plan, workers: int, batch_size: int, repeat: int) -> tuple[float, float, float]:
    """(cluster start-up, first, best sweep time of ``repeat``) on a fresh LocalCluster whose
    workers have evaluated one point each beforehand."""
    from sweeps.cluster import open_client
    from sweeps.engine import run_sweep

    first = _points(plan)[:1]
    t0 = time.perf_counter()
    with open_client(None, workers, quiet=True) as client:
        startup = time.perf_counter() - t0
        client.run(plan.evaluator.evaluate_batch, first)
        times = []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as tmp:
                t1 = time.perf_counter()
                run_sweep(
                    plan,
                    Path(tmp) / "bench.nc",
                    client=client,
                    batch_size=batch_size,
                    progress=False,
                )
                times.append(time.perf_counter() - t1)
    return startup, times[0], min(times)


def _report(name: str, plan, batch_size: int, repeat: int) -> None:
    n = plan.sweep.n_points
    first, best = _direct(plan, repeat)
    print(f"\n{name}: {n} points, batch size {batch_size or 'auto'}; first run / best of {repeat}")
    print(
        f"  direct in-process   {first:6.2f} s {n / first:7.1f} pt/s  /  "
        f"{best:6.2f} s {n / best:7.1f} pt/s"
    )
    results = {}
    for workers in (1, 2):
        startup, e_first, e_best = _engine(plan, workers, batch_size, repeat)
        results[workers] = (e_first, e_best)
        print(
            f"  engine, {workers} worker{'s' if workers > 1 else ' '}    {e_first:6.2f} s "
            f"{n / e_first:7.1f} pt/s  /  {e_best:6.2f} s {n / e_best:7.1f} pt/s"
            f"   (cluster start {startup:.1f} s, not included)"
        )
    for label, k, direct in (("first", 0, first), ("best", 1, best)):
        overhead = results[1][k] - direct
        print(
            f"  {label:5s}: overhead 1 worker - direct {overhead:5.2f} s = "
            f"{1e3 * overhead / n:6.2f} ms/point; 2 vs 1 workers {results[1][k] / results[2][k]:.2f}x"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--delay", type=float, default=0.01, help="stand-in delay per point [s]")
    parser.add_argument("--points", type=int, default=200, help="stand-in points (x10)")
    parser.add_argument("--batch-size", type=int, default=0, help="points per batch (0: auto)")
    parser.add_argument("--repeat", type=int, default=2, help="best of N runs")
    parser.add_argument(
        "--overnight-subset",
        type=int,
        default=0,
        metavar="K",
        help="also time K^4 points over overnight.toml's ranges (e.g. 5)",
    )
    args = parser.parse_args()

    os.environ["GROOVEWEAR_STANDIN_DELAY"] = str(args.delay)  # inherited by the workers
    from sweeps.config import load_config
    from sweeps.engine import plan_sweep

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs")
    plan = plan_sweep(_standin_raw(args.points), "standin-bench")
    _report(f"stand-in with {1e3 * args.delay:g} ms/point", plan, args.batch_size, args.repeat)

    plan = plan_sweep(load_config(REPO / "configs" / "quick.toml"), "quick.toml")
    _report("analytic model, configs/quick.toml", plan, args.batch_size, args.repeat)

    wider = ["sweep.groove.span_deg={start = 16, stop = 32, step = 2}"]  # 4 x 3 x 9
    plan = plan_sweep(load_config(REPO / "configs" / "quick.toml", wider), "quick.toml")
    _report("analytic model, quick.toml with 9 spans", plan, args.batch_size, args.repeat)

    if args.overnight_subset:
        # configs/overnight.toml's ranges, k values per axis (k^4 points): the per-point cost
        # mix of the overnight sweep, small enough to time
        k = args.overnight_subset
        axes = [
            f"sweep.operating.speed_rpm={{start = 1000, stop = 10000, num = {k}}}",
            f"sweep.operating.radial_load_N={{start = 500, stop = 4000, num = {k}}}",
            f"sweep.groove.span_deg={{start = 8, stop = 56, num = {k}}}",
            f"sweep.groove.width_mm={{start = 1.0, stop = 4.8, num = {k}}}",
        ]
        plan = plan_sweep(load_config(REPO / "configs" / "overnight.toml", axes), "overnight.toml")
        _report(
            f"analytic model, overnight.toml ranges, {k}^4 points",
            plan,
            args.batch_size,
            args.repeat,
        )


if __name__ == "__main__":
    main()
