"""The sweep engine's bounds: futures in flight, Dask's debugging logs, what a task carries, and
results that do not depend on the batch size."""

from __future__ import annotations

import os
import time

import dask
import pytest
from helpers import assert_datasets_equal

from groovewear.sweeps.config import load_config
from groovewear.sweeps.engine import batch_of, plan_sweep, run_sweep

GRID = """
[model]
fidelity = "standin"
[sweep.operating]
speed_rpm = [3000, 6000]
radial_load_N = {start = 1500, stop = 2500, num = 3}
[sweep.groove]
span_deg = [20, 30]
"""  # 12 points

SOBOL = """
[model]
fidelity = "standin"
profiles = true
[sweep]
mode = "sobol"
samples = 16
[sweep.operating]
speed_rpm = {start = 1000, stop = 9000}
[sweep.groove]
span_deg = {start = 10, stop = 40}
"""


def _plan(tmp_path, text):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(text)
    return plan_sweep(load_config(cfg), str(cfg))


@pytest.mark.parametrize("text", [GRID, SOBOL], ids=["grid", "sobol"])
def test_results_are_identical_across_batch_sizes(tmp_path, dask_client, text):
    plan = _plan(tmp_path, text)
    n = plan.sweep.n_points
    outs = []
    for size in (1, 5, n):  # one point per batch, a partial last batch, one batch
        out = tmp_path / f"b{size}.nc"
        report = run_sweep(plan, out, client=dask_client, batch_size=size, progress=False)
        assert report.n_batches == -(-n // size)
        outs.append(out)
    for out in outs[1:]:
        assert_datasets_equal(outs[0], out)


@pytest.mark.parametrize("text", [GRID, SOBOL], ids=["grid", "sobol"])
def test_a_batch_task_builds_the_clients_points(tmp_path, text):
    plan = _plan(tmp_path, text)
    sweep, first, end = batch_of(plan.sweep, 5, 9)
    built = [sweep.point_checked(i).params for i in range(first, end)]
    assert built == [plan.sweep.point_config(i).params for i in range(5, 9)]
    if plan.sweep.mode == "grid":
        assert (sweep, first, end) == (plan.sweep, 5, 9)
    else:  # only the batch's rows travel
        assert (first, end, len(sweep.table)) == (0, 4, 4)


class _CountingClient:
    """A client that records, at every submit, how many batches are in flight (submitted and
    not yet written to their part file)."""

    def __init__(self, client, parts):
        self._client, self._parts = client, parts
        self.submitted = 0
        self.in_flight: list[int] = []

    def __getattr__(self, name):
        return getattr(self._client, name)

    def submit(self, *args, **kwargs):
        written = len(list(self._parts.glob("batch-*.npz")))
        self.submitted += 1
        self.in_flight.append(self.submitted - written)
        return self._client.submit(*args, **kwargs)


def test_futures_in_flight_are_bounded_and_released(tmp_path, dask_client):
    plan = _plan(tmp_path, GRID)
    out = tmp_path / "out.nc"
    counting = _CountingClient(dask_client, out.with_name("out.nc.parts"))
    report = run_sweep(plan, out, client=counting, batch_size=1, progress=False)
    threads = sum(dask_client.nthreads().values())
    assert report.ok == 12 and counting.submitted == 12
    assert max(counting.in_flight) == 2 * threads  # the window, and never more
    deadline = time.monotonic() + 10  # releases reach the client's loop asynchronously
    while dask_client.futures and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not dask_client.futures


def test_local_cluster_bounds_dasks_logs_and_quiets_its_processes(dask_client):
    assert dask_client.scheduler_comm.recent_message_log.maxlen == 50

    def worker_side(dask_worker):
        return (
            dask_worker.batched_stream.recent_message_log.maxlen,
            dask_worker.state.stimulus_log.maxlen,
            dask.config.get("distributed.worker.profile.enabled"),
            os.environ.get("OMP_NUM_THREADS"),
            "MALLOC_TRIM_THRESHOLD_" in os.environ,
        )

    assert set(dask_client.run(worker_side).values()) == {(50, 50, False, "1", False)}

    def scheduler_side(dask_scheduler):
        return (
            dask_scheduler.transition_log.maxlen,
            "stealing" in dask_scheduler.extensions,
            [bs.recent_message_log.maxlen for bs in dask_scheduler.stream_comms.values()],
        )

    log, stealing, streams = dask_client.run_on_scheduler(scheduler_side)
    assert (log, stealing) == (50, False) and set(streams) == {50}


def test_automatic_batch_size_follows_the_clusters_worker_threads(tmp_path, dask_client):
    from groovewear.sweeps.engine import auto_batch_size

    plan = _plan(tmp_path, GRID)
    threads = sum(dask_client.nthreads().values())
    # workers=1 is for a local cluster the engine would start; the given client has 2 threads
    report = run_sweep(plan, tmp_path / "o.nc", client=dask_client, workers=1, progress=False)
    assert threads == 2 and report.batch_size == auto_batch_size(12, 2, "standin") == 5
    assert report.n_batches == 3
    assert [auto_batch_size(625, w, "analytic") for w in (1, 2, 4)] == [64, 36, 21]
    assert auto_batch_size(10**6, 2, "analytic") == 200  # at most MAX_BATCHES batches
