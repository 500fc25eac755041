"""Throughput of the DEM kernels: particle-steps per second on one core.

    python benchmarks/bench_dem.py            # reduced region, 2000 steps after warm-up
    python benchmarks/bench_dem.py --full     # paper B's region (d = 0.02 mm), 500 steps
    python benchmarks/bench_dem.py --pass     # a whole groove pass of the reduced region
    python benchmarks/bench_dem.py --full --window   # steps with the pass's active window

Numba compiles on the first call (cached on disk afterwards); the warm-up steps are not timed.
Rates are per CPU second of this process (one core), so a busy machine does not distort them.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from groovewear.model.dem import DemParams, evaluate_dem, reduced  # noqa: E402
from groovewear.model.dem.integrate import advance, compute_forces  # noqa: E402
from groovewear.model.dem.simulate import build, planned_steps  # noqa: E402
from groovewear.model.parameters import Params  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="paper B's region instead")
    parser.add_argument("--pass", dest="whole", action="store_true", help="time a whole pass")
    parser.add_argument(
        "--window",
        action="store_true",
        help="integrate only the pass's active window around the ball (as a pass does)",
    )
    parser.add_argument("--steps", type=int, default=None)
    args = parser.parse_args()
    dem = DemParams() if args.full else reduced()
    params = Params(dem=dem)
    if args.whole:
        result = evaluate_dem(params)
        print(f"status {result.status}: {result.message}")
        print(
            f"particles {result.particles:.0f}  bonds {result.bonds:.0f}  steps {result.steps:.0f}"
            f"  CPU {result.cpu_time_s:.1f} s  wall {result.wall_time_s:.1f} s  particle-steps per CPU s"
            f" {result.particle_steps_per_s:.3g}"
        )
        return
    t0 = time.perf_counter()
    setup = build(params, dem)
    system = setup.system
    if args.window:
        behind = dem.active_length_behind or dem.active_length
        system.activate(float(system.ball.pos[0]), behind, dem.active_length)
    compute_forces(system)
    advance(system, 100)  # warm-up (compiles or loads the cache)
    t_build = time.perf_counter() - t0
    steps = args.steps or (500 if args.full else 2000)
    t0, c0 = time.perf_counter(), time.process_time()
    advance(system, steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rate = system.n * steps / cpu
    moving = "in the active window" if args.window else "all particles moving"
    load_steps, pass_steps = planned_steps(setup)
    print(
        f"{'paper B' if args.full else 'reduced'} region: particles {system.n} "
        f"(free {system.free.size}), bonds {system.bonds.count}, dt {system.dt:.3g} s"
    )
    print(f"build + warm-up {t_build:.1f} s; {steps} steps in {cpu:.2f} s CPU ({wall:.2f} s wall)")
    print(f"particle-steps per second per core ({moving}): {rate:.3g}")
    print(
        f"CPU per step {cpu / steps * 1e3:.3f} ms (free particles integrated: {system.free.size})"
    )
    total = load_steps + pass_steps
    print(
        f"a pass needs {total} steps: at most {total * system.n / rate:.0f} s CPU at this rate "
        "(less: only particles near the ball move, dem.active_length)"
    )


if __name__ == "__main__":
    main()
