"""Part files: one per batch, written by the client only (:func:`write_part`, atomically).

Every part written is recorded (name, size in bytes, sha256) in the manifest's part records,
``<output>.parts/manifest-parts.jsonl``, one JSON line appended per part after the part is in
place; :func:`verify_parts` checks the parts of an interrupted sweep against them before a resume
uses them.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from groovewear.sweeps.layout import Layout

# --------------------------------------------------------------------------------------------
# part files (written by the client only)


def part_name(batch: int) -> str:
    return f"batch-{batch:06d}{PART_SUFFIX}"


#: part files are uncompressed numpy archives: writing one costs the client about 1 ms of CPU,
#: a netCDF4 part with its two dozen variables 12 ms (benchmarks/bench_sweep.py)
PART_SUFFIX = ".npz"


def part_dims(arrays: dict, layout: Layout) -> dict[str, int]:
    """Lengths of a batch's output dims: a dim's length is that of the first output that has it
    (an output with another length along it is padded or cut to it by :func:`write_part`)."""
    dims: dict[str, int] = {}
    for spec in layout.specs:
        for k, dim in enumerate(spec.dims):
            dims.setdefault(dim, arrays[spec.name].shape[k + 1])
    return dims


@dataclass(frozen=True)
class PartRecord:
    """What the manifest records of one part file: its name, size [bytes] and sha256."""

    name: str
    size: int
    sha256: str


#: the manifest's part records in the parts folder: one JSON object per line
PART_RECORDS = "manifest-parts.jsonl"


@dataclass(frozen=True)
class PartStamp:
    """What a part says about the run it belongs to, besides its ``batch``, ``start`` and
    point count: the config's ``config_sha256`` and the sha256 of the points it covers
    (:func:`points_sha256`: their swept values, durations included). A resume compares every
    part's stamp with the plan's (:func:`verify_parts`)."""

    config_sha256: str
    points_sha256: str


def points_sha256(sweep: Any, lo: int, hi: int) -> str:
    """The sha256 of the swept values of points ``lo..hi-1`` of ``sweep`` (a
    :class:`sweeps.grid.Sweep`): what a part's stamp records of the points it covers."""
    rows = [sweep.point_values(i) for i in range(lo, hi)]
    text = json.dumps(rows, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


#: the members of a part that describe it (the rest are its data, under ``content_sha256``)
STAMP_MEMBERS = ("batch", "start", "count", "config_sha256", "points_sha256", "content_sha256")


def content_sha256(data: Mapping[str, np.ndarray]) -> str:
    """The sha256 of a part's data members (every member but :data:`STAMP_MEMBERS`, by name:
    name, dtype, shape and bytes), which the part records of itself."""
    digest = hashlib.sha256()
    for name in sorted(data):
        if name in STAMP_MEMBERS:
            continue
        arr = np.ascontiguousarray(data[name])
        digest.update(f"{name}:{arr.dtype.str}:{arr.shape};".encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


def write_part(
    parts_dir: Path,
    batch: int,
    start: int,
    arrays: dict,
    layout: Layout,
    stamp: PartStamp | None = None,
) -> PartRecord:
    """Write one batch's arrays to ``parts_dir/batch-NNNNNN.npz`` atomically (temporary name,
    fsync, then ``os.replace``): ``status``, ``message`` (unicode), one array per output with
    the batch as first axis, and the batch's ``batch``, ``start``, point ``count``, dim lengths,
    the run's ``stamp`` (config and points hashes) and the sha256 of its own data
    (``content_sha256``). Returns the part's record, which the caller appends with
    :func:`append_record`.

    Raises
    ------
    OSError
        The write failed (disk full, ...); it names the part, and no temporary file is left.
    """
    final = parts_dir / part_name(batch)
    tmp = parts_dir / f".{part_name(batch)}.{os.getpid()}.tmp"
    n = len(arrays["status"])
    dims = part_dims(arrays, layout)
    data: dict[str, np.ndarray] = {
        "batch": np.int64(batch),
        "start": np.int64(start),
        "dim_names": np.array(list(dims), dtype=str),
        "dim_sizes": np.array(list(dims.values()), dtype=np.int64),
        "status": np.asarray(arrays["status"], dtype=np.int8),
        "message": np.array(list(arrays["message"]), dtype=str),
    }
    for spec in layout.specs:
        arr = arrays[spec.name]
        data[spec.name] = _pad(arr, (n, *(dims[d] for d in spec.dims)))
    data["count"] = np.int64(n)
    if stamp is not None:
        data["config_sha256"] = np.array(stamp.config_sha256)
        data["points_sha256"] = np.array(stamp.points_sha256)
    data["content_sha256"] = np.array(content_sha256(data))
    buffer = io.BytesIO()
    np.savez(buffer, **data)
    payload = buffer.getbuffer()
    try:
        with open(tmp, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename is None:  # a write or fsync on the open file: name the part
            exc.filename = str(final)
        raise
    return PartRecord(final.name, len(payload), hashlib.sha256(payload).hexdigest())


def append_record(parts_dir: Path, record: PartRecord) -> None:
    """Append a part's record to the manifest's part records (a line of JSON). Not synced: a
    record lost with the machine leaves a part without one, which :func:`verify_parts` then
    reads whole instead."""
    line = json.dumps({"part": record.name, "size": record.size, "sha256": record.sha256})
    path = parts_dir / PART_RECORDS
    try:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
    except OSError as exc:
        if exc.filename is None:
            exc.filename = str(path)
        raise


def read_records(parts_dir: Path) -> dict[str, PartRecord]:
    """The last record of each part (lines that do not parse, such as a line cut by a kill
    during its write, are skipped: their part counts as unrecorded)."""
    records: dict[str, PartRecord] = {}
    try:
        text = (parts_dir / PART_RECORDS).read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        return records
    for line in text.splitlines():
        try:
            item = json.loads(line)
            record = PartRecord(str(item["part"]), int(item["size"]), str(item["sha256"]))
        except (ValueError, KeyError, TypeError):
            continue
        records[record.name] = record
    return records


def _sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _readable(path: Path) -> str | None:
    """None when the part reads back whole (every member's zip CRC and the status array);
    otherwise why not."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
            if bad is not None:
                return f"member {bad} is corrupt"
        with np.load(path) as part:
            part["status"], part["batch"]
    except Exception as exc:  # zipfile, numpy and the OS each raise their own types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return f"unreadable ({type(exc).__name__}{': ' + first if first else ''})"
    return None


def part_problem(path: Path, record: PartRecord | None) -> str | None:
    """Why a part file cannot be used (None when it can): empty, truncated, another size or
    checksum than its record says, or (without a record) unreadable."""
    size = path.stat().st_size
    if size == 0:
        return "is empty"
    if record is None:
        problem = _readable(path)
        return None if problem is None else f"has no record in {PART_RECORDS} and is {problem}"
    if size < record.size:
        return f"is truncated ({size} of {record.size} bytes)"
    if size != record.size:
        return f"has {size} bytes, {record.size} recorded"
    if _sha256_of(path) != record.sha256:
        return "does not match its recorded sha256"
    return None


@dataclass(frozen=True)
class Expected:
    """What the part of one batch must say (:func:`verify_parts`): its ``batch``, ``start`` and
    point ``count`` from the plan, and the run's stamp."""

    batch: int
    start: int
    count: int
    stamp: PartStamp


def read_stamp(path: Path) -> dict[str, Any]:
    """A part's own description: ``batch``, ``start``, ``count``, ``config_sha256``,
    ``points_sha256`` (None when the part lacks one) and whether its data still match its
    ``content_sha256`` (``content_ok``; None without one).

    Raises
    ------
    Exception
        The part does not read (zipfile, numpy and the OS each raise their own types).
    """
    with np.load(path) as part:
        names = set(part.files)
        data = {name: part[name] for name in part.files}
    stamp: dict[str, Any] = {}
    for key in ("batch", "start", "count"):
        stamp[key] = int(data[key]) if key in names else None
    if stamp["count"] is None and "status" in names:
        stamp["count"] = len(data["status"])
    for key in ("config_sha256", "points_sha256"):
        stamp[key] = str(data[key]) if key in names else None
    stamp["content_ok"] = (
        None
        if "content_sha256" not in names
        else str(data["content_sha256"]) == content_sha256(data)
    )
    return stamp


def stamp_problem(
    path: Path, expected: Expected, found: dict[str, Any] | None = None
) -> str | None:
    """Why a part that reads is not the part of ``expected``'s batch of this run (None when it
    is): another batch, other points, another config, data that do not match its own checksum.
    ``found``: the part's :func:`read_stamp`, when the caller has read it already."""
    try:
        found = read_stamp(path) if found is None else found
    except Exception as exc:  # zipfile, numpy and the OS each raise their own types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        return f"is unreadable ({type(exc).__name__}{': ' + first if first else ''})"
    if found["content_ok"] is None or found["config_sha256"] is None:
        return "has no run stamp (written by an older groovewear), so it cannot be checked"
    if not found["content_ok"]:
        return "does not match its own content_sha256"
    e = expected
    if (found["batch"], found["start"], found["count"]) != (e.batch, e.start, e.count):
        b, lo, k = found["batch"], found["start"], found["count"]
        return (
            f"holds batch {b} (points {lo} to {lo + k - 1}), not batch {e.batch} (points "
            f"{e.start} to {e.start + e.count - 1})"
        )
    if found["config_sha256"] != e.stamp.config_sha256:
        return (
            f"was computed from another config (config_sha256 {found['config_sha256'][:12]}... "
            f"vs {e.stamp.config_sha256[:12]}...)"
        )
    if found["points_sha256"] != e.stamp.points_sha256:
        return "covers other points than this sweep's batch (points_sha256 differs)"
    return None


def verify_parts(
    parts_dir: Path,
    n_batches: int,
    expect: Callable[[int], Expected] | None = None,
    stamps: Mapping[str, dict[str, Any]] | None = None,
) -> tuple[set[int], list[str]]:
    """The batches of ``parts_dir`` whose part files can be used, and a warning for each part
    that cannot (which is removed, so that its batch is computed again): checked against its
    record (size, sha256), then, with ``expect`` (batch -> :class:`Expected`), its own stamp
    against the run's plan (:func:`stamp_problem`; ``stamps``: the parts' :func:`read_stamp`
    by file name, those the caller has read already, so that no part is read twice)."""
    records = read_records(parts_dir)
    stamps = stamps or {}
    done, warnings = set(), []
    for batch in sorted(done_batches(parts_dir)):
        if batch >= n_batches:
            continue
        path = parts_dir / part_name(batch)
        problem = part_problem(path, records.get(path.name))
        if problem is None and expect is not None:
            problem = stamp_problem(path, expect(batch), stamps.get(path.name))
        if problem is None:
            done.add(batch)
            continue
        path.unlink(missing_ok=True)
        warnings.append(f"warning: part {path} {problem}; computing batch {batch} again")
    return done, warnings


def _pad(arr: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    if arr.shape == shape:
        return arr
    fill = 0 if arr.dtype == np.int8 else np.nan
    out = np.full(shape, fill, dtype=arr.dtype)
    out[tuple(slice(0, min(a, b)) for a, b in zip(arr.shape, shape, strict=True))] = arr[
        tuple(slice(0, min(a, b)) for a, b in zip(arr.shape, shape, strict=True))
    ]
    return out


def done_batches(parts_dir: Path) -> set[int]:
    """Batches that have a complete part file (temporary files are removed; the netCDF parts of
    an older groovewear are not counted, so a resume computes those batches again)."""
    done = set()
    for path in parts_dir.glob("*"):
        if path.name.endswith(".tmp"):
            path.unlink(missing_ok=True)
        elif path.name.startswith("batch-") and path.suffix == PART_SUFFIX:
            try:
                done.add(int(path.stem.removeprefix("batch-")))
            except ValueError:
                continue
    return done
