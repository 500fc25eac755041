"""Time of one model evaluation (issue 2 and issue 7 targets), median of repeats, one core.

    python benchmarks/bench_point.py [--repeats N]

Prints the wall and CPU time of: the default point (d = 0.1 mm, 12 layers, no fluctuation,
the default damage law rate-impact), the same point under the threshold law (the law of every
figure before the damage laws) and its ratio, the default with fluctuation (sigma 0.05, 16
samples) and its ratio to the deterministic time, d = 0.05 mm, and the default with the
calibration's uncertainty (``uncertainty_samples = 64``: the law repeated for 64 parameter draws
on the one force field, docs/model.md 13) and its ratio to the default (issue 16: at most 2x); then the time of each damage
law applied to a stored force field (``ForceField.wear`` for a new duration: the law alone, the
force field kept); plus the machine's core count. Times are the median and the minimum of the
repeats; the ratios use the minima, which the other tenants of a shared machine disturb least.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import statistics  # noqa: E402
import time  # noqa: E402

from groovewear.model import Params, evaluate, force_field  # noqa: E402
from groovewear.model.damage import LAWS  # noqa: E402
from groovewear.model.parameters import MATERIALS  # noqa: E402


def timed(params: Params, repeats: int) -> tuple[float, float, float]:
    """(median wall, median CPU, minimum CPU) seconds of ``repeats`` evaluations."""
    evaluate(params)  # warm caches (contact shapes, transfer objects, compiled kernels)
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        evaluate(params)
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), min(cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    base = Params()
    cases = {
        "default point (d 0.1 mm, 12 layers, deterministic)": base,
        "default point, threshold law": base.with_(numerics={"damage_law": "threshold"}),
        "fluctuation sigma 0.05, 16 samples": base.with_(
            numerics={"fluctuation_sigma": 0.05, "samples": 16}
        ),
        "d 0.05 mm": base.with_(numerics={"particle_diameter": 0.05e-3}),
        "uncertainty_samples 64": base.with_(numerics={"uncertainty_samples": 64}),
        "geometry_evolution (3 h marched)": base.with_(numerics={"geometry_evolution": True}),
        "geometry_evolution, 45 steel": Params(ring=MATERIALS["steel-45"]).with_(
            numerics={"geometry_evolution": True}
        ),
        "45 steel": Params(ring=MATERIALS["steel-45"]),
    }
    print(f"cores: {os.cpu_count()}, repeats: {args.repeats}")
    results = {}
    for name, params in cases.items():
        repeats = args.repeats if params.numerics.samples == 1 else max(5, args.repeats // 3)
        wall, cpu, best = timed(params, repeats)
        results[name] = best
        print(
            f"{name:52s} wall {wall * 1e3:7.1f} ms  cpu {cpu * 1e3:7.1f} ms  "
            f"min cpu {best * 1e3:7.1f} ms"
        )
    det = results["default point (d 0.1 mm, 12 layers, deterministic)"]
    print(
        f"fluctuation / deterministic (min cpu): "
        f"{results['fluctuation sigma 0.05, 16 samples'] / det:.1f}x"
    )
    print(f"d 0.05 mm / d 0.1 mm (min cpu): {results['d 0.05 mm'] / det:.1f}x")
    print(
        f"uncertainty_samples 64 / default (min cpu): "
        f"{results['uncertainty_samples 64'] / det:.2f}x (issue 16: at most 2x)"
    )
    print(
        f"rate-impact / threshold law (min cpu): "
        f"{det / results['default point, threshold law']:.2f}x"
    )
    print(
        f"geometry_evolution / fixed (min cpu, docs/model.md 17.6; issue 22: at most 5x): "
        f"{results['geometry_evolution (3 h marched)'] / det:.1f}x at the defaults, "
        f"{results['geometry_evolution, 45 steel'] / results['45 steel']:.1f}x on 45 steel"
    )
    for law in LAWS:
        print(f"{law + ' law on a stored force field':52s} min {law_time(base, law) * 1e6:7.1f} us")


def law_time(base: Params, law: str, durations: int = 200) -> float:
    """Minimum CPU time of one damage law applied to a stored force field for a new duration
    (ForceField.wear: the law and the result's assembly; the force field is not recomputed)."""
    field = force_field(base.with_(numerics={"damage_law": law}))
    field.wear(3600.0)  # warm: powered columns, renewal table
    best = float("inf")
    for k in range(durations):
        c0 = time.perf_counter()
        field.wear(3600.0 * (1.0 + k / durations))
        best = min(best, time.perf_counter() - c0)
    return best


if __name__ == "__main__":
    main()
