"""Sweep engine throughput: points per second with 1 and 2 workers, and the engine's overhead.

Workloads: the stand-in with a fixed per-point delay (``GROOVEWEAR_STANDIN_DELAY``), so the cost
per point is known and the rest is the engine; small real grids (configs/quick.toml, 36 points,
and the same with 9 spans, 108 points); with ``--overnight-subset K``, K^4 points over
configs/overnight.toml's ranges (the per-point cost mix of the overnight sweep; the analytic
model). For each:

- direct: the model on the same points, in the same batches as the engine, in this process,
  with one thread per numeric library like the workers (first pass after one warm-up point, and
  the best of --repeat passes, caches warm);
- ceiling: that direct loop in 1 process, then in 2 processes at once (no Dask): how much 2
  cores of this machine can speed this model up at all;
- engine: ``run_sweep`` on a LocalCluster of 1 and of 2 workers opened once (start-up not
  timed), each worker warmed on one point; first run and best of --repeat. The model's own
  time is measured inside the workers, so ``overhead = engine wall time / model time in the
  worker - 1`` (1 worker) compares the same run with itself, not with a run seconds apart;
- the CPU the client process (client, scheduler and nannies) used during the run, which on a
  2-core machine the 2 workers lack.

Every benchmark on the shared machine runs under ``flock /tmp/bench.lock``.

    python benchmarks/bench_sweep.py [--delay 0.01] [--points 200] [--overnight-subset 5]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # as on the workers
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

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


def _batches(plan, size: int) -> list[list]:

    points = [plan.sweep.point_checked(i).params for i in range(plan.sweep.n_points)]
    return [points[lo : lo + size] for lo in range(0, len(points), size)]


def _direct_passes(evaluate, batches: list[list], passes: int) -> list[float]:
    """Seconds of ``passes`` passes over the batches, after one warm-up point."""
    evaluate(batches[0][:1])
    times = []
    for _ in range(passes):
        t0 = time.perf_counter()
        for batch in batches:
            evaluate(batch)
        times.append(time.perf_counter() - t0)
    return times


def _ceiling(evaluate, batches: list[list]) -> float:
    """Speed-up of 2 processes over 1 evaluating the batches (each process all of them)."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # as Dask's nanny starts workers
    with ctx.Pool(2) as pool:
        pool.starmap(_direct_passes, [(evaluate, batches, 1)] * 2)  # warm both processes
        (alone,) = pool.starmap(_direct_passes, [(evaluate, batches, 1)])
        together = pool.starmap(_direct_passes, [(evaluate, batches, 1)] * 2)
    return 2 * alone[0] / max(t[0] for t in together)


def _timed_batch(evaluate, points):
    """The evaluator, adding its time to the worker's ``bench_model_s``."""
    from distributed import get_worker

    t0 = time.perf_counter()
    out = evaluate(points)
    worker = get_worker()
    worker.bench_model_s = getattr(worker, "bench_model_s", 0.0) + time.perf_counter() - t0
    return out


def _model_seconds(dask_worker, reset: bool = False) -> float:
    seconds = getattr(dask_worker, "bench_model_s", 0.0)
    if reset:
        dask_worker.bench_model_s = 0.0
    return seconds


@dataclasses.dataclass
class Run:
    wall: float  # s, run_sweep
    model: float  # s, model time summed over the workers
    client_cpu: float  # s, CPU of this process (client, scheduler, nannies)


def _engine(plan, workers: int, batch_size: int, repeat: int) -> tuple[float, int, list[Run]]:
    """(cluster start-up, batch size, runs) on a fresh LocalCluster whose workers have
    evaluated one point each beforehand."""
    import functools

    from groovewear.sweeps.cluster import open_client
    from groovewear.sweeps.engine import run_sweep
    from groovewear.sweeps.evaluators import Evaluator

    evaluator = plan.evaluator
    timed = Evaluator(
        evaluator.name,
        functools.partial(_timed_batch, evaluator.evaluate_batch),
        evaluator.result_type,
    )
    timed_plan = dataclasses.replace(plan, evaluator=timed)
    first = _batches(plan, 1)[0]
    t0 = time.perf_counter()
    with open_client(None, workers, quiet=True) as client:
        startup = time.perf_counter() - t0
        client.run(evaluator.evaluate_batch, first)
        runs, size = [], 0
        for _ in range(repeat):
            client.run(_model_seconds, reset=True)
            with tempfile.TemporaryDirectory() as tmp:
                c0, t1 = time.process_time(), time.perf_counter()
                report = run_sweep(
                    timed_plan,
                    Path(tmp) / "bench.nc",
                    client=client,
                    batch_size=batch_size,
                    progress=False,
                )
                wall, cpu = time.perf_counter() - t1, time.process_time() - c0
            size = report.batch_size
            runs.append(Run(wall, sum(client.run(_model_seconds).values()), cpu))
    return startup, size, runs


