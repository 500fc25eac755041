"""The sweep engine: points to Dask workers in batches, results to part files, one dataset.

Flow::

    config --parse_sweep/validate_points--> points --batches--> Dask workers (evaluate, pack)
           --> client writes <output>.parts/batch-NNNNNN.npz --> assemble --> <output> (zlib)

Only the client writes files, and only while it holds the output's lock (``<output>.lock``,
:mod:`sweeps.locks`): a second run writing the same output is refused before it touches
anything, ``--overwrite`` included. A batch's part file appears atomically (temporary name, then
``os.replace``) and is recorded with its size and sha256 in the manifest's part records; the
manifest (``manifest.json``) holds the config's ``config_sha256`` and the batch size, and a
resume with another config is refused. ``--resume`` checks every part against its record
(:func:`sweeps.partfiles.verify_parts`), recomputes with a warning any part that is empty,
truncated or altered, and computes the batches without a part. A write that fails (disk full,
read-only file system) stops the sweep with one line naming the path and the OS error; the parts
written so far stay, so ``--resume`` finishes it once the cause is fixed. At most ``2 x workers`` batches are in flight,
a task carries the sweep's description rather than its points (:func:`batch_of`), and Dask's
debugging logs are bounded (``sweeps.cluster.BOUNDED_LOGS``), so the client's memory does not
grow with the sweep.

The points' evaluator is ``[model] fidelity``'s in the registry of :mod:`sweeps.evaluators`.
Every point is validated once, on the client, when the sweep is planned (:func:`plan_sweep`); the
workers rebuild the points from the sweep's description without validating them again
(:meth:`sweeps.grid.Sweep.point_checked`). The part files, the manifest and the checks of a
resume are :mod:`sweeps.parts`'.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from groovewear.sweeps.config import Config, as_config
from groovewear.sweeps.dataset import command_line, global_attributes, history_line
from groovewear.sweeps.errors import RunError, describe_os_error, one_line
from groovewear.sweeps.evaluators import Evaluator, get_evaluator
from groovewear.sweeps.grid import Sweep, parse_sweep, validate_points
from groovewear.sweeps.layout import Layout, make_layout, pack_results
from groovewear.sweeps.locks import lock_path_of, output_lock
from groovewear.sweeps.outputs_guard import check_outputs
from groovewear.sweeps.partfiles import (
    Expected,
    PartStamp,
    append_record,
    done_batches,
    points_sha256,
    write_part,
)
from groovewear.sweeps.parts import (
    MANIFEST,
    add_history,
    check_final,
    check_output_path,
    check_output_state,
    parts_dir_of,
    resume_state,
    start_parts,
)
from groovewear.sweeps.registry import STATUS_ERROR, STATUS_INFEASIBLE, STATUS_OK
from groovewear.sweeps.stores import is_zarr, remove_output, replace_output
from groovewear.sweeps.writers import assemble, assemble_zarr

#: largest automatic batch [points]; at ~50 ms per analytic point a batch takes a few seconds
MAX_AUTO_BATCH = 64
#: most batches a sweep is cut into automatically (part files in the parts folder)
MAX_BATCHES = 5000
#: task retries when a worker is lost or a batch raises outside the per-point guard
RETRIES = 3
#: Dask's log file of a run's own cluster, in the parts folder (sweeps.cluster.open_client)
DASK_LOG = "dask.log"


def run_batch(
    evaluate_batch: Callable[[Sequence[Any]], list[Any]], points: Sequence[Any], layout: Layout
) -> dict:
    """Evaluate one batch on a worker and pack the results (:func:`sweeps.dataset.pack_results`).

    The batch is evaluated at once; if that raises, point by point, so that one bad point
    costs only itself: it gets status error with the exception's one-line message.
    """
    n = len(points)
    try:
        results = list(evaluate_batch(points))
        if len(results) != n:
            raise RuntimeError(f"evaluator returned {len(results)} results for {n} points")
        errors: list[str | None] = [None] * n
    except Exception:
        results, errors = [], []
        for params in points:
            try:
                (result,) = evaluate_batch([params])
                results.append(result)
                errors.append(None)
            except Exception as exc:
                results.append(None)
                errors.append(one_line(exc, with_type=True))
    return pack_results(results, errors, layout)


def batch_of(sweep: Sweep, lo: int, hi: int) -> tuple[Sweep, int, int]:
    """What a batch's task carries instead of its points: (sweep, first, end) such that the
    batch is points ``first..end-1`` of ``sweep``. A grid sweep is small (its axes and base
    config) and goes whole; a sampled or listed sweep goes as its rows ``lo..hi-1``. The points
    are then built on the worker (:func:`run_sweep_batch`), so the client does no per-point
    work and a task's message stays a few kB (a grid's) instead of 20 kB of pickled ``Params``
    per 64 points, which the scheduler also unpickles."""
    if sweep.mode == "grid":
        return sweep, lo, hi
    return replace(sweep, shape=(hi - lo,), table=sweep.table[lo:hi]), 0, hi - lo


def run_sweep_batch(
    evaluate_batch: Callable[[Sequence[Any]], list[Any]],
    sweep: Sweep,
    first: int,
    end: int,
    layout: Layout,
) -> dict:
    """:func:`run_batch` on points ``first..end-1`` of ``sweep`` (from :func:`batch_of`), built
    on the worker exactly as the client validated them."""
    points = [sweep.point_checked(i).params for i in range(first, end)]
    return run_batch(evaluate_batch, points, layout)


# --------------------------------------------------------------------------------------------
# output paths and the parts folder


def auto_batch_size(n_points: int, workers: int, fidelity: str | Evaluator) -> int:
    """Points per batch when the config does not say: :data:`MAX_AUTO_BATCH` for one worker,
    ``sqrt(2 n_points / (workers - 1))`` for more, at most :data:`MAX_AUTO_BATCH` points and at
    most :data:`MAX_BATCHES` batches; one point for the DEM.

    Every batch costs about 9 ms of CPU in the client process (Dask's client and scheduler, the
    part file) and about 5 ms on its worker besides the model (benchmarks/bench_sweep.py), so
    fewer batches are better; but with several workers the sweep ends when the slowest
    worker's last batch does and the others idle meanwhile, half a batch each on average, so
    more batches are better. For points costing about as much as a batch (~10 ms) the sum of
    the two losses, ``(workers - 1) / (2 batches) + batches / n_points``, is smallest at
    ``sqrt((workers - 1) n_points / 2)`` batches: 36 points per batch for 625 points on 2
    workers, 64 from 2000 points on.
    """
    evaluator = fidelity if isinstance(fidelity, Evaluator) else get_evaluator(fidelity)
    if evaluator.one_point_batches:
        return max(1, math.ceil(n_points / MAX_BATCHES))
    size = MAX_AUTO_BATCH
    if workers > 1:
        size = min(size, math.ceil(math.sqrt(2 * n_points / (workers - 1))))
    return max(1, min(size, n_points), math.ceil(n_points / MAX_BATCHES))


# --------------------------------------------------------------------------------------------
# the run


@dataclass
class SweepReport:
    """What a sweep did: counts of points by status and of batches computed and reused."""

    output: Path
    n_points: int
    n_batches: int
    batch_size: int
    computed_batches: int = 0
    reused_batches: int = 0
    ok: int = 0
    infeasible: int = 0
    failed: int = 0
    seconds: float = 0.0
    already_complete: bool = False
    dims: dict[str, int] = field(default_factory=dict)

    def summary(self) -> str:
        if self.already_complete:
            return f"{self.output}: already complete ({self.n_points} points); nothing to do"
        return (
            f"wrote {self.output}: {self.n_points} points: {self.ok} ok, {self.infeasible} "
            f"infeasible, {self.failed} failed; computed {self.computed_batches} batches "
            f"({self.reused_batches} reused) in {self.seconds:.1f} s"
        )


@dataclass(frozen=True)
class Plan:
    """A checked sweep, ready to run: everything is validated, nothing computed."""

    config: Config
    sweep: Sweep
    evaluator: Evaluator
    layout: Layout
    max_layers: int
    profiles: bool

    @property
    def source(self) -> str:
        return self.config.source

    @property
    def sha256(self) -> str:
        """The config's hash (``config_sha256``), which a resume compares."""
        return self.config.sha256


