"""The one rule for every file a command writes: inputs are never outputs, an existing file is
replaced only with ``--overwrite`` (``--force`` is the same option), and a study name stays a
name inside ``results/`` (docs/reliability.md, "Inputs are never outputs").

Every command that writes calls :func:`check_outputs` with its inputs and its outputs before any
work; the refusal is one line naming the option and the path (:class:`ConfigError`, exit 2).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from groovewear.sweeps.errors import ConfigError

__all__ = [
    "FOLDER_OUTPUTS",
    "OVERWRITE",
    "OVERWRITE_ALIAS",
    "Named",
    "check_outputs",
    "check_study_name",
    "holds",
    "same_file",
]

#: the one option that lets a command replace an existing file ...
OVERWRITE = "--overwrite"
#: ... and the same option under its other name (``groovewear init``'s before)
OVERWRITE_ALIAS = "--force"

#: the outputs that are folders, replaced or removed whole: a Zarr store, a sweep's parts
FOLDER_OUTPUTS = (".zarr", ".parts")

#: (label, path): the option (or config key) that gave a path, for messages
Named = tuple[str, "str | os.PathLike[str] | None"]


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one file: the same resolved path (a symbolic link to it, a
    path with ``..``), or, when both exist, the same inode (a hard link)."""
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a symlink loop: compare what exists
        pass
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


def holds(folder: Path, path: Path) -> bool:
    """Whether ``path`` lies inside ``folder`` (resolved: through symbolic links and ``..``),
    as a config inside a Zarr store or a sweep's parts folder that the command replaces or
    removes whole."""
    try:
        return folder.resolve() in path.resolve().parents
    except (OSError, RuntimeError):  # a symlink loop
        return False


def check_outputs(
    command: str,
    inputs: Iterable[Named],
    outputs: Iterable[Named],
    overwrite: bool,
    *,
    replaceable: Callable[[Path], bool] | None = None,
) -> None:
    """Refuse, before any work, an output that is one of the command's inputs (even with
    ``--overwrite``) and an existing output without ``--overwrite``.

    Parameters
    ----------
    command
        The command's name (``sweep``), for the hint.
    inputs, outputs
        ``(label, path)`` pairs: the option or key that gave the path (``--output``,
        ``<config>: output.path =``) and the path; None paths are skipped.
    overwrite
        ``--overwrite`` (or ``--force``) was given.
    replaceable
        An existing output this returns True for is one the command wrote and replaces by
        design (an optimisation study's own trials file): allowed without ``--overwrite``.

    Raises
    ------
    ConfigError
        ``"--netcdf salt.nc: is the dataset salt.nc, an input of this command; give another
        file name (an input is never overwritten, --overwrite included)"`` or ``"--out fit.toml:
        file exists; pass --overwrite to replace it"``.
    """
    ins = [(label, Path(p)) for label, p in inputs if p is not None and str(p) != ""]
    for label, raw in outputs:
        if raw is None or str(raw) == "":
            continue
        out = Path(raw)
        where = f"{label} {out}" if label else str(out)
        for in_label, path in ins:
            if same_file(out, path):
                raise ConfigError(
                    f"{where}: is {in_label} {path}, an input of this command; give "
                    f"another file name (an input is never overwritten, {OVERWRITE} included)"
                )
            if out.name.lower().endswith(FOLDER_OUTPUTS) and holds(out, path):
                raise ConfigError(
                    f"{where}: holds {in_label} {path}, an input of this command; give "
                    f"another name or move the input out (a folder the command writes is "
                    f"replaced or removed whole, {OVERWRITE} included)"
                )
        if overwrite or not (out.exists() or out.is_symlink()):
            continue
        if out.is_dir():
            continue  # the command's own check words a folder ("is a folder, ...")
        if replaceable is not None and replaceable(out):
            continue
        raise ConfigError(f"{where}: file exists; pass {OVERWRITE} to replace it")


def check_folder(label: str, path: str | os.PathLike[str]) -> None:
    """Refuse, before any work, an output whose folder does not exist (the commands that write
    one file do not create folders; ``missing/../x`` and a file as the folder are refused too).

    Raises
    ------
    ConfigError
        ``"--out fit/fit.toml: folder fit does not exist"``.
    """
    folder = Path(path).parent
    if not folder.is_dir():
        raise ConfigError(f"{label} {path}: folder {folder} does not exist")


def check_study_name(name: object, label: str) -> str:
    """A study name is a name: not empty, no path separator, not ``.`` or ``..``, no control
    character, so that ``results/<study>.nc`` and its journal stay inside ``results/``.

    Raises
    ------
    ConfigError
        ``"--study ../../x: a study name must be a plain name (letters, digits, '-', '_', '.';
        no '/'), not a path: it names results/<study>.nc"``.
    """
    text = name if isinstance(name, str) else ""
    bad = (
        not text.strip()
        or text != text.strip()
        or any(sep in text for sep in ("/", "\\", "\0"))
        or text in (".", "..")
        or any(not c.isprintable() for c in text)
        or Path(text).is_absolute()
    )
    if bad:
        raise ConfigError(
            f"{label} {name!r}: a study name must be a plain name (no '/', not empty, not '..'), "
            "not a path: it names results/<study>.nc and its journal"
        )
    return text


def inputs_of(label: str, paths: Sequence[str | os.PathLike[str]] | None) -> list[Named]:
    """``(label, path)`` for each of ``paths`` (several results files of one option)."""
    return [(label, p) for p in paths or ()]
