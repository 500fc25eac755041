"""Peak memory of sweeps as they grow (issue 7): 10,000 vs 100,000 points, profiles off.

    python benchmarks/bench_memory.py [--small 10000] [--large 100000] [--fidelity standin]

Runs ``groovewear sweep`` as a subprocess on a grid of the given size over configs/overnight.toml's
axes, and polls the resident memory of the whole process tree (the client and its Dask worker
processes) every 0.2 s. Prints the peak of the client, of the tree, and the large/small ratio.
The stand-in model (default) makes 100,000 points take about two minutes; the engine's memory
does not depend on the model's cost (the analytic model's own per-batch memory is a few MB).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

REPO = Path(__file__).resolve().parent.parent


def grid(points: int) -> list[str]:
    """--set overrides for about ``points`` points over overnight.toml's four axes."""
    k = max(2, round(points**0.25))
    last = max(2, math.ceil(points / k**3))
    return [
        f"sweep.operating.speed_rpm={{start = 1000, stop = 10000, num = {k}}}",
        f"sweep.operating.radial_load_N={{start = 500, stop = 4000, num = {k}}}",
        f"sweep.groove.span_deg={{start = 8, stop = 56, num = {k}}}",
        f"sweep.groove.width_mm={{start = 1.0, stop = 4.8, num = {last}}}",
    ]


def run(points: int, fidelity: str, workers: int) -> tuple[int, float, float, float]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            sys.executable,
            "-m",
            "groovewear.sweeps.cli",
            "sweep",
            str(REPO / "configs" / "overnight.toml"),
            "--output",
            str(Path(tmp) / "mem.nc"),
            "--workers",
            str(workers),
            "-q",
            "--set",
            f'model.fidelity="{fidelity}"',
        ]
        for item in grid(points):
            cmd += ["--set", item]
        t0 = time.perf_counter()
        proc = psutil.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        peak_client = peak_tree = 0
        while proc.poll() is None:
            try:
                client = proc.memory_info().rss
                tree = client + sum(c.memory_info().rss for c in proc.children(recursive=True))
            except psutil.Error:
                continue
            peak_client, peak_tree = max(peak_client, client), max(peak_tree, tree)
            time.sleep(0.2)
        elapsed = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(proc.stderr.read().decode())
        import xarray as xr

        with xr.open_dataset(Path(tmp) / "mem.nc") as ds:
            n = int(ds["status"].size)
        return n, peak_client / 2**20, peak_tree / 2**20, elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", type=int, default=10_000)
    parser.add_argument("--large", type=int, default=100_000)
    parser.add_argument("--fidelity", default="standin", choices=["standin", "analytic"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, {args.workers} workers, fidelity {args.fidelity}")
    peaks = {}
    for size in (args.small, args.large):
        n, client, tree, elapsed = run(size, args.fidelity, args.workers)
        peaks[size] = tree
        print(
            f"{n:8d} points: peak client {client:7.0f} MiB, client + workers {tree:7.0f} MiB, "
            f"{elapsed:6.1f} s"
        )
    print(f"large / small peak (client + workers): {peaks[args.large] / peaks[args.small]:.2f}")


if __name__ == "__main__":
    main()