def plan_sweep(
    config: Config | dict[str, Any], source: str | None = None, evaluator: Evaluator | None = None
) -> Plan:
    """Parse the [sweep] table, validate every point (once) and resolve the evaluator.

    Parameters
    ----------
    config
        From :func:`sweeps.config.load_config` (a raw mapping is validated into a Config).
    source
        The config's name in messages (default: the Config's).
    evaluator
        Instead of ``[model] fidelity``'s (sweeps.evaluators), e.g. a test's.

    Raises
    ------
    ConfigError
        Anything wrong with the config or any of its points.
    """
    config = as_config(config, source or "<config>")
    sweep = parse_sweep(config, source)
    summary = validate_points(sweep, source)
    if evaluator is None:
        evaluator = get_evaluator(summary.fidelity)
    layout = make_layout(
        evaluator.result_type, summary.profiles, summary.max_layers, bands=summary.bands
    )
    sweep = sweep.avoiding({s.name for s in layout.specs} | {"status", "message"})
    return Plan(
        config=config,
        sweep=sweep,
        evaluator=evaluator,
        layout=layout,
        max_layers=summary.max_layers,
        profiles=summary.profiles,
    )


def run_sweep(
    plan: Plan,
    output: Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    batch_size: int = 0,
    client: Any = None,
    title: str | None = None,
    progress: bool | None = None,
    output_label: str = "--output",
    command: str | None = None,
    dask_log: bool = True,
    wait_workers: int = 1,
    wait_timeout: float = 600.0,
) -> SweepReport:
    """Run a planned sweep and write its dataset to ``output``, holding its lock
    (:func:`sweeps.locks.output_lock`) from before the first check to the end.

    Parameters
    ----------
    plan
        From :func:`plan_sweep`.
    output
        The netCDF file to write, or the Zarr store when its name ends in ``.zarr``
        (:mod:`sweeps.stores`); its folder must exist.
    workers
        Local worker processes [-] (ignored with ``scheduler`` or ``client``).
    scheduler
        Address of a running Dask scheduler, or None for a local cluster.
    resume, overwrite
        Finish an interrupted sweep / replace an existing output.
    batch_size
        Points per batch [-]; 0 chooses (:func:`auto_batch_size`). A resume keeps the batch size
        of the interrupted run.
    client
        An open ``dask.distributed.Client`` to use instead of opening one.
    title
        The dataset's ``title`` attribute.
    progress
        Show the progress (None counts as True): a bar on a terminal, ``tqdm.auto`` in a
        notebook, a plain line every 5 % or 60 s otherwise (:mod:`sweeps.progress`).
    output_label
        Where ``output`` came from, for messages: "--output" or "<config>: output.path =".
    command
        This run's line of the dataset's CF ``history`` attribute (after the time); default
        the command line when run as ``groovewear``, else this call
        (:func:`history_command`). A ``--resume`` appends its line to the interrupted run's.
    dask_log
        Dask's log lines of a cluster opened here go to ``<output>.parts/dask.log`` (kept with
        the parts of a stopped run); False: to stderr (``--debug``).
    wait_workers, wait_timeout
        With ``scheduler``: wait up to ``wait_timeout`` seconds [s] for ``wait_workers``
        workers [-] (:func:`sweeps.cluster.open_client`).

    Raises
    ------
    ConfigError
        The output is locked by another run, or cannot or should not be written (exit 2).
    RunError
        A part or the dataset could not be written (exit 1); the parts written stay.
    """
    output = Path(output)
    if plan.source and Path(plan.source).is_file():
        # the output is never the config, nor holds it (a Zarr store is replaced whole), nor
        # are the run's own files, which it removes at its end (<output>.parts/, <output>.lock);
        # an output with no name ("." or "/") is a folder, refused by check_output_path
        outputs = [(output_label, output)]
        if output.name:
            outputs += [
                (f"{output_label} {output}: its parts folder", parts_dir_of(output)),
                (f"{output_label} {output}: its lock file", lock_path_of(output)),
            ]
        check_outputs("sweep", [("config", plan.source)], outputs, True)
    check_output_path(output, resume, overwrite, output_label)
    with contextlib.ExitStack() as stack:
        try:
            stack.enter_context(output_lock(output, "sweep"))
        except OSError as exc:
            raise RunError(f"cannot lock the output: {describe_os_error(exc)}") from exc
        check_output_state(output, resume, overwrite, output_label)
        try:
            return _run_locked(
                plan,
                output,
                workers=workers,
                scheduler=scheduler,
                resume=resume,
                overwrite=overwrite,
                batch_size=batch_size,
                client=client,
                title=title,
                progress=progress,
                command=command or history_command(plan, output, resume, overwrite),
                dask_log=dask_log,
                wait=(wait_workers, wait_timeout),
            )
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (sweeps.stops.Terminated)
            _report_stop(exc, output)
            raise


