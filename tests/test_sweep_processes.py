"""Sweeps against real process failures: SIGKILL then --resume, and a lost Dask worker."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import time

import numpy as np
import xarray as xr
from conftest import cli_env, groovewear_cmd, kill_9_when, part_files, wait_for
from helpers import assert_datasets_equal

from groovewear.model.standin import evaluate_standin
from groovewear.sweeps.config import load_config, params_from_raw
from groovewear.sweeps.engine import plan_sweep, run_sweep

SLOW_STANDIN = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = {{start = 2000, stop = 6000, step = 1000}}
[sweep.groove]
span_deg = {{start = 12, stop = 40, step = 4}}
width_mm = [1.5, 2.5]
[execution]
batch_size = {batch}
"""  # 5 x 8 x 2 = 80 points

SUMMARY = re.compile(
    r"(\d+) points: (\d+) ok, (\d+) infeasible, (\d+) failed; computed (\d+) batches \((\d+) reused\)"
)


def test_sigkill_then_resume_computes_only_missing_batches(tmp_path, dask_client):
    cfg = tmp_path / "slow.toml"
    cfg.write_text(SLOW_STANDIN.format(batch=4))  # 20 batches
    out = tmp_path / "out.nc"
    env = cli_env(GROOVEWEAR_STANDIN_DELAY="0.04")
    proc = subprocess.Popen(
        groovewear_cmd("sweep", str(cfg), "--output", str(out), "--workers", "1"),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: the kill takes its workers too
    )
    kill_9_when(proc, lambda: part_files(out) >= 4, "part files")
    done = part_files(out)
    assert 4 <= done < 20 and not out.exists()

    resumed = subprocess.run(
        groovewear_cmd("sweep", str(cfg), "--output", str(out), "--resume", "--workers", "1"),
        env=cli_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert resumed.returncode == 0, resumed.stderr
    counts = SUMMARY.search(resumed.stdout)
    assert counts, resumed.stdout
    total, ok, infeasible, failed, computed, reused = map(int, counts.groups())
    assert (total, ok, failed) == (80, 80, 0)
    assert (computed, reused) == (20 - done, done)
    assert f"resume: {done} of 20 batches done, computing {20 - done}" in resumed.stderr
    assert not out.with_name("out.nc.parts").exists()

    # an uninterrupted run of the same config
    plan = plan_sweep(load_config(cfg), str(cfg))
    whole = tmp_path / "whole.nc"
    run_sweep(
        plan, whole, client=dask_client, title="groovewear sweep of slow.toml", progress=False
    )
    assert_datasets_equal(out, whole)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_distributed_sweep_survives_a_killed_worker(tmp_path):
    from dask.distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = cli_env(GROOVEWEAR_STANDIN_DELAY="0.05")
    procs: list[subprocess.Popen] = []
    watcher = None
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 (closed in finally)
    try:
        procs.append(
            subprocess.Popen(
                ["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                env=env,
                stdout=log,
                stderr=log,
            )
        )
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    ["dask", "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                    env=env,
                    stdout=log,
                    stderr=log,
                )
            )
        time.sleep(1.0)
        watcher = Client(address, timeout=30)
        watcher.wait_for_workers(2, timeout=60)
        pids = watcher.run(os.getpid)  # worker address -> pid
        victim = procs[1]
        victim_address = next(a for a, pid in pids.items() if pid == victim.pid)

        cfg = tmp_path / "slow.toml"
        cfg.write_text(SLOW_STANDIN.format(batch=4))  # 20 batches of 0.2 s
        out = tmp_path / "dist.nc"
        sweep = subprocess.Popen(
            groovewear_cmd("sweep", str(cfg), "--output", str(out), "--scheduler", address),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        wait_for(lambda: part_files(out) >= 3 or sweep.poll() is not None, "part files")
        assert sweep.poll() is None, sweep.communicate()
        wait_for(
            lambda: any(
                k.startswith("groovewear-batch")
                for k in watcher.processing().get(victim_address, ())
            ),
            "a batch on the victim",
            timeout=30,
        )
        victim.send_signal(signal.SIGKILL)  # the worker dies with a batch in flight
        victim.wait(timeout=30)
        stdout, stderr = sweep.communicate(timeout=120)
        assert sweep.returncode == 0, stderr
        counts = SUMMARY.search(stdout)
        assert counts, stdout
        assert tuple(map(int, counts.groups()[:4])) == (80, 80, 0, 0)
        assert "dask dashboard: " in stderr

        ds = xr.load_dataset(out)
        assert (ds["status"] == 0).all()
        for n in ds["speed_rpm"].values:
            for span in ds["span_deg"].values:
                for w in ds["width_mm"].values:
                    p = params_from_raw(
                        {
                            "operating": {"speed_rpm": int(n)},
                            "groove": {"span_deg": int(span), "width_mm": float(w)},
                        }
                    )
                    got = ds["wear_mass_mg"].sel(speed_rpm=n, span_deg=span, width_mm=w)
                    assert float(got) == evaluate_standin(p).wear_mass_mg
        assert np.isfinite(ds["shed_per_layer"]).all()
    finally:
        if watcher is not None:
            watcher.close()
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()
