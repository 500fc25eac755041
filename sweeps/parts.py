"""The parts folder of a sweep: output checks, the manifest, and the checks of a resume.

``<output>.parts/`` holds the part files (``batch-NNNNNN.npz``, :mod:`sweeps.dataset`), their
records (``manifest-parts.jsonl``) and the manifest (``manifest.json``: the config's
``config_sha256``, the number of points, the batch size). A resume is allowed only with the same
config (the same ``config_sha256``) and grid; it keeps the interrupted run's batch size and
recomputes any part that is missing, empty, truncated or altered (:func:`resume_state`).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groovewear.sweeps.errors import ConfigError, one_line
from groovewear.sweeps.partfiles import PART_RECORDS, Expected, verify_parts
from groovewear.sweeps.stores import check_zarr_output, is_zarr, read_global_attrs

__all__ = [
    "MANIFEST",
    "add_history",
    "check_final",
    "check_output_path",
    "check_output_state",
    "parts_dir_of",
    "resume_state",
    "start_parts",
]

MANIFEST = "manifest.json"


def parts_dir_of(output: Path) -> Path:
    return output.with_name(output.name + ".parts")


def check_output_path(output: Path, resume: bool, overwrite: bool, label: str = "--output") -> None:
    """Refuse an output the run could not write: the folder missing or not writable, the
    output a folder. ``label`` says where the path came from in messages ("--output", or
    "<config>: output.path =").

    Raises
    ------
    ConfigError
        As above, or both --resume and --overwrite.
    """
    if resume and overwrite:
        raise ConfigError("--resume and --overwrite: choose one")
    folder = output.parent
    if not folder.is_dir():
        raise ConfigError(f"{label} {output}: folder {folder} does not exist")
    try:  # try it: os.access says yes to root everywhere, even on read-only file systems
        fd, probe = tempfile.mkstemp(prefix=".groovewear-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(
            f"{label} {output}: folder {folder} is not writable ({exc.strerror})"
        ) from None
    if is_zarr(output):
        check_zarr_output(output, label)
    elif output.is_dir():
        raise ConfigError(f"{label} {output}: is a folder, expected a file name")


def check_output_state(
    output: Path, resume: bool, overwrite: bool, label: str = "--output"
) -> None:
    """With the output's lock held: refuse an existing output or the parts of an interrupted
    sweep (no process holds the lock, so nothing is running) without --resume/--overwrite.

    A parts folder without a manifest and without parts (a run stopped between creating it and
    writing its manifest) holds nothing and is removed.

    Raises
    ------
    ConfigError
    """
    parts = parts_dir_of(output)
    if parts.is_dir() and not (parts / MANIFEST).exists():
        if not any(p.name.startswith("batch-") for p in parts.iterdir()):
            shutil.rmtree(parts)
    if output.exists() and not (resume or overwrite):
        raise ConfigError(
            f"{label} {output}: {'store' if is_zarr(output) else 'file'} exists; pass "
            "--overwrite to replace it "
            "(or --resume to finish an interrupted sweep)"
        )
    if parts.exists() and not (resume or overwrite):
        raise ConfigError(
            f"{label} {output}: {parts.name} holds an interrupted sweep; pass --resume to "
            "finish it or --overwrite to start again"
        )


def load_manifest(parts: Path) -> tuple[dict[str, Any] | None, str | None]:
    """(the manifest of ``parts`` as a table, None) or (None, why it is not one: it does not
    read, does not parse, or is not a JSON object)."""
    try:
        manifest = json.loads((parts / MANIFEST).read_text())
    except (OSError, ValueError, RecursionError) as exc:
        return None, f"does not parse ({one_line(exc, with_type=True)})"
    if not isinstance(manifest, dict):
        return None, f"is a JSON {type(manifest).__name__}, not an object"
    return manifest, None


def read_manifest(parts: Path) -> dict[str, Any]:
    """The manifest of ``parts`` as a table.

    Raises
    ------
    ConfigError
        It does not read, does not parse, or is not a JSON object.
    """
    manifest, reason = load_manifest(parts)
    if manifest is None:
        raise ConfigError(
            f"{parts}: no readable {MANIFEST} ({reason}); its parts cannot be checked: "
            "rerun with --overwrite to start again"
        )
    return manifest


def _positive_int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) and value > 0 else None


def manifest_problem(manifest: dict[str, Any], n_points: int) -> str | None:
    """Why a manifest's batch size is unusable for ``n_points`` points (None when it is):
    not a positive integer, or ``n_batches`` that does not follow from it."""
    size = _positive_int(manifest.get("batch_size"))
    if size is None:
        return f"batch_size {manifest.get('batch_size')!r} is not a positive integer"
    batches = manifest.get("n_batches")
    if batches is not None and batches != math.ceil(n_points / size):
        return f"n_batches {batches!r} does not follow from batch_size {size} and {n_points} points"
    return None


def sizes_of_parts(
    parts: Path, sha256: str, n_points: int
) -> tuple[dict[int, int], set[str], dict[str, dict[str, Any]]]:
    """The batch sizes the stamped parts of this config imply (size -> number of parts: a
    part of batch b > 0 starting at point s implies s / b; batch 0 its point count, when it is
    not the whole sweep), the other configs' hashes found in parts, and the stamps read (by
    file name, for :func:`verify_parts`)."""
    from groovewear.sweeps.partfiles import read_stamp

    sizes: dict[int, int] = {}
    others: set[str] = set()
    stamps: dict[str, dict[str, Any]] = {}
    for path in sorted(parts.glob("batch-*.npz")):
        try:
            stamp = stamps[path.name] = read_stamp(path)
        except Exception:  # unreadable: verify_parts words it
            continue
        if stamp["config_sha256"] is None or not stamp["content_ok"]:
            continue
        if stamp["config_sha256"] != sha256:
            others.add(stamp["config_sha256"])
            continue
        b, lo, k = stamp["batch"], stamp["start"], stamp["count"]
        if b and lo and lo % b == 0:
            size = lo // b
        elif b == 0 and k and k < n_points:
            size = k
        else:
            continue
        sizes[size] = sizes.get(size, 0) + 1
    return sizes, others, stamps


def write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True))
    os.replace(tmp, path)


def check_final(output: Path, sha256: str) -> None:
    """Refuse to resume into a finished dataset (a netCDF file or a Zarr store) written from
    another config."""
    try:
        theirs = str(read_global_attrs(output)["config_sha256"])
    except (OSError, AttributeError, KeyError, ValueError) as exc:
        raise ConfigError(
            f"--resume {output}: not a groovewear dataset ({one_line(exc, with_type=True)})"
        ) from None
    if theirs != sha256:
        raise ConfigError(
            f"--resume {output}: the {'store' if is_zarr(output) else 'file'} was written "
            "from another config "
            f"(config_sha256 {theirs[:12]}... vs {sha256[:12]}...); pass --overwrite to replace it"
        )


def resume_state(
    output: Path,
    parts: Path,
    sha256: str,
    n_points: int,
    expect: Callable[[int, int], Expected] | None = None,
) -> tuple[int, set[int]]:
    """(batch size, usable batches) of the interrupted sweep in ``parts``, after checking that
    it ran the same config (``sha256``) over the same number of points; every unusable part is
    removed with a warning on stderr.

    A manifest that does not parse, is not an object, has no usable ``batch_size`` or one its
    parts contradict (an edit 4 -> 8) is rebuilt, with a warning, from the batch size the
    stamped parts of this config agree on (``expect(batch, size)`` gives what each part must
    say, :func:`sweeps.partfiles.verify_parts`); with no such part it is refused.

    Raises
    ------
    ConfigError
        Another config or another grid, or a manifest that cannot be rebuilt.
    """
    manifest, reason = load_manifest(parts)
    if manifest is not None:
        if manifest.get("config_sha256") != sha256:
            raise ConfigError(
                f"--resume {output}: the config differs from the interrupted sweep's "
                f"(config_sha256 {str(manifest.get('config_sha256'))[:12]}... vs "
                f"{sha256[:12]}...); rerun with --overwrite to start again"
            )
        if manifest.get("n_points") != n_points:
            raise ConfigError(f"--resume {output}: the interrupted sweep had another grid")
        reason = manifest_problem(manifest, n_points)
    size = None if manifest is None or reason else int(manifest["batch_size"])
    stamps: dict[str, dict[str, Any]] = {}
    if expect is not None:
        sizes, others, stamps = sizes_of_parts(parts, sha256, n_points)
        agreed = max(sizes, key=sizes.get) if sizes else None
        if size is not None and agreed is not None and agreed != size:
            reason = f"says batch_size {size}, its parts were computed with {agreed}"
        if reason is not None:
            if agreed is None:
                other = (
                    f" (its parts are of another config, config_sha256 {min(others)[:12]}...)"
                    if others
                    else ""
                )
                raise ConfigError(
                    f"--resume {output}: {parts / MANIFEST} {reason}, and no part of this "
                    f"config tells the batch size{other}: rerun with --overwrite to start again"
                )
            size = agreed
            rebuilt = {**(manifest or {}), "config_sha256": sha256, "n_points": n_points}
            rebuilt.update(batch_size=size, n_batches=math.ceil(n_points / size))
            write_json(parts / MANIFEST, rebuilt)
            print(
                f"groovewear sweep: warning: {parts / MANIFEST} {reason}; rebuilt from its "
                f"parts (batch_size {size}, from {sizes[size]} parts)",
                file=sys.stderr,
            )
    if size is None:
        raise ConfigError(
            f"--resume {output}: {parts / MANIFEST} {reason}; its parts cannot be checked: "
            "rerun with --overwrite to start again"
        )
    total = math.ceil(n_points / size)
    check = None if expect is None else (lambda batch: expect(batch, size))
    done, warnings = verify_parts(parts, total, check, stamps)
    for warning in warnings:
        print(f"groovewear sweep: {warning}", file=sys.stderr)
    if done:
        print(
            f"resume: {len(done)} of {total} batches done, computing {total - len(done)}",
            file=sys.stderr,
        )
    return size, done


def start_parts(parts: Path, manifest: dict[str, Any]) -> None:
    """Create the parts folder with empty part records and its manifest."""
    parts.mkdir(exist_ok=True)  # it may hold the run's dask.log already (sweeps.engine)
    (parts / PART_RECORDS).touch()
    write_json(parts / MANIFEST, manifest)


def add_history(parts: Path, line: str) -> list[str]:
    """Append a run's line to the ``history`` of the manifest (the runs of the sweep: the
    first, then each ``--resume``) and return the lines, oldest first: the dataset's CF
    ``history`` attribute. A manifest of an older groovewear, without history, starts one."""
    manifest = read_manifest(parts)
    history = [str(h) for h in manifest.get("history", []) if isinstance(h, str)]
    history.append(line)
    manifest["history"] = history
    write_json(parts / MANIFEST, manifest)
    return history