def _report_stop(exc: KeyboardInterrupt, output: Path) -> None:
    """The line of a sweep stopped by a signal: what is kept, and the command that finishes
    it (nothing when no parts folder was started: a rerun starts afresh)."""
    from groovewear.sweeps.parts import read_manifest
    from groovewear.sweeps.stops import mark_reported, signal_of

    parts = parts_dir_of(output)
    try:
        n_batches = int(read_manifest(parts)["n_batches"])
    except Exception:
        return
    print(
        f"groovewear sweep: stopped by {signal_of(exc).name}; {len(done_batches(parts))} of "
        f"{n_batches} batches are kept in {parts}; to finish, run: {resume_command(output)}",
        file=sys.stderr,
        flush=True,
    )
    mark_reported(exc)


def history_command(plan: Plan, output: Path, resume: bool, overwrite: bool) -> str:
    """The command of this run for the ``history`` attribute: the command line when the
    process is ``groovewear`` (or ``python -m groovewear``), else the Python call."""
    line = command_line()
    if line is not None:
        return line
    flags = ", resume=True" if resume else ", overwrite=True" if overwrite else ""
    return f"groovewear.sweeps.engine.run_sweep({plan.source!r}, output={str(output)!r}{flags})"


def resume_command(output: Path) -> str:
    """How to finish this stopped run: the ``groovewear`` command line with ``--resume``
    instead of ``--overwrite``, or for a Python caller the call's advice."""
    from groovewear.sweeps.stops import rerun_command

    command = rerun_command(drop=("--overwrite", "--force"), add=("--resume",))
    return command or f"run_sweep again with resume=True (output {str(output)!r})"


