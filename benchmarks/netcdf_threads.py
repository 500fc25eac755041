"""Why groovewear's own netCDF4 calls hold xarray's lock (sweeps.stores.netcdf_lock).

    python benchmarks/netcdf_threads.py --runs 4              # writer without the lock
    python benchmarks/netcdf_threads.py --runs 4 --lock       # writer holding it

Each run is a child process of the shape of the crash CI met: the main thread opens datasets with
xarray and leaves them open in reference cycles, then writes a file with netCDF4 as the sweep's
assembly does; a second thread runs the garbage collector, which closes those files (a Dask
client's event loop collects on its own thread). netCDF4 releases the GIL in its calls and the
wheels' HDF5 is not thread-safe, so without the lock a child dies of a segmentation fault or a
bus error. The script prints each child's exit status and the count of crashed children.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile

CHILD = r"""
import contextlib, gc, sys, threading, time
import numpy as np, netCDF4, xarray as xr
from groovewear.sweeps.stores import netcdf_lock

folder, use_lock, seconds = sys.argv[1], sys.argv[2] == "lock", float(sys.argv[3])
for k in range(8):
    xr.Dataset({"a": (("x", "y"), np.random.rand(50, 50))}).to_netcdf(f"{folder}/src{k}.nc")
stop = threading.Event()


def collector():
    while not stop.is_set():
        gc.collect()


gc.disable()  # only the second thread collects
threading.Thread(target=collector, daemon=True).start()
end = time.monotonic() + seconds
data = np.random.rand(200, 200)
writes = 0
while time.monotonic() < end:
    for k in range(8):  # read here, then left open in a cycle
        ds = xr.open_dataset(f"{folder}/src{k}.nc")
        float(ds["a"][0, 0])
        ds.attrs["cycle"] = [ds]
    del ds
    with netcdf_lock() if use_lock else contextlib.nullcontext():
        with netCDF4.Dataset(f"{folder}/out{writes % 4}.nc", "w") as nc:
            nc.createDimension("x", 200)
            nc.createDimension("y", 200)
            for k in range(5):
                nc.createVariable(f"v{k}", "f8", ("x", "y"), zlib=True)[:] = data
    writes += 1
stop.set()
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="child processes (default 4)")
    parser.add_argument("--seconds", type=float, default=15.0, help="each child's time [s]")
    parser.add_argument("--lock", action="store_true", help="the writer holds netcdf_lock()")
    args = parser.parse_args()
    crashed = 0
    for run in range(args.runs):
        with tempfile.TemporaryDirectory() as folder:
            mode = "lock" if args.lock else "nolock"
            argv = [sys.executable, "-c", CHILD, folder, mode, str(args.seconds)]
            code = subprocess.run(argv, capture_output=True, timeout=600).returncode
        crashed += code != 0
        print(f"run {run + 1}: exit {code}" + (f" (signal {-code})" if code < 0 else ""))
    print(f"{'with' if args.lock else 'without'} the lock: {crashed} of {args.runs} crashed")


if __name__ == "__main__":
    main()