def _report(name: str, plan, batch_size: int, repeat: int) -> dict[str, float]:
    n = plan.sweep.n_points
    results = {}
    for workers in (1, 2):
        results[workers] = _engine(plan, workers, batch_size, repeat)
    size1 = results[1][1]
    batches = _batches(plan, size1)
    direct = _direct_passes(plan.evaluator.evaluate_batch, batches, repeat)
    ceiling = _ceiling(plan.evaluator.evaluate_batch, batches)
    sizes = f"{results[1][1]} (1 worker) / {results[2][1]} (2 workers)"
    if not batch_size:
        sizes += " (auto)"
    print(f"\n{name}: {n} points, batch size {sizes}; first run / best of {repeat}")
    print(
        f"  direct in-process   {direct[0]:6.2f} s {n / direct[0]:7.1f} pt/s  /  "
        f"{min(direct):6.2f} s {n / min(direct):7.1f} pt/s   (same batches as 1 worker)"
    )
    for workers in (1, 2):
        startup, _, runs = results[workers]
        best = min(runs, key=lambda r: r.wall)
        print(
            f"  engine, {workers} worker{'s' if workers > 1 else ' '}    {runs[0].wall:6.2f} s "
            f"{n / runs[0].wall:7.1f} pt/s  /  {best.wall:6.2f} s {n / best.wall:7.1f} pt/s"
            f"   model {best.model:5.2f} s in the workers, client CPU {best.client_cpu:4.2f} s"
            f" (cluster start {startup:.1f} s, not timed)"
        )
    one, two = results[1][2], results[2][2]
    overhead = [r.wall / r.model - 1 for r in one]
    speedup = min(r.wall for r in one) / min(r.wall for r in two)
    efficiency = statistics.median(r.model / (2 * r.wall) for r in two)
    print(
        f"  engine overhead over the model's time, 1 worker: first {100 * overhead[0]:.1f} %, "
        f"median {100 * statistics.median(overhead):.1f} % "
        f"({1e3 * statistics.median(r.wall - r.model for r in one) / n:.2f} ms/point)"
    )
    print(
        f"  2 vs 1 workers (best runs) {speedup:.2f}x; 2 processes without Dask {ceiling:.2f}x "
        f"(the machine's ceiling for this model); 2 workers busy {100 * efficiency:.0f} % "
        f"of the run; direct / engine 1 worker (best) "
        f"{min(direct) / min(r.wall for r in one):.2f}"
    )
    return {"overhead": statistics.median(overhead), "speedup": speedup, "ceiling": ceiling}


def _idle_cpu(seconds: float = 5.0) -> None:
    """CPU share of one core an idle 2-worker cluster takes (client process, each worker)."""
    import psutil

    from groovewear.sweeps.cluster import open_client

    me = psutil.Process()
    with open_client(None, 2, quiet=True) as client:
        time.sleep(1.0)
        procs = [psutil.Process(p) for p in client.run(os.getpid).values()]
        c0, w0 = me.cpu_times(), [p.cpu_times() for p in procs]
        time.sleep(seconds)
        c1, w1 = me.cpu_times(), [p.cpu_times() for p in procs]
    used = [(b.user + b.system - a.user - a.system) / seconds for a, b in zip(w0, w1, strict=True)]
    mine = (c1.user + c1.system - c0.user - c0.system) / seconds
    print(
        f"idle 2-worker cluster: client process {100 * mine:.1f} %, workers "
        + ", ".join(f"{100 * u:.1f} %" for u in used)
        + " of one core"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--delay", type=float, default=0.01, help="stand-in delay per point [s]")
    parser.add_argument("--points", type=int, default=200, help="stand-in points (x10)")
    parser.add_argument("--batch-size", type=int, default=0, help="points per batch (0: auto)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per configuration")
    parser.add_argument(
        "--overnight-subset",
        type=int,
        default=0,
        metavar="K",
        help="also time K^4 points over overnight.toml's ranges (e.g. 5)",
    )
    parser.add_argument("--only-overnight", action="store_true", help="skip the other workloads")
    args = parser.parse_args()

    os.environ["GROOVEWEAR_STANDIN_DELAY"] = str(args.delay)  # inherited by the workers
    from groovewear.sweeps.config import load_config
    from groovewear.sweeps.engine import plan_sweep

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs")
    _idle_cpu()
    if not args.only_overnight:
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
            f"analytic model, overnight.toml ranges, {k}^4 points ({math.prod(plan.sweep.shape)})",
            plan,
            args.batch_size,
            args.repeat,
        )


if __name__ == "__main__":
    main()