def _run_locked(
    plan: Plan,
    output: Path,
    *,
    workers: int,
    scheduler: str | None,
    resume: bool,
    overwrite: bool,
    batch_size: int,
    client: Any,
    title: str | None,
    progress: bool | None,
    command: str,
    dask_log: bool = True,
    wait: tuple[int, float] = (1, 600.0),
) -> SweepReport:
    from groovewear.sweeps.cluster import open_client

    sweep = plan.sweep
    n = sweep.n_points
    parts = parts_dir_of(output)
    t0 = time.perf_counter()

    if resume and output.exists() and not parts.exists():
        check_final(output, plan.sha256)
        return SweepReport(output, n, 0, 0, already_complete=True)

    if overwrite and parts.exists():
        shutil.rmtree(parts)
    if resume and parts.exists():
        size, done = resume_state(output, parts, plan.sha256, n, expected_part(plan))
    else:
        size, done = batch_size, set()  # size 0: chosen once the workers are known

    with contextlib.ExitStack() as stack:
        if client is None and (not size or len(done) < math.ceil(n / size)):
            made = not parts.exists()
            log = None
            if dask_log:  # the parts folder holds the log from the start (removed at the end)
                parts.mkdir(exist_ok=True)
                log = parts / DASK_LOG
            try:
                client = stack.enter_context(
                    open_client(
                        scheduler, workers, log_file=log, wait_workers=wait[0], wait_timeout=wait[1]
                    )
                )
            except BaseException:
                if made and not (parts / MANIFEST).exists():
                    shutil.rmtree(parts, ignore_errors=True)
                raise
        if not size:
            threads = sum(client.nthreads().values())  # 0 while a scheduler awaits workers
            size = auto_batch_size(n, threads or workers, plan.evaluator)
        n_batches = math.ceil(n / size)
        todo = [b for b in range(n_batches) if b not in done]
        report = SweepReport(output, n, n_batches, size, reused_batches=len(done))
        report.dims = dict(zip(sweep.dims, sweep.shape, strict=True))
        if not (parts / MANIFEST).exists():
            start_parts(
                parts,
                {
                    "config_sha256": plan.sha256,
                    "n_points": n,
                    "batch_size": size,
                    "n_batches": n_batches,
                    "fidelity": plan.evaluator.name,
                },
            )
        history = add_history(parts, history_line(command))
        if todo:
            try:
                _compute(plan, client, todo, size, parts, progress, n - _points_in(todo, size, n))
            except OSError as exc:  # a part could not be written: keep the others
                raise RunError(
                    f"{describe_os_error(exc)}; {len(done_batches(parts))} of {n_batches} "
                    f"batches are kept in {parts}: fix the cause (free space, permissions) and "
                    "rerun with --resume"
                ) from exc
    report.computed_batches = len(todo)

    attrs = global_attributes(plan.config, title or "groovewear sweep", history)
    for stale in output.parent.glob(f".{output.name}.*.tmp"):  # a run killed while assembling
        remove_output(stale)
    for stale in output.parent.glob(f".{output.name}.*.old"):  # ... while replacing a store
        if output.exists():
            remove_output(stale)
    tmp = output.with_name(f".{output.name}.{os.getpid()}.tmp")
    write = assemble_zarr if is_zarr(output) else assemble
    try:
        status = write(parts, tmp, sweep, plan.layout, n_batches, size, attrs)
        replace_output(tmp, output)
    except OSError as exc:
        raise RunError(
            f"{describe_os_error(exc)}; all {n_batches} batches are kept in {parts}: fix the "
            "cause (free space, permissions) and rerun with --resume"
        ) from exc
    except RuntimeError as exc:  # the netCDF library's own errors (a full disk among them)
        if isinstance(exc, RunError):
            raise
        raise RunError(
            f"{tmp}: writing the dataset failed ({one_line(exc, with_type=True)}); all "
            f"{n_batches} batches "
            f"are kept in {parts}: fix the cause and rerun with --resume"
        ) from exc
    finally:
        remove_output(tmp)
    shutil.rmtree(parts)
    report.ok = int(np.sum(status == STATUS_OK))
    report.infeasible = int(np.sum(status == STATUS_INFEASIBLE))
    report.failed = int(np.sum(status == STATUS_ERROR))
    report.seconds = time.perf_counter() - t0
    return report


