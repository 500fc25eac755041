"""Minimum CPU of the cases of bench_point.py that older code also has, on one line, for a
before/after comparison run back to back (issue 25; bench_point.py also times the marched
geometry, which code before issue 22 lacks).

    PYTHONPATH=/tmp/bpkg python benchmarks/bench_compare.py [--repeats 20]   # the before code
    python benchmarks/bench_compare.py [--repeats 20]                        # this code

Prints the minimum CPU [ms] of the default point, the threshold law, fluctuation (sigma 0.05,
16 samples), d = 0.05 mm and 64 uncertainty draws, and the draws' ratio to the point; with
bench_point.py's timer (``timed``). Alternate the two a few times and take the minima.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_point import timed  # noqa: E402

from groovewear.model import Params  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    base = Params()
    cases = {
        "default": base,
        "threshold": base.with_(numerics={"damage_law": "threshold"}),
        "fluct16": base.with_(numerics={"fluctuation_sigma": 0.05, "samples": 16}),
        "d0.05": base.with_(numerics={"particle_diameter": 0.05e-3}),
        "unc64": base.with_(numerics={"uncertainty_samples": 64}),
    }
    best = {}
    for name, params in cases.items():
        repeats = args.repeats if params.numerics.samples == 1 else max(5, args.repeats // 3)
        best[name] = timed(params, repeats)[2]
    line = " ".join(f"{name}={value * 1e3:.3f}" for name, value in best.items())
    print(f"{line} unc/default={best['unc64'] / best['default']:.3f} (min cpu, ms)")


if __name__ == "__main__":
    main()
