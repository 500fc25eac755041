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
from dataclasses import dataclass
from pathlib import Path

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


def write_part(parts_dir: Path, batch: int, start: int, arrays: dict, layout: Layout) -> PartRecord:
    """Write one batch's arrays to ``parts_dir/batch-NNNNNN.npz`` atomically (temporary name,
    fsync, then ``os.replace``): ``status``, ``message`` (unicode), one array per output with
    the batch as first axis, and the batch's ``batch``, ``start`` and dim lengths. Returns the
    part's record, which the caller appends with :func:`append_record`.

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


def verify_parts(parts_dir: Path, n_batches: int) -> tuple[set[int], list[str]]:
    """The batches of ``parts_dir`` whose part files can be used, and a warning for each part
    that cannot (which is removed, so that its batch is computed again)."""
    records = read_records(parts_dir)
    done, warnings = set(), []
    for batch in sorted(done_batches(parts_dir)):
        if batch >= n_batches:
            continue
        path = parts_dir / part_name(batch)
        problem = part_problem(path, records.get(path.name))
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
