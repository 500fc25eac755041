"""The overnight sweep (issue 7 target: configs/overnight.toml on 2 local workers in under an
hour): wall time of the whole ``groovewear sweep`` run, as a user starts it, into a temporary
file.

    python benchmarks/bench_overnight.py [--workers 2] [--config configs/overnight.toml]
        [--set model.geometry_evolution=true]

Prints the machine's core count, the points, the wall time (cluster start and the final file
included), points per second and the point statuses.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import xarray as xr

REPO = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default=str(REPO / "configs" / "overnight.toml"))
    parser.add_argument(
        "--set", action="append", default=[], metavar="PATH=VALUE", help="passed to the sweep"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="gw-overnight-") as tmp:
        out = Path(tmp) / "overnight.nc"
        command = [sys.executable, "-m", "groovewear.sweeps.cli", "sweep", args.config]
        command += ["--workers", str(args.workers), "--output", str(out), "--quiet"]
        command += [part for value in args.set for part in ("--set", value)]
        t0 = time.perf_counter()
        subprocess.run(command, check=True, cwd=REPO)
        wall = time.perf_counter() - t0
        with xr.open_dataset(out) as ds:
            status = ds["status"]
            n = int(status.size)
            names = status.attrs["flag_meanings"].split()
            statuses = {
                name: int((status == value).sum())
                for name, value in zip(names, status.attrs["flag_values"], strict=True)
            }
    print(f"cores: {os.cpu_count()}, workers: {args.workers}")
    print(f"{n} points in {wall:.1f} s wall ({wall / 60:.1f} min), {n / wall:.0f} points/s")
    print("statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))


if __name__ == "__main__":
    main()
