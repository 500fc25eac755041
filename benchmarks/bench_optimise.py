"""Throughput of ``groovewear optimise``: trials per second for the stand-in and the analytic
model, one worker in-process against two Dask workers, journal on disk against memory.

    python benchmarks/bench_optimise.py [--trials N] [--real-trials N]

Prints one line per case; nothing is asserted (speed is not a test).
"""

from __future__ import annotations

import argparse
import copy
import shutil
import tempfile
import time
from pathlib import Path

from groovewear.optimise import run_optimisation
from groovewear.sweeps.config import load_config, to_toml

REPO = Path(__file__).resolve().parent.parent


def _case(label: str, config: dict, folder: Path, n: int, workers: int) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bench.toml"
    path.write_text(to_toml(config))
    t0 = time.perf_counter()
    report = run_optimisation(
        path, n_trials=n, workers=workers, output=str(folder / "bench.nc"), echo=lambda s: None
    )
    dt = time.perf_counter() - t0
    best = report.evaluations[0].objectives[0] if report.evaluations else float("nan")
    print(f"{label:48s} {n:4d} trials  {dt:7.1f} s  {n / dt:6.2f} trials/s  best {best:.4g}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=200, help="stand-in trials per case")
    ap.add_argument("--real-trials", type=int, default=40, help="analytic-model trials per case")
    args = ap.parse_args()

    real = load_config(REPO / "configs" / "optimise-groove.toml")
    real.pop("output", None)
    standin = copy.deepcopy(real)
    standin["model"] = {"fidelity": "standin"}
    disk = Path(tempfile.mkdtemp(prefix="gw-bench-"))
    shm = (
        Path(tempfile.mkdtemp(prefix="gw-bench-", dir="/dev/shm"))
        if Path("/dev/shm").is_dir()
        else None
    )
    try:
        _case("stand-in, tpe, 1 worker, journal on disk", standin, disk / "a", args.trials, 1)
        if shm is not None:
            _case(
                "stand-in, tpe, 1 worker, journal in /dev/shm", standin, shm / "a", args.trials, 1
            )
        _case("analytic, tpe, 1 worker (in-process)", real, disk / "b", args.real_trials, 1)
        _case("analytic, tpe, 2 Dask workers", real, disk / "c", args.real_trials, 2)
    finally:
        shutil.rmtree(disk, ignore_errors=True)
        if shm is not None:
            shutil.rmtree(shm, ignore_errors=True)


if __name__ == "__main__":
    main()