def expected_part(plan: Plan) -> Callable[[int, int], Expected]:
    """``(batch, size) ->`` what the part of that batch of ``plan`` must say (its batch, start,
    point count, config and points hashes): what a resume checks every part against."""
    n = plan.sweep.n_points

    def expected(batch: int, size: int) -> Expected:
        lo, hi = batch * size, min(n, (batch + 1) * size)
        stamp = PartStamp(plan.sha256, points_sha256(plan.sweep, lo, hi))
        return Expected(batch, lo, hi - lo, stamp)

    return expected


def _points_in(batches: Sequence[int], size: int, n: int) -> int:
    return sum(min(size, n - b * size) for b in batches)


def _compute(
    plan: Plan,
    client: Any,
    todo: list[int],
    size: int,
    parts: Path,
    progress: bool | None,
    initial: int,
) -> None:
    """Submit the batches with a bounded window and write each finished one to its part."""
    from dask.distributed import as_completed

    from groovewear.sweeps.progress import progress as progress_display

    sweep = plan.sweep
    n = sweep.n_points
    n_workers = sum(client.nthreads().values())  # worker threads (scheduler_info truncates)
    if n_workers == 0:
        print("groovewear sweep: the scheduler has no workers yet; waiting", file=sys.stderr)
        n_workers = 1
    window = max(2, 2 * n_workers)
    evaluate = plan.evaluator.evaluate_batch
    layout = plan.layout

    def submit(batch: int) -> Any:
        lo, hi = batch * size, min(n, (batch + 1) * size)
        future = client.submit(
            run_sweep_batch,
            evaluate,
            *batch_of(sweep, lo, hi),
            layout,
            retries=RETRIES,
            pure=False,
            key=f"groovewear-batch-{batch}-{os.getpid()}-{time.monotonic_ns()}",
        )
        starts[future.key] = (batch, lo, hi)
        return future

    starts: dict[str, tuple[int, int, int]] = {}
    pending = iter(todo)
    bar = progress_display(
        n, initial=initial, unit="point", label="groovewear sweep", enabled=progress
    )
    try:
        first = [submit(b) for _, b in zip(range(window), pending, strict=False)]
        queue = as_completed(first)
        for future in queue:
            batch, lo, hi = starts.pop(future.key)
            try:
                arrays = future.result()
            except Exception as exc:  # lost more often than retries allow, or unpicklable
                message = f"batch lost: {one_line(exc, with_type=True)}"
                arrays = pack_results([None] * (hi - lo), [message] * (hi - lo), layout)
            stamp = PartStamp(plan.sha256, points_sha256(sweep, lo, hi))
            append_record(parts, write_part(parts, batch, lo, arrays, layout, stamp))
            future.release()
            bar.update(hi - lo)
            nxt = next(pending, None)
            if nxt is not None:
                queue.add(submit(nxt))
    finally:
        bar.close()
